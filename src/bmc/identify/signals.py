"""Signals for identification from trial logs: differentiated angles, speeds, valid samples."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_coeffs, savgol_filter

from bmc.errors import BmcError
from bmc.validation import finite_array, integer, number, set_fields

__all__ = ["DEFAULT_MIN_SPEED", "DifferentiationFilter", "LogSignals", "log_signals"]

# Time bases count as uniform when every step is within this fraction of the mean step: loose
# for rounding in a logged time column (1e-9 s in 1 ms), tight against dropped samples.
_UNIFORM_STEP = 1e-6


DEFAULT_MIN_SPEED = 0.05
"""Rows whose joint moves slower than this are left out of estimation, rad/s (module notes)."""


# Signal processing of logs.


@dataclass(frozen=True)
class DifferentiationFilter:
    """Zero-phase Savitzky–Golay smoothing and differentiation of logged signals.

    One local polynomial fit over a centred window gives the angle, velocity and acceleration
    from the measured angles; the same fit smooths the torque, so that both sides of eq. (5)
    pass the same zero-phase filter (module notes for the choice of the defaults).

    Parameters
    ----------
    window : float
        Length of the fit's window, s, > 0. Converted per log to the nearest odd number of
        samples, at least ``polyorder + 2``. Default 0.101 s (101 samples at 1 kHz): -3 dB at
        16.8 Hz for the fit, 12.4 Hz for the velocity and 14.0 Hz for the acceleration.
    polyorder : int
        Degree of the local polynomial, 2–6. Default 4: exact for quartics, so the bias on a
        quintic motion is of sixth-derivative order.

    Raises
    ------
    BmcError
        If ``window`` is not a positive number or ``polyorder`` not an integer in [2, 6].
    """

    window: float = 0.101
    polyorder: int = 4

    def __post_init__(self) -> None:
        s = "DifferentiationFilter"
        set_fields(
            self,
            window=number(f"{s}.window", self.window, low=0.0, low_open=True, unit="s"),
            polyorder=integer(f"{s}.polyorder", self.polyorder, low=2, high=6),
        )

    def window_samples(self, dt: float) -> int:
        """The window as an odd number of samples at sample period ``dt``.

        Parameters
        ----------
        dt : float
            Sample period, s, > 0.

        Returns
        -------
        int
            Odd, at least ``polyorder + 2`` (rounded up to odd).
        """
        n = 2 * round(0.5 * (self.window / dt - 1.0)) + 1
        least = self.polyorder + 2 + (self.polyorder + 1) % 2
        return max(n, least)

    def smooth(self, x: np.ndarray, dt: float, deriv: int = 0) -> np.ndarray:
        """Smooth (``deriv = 0``) or differentiate a time-major series with the fit.

        Parameters
        ----------
        x : numpy.ndarray, shape (N, n)
            Uniformly sampled series, time-major.
        dt : float
            Sample period, s.
        deriv : int
            Order of the derivative, 0, 1 or 2.

        Returns
        -------
        numpy.ndarray, shape (N, n)
            The fitted value or derivative (units of ``x`` per s**deriv). Within half a window of
            either end the fit is the polynomial of the end window (``mode="interp"``).
        """
        n = self.window_samples(dt)
        if x.shape[0] < n:
            raise BmcError(
                f"DifferentiationFilter: expected at least {n} samples (the {self.window:g} s "
                f"window), got {x.shape[0]}"
            )
        return savgol_filter(x, n, self.polyorder, deriv=deriv, delta=dt, axis=0, mode="interp")

    def cutoff(self, dt: float, deriv: int = 0) -> float:
        """The -3 dB frequency of the fit, or of a derivative relative to ideal differentiation.

        Parameters
        ----------
        dt : float
            Sample period, s.
        deriv : int
            0, 1 or 2.

        Returns
        -------
        float
            Frequency, Hz, where the filter's gain first falls to ``1/sqrt(2)`` of the ideal.
        """
        n = self.window_samples(dt)
        c = savgol_coeffs(n, self.polyorder, deriv=deriv, delta=dt, use="dot")
        f = np.linspace(0.0, 0.5 / dt, 20001)[1:]
        k = np.arange(n) - n // 2
        response = np.exp(1j * 2.0 * np.pi * np.outer(f, k) * dt) @ c
        ideal = (1j * 2.0 * np.pi * f) ** deriv
        gain = np.abs(response / ideal)
        below = np.flatnonzero(gain < 1.0 / np.sqrt(2.0))
        return float(f[below[0]]) if below.size else float(f[-1])


@dataclass(frozen=True, eq=False)
class LogSignals:
    """The signals of one log ready for eq. (5): filtered state, aligned torque, rows kept.

    Parameters
    ----------
    t : numpy.ndarray, shape (N,)
        Sample times, s.
    q, qd, qdd : numpy.ndarray, shape (N, n_joints)
        Angles (rad), velocities (rad/s), accelerations (rad/s²) from the measured angles.
    torque : numpy.ndarray, shape (N, n_joints)
        Applied torque moved half a period earlier and smoothed by the same fit, N·m.
    valid : numpy.ndarray of bool, shape (N, n_joints)
        Whether row ``j`` of sample ``k`` enters estimation (module notes, ``min_speed``).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    torque: np.ndarray
    valid: np.ndarray

    def __post_init__(self) -> None:
        t = finite_array("LogSignals.t", self.t, (None,))
        set_fields(self, t=t)
        nj = None
        for name in ("q", "qd", "qdd", "torque"):
            value = finite_array(f"LogSignals.{name}", getattr(self, name), (t.size, nj))
            nj = value.shape[1]
            object.__setattr__(self, name, value)
        valid = np.array(self.valid, dtype=bool)
        if valid.shape != (t.size, nj):
            raise BmcError(f"LogSignals.valid: expected shape ({t.size}, {nj}), got {valid.shape}")
        valid.setflags(write=False)
        set_fields(self, valid=valid)

    @property
    def n_rows(self) -> int:
        """Number of rows ``(k, j)`` kept for estimation.

        Returns
        -------
        int
        """
        return int(np.count_nonzero(self.valid))


