"""Compiled polynomial evaluation and inversion shared by primitives and time scales (internal)."""

from __future__ import annotations

import numpy as np

from bmc.numerics.compiled import INTERPRETED, njit

__all__ = ["NEWTON_ERROR", "horner", "horner_at", "horner_into"]

#: Newton's next error is about ``|p'' / (2 p')| step²``; once ``|p''/p'| step²`` is below this
#: everywhere (1e-14 in x's unit, seconds for a time scale) the roots are found.
NEWTON_ERROR = 2e-14


@njit(cache=True)
def _step(c, x, value, first, second):  # pragma: no cover - compiled
    """One step of Horner's rule for a polynomial and its first two derivatives: the one copy."""
    return value * x + c, first * x + value, second * x + 2.0 * first


@njit(cache=True)
def horner_at(coefficients, x):  # pragma: no cover - compiled
    """A polynomial and its first two derivatives at one point by Horner's rule.

    Parameters
    ----------
    coefficients : numpy.ndarray, shape (K,), or tuple of K floats
        Lowest power first. A tuple has its length in its type: the loop unrolls, and a loop
        over points that calls this vectorises.
    x : float
        The point.

    Returns
    -------
    value, first, second : float
    """
    value, first, second = 0.0, 0.0, 0.0
    for k in range(len(coefficients) - 1, -1, -1):
        value, first, second = _step(coefficients[k], x, value, first, second)
    return value, first, second


@njit(cache=True)
def horner_into(coefficients, x, value, first, second):  # pragma: no cover - compiled
    """:func:`horner_at` at every point of ``x``, into ``value``, ``first`` and ``second``.

    Parameters
    ----------
    coefficients : numpy.ndarray, shape (K,)
        Lowest power first.
    x : numpy.ndarray, shape (N,)
        Points.
    value, first, second : numpy.ndarray, shape (>= N,)
        Overwritten (their first N entries) by the polynomial and its two derivatives.
    """
    n = x.size
    value[:n] = 0.0
    first[:n] = 0.0
    second[:n] = 0.0
    # Points innermost: each coefficient's step is one vectorised pass over the points.
    for k in range(coefficients.size - 1, -1, -1):
        c = coefficients[k]
        for i in range(n):
            value[i], first[i], second[i] = _step(c, x[i], value[i], first[i], second[i])


@njit(cache=True)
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
    value, first, second = np.empty_like(x), np.empty_like(x), np.empty_like(x)
    horner_into(coefficients, x, value, first, second)
    return value, first, second


def _horner_by_arrays(coefficients, x):
    """:func:`horner` one whole-array :func:`_step` per coefficient: what runs interpreted,
    where the loop over points as plain Python costs ~1 µs a point."""
    x = np.asarray(x, dtype=float)
    value, first, second = np.zeros_like(x), np.zeros_like(x), np.zeros_like(x)
    for c in np.asarray(coefficients, dtype=float)[::-1]:
        value, first, second = _step(c, x, value, first, second)
    return value, first, second


if INTERPRETED:
    horner = _horner_by_arrays  # the same steps, numpy looping over the points
