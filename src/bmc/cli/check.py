"""``bmc check``: the conditioning of B(t) (eq. 25) and whether a target is composable."""

from __future__ import annotations

import argparse

import numpy as np

from bmc.basis import MAX_CONDITION, basis_system, beyond_basis, fit_friction, friction_system
from bmc.cli.solver import solver_table
from bmc.compose import compose, p_table
from bmc.errors import BmcError
from bmc.files.basis import load_basis
from bmc.files.target import load_target
from bmc.robust import INCONSISTENT_LEVEL, inconsistent_motion, relative_cv_error
from bmc.uncertainty import amplification, band, scaled_condition

__all__ = ["FAR_FACTOR", "run"]

#: How far beyond the basis' scales or speeds a target may go before ``bmc check`` exits 1: 2x.
#: Beyond, the learned torques and fitted constants are extrapolated over more than the range
#: they were learned on; ``--strict`` exits 1 at any excess.
FAR_FACTOR = 2.0


def run(args: argparse.Namespace) -> int:
    """Run ``bmc check --basis B [--target T] [--solver S]`` and print the figures.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``basis``, ``target`` (a path or None) and ``solver``.

    Returns
    -------
    int
        0 when the basis (and the target, if given) is composable, 1 when not, and 1 when the
        target goes beyond :data:`FAR_FACTOR` times the basis' scales or joint speeds (under
        ``--strict``, beyond them at all).
    """
    basis = load_basis(args.basis)
    program, target = _read_wanted(args, basis)  # refused before any figure is printed
    table = p_table(basis, max_condition=np.inf)
    cond = table.condition
    worst = int(np.argmax(cond))
    s = basis.structure
    need = s.required_motions()
    print(
        f"basis: {len(basis.motions)} motions, {s.kind} structure ({s.n_unknowns} unknowns, "
        f"{s.n_joints} joints: needs at least {need} motions), "
        f"primitive T = {basis.primitive.duration:g} s"
    )
    if s.friction is not None:
        _friction_line(basis, table.t)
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
    solved, robust, consistent = None, None, True
    if ok:
        solved, robust = solver_table(basis, args.solver, args.basis)
        if robust is not None:
            scaled = scaled_condition(basis, table.t, robust.scale)
            print(
                f"cond B(t) with columns at their physical size: min {scaled.min():.4g}, "
                f"median {np.median(scaled):.4g}, max {scaled.max():.4g}"
            )
            edge = {
                "top": "; the largest candidate: p is eq. (22)'s fitted form, a parametric fit",
                "bottom": "; the smallest candidate: nearly the plain eq. (26)",
            }.get(robust.edge, "")
            print(
                f"robust composition: weight {robust.weight:.3g} N·m by leave-one-motion-out "
                f"cross-validation (error {robust.cv_error.min():.3g} N·m){edge}"
            )
            consistent = _consistent(basis, robust)
    if program is not None:
        if not ok:
            print("program: not composable: the basis is degenerate")
            return 1
        return _program(args, basis, program, table, solved) or (0 if consistent else 1)
    if target is not None:
        if not ok:
            print(f"target {target.name!r}: not composable: the basis is degenerate")
            return 1
        try:
            plain = compose(table, target)
        except BmcError as exc:
            print(f"target {target.name!r}: not composable: {exc}")
            return 1
        print(
            f"target {target.name!r}: composable; duration {target.duration:.6g} s, "
            f"max cond B along it {plain.condition.max():.4g}"
        )
        factor = _beyond(basis, target)
        far = factor > FAR_FACTOR or (factor > 1.0 and args.strict)
        tables = [("plain eq. (26)", table)]
        if robust is not None:
            tables.append(("robust", solved))
        for label, tab in tables:
            comp = compose(tab, target)
            gain = amplification(tab, comp)
            k = int(np.argmax(gain.max(axis=1)))
            line = (
                f"  {label}: noise amplification max {gain.max():.3g} at t = {comp.t[k]:.4g} s, "
                f"median {np.median(gain):.3g}"
            )
            known = np.any(tab.errors.row_error > 0) or tab.errors.model_error is not None
            if known:
                half = band(tab, comp)
                line += f"; 90 % band median {np.median(half):.3g} N·m, max {half.max():.3g} N·m"
            print(line)
        if far:
            return 1
    return 0 if ok and consistent else 1


