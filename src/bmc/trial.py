"""A trial: the reference at the control instants, the log a trial leaves, the plant protocol."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.validation import integer, number, set_fields, time_series

__all__ = ["Plant", "Reference", "TrialLog", "check_trial", "quintic_reference"]


# Control instants must lie on the grid k·dt to this fraction of dt: loose enough for a grid built
# with linspace (errors ~1e-16·t), tight enough to reject a time base in ms or a wrong rate.
_GRID_TOLERANCE = 1e-6


def _time(owner: str, value, dt: float | None) -> np.ndarray:
    """Return ``value`` as a finite 1-D time base, on the grid ``k dt`` when ``dt`` is given."""
    try:
        t = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise BmcError(f"{owner}.t: expected an array of numbers, got {value!r:.60}") from None
    if t.ndim != 1 or t.size < 2:
        raise BmcError(f"{owner}.t: expected shape (N,) with N >= 2, got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise BmcError(f"{owner}.t: expected finite values")
    if dt is not None:
        grid = dt * np.arange(t.size)
        k = int(np.argmax(np.abs(t - grid)))
        if abs(t[k] - grid[k]) > _GRID_TOLERANCE * dt:
            raise BmcError(
                f"{owner}.t: expected t[k] = k*dt with dt = {dt:g} s, got t[{k}] = {t[k]:.9g} s"
            )
    elif np.any(np.diff(t) <= 0):
        raise BmcError(f"{owner}.t: expected strictly increasing times")
    t.setflags(write=False)
    return t


def check_trial(trial) -> int:
    """Check a trial index, the ``trial`` argument of :meth:`Plant.run_trial`.

    Parameters
    ----------
    trial : int
        Trial index: an integer >= 0 (:func:`bmc.validation.integer`).

    Returns
    -------
    int
        ``trial`` as a Python int.

    Raises
    ------
    BmcError
        If ``trial`` is not an integer >= 0.
    """
    return integer("trial", trial, low=0)


def _check_dt(dt) -> None:
    number("Reference.dt", dt, low=0.0, low_open=True, unit="s")


@dataclass(frozen=True, eq=False)
class Reference:
    """A reference trajectory ``q_r`` sampled at the control instants ``t_k = k dt``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Real time of each control instant, s; ``t[k] = k dt`` (the motion starts at 0).
    q : array_like, shape (N, n_joints)
        Reference joint angles ``q_r``, rad.
    qd : array_like, shape (N, n_joints)
        Reference joint velocities ``q̇_r`` with respect to real time, rad/s.
    dt : float
        Control period, s (1 ms by default: 1 kHz control).
    qdd : array_like, shape (N, n_joints), optional
        Reference accelerations ``q̈_r``, rad/s². Only the ``oracle`` feedforward (the plant's own
        inverse dynamics) uses it; without it the oracle differentiates ``qd`` numerically.

    Raises
    ------
    BmcError
        If a field has the wrong shape, a non-finite value, or ``t`` is not the grid ``k dt``.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    dt: float = 1e-3
    qdd: np.ndarray | None = None

    def __post_init__(self) -> None:
        dt = self.dt
        _check_dt(dt)
        set_fields(self, dt=float(dt))
        t = _time("Reference", self.t, self.dt)
        set_fields(self, t=t)
        q = time_series("Reference", "q", self.q, t.size, None)
        set_fields(self, q=q)
        set_fields(self, qd=time_series("Reference", "qd", self.qd, t.size, q.shape[1]))
        if self.qdd is not None:
            qdd = time_series("Reference", "qdd", self.qdd, t.size, q.shape[1])
            set_fields(self, qdd=qdd)

    @classmethod
    def from_samples(cls, q, qd, *, dt: float = 1e-3, qdd=None) -> Reference:
        """Build a reference from samples at ``t_k = k dt``, making the time base.

        Parameters
        ----------
        q, qd : array_like, shape (N, n_joints)
            Reference angles (rad) and velocities (rad/s) at the control instants.
        dt : float
            Control period, s.
        qdd : array_like, shape (N, n_joints), optional
            Reference accelerations, rad/s².

        Returns
        -------
        Reference
        """
        n = np.shape(q)[0] if np.ndim(q) >= 1 else 0
        _check_dt(dt)
        return cls(t=float(dt) * np.arange(n), q=q, qd=qd, dt=dt, qdd=qdd)

    @property
    def n_samples(self) -> int:
        """Number of control instants ``N``."""
        return int(self.t.size)

    @property
    def n_joints(self) -> int:
        """Number of joints, the columns of ``q``."""
        return int(self.q.shape[1])

    @property
    def duration(self) -> float:
        """Real time of the last control instant, s."""
        return float(self.t[-1])


