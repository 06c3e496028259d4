"""The computed-torque baseline (CTM): estimate the constants of eq. (5), then feed eq. (5) forward.

The paper compares BMC with the computed-torque method, whose parameters it found by online
estimation (Section IV, Fig. 8). This module gives that baseline the data BMC gets: the trial
logs of the basis motions, of which a real robot records only the *measured* angles and the
applied torque.

Eq. (5) is linear in its seven constants, ``tau = Y(q, q̇, q̈) θ`` (:func:`regressor`) with::

    θ = [a11, a, a22, d1, d2, rho1, rho2]            (THETA_NAMES; eq. 22's order, a once)

    Y row 1 = [q̈1, (2 q̈1 + q̈2) c2 - (2 q̇1 q̇2 + q̇2²) s2, q̈2,       q̇1, 0,  sgn q̇1, 0     ]
    Y row 2 = [0,  q̈1 c2 + q̇1² s2,                       q̈1 + q̈2, 0,  q̇2, 0,      sgn q̇2]

Signal processing (:class:`DifferentiationFilter`, :func:`log_signals`)
    Angles, velocities and accelerations come from the measured angles by one Savitzky–Golay fit
    (a local least-squares polynomial over a centred window, so zero phase), window 0.101 s and
    degree 4 by default. At 1 kHz its gain falls to -3 dB at 16.8 Hz for the smoothed value and at
    12.4 and 14.0 Hz (relative to ideal differentiation) for the velocity and the acceleration.
    The paper's motions (quintics of 2–3 s) carry their content below 2 Hz, where the gains are
    within 2e-6 (value), 3.2e-4 (velocity) and 2.0e-4 (acceleration) of ideal; the encoder's
    quantisation and the feedback's noise are spread up to the 500 Hz Nyquist frequency and are
    cut. Degree 2 would bias the estimate (2e-3 relative on a 0.1 s window, degree 4 2e-6), and a
    0.021 s window would pass 52 times the white noise into the acceleration (noise gains 4.8e4
    against 920 s⁻²).
    The torque is the *applied* torque ``TrialLog.torque`` (feedforward plus feedback after the
    limits), first moved half a control period earlier, ``(u[k-1] + u[k]) / 2``, because ``u_k``
    is held over ``[t_k, t_{k+1})`` and so acts on average at ``t_k + dt/2`` (without the move,
    the estimates of the paper condition err by up to 7e-3, with it by 2e-6); then smoothed by the
    same fit, so that torque and motion pass the same zero-phase window and stay aligned.

Samples kept (``min_speed``)
    Row ``j`` of sample ``k`` is used only if ``|q̇_j| >= min_speed`` at every sample the filter
    mixes into sample ``k`` (the window plus the half-sample shift), and the window lies inside
    the log: there ``sgn q̇_j`` of eq. (5) has one value, a real arm is not sticking, and the
    filter has no edge. The default ``0.05 rad/s`` is 25 times the velocity scale of the
    simulated plant's ``tanh`` friction (which then differs from ``sgn`` by under 1e-20 N·m)
    and 3 000 times the RMS error of the filtered velocity in the ``noise`` condition
    (1.6e-5 rad/s, against 2.0e-3 rad/s in the logged velocity).

Batch estimation (:func:`estimate`)
    Linear least squares on the stacked rows of one or more logs, each column scaled to unit
    norm (the reported condition number is that of the scaled regressor).

Recursive estimation (:func:`estimate_recursive`)
    Recursive least squares with a forgetting factor over the same rows, sample by sample in log
    order, as an online estimator would run. With no forgetting it reaches the batch estimate
    (up to the prior ``initial_covariance``). It runs on the zero-phase signals above, so it
    replays logs; a controller estimating online would need causal filters and their delay.

CTM feedforward (:func:`ctm_torque`)
    Eq. (5) with the estimates along a target's reference, on its real-time control grid.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.signal import savgol_coeffs, savgol_filter

from bmc._checks import finite_array
from bmc.errors import BmcError
from bmc.motion import Motion, Trajectory, real_time_grid
from bmc.plants.base import Reference
from bmc.plants.two_link import PaperParameters

__all__ = [
    "DEFAULT_MIN_SPEED",
    "MAX_CONDITION",
    "THETA_NAMES",
    "DifferentiationFilter",
    "Identification",
    "LogSignals",
    "ModelIdentification",
    "RecursiveIdentification",
    "ctm_torque",
    "estimate",
    "estimate_model",
    "estimate_recursive",
    "from_theta",
    "log_signals",
    "regressor",
    "to_theta",
]

THETA_NAMES = ("a11", "a", "a22", "d1", "d2", "rho1", "rho2")
"""Order of the parameter vector ``θ`` of :func:`regressor`: eq. (22)'s constants, ``a`` once."""

