"""The one undisturbed sweep the sweep tests compare with, and helpers to run and read sweeps.

The sweep is two seeds of the ``paper`` condition, one perturbed arm each, two evaluation trials,
a learning budget of 15 trials (each task ~1.5 s of CPU), run on a ``LocalCluster`` of two worker
processes started in the test process. Every fault test runs the same sweep file again and
expects the same record files, byte for byte.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest

from sweep_helpers import SWEEP_TOML, record_texts


@pytest.fixture(scope="session")
def sweep_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("sweep_file") / "sweep.toml"
    path.write_text(SWEEP_TOML)
    return path


@pytest.fixture(scope="session")
def undisturbed(tmp_path_factory, sweep_file):
    """The sweep run once, undisturbed: its folder ``out``, ``result``, ``lines`` and ``texts``."""
    from bmc.files.sweep import load_sweep
    from bmc.sweep.engine import run_sweep

    out = tmp_path_factory.mktemp("undisturbed") / "sweep"
    lines: list[str] = []
    result = run_sweep(load_sweep(sweep_file), out, workers=2, log_line=lines.append)
    assert not result.failed
    return SimpleNamespace(out=out, result=result, lines=lines, texts=record_texts(out))