@dataclass(frozen=True, eq=False)
class TrialLog:
    """What one trial recorded at the control instants.

    Parameters
    ----------
    t : array_like, shape (N,)
        Control instants, s.
    q, qd : array_like, shape (N, n_joints)
        *Measured* joint angles (rad) and velocities (rad/s): what the controller saw, with encoder
        quantisation and velocity noise when the plant has them. A real robot's log has these.
    q_true, qd_true : array_like, shape (N, n_joints)
        True joint angles (rad) and velocities (rad/s) of the simulated arm at ``t_k``.
    torque : array_like, shape (N, n_joints)
        Torque applied and held over ``[t_k, t_{k+1})``, N·m: ``feedforward + feedback`` after the
        controller's and the actuator's torque limits.
    feedforward : array_like, shape (N, n_joints)
        Feedforward part ``τ`` of eq. (2), N·m.
    feedback : array_like, shape (N, n_joints)
        Feedback part ``-K_v Δq̇ - K_p Δq`` of eq. (2) from the measured state, N·m.
    trial : int
        Trial index that seeded the noise and selected the friction drift.

    Raises
    ------
    BmcError
        If a field has the wrong shape or a non-finite value.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_true: np.ndarray
    qd_true: np.ndarray
    torque: np.ndarray
    feedforward: np.ndarray
    feedback: np.ndarray
    trial: int = 0

    def __post_init__(self) -> None:
        t = _time("TrialLog", self.t, None)
        set_fields(self, t=t)
        nj = None
        for name in ("q", "qd", "q_true", "qd_true", "torque", "feedforward", "feedback"):
            value = time_series("TrialLog", name, getattr(self, name), t.size, nj)
            nj = value.shape[1]
            object.__setattr__(self, name, value)
        if isinstance(self.trial, bool) or not isinstance(self.trial, int | np.integer):
            raise BmcError(f"TrialLog.trial: expected an integer >= 0, got {self.trial!r}")
        if self.trial < 0:
            raise BmcError(f"TrialLog.trial: expected an integer >= 0, got {self.trial!r}")
        set_fields(self, trial=int(self.trial))

    @property
    def n_samples(self) -> int:
        """Number of control instants ``N``."""
        return int(self.t.size)

    @property
    def n_joints(self) -> int:
        """Number of joints, the columns of ``q``."""
        return int(self.q.shape[1])


def quintic_reference(
    *, scales=(0.8, 1.2), start_deg=(-30.0, 10.0), slope=1.25, phi_deg=80.0, period=2.0, dt=1e-3
) -> Reference:
    """A quintic motion (eqs. 6, 14) on a linear time scale ``r(t) = slope t``: the test motion.

    The defaults are the paper's Case 2, the motion the plants' benchmarks and tests run. It is
    built here in closed form, without the composition code (a plant never imports it).

    Parameters
    ----------
    scales : array_like, shape (n_joints,)
        Amplitude scale of the primitive per joint.
    start_deg : array_like, shape (n_joints,)
        Initial joint angles, degrees (as many as ``scales``).
    slope : float
        Slope of the time scale: the motion lasts ``slope * period`` s.
    phi_deg : float
        Amplitude of the primitive, degrees.
    period : float
        Duration of the primitive, s.
    dt : float
        Control period, s.

    Returns
    -------
    Reference
        The motion at ``t_k = k dt`` with its exact velocities and accelerations.
    """
    duration = slope * period
    n = round(duration / dt) + 1
    t = dt * np.arange(n)
    s = np.clip(t / duration, 0.0, 1.0)  # primitive time / T, since r is linear
    phi = np.deg2rad(phi_deg)
    eta = phi * (6 * s**5 - 15 * s**4 + 10 * s**3)
    eta_d = phi * 30 * s**2 * (1 - s) ** 2 / duration
    eta_dd = phi * 60 * s * (1 - s) * (1 - 2 * s) / duration**2
    m = np.asarray(scales, dtype=float)
    q = np.deg2rad(np.asarray(start_deg, dtype=float)) + np.outer(eta, m)
    return Reference(t=t, q=q, qd=np.outer(eta_d, m), dt=dt, qdd=np.outer(eta_dd, m))


@runtime_checkable
class Plant(Protocol):
    """A plant runs one trial of the hybrid controller of eq. (2) along a reference.

    Implementations: :class:`bmc.plants.analytic.AnalyticPlant` (the analytic arm of eq. 1) and
    :class:`bmc.plants.mujoco.MujocoPlant` (any MJCF of hinge joints).
    """

    def run_trial(
        self,
        reference: Reference,
        feedforward: np.ndarray,
        controller: HybridController,
        *,
        trial: int = 0,
    ) -> TrialLog:
        """Run one trial from the reference's initial state (the ILC reset axiom).

        Parameters
        ----------
        reference : Reference
            The reference ``q_r, q̇_r`` at the control instants ``t_k = k dt``.
        feedforward : array_like, shape (N, n_joints)
            Feedforward torque ``τ`` of eq. (2) at the control instants, N·m.
        controller : HybridController
            The gains of eq. (2) and the controller's torque limit.
        trial : int
            Trial index, >= 0: seeds the measurement noise and selects the friction drift of this
            trial, so the same plant seed and trial give the same log.

        Returns
        -------
        TrialLog
            The ``N`` control instants: measured and true state, applied torque and its parts.
            ``u_k`` is computed at ``t_k`` from the measured state and held over
            ``[t_k, t_{k+1})``.
        """
        ...
