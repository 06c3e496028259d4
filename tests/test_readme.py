"""The README's figures are the shipped sweep's: its results table is what the summary gives."""

from __future__ import annotations

from pathlib import Path

from bmc.files.sweep import load_summary
from bmc.report.overview import sweep_table

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_readme_quotes_the_shipped_sweep():
    text = README.read_text(encoding="utf-8")
    assert sweep_table(load_summary()) in text
    assert "bmc sweep src/bmc/data/sweep_default_arm.toml" in text
