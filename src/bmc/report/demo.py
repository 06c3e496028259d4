"""The demo's report: its sections, tables and figures from the demo's results."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np

from bmc.report.document import write_document
from bmc.report.figures import (
    plot_bands,
    plot_conditioning,
    plot_error_norms,
    plot_learning_curves,
    plot_torque_split,
    plot_tracking,
)

__all__ = ["FIGURE_CONDITION", "comparison_sentence", "write_demo_report"]


#: The condition whose runs Figs. 5-7 show: every effect on, as on a real arm.
FIGURE_CONDITION = "realistic"


def _ratio_phrase(a: float, b: float) -> str:
    # "#": keep trailing zeros, so a near tie reads 1.00x rather than a bare 1x.
    return f"{b / a:#.3g}x lower" if a < b else f"{a / b:#.3g}x higher"


def comparison_sentence(cases: Mapping, method: str, baseline: str, key: str = "vel_rms") -> str:
    """One plain sentence: in which cases ``method`` beats ``baseline`` and by how much.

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
    str
    """
    wins = [c for c, row in cases.items() if row[method][key] < row[baseline][key]]
    parts = [
        f"case {c}: {_ratio_phrase(row[method][key], row[baseline][key])}"
        for c, row in cases.items()
    ]
    return (
        f"{method} beats {baseline} in {len(wins)} of {len(cases)} cases "
        f"({method}'s {key} against {baseline}'s — " + "; ".join(parts) + ")."
    )


def _worst(cases: Mapping, method: str, key: str = "vel_rms") -> float:
    return max(row[method][key] for row in cases.values())


def _velocity_table(cases: Mapping, methods: Sequence[str], key: str = "vel_rms") -> tuple:
    """Header and rows of a per-case error table, the best method of each case in bold."""
    rows = []
    for case, row in cases.items():
        best = min(row[k][key] for k in methods)
        rows.append(
            [case]
            + [
                f"**{row[k][key]:.2e}**" if row[k][key] == best else f"{row[k][key]:.2e}"
                for k in methods
            ]
        )
    return ["case", *methods], rows


def _arm_section(arm, figs: Path) -> tuple[list, list[Path]]:
    """The report's blocks and figures of the three-joint example (:mod:`bmc.experiments.arm`)."""
    m = arm.metrics
    cases = m["cases"]
    methods = list(next(iter(cases.values())))  # in the order the experiment ran them
    written = plot_tracking(
        [(n, run.reference, run.logs["BMC"]) for n, run in arm.cases.items()],
        figs / "arm3_tracking",
        "Three-joint arm under gravity (MuJoCo) — BMC",
    )
    written += plot_error_norms(
        [
            (f"target {n}", run.reference, {k: run.logs[k] for k in methods if k != "PD"})
            for n, run in arm.cases.items()
        ],
        figs / "arm3_error",
        "Three-joint arm — velocity error",
    )
    written += plot_bands(
        [
            (n, run.reference.t, run.logs["BMC"].feedforward - run.logs["ILC"].feedforward,
             run.band)
            for n, run in arm.cases.items()
        ],
        figs / "arm3_band",
        "Three-joint arm — BMC torque minus ILC torque, and the predicted 90 % band",
    )  # fmt: skip
    vs_ilc = max(row["BMC"]["vel_rms"] / row["ILC"]["vel_rms"] for row in cases.values())
    gain = _worst(cases, "BMC_plain") / _worst(cases, "BMC")
    coverage = min(m["band_coverage"].values())
    blocks = [
        ("h2", "Beyond the paper: three joints under gravity, on MuJoCo"),
        (
            "p",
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
            "peak.",
        ),
        (
            "p",
            comparison_sentence(cases, "BMC", "CTM")
            + f" BMC's error is at most {vs_ilc:#.3g}x ILC's on the target; robust "
            f"composition cuts the worst case's velocity RMS error {gain:.3g}-fold against "
            f"the plain solve (cond B(t) up to {m['max_condition_B']:.0f}). The predicted 90 % "
            f"band covers the difference to ILC's torque at {coverage:.3f} of samples or more."
            + (
                " Cross-validation chose the largest robust weight "
                f"({m['robust_weight']:.3g} N·m): here p(t) is eq. (22)'s form with constants "
                "fitted to the basis torques — a parametric fit of the same structure, which is "
                "why BMC and CTM come this close."
                if m.get("robust_weight_edge") == "top"
                else ""
            ),
        ),
        ("table", _velocity_table(cases, methods)),
    ]
    for path, caption in (
        ("arm3_tracking", "Three-joint arm: angles and velocities with BMC (wide: desired)."),
        ("arm3_error", "Three-joint arm: velocity error norm per method."),
        ("arm3_band", "Three-joint arm: BMC's torque minus ILC's, inside the predicted band."),
    ):
        blocks.append(("figure", (figs / f"{path}.png", caption)))
    return blocks, written


