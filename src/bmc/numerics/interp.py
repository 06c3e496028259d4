"""Interpolation of sampled series whose end samples are values at rest (internal).

A motion of the paper's class starts and ends at rest, where ``sgn(eta_dot) = 0`` and the Coulomb
part of a torque (and of ``p``) steps. Strictly inside the record the series is smooth, so queries
there use a four-point (cubic Lagrange) stencil of *interior* samples only; a query exactly at an
end sample takes that sample. The stencil is computed once and applied to any number of series.
"""

from __future__ import annotations

import math

import numpy as np

from bmc.errors import BmcError
from bmc.numerics.compiled import INTERPRETED, frozen, njit

__all__ = ["Stencil", "linear", "mid_period", "stencil", "uniform_stencil_at"]


@njit(cache=True)
def _intervals(x, xq):  # pragma: no cover - compiled
    """For each query ``x[0] < q < x[-1]``, the ``j`` with ``x[j] <= q < x[j + 1]``.

    Queries outside (or NaN) get an interval inside the samples; callers treat them apart.
    """
    k = x.size
    m = xq.size
    ordered = True
    for i in range(1, m):
        if xq[i] < xq[i - 1]:
            ordered = False
            break
    if not ordered:
        out = np.searchsorted(x, xq, side="right") - 1
        for i in range(m):
            out[i] = min(max(out[i], 0), k - 2)
        return out
    # Queries in order (the usual case, a time grid): one forward walk over the samples.
    out = np.empty(m, dtype=np.int64)
    j = 0
    for i in range(m):
        q = xq[i]
        while j < k - 2 and x[j + 1] <= q:
            j += 1
        out[i] = j
    return out


@njit(cache=True, error_model="numpy")
def _lagrange(x0, x1, x2, x3, q):  # pragma: no cover - compiled
    """Cubic Lagrange weights at ``q`` of the samples ``x0 … x3``: arithmetic alone, so floats
    or arrays of queries alike (the one copy of the formula)."""
    d0, d1, d2, d3 = q - x0, q - x1, q - x2, q - x3
    return (
        d1 * d2 * d3 / ((x0 - x1) * (x0 - x2) * (x0 - x3)),
        d0 * d2 * d3 / ((x1 - x0) * (x1 - x2) * (x1 - x3)),
        d0 * d1 * d3 / ((x2 - x0) * (x2 - x1) * (x2 - x3)),
        d0 * d1 * d2 / ((x3 - x0) * (x3 - x1) * (x3 - x2)),
    )


@njit(cache=True, error_model="numpy")
def _locate(x, xq):  # pragma: no cover - compiled
    k = x.size
    m = xq.size
    index = np.empty((m, 4), dtype=np.int64)
    weight = np.empty((m, 4))
    first = _intervals(x, xq)
    for i in range(m):
        # The stencil j-1 … j+2 around interval j stays within the interior samples 1 … K-2.
        first[i] = min(max(first[i], 2), k - 4) - 1
    # Lagrange weights, one division each: a branch-free pass over the queries that vectorises.
    for i in range(m):
        c = first[i]
        w = _lagrange(x[c], x[c + 1], x[c + 2], x[c + 3], xq[i])
        for a in range(4):
            weight[i, a] = w[a]
            index[i, a] = c + a
    # A query at (or beyond) an end sample takes that sample: the value at rest.
    for i in range(m):
        q = xq[i]
        if q <= x[0] or q >= x[k - 1]:
            node = 0 if q <= x[0] else k - 1
            for a in range(4):
                index[i, a] = node
                weight[i, a] = 0.25
    return index, weight


def _locate_by_arrays(x, xq):
    """:func:`_locate` by whole-array steps: what runs interpreted, where its loops over the
    queries as plain Python cost ~3 µs a query. The same intervals (``searchsorted`` finds the
    last sample at or below each query, as the forward walk does), weights and end rule."""
    k = x.size
    interval = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, k - 2)
    first = np.clip(interval, 2, k - 4) - 1
    index = first[:, None] + np.arange(4)
    weight = np.stack(_lagrange(*(x[index[:, a]] for a in range(4)), xq), axis=1)
    below, above = xq <= x[0], xq >= x[k - 1]
    ends = below | above
    index[ends] = np.where(below[ends], 0, k - 1)[:, None]
    weight[ends] = 0.25
    return index, weight


if INTERPRETED:
    _locate = _locate_by_arrays  # the same stencil, numpy looping over the queries


