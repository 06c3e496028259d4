"""What a composition is worth before it is run: scaled conditioning, noise amplification, bands.

A composed torque is linear in the basis torques, so their errors reach it through known maps
(:class:`~bmc.compose.ErrorModel`). For a target, :func:`amplification` is the gain from a unit
error on every basis torque row to the composed torque, over time, and :func:`band` the predicted
half-width of the composed torque's error at a chosen coverage:

``var = Σ_r (N_x1 K_r σ_r)²  +  walk  +  diag(M C Mᵀ)  +  model²  +  (N_x2 ∫m)²``

with ``K = ∂p/∂tau_BM`` at the instant, ``σ_r`` each row's estimated error (``tau_error``),
``M = N_x1 ∂p/∂c + N_x2 ∫ ∂p/∂c`` and ``C`` the covariance of robust composition's fitted
constants, and ``model`` the part of the leave-one-motion-out residuals that the row errors do
not explain; row errors independent from grid instant to instant add to ``N_x2 ∫p`` as a random
walk. The half-width is ``z`` standard deviations (Gaussian).

The last term is a structure error's way into the target through ``∫p``. Basis motions have
linear time scales, so their ``N_x2`` is zero: leave-one-motion-out residuals never see an error
of ``∫p``, yet a target with a nonlinear time scale weighs it by ``N_x2 ∝ α³β``. Robust
composition's ``m = p − Φc`` (``ErrorModel.form_misfit``), ``p``'s misfit to eq.
(22)'s form, is the evidence of that error: zero where the structure holds, and where it does
not (a rotor inertia the structure lacks) the misfit's integral tracks the error of ``∫p``. It
enters coherently (a systematic error, integrated as it is), through the target's own ``N_x2``.
The misfit's noise, integrated, is a random walk that ``walk`` holds already; robust
composition's weight keeps that double count small (white noise of known size leaves the
coverage where it was, 0.947 for a 90 % claim in ``tests/test_uncertainty.py``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np
from scipy.integrate import cumulative_simpson

from bmc.basis import BasisSet, basis_system
from bmc.compose import Composition, ProgramComposition, PTable
from bmc.errors import BmcError
from bmc.numerics.blas import by_instants, chunk_instants, parallel_map
from bmc.numerics.interp import Stencil, stencil
from bmc.parallel import thread_cores

__all__ = ["amplification", "band", "program_band", "scaled_condition"]


def scaled_condition(basis: BasisSet, t: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``cond(B(t) diag(scale))``: conditioning with the columns at their physical size.

    Scaling column ``u`` by the typical size of ``p_u`` makes the condition number bound the
    relative error of the torque contributions rather than of ``p``'s mixed units.

    Parameters
    ----------
    basis : BasisSet
        The basis set.
    t : numpy.ndarray, shape (N,)
        Primitive times, s.
    scale : numpy.ndarray, shape (n_unknowns,)
        Typical size of each entry of ``p`` (e.g. :attr:`bmc.robust.RobustTable.scale`).

    Returns
    -------
    numpy.ndarray, shape (N,)
    """
    b = basis_system(basis, t)[0] * np.asarray(scale, dtype=float)[None, None, :]
    s = np.linalg.svd(b, compute_uv=False)
    with np.errstate(divide="ignore"):
        return np.where(s[:, -1] > 0, s[:, 0] / s[:, -1], np.inf)


def _at(at: Stencil, x: np.ndarray) -> np.ndarray:
    """``x`` (grid-major, any trailing shape) interpolated by the stencil ``at``."""
    return at(x.reshape(x.shape[0], -1)).reshape((-1, *x.shape[1:]))


def _errors(table: PTable):
    if table.errors is None:
        raise BmcError(
            "band: the p-table carries no error model; build it with p_table or robust_p_table"
        )
    return table.errors


def amplification(table: PTable, comp: Composition) -> np.ndarray:
    """Gain from a unit error on every basis torque row to the composed torque, per joint.

    Parameters
    ----------
    table : PTable
        The table the composition came from.
    comp : Composition
        The composition.

    Returns
    -------
    numpy.ndarray, shape (M, n_joints)
        ``sqrt(Σ_r (N_x1 K)_{jr}²)``: the composed torque's RMS error for independent unit
        (1 N·m) errors on every row, at each output sample.
    """
    errors = _errors(table)
    n1, _ = table.structure.regressors(comp.target, comp.primitive_time)
    at = stencil(table.t, comp.primitive_time)
    gain = np.einsum("mju,mur->mjr", n1, _at(at, errors.sensitivity))
    return np.sqrt(np.sum(gain**2, axis=2))


@dataclass(frozen=True, eq=False)
class _GridTerms:
    """The band's parts on the table's grid that no target changes (see :func:`_grid_terms`)."""

    k: np.ndarray
    walk: np.ndarray
    j: np.ndarray | None
    j_int: np.ndarray | None
    drift: np.ndarray | None


