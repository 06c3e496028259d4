"""``bmc bench``: the benchmarks of :mod:`bmc.bench`, as lines or one JSON object."""

from __future__ import annotations

import argparse
import json

from bmc import bench

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``bmc bench [--json] [--quick]`` and print its figures.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``json`` and ``quick`` (flags).

    Returns
    -------
    int
        0.
    """
    figures = bench.run(quick=args.quick)
    if args.json:
        print(json.dumps(figures))
    else:
        for key, value in figures.items():
            print(f"{key}: {value:.4g}")
    return 0