def _read_wanted(args: argparse.Namespace, basis):
    """``(program, target)``, either or both None: read, and refused beyond the joint range the
    basis set carries (one line naming the file, as ``bmc compose`` does)."""
    limits = basis.joint_limits
    program = target = None
    if getattr(args, "program", None) is not None:
        from bmc.files.program import load_program

        program = load_program(args.program, basis.primitive, joint_limits=limits)
    if args.target is not None:
        target = load_target(args.target, basis.primitive, joint_limits=limits)
    return program, target


def _friction_line(basis, t: np.ndarray) -> None:
    """The friction columns' constants and how many of their combinations the basis determines."""
    nj, k = basis.structure.n_joints, basis.structure.friction.n_functions
    grid = t[:: max(1, t.size // 400)]
    try:
        _, rank = fit_friction(*basis_system(basis, grid), friction_system(basis, grid))
        found = f"the basis determines {rank} combinations of them"
    except BmcError as exc:
        found = f"the basis determines none ({exc})"
    print(f"friction columns: {nj * k} constants ({k} per joint) beside p(t); {found}")


def _beyond(basis, target) -> float:
    """Print where the target leaves what the basis samples; the largest factor (1 inside)."""
    found = beyond_basis(basis, target)
    for line, _ in found:
        print(f"warning: target {target.name!r}: {line}: extrapolated")
    if not found:
        print(f"target {target.name!r}: scales and joint speeds within what the basis samples")
    return found[0][1] if found else 1.0


def _consistent(basis, robust) -> bool:
    """Print whether the basis motions explain one another; name the one they cannot."""
    level = relative_cv_error(basis, robust)
    if level <= INCONSISTENT_LEVEL:
        return True
    line = (
        f"basis: inconsistent: the leave-one-motion-out error is {level:.1%} of the basis "
        f"torques' RMS (limit {INCONSISTENT_LEVEL:.0%})"
    )
    if len(basis.motions) >= 3:
        name, without = inconsistent_motion(basis)
        line += f"; without motion {name!r} it is {without:.1%}: its torque is the one to check"
    print(line)
    return False


def _program(args, basis, program, plain, solved) -> int:
    """``bmc check --program``: each segment's conditioning, band and torque margin.

    Returns 1 where the composed torque plus its band leaves the torque limits (naming the
    segment, joint and time), 0 otherwise.
    """
    from bmc.compose import compose_program
    from bmc.uncertainty import program_band

    table = solved if solved is not None else plain
    comp = compose_program(table, program)
    half = program_band(table, comp)
    limit = args.torque_limit if args.torque_limit is not None else basis.torque_limit_nm
    if limit is not None and len(limit) != program.n_joints:
        raise BmcError(
            f"--torque-limit: expected {program.n_joints} values (one per joint), got {len(limit)}"
        )
    need = np.abs(comp.tau) + half
    print(
        f"program {program.name!r}: {len(program.segments)} segments over {program.duration:.6g} s"
        + ("" if limit is not None else "; no torque limits (--torque-limit or torque_limit_Nm)")
    )
    worst = None
    for i, seg in enumerate(program.segments):
        rows = comp.segment == i
        line = (
            f"  segment {i + 1} ({seg.motion.name!r}): {seg.motion.duration:.4g} s"
            f" + {seg.dwell_s:g} s dwell, max cond B {comp.condition[rows].max():.4g}, "
            f"band max {half[rows].max():.3g} N·m"
        )
        if limit is not None:
            margin = np.asarray(limit)[None, :] - need[rows]
            k, j = np.unravel_index(int(np.argmin(margin)), margin.shape)
            line += f", torque margin {margin[k, j]:.3g} N·m (joint {j + 1})"
            if margin[k, j] < 0 and worst is None:
                worst = (i, j, comp.t[np.flatnonzero(rows)[k]], need[rows][k, j], limit[j])
        print(line)
        for text, _ in beyond_basis(basis, seg.motion):
            print(f"  warning: segment {i + 1}: {text}: extrapolated")
    if worst is not None:
        i, j, t, value, cap = worst
        print(
            f"program: segment {i + 1}, joint {j + 1} at t = {t:.4g} s needs {value:.4g} N·m "
            f"(torque plus band), beyond the limit {cap:g} N·m"
        )
        return 1
    return 0
