"""The report's figures: learning curves, tracking, torques, error norms, ``cond B(t)``, bands."""

from __future__ import annotations

import io
import os
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np

from bmc.compose import PTable
from bmc.files.atomic import atomic_write
from bmc.parallel import TaskPool
from bmc.report.document import CONTENT_WIDTH_PX

__all__ = [
    "METHOD_STYLE",
    "MIN_TEXT_PX",
    "REPORT_WIDTH_IN",
    "draw_figures",
    "plot_bands",
    "plot_conditioning",
    "plot_error_norms",
    "plot_learning_curves",
    "plot_torque_split",
    "plot_tracking",
    "save_figure",
    "smallest_text_px",
]

#: Resolution of the PNG files, dots per inch.
DPI = 120

#: Width of every figure, in: the width the HTML report shows it at (its content width), so that a
#: figure is shown at its own size and a font's points are its pixels there (8 pt = 13 px).
REPORT_WIDTH_IN = CONTENT_WIDTH_PX / DPI

#: The smallest text a figure may show, px at the report's width: tick labels and legends read
#: at 10 px, and about half of that (the old Fig. 8's 5 px) does not.
MIN_TEXT_PX = 10.0


def draw_figures(
    jobs: Sequence[tuple[Path, Callable[[], list[Path]]]], *, workers: int = 1
) -> list[Path]:
    """Draw figures several at a time in forked worker processes, and return their files.

    Each job draws one figure and saves it with :func:`save_figure` (``stem.png`` and
    ``stem.svg``); a task is one job (:class:`bmc.parallel.TaskPool`). A figure is built and laid
    out once for both formats: building it once per format spread the load more evenly but cost
    a third more CPU (the demo's report: 2.45 against 2.0 s on two workers).

    Parameters
    ----------
    jobs : sequence of (pathlib.Path, callable)
        The figure's path without extension, and what draws and saves it.
    workers : int, optional
        Worker processes. 1 (the default), or an OS that cannot fork, draws the figures one after
        another in this process: forking is for a caller that knows its process (no threads
        holding locks), such as ``bmc demo``.

    Returns
    -------
    list of pathlib.Path
        The files written, in the jobs' order.
    """
    if workers <= 1:
        return [path for _, draw in jobs for path in draw()]
    with TaskPool(_draw, list(jobs), (), workers) as pool:
        tasks = [pool.submit(i) for i in range(len(jobs))]
        return [path for task in tasks for path in task.result()]


def _draw(jobs: list, index: int) -> list[Path]:
    """One task of :func:`draw_figures`: job ``index``'s figure, both formats."""
    return jobs[index][1]()


