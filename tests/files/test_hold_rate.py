"""A basis manifest's hold_rate_Hz: written, read back, refused when wrong, keyed in the cache."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bmc.errors import FileFormatError
from bmc.files.basis import load_basis, save_basis
from bmc.files.ptable_cache import cached_p_table, table_key


def test_round_trip_of_the_hold_rate(tmp_path, paper_basis):
    held = dataclasses.replace(paper_basis, hold_rate_hz=1000.0)
    save_basis(tmp_path / "held.toml", held)
    assert "hold_rate_Hz = 1000.0" in (tmp_path / "held.toml").read_text()
    assert load_basis(tmp_path / "held.toml").hold_rate_hz == 1000.0
    # Absent: the samples are instantaneous torques, as every manifest before the key.
    save_basis(tmp_path / "plain.toml", paper_basis)
    assert "hold_rate" not in (tmp_path / "plain.toml").read_text()
    assert load_basis(tmp_path / "plain.toml").hold_rate_hz is None


def test_the_cache_keeps_the_hold_rate(tmp_path, paper_basis):
    held = dataclasses.replace(paper_basis, hold_rate_hz=500.0)
    assert table_key(held, "plain") != table_key(paper_basis, "plain")
    save_basis(tmp_path / "basis.toml", held)
    basis = load_basis(tmp_path / "basis.toml")
    first = cached_p_table(basis, tmp_path / "basis.toml")
    again = cached_p_table(basis, tmp_path / "basis.toml")  # read from the file
    assert (tmp_path / "basis.plain.npz").exists()
    assert first.hold_rate_hz == again.hold_rate_hz == 500.0
    np.testing.assert_array_equal(first.series, again.series)


@pytest.mark.parametrize(
    ("value", "shown"),
    [("0", "got 0"), ("-1000.0", "got -1000"), ('"1000"', "got '1000'"), ("true", "got True"),
     ("nan", "got nan"), ("[1000.0]", "got [1000.0]")],
)  # fmt: skip
def test_a_bad_hold_rate_is_refused(tmp_path, paper_basis, value, shown):
    save_basis(tmp_path / "basis.toml", paper_basis)
    text = (tmp_path / "basis.toml").read_text()
    (tmp_path / "basis.toml").write_text(f"hold_rate_Hz = {value}\n{text}")
    with pytest.raises(FileFormatError) as info:
        load_basis(tmp_path / "basis.toml")
    message = str(info.value)
    assert "\n" not in message
    assert "basis.toml.hold_rate_Hz: expected a" in message, message
    assert shown in message, message