def write_demo_report(result, out: str | os.PathLike, arm=None) -> list[Path]:
    """Figures (PNG + SVG) and the report (Markdown + HTML) of :func:`bmc.experiments.demo.run`.

    Parameters
    ----------
    result : bmc.experiments.demo.DemoResult
        The demo's result.
    out : path-like
        Output folder; figures go to ``out/figures``.
    arm : bmc.experiments.arm.ArmResult, optional
        The three-joint example's result, reported in its own section.

    Returns
    -------
    list of pathlib.Path
        Every file written.
    """
    out = Path(out)
    figs = out / "figures"
    conds = result.conditions
    metrics = result.metrics["conditions"]
    shown = FIGURE_CONDITION if FIGURE_CONDITION in conds else next(iter(conds))
    c = conds[shown]
    order = (
        "BMC_plain", "BMC", "BMC_designed", "BMC_designed_rotor", "CTM", "ILC", "PD", "oracle"
    )  # fmt: skip
    present = next(iter(next(iter(metrics.values()))["cases"].values()))
    methods = [m for m in order if m in present]
    written: list[Path] = []

    def bmc_runs(names):
        return [(n, c.cases[n].reference, c.cases[n].logs["BMC"]) for n in names if n in c.cases]

    written += plot_tracking(
        bmc_runs(("1", "2", "3")), figs / "fig5_cases123", f"Fig. 5 — BMC, Cases 1–3 ({shown})"
    )
    if "1" in c.cases:
        written += plot_torque_split(
            c.cases["1"].logs["BMC"], figs / "fig6_case1_torque", f"Fig. 6 — BMC, Case 1 ({shown})"
        )
    written += plot_tracking(
        bmc_runs(("4", "5")), figs / "fig7_cases45", f"Fig. 7 — BMC, Cases 4–5 ({shown})"
    )
    fig8 = [m for m in ("BMC_plain", "BMC", "BMC_designed", "CTM", "ILC") if m in methods]
    panels = [
        (name, res.cases["4"].reference, {m: res.cases["4"].logs[m] for m in fig8})
        for name, res in conds.items()
        if "4" in res.cases
    ]
    written += plot_error_norms(
        panels, figs / "fig8_case4_error", "Fig. 8 — Case 4, velocity error"
    )
    bands = [
        (
            n,
            run.reference.t,
            run.logs["BMC"].feedforward - run.logs["ILC"].feedforward,
            run.band,
        )
        for n, run in c.cases.items()
    ]
    written += plot_bands(
        bands, figs / "band", f"BMC torque minus ILC torque, and the predicted 90 % band ({shown})"
    )
    written += plot_conditioning(
        {"Table I basis": c.table, "designed basis": c.designed.table}, figs / "condition_number"
    )
    written += plot_learning_curves(
        {n: r.record for n, r in c.basis_learning.items()}, figs / "learning_curves"
    )

    blocks: list[tuple[str, object]] = [
        (
            "p",
            "The paper's experiment (Sekimoto, Kawamura et al., Section IV) in simulation on the "
            "embedded PA-10-like arm. The four Table I basis motions are learned by ILC; the five "
            "Table II targets are composed from them by eq. (27), with the plain solve of "
            "eq. (26) (**BMC_plain**, the paper's method as written) and with robust composition "
            "(**BMC**: p(t) regularised toward eq. (22)'s constant-coefficient form, its weight "
            "chosen by leave-one-motion-out cross-validation, near-rest instants faded). They are "
            "compared with the computed-torque method (**CTM**, eq. 5 with constants identified "
            "from the same basis trials), ILC learned on each target (**ILC**), PD feedback alone "
            "(**PD**), and the plant's own inverse dynamics (**oracle**, simulation only). Every "
            "method runs the same evaluation trial (same noise and friction drift). Errors are "
            "on the true joint states over the whole motion, both joints together, in rad and "
            "rad/s.",
        ),
        (
            "p",
            f"With exact basis torques, composition reproduces every target's exact torque to "
            f"{result.exact_error:.1e} of its peak: what follows is due to the learned data, "
            "not to the arithmetic.",
        ),
    ]
    # A MuJoCo condition is the one whose dynamics bmc did not write: say what differs.
    for name, m in metrics.items():
        if m.get("plant") == "mujoco":
            blocks.append(
                (
                    "p",
                    f"**{name}** runs the same pipeline on MuJoCo with the MJCF "
                    f"`{Path(m['model']).name}` (its damping, frictionloss and armature kept), no "
                    "noise: dynamics bmc did not write. Coulomb friction is MuJoCo's dry-friction "
                    "constraint, not ρ sgn(q̇), and rotor inertia is armature on the diagonal of H "
                    "(in the shipped model on both joints, so joint 2's breaks eq. (4)'s structure "
                    "as in the rotor condition); the oracle is MuJoCo's own inverse dynamics "
                    "(mj_inverse).",
                )
            )
    blocks.append(("h2", "Summary, per condition"))
    for name, m in metrics.items():
        cases = m["cases"]
        gain = _worst(cases, "BMC_plain") / _worst(cases, "BMC")
        vs_ilc = max(row["BMC"]["vel_rms"] / row["ILC"]["vel_rms"] for row in cases.values())
        text = (
            f"**{name}**: " + comparison_sentence(cases, "BMC", "CTM") + " Robust composition "
            f"cuts the worst case's velocity RMS error {gain:.3g}-fold against BMC_plain "
            f"({_worst(cases, 'BMC_plain'):.2e} → {_worst(cases, 'BMC'):.2e} rad/s); BMC is "
            f"within {vs_ilc:.2g}x of ILC on the target in every case. "
            + comparison_sentence(cases, "BMC_plain", "CTM")
        )
        if "BMC_designed" in methods:
            designed = max(
                row["BMC_designed"]["vel_rms"] / row["ILC"]["vel_rms"] for row in cases.values()
            )
            text += (
                f" From the designed basis, robust composition is within {designed:.2g}x of "
                "ILC in every case; " + comparison_sentence(cases, "BMC_designed", "BMC")
            )
        blocks.append(("p", text))
    structure_broken = [n for n in metrics if n in ("rotor", "realistic") or "mujoco" in n]
    if structure_broken:
        costs = []
        for n in structure_broken:
            cases = metrics[n]["cases"]
            ratio = max(row["BMC"]["vel_rms"] / row["oracle"]["vel_rms"] for row in cases.values())
            text = f"{n}: BMC's worst case is {ratio:.2g}x the oracle's error"
            if "BMC_designed_rotor" in methods:
                worst = {
                    k: max(row[k]["vel_rms"] / row["ILC"]["vel_rms"] for row in cases.values())
                    for k in ("BMC", "BMC_designed_rotor")
                }
                text += (
                    f", at most {worst['BMC']:#.3g}x ILC's; with rotor-inertia columns "
                    f"(BMC_designed_rotor) at most {worst['BMC_designed_rotor']:#.3g}x ILC's"
                )
            costs.append(text)
        blocks.append(
            (
                "p",
                "Where the paper's structure is wrong (joint 2's rotor inertia adds to H22 alone, "
                "which eq. (4) cannot express), both BMC and CTM are biased: "
                + "; ".join(costs)
                + ". BMC_designed_rotor composes under the structure derived from the arm's "
                "kinematics, which has a column for joint 2's rotor inertia (11 unknowns), from "
                "seven basis motions `bmc design` chose for that structure "
                "(`src/bmc/data/design_envelope_rotor.toml`).",
            )
        )
    if "BMC_designed" in methods:
        blocks.append(("h2", "The designed basis"))
        blocks.append(
            (
                "p",
                "`bmc design` chose four basis motions inside an envelope around the Table II "
                "targets (`src/bmc/data/design_envelope.toml`) to minimise the worst-case gain "
                "from basis-torque error to composed torque of the plain solve. Its cond B(t) is "
                f"{c.designed.table.condition.min():.0f}–{c.designed.table.condition.max():.0f} "
                f"against Table I's {c.table.condition.min():.0f}–{c.table.condition.max():.0f}. "
                "The objective assumes every basis torque is learned equally well; the designed "
                "motions are slower and smaller, and learn less well under Stribeck friction and "
                "noise, so the tables below are the measure of what the design buys once robust "
                "composition has taken the conditioning's sting out.",
            )
        )
    blocks.append(("h2", "Where plain composition fails"))
    blocks.append(
        (
            "p",
            "The plain solve of eq. (26) has cond B(t) "
            f"{c.table.condition.min():.0f}–{c.table.condition.max():.0f} ({shown}) at every "
            "instant, so the learned basis torques' errors (the Q-filter's rounding of the Coulomb "
            "step where the arm starts and stops, the residue of learning, noise) reach the "
            "composed torque amplified. The difference to the torque ILC learned on the same "
            "target, with both solves:",
        )
    )
    rows = []
    for n, run in c.cases.items():
        row = [n]
        for method in ("BMC_plain", "BMC"):
            diff = np.linalg.norm(run.logs[method].feedforward - c.target_learning[n].tau, axis=1)
            tail = int(0.9 * diff.size)
            row += [
                f"{np.sqrt(np.mean(diff[:tail] ** 2)):.3g}",
                f"{np.sqrt(np.mean(diff[tail:] ** 2)):.3g}",
            ]
        rows.append(row)
    header = [
        "case",
        "plain: RMS first 90 % [N·m]",
        "plain: RMS last 10 % [N·m]",
        "robust: RMS first 90 % [N·m]",
        "robust: RMS last 10 % [N·m]",
    ]
    blocks.append(("table", (header, rows)))
    blocks.append(("h2", "Predicted band"))
    blocks.append(
        (
            "p",
            "Before a composed torque is run, bmc predicts a band for its error from each basis "
            "torque's estimated error (what the learning law would still correct in its last "
            "trial) and from the leave-one-motion-out residuals. Below, the fraction of samples "
            "where the difference between BMC's torque and the torque ILC learned on the target "
            "lies inside the 90 % band (widened by ILC's own estimated error, since that "
            "reference is learned too).",
        )
    )
    case_names = list(next(iter(metrics.values()))["band_coverage"])
    rows = [[n] + [f"{m['band_coverage'][k]:.3f}" for k in case_names] for n, m in metrics.items()]
    blocks.append(("table", (["condition", *[f"case {k}" for k in case_names]], rows)))
    for key, label in (
        ("vel_rms", "velocity RMS error [rad/s]"),
        ("pos_rms", "angle RMS error [rad]"),
    ):
        blocks.append(("h2", f"{label[0].upper()}{label[1:]}, per condition"))
        for name, m in metrics.items():
            blocks += [("h3", name), ("table", _velocity_table(m["cases"], methods, key))]
    blocks.append(("h2", "CTM's identified constants, and the robust weight"))
    names = list(next(iter(metrics.values()))["identification"])
    rows = [
        [n] + [f"{m['identification'][k]:.4g}" for k in names] + [f"{m['robust_weight']:.3g}"]
        for n, m in metrics.items()
    ]
    blocks.append(("table", (["condition", *names, "λ [N·m]"], rows)))
    blocks.append(("h2", f"Figures ({shown} condition unless stated)"))
    for path, caption in (
        (
            "fig5_cases123",
            "Fig. 5: joint angles and velocities with BMC, Cases 1–3 (wide: desired).",
        ),
        ("fig6_case1_torque", "Fig. 6: feedforward and feedback torque with BMC, Case 1."),
        ("fig7_cases45", "Fig. 7: joint angles and velocities with BMC, Cases 4–5."),
        ("fig8_case4_error", "Fig. 8: velocity error norm in Case 4, every condition."),
        ("band", "BMC's torque minus ILC's, inside the predicted 90 % band."),
        ("condition_number", "Condition number of B(t) of the learned Table I basis."),
        ("learning_curves", "ILC learning curves of the basis motions."),
    ):
        png = figs / f"{path}.png"
        if png.exists():
            blocks.append(("figure", (png, caption)))
    if arm is not None:
        arm_blocks, arm_figures = _arm_section(arm, figs)
        blocks += arm_blocks
        written += arm_figures
    written += write_document(
        out, "report", "bmc demo: the paper's experiment in simulation", blocks
    )
    return written
