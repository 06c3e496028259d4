"""Figures and reports. The only module that imports matplotlib (with the headless Agg backend)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from bmc.compose import Composition, PTable

__all__ = ["plot_compositions", "plot_learning_curves", "save_figure"]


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
    plt.close(fig)
    return written


def plot_compositions(
    table: PTable,
    compositions: Sequence[Composition],
    references: Sequence[np.ndarray],
    path: str | os.PathLike,
) -> list[Path]:
    """Composed torques against reference torques per target, and ``cond B(t)`` of the basis.

    Parameters
    ----------
    table : PTable
        The p-table the torques were composed from.
    compositions : sequence of Composition
        Composed torques.
    references : sequence of numpy.ndarray, each shape (M, n_joints)
        Reference torque for each composition (exact or learned), N·m.
    path : path-like
        Destination without extension.

    Returns
    -------
    list of pathlib.Path
    """
    n = len(compositions)
    fig, axes = plt.subplots(n + 1, 1, figsize=(8, 2.2 * (n + 1)), constrained_layout=True)
    for ax, comp, ref in zip(axes, compositions, references, strict=False):
        for j in range(comp.tau.shape[1]):
            ax.plot(
                comp.t, ref[:, j], color=f"C{j}", lw=3, alpha=0.35, label=f"joint {j + 1} reference"
            )
            ax.plot(comp.t, comp.tau[:, j], color=f"C{j}", lw=1, label=f"joint {j + 1} composed")
        ax.set_ylabel("torque [N·m]")
        ax.set_title(f"target {comp.target.name}", fontsize=9, loc="left")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4)
    axes[n - 1].set_xlabel("real time [s]")
    ax = axes[n]
    ax.semilogy(table.t, table.condition, color="k")
    ax.set_xlabel("primitive time t [s]")
    ax.set_ylabel("cond B(t)")
    ax.grid(alpha=0.3, which="both")
    return save_figure(fig, path)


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
