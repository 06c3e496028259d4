"""The computed-torque baseline (CTM): eq. (5)'s constants by least squares, and its torque."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmc.errors import BmcError
from bmc.identify.signals import (
    DEFAULT_MIN_SPEED,
    DifferentiationFilter,
    LogSignals,
    _check_filter,
    _check_speed,
    _signals,
)
from bmc.parameters import PaperParameters
from bmc.validation import finite_array, set_fields

__all__ = [
    "THETA_NAMES",
    "Identification",
    "estimate",
    "from_theta",
    "regressor",
    "to_theta",
]


THETA_NAMES = ("a11", "a", "a22", "d1", "d2", "rho1", "rho2")
"""Order of the parameter vector ``θ`` of :func:`regressor`: eq. (22)'s constants, ``a`` once."""


# Parameters as a vector.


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


# The regressor of eq. (5).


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


MAX_REGRESSOR_CONDITION = 1e8
"""Largest condition number of the column-scaled regressor accepted; above it the data do not
determine every constant (a joint that never moves, a posture that never changes), and the
estimate would be noise."""

# A constant belongs to a poorly determined direction when its share of the weakest right
# singular vector is at least this: with seven unknowns an even spread is 1/sqrt(7) = 0.38.
_NULL_SHARE = 0.3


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
    :data:`MAX_REGRESSOR_CONDITION`, naming the constants the data leave undetermined.
    """
    if y.shape[0] < len(THETA_NAMES):
        raise BmcError(
            f"logs: expected at least {len(THETA_NAMES)} rows (joint samples) moving faster "
            f"than min_speed, got {y.shape[0]}"
        )
    scale, u, s, vt = _scaled_svd(y)
    norms = np.linalg.norm(y, axis=0)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else np.inf
    if not cond <= MAX_REGRESSOR_CONDITION:
        weak = set(np.flatnonzero(norms == 0))
        for v in vt[s < s[0] / MAX_REGRESSOR_CONDITION]:
            weak |= set(np.flatnonzero(np.abs(v) >= _NULL_SHARE))
        names = ", ".join(THETA_NAMES[i] for i in sorted(weak)) or "some constants"
        raise BmcError(
            f"logs: the regressor is rank-deficient (condition number {cond:.3g} > "
            f"{MAX_REGRESSOR_CONDITION:.0e}): the data do not determine {names}; expected logs in "
            "which every joint moves and the elbow angle q2 varies"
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


# Batch estimation.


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
        set_fields(self, theta=theta)
        rms = np.array(self.residual_rms, dtype=float)
        if rms.shape != (2,) or np.any(rms < 0):
            raise BmcError(
                "Identification.residual_rms: expected 2 values >= 0 N·m, "
                f"got {self.residual_rms!r}"
            )
        rms.setflags(write=False)
        set_fields(self, residual_rms=rms)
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
        number exceeds :data:`MAX_REGRESSOR_CONDITION` (the message names the undetermined
        constants).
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


# The CTM feedforward.