def save_figure(fig, path: str | os.PathLike) -> list[Path]:
    """Save ``fig`` as PNG and SVG beside each other, atomically, and close it.

    The figure is laid out once, at the PNG's resolution, and both formats are drawn from that
    layout.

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
    png, svg = path.with_suffix(".png"), path.with_suffix(".svg")
    # Lay the figure out once for both formats, at the resolution the PNG is drawn at (the layout
    # depends on it); a constrained layout costs as much as drawing.
    fig.set_dpi(DPI)
    _decade_ticks(fig)
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)  # what drawing does first; the drawings below then keep it
    fig.set_layout_engine("none")
    try:
        for final in (svg, png):
            buffer = io.BytesIO()
            fig.savefig(buffer, format=final.suffix[1:], dpi=DPI)
            atomic_write(final, buffer.getvalue())
    finally:
        plt.close(fig)
    return [png, svg]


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
    fig, panels = _panel_grid(len(records), 1, 2.6, sharey=True)
    for (ax,), (name, record) in zip(panels, records.items(), strict=True):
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
        backoffs = [r.trial for r in record if r.backed_off]
        for k in backoffs:
            ax.axvline(k, color="0.6", lw=0.6)
        ax.set_title(f"motion {name}", fontsize=9, loc="left", y=_TITLE_Y)
        ax.set_xlabel("trial")
        ax.grid(alpha=0.3, which="both")
    for (ax,) in panels[::_COLUMNS]:
        ax.set_ylabel("RMS velocity error [rad/s]")
    # One legend for the figure, below the panels: inside a panel, six or seven joints' entries
    # left the axes no room (constrained layout gave up).
    handles, labels = panels[0][0].get_legend_handles_labels()
    entries = dict(zip(labels, handles, strict=True))
    fig.legend(
        entries.values(), entries.keys(), loc="outside lower center", fontsize=8, frameon=False,
        ncol=min(4, len(entries)),
    )  # fmt: skip
    return save_figure(fig, path)


# The demo's figures (the paper's Figs. 5-8) and its report.

#: Line style of each method in comparison figures.
METHOD_STYLE = {
    "BMC_plain": {"color": "C9", "ls": "--"},
    "BMC": {"color": "C0"},
    "BMC_designed": {"color": "C4"},
    "BMC_designed_rotor": {"color": "C8"},
    "BMC_friction": {"color": "C1"},
    "CTM": {"color": "C3"},
    "GP": {"color": "C5"},
    "ILC": {"color": "C2"},
    "PD": {"color": "C7"},
    "oracle": {"color": "k", "ls": ":"},
    "oracle_instants": {"color": "0.4", "ls": ":"},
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
    fig, panels = _panel_grid(len(runs), 2, 2.2)
    for (top, bottom), (case, ref, log) in zip(panels, runs, strict=True):
        for j in range(ref.q.shape[1]):
            kw = {"color": f"C{j}"}
            k = _thin(ref.t.size)
            top.plot(ref.t[k], np.rad2deg(ref.q[k, j]), lw=4, alpha=0.25, **kw)
            top.plot(log.t[k], np.rad2deg(log.q_true[k, j]), lw=1, label=f"joint {j + 1}", **kw)
            bottom.plot(ref.t[k], ref.qd[k, j], lw=4, alpha=0.25, **kw)
            bottom.plot(log.t[k], log.qd_true[k, j], lw=1, **kw)
        top.set_title(f"Case {case}", fontsize=9, y=_TITLE_Y)
        bottom.set_xlabel("time [s]")
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
    for top, bottom in panels[::_COLUMNS]:
        top.set_ylabel("angle [deg]")
        bottom.set_ylabel("velocity [rad/s]")
    panels[0][0].legend(fontsize=8, title="wide: desired", title_fontsize=8)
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
    fig, axes = plt.subplots(
        nj, 1, figsize=(REPORT_WIDTH_IN, 2.0 * nj), constrained_layout=True, sharex=True
    )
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
    panels: Sequence[tuple], path: str | os.PathLike, title: str, *, log_scale: bool = True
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
    fig, grid = _panel_grid(len(panels), 1, 2.6)
    for (ax,), (name, ref, logs) in zip(grid, panels, strict=True):
        for method, log in logs.items():
            err = np.linalg.norm(log.qd_true - ref.qd, axis=1)
            k = _thin(err.size)
            ax.plot(log.t[k], err[k], lw=1, label=method, **METHOD_STYLE.get(method, {}))
        if log_scale:
            ax.set_yscale("log")
        ax.set_title(name, fontsize=9, y=_TITLE_Y)
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3, which="both")
    for (ax,) in grid[::_COLUMNS]:
        ax.set_ylabel("|velocity error| [rad/s]")
    grid[0][0].legend(fontsize=8)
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
    fig, ax = plt.subplots(figsize=(REPORT_WIDTH_IN, 3.2), constrained_layout=True)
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
    nj = runs[0][2].shape[1]
    fig, panels = _panel_grid(len(runs), nj, 1.8)
    for col, (axes, (case, t, diff, half)) in enumerate(zip(panels, runs, strict=True)):
        for j in range(nj):
            ax = axes[j]
            k = _thin(t.size)
            ax.fill_between(
                t[k], -half[k, j], half[k, j], color="C0", alpha=0.25, lw=0, label="band"
            )
            ax.plot(t[k], diff[k, j], color="k", lw=0.8, label="difference")
            ax.grid(alpha=0.3)
            if col % _COLUMNS == 0:
                ax.set_ylabel(f"joint {j + 1} [N·m]")
        axes[0].set_title(f"Case {case}", fontsize=9, y=_TITLE_Y)
        axes[-1].set_xlabel("time [s]")
    panels[0][0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def smallest_text_px(fig) -> float:
    """The height of the figure's smallest visible text where the HTML report shows it, px.

    A figure wider than the report's content is scaled down to fit it; a narrower one is shown
    at its own size.

    Parameters
    ----------
    fig : matplotlib.figure.Figure

    Returns
    -------
    float
        Font size of the smallest visible, non-empty text, px (infinite if there is none).
    """
    shown = min(1.0, CONTENT_WIDTH_PX / (fig.get_figwidth() * DPI))
    sizes = [
        text.get_fontsize() * DPI / 72.0 * shown
        for text in fig.findobj(matplotlib.text.Text)
        if text.get_visible() and text.get_text().strip()
    ]
    return min(sizes, default=float("inf"))


def _decade_ticks(fig) -> None:
    """Log axes: plain-text tick labels, and ticks at the decades only over two or more.

    Eight minor ticks a decade, each laid out at every drawing, were half of a log figure's
    drawing time (a six-panel Fig. 8: 1.5-2.9 -> 0.65-0.8 s over two runs); over two decades or
    more the decades alone read well. matplotlib writes log labels as mathtext
    (``$\\mathdefault{10^{-3}}$``); the same labels as plain text (``10⁻³``, ``2×10⁻³``) need
    no mathtext parser: the demo report's figures 6.7 -> 5.9 s (drawn serially, profiled).
    """
    for ax in fig.axes:
        for axis, limits in ((ax.yaxis, ax.get_ylim()), (ax.xaxis, ax.get_xlim())):
            if axis.get_scale() != "log":
                continue
            for formatter, setter in (
                (axis.get_major_formatter(), axis.set_major_formatter),
                (axis.get_minor_formatter(), axis.set_minor_formatter),
            ):
                if type(formatter) is matplotlib.ticker.LogFormatterSciNotation:
                    setter(_PlainLogFormatter.like(formatter))
            low, high = sorted(limits)
            if low > 0 and high / low >= 100.0:
                axis.set_minor_locator(matplotlib.ticker.NullLocator())


_SUPERSCRIPT = str.maketrans("-−0123456789", "⁻⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


class _PlainLogFormatter(matplotlib.ticker.LogFormatterSciNotation):
    """matplotlib's log tick labels (which ticks, which digits) written without mathtext."""

    @classmethod
    def like(cls, formatter: matplotlib.ticker.LogFormatter) -> _PlainLogFormatter:
        """One with ``formatter``'s settings (its base and threshold are private attributes,
        matplotlib 3.11's names: a later version that renames them fails here, visibly)."""
        return cls(
            base=formatter._base,
            labelOnlyBase=formatter.labelOnlyBase,
            minor_thresholds=formatter.minor_thresholds,
            linthresh=formatter._linthresh,
        )

    def __call__(self, x, pos=None) -> str:
        """matplotlib's label of ``x``, ``$\\mathdefault{2\\times10^{-3}}$`` as ``2×10⁻³``."""
        label = super().__call__(x, pos)
        inner = re.fullmatch(r"\$\\mathdefault\{(.*)\}\$", label)
        if inner is None:
            return label
        text = inner.group(1).replace("\\times", "×")
        return re.sub(r"\^\{([^}]*)\}", lambda m: m.group(1).translate(_SUPERSCRIPT), text)


