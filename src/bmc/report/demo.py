"""The demo's report: its figures, and its sections assembled into one document.

The sections are built by :mod:`bmc.report.overview` (the answer first: a figure and a table),
:mod:`bmc.report.summary` (prose), :mod:`bmc.report.tables` (tables) and :mod:`bmc.report.arm`
(the three-joint arm); this module plots the overview and the paper's figures (Figs. 5-8 and the
band, conditioning and learning figures) and writes the document
(:func:`bmc.report.document.write_document`).
"""

from __future__ import annotations

import os
from collections.abc import Collection, Mapping
from pathlib import Path

import numpy as np

from bmc.report.arm import arm_section, plot_arm_figures
from bmc.report.document import markdown_figure, write_document
from bmc.report.figures import (
    draw_figures,
    plot_bands,
    plot_conditioning,
    plot_error_norms,
    plot_learning_curves,
    plot_torque_split,
    plot_tracking,
)
from bmc.report.overview import (
    OVERVIEW_FIGURE,
    OVERVIEW_METHODS,
    overview_section,
    plot_overview,
    relative_errors,
    sweep_ranges,
)
from bmc.report.summary import designed_basis_section, introduction, summary_section
from bmc.report.tables import (
    band_coverage_section,
    conditioning_section,
    error_tables_section,
    identification_section,
)

__all__ = [
    "DEMO_FIGURES",
    "FIGURE_CONDITION",
    "FIGURE_FOLDER",
    "METHOD_ORDER",
    "figures_section",
    "plot_demo_figures",
    "report_methods",
    "write_demo_report",
]

#: The condition whose runs Figs. 5-7 show: every effect on, as on a real arm.
FIGURE_CONDITION = "realistic"

#: The report's figures folder, inside its output folder.
FIGURE_FOLDER = "figures"

#: The order of the methods in the report's tables.
METHOD_ORDER = (
    "BMC_plain", "BMC", "BMC_designed", "BMC_designed_rotor", "BMC_friction", "CTM", "GP", "ILC",
    "PD", "oracle", "oracle_instants",
)  # fmt: skip

#: The demo's figures: file stem and caption, in the report's order.
DEMO_FIGURES = (
    ("fig5_cases123", "Fig. 5: joint angles and velocities with BMC, Cases 1–3 (wide: desired)."),
    ("fig6_case1_torque", "Fig. 6: feedforward and feedback torque with BMC, Case 1."),
    ("fig7_cases45", "Fig. 7: joint angles and velocities with BMC, Cases 4–5."),
    ("fig8_case4_error", "Fig. 8: velocity error norm in Case 4, every condition."),
    ("band", "BMC's torque minus ILC's, inside the predicted 90 % band."),
    ("condition_number", "Condition number of B(t) of the learned Table I basis."),
    ("learning_curves", "ILC learning curves of the basis motions."),
)

_TITLE = "bmc demo: the paper's experiment in simulation"

# The methods Fig. 8 compares.
_FIG8_METHODS = ("BMC_plain", "BMC", "BMC_designed", "BMC_friction", "CTM", "ILC")


def report_methods(conditions: Mapping) -> list[str]:
    """The methods the demo ran, in :data:`METHOD_ORDER`.

    Parameters
    ----------
    conditions : mapping
        ``metrics.json``'s ``conditions``.

    Returns
    -------
    list of str
    """
    present = next(iter(next(iter(conditions.values()))["cases"].values()))
    return [m for m in METHOD_ORDER if m in present]


