"""The ``--solver`` choice of ``bmc compose`` and ``bmc check``: which p-table to compose with."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

from bmc.cli.parser import Solver
from bmc.compose import PTable

if TYPE_CHECKING:
    from bmc.basis import BasisSet
    from bmc.robust import RobustTable

__all__ = ["solver_table"]


def solver_table(
    basis: BasisSet, solver: Solver, manifest: str | os.PathLike, *, errors: bool = True
) -> tuple[PTable, RobustTable | None]:
    """The p-table ``--solver`` asks for, and the robust table when robust composition made it.

    The table is read from its cache beside the manifest when it is fresh
    (:mod:`bmc.files.ptable_cache`): the next target of a basis skips the solve.

    Parameters
    ----------
    basis : BasisSet
        The learned basis set.
    solver : Solver or str
        ``robust``: :func:`bmc.robust.robust_p_table`; ``plain``: eq. (26)'s
        :func:`bmc.compose.p_table`; ``auto``: robust where the structure has a fitted form of
        p (eq. 22) and the basis more than one motion to cross-validate, plain otherwise.
    manifest : path-like
        The manifest ``basis`` was loaded from (where its cache lives).
    errors : bool, optional
        Whether a band will be asked of the table: without, a robust table's error model is
        neither computed nor read (:func:`bmc.files.ptable_cache.cached_robust_p_table`).

    Returns
    -------
    table : PTable
        The table to compose with.
    robust : RobustTable or None
        The robust composition's table and weight, or None for the plain solve.
    """
    from bmc.files.ptable_cache import cached_p_table, cached_robust_p_table
    from bmc.numerics.blas import solving

    has_form = basis.structure.shapes(basis.primitive, np.zeros(1)) is not None
    solver = Solver(solver)  # the parser's choices are its values
    auto = solver is Solver.AUTO and has_form and len(basis.motions) > 1
    with solving():  # one BLAS thread, no huge pages (see solving)
        if solver is Solver.ROBUST or auto:
            robust = cached_robust_p_table(basis, manifest, errors=errors)
            return robust.table, robust
        return cached_p_table(basis, manifest), None
