"""``bmc sweep``: the demo's experiment over seeds and perturbed arms, on Dask distributed."""

from __future__ import annotations

import argparse
import sys

from bmc.files.sweep import load_sweep
from bmc.sweep.engine import run_sweep

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``bmc sweep``: the sweep file's tasks, their records and the summary.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``sweep`` (the file), ``out``, ``scheduler`` and ``workers``.

    Returns
    -------
    int
        0 when every task has its records; 1 when some failed (one line each on stdout, one
        ``bmc: error: …`` line on stderr; the summary covers the others). Bad input raises
        :class:`~bmc.errors.BmcError`.
    """
    spec = load_sweep(args.sweep)
    result = run_sweep(
        spec, args.out, scheduler=args.scheduler, workers=args.workers, stream=sys.stderr
    )
    done = len(result.tasks) - len(result.failed)
    print(
        f"sweep: {done} of {len(result.tasks)} tasks have records ({result.skipped} from before, "
        f"{result.computed} now) in {result.wall_s:.1f} s; summary: {args.out / 'summary.html'}"
    )
    if result.failed:
        first = next(iter(result.failed.values()))
        print(
            f"bmc: error: {len(result.failed)} of {len(result.tasks)} tasks failed (first: "
            f"{first}); rerun to retry them",
            file=sys.stderr,
        )
        return 1
    return 0
