"""The report's answer, first: each method's error relative to ILC on the target, per condition.

One figure and one short table, built from ``metrics.json``'s ``conditions`` (``{condition:
{"cases": {case: {method: {metric: value}}}, ...}}``): for every condition and method, the ratio
of the method's velocity RMS error to that of ILC learned on the same target, one value per case.
ILC on the target is what learning reaches when the target itself may be trialled; a ratio of 1
is as good as that. A sweep over seeds (``bmc sweep``) adds each ratio's 10-90 % range: in the
sweep's summary, over its cases; in the demo's report, the shipped sweep's range
(:data:`bmc.files.sweep.SHIPPED_SUMMARY`) behind the demo's one seed.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from bmc.report.document import markdown_figure, markdown_table, markdown_text
from bmc.report.figures import METHOD_STYLE, REPORT_WIDTH_IN, save_figure

__all__ = [
    "OVERVIEW_FIGURE",
    "OVERVIEW_METHODS",
    "RANGE_PERCENTILES",
    "beats",
    "cases_of_records",
    "overview_section",
    "plot_overview",
    "relative_errors",
    "sweep_ranges",
    "sweep_table",
]

#: The range a sweep's figures and tables give, percent: 10-90 %.
RANGE_PERCENTILES = (10.0, 90.0)

#: The methods the overview compares with ILC on the target, in its order.
OVERVIEW_METHODS = (
    "BMC_plain", "BMC", "BMC_designed", "BMC_designed_rotor", "BMC_friction", "CTM", "GP", "PD",
    "oracle",
)  # fmt: skip

#: The overview figure's file stem and caption.
OVERVIEW_FIGURE = (
    "overview",
    "Velocity RMS error relative to ILC learned on each target (log scale): a dot per case, a "
    "bar at the median, a shaded bar over a sweep's 10–90 % range where there is one.",
)

# The table's columns: the methods a user chooses between (the full set is in the figure).
_TABLE_METHODS = ("BMC", "BMC_friction", "CTM", "GP", "PD")


def relative_errors(
    conditions: Mapping, methods: Sequence[str], *, key: str = "vel_rms"
) -> dict[str, dict[str, np.ndarray]]:
    """Each method's error over ILC-on-target's, per condition and case.

    Parameters
    ----------
    conditions : mapping
        ``metrics.json``'s ``conditions``.
    methods : sequence of str
        The methods to compare (each must be in every case, with ``ILC``).
    key : str, optional
        Metric.

    Returns
    -------
    dict of str to dict of str to numpy.ndarray, shape (n_cases,)
        ``{condition: {method: ratio per case}}``, in the cases' order.
    """
    return {
        name: {
            method: np.array([row[method][key] / row["ILC"][key] for row in m["cases"].values()])
            for method in methods
        }
        for name, m in conditions.items()
    }


def beats(cases: Mapping, method: str, baseline: str, *, key: str = "vel_rms") -> int:
    """In how many cases ``method``'s error is below ``baseline``'s.

    Parameters
    ----------
    cases : mapping
        ``{case: {method: {metric: value}}}`` as in ``metrics.json``.
    method, baseline : str
        Methods compared.
    key : str, optional
        Metric.

    Returns
    -------
    int
    """
    return sum(row[method][key] < row[baseline][key] for row in cases.values())


def cases_of_records(records: Sequence[Mapping]) -> dict:
    """A sweep's records as ``metrics.json``'s ``conditions``: a case per task and target.

    Parameters
    ----------
    records : sequence of dict
        Records with ``task``, ``condition``, ``case``, ``method`` and ``vel_rms``
        (:mod:`bmc.sweep.tasks`).

    Returns
    -------
    dict
        ``{condition: {"cases": {"<task>/<case>": {method: {"vel_rms": value}}}}}``.
    """
    conditions: dict = {}
    for r in records:
        cases = conditions.setdefault(r["condition"], {"cases": {}})["cases"]
        row = cases.setdefault(f"{r['task']}/{r['case']}", {})
        row[r["method"]] = {"vel_rms": float(r["vel_rms"])}
    return conditions


def plot_overview(
    ratios: Mapping[str, Mapping[str, np.ndarray]],
    path: str | os.PathLike,
    *,
    ranges: Mapping[str, Mapping[str, tuple[float, float]]] | None = None,
) -> list[Path]:
    """The overview figure: per condition, each method's ratio to ILC-on-target, log scale.

    Parameters
    ----------
    ratios : mapping
        :func:`relative_errors`: ``{condition: {method: ratio per case}}``.
    path : path-like
        Destination without extension.
    ranges : mapping, optional
        ``{condition: {method: (low, high)}}``: a sweep's 10-90 % range of the ratio, drawn as a
        bar behind the cases.

    Returns
    -------
    list of pathlib.Path
    """
    names = list(ratios)
    methods = list(next(iter(ratios.values())))
    width = 0.8 / len(methods)
    fig, ax = plt.subplots(figsize=(REPORT_WIDTH_IN, 4.2), constrained_layout=True)
    for i, method in enumerate(methods):
        style = METHOD_STYLE.get(method, {})
        color = style.get("color", f"C{i % 10}")
        x0 = np.arange(len(names)) - 0.4 + width * (i + 0.5)
        for x, name in zip(x0, names, strict=True):
            values = ratios[name][method]
            span = (ranges or {}).get(name, {}).get(method)
            if span is not None:
                ax.plot([x, x], span, color=color, lw=5, alpha=0.3, solid_capstyle="butt")
            ax.plot(np.full(values.size, x), values, "o", ms=3, color=color, alpha=0.8)
            ax.plot([x - 0.4 * width, x + 0.4 * width], [np.median(values)] * 2, color=color, lw=2)
        ax.plot([], [], "o-", ms=4, color=color, label=method)
    ax.axhline(1.0, color=METHOD_STYLE["ILC"]["color"], lw=1, ls="--")
    ax.set_yscale("log")
    ax.set_xticks(np.arange(len(names)), [str(n) for n in names])
    ax.set_xlim(-0.5, len(names) - 0.5)
    ax.set_ylabel("vel_rms / ILC on the target")
    ax.grid(alpha=0.3, which="major", axis="y")
    ax.legend(fontsize=8, ncol=5, loc="lower left", bbox_to_anchor=(0.0, 1.0), frameon=False)
    return save_figure(fig, path)


def overview_section(
    conditions: Mapping,
    methods: Sequence[str],
    folder: str,
    *,
    spread: bool = False,
    sweep: Mapping | None = None,
) -> str:
    """The report's first section: the overview figure and its table.

    Parameters
    ----------
    conditions : mapping
        ``metrics.json``'s ``conditions`` (or :func:`cases_of_records` of a sweep's records).
    methods : sequence of str
        The methods that ran.
    folder : str
        The figures' folder, relative to the document (``""``: beside it).
    spread : bool, optional
        Give each ratio's 10-90 % range over the cases (a sweep's many cases) instead of the
        worst case (the demo's five).
    sweep : mapping, optional
        A sweep's ``summary.json``: a column gives, per condition, BMC's ratio in the sweep
        (median and 10-90 % range) and how many of this run's cases fall inside that range.

    Returns
    -------
    str
        Markdown.
    """
    shown = [m for m in _TABLE_METHODS if m in methods]
    ratios = relative_errors(conditions, shown)
    rows = []
    for name, m in conditions.items():
        cells = [_cell(ratios[name][k], spread) for k in shown]
        wins = beats(m["cases"], "BMC", "CTM")
        share = f"{wins / len(m['cases']):.0%}" if spread else f"{wins}/{len(m['cases'])}"
        rows.append([markdown_text(name), *cells, share])
        if sweep is not None:
            rows[-1].append(_placement(ratios[name]["BMC"], sweep, name))
    header = ["condition", *shown, "BMC beats CTM"]
    if sweep is not None:
        header.append(f"BMC in the {len(sweep['sweep']['seeds'])}-seed sweep")
    stem, caption = OVERVIEW_FIGURE
    what = "the 10-90 % range" if spread else "the worst"
    text = (
        "Velocity RMS error over that of ILC learned on the same target: the median over the "
        f"cases, and {what} in brackets (1 is as good as learning on the target). The "
        "BMC-beats-CTM column counts the cases where BMC's error is below CTM's."
    )
    if sweep is not None:
        text += (
            " The last column gives BMC's ratio over the shipped sweep's cases (median, 10-90 %) "
            "and how many of this run's cases fall inside that range (8 in 10 on average, by "
            "the range's definition); the figure's shaded bars are the sweep's 10-90 % ranges."
        )
    path = f"{folder}/{stem}.png" if folder else f"{stem}.png"
    return "\n\n".join(
        ["## The answer", markdown_figure(path, caption), text, markdown_table(header, rows)]
    )


def sweep_ranges(summary: Mapping) -> dict[str, dict[str, tuple[float, float]]]:
    """A sweep's 10-90 % range of each method's ratio to ILC, for :func:`plot_overview`.

    Parameters
    ----------
    summary : mapping
        The sweep's ``summary.json`` (:func:`bmc.report.sweep.sweep_statistics`).

    Returns
    -------
    dict
        ``{condition: {method: (p10, p90)}}``.
    """
    return {
        name: {
            method: (stats["ratio_to_ilc"]["p10"], stats["ratio_to_ilc"]["p90"])
            for method, stats in condition["methods"].items()
            if "ratio_to_ilc" in stats
        }
        for name, condition in summary["conditions"].items()
    }


def _ratio(value: float) -> str:
    # Two significant digits, without an exponent: 0.88, 12, 1,900 (the digits counted on the
    # rounded value, so that 0.996 reads 1.0).
    if not np.isfinite(value):
        return "–"
    rounded = float(f"{value:.2g}")
    digits = max(0, 1 - int(np.floor(np.log10(abs(rounded))))) if rounded != 0 else 0
    return f"{rounded:,.{digits}f}"


def sweep_table(summary: Mapping) -> str:
    """The overview's table from a sweep's ``summary.json``: what the README quotes.

    Parameters
    ----------
    summary : mapping
        The sweep's summary (:func:`bmc.files.sweep.load_summary`).

    Returns
    -------
    str
        Markdown: per condition, each of the table's methods' ratio to ILC-on-target (median,
        10-90 % range over the sweep's cases) and the share of cases where BMC beats CTM.
    """
    first = next(iter(summary["conditions"].values()))["methods"]
    shown = [m for m in _TABLE_METHODS if m in first]
    rows = []
    for name, condition in summary["conditions"].items():
        cells = []
        for method in shown:
            d = condition["methods"][method]["ratio_to_ilc"]
            cells.append(f"{_ratio(d['median'])} ({_ratio(d['p10'])}–{_ratio(d['p90'])})")
        share = condition.get("bmc_beats_ctm")
        rows.append([markdown_text(name), *cells, "–" if share is None else f"{share:.0%}"])
    return markdown_table(["condition", *shown, "BMC beats CTM"], rows)


def _cell(values: np.ndarray, spread: bool) -> str:
    if spread:
        low, high = np.percentile(values, RANGE_PERCENTILES)
        return f"{_ratio(np.median(values))} ({_ratio(low)}–{_ratio(high)})"
    return f"{_ratio(np.median(values))} ({_ratio(np.max(values))})"


def _placement(values: np.ndarray, sweep: Mapping, name: str) -> str:
    # Case by case against the sweep's range over single cases (a median of this run's five
    # would fall inside it almost always).
    stats = sweep["conditions"].get(name, {}).get("methods", {}).get("BMC", {})
    d = stats.get("ratio_to_ilc")
    if d is None:
        return "–"
    below, above = int(np.sum(values < d["p10"])), int(np.sum(values > d["p90"]))
    where = f"{values.size - below - above} of {values.size} cases inside"
    where += "".join(f", {n} {side}" for n, side in ((below, "below"), (above, "above")) if n)
    return f"{_ratio(d['median'])} ({_ratio(d['p10'])}–{_ratio(d['p90'])}); {where}"
