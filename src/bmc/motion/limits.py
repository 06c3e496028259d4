"""Joint limits: the angles an arm may reach, and the check that a motion or program stays within.

A motion of the class is ``q_j(t) = start_j + scale_j eta(t)`` (eq. 14), so each joint sweeps
between ``start_j + scale_j min eta`` and ``start_j + scale_j max eta`` (for the quintic of
eq. 6, between its two postures at rest). A motion stays within the limits when both do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmc.errors import BmcError
from bmc.motion.motion import Motion
from bmc.motion.program import Program
from bmc.validation import finite_array, ordered_bounds, set_fields

__all__ = ["JointLimits", "joint_range"]

# Primitive times at which eta's extremes are taken: both ends, where a monotone primitive (the
# quintic, the only one files give) has them exactly; for another, the extremes of this grid.
_RANGE_SAMPLES = 2001


@dataclass(frozen=True, eq=False)
class JointLimits:
    """The lowest and highest angle of each joint, rad.

    Parameters
    ----------
    low, high : array_like, shape (n_joints,)
        The limits, rad, finite, ``low < high`` for every joint.
    source : str, optional
        Where they were given (``"spec.toml.controller.joint_min_deg/joint_max_deg"``), for
        the messages.
    """

    low: np.ndarray
    high: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        low = finite_array("joint limits: low", self.low, (None,))
        high = finite_array("joint limits: high", self.high, low.shape)
        if low.size == 0:
            raise BmcError("joint limits: expected one pair per joint, got none")
        ordered_bounds("joint limits", "low", "high", low, high, strict=True)
        set_fields(self, low=low, high=high, source=str(self.source))

    @classmethod
    def from_degrees(cls, low_deg, high_deg, *, source: str = "") -> JointLimits:
        """Joint limits given in degrees.

        Parameters
        ----------
        low_deg, high_deg : array_like, shape (n_joints,)
            The limits, degrees.
        source : str, optional
            As for :class:`JointLimits`.

        Returns
        -------
        JointLimits
        """
        low = finite_array("joint limits: low", low_deg, (None,))
        high = finite_array("joint limits: high", high_deg, low.shape)
        return cls(np.deg2rad(low), np.deg2rad(high), source)

    @property
    def n_joints(self) -> int:
        """Number of joints.

        Returns
        -------
        int
        """
        return int(self.low.size)

    def check(self, motion: Motion, role: str) -> None:
        """Refuse a motion that leaves the limits, naming the joint, the angle and the limit.

        Parameters
        ----------
        motion : Motion
            A motion with :attr:`n_joints` joints.
        role : str
            What the motion is, for the message (``"program p.toml segment 2 ('b')"``).

        Raises
        ------
        BmcError
            If a joint goes below its lowest or above its highest angle anywhere on the motion.
        """
        if motion.n_joints != self.n_joints:
            raise BmcError(
                f"{role}: has {motion.n_joints} joints, the joint limits {self.n_joints}"
            )
        lowest, highest = joint_range(motion)
        for j in range(self.n_joints):
            # A posture at a limit to rounding (degrees read from a file) is within it.
            slack = 1e-12 * max(1.0, abs(self.low[j]), abs(self.high[j]))
            if lowest[j] < self.low[j] - slack:
                self._refuse(role, j, lowest[j], "below its lowest", self.low[j])
            if highest[j] > self.high[j] + slack:
                self._refuse(role, j, highest[j], "above its highest", self.high[j])

    def check_program(self, program: Program, role: str) -> None:
        """Refuse a program one of whose moves leaves the limits (see :meth:`check`).

        Parameters
        ----------
        program : Program
            A program with :attr:`n_joints` joints.
        role : str
            What the program is, for the message (its file).

        Raises
        ------
        BmcError
            Naming the segment, the joint, the angle and the limit.
        """
        for i, seg in enumerate(program.segments, start=1):
            self.check(seg.motion, f"{role} segment {i} ({seg.motion.name!r})")

    def _refuse(self, role: str, joint: int, reached: float, side: str, limit: float):
        where = f" ({self.source})" if self.source else ""
        raise BmcError(
            f"{role}: joint {joint + 1} reaches {np.rad2deg(reached):.6g} deg, {side} angle "
            f"{np.rad2deg(limit):.6g} deg{where}"
        )


def joint_range(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """The lowest and highest angle each joint reaches over a motion, rad.

    Exact for a monotone primitive (the quintic): its postures at rest. For another primitive,
    the extremes over 2001 primitive times.

    Parameters
    ----------
    motion : Motion
        A motion of the class.

    Returns
    -------
    lowest, highest : numpy.ndarray, shape (n_joints,)
    """
    t = np.linspace(0.0, motion.primitive.duration, _RANGE_SAMPLES)
    eta = motion.primitive.derivatives(t)[0]
    ends = motion.start[None, :] + np.outer(np.array([eta.min(), eta.max()]), motion.scales)
    return ends.min(axis=0), ends.max(axis=0)