@njit(cache=True)
def _apply(index, weight, y):  # pragma: no cover - compiled
    m = index.shape[0]
    out = np.zeros((m, y.shape[1]))
    for i in range(m):
        for a in range(4):
            w = weight[i, a]
            row = index[i, a]
            for c in range(y.shape[1]):
                out[i, c] += w * y[row, c]
    return out


@njit(cache=True, error_model="numpy")
def uniform_stencil_at(first_sample, last_sample, inverse_step, size, q):  # pragma: no cover
    """:func:`stencil` at one query on a uniform grid: no search, the interval is computed.

    Parameters
    ----------
    first_sample, last_sample : float
        The grid's end samples ``x[0]`` and ``x[K - 1]``; queries at or beyond them take them.
    inverse_step : float
        ``(K - 1) / (x[K - 1] - x[0])``.
    size : int
        ``K >= 6``.
    q : float
        The query.

    Returns
    -------
    first : int
        Index of the stencil's first sample; it spans ``first … first + 3``.
    w0, w1, w2, w3 : float
        Lagrange weights; they sum to 1.
    """
    # The end tests compare with the samples themselves, as stencil() does: the ends are values
    # at rest, and a query a rounding error inside must still take the interior stencil.
    if q <= first_sample:
        return 0, 1.0, 0.0, 0.0, 0.0
    if q >= last_sample:
        return size - 4, 0.0, 0.0, 0.0, 1.0
    s = (q - first_sample) * inverse_step
    first = min(max(min(int(s), size - 2), 2), size - 4) - 1
    # Cubic Lagrange weights at u steps from the stencil's first sample.
    u0 = s - first
    u1, u2, u3 = u0 - 1.0, u0 - 2.0, u0 - 3.0
    return first, -u1 * u2 * u3 / 6.0, u0 * u2 * u3 / 2.0, -u0 * u1 * u3 / 2.0, u0 * u1 * u2 / 6.0


# Most values a stencil gathers at once when it runs interpreted (32 MB of doubles).
_GATHER_LIMIT = 1 << 22


class Stencil:
    """Indices and weights of a four-point interpolation at fixed query points.

    Parameters
    ----------
    index : numpy.ndarray, shape (M, 4)
        Sample indices of each query's stencil.
    weight : numpy.ndarray, shape (M, 4)
        Lagrange weights; they sum to 1.
    """

    __slots__ = ("index", "weight")

    def __init__(self, index: np.ndarray, weight: np.ndarray) -> None:
        self.index = index
        self.weight = weight

    def __call__(self, y: np.ndarray) -> np.ndarray:
        """Interpolate ``y`` at the query points.

        Parameters
        ----------
        y : numpy.ndarray, shape (K,) or (K, n)
            Samples.

        Returns
        -------
        numpy.ndarray, shape (M,) or (M, n)
        """
        y = np.asarray(y, dtype=float)
        if INTERPRETED:
            # The kernel's loops as plain Python take a second for 3,000 queries of 200
            # columns; one gather and one contraction do the same sums (in the same order: the
            # same doubles) in milliseconds. A wide series (a band's sensitivities, ~10^4
            # columns) would gather gigabytes: its four rows are summed one at a time, as a 1-D
            # series is (einsum would sum a contiguous axis pairwise).
            weight = self.weight
            # One column would make the four rows einsum's contiguous axis: summed apart too.
            if y.ndim > 1 and 1 < y.shape[1] and self.index.size * y.shape[1] <= _GATHER_LIMIT:
                return np.einsum("sa,sac->sc", weight, y[self.index])
            shape = (-1,) + (1,) * (y.ndim - 1)
            out = weight[:, 0].reshape(shape) * y[self.index[:, 0]]
            for a in range(1, 4):
                out += weight[:, a].reshape(shape) * y[self.index[:, a]]
            return out
        if y.ndim == 1:
            return _apply(self.index, self.weight, frozen(y[:, None]))[:, 0]
        return _apply(self.index, self.weight, frozen(np.ascontiguousarray(y)))


def stencil(x: np.ndarray, xq: np.ndarray) -> Stencil:
    """Build the cubic stencil of ``xq`` in the increasing samples ``x`` (see the module note).

    Parameters
    ----------
    x : numpy.ndarray, shape (K,)
        Sample positions, strictly increasing, ``K >= 6``.
    xq : numpy.ndarray, shape (M,)
        Query positions in ``[x[0], x[-1]]``.

    Returns
    -------
    Stencil
    """
    x = np.ascontiguousarray(x, dtype=float)
    if x.size < 6:
        raise BmcError(f"interpolation: expected at least 6 samples, got {x.size}")
    if not x.flags.writeable:
        x = x.copy()  # one argument type for the kernel, as linear() gives _intervals (frozen())
    return Stencil(*_locate(x, np.ascontiguousarray(xq, dtype=float)))


