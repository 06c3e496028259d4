"""The ``bmc`` command: compose, check, bench, demo.

Every failure prints one line ``bmc: error: …`` to stderr and exits with status 2; ``bmc check``
exits with 1 when the basis or the target is not composable.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from bmc.compose import MAX_CONDITION, compose, p_table
from bmc.errors import BmcError
from bmc.io import load_basis, load_target, write_torque

__all__ = ["main"]


def _positive_rate(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of Hz, got {text!r}") from None
    if not (np.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number of Hz, got {text!r}")
    return value


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bmc", description="Feedforward torques by basis-motion torque composition."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("compose", help="compose a target's feedforward torque from a basis set")
    p.add_argument("--basis", required=True, type=Path, help="basis manifest (TOML)")
    p.add_argument("--target", required=True, type=Path, help="target motion (TOML)")
    p.add_argument("--out", required=True, type=Path, help="output torque CSV")
    p.add_argument("--rate", type=_positive_rate, default=1000.0, help="output rate, Hz (1000)")

    p = sub.add_parser("check", help="conditioning of B(t) and whether a target is composable")
    p.add_argument("--basis", required=True, type=Path, help="basis manifest (TOML)")
    p.add_argument("--target", type=Path, help="target motion (TOML)")

    p = sub.add_parser("bench", help="benchmarks (medians on this machine)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quick", action="store_true", help="few repeats: a smoke test, not figures")

    p = sub.add_parser("demo", help="the main job on the embedded default")
    p.add_argument("--out", type=Path, default=Path("results/demo"), help="output folder")
    return parser


def _compose(args) -> int:
    basis = load_basis(args.basis)
    target = load_target(args.target, basis.primitive)
    comp = compose(p_table(basis), target, args.rate)
    write_torque(args.out, comp)
    print(
        f"{args.out}: {comp.t.size} samples over {comp.t[-1]:.6g} s at {args.rate:g} Hz; "
        f"max cond B {comp.condition.max():.3g}"
    )
    return 0


def _check(args) -> int:
    basis = load_basis(args.basis)
    table = p_table(basis, max_condition=np.inf)
    cond = table.condition
    worst = int(np.argmax(cond))
    s = basis.structure
    print(
        f"basis: {len(basis.motions)} motions, {s.kind} structure ({s.n_unknowns} unknowns), "
        f"primitive T = {basis.primitive.duration:g} s"
    )
    print(
        f"cond B(t) over [0, {table.t[-1]:g}] s: min {cond.min():.4g}, "
        f"median {np.median(cond):.4g}, "
        f"max {cond[worst]:.4g} at t = {table.t[worst]:.4g} s (limit {MAX_CONDITION:.3g})"
    )
    ok = bool(cond[worst] <= MAX_CONDITION)
    if not ok:
        print(
            f"basis: degenerate (cond {cond[worst]:.3g} > {MAX_CONDITION:.3g}); "
            "nothing is composable"
        )
    if args.target is not None:
        target = load_target(args.target, basis.primitive)
        if ok:
            try:
                comp = compose(table, target)
            except BmcError as exc:
                print(f"target {target.name!r}: not composable: {exc}")
                return 1
            print(
                f"target {target.name!r}: composable; duration {target.duration:.6g} s, "
                f"max cond B along it {comp.condition.max():.4g}"
            )
        else:
            print(f"target {target.name!r}: not composable: the basis is degenerate")
    return 0 if ok else 1


def _bench(args) -> int:
    from bmc import bench

    figures = bench.run(quick=args.quick)
    if args.json:
        print(json.dumps(figures))
    else:
        for key, value in figures.items():
            print(f"{key}: {value:.4g}")
    return 0


def _demo(args) -> int:
    from bmc import report
    from bmc.experiments import demo

    start = time.perf_counter()
    result = demo.run(args.out)
    files = report.plot_compositions(
        result.table, result.compositions, result.exact, args.out / "composed_torques"
    )
    print(f"figure: {', '.join(str(f) for f in files)}")
    print(f"done in {time.perf_counter() - start:.1f} s; outputs in {args.out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the ``bmc`` command.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; defaults to ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: 0 success, 1 not composable (``check``), 2 error.
    """
    args = _parser().parse_args(argv)
    handler = {"compose": _compose, "check": _check, "bench": _bench, "demo": _demo}[args.command]
    try:
        return handler(args)
    except BmcError as exc:
        print(f"bmc: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"bmc: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
