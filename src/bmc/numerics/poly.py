"""Compiled polynomial evaluation shared by primitives and time scales (internal)."""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["horner"]


@numba.njit(cache=True)
def horner(coefficients, x):  # pragma: no cover - compiled
    """A polynomial and its first two derivatives at ``x`` by Horner's rule.

    Parameters
    ----------
    coefficients : numpy.ndarray, shape (K,)
        Lowest power first.
    x : numpy.ndarray, shape (N,)
        Points.

    Returns
    -------
    value, first, second : numpy.ndarray, shape (N,)
    """
    value = np.empty_like(x)
    first = np.empty_like(x)
    second = np.empty_like(x)
    for i in range(x.size):
        xi = x[i]
        v = d = dd = 0.0
        for k in range(coefficients.size - 1, -1, -1):
            dd = dd * xi + 2.0 * d
            d = d * xi + v
            v = v * xi + coefficients[k]
        value[i], first[i], second[i] = v, d, dd
    return value, first, second
