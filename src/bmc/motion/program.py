"""Programs: a robot's sequence of rest-to-rest moves, each a motion of the class, with dwells.

Every rest-to-rest joint move with the primitive's profile is a motion of the class (eq. 14):
per joint, ``scale_j = (q_end,j − q_start,j) / eta(T)`` and ``start_j = q_start,j``. So a
point-to-point program of an industrial arm is composable, move by move, from one basis set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmc.errors import BmcError
from bmc.motion.motion import Motion
from bmc.motion.primitive import Primitive
from bmc.motion.time_scale import TimeScale
from bmc.validation import finite_array, number, set_fields

__all__ = ["Program", "Segment", "move"]


def move(primitive: Primitive, start, end, time_scale: TimeScale, *, name: str = "") -> Motion:
    """The rest-to-rest motion from posture ``start`` to ``end`` with the primitive's profile.

    Parameters
    ----------
    primitive : Primitive
        The shared primitive ``eta``; ``eta(T)`` must not be 0.
    start, end : array_like, shape (n_joints,)
        Postures at rest, rad.
    time_scale : TimeScale
        ``r(t)``.
    name : str, optional
        A label.

    Returns
    -------
    Motion
        With ``scales = (end − start) / eta(T)``; a joint that does not move has scale 0.
    """
    start = finite_array(f"{name or 'move'}: start", start, (None,))
    end = finite_array(f"{name or 'move'}: end", end, start.shape)
    reach = float(primitive.derivatives(np.array([primitive.duration]))[0][0])
    if reach == 0.0:
        raise BmcError("move: primitive: eta(T) is 0, so no rest-to-rest move has its profile")
    return Motion(primitive, (end - start) / reach, start, time_scale, name)


@dataclass(frozen=True, eq=False)
class Segment:
    """One move of a program and the rest after it.

    Parameters
    ----------
    motion : Motion
        The rest-to-rest move (:func:`move`); at least one joint moves.
    dwell_s : float
        Rest at the move's end posture after it, s, >= 0.
    """

    motion: Motion
    dwell_s: float = 0.0

    def __post_init__(self) -> None:
        label = f"segment {self.motion.name!r}" if self.motion.name else "segment"
        if not isinstance(self.motion, Motion):
            raise BmcError(f"{label}.motion: expected a Motion, got {type(self.motion).__name__}")
        if not np.any(self.motion.scales != 0.0):
            raise BmcError(
                f"{label}: moves no joint; expected a move (write a rest as the previous "
                "segment's dwell_s)"
            )
        set_fields(self, dwell_s=number(f"{label}.dwell_s", self.dwell_s, low=0.0, unit="s"))

    @property
    def duration(self) -> float:
        """The move's real duration plus the dwell, s.

        Returns
        -------
        float
        """
        return self.motion.duration + self.dwell_s


@dataclass(frozen=True, eq=False)
class Program:
    """A sequence of segments, each starting at rest where the previous one ended.

    Parameters
    ----------
    segments : sequence of Segment
        One or more, sharing one primitive; segment ``i + 1`` starts at segment ``i``'s end
        posture (to 1e-9 rad).
    name : str, optional
        A label.
    """

    segments: tuple[Segment, ...]
    name: str = ""

    def __post_init__(self) -> None:
        label = f"program {self.name!r}" if self.name else "program"
        segments = tuple(self.segments)
        if not segments:
            raise BmcError(f"{label}: expected one or more segments, got none")
        set_fields(self, segments=segments)
        first = segments[0].motion
        for i, seg in enumerate(segments[1:], start=1):
            m = seg.motion
            if m.primitive != first.primitive or m.n_joints != first.n_joints:
                raise BmcError(
                    f"{label} segment {i + 1}: expected the first segment's primitive and "
                    f"{first.n_joints} joints"
                )
            end = _end(segments[i - 1].motion)
            # 1e-9 rad: the end posture recomputed from scale and start, to rounding.
            if np.max(np.abs(m.start - end)) > 1e-9:
                raise BmcError(
                    f"{label} segment {i + 1}: starts at {np.rad2deg(m.start).tolist()} deg, "
                    f"expected the previous end {np.rad2deg(end).tolist()} deg"
                )

    @property
    def primitive(self) -> Primitive:
        """The shared primitive.

        Returns
        -------
        Primitive
        """
        return self.segments[0].motion.primitive

    @property
    def n_joints(self) -> int:
        """Number of joints.

        Returns
        -------
        int
        """
        return self.segments[0].motion.n_joints

    @property
    def starts(self) -> np.ndarray:
        """Program time at which each segment's move starts, s.

        Returns
        -------
        numpy.ndarray, shape (n_segments,)
        """
        durations = [s.duration for s in self.segments]
        return np.concatenate(([0.0], np.cumsum(durations)[:-1]))

    @property
    def duration(self) -> float:
        """Real duration of the whole program, moves and dwells, s.

        Returns
        -------
        float
        """
        return float(sum(s.duration for s in self.segments))

    def end_posture(self) -> np.ndarray:
        """Where the program ends, rad.

        Returns
        -------
        numpy.ndarray, shape (n_joints,)
        """
        return _end(self.segments[-1].motion)


def _end(motion: Motion) -> np.ndarray:
    reach = motion.primitive.derivatives(np.array([motion.primitive.duration]))[0][0]
    return motion.start + motion.scales * reach
