"""The README's and the results page's figures are the shipped sweep's: the README's table and the
page's sentences are what the summary gives (the page's own table is rendered from it)."""

from __future__ import annotations

from pathlib import Path

from bmc.files.sweep import load_summary
from bmc.report.overview import _ratio, sweep_table

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RESULTS = ROOT / "docs" / "results.md"


def test_the_readme_quotes_the_shipped_sweep():
    text = README.read_text(encoding="utf-8")
    assert sweep_table(load_summary()) in text
    assert "bmc sweep src/bmc/data/sweep_default_arm.toml" in text


def test_the_results_page_s_sentences_are_the_summary_s_numbers():
    """Every figure the results page's bullets quote, recomputed from the shipped summary."""
    text = " ".join(RESULTS.read_text(encoding="utf-8").split())
    c = load_summary()["conditions"]

    def r(condition, method, key="median"):
        return _ratio(c[condition]["methods"][method]["ratio_to_ilc"][key])

    gp = [d["methods"]["GP"]["ratio_to_ilc"] for d in c.values()]
    shares = [d["bmc_beats_ctm"] for d in c.values()]
    for phrase in (
        f"(median {r('noise', 'BMC')}× and {r('stribeck', 'BMC')}×)",
        f"(`realistic`), {r('realistic', 'BMC')}×",
        f"BMC's median is {r('rotor', 'BMC')}× and {r('friction', 'BMC')}×",
        f"has {r('rotor', 'BMC_friction')}× and {r('friction', 'BMC_friction')}×",
        f"(BMC {r('paper', 'BMC')}×, worst {r('paper', 'BMC', 'worst')}×)",
        f"BMC wins {min(shares) * 100:.0f}–{max(shares) * 100:.0f} % of the cases",
        f"it wins only {c['noise']['bmc_beats_ctm'] * 100:.0f} %",
        f"medians of {_ratio(min(d['median'] for d in gp))}–{_ratio(max(d['median'] for d in gp))}×",
        f"(10–90 % over all conditions: {_ratio(min(d['p10'] for d in gp))}–"
        f"{_ratio(max(d['p90'] for d in gp))}×)",
    ):
        assert phrase in text, phrase