@njit(cache=True, error_model="numpy")
def linear(xp, fp, xq):  # pragma: no cover - compiled
    """Piecewise-linear interpolation, ``numpy.interp``'s formula, fast for queries in order.

    Compiled, so that compiled callers (the inverse of a time scale) use it too.

    Parameters
    ----------
    xp : numpy.ndarray, shape (K,)
        Sample positions, float, strictly increasing, ``K >= 2``.
    fp : numpy.ndarray, shape (K,)
        Sample values, float.
    xq : numpy.ndarray, shape (M,)
        Query positions, float; those outside ``[xp[0], xp[-1]]`` take the end values.

    Returns
    -------
    numpy.ndarray, shape (M,)
    """
    out = np.empty_like(xq)
    k = xp.size
    interval = _intervals(xp, xq)
    for i in range(xq.size):
        q = xq[i]
        if q <= xp[0]:
            out[i] = fp[0]
        elif q >= xp[k - 1]:
            out[i] = fp[k - 1]
        else:
            j = interval[i]
            slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
            out[i] = slope * (q - xp[j]) + fp[j]
    return out


def mid_period(q, qd, qdd, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The state at mid-period ``t_k + dt/2``, where a torque held over ``[t_k, t_k + dt)`` acts.

    A torque held constant over a control period acts, to second order in ``dt``, as the
    continuous torque at the period's middle: its mean over the period is the torque at
    ``t_k + dt/2`` plus ``dt²/24`` times its second derivative. Between two samples the state is
    the quintic Hermite interpolant of the samples' angles, velocities and accelerations (exact
    for a quintic, error ``O(dt⁶ q⁽⁶⁾)`` in the angle, ``O(dt⁴ q⁽⁶⁾)`` in the acceleration); at
    the midpoint its weights are::

        q(h/2)   = (q0 + q1)/2 + 5h/32 (q̇0 − q̇1) + h²/64 (q̈0 + q̈1)
        q̇(h/2)   = 15/(8h) (q1 − q0) − 7/16 (q̇0 + q̇1) + h/32 (q̈1 − q̈0)
        q̈(h/2)   = 3/(2h) (q̇1 − q̇0) − (q̈0 + q̈1)/4

    The last sample's period begins at the end of the series: its state is the last sample's
    (the state at rest, for a motion that ends at rest).

    Parameters
    ----------
    q, qd, qdd : numpy.ndarray, shape (N, n)
        Angles (rad), velocities (rad/s) and accelerations (rad/s²) at ``t_k = k dt``, N >= 1.
    dt : float
        Sample period, s, > 0.

    Returns
    -------
    q, qd, qdd : numpy.ndarray, shape (N, n)
        The state at ``t_k + dt/2`` for ``k < N - 1``, the last sample's state at ``k = N - 1``.
    """
    q, qd, qdd = (np.asarray(a, dtype=float) for a in (q, qd, qdd))
    if q.ndim != 2 or q.shape[0] < 1 or qd.shape != q.shape or qdd.shape != q.shape:
        raise BmcError(
            f"mid_period: expected q, qd, qdd of one shape (N, n), got {q.shape}, {qd.shape}, "
            f"{qdd.shape}"
        )
    if not (math.isfinite(dt) and dt > 0):
        raise BmcError(f"mid_period: dt: expected a number of s > 0, got {dt!r}")
    h = float(dt)
    q0, q1, d0, d1, a0, a1 = q[:-1], q[1:], qd[:-1], qd[1:], qdd[:-1], qdd[1:]
    q_mid = 0.5 * (q0 + q1) + (5.0 * h / 32.0) * (d0 - d1) + (h * h / 64.0) * (a0 + a1)
    qd_mid = (15.0 / (8.0 * h)) * (q1 - q0) - (7.0 / 16.0) * (d0 + d1) + (h / 32.0) * (a1 - a0)
    qdd_mid = (1.5 / h) * (d1 - d0) - 0.25 * (a0 + a1)
    return (
        np.vstack((q_mid, q[-1:])),
        np.vstack((qd_mid, qd[-1:])),
        np.vstack((qdd_mid, qdd[-1:])),
    )


if INTERPRETED:

    def linear(xp, fp, xq):  # interpreted: numpy's own loop, the same formula
        """:func:`numpy.interp` (the compiled kernel's formula), for queries in any order."""
        return np.interp(xq, xp, fp)
