"""``bmc compose``: a target's feedforward torque from a basis set, eq. (27), written as CSV."""

from __future__ import annotations

import argparse
import os
import sys

from bmc.errors import BmcError, OutsideClassError

__all__ = ["INTERPRETED_MAX_RATE_HZ", "run"]

#: Output rates up to which ``bmc compose`` runs its kernels interpreted, Hz. One target at a
#: controller's rate is a few thousand samples: ~0.1 s of plain Python, where numba's start-up
#: (import, loading cached machine code) costs ~0.6 s. Faster outputs have more samples and are
#: composed compiled. ``NUMBA_DISABLE_JIT`` set in the environment decides instead.
INTERPRETED_MAX_RATE_HZ = 2000.0


def run(args: argparse.Namespace) -> int:
    """Run ``bmc compose --basis B | --table T --target T --out CSV [--rate HZ] [--solver S]``.

    ``--table`` composes from a table ``bmc table`` saved, without solving the basis (and
    without reading it: with ``--basis`` too, the table is checked to be that basis').

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``basis``, ``table``, ``target`` or ``program``, ``out`` (paths), ``rate``
        (Hz), ``solver`` and ``band``.

    Returns
    -------
    int
        0 (errors raise :class:`~bmc.errors.BmcError`).
    """
    if args.out.is_dir():
        raise BmcError(f"--out: expected a CSV file path, got the folder {args.out}")
    interpret = (
        args.rate <= INTERPRETED_MAX_RATE_HZ
        and "NUMBA_DISABLE_JIT" not in os.environ
        and "bmc.numerics.compiled" not in sys.modules  # decided once per process, at its import
    )
    if interpret:
        os.environ["NUMBA_DISABLE_JIT"] = "1"
    try:
        from bmc.cli.solver import solver_table
        from bmc.compose import compose, output_rate
        from bmc.files.atomic import refuse_overwriting
        from bmc.files.basis import basis_files, load_basis
        from bmc.files.columns import write_torque
        from bmc.robust import INCONSISTENT_LEVEL, relative_cv_error
    finally:
        if interpret:  # read at import; a process this one starts decides for itself
            del os.environ["NUMBA_DISABLE_JIT"]

    output_rate(args.rate, name="--rate")  # before any solve, named by the flag
    source = args.target if args.target is not None else args.program
    if args.table is not None:
        from bmc.files.ptable_cache import load_table

        refuse_overwriting(args.out, [source, args.table])
        saved = load_table(args.table, manifest=args.basis, errors=args.band)
        table, motions = saved.table, saved.motions
        wanted = _read_wanted(args, table.primitive, saved.joint_limits)
        solver = (
            "plain eq. (26)" if saved.weight is None else f"robust (weight {saved.weight:.3g} N·m)"
        )
        solver += f" from {args.table}"
    elif args.basis is None:
        raise BmcError("--basis or --table: expected one (a basis manifest, or a saved p-table)")
    else:
        basis = load_basis(args.basis)
        refuse_overwriting(args.out, [source, *basis_files(args.basis)])
        # The target or program first: refused (its joint range, its format) before a solve.
        wanted = _read_wanted(args, basis.primitive, basis.joint_limits)
        table, robust = solver_table(basis, args.solver, args.basis, errors=args.band)
        motions = [b.motion for b in basis.motions]
        level = 0.0 if robust is None else relative_cv_error(basis, robust)
        if level > INCONSISTENT_LEVEL:
            print(
                f"bmc: warning: {args.basis}: the basis motions do not explain one another "
                f"(leave-one-motion-out error {level:.1%} of their "
                f"torques, limit {INCONSISTENT_LEVEL:.0%}); bmc check names the motion",
                file=sys.stderr,
            )
        solver = "plain eq. (26)" if robust is None else f"robust (weight {robust.weight:.3g} N·m)"
    if args.program is not None:
        comp, half, what = _program(args, motions, table, wanted)
    else:
        target = wanted
        try:
            comp = compose(table, target, args.rate)
        except OutsideClassError as exc:  # a target the basis cannot compose: name its file
            raise OutsideClassError(f"{args.target}: {exc}") from None
        _warn_beyond(motions, target, f"target {target.name!r}")
        half, what = None, ""
        if args.band:
            from bmc.uncertainty import band  # scipy.integrate: only when the band is asked for

            half = band(table, comp)
    extra = {} if half is None else {f"band{j + 1}_Nm": half[:, j] for j in range(half.shape[1])}
    write_torque(args.out, comp, extra)
    print(
        f"{args.out}: {comp.t.size} samples over {comp.t[-1]:.6g} s at {args.rate:g} Hz{what}; "
        f"{solver}; max cond B {comp.condition.max():.3g}"
    )
    return 0


def _read_wanted(args: argparse.Namespace, primitive, limits):
    """The ``--target`` motion or the ``--program``, refused beyond the basis' joint range."""
    from bmc.files.target import load_target

    if args.program is not None:
        from bmc.files.program import load_program

        return load_program(args.program, primitive, joint_limits=limits)
    return load_target(args.target, primitive, joint_limits=limits)


def _program(args: argparse.Namespace, motions, table, program):
    """``--program``: the whole program's composition, its band if asked, and its summary."""
    from bmc.compose import compose_program

    try:
        comp = compose_program(table, program, args.rate)
    except OutsideClassError as exc:  # a segment the basis cannot compose: name the file
        raise OutsideClassError(f"{args.program}: {exc}") from None
    for i, seg in enumerate(program.segments, start=1):
        _warn_beyond(motions, seg.motion, f"segment {i} ({seg.motion.name!r})")
    half = None
    if args.band:
        from bmc.uncertainty import program_band

        half = program_band(table, comp)
    return comp, half, f", {len(program.segments)} segments"


def _warn_beyond(motions, motion, label: str) -> None:
    from bmc.basis import beyond_motions

    for line, _ in beyond_motions(motions, motion):
        print(f"bmc: warning: {label}: {line}: extrapolated", file=sys.stderr)
