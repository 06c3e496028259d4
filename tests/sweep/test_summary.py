"""The sweep's summary: its statistics against numpy on the records, the documents, and a figure
legible at the width the HTML page shows it."""

from __future__ import annotations

import json

import matplotlib.text
import numpy as np
import pytest

from bmc.errors import BmcError
from bmc.report import sweep as summary
from bmc.report.figures import REPORT_WIDTH_IN
from bmc.report.sweep import plot_sweep, sweep_statistics


def _records(texts: dict[str, str]) -> list[dict]:
    return [json.loads(line) for text in texts.values() for line in text.splitlines()]


def test_statistics_equal_numpy_on_the_records(undisturbed):
    records = _records(undisturbed.texts)
    stats = json.loads((undisturbed.out / "summary.json").read_text())
    table = {}
    for r in records:
        table.setdefault((r["task"], r["case"]), {})[r["method"]] = r["vel_rms"]
    keys = sorted(table)
    condition = stats["conditions"]["paper"]
    assert stats["tasks"] == 2 and condition["cases"] == len(keys) == 10
    v = {m: np.array([table[k][m] for k in keys]) for m in table[keys[0]]}
    for method, values in v.items():
        for key, x in (
            ("vel_rms", values),
            ("ratio_to_ilc", values / v["ILC"]),
            ("ratio_to_oracle", values / v["oracle"]),
        ):
            d = condition["methods"][method][key]
            assert d["median"] == pytest.approx(np.median(x), rel=1e-12)
            assert d["p10"] == pytest.approx(np.percentile(x, 10), rel=1e-12)
            assert d["p90"] == pytest.approx(np.percentile(x, 90), rel=1e-12)
            assert d["worst"] == np.max(x)
            assert d["p10"] <= d["median"] <= d["p90"] <= d["worst"]
    assert condition["bmc_beats_ctm"] == np.mean(v["BMC"] < v["CTM"])
    assert stats["sweep"]["seeds"] == [0, 1]


def test_documents_stand_alone(undisturbed):
    page = (undisturbed.out / "summary.html").read_text()
    assert page.count("data:image/png;base64,") == 2 and 'src="summary' not in page
    assert 'src="overview' not in page
    text = (undisturbed.out / "summary.md").read_text()
    # The answer first: the overview's figure and its table, ranges over the sweep's cases.
    assert text.index("## The answer") < text.index("tasks finished")
    assert "![" in text.split("## The answer")[1].split("\n\n")[1]
    assert "## Condition paper" in text and "BMC beats CTM" in text
    # One row per method in the condition's table.
    assert text.count("| oracle\\_instants ") == 1


def test_the_figure_is_legible_at_the_pages_width(undisturbed, monkeypatch, tmp_path):
    # Three conditions: panels on two rows. The page's text column is 1100 px less 2 em of
    # padding; the figure is drawn at 120 dpi no wider, so it is shown at 1:1 or larger.
    records = _records(undisturbed.texts)
    many = [r | {"condition": c} for c in ("paper", "noise", "rotor") for r in records]
    figures = []
    monkeypatch.setattr(summary, "save_figure", lambda fig, path: figures.append(fig) or [])
    plot_sweep(many, tmp_path / "f")
    (fig,) = figures
    width_px = REPORT_WIDTH_IN * 120
    scale = min(1.0, (1100 - 32) / width_px)
    texts = [t for t in fig.findobj(matplotlib.text.Text) if t.get_visible() and t.get_text()]
    assert len(texts) > 30
    assert min(t.get_fontsize() for t in texts) * 120 / 72 * scale >= 10
    assert sum(ax.get_visible() for ax in fig.axes) == 3
    assert all(ax.get_yscale() == "log" for ax in fig.axes if ax.get_visible())


def test_statistics_refuse_records_that_are_not_whole():
    records = [
        {"task": "a", "condition": "paper", "case": "1", "method": m, "vel_rms": 1.0}
        for m in ("BMC", "CTM", "ILC", "oracle")
    ]
    stats = sweep_statistics(records)
    assert stats["conditions"]["paper"]["bmc_beats_ctm"] == 0.0
    with pytest.raises(BmcError, match="expected every method"):
        sweep_statistics([*records, {**records[0], "case": "2"}])