def _panel_grid(n: int, rows_per_panel: int, row_height_in: float, **kw):
    """A figure of ``n`` panels, :data:`_COLUMNS` to a row, each ``rows_per_panel`` axes tall.

    The figure is :data:`REPORT_WIDTH_IN` wide, so that it is shown at its own size; axes the
    last row leaves over are hidden. Returns the figure and, per panel, its axes top to bottom.
    """
    columns = min(n, _COLUMNS)
    rows = -(-n // columns)
    fig, axes = plt.subplots(
        rows * rows_per_panel, columns, figsize=(REPORT_WIDTH_IN, row_height_in * rows *
        rows_per_panel), constrained_layout=True, squeeze=False, **kw,
    )  # fmt: skip
    panels = [
        tuple(axes[(i // columns) * rows_per_panel + r, i % columns] for r in range(rows_per_panel))
        for i in range(n)
    ]
    for i in range(n, rows * columns):
        for r in range(rows_per_panel):
            axes[(i // columns) * rows_per_panel + r, i % columns].set_visible(False)
    return fig, panels


# Panels to a row: three fit the report's width with readable ticks.
_COLUMNS = 3

# Panel titles at the top of their axes, where no ticks or labels are: given, matplotlib need not
# measure every tick label at each drawing to place them (the pixels are the same).
_TITLE_Y = 1.0
