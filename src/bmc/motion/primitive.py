"""Motion primitives: the C² function ``eta(t)`` on ``[0, T]`` shared by the motions of a basis set.

The paper's primitive is the quintic of eq. (6); any C² function that starts at rest may replace it.
Times here are *primitive* times ``t`` in ``[0, T]``; derivatives are with respect to ``t``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from bmc.errors import BmcError
from bmc.numerics.compiled import INTERPRETED, frozen, njit
from bmc.validation import check_derivatives, set_fields

__all__ = ["CallablePrimitive", "Primitive", "Quintic", "quintic_at"]


@njit(cache=True)
def quintic_at(phi, big_t, t):  # pragma: no cover - compiled
    """Eq. (6) and its two derivatives at one primitive time (the one copy of the formula).

    Parameters
    ----------
    phi : float
        Amplitude, rad.
    big_t : float
        Duration ``T``, s.
    t : float
        Primitive time, s.

    Returns
    -------
    eta, eta_dot, eta_ddot : float
        rad, rad/s, rad/s².
    """
    s = t / big_t
    # Factored forms: exactly 0 speed and acceleration at s = 0 and s = 1 (the motion is at
    # rest there, and sgn(eta_dot) must be 0), which Horner's rule would miss by rounding.
    return (
        phi * (s * s * s) * (10.0 + s * (-15.0 + 6.0 * s)),
        phi / big_t * (s * s) * (30.0 + s * (-60.0 + 30.0 * s)),
        phi / big_t**2 * s * (60.0 + s * (-180.0 + 120.0 * s)),
    )


@njit(cache=True)
def _quintic(phi, big_t, t):  # pragma: no cover - compiled
    """Eq. (6) and its two derivatives in one pass (numpy would make a dozen temporaries)."""
    eta = np.empty_like(t)
    eta_dot = np.empty_like(t)
    eta_ddot = np.empty_like(t)
    for i in range(t.size):
        eta[i], eta_dot[i], eta_ddot[i] = quintic_at(phi, big_t, t[i])
    return eta, eta_dot, eta_ddot


def _check_duration(duration) -> None:
    # Below a microsecond T² and T⁻² leave double precision's comfortable range: a unit mistake.
    if not (np.isfinite(duration) and duration >= 1e-6):
        raise BmcError(f"primitive.duration: expected a number >= 1e-6 s, got {duration!r}")


class Primitive:
    """Interface of a motion primitive ``eta`` on ``[0, duration]`` (eq. 6 or a C² replacement).

    Subclasses define :attr:`duration` (``T``, s) and :meth:`derivatives`.
    """

    duration: float

    def derivatives(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``eta``, ``d eta/dt`` and ``d² eta/dt²`` at primitive times ``t``.

        Parameters
        ----------
        t : numpy.ndarray, shape (N,)
            Primitive times in ``[0, T]``, s.

        Returns
        -------
        eta, eta_dot, eta_ddot : numpy.ndarray, shape (N,)
            The primitive (rad) and its first two derivatives (rad/s, rad/s²).
        """
        raise NotImplementedError


@dataclass(frozen=True)
class Quintic(Primitive):
    """The paper's primitive, eq. (6): ``eta(t) = phi (6 s^5 - 15 s^4 + 10 s^3)``, ``s = t/T``.

    Parameters
    ----------
    amplitude : float
        ``phi``, rad, positive (motion direction is carried by the scales).
    duration : float
        ``T``, s, positive.
    """

    amplitude: float
    duration: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.amplitude) and self.amplitude > 0):
            raise BmcError(
                f"primitive.amplitude: expected a positive number, got {self.amplitude!r}"
            )
        _check_duration(self.duration)
        set_fields(self, amplitude=float(self.amplitude))
        set_fields(self, duration=float(self.duration))

    def derivatives(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``eta``, ``d eta/dt`` and ``d² eta/dt²`` of eq. (6) at primitive times ``t``.

        Parameters
        ----------
        t : numpy.ndarray, shape (N,)
            Primitive times in ``[0, T]``, s.

        Returns
        -------
        eta, eta_dot, eta_ddot : numpy.ndarray, shape (N,)
            rad, rad/s, rad/s².
        """
        t = np.asarray(t, dtype=float)
        flat = frozen(t.ravel())
        # quintic_at is arithmetic alone: interpreted, numpy runs it over the whole array.
        kernel = quintic_at if INTERPRETED else _quintic
        eta, eta_dot, eta_ddot = kernel(self.amplitude, self.duration, flat)
        # [()] gives scalars for a scalar t, as numpy's arithmetic did, and the arrays otherwise.
        shape = t.shape
        return eta.reshape(shape)[()], eta_dot.reshape(shape)[()], eta_ddot.reshape(shape)[()]


@dataclass(frozen=True)
class CallablePrimitive(Primitive):
    """A user's C² primitive given as vectorised callables with its first two derivatives.

    The motion must start at rest, ``d eta/dt (0) = 0``: eq. (19) writes the ``-alpha³ beta`` terms
    as integrals of ``p(t)`` from 0, which equals ``a eta_dot(t)`` only then.

    Parameters
    ----------
    eta, eta_dot, eta_ddot : callable
        Map primitive times (s, shape ``(N,)``) to ``eta`` (rad) and its derivatives.
    duration : float
        ``T``, s, positive.
    name : str, optional
        A label for messages and files.

    Raises
    ------
    BmcError
        If the callables are not C², disagree with each other, or ``eta_dot(0) != 0``.
    """

    eta: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    eta_dot: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    eta_ddot: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    duration: float = 1.0
    name: str = "callable"

    def __post_init__(self) -> None:
        _check_duration(self.duration)
        check_derivatives(
            f"primitive {self.name!r}", self.eta, self.eta_dot, self.eta_ddot, self.duration
        )
        grid = np.linspace(0.0, self.duration, 1001)
        speed = np.max(np.abs(self.eta_dot(grid)))
        start = float(np.asarray(self.eta_dot(np.zeros(1)))[0])
        if speed == 0.0:
            raise BmcError(f"primitive {self.name!r}: the primitive does not move on [0, T]")
        # Relative 1e-9: rounding of the user's formula, far below any real starting speed.
        if abs(start) > 1e-9 * speed:
            raise BmcError(
                f"primitive {self.name!r}: eta_dot(0) = {start:.3g}, expected 0 (start at rest)"
            )

    def derivatives(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the user's ``eta``, ``d eta/dt`` and ``d² eta/dt²`` at primitive times ``t``.

        Parameters
        ----------
        t : numpy.ndarray, shape (N,)
            Primitive times in ``[0, T]``, s.

        Returns
        -------
        eta, eta_dot, eta_ddot : numpy.ndarray, shape (N,)
            rad, rad/s, rad/s².
        """
        t = np.asarray(t, dtype=float)
        return (
            np.asarray(self.eta(t), dtype=float),
            np.asarray(self.eta_dot(t), dtype=float),
            np.asarray(self.eta_ddot(t), dtype=float),
        )
