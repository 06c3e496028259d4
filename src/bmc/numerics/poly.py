"""Compiled polynomial evaluation and inversion shared by primitives and time scales (internal)."""

from __future__ import annotations

import numpy as np

from bmc.numerics.compiled import njit

__all__ = ["NEWTON_ERROR", "horner", "newton_inverse"]

#: Newton's next error is about ``|p'' / (2 p')| step²``; once ``|p''/p'| step²`` is below this
#: everywhere (1e-14 in x's unit, seconds for a time scale) the roots are found.
NEWTON_ERROR = 2e-14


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
    value = np.zeros_like(x)
    first = np.zeros_like(x)
    second = np.zeros_like(x)
    # Points innermost: each coefficient's step is one vectorised pass over the points.
    for k in range(coefficients.size - 1, -1, -1):
        c = coefficients[k]
        for i in range(x.size):
            xi = x[i]
            second[i] = second[i] * xi + 2.0 * first[i]
            first[i] = first[i] * xi + value[i]
            value[i] = value[i] * xi + c
    return value, first, second


@njit(cache=True, error_model="numpy")
def newton_inverse(coefficients, y, x, upper, max_iterations):  # pragma: no cover - compiled
    """Solve ``p(x) = y`` for increasing ``p`` on ``[0, upper]`` by Newton's method from ``x``.

    Parameters
    ----------
    coefficients : numpy.ndarray, shape (K,)
        ``p``, lowest power first.
    y : numpy.ndarray, shape (N,)
        Values to invert.
    x : numpy.ndarray, shape (N,)
        Starting points; overwritten by the roots, each clipped to ``[0, upper]``.
    upper : float
        Upper end of the domain.
    max_iterations : int
        Iterations at most.

    Returns
    -------
    bool
        Whether every point converged: the estimated next step error ``|p''/(2p')| step²`` fell
        below 1e-14 everywhere.
    """
    error = np.empty_like(x)
    for _ in range(max_iterations):
        value, first, second = horner(coefficients, x)
        # Branch-free, so that the pass vectorises; the reduction follows.
        for i in range(x.size):
            step = (value[i] - y[i]) / first[i]
            x[i] = min(max(x[i] - step, 0.0), upper)
            error[i] = abs(second[i] / first[i]) * step * step
        # np.max propagates NaN, which then fails the test, as in numpy.
        if x.size == 0 or np.max(error) < NEWTON_ERROR:
            return True
    return False
