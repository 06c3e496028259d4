"""Figures and reports. The only module that imports matplotlib (with the headless Agg backend)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from bmc.compose import PTable

__all__ = [
    "comparison_sentence",
    "markdown_table",
    "plot_bands",
    "plot_conditioning",
    "plot_error_norms",
    "plot_learning_curves",
    "plot_torque_split",
    "plot_tracking",
    "save_figure",
    "write_demo_report",
    "write_document",
]


def save_figure(fig, path: str | os.PathLike) -> list[Path]:
    """Save ``fig`` as PNG and SVG beside each other, atomically, and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : path-like
        Destination without extension.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for ext in ("png", "svg"):
        final = path.with_suffix(f".{ext}")
        tmp = final.with_name(f".{final.name}.tmp")
        fig.savefig(tmp, format=ext, dpi=120)
        os.replace(tmp, final)
        written.append(final)
        # The first save laid the figure out; keep that layout for the second instead of
        # solving it again (a constrained layout costs as much as drawing).
        fig.set_layout_engine("none")
    plt.close(fig)
    return written


def plot_learning_curves(
    records: Mapping[str, Sequence],
    path: str | os.PathLike,
    floors: Mapping[str, Sequence[float]] | None = None,
) -> list[Path]:
    """RMS velocity error per trial and joint for each learned motion, on a log scale.

    Parameters
    ----------
    records : mapping of str to sequence of bmc.ilc.TrialErrors
        Per motion name, the error record of its trials.
    path : path-like
        Destination without extension.
    floors : mapping of str to sequence of float, optional
        Per motion name, the oracle's RMS velocity error per joint, rad/s, drawn as dashed lines.

    Returns
    -------
    list of pathlib.Path
    """
    n = len(records)
    fig, axes = plt.subplots(
        1, n, figsize=(3.2 * n, 3.0), sharey=True, constrained_layout=True, squeeze=False
    )
    for ax, (name, record) in zip(axes[0], records.items(), strict=True):
        trials = [r.trial for r in record]
        for j in range(len(record[0].qd_rms)):
            ax.semilogy(
                trials, [r.qd_rms[j] for r in record], "o-", ms=2, lw=1, color=f"C{j}",
                label=f"joint {j + 1} measured",
            )  # fmt: skip
            if record[0].qd_true_rms is not None:
                ax.semilogy(
                    trials, [r.qd_true_rms[j] for r in record], lw=1, alpha=0.5, color=f"C{j}",
                    ls=":", label=f"joint {j + 1} true",
                )  # fmt: skip
            if floors and name in floors:
                ax.axhline(floors[name][j], color=f"C{j}", ls="--", lw=0.8, label="oracle")
        backoffs = [r.trial for r in record if "back off" in r.event]
        for k in backoffs:
            ax.axvline(k, color="0.6", lw=0.6)
        ax.set_title(f"motion {name}", fontsize=9, loc="left")
        ax.set_xlabel("trial")
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("RMS velocity error [rad/s]")
    axes[0, 0].legend(fontsize=6)
    return save_figure(fig, path)


# ---------------------------------------------------------------------------------------------
# The demo's figures (the paper's Figs. 5-8) and its report.

#: Line style of each method in comparison figures.
METHOD_STYLE = {
    "BMC_plain": {"color": "C9", "ls": "--"},
    "BMC": {"color": "C0"},
    "BMC_designed": {"color": "C4"},
    "CTM": {"color": "C3"},
    "ILC": {"color": "C2"},
    "PD": {"color": "C7"},
    "oracle": {"color": "k", "ls": ":"},
}


