"""A motion of the paper's class (eqs. 7, 14): ``q_j = scale_j eta(t) + start_j`` in real time.

Joint trajectories are sampled either on a primitive-time grid or on a real-time grid at a control
rate; derivatives are always with respect to real time (eq. 15):
``q' = scale * alpha * eta_dot`` and ``q'' = scale * (alpha² eta_ddot − alpha³ beta eta_dot)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bmc.errors import BmcError
from bmc.motion.primitive import Primitive
from bmc.motion.time_scale import TimeScale
from bmc.validation import finite_array, set_fields

__all__ = ["Motion", "Trajectory", "real_time_grid"]

# More samples than this is a unit mistake, not a trajectory (1e8: a day at 1 kHz).
_MAX_SAMPLES = 1e8

# A real duration within this of a whole number of control periods counts as one, s.
_GRID_SLACK_S = 1e-9


def real_time_grid(duration: float, rate_hz: float) -> np.ndarray:
    """Control instants ``k / rate_hz`` for ``k = 0 … floor(rate_hz · duration)``.

    Parameters
    ----------
    duration : float
        Real duration ``r(T)``, s.
    rate_hz : float
        Control (sample) rate, Hz, positive.

    Returns
    -------
    numpy.ndarray, shape (M,)
        Real times, s. The last is ``duration`` when it is a whole number of periods.
    """
    # math on the scalars: numpy's scalar calls cost microseconds on every composition.
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise BmcError(f"rate_hz: expected a positive number of Hz, got {rate_hz!r}")
    samples = duration * rate_hz
    if not samples <= _MAX_SAMPLES:
        raise BmcError(
            f"rate_hz: {rate_hz:g} Hz over {duration:g} s is {samples:.3g} samples, more than "
            f"{_MAX_SAMPLES:.0e}; expected a control rate of a real controller"
        )
    n = math.floor(samples + _GRID_SLACK_S * rate_hz)
    return np.arange(n + 1) / rate_hz


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Joint trajectory samples, time-major.

    Parameters
    ----------
    t : numpy.ndarray, shape (N,)
        Real time, s.
    primitive_time : numpy.ndarray, shape (N,)
        The primitive time ``t`` with ``r(t)`` equal to each real time, s.
    q, qd, qdd : numpy.ndarray, shape (N, n_joints)
        Angles (rad), velocities (rad/s) and accelerations (rad/s²) in real time.
    """

    t: np.ndarray
    primitive_time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    def __post_init__(self) -> None:
        t = finite_array("trajectory.t", self.t, (None,))
        set_fields(self, t=t)
        set_fields(
            self,
            primitive_time=finite_array("trajectory.primitive_time", self.primitive_time, t.shape),
        )
        q = finite_array("trajectory.q", self.q, (t.size, None))
        set_fields(self, q=q)
        for name in ("qd", "qdd"):
            object.__setattr__(
                self, name, finite_array(f"trajectory.{name}", getattr(self, name), q.shape)
            )