DEFAULT_MIN_SPEED = 0.05
"""Rows whose joint moves slower than this are left out of estimation, rad/s (module notes)."""

MAX_CONDITION = 1e8
"""Largest condition number of the column-scaled regressor accepted; above it the data do not
determine every constant (a joint that never moves, a posture that never changes), and the
estimate would be noise."""

# A constant belongs to a poorly determined direction when its share of the weakest right
# singular vector is at least this: with seven unknowns an even spread is 1/sqrt(7) = 0.38.
_NULL_SHARE = 0.3

# Time bases count as uniform when every step is within this fraction of the mean step: loose
# for rounding in a logged time column (1e-9 s in 1 ms), tight against dropped samples.
_UNIFORM_STEP = 1e-6


# ---------------------------------------------------------------------------------------------
# Parameters as a vector.
# ---------------------------------------------------------------------------------------------


def to_theta(parameters: PaperParameters) -> np.ndarray:
    """The parameter vector ``θ`` of :func:`regressor` from eq. (5)'s constants.

    Parameters
    ----------
    parameters : PaperParameters
        The constants of eq. (5).

    Returns
    -------
    numpy.ndarray, shape (7,)
        ``[a11, a, a22, d1, d2, rho1, rho2]`` (:data:`THETA_NAMES`): kg·m² for the first three,
        N·m·s/rad, N·m·s/rad, N·m, N·m.
    """
    if not isinstance(parameters, PaperParameters):
        raise BmcError(f"parameters: expected a PaperParameters, got {type(parameters).__name__}")
    return np.array([getattr(parameters, name) for name in THETA_NAMES])


def from_theta(theta) -> PaperParameters:
    """Eq. (5)'s constants from a parameter vector ``θ`` ordered as :data:`THETA_NAMES`.

    Parameters
    ----------
    theta : array_like, shape (7,)
        ``[a11, a, a22, d1, d2, rho1, rho2]``.

    Returns
    -------
    PaperParameters
    """
    theta = finite_array("theta", theta, (len(THETA_NAMES),))
    return PaperParameters(**{name: float(v) for name, v in zip(THETA_NAMES, theta, strict=True)})


# ---------------------------------------------------------------------------------------------
# The regressor of eq. (5).
# ---------------------------------------------------------------------------------------------


def _state(name: str, value, n: int | None, n_joints: int | None = 2) -> np.ndarray:
    """A finite series of shape ``(n, n_joints)`` (two joints for eq. 5), or raise naming it."""
    return finite_array(name, value, (n, n_joints))


def regressor(q, qd, qdd) -> np.ndarray:
    """The regressor ``Y`` of eq. (5): ``tau = Y(q, q̇, q̈) θ`` with ``θ`` as :data:`THETA_NAMES`.

    Coulomb friction enters as ``sgn(q̇)`` (zero at rest), as in eq. (5).

    Parameters
    ----------
    q, qd, qdd : array_like, shape (N, 2)
        Joint angles (rad), velocities (rad/s) and accelerations (rad/s²).

    Returns
    -------
    numpy.ndarray, shape (N, 2, 7)
        ``Y[k, j, i]``: the factor of constant ``θ_i`` in joint ``j``'s torque at sample ``k``;
        rad/s² for the inertia columns, rad/s for the viscous ones, 1 for the Coulomb ones.

    Raises
    ------
    BmcError
        If an argument is not finite or not of shape ``(N, 2)`` with a common ``N``.
    """
    q = _state("regressor: q", q, None)
    qd = _state("regressor: qd", qd, q.shape[0])
    qdd = _state("regressor: qdd", qdd, q.shape[0])
    return _regressor(q, qd, qdd)


