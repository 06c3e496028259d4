"""``bmc check``: the conditioning of B(t) (eq. 25) and whether a target is composable."""

from __future__ import annotations

import argparse

import numpy as np

from bmc.basis import MAX_CONDITION, basis_system, fit_friction, friction_system, sampled_speeds
from bmc.cli.solver import solver_table
from bmc.compose import compose, p_table
from bmc.errors import BmcError
from bmc.files.basis import load_basis
from bmc.files.target import load_target
from bmc.uncertainty import amplification, band, scaled_condition

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``bmc check --basis B [--target T] [--solver S]`` and print the figures.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``basis``, ``target`` (a path or None) and ``solver``.

    Returns
    -------
    int
        0 when the basis (and the target, if given) is composable, 1 when not, and 1 under
        ``--strict`` when the target's joint speeds leave the range the friction columns sampled.
    """
    basis = load_basis(args.basis)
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
    solved, robust = None, None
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
    if args.target is not None:
        target = load_target(args.target, basis.primitive)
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
        outside = s.friction is not None and not _speeds_inside(basis, target)
        if outside and args.strict:
            return 1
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
    return 0 if ok else 1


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


def _speeds_inside(basis, target) -> bool:
    """Print the joint speeds the basis samples against the target's; whether all lie inside."""
    sampled = sampled_speeds([b.motion for b in basis.motions])
    reached = sampled_speeds([target])
    inside = True
    for j, (have, need) in enumerate(zip(sampled, reached, strict=True), start=1):
        # 1e-9 relative: a target on a basis motion's own path reaches its speed to rounding.
        if need > have * (1.0 + 1e-9):
            inside = False
            print(
                f"warning: target joint {j} reaches {need:.4g} rad/s, beyond the {have:.4g} "
                f"rad/s the basis samples ({need / have:.3g}x): its friction there is "
                "extrapolated"
            )
    if inside:
        print(
            "target joint speeds within the sampled range: "
            + ", ".join(f"{n:.3g} <= {h:.3g} rad/s" for n, h in zip(reached, sampled, strict=True))
        )
    return inside