def _log_arrays(log, where: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """``t, q, torque`` of a log (any object with those fields) and its sample period."""
    missing = [name for name in ("t", "q", "torque") if not hasattr(log, name)]
    if missing:
        raise BmcError(
            f"{where}: expected a TrialLog (fields t, q, torque), "
            f"got {type(log).__name__} without {', '.join(missing)}"
        )
    t = finite_array(f"{where}.t", log.t, (None,))
    if t.size < 2:
        raise BmcError(f"{where}.t: expected at least 2 samples, got {t.size}")
    q = finite_array(f"{where}.q", log.q, (t.size, None))
    torque = finite_array(f"{where}.torque", log.torque, (t.size, q.shape[1]))
    steps = np.diff(t)
    dt = float(np.mean(steps))
    if dt <= 0 or np.max(np.abs(steps - dt)) > _UNIFORM_STEP * dt:
        k = int(np.argmax(np.abs(steps - dt)))
        raise BmcError(
            f"{where}.t: expected uniformly increasing times, got a step of {steps[k]:.9g} s "
            f"at sample {k} against a mean of {dt:.9g} s"
        )
    return t, q, torque, dt


def _check_speed(min_speed) -> float:
    return number("min_speed", min_speed, low=0.0, unit="rad/s")


def _check_filter(filt) -> DifferentiationFilter:
    if filt is None:
        return DifferentiationFilter()
    if not isinstance(filt, DifferentiationFilter):
        raise BmcError(f"filter: expected a DifferentiationFilter, got {type(filt).__name__}")
    return filt


def _erode(ok: np.ndarray, half: int) -> np.ndarray:
    """``ok[k]`` and all of ``ok[k-half : k+half+1]`` inside the series, per column."""
    n = ok.shape[0]
    # A run of True of length >= 2 half + 1 centred on k, counted with a cumulative sum.
    c = np.concatenate((np.zeros((1, ok.shape[1]), dtype=np.int64), np.cumsum(ok, axis=0)))
    out = np.zeros_like(ok)
    if n > 2 * half:
        width = 2 * half + 1
        out[half : n - half] = (c[width:] - c[: n - width + 1]) == width
    return out


def log_signals(
    log, filter: DifferentiationFilter | None = None, min_speed=DEFAULT_MIN_SPEED
) -> LogSignals:
    """Filter one log for eq. (5): state from the measured angles, aligned torque, rows kept.

    Parameters
    ----------
    log : TrialLog
        A trial log, or any object with ``t`` (shape ``(N,)``, s, uniform), ``q`` (measured
        angles, shape ``(N, n_joints)``, rad) and ``torque`` (applied torque held over each
        period, shape ``(N, n_joints)``, N·m).
    filter : DifferentiationFilter, optional
        The zero-phase fit; the default one when ``None``.
    min_speed : float
        Rows whose joint is slower than this anywhere in the filter's window are left out, rad/s,
        >= 0 (:data:`DEFAULT_MIN_SPEED`).

    Returns
    -------
    LogSignals

    Raises
    ------
    BmcError
        If a field is missing, not finite, of the wrong shape, on a non-uniform time base, or the
        log is shorter than the filter's window.
    """
    return _log_signals(log, _check_filter(filter), _check_speed(min_speed), "log")


def _log_signals(log, filt: DifferentiationFilter, speed: float, where: str) -> LogSignals:
    """:func:`log_signals` with checked options; ``where`` names the log in messages."""
    t, q, torque, dt = _log_arrays(log, where)
    n = filt.window_samples(dt)
    if t.size < n:
        raise BmcError(
            f"{where}.t: expected at least {n} samples (the filter's {filt.window:g} s window at "
            f"{1.0 / dt:.6g} Hz), got {t.size}"
        )
    q_f = filt.smooth(q, dt, 0)
    qd_f = filt.smooth(q, dt, 1)
    qdd_f = filt.smooth(q, dt, 2)
    # u_k is held over [t_k, t_k+1): its average over [t_k - dt/2, t_k + dt/2] is the mean of two
    # neighbours, the torque that matches a centred estimate of the motion at t_k.
    held = torque.copy()
    held[1:] = 0.5 * (torque[1:] + torque[:-1])
    tau_f = filt.smooth(held, dt, 0)
    moving = np.abs(qd_f) >= speed
    if speed == 0.0:
        moving = qd_f != 0.0  # sgn(0) = 0 says nothing about the Coulomb constant
    # The filtered torque at k mixes samples k - n//2 - 1 … k + n//2 (window plus the shift).
    valid = _erode(moving, n // 2 + 1)
    return LogSignals(t=t, q=q_f, qd=qd_f, qdd=qdd_f, torque=tau_f, valid=valid)


def _signals(logs, filt, speed) -> list[LogSignals]:
    """Checked signals of a sequence of logs, naming the bad one."""
    if not isinstance(logs, Sequence) or isinstance(logs, str | bytes):
        logs = [logs]
    if len(logs) == 0:
        raise BmcError("logs: expected at least one trial log, got none")
    return [_log_signals(log, filt, speed, f"logs[{i}]") for i, log in enumerate(logs)]
