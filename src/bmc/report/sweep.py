"""A sweep's summary: distributions of the tracking error over seeds and perturbed arms.

From a sweep's records (one per task, Table II case and method; :mod:`bmc.sweep.tasks`),
:func:`sweep_statistics` gives, per condition and method, the median, the 10–90 % range and the
worst of ``vel_rms`` (the true velocity RMS error, rad/s), of its ratio to ILC learned on the
same target (``ratio_to_ilc``) and of its ratio to the oracle's (``ratio_to_oracle``), each
ratio taken case by case; and per condition the share of cases where BMC's ``vel_rms`` is below
CTM's. :func:`write_sweep_summary` writes them as ``summary.json`` and as a document,
``summary.md`` and the self-contained ``summary.html`` (:mod:`bmc.report.document`), with a box
plot per condition on a log scale (:func:`plot_sweep`).

Percentiles are numpy's default (linear interpolation between order statistics).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from bmc.errors import BmcError
from bmc.files.atomic import atomic_write
from bmc.report.document import markdown_figure, markdown_table, markdown_text, write_document
from bmc.report.figures import REPORT_WIDTH_IN, save_figure
from bmc.report.overview import (
    OVERVIEW_FIGURE,
    OVERVIEW_METHODS,
    cases_of_records,
    overview_section,
    plot_overview,
    relative_errors,
    sweep_ranges,
)

__all__ = [
    "RANGE_PERCENTILES",
    "SWEEP_FIGURE",
    "distribution",
    "plot_sweep",
    "sweep_statistics",
    "write_sweep_summary",
]

#: The range the summary gives, percent: 10–90 %.
RANGE_PERCENTILES = (10.0, 90.0)

#: The summary figure's file stem, in the sweep's folder.
SWEEP_FIGURE = "summary_vel_rms"

# The figure's smallest font, pt: 10 pt at 120 dpi shown at 1:1 is 16.7 px.
_FONT_PT = 10.0

# Methods each ratio is taken to, and their keys in the statistics.
_RATIOS = (("ratio_to_ilc", "ILC"), ("ratio_to_oracle", "oracle"))


def distribution(values) -> dict[str, float]:
    """Median, 10–90 % range and worst (largest) of some values.

    Parameters
    ----------
    values : array_like, shape (n,)
        At least one finite value.

    Returns
    -------
    dict
        ``median``, ``p10``, ``p90``, ``worst``, and ``n`` (the count).

    Raises
    ------
    BmcError
        If there is no value.
    """
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        raise BmcError("sweep statistics: expected at least one value")
    low, high = np.percentile(v, RANGE_PERCENTILES)
    return {
        "median": float(np.median(v)),
        "p10": float(low),
        "p90": float(high),
        "worst": float(v.max()),
        "n": int(v.size),
    }


def sweep_statistics(records: Sequence[Mapping]) -> dict:
    """The summary's statistics of a sweep's records.

    Parameters
    ----------
    records : sequence of dict
        Records with ``task``, ``condition``, ``case``, ``method`` and ``vel_rms``.

    Returns
    -------
    dict
        ``tasks`` (count), and ``conditions``: per condition ``tasks``, ``cases`` (task × case
        pairs), ``bmc_beats_ctm`` (the share of cases with BMC's ``vel_rms`` below CTM's, or
        None without both) and ``methods``: per method, in the records' order, the
        :func:`distribution` of ``vel_rms``, ``ratio_to_ilc`` and ``ratio_to_oracle``.

    Raises
    ------
    BmcError
        If a case lacks a method another case of its condition has (the records are not whole).
    """
    table: dict[str, dict[tuple[str, str], dict[str, float]]] = {}
    for r in records:
        table.setdefault(r["condition"], {}).setdefault((r["task"], r["case"]), {})[r["method"]] = (
            float(r["vel_rms"])
        )
    conditions = {}
    for condition, cases in table.items():
        methods = list(dict.fromkeys(m for case in cases.values() for m in case))
        for key, case in cases.items():
            if set(case) != set(methods):
                raise BmcError(
                    f"sweep records [{condition}] task {key[0]} case {key[1]}: expected every "
                    f"method of the condition ({', '.join(methods)}), got {', '.join(case)}"
                )
        values = {m: np.array([case[m] for case in cases.values()]) for m in methods}
        stats = {}
        for m in methods:
            stats[m] = {"vel_rms": distribution(values[m])}
            for key, reference in _RATIOS:
                if reference in values:
                    stats[m][key] = distribution(values[m] / values[reference])
        beats = (
            float(np.mean(values["BMC"] < values["CTM"]))
            if "BMC" in values and "CTM" in values
            else None
        )
        conditions[condition] = {
            "tasks": len({task for task, _ in cases}),
            "cases": len(cases),
            "bmc_beats_ctm": beats,
            "methods": stats,
        }
    return {"tasks": len({r["task"] for r in records}), "conditions": conditions}


def plot_sweep(records: Sequence[Mapping], path: str | os.PathLike) -> list[Path]:
    """Box plots of ``vel_rms`` per method, one panel per condition, log scale.

    Each box spans the 10–90 % range (whiskers) around the quartiles and the median; the
    points beyond it are drawn.

    Parameters
    ----------
    records : sequence of dict
        The sweep's records (at least one).
    path : path-like
        The figure's path without extension (PNG and SVG are written).

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    values: dict[str, dict[str, list[float]]] = {}
    for r in records:
        values.setdefault(r["condition"], {}).setdefault(r["method"], []).append(r["vel_rms"])
    names = list(values)
    cols = min(2, len(names))
    rows = math.ceil(len(names) / cols)
    with plt.rc_context({"font.size": _FONT_PT}):
        fig, axes = plt.subplots(
            rows,
            cols,
            figsize=(REPORT_WIDTH_IN, 3.4 * rows),
            squeeze=False,
            layout="constrained",
        )
        for ax, name in zip(axes.flat, names, strict=False):
            methods = list(values[name])
            ax.boxplot(
                [values[name][m] for m in methods],
                whis=RANGE_PERCENTILES,
                flierprops={"markersize": 3},
            )
            ax.set_xticks(range(1, len(methods) + 1), methods, rotation=40, ha="right")
            ax.set_yscale("log")
            ax.set_title(name)
            ax.set_ylabel("velocity RMS error, rad/s")
            ax.grid(True, axis="y", which="major", alpha=0.3)
        for ax in axes.flat[len(names) :]:
            ax.set_visible(False)
        return save_figure(fig, path)