def _regressor(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """:func:`regressor` on checked arrays."""
    c2, s2 = np.cos(q[:, 1]), np.sin(q[:, 1])
    v1, v2 = qd[:, 0], qd[:, 1]
    w1, w2 = qdd[:, 0], qdd[:, 1]
    y = np.zeros((q.shape[0], 2, len(THETA_NAMES)))
    # Joint 1: H11 q̈1 + H12 q̈2 - a s2 (2 q̇1 q̇2 + q̇2²) + d1 q̇1 + rho1 sgn q̇1 (eqs. 4, 5).
    y[:, 0, 0] = w1
    y[:, 0, 1] = (2.0 * w1 + w2) * c2 - (2.0 * v1 * v2 + v2 * v2) * s2
    y[:, 0, 2] = w2
    y[:, 0, 3] = v1
    y[:, 0, 5] = np.sign(v1)
    # Joint 2: H12 q̈1 + H22 q̈2 + a s2 q̇1² + d2 q̇2 + rho2 sgn q̇2.
    y[:, 1, 1] = w1 * c2 + v1 * v1 * s2
    y[:, 1, 2] = w1 + w2
    y[:, 1, 4] = v2
    y[:, 1, 6] = np.sign(v2)
    return y


# ---------------------------------------------------------------------------------------------
# Signal processing of logs.
# ---------------------------------------------------------------------------------------------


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
        w = self.window
        if (
            isinstance(w, bool)
            or not isinstance(w, int | float | np.integer | np.floating)
            or not np.isfinite(w)
            or w <= 0
        ):
            raise BmcError(f"DifferentiationFilter.window: expected a time > 0 s, got {w!r}")
        object.__setattr__(self, "window", float(w))
        p = self.polyorder
        if isinstance(p, bool) or not isinstance(p, int | np.integer) or not 2 <= p <= 6:
            raise BmcError(
                f"DifferentiationFilter.polyorder: expected an integer in [2, 6], got {p!r}"
            )
        object.__setattr__(self, "polyorder", int(p))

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
        object.__setattr__(self, "t", t)
        nj = None
        for name in ("q", "qd", "qdd", "torque"):
            value = finite_array(f"LogSignals.{name}", getattr(self, name), (t.size, nj))
            nj = value.shape[1]
            object.__setattr__(self, name, value)
        valid = np.array(self.valid, dtype=bool)
        if valid.shape != (t.size, nj):
            raise BmcError(f"LogSignals.valid: expected shape ({t.size}, {nj}), got {valid.shape}")
        valid.setflags(write=False)
        object.__setattr__(self, "valid", valid)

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
    ok = isinstance(min_speed, int | float | np.integer | np.floating)
    ok = ok and not isinstance(min_speed, bool) and np.isfinite(min_speed) and min_speed >= 0
    if not ok:
        raise BmcError(f"min_speed: expected a speed >= 0 rad/s, got {min_speed!r}")
    return float(min_speed)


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


def _stack(signals: list[LogSignals], regress=None) -> tuple[np.ndarray, np.ndarray]:
    """Rows kept of every log: ``Y`` of shape ``(M, P)`` and torque of shape ``(M,)``.

    ``regress(q, qd, qdd)`` is eq. (5)'s regressor by default (``P = 7``).
    """
    regress = regress or _regressor
    ys, taus = [], []
    for s in signals:
        y = regress(s.q, s.qd, s.qdd)
        ys.append(y[s.valid])
        taus.append(s.torque[s.valid])
    return np.concatenate(ys), np.concatenate(taus)


def _residual_rms(signals: list[LogSignals], y, tau, theta) -> np.ndarray:
    """RMS of ``tau - y θ`` per joint over the stacked rows of :func:`_stack`, N·m."""
    rows = np.concatenate([np.nonzero(sig.valid)[1] for sig in signals])
    residual = tau - y @ theta
    nj = signals[0].valid.shape[1]
    with np.errstate(invalid="ignore"):  # a joint with no row kept has no residual: 0
        rms = [np.sqrt(np.mean(residual[rows == j] ** 2)) if np.any(rows == j) else 0.0
               for j in range(nj)]  # fmt: skip
    return np.array(rms)


def _scaled_svd(y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Column scales (unit norm) and the thin SVD ``u, s, vt`` of the column-scaled ``y``."""
    norms = np.linalg.norm(y, axis=0)
    scale = np.where(norms > 0, norms, 1.0)  # a zero column stays zero and shows as s = 0
    return (scale, *np.linalg.svd(y / scale, full_matrices=False))


def _checked_svd(y: np.ndarray) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray]:
    """Column scales, condition number and SVD of the column-scaled stacked regressor.

    Raises when there are fewer rows than constants or the condition number exceeds
    :data:`MAX_CONDITION`, naming the constants the data leave undetermined.
    """
    if y.shape[0] < len(THETA_NAMES):
        raise BmcError(
            f"logs: expected at least {len(THETA_NAMES)} rows (joint samples) moving faster "
            f"than min_speed, got {y.shape[0]}"
        )
    scale, u, s, vt = _scaled_svd(y)
    norms = np.linalg.norm(y, axis=0)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else np.inf
    if not cond <= MAX_CONDITION:
        weak = set(np.flatnonzero(norms == 0))
        for v in vt[s < s[0] / MAX_CONDITION]:
            weak |= set(np.flatnonzero(np.abs(v) >= _NULL_SHARE))
        names = ", ".join(THETA_NAMES[i] for i in sorted(weak)) or "some constants"
        raise BmcError(
            f"logs: the regressor is rank-deficient (condition number {cond:.3g} > "
            f"{MAX_CONDITION:.0e}): the data do not determine {names}; expected logs in which "
            "every joint moves and the elbow angle q2 varies"
        )
    return scale, cond, u, s, vt


def _physical(theta: np.ndarray) -> str:
    """Why an estimate cannot be an arm's (empty when it can)."""
    a11, a, a22, d1, d2, rho1, rho2 = theta
    # H(q) of eq. (4) is positive definite for every q2 iff a22 > 0, a11 > 2|a| and
    # det H = a11 a22 - a22² - a² c2² > 0 at c2² = 1.
    if a22 <= 0 or a11 <= 2.0 * abs(a) or a11 * a22 - a22**2 - a**2 <= 0:
        return "the estimated H(q) of eq. (4) is not positive definite for every q2"
    negative = [n for n, v in zip(THETA_NAMES[3:], (d1, d2, rho1, rho2), strict=True) if v < 0]
    if negative:
        return f"negative friction estimated for {', '.join(negative)}"
    return ""


# ---------------------------------------------------------------------------------------------
# Batch estimation.
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Identification:
    """The result of batch estimation of eq. (5)'s constants (:func:`estimate`).

    Parameters
    ----------
    parameters : PaperParameters
        The estimate.
    theta : numpy.ndarray, shape (7,)
        The same, ordered as :data:`THETA_NAMES`.
    residual_rms : numpy.ndarray, shape (2,)
        RMS of the filtered torque minus ``Y θ`` over the rows used, per joint, N·m.
    condition_number : float
        Condition number of the stacked regressor with unit-norm columns.
    n_samples : int
        Number of rows ``(k, j)`` used (each a joint's torque at one sample).
    success : bool
        Whether the estimate is an arm's: ``H(q)`` positive definite for every posture and no
        negative friction.
    message : str
        One line: what was used, or why ``success`` is false.
    """

    parameters: PaperParameters
    theta: np.ndarray
    residual_rms: np.ndarray
    condition_number: float
    n_samples: int
    success: bool
    message: str

    def __post_init__(self) -> None:
        if not isinstance(self.parameters, PaperParameters):
            raise BmcError(
                "Identification.parameters: expected a PaperParameters, "
                f"got {type(self.parameters).__name__}"
            )
        theta = finite_array("Identification.theta", self.theta, (len(THETA_NAMES),))
        object.__setattr__(self, "theta", theta)
        rms = np.array(self.residual_rms, dtype=float)
        if rms.shape != (2,) or np.any(rms < 0):
            raise BmcError(
                "Identification.residual_rms: expected 2 values >= 0 N·m, "
                f"got {self.residual_rms!r}"
            )
        rms.setflags(write=False)
        object.__setattr__(self, "residual_rms", rms)
        cond = self.condition_number
        if not (isinstance(cond, int | float | np.floating) and cond >= 1.0 - 1e-9):
            raise BmcError(f"Identification.condition_number: expected >= 1, got {cond!r}")
        n = self.n_samples
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
            raise BmcError(f"Identification.n_samples: expected an integer >= 0, got {n!r}")
        if not isinstance(self.success, bool | np.bool_) or not isinstance(self.message, str):
            raise BmcError("Identification.success/message: expected a bool and a str")

    def relative_error(self, truth: PaperParameters) -> dict[str, float]:
        """Relative error of each constant against known values: ``(estimate - truth) / truth``.

        Parameters
        ----------
        truth : PaperParameters
            The true constants (nonzero).

        Returns
        -------
        dict of str to float
            Keyed by :data:`THETA_NAMES`.
        """
        ref = to_theta(truth)
        if np.any(ref == 0):
            raise BmcError("truth: expected nonzero constants to measure relative errors")
        return {n: float(v) for n, v in zip(THETA_NAMES, (self.theta - ref) / ref, strict=True)}


def estimate(
    logs, filter: DifferentiationFilter | None = None, min_speed=DEFAULT_MIN_SPEED
) -> Identification:
    """Estimate eq. (5)'s constants by least squares on the regressor of one or more trial logs.

    Each log is filtered on its own (:func:`log_signals`); the rows kept of all logs are stacked
    and solved with unit-norm columns.

    Parameters
    ----------
    logs : TrialLog or sequence of TrialLog
        Trial logs (or objects with ``t``, ``q``, ``torque``, see :func:`log_signals`): the same
        basis-motion trials that BMC uses.
    filter : DifferentiationFilter, optional
        The zero-phase fit; the default one when ``None``.
    min_speed : float
        Speed below which rows are left out, rad/s (:data:`DEFAULT_MIN_SPEED`).

    Returns
    -------
    Identification

    Raises
    ------
    BmcError
        On a bad log (named by its index), too few rows kept, or a regressor whose condition
        number exceeds :data:`MAX_CONDITION` (the message names the undetermined constants).
    """
    filt = _check_filter(filter)
    speed = _check_speed(min_speed)
    signals = _signals(logs, filt, speed)
    y, tau = _stack(signals)
    scale, cond, u, s, vt = _checked_svd(y)
    # Least squares through the SVD of the scaled regressor (already at hand).
    theta = (vt.T @ ((u.T @ tau) / s)) / scale
    rms = _residual_rms(signals, y, tau, theta)
    why = _physical(theta)
    message = why or f"{y.shape[0]} rows from {len(signals)} log(s), condition number {cond:.3g}"
    return Identification(
        parameters=from_theta(theta),
        theta=theta,
        residual_rms=rms,
        condition_number=cond,
        n_samples=int(y.shape[0]),
        success=not why,
        message=message,
    )


# ---------------------------------------------------------------------------------------------
# Any serial arm: the rigid-body regressor of a kinematic model.
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ModelIdentification:
    """The result of batch estimation on a kinematic model's regressor (:func:`estimate_model`).

    Parameters
    ----------
    structure : ModelStructure
        The structure whose :meth:`~bmc.structure.ModelStructure.torque_regressor` was used.
    theta : numpy.ndarray, shape (P,)
        Minimum-norm estimate of the physical parameters (``structure.parameter_names``). Only
        its base-parameter combinations are determined; ``Y θ`` (the torque) is.
    residual_rms : numpy.ndarray, shape (n_joints,)
        RMS of the filtered torque minus ``Y θ`` over the rows used, per joint, N·m.
    rank : int
        Number of parameter combinations the data determine.
    condition_number : float
        Of the column-scaled regressor restricted to those combinations.
    n_samples : int
        Number of rows ``(k, j)`` used.
    success : bool
        True: the data determine every base parameter the structure has.
    message : str
        One line: what was used, or what is missing.
    """

    structure: object
    theta: np.ndarray
    residual_rms: np.ndarray
    rank: int
    condition_number: float
    n_samples: int
    success: bool
    message: str


def estimate_model(
    logs, structure, filter: DifferentiationFilter | None = None, min_speed=DEFAULT_MIN_SPEED
) -> ModelIdentification:
    """Estimate a model's inertial, rotor and friction parameters from trial logs (any arm).

    The CTM baseline for arms beyond eq. (5): the logs are filtered as for :func:`estimate`, the
    rows kept are stacked on ``structure.torque_regressor`` (rigid bodies with gravity as
    switched, rotor inertia, viscous and Coulomb friction) and solved by least squares through
    the SVD of the column-scaled regressor, leaving out the structural null space: singular
    values below :data:`bmc.structure.model.RANK_RTOL` of the largest (the structural
    dependencies sit at rounding level, ~1e-15, genuine ones above 1e-4), which is the
    minimum-norm solution.

    Parameters
    ----------
    logs : TrialLog or sequence of TrialLog
        Trial logs (see :func:`estimate`) of the model's arm.
    structure : ModelStructure
        The arm's structure (its switches choose the columns).
    filter : DifferentiationFilter, optional
        The zero-phase fit; the default one when ``None``.
    min_speed : float
        Speed below which rows are left out, rad/s (:data:`DEFAULT_MIN_SPEED`).

    Returns
    -------
    ModelIdentification

    Raises
    ------
    BmcError
        On a bad log, a log whose joints do not match the structure's, or a kept regressor whose
        condition number exceeds :data:`MAX_CONDITION`.
    """
    from bmc.structure import ModelStructure  # Pinocchio only where a model is used
    from bmc.structure.model import RANK_RTOL

    if not isinstance(structure, ModelStructure):
        raise BmcError(f"structure: expected a ModelStructure, got {type(structure).__name__}")
    signals = _signals(logs, _check_filter(filter), _check_speed(min_speed))
    nj = structure.n_joints
    for i, sig in enumerate(signals):
        if sig.q.shape[1] != nj:
            raise BmcError(
                f"logs[{i}]: expected {nj} joints (the structure's), got {sig.q.shape[1]}"
            )
    y, tau = _stack(signals, structure.torque_regressor)
    scale, u, sv, vt = _scaled_svd(y)
    rank = int(np.count_nonzero(sv > RANK_RTOL * sv[0])) if sv.size and sv[0] > 0 else 0
    cond = float(sv[0] / sv[rank - 1]) if rank else np.inf
    if not cond <= MAX_CONDITION:
        raise BmcError(
            f"logs: the model regressor is ill-conditioned (condition number {cond:.3g} > "
            f"{MAX_CONDITION:.0e}); expected logs in which every joint moves through varied "
            "postures"
        )
    theta = (vt[:rank].T @ ((u[:, :rank].T @ tau) / sv[:rank])) / scale
    rms = _residual_rms(signals, y, tau, theta)
    base = structure.n_base_parameters
    message = f"{y.shape[0]} rows from {len(signals)} log(s), rank {rank}, condition {cond:.3g}"
    if rank < base:
        message = (
            f"the logs determine {rank} of the model's {base} base parameters; the torque of "
            "motions unlike the logged ones is a guess"
        )
    return ModelIdentification(
        structure, theta, rms, rank, cond, int(y.shape[0]), rank == base, message
    )


# ---------------------------------------------------------------------------------------------
# Recursive estimation.
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def _rls(y, tau, valid, theta, p, forgetting, history):
    """Recursive least squares over samples in order; one scalar update per row kept.

    ``y`` (N, 2, 7), ``tau`` (N, 2), ``valid`` (N, 2); ``theta`` (7,) and ``p`` (7, 7) are
    updated in place; ``history[k]`` is the estimate after sample ``k``.
    """
    n_par = theta.shape[0]
    pphi = np.empty(n_par)
    for k in range(y.shape[0]):
        for j in range(2):
            if not valid[k, j]:
                continue  # no data, no forgetting: P does not wind up while a joint rests
            phi = y[k, j]
            denom = forgetting
            for a in range(n_par):
                acc = 0.0
                for b in range(n_par):
                    acc += p[a, b] * phi[b]
                pphi[a] = acc
                denom += phi[a] * acc
            err = tau[k, j]
            for a in range(n_par):
                err -= phi[a] * theta[a]
            for a in range(n_par):
                theta[a] += pphi[a] * err / denom
            for a in range(n_par):
                for b in range(n_par):
                    p[a, b] = (p[a, b] - pphi[a] * pphi[b] / denom) / forgetting
        history[k] = theta


@dataclass(frozen=True, eq=False)
class RecursiveIdentification:
    """The result of recursive estimation of eq. (5)'s constants (:func:`estimate_recursive`).

    Parameters
    ----------
    parameters : PaperParameters
        The final estimate.
    theta : numpy.ndarray, shape (7,)
        The same, ordered as :data:`THETA_NAMES`.
    history : numpy.ndarray, shape (M, 7)
        The estimate after each of the ``M`` samples of all logs, in order.
    t : numpy.ndarray, shape (M,)
        Time of each history sample, s, counted on from one log to the next (the logs as run one
        after another).
    covariance : numpy.ndarray, shape (7, 7)
        The final matrix ``P`` of the recursion (``σ⁻²`` times the estimate's covariance).
    n_samples : int
        Number of rows ``(k, j)`` that updated the estimate.
    success : bool
        Whether the final estimate is an arm's (as :attr:`Identification.success`).
    message : str
        One line: what was used, or why ``success`` is false.
    """

    parameters: PaperParameters
    theta: np.ndarray
    history: np.ndarray
    t: np.ndarray
    covariance: np.ndarray
    n_samples: int
    success: bool
    message: str

    def __post_init__(self) -> None:
        if not isinstance(self.parameters, PaperParameters):
            raise BmcError(
                "RecursiveIdentification.parameters: expected a PaperParameters, "
                f"got {type(self.parameters).__name__}"
            )
        n = len(THETA_NAMES)
        object.__setattr__(
            self, "theta", finite_array("RecursiveIdentification.theta", self.theta, (n,))
        )
        history = finite_array("RecursiveIdentification.history", self.history, (None, n))
        object.__setattr__(self, "history", history)
        t = finite_array("RecursiveIdentification.t", self.t, (history.shape[0],))
        object.__setattr__(self, "t", t)
        cov = finite_array("RecursiveIdentification.covariance", self.covariance, (n, n))
        object.__setattr__(self, "covariance", cov)
        m = self.n_samples
        if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 0:
            raise BmcError(
                f"RecursiveIdentification.n_samples: expected an integer >= 0, got {m!r}"
            )
        if not isinstance(self.success, bool | np.bool_) or not isinstance(self.message, str):
            raise BmcError("RecursiveIdentification.success/message: expected a bool and a str")


def estimate_recursive(
    logs,
    forgetting: float = 1.0,
    initial: PaperParameters | None = None,
    initial_covariance: float = 1e6,
    filter: DifferentiationFilter | None = None,
    min_speed=DEFAULT_MIN_SPEED,
) -> RecursiveIdentification:
    """Estimate eq. (5)'s constants by recursive least squares, sample by sample through the logs.

    For each row kept (a joint's torque at one sample) with regressor row ``φ`` and torque ``y``:
    ``k = P φ / (λ + φᵀ P φ)``, ``θ += k (y - φᵀ θ)``, ``P = (P - k φᵀ P) / λ``. Rows left out
    (slow joints) neither update nor forget. With ``λ = 1`` the final estimate minimises the
    batch cost plus ``|θ - θ0|² / initial_covariance``, so it tends to :func:`estimate`'s.

    Parameters
    ----------
    logs : TrialLog or sequence of TrialLog
        Trial logs, processed in order (see :func:`estimate`).
    forgetting : float
        Forgetting factor ``λ`` per row, in (0, 1]. ``1`` weighs all data alike; ``1 - 1/L``
        remembers about the last ``L`` rows (to follow friction that drifts).
    initial : PaperParameters, optional
        Starting estimate ``θ0``; zeros when ``None``.
    initial_covariance : float
        ``P0 = initial_covariance · I``, > 0, in the squared units of ``θ``: a large value means
        little trust in ``θ0``.
    filter : DifferentiationFilter, optional
        The zero-phase fit; the default one when ``None``.
    min_speed : float
        Speed below which rows are left out, rad/s (:data:`DEFAULT_MIN_SPEED`).

    Returns
    -------
    RecursiveIdentification

    Raises
    ------
    BmcError
        On a bad argument or log, or data that do not determine every constant (the same test as
        :func:`estimate`).
    """
    ok = isinstance(forgetting, int | float | np.integer | np.floating)
    if not ok or isinstance(forgetting, bool) or not 0.0 < forgetting <= 1.0:
        raise BmcError(f"forgetting: expected a factor in (0, 1], got {forgetting!r}")
    ok = isinstance(initial_covariance, int | float | np.integer | np.floating)
    ok = ok and not isinstance(initial_covariance, bool)
    if not ok or not np.isfinite(initial_covariance) or initial_covariance <= 0:
        raise BmcError(
            f"initial_covariance: expected a finite number > 0, got {initial_covariance!r}"
        )
    theta = np.zeros(len(THETA_NAMES)) if initial is None else to_theta(initial)
    filt = _check_filter(filter)
    speed = _check_speed(min_speed)
    signals = _signals(logs, filt, speed)
    y_all, _ = _stack(signals)
    _checked_svd(y_all)  # the same identifiability test as the batch estimate
    p = float(initial_covariance) * np.eye(len(THETA_NAMES))
    histories, times = [], []
    offset = 0.0
    for sig in signals:
        history = np.empty((sig.t.size, len(THETA_NAMES)))
        y = np.ascontiguousarray(_regressor(sig.q, sig.qd, sig.qdd))
        _rls(y, np.ascontiguousarray(sig.torque), sig.valid, theta, p, float(forgetting), history)
        histories.append(history)
        times.append(sig.t - sig.t[0] + offset)
        offset = times[-1][-1] + (sig.t[1] - sig.t[0])
    if not np.all(np.isfinite(theta)):
        raise BmcError(
            "estimate_recursive: the recursion diverged; expected a forgetting factor "
            "closer to 1 or a smaller initial_covariance"
        )
    why = _physical(theta)
    n_rows = int(sum(sig.n_rows for sig in signals))
    message = why or f"{n_rows} rows from {len(signals)} log(s), forgetting {forgetting:g}"
    return RecursiveIdentification(
        parameters=from_theta(theta),
        theta=theta.copy(),
        history=np.concatenate(histories),
        t=np.concatenate(times),
        covariance=0.5 * (p + p.T),
        n_samples=n_rows,
        success=not why,
        message=message,
    )


# ---------------------------------------------------------------------------------------------
# The CTM feedforward.
# ---------------------------------------------------------------------------------------------


def ctm_torque(parameters, target, rate: float = 1000.0) -> np.ndarray:
    """The computed-torque feedforward of a target: eq. (5), or a model, with estimated constants.

    Parameters
    ----------
    parameters : PaperParameters, Identification, RecursiveIdentification or ModelIdentification
        The constants of eq. (5) (an estimation result's ``parameters``), or the parameters of
        a kinematic model (:func:`estimate_model`), for any arm.
    target : Motion or Trajectory or Reference
        The target. A :class:`~bmc.motion.Motion` is sampled on its real-time control grid
        ``k / rate``; a :class:`~bmc.motion.Trajectory` or :class:`~bmc.plants.base.Reference`
        (with ``qdd``) must already lie on that grid.
    rate : float
        Control rate, Hz, > 0.

    Returns
    -------
    numpy.ndarray, shape (N, n_joints)
        Feedforward torque at the control instants, N·m (Coulomb friction ``rho sgn(q̇_r)``,
        zero at rest).

    Raises
    ------
    BmcError
        If an argument has the wrong type, the target's joints are not the parameters' (two for
        eq. 5), or its samples are not on the grid ``k / rate``.
    """
    model = isinstance(parameters, ModelIdentification)
    if isinstance(parameters, Identification | RecursiveIdentification):
        parameters = parameters.parameters
    theta = parameters.theta if model else to_theta(parameters)
    nj = parameters.structure.n_joints if model else 2
    ok = isinstance(rate, int | float | np.integer | np.floating) and not isinstance(rate, bool)
    if not ok or not np.isfinite(rate) or rate <= 0:
        raise BmcError(f"rate: expected a positive number of Hz, got {rate!r}")
    if isinstance(target, Motion):
        if target.n_joints != nj:
            raise BmcError(f"target: expected a {nj}-joint motion, got {target.n_joints} joints")
        traj = target.sample(float(rate))
        t, q, qd, qdd = traj.t, traj.q, traj.qd, traj.qdd
    elif isinstance(target, Trajectory | Reference):
        qdd = target.qdd
        if qdd is None:
            raise BmcError("target.qdd: expected the reference accelerations, got None")
        t, q, qd = target.t, target.q, target.qd
        grid = real_time_grid(float(t[-1]), float(rate))
        if grid.shape != t.shape or np.max(np.abs(grid - t)) > 1e-6 / rate:
            raise BmcError(
                f"target.t: expected the control grid k / rate at rate = {rate:g} Hz "
                f"from 0 to {float(t[-1]):.6g} s"
            )
    else:
        raise BmcError(
            f"target: expected a Motion, Trajectory or Reference, got {type(target).__name__}"
        )
    q = _state("target.q", q, None, nj)
    qd = _state("target.qd", qd, q.shape[0], nj)
    qdd = _state("target.qdd", qdd, q.shape[0], nj)
    regress = parameters.structure.torque_regressor if model else _regressor
    return regress(q, qd, qdd) @ theta
