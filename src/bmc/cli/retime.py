"""``bmc retime``: the fastest time scale of every move of a program within the torque limits."""

from __future__ import annotations

import argparse
import sys

from bmc.errors import BmcError

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``bmc retime --basis B --program P --out P_FAST [--margin M] [--torque-limit L]``.

    Prints, per segment, the given duration, the shortest linear one and the best polynomial one
    (the faster is written), then the whole program's old and new durations.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``basis``, ``program``, ``out`` (paths), ``margin`` (``"band"`` or a factor),
        ``torque_limit`` (N·m per joint or None), ``rate`` (Hz), ``linear`` and ``solver``.

    Returns
    -------
    int
        0 (errors raise :class:`~bmc.errors.BmcError`).
    """
    from bmc.basis import beyond_basis
    from bmc.cli.solver import solver_table
    from bmc.compose import output_rate
    from bmc.files.atomic import refuse_overwriting
    from bmc.files.basis import basis_files, load_basis
    from bmc.files.program import load_program, save_program
    from bmc.motion.program import Program, Segment
    from bmc.retime import retime_segment

    if args.out.is_dir():
        raise BmcError(f"--out: expected a program file path (TOML), got the folder {args.out}")
    output_rate(args.rate, name="--rate")  # before any solve, named by the flag
    basis = load_basis(args.basis)
    refuse_overwriting(args.out, [args.program, *basis_files(args.basis)])
    program = load_program(args.program, basis.primitive, joint_limits=basis.joint_limits)
    limit = args.torque_limit if args.torque_limit is not None else basis.torque_limit_nm
    if limit is None:
        raise BmcError(
            f"--torque-limit: expected N·m per joint (NM,NM,...), or torque_limit_Nm in "
            f"{args.basis}; neither is given"
        )
    if len(limit) != program.n_joints:
        raise BmcError(
            f"--torque-limit: expected {program.n_joints} values (one per joint), got {len(limit)}"
        )
    table, _ = solver_table(basis, args.solver, args.basis, errors=args.margin == "band")
    margin = "composed torque plus its 90 % band" if args.margin == "band" else (
        f"composed torque at most {args.margin:g} of the limit"
    )  # fmt: skip
    print(
        f"program {program.name!r}: {len(program.segments)} segments, limits "
        f"{', '.join(f'{x:g}' for x in limit)} N·m, {margin}"
    )
    segments = []
    for i, seg in enumerate(program.segments, start=1):
        m = seg.motion
        try:
            found = retime_segment(
                table, m, limit, margin=args.margin, rate_hz=args.rate, polynomial=not args.linear
            )
        except BmcError as exc:
            raise type(exc)(f"{args.program} segment {i} ({m.name!r}): {exc}") from None
        best = found.best
        line = (
            f"  segment {i} ({m.name!r}): {m.duration:.4g} s -> linear "
            f"{found.linear.duration:.4g} s"
        )
        if found.polynomial is not None:
            line += f", polynomial {found.polynomial.duration:.4g} s"
        kind = "polynomial" if best is found.polynomial else "linear"
        print(f"{line}; writes {kind} ({best.duration / m.duration:.1%} of the given)")
        for text, _ in beyond_basis(basis, best):
            print(f"bmc: warning: segment {i} ({m.name!r}) retimed: {text}: extrapolated",
                  file=sys.stderr)  # fmt: skip
        segments.append(Segment(best, seg.dwell_s))
    fast = Program(tuple(segments), program.name)
    save_program(args.out, fast)
    print(
        f"{args.out}: {fast.duration:.4g} s (was {program.duration:.4g} s; dwells "
        f"{sum(s.dwell_s for s in program.segments):.4g} s kept)"
    )
    return 0
