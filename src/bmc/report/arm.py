"""The demo report's sections on the three-joint arm and the real arms (bmc.experiments.arm)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from bmc.report.document import markdown_figure
from bmc.report.figures import plot_bands, plot_error_norms, plot_tracking
from bmc.report.summary import comparison_sentence, worst_error, worst_ratio
from bmc.report.tables import method_table

__all__ = ["ARM_FIGURES", "ROBOT_TITLES", "arm_section", "plot_arm_figures"]

#: The section's figures: file stem and caption, in the report's order.
ARM_FIGURES = (
    ("arm3_tracking", "Three-joint arm: angles and velocities with BMC (wide: desired)."),
    ("arm3_error", "Three-joint arm: velocity error norm per method."),
    ("arm3_band", "Three-joint arm: BMC's torque minus ILC's, inside the predicted band."),
)

#: How a real arm is named in the report (the keys of :data:`bmc.files.robots.ROBOTS`).
ROBOT_TITLES = {"ur5": "UR5", "panda": "Franka Panda"}


def _figures(name: str) -> tuple[tuple[str, str], ...]:
    """The figures of one arm's section: :data:`ARM_FIGURES`, or their like for a real arm."""
    if name not in ROBOT_TITLES:
        return ARM_FIGURES
    title = ROBOT_TITLES[name]
    return (
        (f"{name}_tracking", f"{title}: angles and velocities with BMC (wide: desired)."),
        (f"{name}_error", f"{title}: velocity error norm per method."),
        (f"{name}_band", f"{title}: BMC's torque minus ILC's, inside the predicted band."),
    )


def plot_arm_figures(arm, folder: str | os.PathLike) -> list[Path]:
    """The section's figures (PNG + SVG): tracking with BMC, error norms, torque band.

    Parameters
    ----------
    arm : bmc.experiments.arm.ArmResult
        The example's (or a real arm's) result.
    folder : path-like
        Where the figures go, named as in :data:`ARM_FIGURES` (``<robot>_…`` for a real arm).

    Returns
    -------
    list of pathlib.Path
        Every file written.
    """
    folder = Path(folder)
    (tracking, _), (error, _), (band, _) = _figures(arm.name)
    title = ROBOT_TITLES.get(arm.name, "Three-joint arm")
    methods = list(next(iter(arm.metrics["cases"].values())))  # in the order they ran
    written = plot_tracking(
        [(n, run.reference, run.logs["BMC"]) for n, run in arm.cases.items()],
        folder / tracking,
        f"{title} under gravity (MuJoCo) — BMC",
    )
    written += plot_error_norms(
        [
            (f"target {n}", run.reference, {k: run.logs[k] for k in methods if k != "PD"})
            for n, run in arm.cases.items()
        ],
        folder / error,
        f"{title} — velocity error",
    )
    written += plot_bands(
        [
            (n, run.reference.t, run.logs["BMC"].feedforward - run.logs["ILC"].feedforward,
             run.band)
            for n, run in arm.cases.items()
        ],
        folder / band,
        f"{title} — BMC torque minus ILC torque, and the predicted 90 % band",
    )  # fmt: skip
    return written