@functools.lru_cache(maxsize=8)
def _grid_terms(table: PTable) -> _GridTerms:
    """``K σ``, the random walk of ``∫p``, ``∂p/∂c`` with its integral, and the form misfit's
    integral on the table's grid: computed once per table (a table is immutable and hashed by
    identity), so that the band of every further target costs only its own samples (a retiming
    search evaluates hundreds)."""
    errors = _errors(table)
    k = errors.sensitivity * errors.row_error[None, None, :]
    # Independent errors from grid instant to instant add up in ∫p as a random walk.
    h = np.gradient(table.t)
    # K Kᵀ at each instant as batched BLAS products on threads: einsum does not use BLAS (a
    # seven-joint table's (2001, 107, 126), one thread: einsum 2.6-2.7 s, matmul 1.0-1.6 s,
    # agreeing to 1.5e-15 of the peak).
    step = by_instants(
        lambda k, h: (k @ np.swapaxes(k, 1, 2)) * (h**2)[:, None, None],
        k,
        h,
        workers=thread_cores(),
    )
    walk = np.cumsum(step, axis=0, out=step)
    j = j_int = drift = None
    if errors.prior_sensitivity is not None:
        j = errors.prior_sensitivity
        j_int = _running_integral(j, table)
    if errors.form_misfit is not None:
        drift = _running_integral(errors.form_misfit, table)
    return _GridTerms(k, walk, j, j_int, drift)


def _running_integral(y: np.ndarray, table: PTable) -> np.ndarray:
    """``∫_0^t y`` on the table's grid (axis 0) by composite Simpson, by the grid's step when it
    is uniform: scipy's path for a spacing array is ~10x slower on a seven-joint table's
    (2001, 107, 107) ``∂p/∂c`` (10.5 against 1.0 s; the results agree to 6e-15). Each column is
    integrated apart, so blocks of ~4 MB of columns run on threads, their temporaries reused;
    written into one C-contiguous array (scipy's is a transposed view), so that a chunk of it
    is read without a copy of the whole."""
    flat = y.reshape(y.shape[0], -1)
    if table._uniform:
        step = (table.t[-1] - table.t[0]) / (table.t.size - 1)
        options = {"dx": step}
    else:
        options = {"x": table.t}
    width = chunk_instants(8 * flat.shape[0])  # columns of ~4 MB
    out = np.empty(flat.shape)

    def block(start: int) -> None:
        # Disjoint columns of one C-ordered output: scipy's blocks are F-ordered, and joining
        # them cost two more copies of the whole.
        part = flat[:, start : start + width]
        out[:, start : start + width] = cumulative_simpson(part, axis=0, initial=0.0, **options)

    parallel_map(block, range(0, flat.shape[1], width), workers=thread_cores())
    return out.reshape(y.shape)


def band(table: PTable, comp: Composition, coverage: float = 0.9) -> np.ndarray:
    """Predicted half-width of the composed torque's error (see the module note).

    Parameters
    ----------
    table : PTable
        The table the composition came from, with its error model.
    comp : Composition
        The composition.
    coverage : float, optional
        Two-sided probability the band claims, in (0, 1).

    Returns
    -------
    numpy.ndarray, shape (M, n_joints)
        Half-width, N·m: the error should stay within ``±band`` at ``coverage`` of the samples.
    """
    if not 0.0 < coverage < 1.0:
        raise BmcError(f"band coverage: expected a probability in (0, 1), got {coverage!r}")
    errors = _errors(table)
    terms = _grid_terms(table)
    n1, n2 = table.structure.regressors(comp.target, comp.primitive_time)

    def variance(prim, n1, n2):
        """The variance at a chunk of samples, (m, n_joints)."""
        grid = functools.partial(_at, stencil(table.t, prim))
        direct = np.einsum("mju,mur->mjr", n1, grid(terms.k))
        var = np.sum(direct**2, axis=2)
        var += np.einsum("mju,muv,mjv->mj", n2, grid(terms.walk), n2)
        if terms.j is not None:
            m = np.einsum("mju,muv->mjv", n1, grid(terms.j)) + np.einsum(
                "mju,muv->mjv", n2, grid(terms.j_int)
            )
            var += np.einsum("mjv,vw,mjw->mj", m, errors.coefficient_covariance, m)
        if errors.model_error is not None:
            model = np.column_stack(
                [np.interp(prim, errors.model_t, col) for col in errors.model_error.T]
            )
            var += model**2
        if terms.drift is not None:
            var += np.einsum("mju,mu->mj", n2, grid(terms.drift)) ** 2
        return var

    # A chunk of samples at a time, on threads: the sensitivities interpolated at all of a 3 s
    # target's samples are ~0.3 GB for seven joints, and were a gigabyte of temporaries.
    var = by_instants(
        variance,
        comp.primitive_time,
        n1,
        n2,
        workers=thread_cores(),
        # The rows of the grid terms each sample interpolates.
        bytes_per_instant=sum(
            x[0].nbytes for x in (terms.k, terms.walk, terms.j, terms.j_int) if x is not None
        ),
    )
    # The Gaussian quantile from the standard library: scipy.stats costs ~0.25 s to import.
    return NormalDist().inv_cdf(0.5 + coverage / 2.0) * np.sqrt(var)


def program_band(table: PTable, comp: ProgramComposition, coverage: float = 0.9) -> np.ndarray:
    """:func:`band` over a whole program: each move's band where it moves, its end's in a dwell.

    Parameters
    ----------
    table : PTable
        The table the program was composed from.
    comp : ProgramComposition
        From :func:`bmc.compose.compose_program`.
    coverage : float, optional
        As for :func:`band`.

    Returns
    -------
    numpy.ndarray, shape (M, n_joints)
        Half-width, N·m, on the program's grid.
    """
    out = np.empty_like(comp.tau)
    segment = comp.segment
    for i, seg in enumerate(comp.program.segments):
        rows = segment == i
        # The segment's samples as a composition of its move: band needs where each was composed.
        part = Composition(
            seg.motion, comp.t[rows], comp.primitive_time[rows], comp.tau[rows],
            comp.condition[rows],
        )  # fmt: skip
        out[rows] = band(table, part, coverage)
    return out