def write_sweep_summary(
    out: str | os.PathLike, records: Sequence[Mapping], sweep: Mapping
) -> list[Path]:
    """Write ``summary.json``, ``summary.md`` and ``summary.html`` (with the figure).

    Parameters
    ----------
    out : path-like
        The sweep's folder.
    records : sequence of dict
        The records of the sweep's finished tasks (possibly none).
    sweep : dict
        The sweep's definition (:meth:`bmc.files.sweep.SweepSpec.as_dict`), recorded with the
        numbers.

    Returns
    -------
    list of pathlib.Path
        The files written, each atomically.
    """
    out = Path(out)
    stats = sweep_statistics(records)
    summary = {"sweep": dict(sweep)} | stats
    json_path = out / "summary.json"
    atomic_write(json_path, json.dumps(summary, indent=1) + "\n")
    sections = []
    figures: list[Path] = []
    if records:
        # The answer first: each method's ratio to ILC, its cases and 10-90 % range.
        cases = cases_of_records(records)
        methods = list(dict.fromkeys(r["method"] for r in records))
        shown = [m for m in OVERVIEW_METHODS if m in methods]
        if "ILC" in methods and shown:
            figures += plot_overview(
                relative_errors(cases, shown), out / OVERVIEW_FIGURE[0], ranges=sweep_ranges(stats)
            )
            sections.append(overview_section(cases, methods, "", spread=True))
    sections.append(_introduction(sweep, stats))
    if records:
        figures += plot_sweep(records, out / SWEEP_FIGURE)
        caption = (
            "Velocity RMS error per method and condition over the sweep's cases (log scale): "
            "boxes from the first to the third quartile, whiskers over the 10–90 % range."
        )
        sections += [markdown_figure(f"{SWEEP_FIGURE}.png", caption), _shares(stats)]
        sections += [_condition_table(name, c) for name, c in stats["conditions"].items()]
    title = "bmc sweep: the demo's experiment over seeds and perturbed arms"
    return [json_path, *figures, *write_document(out, "summary", title, sections)]


def _introduction(sweep: Mapping, stats: Mapping) -> str:
    p = sweep["perturbations"]
    seeds = sweep["seeds"]
    shown = ", ".join(map(str, seeds)) if len(seeds) <= 8 else f"{seeds[0]}…{seeds[-1]}"
    if p["draws"]:
        arms = (
            f"{p['draws']} perturbed arm(s) per seed (masses ±{p['mass']:.0%}, link inertias "
            f"±{p['inertia']:.0%}, friction ±{p['friction']:.0%}, uniform; joint 2's rotor: "
            f"{markdown_text(p['rotor'])})"
        )
    else:
        arms = "the default arm"
    return (
        f"{stats['tasks']} tasks finished: conditions "
        f"{', '.join(markdown_text(c) for c in sweep['conditions'])}; {len(seeds)} seed(s) "
        f"({shown}); {arms}; {sweep['evaluation_trials']} evaluation trial(s) per run, their "
        f"mean; a learning budget of {sweep['trials']} trials. A case is one Table II target of "
        "one task. `vel_rms` is the true joint velocity's RMS error, rad/s; the ratios are taken "
        "case by case."
    )


def _shares(stats: Mapping) -> str:
    rows = []
    for name, c in stats["conditions"].items():
        share = c["bmc_beats_ctm"]
        rows.append(
            [
                markdown_text(name),
                str(c["tasks"]),
                str(c["cases"]),
                "–" if share is None else f"{share:.0%}",
            ]
        )
    header = ["condition", "tasks", "cases", "BMC beats CTM"]
    return "## BMC against CTM\n\n" + markdown_table(header, rows)


def _condition_table(name: str, condition: Mapping) -> str:
    header = ["method"]
    for what in ("vel_rms, rad/s", "÷ ILC", "÷ oracle"):
        header += [f"{what} median", "10–90 %", "worst"]
    rows = []
    for method, stats in condition["methods"].items():
        row = [markdown_text(method)]
        for key in ("vel_rms", "ratio_to_ilc", "ratio_to_oracle"):
            d = stats.get(key)
            row += (
                ["–"] * 3
                if d is None
                else [f"{d['median']:.3g}", f"{d['p10']:.3g}–{d['p90']:.3g}", f"{d['worst']:.3g}"]
            )
        rows.append(row)
    return f"## Condition {markdown_text(name)}\n\n" + markdown_table(header, rows)
