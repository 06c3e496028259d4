"""Recursive least squares with forgetting for eq. (5)'s constants."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmc.errors import BmcError
from bmc.identify.paper import (
    THETA_NAMES,
    _checked_svd,
    _physical,
    _regressor,
    _stack,
    from_theta,
    to_theta,
)
from bmc.identify.signals import (
    DEFAULT_MIN_SPEED,
    DifferentiationFilter,
    _check_filter,
    _check_speed,
    _signals,
)
from bmc.numerics.compiled import njit
from bmc.parameters import PaperParameters
from bmc.validation import finite_array, set_fields

__all__ = ["RecursiveIdentification", "estimate_recursive"]


# Recursive estimation.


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
        set_fields(self, theta=finite_array("RecursiveIdentification.theta", self.theta, (n,)))
        history = finite_array("RecursiveIdentification.history", self.history, (None, n))
        set_fields(self, history=history)
        t = finite_array("RecursiveIdentification.t", self.t, (history.shape[0],))
        set_fields(self, t=t)
        cov = finite_array("RecursiveIdentification.covariance", self.covariance, (n, n))
        set_fields(self, covariance=cov)
        m = self.n_samples
        if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 0:
            raise BmcError(
                f"RecursiveIdentification.n_samples: expected an integer >= 0, got {m!r}"
            )
        if not isinstance(self.success, bool | np.bool_) or not isinstance(self.message, str):
            raise BmcError("RecursiveIdentification.success/message: expected a bool and a str")


def estimate_recursive(
    logs,
    *,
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
