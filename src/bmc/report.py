"""Figures and reports. The only module that imports matplotlib (with the headless Agg backend)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from bmc.compose import Composition, PTable

__all__ = ["plot_compositions", "save_figure"]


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
