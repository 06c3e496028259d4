"""CSV columns (bmc.files.columns): every double written is read back exactly."""

from __future__ import annotations

import numpy as np

from bmc.files.columns import read_csv, write_csv


def test_csv_reads_back_every_double_exactly(tmp_path):
    # Checkpoint resume is exact only if the learner's torque equals its file's content.
    x = (
        np.random.default_rng(1).normal(scale=7.0, size=(500, 2))
        * 10.0 ** np.arange(-6, 4, 0.02)[:, None]
    )
    write_csv(tmp_path / "x.csv", {"a": x[:, 0], "b": x[:, 1]})
    back = read_csv(tmp_path / "x.csv", ["a", "b"])
    np.testing.assert_array_equal(np.column_stack((back["a"], back["b"])), x)
