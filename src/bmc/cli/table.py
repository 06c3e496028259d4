"""``bmc table``: a basis' p-table solved once and saved, for ``bmc compose --table``."""

from __future__ import annotations

import argparse

from bmc.errors import BmcError

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``bmc table --basis B --out T.npz [--solver S]``.

    The table is the one ``bmc compose --basis B --solver S`` composes with (read from the
    cache beside the manifest when fresh), written with what composing needs without the basis
    (:func:`bmc.files.ptable_cache.save_table`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``basis``, ``out`` (paths) and ``solver``.

    Returns
    -------
    int
        0 (errors raise :class:`~bmc.errors.BmcError`).
    """
    from bmc.cli.solver import solver_table
    from bmc.files.atomic import refuse_overwriting
    from bmc.files.basis import basis_files, load_basis
    from bmc.files.ptable_cache import save_table

    if args.out.is_dir():
        raise BmcError(f"--out: expected a .npz file path, got the folder {args.out}")
    if args.out.suffix != ".npz":
        raise BmcError(f"--out: expected a .npz file path, got {args.out.name!r}")
    refuse_overwriting(args.out, basis_files(args.basis))
    basis = load_basis(args.basis)
    table, robust = solver_table(basis, args.solver, args.basis)
    save_table(args.out, basis, args.basis, table, robust)
    solver = "plain eq. (26)" if robust is None else f"robust (weight {robust.weight:.3g} N·m)"
    print(
        f"{args.out}: p-table of {len(basis.motions)} motions, {basis.structure.n_unknowns} "
        f"unknowns, {table.t.size} samples; {solver}; max cond B {table.condition.max():.3g}"
    )
    return 0
