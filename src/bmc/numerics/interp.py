"""Interpolation of sampled series whose end samples are values at rest (internal).

A motion of the paper's class starts and ends at rest, where ``sgn(eta_dot) = 0`` and the Coulomb
part of a torque (and of ``p``) steps. Strictly inside the record the series is smooth, so queries
there use a four-point (cubic Lagrange) stencil of *interior* samples only; a query exactly at an
end sample takes that sample. The stencil is computed once and applied to any number of series.
"""

from __future__ import annotations

import numba
import numpy as np

from bmc.errors import BmcError

__all__ = ["Stencil", "stencil"]


@numba.njit(cache=True)
def _locate(x, xq):  # pragma: no cover - compiled
    k = x.size
    m = xq.size
    index = np.empty((m, 4), dtype=np.int64)
    weight = np.empty((m, 4))
    j = 0
    for i in range(m):
        q = xq[i]
        if q <= x[0] or q >= x[k - 1]:
            node = 0 if q <= x[0] else k - 1
            for a in range(4):
                index[i, a] = node
                weight[i, a] = 0.25
            continue
        # Queries usually come in order: walk a few samples from the last interval, else bisect.
        for _ in range(4):
            if x[j] > q:
                j -= 1
            elif x[j + 1] <= q:
                j += 1
            else:
                break
        if not (x[j] <= q < x[j + 1]):
            j = np.searchsorted(x, q, side="right") - 1
        # The stencil j-1 … j+2 around interval j stays within the interior samples 1 … K-2.
        c = min(max(j, 2), k - 4)
        for a in range(4):
            index[i, a] = c - 1 + a
        for a in range(4):
            xa = x[c - 1 + a]
            w = 1.0
            for b in range(4):
                if a != b:
                    xb = x[c - 1 + b]
                    w *= (q - xb) / (xa - xb)
            weight[i, a] = w
    return index, weight


@numba.njit(cache=True)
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
        if y.ndim == 1:
            return _apply(self.index, self.weight, y[:, None])[:, 0]
        return _apply(self.index, self.weight, np.ascontiguousarray(y))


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
    return Stencil(*_locate(x, np.ascontiguousarray(xq, dtype=float)))