def arm_section(metrics: Mapping, figures: str) -> str:
    """The section: what was run, how the methods compare, the error table and the figures.

    Parameters
    ----------
    metrics : mapping
        The example's ``metrics.json`` section (:attr:`bmc.experiments.arm.ArmResult.metrics`).
    figures : str
        The folder of :func:`plot_arm_figures`'s figures, relative to the report.

    Returns
    -------
    str
        Markdown.
    """
    m = metrics
    cases = m["cases"]
    methods = list(next(iter(cases.values())))  # in the order the experiment ran them
    gain = worst_error(cases, "BMC_plain") / worst_error(cases, "BMC")
    coverage = min(m["band_coverage"].values())
    name = m.get("name", "planar3")
    if name in ROBOT_TITLES:
        title = ROBOT_TITLES[name]
        heading = f"## A real arm: the {title} of example-robot-data, on MuJoCo"
        setup = (
            f"The same pipeline on the {title} ({m['n_joints']} joints) of the "
            "`example-robot-data` package: MuJoCo compiles its arm-only URDF (geometry dropped, "
            "grippers fixed) with a motor on every joint and the URDF's joint damping, under "
            "gravity, with encoder quantisation, velocity noise and friction drift. The "
            "structure comes from the URDF's kinematics alone (rigid-body regressor with "
            f"rotor-inertia, viscous and Coulomb columns and gravity: {m['n_unknowns']} "
            f"unknowns); {m['basis_motions']} basis motions designed by `bmc design` "
            f"(`src/bmc/data/{name}_basis.toml`) are learned by ILC "
            f"({m['basis_trials']} trials in all), the learning law's inertia guess being the "
            "URDF with masses x1.2 and inertias x0.8, as a CAD model's would be off. Three "
            "targets with Table II's nonlinear time scales, inside the joint limits, are "
            "composed from them. CTM estimates the model's physical parameters from the same "
            f"basis-motion logs by least squares (rank {m['ctm_rank']}). With exact basis "
            "torques, composition reproduces the targets' exact torques to "
            f"{m['exact_composition_error']:.1e} of peak."
        )
    else:
        heading = "## Beyond the paper: three joints under gravity, on MuJoCo"
        setup = (
            f"The same pipeline on the shipped `{m['model']}`: three hinges in a vertical "
            "plane, gravity on every joint, MuJoCo's damping, dry friction (frictionloss) and "
            "rotor inertia (armature), with encoder quantisation, velocity noise and friction "
            "drift. The structure comes from the MJCF's kinematics alone (rigid-body regressor "
            f"with rotor-inertia, viscous and Coulomb columns and gravity: {m['n_unknowns']} "
            f"unknowns, so nine motions at least); {m['basis_motions']} basis motions "
            "(`src/bmc/data/planar3_basis.toml`) are learned by ILC and three targets with "
            "Table II's nonlinear time scales are composed from them. CTM estimates the model's "
            "physical parameters from the same basis-motion logs by least squares (rank "
            f"{m['ctm_rank']}). With exact basis torques (frictionloss off), composition "
            f"reproduces the targets' exact torques to {m['exact_composition_error']:.1e} of "
            "peak."
        )
    comparison = (
        comparison_sentence(cases, "BMC", "CTM")
        + f" BMC's error is at most {worst_ratio(cases, 'BMC', 'ILC'):#.3g}x ILC's on the "
        "target; robust composition cuts the worst case's velocity RMS error "
        f"{gain:.3g}-fold against the plain solve (cond B(t) up to "
        f"{m['max_condition_B']:.0f}). The predicted 90 % band covers the difference to ILC's "
        f"torque at {coverage:.3f} of samples or more."
    )
    if name in ROBOT_TITLES:
        median = {k: float(np.median([c[k]["vel_rms"] for c in cases.values()])) for k in methods}
        comparison += (
            f" Over the targets, the median velocity RMS error is {median['BMC']:.3g} rad/s "
            f"with BMC, {median['CTM']:.3g} with CTM, {median['ILC']:.3g} with ILC on the "
            f"target and {median['PD']:.3g} with PD alone."
        )
    if m.get("robust_weight_edge") == "top":
        comparison += (
            " Cross-validation chose the largest robust weight "
            f"({m['robust_weight']:.3g} N·m): here p(t) is eq. (22)'s form with constants "
            "fitted to the basis torques — a parametric fit of the same structure, which is "
            "why BMC and CTM come this close."
        )
    blocks = [
        heading,
        setup,
        comparison,
        method_table(cases, methods),
    ]
    blocks += [
        markdown_figure(f"{figures}/{stem}.png", caption) for stem, caption in _figures(name)
    ]
    return "\n\n".join(blocks)