@dataclass(frozen=True, eq=False)
class Motion:
    """A motion ``q_j(r(t)) = scales_j eta(t) + start_j`` of eq. (14).

    Parameters
    ----------
    primitive : Primitive
        The shared primitive ``eta`` on ``[0, T]``.
    scales : array_like, shape (n_joints,)
        Motion scales (``m, n`` of eq. 7), dimensionless.
    start : array_like, shape (n_joints,)
        Initial posture ``q0``, rad.
    time_scale : TimeScale
        ``r(t)``; checked against conditions (9) on ``[0, T]``.
    name : str, optional
        A label.
    """

    primitive: Primitive
    scales: np.ndarray
    start: np.ndarray
    time_scale: TimeScale
    name: str = ""

    def __post_init__(self) -> None:
        label = f"motion {self.name!r}" if self.name else "motion"
        if not isinstance(self.primitive, Primitive):
            raise BmcError(
                f"{label}.primitive: expected a Primitive, got {type(self.primitive).__name__}"
            )
        if not isinstance(self.time_scale, TimeScale):
            raise BmcError(
                f"{label}.time_scale: expected a TimeScale, got {type(self.time_scale).__name__}"
            )
        scales = finite_array(f"{label}.scales", self.scales, (None,))
        if scales.size < 1:
            raise BmcError(f"{label}.scales: expected one scale per joint, got none")
        set_fields(self, scales=scales)
        set_fields(self, start=finite_array(f"{label}.start", self.start, scales.shape))
        self.time_scale.validate(self.primitive.duration, f"{label}.time_scale")

    def __eq__(self, other: object) -> bool:
        """Whether ``other`` is the same motion: primitive, scales, start, time scale and name."""
        if not isinstance(other, Motion):
            return NotImplemented
        return (
            self.same_path(other)
            and self.time_scale == other.time_scale
            and self.name == other.name
        )

    __hash__ = None  # type: ignore[assignment]  # equal motions need not hash alike (arrays)

    @classmethod
    def from_degrees(
        cls,
        primitive: Primitive,
        scales,
        start_deg,
        time_scale: TimeScale,
        *,
        name: str = "",
    ) -> Motion:
        """Build a motion whose start posture is given in degrees (the paper's tables).

        Parameters
        ----------
        primitive : Primitive
            The shared primitive.
        scales : array_like, shape (n_joints,)
            Motion scales.
        start_deg : array_like, shape (n_joints,)
            Initial posture, degrees.
        time_scale : TimeScale
            ``r(t)``.
        name : str, optional
            A label.

        Returns
        -------
        Motion
        """
        start = np.deg2rad(finite_array("start_deg", start_deg, (None,)))
        return cls(primitive, scales, start, time_scale, name)

    @property
    def n_joints(self) -> int:
        """Number of joints.

        Returns
        -------
        int
        """
        return int(self.scales.size)

    @property
    def duration(self) -> float:
        """Real duration ``r(T)``, s.

        Returns
        -------
        float
        """
        return self.time_scale.end_time(self.primitive.duration)

    def same_path(self, other: Motion) -> bool:
        """Whether ``other`` follows the same joint path (same primitive, scales and start).

        Parameters
        ----------
        other : Motion

        Returns
        -------
        bool
        """
        return (
            self.primitive == other.primitive
            and np.array_equal(self.scales, other.scales)
            and np.array_equal(self.start, other.start)
        )

    def at_primitive_time(self, t: np.ndarray) -> Trajectory:
        """Sample the motion at primitive times ``t`` (eq. 15 for the real-time derivatives).

        Parameters
        ----------
        t : numpy.ndarray, shape (N,)
            Primitive times in ``[0, T]``, s.

        Returns
        -------
        Trajectory
            With ``t`` the real times ``r(t)``.
        """
        t = np.asarray(t, dtype=float)
        eta, eta_dot, eta_ddot = self.primitive.derivatives(t)
        real, dr, ddr = self.time_scale.derivatives(t)
        alpha = 1.0 / dr
        path_speed = alpha * eta_dot
        path_accel = alpha**2 * eta_ddot - alpha**3 * ddr * eta_dot
        return Trajectory(
            t=real,
            primitive_time=t,
            q=np.outer(eta, self.scales) + self.start,
            qd=np.outer(path_speed, self.scales),
            qdd=np.outer(path_accel, self.scales),
        )

    def sample(self, rate_hz: float = 1000.0) -> Trajectory:
        """Sample the motion on its real-time grid at ``rate_hz`` (see :func:`real_time_grid`).

        Parameters
        ----------
        rate_hz : float, optional
            Control rate, Hz.

        Returns
        -------
        Trajectory
        """
        real = real_time_grid(self.duration, rate_hz)
        traj = self.at_primitive_time(self.primitive_time(real))
        # Keep the grid's exact instants, not r(r^-1(t)), which differs by rounding.
        return Trajectory(real, traj.primitive_time, traj.q, traj.qd, traj.qdd)

    def primitive_time(self, real: np.ndarray) -> np.ndarray:
        """Primitive times at the given real times (the inverse of ``r``).

        Parameters
        ----------
        real : numpy.ndarray, shape (M,)
            Real times in ``[0, r(T)]``, s.

        Returns
        -------
        numpy.ndarray, shape (M,)
            Primitive times, s.
        """
        return self.time_scale.primitive_time(real, self.primitive.duration)