def _thin(n: int) -> slice:
    # About 1,000 points a line: the figures' panels are narrower than that in pixels, and drawing
    # every 1 kHz sample made the report's figures take longer than the experiment.
    return slice(None, None, max(1, -(-n // 1000)))


def plot_tracking(runs: Sequence[tuple], path: str | os.PathLike, title: str) -> list[Path]:
    """Figs. 5 and 7: joint angles and velocities against the desired ones, a column per case.

    Parameters
    ----------
    runs : sequence of (str, Reference, TrialLog)
        Case name, its reference and the trial to show.
    path : path-like
        Destination without extension.
    title : str
        Figure title.

    Returns
    -------
    list of pathlib.Path
    """
    n = len(runs)
    fig, axes = plt.subplots(2, n, figsize=(3.4 * n, 5.0), constrained_layout=True, squeeze=False)
    for col, (case, ref, log) in enumerate(runs):
        for j in range(ref.q.shape[1]):
            kw = {"color": f"C{j}"}
            k = _thin(ref.t.size)
            axes[0, col].plot(ref.t[k], np.rad2deg(ref.q[k, j]), lw=4, alpha=0.25, **kw)
            axes[0, col].plot(
                log.t[k], np.rad2deg(log.q_true[k, j]), lw=1, label=f"joint {j + 1}", **kw
            )
            axes[1, col].plot(ref.t[k], ref.qd[k, j], lw=4, alpha=0.25, **kw)
            axes[1, col].plot(log.t[k], log.qd_true[k, j], lw=1, **kw)
        axes[0, col].set_title(f"Case {case}", fontsize=9)
        axes[1, col].set_xlabel("time [s]")
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("angle [deg]")
    axes[1, 0].set_ylabel("velocity [rad/s]")
    axes[0, 0].legend(fontsize=7, title="wide: desired", title_fontsize=7)
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def plot_torque_split(log, path: str | os.PathLike, title: str) -> list[Path]:
    """Fig. 6: the feedforward and feedback parts of the torque of one trial, per joint.

    Parameters
    ----------
    log : TrialLog
        The trial.
    path : path-like
        Destination without extension.
    title : str
        Figure title.

    Returns
    -------
    list of pathlib.Path
    """
    nj = log.feedforward.shape[1]
    fig, axes = plt.subplots(nj, 1, figsize=(7, 2.3 * nj), constrained_layout=True, sharex=True)
    for j, ax in enumerate(axes):
        k = _thin(log.t.size)
        ax.plot(log.t[k], log.feedforward[k, j], color="C0", label="feedforward")
        ax.plot(log.t[k], log.feedback[k, j], color="C3", label="feedback")
        ax.set_ylabel(f"joint {j + 1} [N·m]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def plot_error_norms(
    panels: Sequence[tuple], path: str | os.PathLike, title: str, log_scale: bool = True
) -> list[Path]:
    """Fig. 8: the norm of the velocity error over time, a line per method, a panel per condition.

    Parameters
    ----------
    panels : sequence of (str, Reference, dict of str to TrialLog)
        Panel title, the reference, and method name to trial.
    path : path-like
        Destination without extension.
    title : str
        Figure title.
    log_scale : bool, optional
        Logarithmic error axis.

    Returns
    -------
    list of pathlib.Path
    """
    n = len(panels)
    fig, axes = plt.subplots(1, n, figsize=(3.3 * n, 3.0), constrained_layout=True, squeeze=False)
    for ax, (name, ref, logs) in zip(axes[0], panels, strict=True):
        for method, log in logs.items():
            err = np.linalg.norm(log.qd_true - ref.qd, axis=1)
            k = _thin(err.size)
            ax.plot(log.t[k], err[k], lw=1, label=method, **METHOD_STYLE.get(method, {}))
        if log_scale:
            ax.set_yscale("log")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("|velocity error| [rad/s]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def plot_conditioning(tables: Mapping[str, PTable], path: str | os.PathLike) -> list[Path]:
    """``cond B(t)`` over primitive time, a line per basis set.

    Parameters
    ----------
    tables : mapping of str to PTable
        Label to p-table.
    path : path-like
        Destination without extension.

    Returns
    -------
    list of pathlib.Path
    """
    fig, ax = plt.subplots(figsize=(6, 3), constrained_layout=True)
    for label, table in tables.items():
        ax.semilogy(table.t, table.condition, lw=1, label=label)
    ax.set_xlabel("primitive time t [s]")
    ax.set_ylabel("cond B(t)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def plot_bands(runs: Sequence[tuple], path: str | os.PathLike, title: str) -> list[Path]:
    """A composed torque's difference to a reference torque, inside its predicted band.

    Parameters
    ----------
    runs : sequence of (str, numpy.ndarray, numpy.ndarray, numpy.ndarray)
        Case name, time (M,) s, the difference (M, n_joints) N·m and the band's half-width
        (M, n_joints) N·m.
    path : path-like
        Destination without extension.
    title : str
        Figure title.

    Returns
    -------
    list of pathlib.Path
    """
    n = len(runs)
    nj = runs[0][2].shape[1]
    fig, axes = plt.subplots(
        nj, n, figsize=(3.3 * n, 2.4 * nj), constrained_layout=True, squeeze=False, sharex="col"
    )
    for col, (case, t, diff, half) in enumerate(runs):
        for j in range(nj):
            ax = axes[j, col]
            k = _thin(t.size)
            ax.fill_between(
                t[k], -half[k, j], half[k, j], color="C0", alpha=0.25, lw=0, label="band"
            )
            ax.plot(t[k], diff[k, j], color="k", lw=0.8, label="difference")
            ax.grid(alpha=0.3)
            if col == 0:
                ax.set_ylabel(f"joint {j + 1} [N·m]")
        axes[0, col].set_title(f"Case {case}", fontsize=9)
        axes[-1, col].set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A Markdown table.

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : sequence of sequence of str
        Cells.

    Returns
    -------
    str
    """
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def _inline_html(text: str) -> str:
    import html
    import re

    out = html.escape(text)
    out = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", out)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", out)


def write_document(
    folder: str | os.PathLike, name: str, title: str, blocks: Sequence[tuple[str, object]]
) -> list[Path]:
    """Write a report as Markdown and as one self-contained HTML page (figures embedded).

    Parameters
    ----------
    folder : path-like
        Output folder; figures are referred to relative to it.
    name : str
        File stem: ``<name>.md`` and ``<name>.html``.
    title : str
        Title.
    blocks : sequence of (str, object)
        ``("h2", text)``, ``("p", text)``, ``("table", (header, rows))`` or ``("figure", (path,
        caption))`` with ``path`` a PNG inside ``folder``. Text may use ``**bold**`` and
        ```code```.

    Returns
    -------
    list of pathlib.Path
        The two files.
    """
    import base64

    from bmc.io import atomic_write

    folder = Path(folder)
    md = [f"# {title}", ""]
    body = [f"<h1>{_inline_html(title)}</h1>"]
    for kind, value in blocks:
        if kind in ("h2", "h3"):
            md += [("## " if kind == "h2" else "### ") + value, ""]
            body.append(f"<{kind}>{_inline_html(value)}</{kind}>")
        elif kind == "p":
            md += [value, ""]
            body.append(f"<p>{_inline_html(value)}</p>")
        elif kind == "table":
            header, rows = value
            md += [markdown_table(header, rows), ""]
            cells = "".join(f"<th>{_inline_html(h)}</th>" for h in header)
            trs = "".join(
                "<tr>" + "".join(f"<td>{_inline_html(c)}</td>" for c in row) + "</tr>"
                for row in rows
            )
            body.append(f"<table><thead><tr>{cells}</tr></thead><tbody>{trs}</tbody></table>")
        elif kind == "figure":
            path, caption = value
            rel = Path(path).relative_to(folder).as_posix()
            md += [f"![{caption}]({rel})", "", f"*{caption}*", ""]
            data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
            body.append(
                f'<figure><img alt="{_inline_html(caption)}" src="data:image/png;base64,{data}">'
                f"<figcaption>{_inline_html(caption)}</figcaption></figure>"
            )
        else:
            raise ValueError(f"write_document: unknown block kind {kind!r}")
    style = (
        "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;"
        "text-align:right}th{background:#eee}img{max-width:100%}figcaption{font-size:90%;color:#555}"
        "code{background:#f3f3f3;padding:0 3px}"
    )
    page = (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{_inline_html(title)}'
        f"</title><style>{style}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n"
    )
    md_path, html_path = folder / f"{name}.md", folder / f"{name}.html"
    atomic_write(md_path, "\n".join(md))
    atomic_write(html_path, page)
    return [md_path, html_path]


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
