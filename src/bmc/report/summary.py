"""The demo report's prose: what was run, what the structure buys and the designed basis.

Each section is built from the ``metrics.json`` document's ``conditions`` (``{condition: {"plant",
"model", "cases": {case: {method: {metric: value}}}, ...}}``) and returned as Markdown.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from bmc.report.document import markdown_text
from bmc.report.overview import beats

__all__ = [
    "comparison_sentence",
    "designed_basis_section",
    "introduction",
    "summary_section",
    "worst_error",
    "worst_ratio",
]

# Conditions whose plant breaks eq. (4)'s structure (joint 2's rotor inertia on H22 alone).
_STRUCTURE_BROKEN = ("rotor", "realistic")

_INTRODUCTION = (
    "The paper's experiment (Sekimoto, Kawamura et al., Section IV) in simulation on the "
    "embedded PA-10-like arm. The four Table I basis motions are learned by ILC; the five "
    "Table II targets are composed from them by eq. (27), with the plain solve of "
    "eq. (26) (**BMC_plain**, the paper's method as written) and with robust composition "
    "(**BMC**: p(t) regularised toward eq. (22)'s constant-coefficient form, its weight "
    "chosen by leave-one-motion-out cross-validation, near-rest instants faded). They are "
    "compared with the computed-torque method (**CTM**, eq. 5 with constants identified "
    "from the same basis trials), ILC learned on each target (**ILC**), PD feedback alone "
    "(**PD**), and the plant's own inverse dynamics where each held torque acts, at "
    "mid-period (**oracle**, simulation only; **oracle_instants** is the same at the control "
    "instants, which the 1 ms hold delays by half a period). Every "
    "method runs the same evaluation trial (same noise and friction drift). Errors are "
    "on the true joint states over the whole motion, both joints together, in rad and "
    "rad/s."
)


def comparison_sentence(cases: Mapping, method: str, baseline: str, *, key: str = "vel_rms") -> str:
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
    wins = beats(cases, method, baseline, key=key)
    parts = [
        f"case {markdown_text(c)}: {_ratio_phrase(row[method][key], row[baseline][key])}"
        for c, row in cases.items()
    ]
    return (
        f"{method} beats {baseline} in {wins} of {len(cases)} cases "
        f"({method}'s {key} against {baseline}'s — " + "; ".join(parts) + ")."
    )


def worst_error(cases: Mapping, method: str, key: str = "vel_rms") -> float:
    """The largest error of ``method`` over the cases.

    Parameters
    ----------
    cases : mapping
        ``{case: {method: {metric: value}}}`` as in ``metrics.json``.
    method : str
        Method.
    key : str, optional
        Metric.

    Returns
    -------
    float
    """
    return max(row[method][key] for row in cases.values())


def worst_ratio(cases: Mapping, method: str, reference: str, *, key: str = "vel_rms") -> float:
    """The largest ratio, over the cases, of ``method``'s error to ``reference``'s.

    Parameters
    ----------
    cases : mapping
        ``{case: {method: {metric: value}}}`` as in ``metrics.json``.
    method, reference : str
        Methods compared.
    key : str, optional
        Metric.

    Returns
    -------
    float
    """
    return max(row[method][key] / row[reference][key] for row in cases.values())


def introduction(conditions: Mapping, exact_error: float) -> str:
    """What the demo ran, what composition itself contributes, and how a MuJoCo plant differs.

    Parameters
    ----------
    conditions : mapping
        ``metrics.json``'s ``conditions``.
    exact_error : float
        Largest error, relative to peak, of the targets composed from exact basis torques.

    Returns
    -------
    str
        Markdown.
    """
    paragraphs = [
        _INTRODUCTION,
        f"With exact basis torques, composition reproduces every target's exact torque to "
        f"{exact_error:.1e} of its peak: what follows is due to the learned data, not to the "
        "arithmetic.",
    ]
    # A MuJoCo condition is the one whose dynamics bmc did not write: say what differs.
    paragraphs += [
        _mujoco_paragraph(name, m["model"])
        for name, m in conditions.items()
        if m.get("plant") == "mujoco"
    ]
    return "\n\n".join(paragraphs)


def summary_section(conditions: Mapping, methods: Sequence[str]) -> str:
    """What the structure buys: against a model with none, and where the paper's is wrong.

    Parameters
    ----------
    conditions : mapping
        ``metrics.json``'s ``conditions``.
    methods : sequence of str
        The methods every case ran.

    Returns
    -------
    str
        Markdown; empty when the demo ran neither ``GP`` nor a condition that breaks eq. (4).
    """
    blocks = []
    if "GP" in methods:
        blocks.append(_learned_dynamics_paragraph(conditions))
    broken = [n for n in conditions if n in _STRUCTURE_BROKEN or "mujoco" in n]
    if broken:
        blocks.append(_structure_paragraph({n: conditions[n]["cases"] for n in broken}, methods))
    return "\n\n".join(["## What the structure buys", *blocks]) if blocks else ""


def designed_basis_section(designed_condition: np.ndarray, basis_condition: np.ndarray) -> str:
    """What ``bmc design`` chose, and its conditioning against Table I's.

    Parameters
    ----------
    designed_condition, basis_condition : numpy.ndarray, shape (N,)
        ``cond B(t)`` of the designed basis and of the Table I basis.

    Returns
    -------
    str
        Markdown.
    """
    return (
        "## The designed basis\n\n"
        "`bmc design` chose four basis motions inside an envelope around the Table II "
        "targets (`src/bmc/data/design_envelope.toml`) to minimise the worst-case gain "
        "from basis-torque error to composed torque of the plain solve. Its cond B(t) is "
        f"{designed_condition.min():.0f}–{designed_condition.max():.0f} "
        f"against Table I's {basis_condition.min():.0f}–{basis_condition.max():.0f}. "
        "The objective assumes every basis torque is learned equally well; the designed "
        "motions are slower and smaller, and learn less well under Stribeck friction and "
        "noise, so the tables below are the measure of what the design buys once robust "
        "composition has taken the conditioning's sting out."
    )


def _ratio_phrase(a: float, b: float) -> str:
    # "#": keep trailing zeros, so a near tie reads 1.00x rather than a bare 1x.
    return f"{b / a:#.3g}x lower" if a < b else f"{a / b:#.3g}x higher"


def _mujoco_paragraph(name: str, model: str) -> str:
    return (
        f"**{markdown_text(name)}** runs the same pipeline on MuJoCo with the MJCF "
        f"`{Path(model).name}` (its damping, frictionloss and armature kept), no "
        "noise: dynamics bmc did not write. Coulomb friction is MuJoCo's dry-friction "
        "constraint, not ρ sgn(q̇), and rotor inertia is armature on the diagonal of H "
        "(in the shipped model on both joints, so joint 2's breaks eq. (4)'s structure "
        "as in the rotor condition); the oracle is MuJoCo's own inverse dynamics "
        "(mj_inverse)."
    )


def _learned_dynamics_paragraph(conditions: Mapping) -> str:
    rows = [row for m in conditions.values() for row in m["cases"].values()]
    gp = np.array([row["GP"]["vel_rms"] for row in rows])
    bmc = np.array([row["BMC"]["vel_rms"] for row in rows])
    ratio = gp / bmc
    text = (
        "**GP**, a learned inverse-dynamics model with no structure (Gaussian-process "
        "regression from (q, q̇, q̈) to torque), is fitted to BMC's own data: the Table I basis "
        "motions' references and learned torques. In this run (one seed) it tracks the targets "
        f"at {gp.min():.2g}–{gp.max():.2g} rad/s against BMC's {bmc.min():.2g}–{bmc.max():.2g} "
        f"rad/s over every condition and case: {ratio.min():.3g}–{ratio.max():.3g}x BMC's error"
    )
    if all("PD" in row for row in rows):
        pd = np.array([row["PD"]["vel_rms"] for row in rows])
        text += f", and worse than PD alone in {int(np.sum(gp > pd))} of {gp.size} cases"
    if ratio.min() > 1.0:
        return text + (
            ". Four basis motions sample a thin set of states; our reading is that a model "
            "without structure fits those states and not the targets', where composition, "
            "which uses that every motion of the class shares one primitive (eq. 27), reaches."
        )
    return text + f"; it beats BMC in {int(np.sum(ratio < 1.0))} of {gp.size} cases."


def _structure_paragraph(broken: Mapping[str, Mapping], methods: Sequence[str]) -> str:
    costs = []
    for name, cases in broken.items():
        text = (
            f"{markdown_text(name)}: BMC's worst case is "
            f"{worst_ratio(cases, 'BMC', 'oracle'):.2g}x the oracle's error"
        )
        if "BMC_designed_rotor" in methods:
            text += (
                f", at most {worst_ratio(cases, 'BMC', 'ILC'):#.3g}x ILC's; with rotor-inertia "
                "columns (BMC_designed_rotor) at most "
                f"{worst_ratio(cases, 'BMC_designed_rotor', 'ILC'):#.3g}x ILC's"
            )
        costs.append(text)
    return (
        "Where the paper's structure is wrong (joint 2's rotor inertia adds to H22 alone, "
        "which eq. (4) cannot express), both BMC and CTM are biased: "
        + "; ".join(costs)
        + ". BMC_designed_rotor composes under the structure derived from the arm's "
        "kinematics, which has a column for joint 2's rotor inertia (11 unknowns), from "
        "seven basis motions `bmc design` chose for that structure "
        "(`src/bmc/data/design_envelope_rotor.toml`)."
    )