def plot_demo_figures(
    result, shown: str, folder: str | os.PathLike, *, workers: int = 1, sweep=None
) -> list[Path]:
    """The overview and the figures of :data:`DEMO_FIGURES` (PNG + SVG) the result has runs for.

    Parameters
    ----------
    result : bmc.experiments.demo.DemoResult
        The demo's result.
    shown : str
        The condition Figs. 5-7 and the band, conditioning and learning figures show.
    folder : path-like
        Where the figures go.
    workers : int, optional
        Figures drawn at once in forked processes (:func:`~bmc.report.figures.draw_figures`).
    sweep : mapping, optional
        A sweep's ``summary.json``: its ranges drawn behind the overview's cases.

    Returns
    -------
    list of pathlib.Path
        Every file written.
    """
    folder = Path(folder)
    c = result.conditions[shown]
    methods = report_methods(result.metrics["conditions"])

    def bmc_runs(names):
        return [(n, c.cases[n].reference, c.cases[n].logs["BMC"]) for n in names if n in c.cases]

    overview = relative_errors(
        result.metrics["conditions"], [m for m in OVERVIEW_METHODS if m in methods]
    )
    jobs = [
        (
            folder / OVERVIEW_FIGURE[0],
            lambda: plot_overview(
                overview,
                folder / OVERVIEW_FIGURE[0],
                ranges=None if sweep is None else sweep_ranges(sweep),
            ),
        ),
        (
            folder / "fig5_cases123",
            lambda: plot_tracking(
                bmc_runs(("1", "2", "3")),
                folder / "fig5_cases123",
                f"Fig. 5 — BMC, Cases 1–3 ({shown})",
            ),
        ),
    ]
    if "1" in c.cases:
        jobs.append((
            folder / "fig6_case1_torque",
            lambda: plot_torque_split(
                c.cases["1"].logs["BMC"],
                folder / "fig6_case1_torque",
                f"Fig. 6 — BMC, Case 1 ({shown})",
            ),
        ))  # fmt: skip
    jobs.append((
        folder / "fig7_cases45",
        lambda: plot_tracking(
            bmc_runs(("4", "5")), folder / "fig7_cases45", f"Fig. 7 — BMC, Cases 4–5 ({shown})"
        ),
    ))  # fmt: skip
    fig8 = [m for m in _FIG8_METHODS if m in methods]
    panels = [
        (name, res.cases["4"].reference, {m: res.cases["4"].logs[m] for m in fig8})
        for name, res in result.conditions.items()
        if "4" in res.cases
    ]
    jobs.append((
        folder / "fig8_case4_error",
        lambda: plot_error_norms(
            panels, folder / "fig8_case4_error", "Fig. 8 — Case 4, velocity error"
        ),
    ))  # fmt: skip
    bands = [
        (n, run.reference.t, run.logs["BMC"].feedforward - run.logs["ILC"].feedforward, run.band)
        for n, run in c.cases.items()
    ]
    jobs.append((
        folder / "band",
        lambda: plot_bands(
            bands,
            folder / "band",
            f"BMC torque minus ILC torque, and the predicted 90 % band ({shown})",
        ),
    ))  # fmt: skip
    tables = {"Table I basis": c.table, "designed basis": c.designed.table}
    jobs.append((
        folder / "condition_number",
        lambda: plot_conditioning(tables, folder / "condition_number"),
    ))  # fmt: skip
    records = {n: r.record for n, r in c.basis_learning.items()}
    jobs.append((
        folder / "learning_curves",
        lambda: plot_learning_curves(records, folder / "learning_curves"),
    ))  # fmt: skip
    # Seven independent figures: drawn side by side, they were a third of the demo's time.
    return draw_figures(jobs, workers=workers)


def figures_section(shown: str, written: Collection[Path]) -> str:
    """The figures of :data:`DEMO_FIGURES` that were written, with their captions.

    Parameters
    ----------
    shown : str
        The condition the figures show unless their caption says otherwise.
    written : collection of pathlib.Path
        The files :func:`plot_demo_figures` wrote.

    Returns
    -------
    str
        Markdown.
    """
    names = {Path(p).name for p in written}
    blocks = [f"## Figures ({shown} condition unless stated)"]
    blocks += [
        markdown_figure(f"{FIGURE_FOLDER}/{stem}.png", caption)
        for stem, caption in DEMO_FIGURES
        if f"{stem}.png" in names
    ]
    return "\n\n".join(blocks)


def write_demo_report(
    result, out: str | os.PathLike, arm=None, *, workers: int = 1, robots=(), sweep=None
) -> list[Path]:
    """Figures (PNG + SVG) and the report (Markdown + HTML) of :func:`bmc.experiments.demo.run`.

    Parameters
    ----------
    result : bmc.experiments.demo.DemoResult
        The demo's result.
    out : path-like
        Output folder; figures go to ``out/figures``.
    arm : bmc.experiments.arm.ArmResult, optional
        The three-joint example's result, reported in its own section.
    workers : int, optional
        Figures drawn at once in forked processes; 1 draws them here.
    robots : sequence of bmc.experiments.arm.ArmResult, optional
        Real arms' results (``bmc demo --robot``), a section each after the three-joint arm's.
    sweep : mapping, optional
        A sweep of the same experiment over seeds (its ``summary.json``,
        :func:`bmc.files.sweep.load_summary`): the report says where this run falls in it.

    Returns
    -------
    list of pathlib.Path
        Every file written.
    """
    out = Path(out)
    figures = out / FIGURE_FOLDER
    conditions = result.metrics["conditions"]
    shown = next(iter(result.conditions))
    if FIGURE_CONDITION in result.conditions:
        shown = FIGURE_CONDITION
    c = result.conditions[shown]
    methods = report_methods(conditions)
    written = plot_demo_figures(result, shown, figures, workers=workers, sweep=sweep)
    sections = [
        overview_section(conditions, methods, FIGURE_FOLDER, sweep=sweep),
        introduction(conditions, result.exact_error),
        summary_section(conditions, methods),
        designed_basis_section(c.designed.table.condition, c.table.condition)
        if "BMC_designed" in methods
        else "",
        conditioning_section(shown, c.table.condition, _torque_differences(c)),
        band_coverage_section(conditions),
        error_tables_section(conditions, methods),
        identification_section(conditions),
        figures_section(shown, written),
    ]
    if arm is not None:
        written += plot_arm_figures(arm, figures)
        sections.append(arm_section(arm.metrics, FIGURE_FOLDER))
    for robot in robots:
        written += plot_arm_figures(robot, figures)
        sections.append(arm_section(robot.metrics, FIGURE_FOLDER))
    return written + write_document(out, "report", _TITLE, sections)


def _torque_differences(condition) -> dict[str, dict[str, np.ndarray]]:
    # Each solve's composed torque against the torque ILC learned on the same target.
    return {
        n: {
            m: run.logs[m].feedforward - condition.target_learning[n].tau
            for m in ("BMC_plain", "BMC")
        }
        for n, run in condition.cases.items()
    }
