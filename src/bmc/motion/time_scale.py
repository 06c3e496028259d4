"""Time-scale functions ``r(t)`` that map primitive time to a motion's real time (eqs. 8–11, 16).

A time scale must satisfy conditions (9) on ``[0, T]``: (i) ``r(0) = 0``; (ii) ``r`` is C²;
(iii) ``0 < dr/dt < inf``. From it come ``alpha = 1 / (dr/dt)`` and ``beta = d²r/dt²`` (eq. 16),
and the inverse map from real time back to primitive time.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from bmc.errors import BmcError
from bmc.numerics.compiled import INTERPRETED, njit
from bmc.numerics.interp import linear
from bmc.numerics.poly import NEWTON_ERROR, horner, horner_at
from bmc.validation import check_derivatives, finite_array, number, set_fields

__all__ = [
    "INVERSE_FAILURE",
    "CallableTimeScale",
    "Linear",
    "Polynomial",
    "TimeScale",
    "invert_polynomial",
    "refine_inverse",
    "snapped",
]

# Condition (9)(i) holds when |r(0)| is below this, s: rounding of coefficients, not a shift.
_ORIGIN_TOLERANCE_S = 1e-12

# Newton steps at most when inverting r(t); a C² time scale converges in a handful.
_NEWTON_STEPS = 50

# Samples of the table of r on [0, T] whose linear interpolation starts Newton within ~1e-5 s.
_INVERSE_TABLE_SAMPLES = 257


@njit(cache=True, error_model="numpy")
def refine_inverse(coefficients, real, t, end, duration):  # pragma: no cover - compiled
    """Primitive times at which a polynomial time scale ``r(t)`` equals real times, from guesses.

    A linear ``r`` (two coefficients) is inverted exactly; a higher degree by Newton's method
    from the guesses, to 1e-13 s or better. Real times within rounding of ``0`` or ``r(T)`` map
    to the ends, where the motion is at rest.

    Parameters
    ----------
    coefficients : numpy.ndarray, shape (K,), or tuple of K floats
        ``r``'s coefficients, lowest power first, ``K >= 2``, increasing on ``[0, T]``. As a
        tuple, the degree is compiled in and each Newton step is one vectorised pass.
    real : numpy.ndarray, shape (M,)
        Real times in ``[0, r(T)]``, s.
    t : numpy.ndarray, shape (M,)
        Guesses (unused for a linear ``r``); overwritten by the primitive times in ``[0, T]``, s.
    end : float
        ``r(T)``, s.
    duration : float
        The primitive's duration ``T``, s.

    Returns
    -------
    bool
        Whether Newton's method converged at every real time (always, for a linear ``r``): the
        estimated next step error ``|r''/(2r')| step²`` fell below 1e-14 s everywhere.
    """
    n = real.size
    if len(coefficients) == 2:
        for i in range(n):
            t[i] = min(max((real[i] - coefficients[0]) / coefficients[1], 0.0), duration)
        return True
    converged = False
    for _ in range(_NEWTON_STEPS):
        # Every point steps until all have converged; the test is an OR over the pass, without
        # branches, so that the pass vectorises. A NaN error fails it.
        pending = False
        for i in range(n):
            value, first, second = horner_at(coefficients, t[i])
            step = (value - real[i]) / first
            t[i] = min(max(t[i] - step, 0.0), duration)
            pending |= not (abs(second / first) * step * step < NEWTON_ERROR)
        if not pending:
            converged = True
            break
    for i in range(n):
        t[i] = snapped(real[i], t[i], end, duration)
    return converged


@njit(cache=True, error_model="numpy")
def invert_polynomial(coefficients, real, duration):  # pragma: no cover - compiled
    """:func:`refine_inverse` from guesses interpolated in a table of ``r``'s inverse.

    Parameters
    ----------
    coefficients : numpy.ndarray, shape (K,)
        ``r``'s coefficients, lowest power first, ``K >= 2``, increasing on ``[0, T]``.
    real : numpy.ndarray, shape (M,)
        Real times in ``[0, r(T)]``, s, in any order.
    duration : float
        The primitive's duration ``T``, s.

    Returns
    -------
    t : numpy.ndarray, shape (M,)
        Primitive times in ``[0, T]``, s.
    converged : bool
        Whether Newton's method converged at every real time.
    """
    grid = np.linspace(0.0, duration, _INVERSE_TABLE_SAMPLES)
    # Linear interpolation of the inverse table starts Newton within ~1e-5 s of the root.
    t = linear(horner(coefficients, grid)[0], grid, real)
    end = horner_at(coefficients, duration)[0]
    converged = refine_inverse(coefficients, real, t, end, duration)
    return t, converged


@njit(cache=True)
def snapped(real, t, end, duration):  # pragma: no cover - compiled
    """``t`` clipped to ``[0, T]``, or the end itself for a real time at ``0`` or ``r(T)``.

    Parameters
    ----------
    real : float
        Real time, s.
    t : float
        Its primitive time, s.
    end : float
        ``r(T)``, s.
    duration : float
        ``T``, s.

    Returns
    -------
    float
    """
    low, high = _snap_limits(end)
    if real <= low:
        return 0.0
    if real >= high:
        return duration
    return min(max(t, 0.0), duration)


@njit(cache=True)
def _snap_limits(end):  # pragma: no cover - compiled
    """Real times at or below the first, at or above the second, are the ends ``0``, ``r(T)``
    to rounding: there the motion is at rest."""
    snap = 1e-12 * max(end, 1.0)
    return snap, end - snap


@njit(cache=True)
def _snap_to_ends(real, t, end, duration):  # pragma: no cover - compiled
    for i in range(real.size):
        t[i] = snapped(real[i], t[i], end, duration)


def _snap_to_ends_by_arrays(real, t, end, duration):
    """:func:`_snap_to_ends` by whole arrays: what runs interpreted."""
    low, high = _snap_limits(end)
    t[:] = np.where(real <= low, 0.0, np.where(real >= high, duration, np.clip(t, 0.0, duration)))


if INTERPRETED:
    _snap_to_ends = _snap_to_ends_by_arrays  # snapped(), numpy looping over times


#: The message when the inverse of ``r(t)`` fails to converge.
INVERSE_FAILURE = "time_scale: the inverse of r(t) did not converge; is r(t) smooth?"


class TimeScale:
    """Interface of a time-scale function ``r(t)``; subclasses define :meth:`derivatives`."""

    def derivatives(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``r``, ``dr/dt`` and ``d²r/dt²`` at primitive times ``t``.

        Parameters
        ----------
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        r, dr, ddr : numpy.ndarray, shape (N,)
            Real time (s), its rate (s/s) and its second derivative (1/s).
        """
        raise NotImplementedError

    @property
    def is_linear(self) -> bool:
        """Whether ``beta = d²r/dt² = 0`` everywhere (the basis motions of eq. 23 need it).

        Returns
        -------
        bool
        """
        return False

    @property
    def polynomial_coefficients(self) -> np.ndarray | None:
        """``r``'s coefficients, lowest power first, when ``r`` is a polynomial; else ``None``.

        Compiled code (:func:`invert_polynomial`, the composition's fused pass) evaluates a
        polynomial time scale from them.

        Returns
        -------
        numpy.ndarray, shape (K,), or None
        """
        return None

    def alpha_beta(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``alpha = 1/(dr/dt)`` and ``beta = d²r/dt²`` of eq. (16) at primitive times ``t``.

        Parameters
        ----------
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        alpha, beta : numpy.ndarray, shape (N,)
            Dimensionless, and 1/s.
        """
        _, dr, ddr = self.derivatives(np.asarray(t, dtype=float))
        return 1.0 / dr, ddr

    def validate(self, duration: float, what: str = "time_scale") -> None:
        """Check conditions (9) on ``[0, duration]``.

        Parameters
        ----------
        duration : float
            The primitive's duration ``T``, s.
        what : str, optional
            Name of the field, for the message.

        Raises
        ------
        BmcError
            Naming the condition that fails and the primitive time where it fails.
        """
        with np.errstate(all="ignore"):  # an overflow is reported below as the failed condition
            self._validate(duration, what)

    def _validate(self, duration: float, what: str) -> None:
        r0 = float(self.derivatives(np.zeros(1))[0][0])
        if abs(r0) > _ORIGIN_TOLERANCE_S:
            raise BmcError(f"{what}: condition (9)(i) r(0) = 0 fails, r(0) = {r0:.6g} s")
        self._check_c2(duration, what)
        t, rate = self._rate_extremes(duration)
        i = int(np.argmin(rate))
        if not rate[i] > 0.0:
            raise BmcError(
                f"{what}: condition (9)(iii) dr/dt > 0 fails at t = {t[i]:.6g} s "
                f"(dr/dt = {rate[i]:.6g}); the time scale must increase on [0, {duration:g}] s"
            )
        grid = np.linspace(0.0, duration, 201)
        r, dr, ddr = self.derivatives(grid)
        bad = ~(np.isfinite(r) & np.isfinite(dr) & np.isfinite(ddr))
        if np.any(bad):
            k = int(np.argmax(bad))
            raise BmcError(
                f"{what}: condition (9)(iii) dr/dt < inf fails near t = {grid[k]:.6g} s "
                "(r, dr/dt or d²r/dt² overflows)"
            )

    def _check_c2(self, duration: float, what: str) -> None:
        """Check condition (9)(ii); closed forms are C² by construction."""

    def _rate_extremes(self, duration: float) -> tuple[np.ndarray, np.ndarray]:
        """Primitive times that include the minimum of ``dr/dt`` on ``[0, T]``, and the rates."""
        t = np.linspace(0.0, duration, 20001)
        return t, self.derivatives(t)[1]

    def primitive_time(self, real: np.ndarray, duration: float) -> np.ndarray:
        """Invert ``r``: the primitive times at which ``r(t)`` equals the given real times.

        Newton iteration from an interpolated table of ``r``'s inverse, to 1e-13 s or better;
        compiled (:func:`invert_polynomial`) for a polynomial ``r``, exact for a linear one.

        Parameters
        ----------
        real : numpy.ndarray, shape (M,)
            Real times in ``[0, r(T)]``, s.
        duration : float
            The primitive's duration ``T``, s.

        Returns
        -------
        numpy.ndarray, shape (M,)
            Primitive times in ``[0, T]``, s.
        """
        real = np.ascontiguousarray(real, dtype=float)
        coefficients = self.polynomial_coefficients
        # Interpreted, Newton's method over whole arrays (below) beats the kernel's loop over
        # the times, ~10 µs a time as plain Python; a linear r is inverted exactly either way.
        if coefficients is not None and (not INTERPRETED or coefficients.size == 2):
            _check_range(real, self.end_time(duration))
            t, converged = invert_polynomial(coefficients, real, float(duration))
            if not converged:
                raise BmcError(INVERSE_FAILURE)
            return t
        grid = np.linspace(0.0, duration, _INVERSE_TABLE_SAMPLES)
        table = self.derivatives(grid)[0]
        _check_range(real, table[-1])
        # Linear interpolation of the inverse table starts Newton within ~1e-5 s of the root.
        t = linear(table, grid, real)
        if not self._newton(real, t, duration):
            raise BmcError(INVERSE_FAILURE)
        _snap_to_ends(real, t, float(table[-1]), float(duration))
        return t

    def _newton(self, real: np.ndarray, t: np.ndarray, duration: float) -> bool:
        """Refine ``t`` in place toward ``r(t) = real``; whether it converged in 50 steps."""
        for _ in range(_NEWTON_STEPS):
            r, dr, ddr = self.derivatives(t)
            step = (r - real) / dr
            t[:] = np.clip(t - step, 0.0, duration)
            if np.max(np.abs(ddr / dr) * step**2, initial=0.0) < NEWTON_ERROR:
                return True
        return False

    def end_time(self, duration: float) -> float:
        """The real duration ``r(T)``, s.

        Parameters
        ----------
        duration : float
            The primitive's duration ``T``, s.

        Returns
        -------
        float
        """
        return float(self.derivatives(np.array([float(duration)]))[0][0])


def _check_range(real: np.ndarray, end: float) -> None:
    # Real times may stand a rounding error outside [0, r(T)]; further is a caller's mistake.
    slack = 1e-9 * max(end, 1.0)
    if real.size and (np.min(real) < -slack or np.max(real) > end + slack):
        raise BmcError(
            f"real time: expected values in [0, {end:.9g}] s, got [{np.min(real):.9g}, "
            f"{np.max(real):.9g}] s"
        )


@dataclass(frozen=True)
class Linear(TimeScale):
    """A linear time scale ``r(t) = slope * t`` (the basis motions of eq. 23, ``gamma_i t``).

    Parameters
    ----------
    slope : float
        ``gamma = dr/dt``, dimensionless (s/s), > 0; a file's ``time_scale.rate``.
    """

    slope: float

    def __post_init__(self) -> None:
        set_fields(self, slope=number("Linear.slope", self.slope, low=0.0, low_open=True))

    @property
    def is_linear(self) -> bool:
        """Always true: ``beta = 0``.

        Returns
        -------
        bool
        """
        return True

    @property
    def polynomial_coefficients(self) -> np.ndarray:
        """``[0, rate]``.

        Returns
        -------
        numpy.ndarray, shape (2,)
        """
        return np.array([0.0, self.slope])

    def _validate(self, duration: float, what: str) -> None:
        # r(t) = slope t meets (9)(i)-(iii) for any finite slope > 0 (checked on construction):
        # only r(T) can overflow. Sampling it as the general check does would cost a basis
        # design thousands of evaluations for nothing.
        if not math.isfinite(self.slope * duration):
            raise BmcError(
                f"{what}: condition (9)(iii) dr/dt < inf fails near t = {duration:.6g} s "
                "(r, dr/dt or d²r/dt² overflows)"
            )

    def derivatives(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``slope t``, ``slope`` and ``0`` at primitive times ``t``.

        Parameters
        ----------
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        r, dr, ddr : numpy.ndarray, shape (N,)
        """
        t = np.asarray(t, dtype=float)
        return self.slope * t, np.full_like(t, self.slope), np.zeros_like(t)


@dataclass(frozen=True)
class Polynomial(TimeScale):
    """A polynomial time scale, coefficients lowest power first: ``r(t) = sum c_k t^k``.

    The paper's Case 1, ``0.275 t³ − 0.475 t² + 1.1 t``, is
    ``Polynomial((0.0, 1.1, -0.475, 0.275))``.

    Parameters
    ----------
    coefficients : sequence of float
        ``c_0, c_1, …``; ``c_0`` must be 0 (condition 9(i)).
    """

    coefficients: tuple[float, ...]

    def __post_init__(self) -> None:
        c = finite_array("time_scale.coefficients", self.coefficients, (None,))
        if c.size < 2:
            raise BmcError(
                "time_scale.coefficients: expected at least 2 coefficients [c0, c1, ...], "
                f"got {list(c)}"
            )
        set_fields(self, coefficients=tuple(float(x) for x in c))

    @property
    def is_linear(self) -> bool:
        """Whether every coefficient above the first power is zero.

        Returns
        -------
        bool
        """
        return all(c == 0.0 for c in self.coefficients[2:])

    @property
    def polynomial_coefficients(self) -> np.ndarray:
        """The coefficients, lowest power first.

        Returns
        -------
        numpy.ndarray, shape (K,)
        """
        return np.array(self.coefficients)

    def derivatives(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``r``, ``dr/dt`` and ``d²r/dt²`` by Horner's rule at primitive times ``t``.

        Parameters
        ----------
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        r, dr, ddr : numpy.ndarray, shape (N,)
        """
        return horner(np.asarray(self.coefficients), np.ascontiguousarray(t, dtype=float))

    def end_time(self, duration: float) -> float:
        """The real duration ``r(T)``, s.

        Parameters
        ----------
        duration : float
            The primitive's duration ``T``, s.

        Returns
        -------
        float
        """
        return horner_at(self.polynomial_coefficients, float(duration))[0]

    def _rate_extremes(self, duration: float) -> tuple[np.ndarray, np.ndarray]:
        # The minimum of a polynomial rate on [0, T] is at an end or where d²r/dt² = 0.
        c = np.asarray(self.coefficients)
        rate = np.polynomial.Polynomial(c).deriv()
        crit = rate.deriv().roots() if c.size > 2 else np.array([])
        crit = np.real(crit[np.abs(np.imag(crit)) < 1e-12])
        t = np.concatenate(([0.0, duration], crit[(crit > 0.0) & (crit < duration)]))
        return t, rate(t)


@dataclass(frozen=True)
class CallableTimeScale(TimeScale):
    """A user's C² time scale given as vectorised callables ``r``, ``dr/dt``, ``d²r/dt²``.

    Parameters
    ----------
    r, dr, ddr : callable
        Map primitive times (s, shape ``(N,)``) to real time (s) and its derivatives.
    name : str, optional
        A label for messages.
    """

    r: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    dr: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    ddr: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    name: str = "callable"

    def derivatives(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the user's ``r``, ``dr/dt`` and ``d²r/dt²`` at primitive times ``t``.

        Parameters
        ----------
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        r, dr, ddr : numpy.ndarray, shape (N,)
        """
        t = np.asarray(t, dtype=float)
        return (
            np.asarray(self.r(t), dtype=float),
            np.asarray(self.dr(t), dtype=float),
            np.asarray(self.ddr(t), dtype=float),
        )

    def _check_c2(self, duration: float, what: str) -> None:
        check_derivatives(f"{what} {self.name!r}", self.r, self.dr, self.ddr, duration)
