"""Programs: a robot's sequence of rest-to-rest moves, each a motion of the class, with dwells.

Every rest-to-rest joint move with the primitive's profile is a motion of the class (eq. 14):
per joint, ``scale_j = (q_end,j − q_start,j) / eta(T)`` and ``start_j = q_start,j``. So a
point-to-point program of an industrial arm is composable, move by move, from one basis set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmc.errors import BmcError
from bmc.motion.motion import Motion, Trajectory, real_time_grid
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

    def locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where program times fall: each one's segment, its time in that segment, and whether
        it is in the segment's move (not its dwell).

        Parameters
        ----------
        t : numpy.ndarray, shape (M,)
            Program times in ``[0, duration]``, s.

        Returns
        -------
        segment : numpy.ndarray of int, shape (M,)
        local : numpy.ndarray, shape (M,)
            Time since the segment's move started, s; a time within 1e-9 s of the move's end
            (by rounding) is its end, at rest.
        moving : numpy.ndarray of bool, shape (M,)
        """
        t = np.asarray(t, dtype=float)
        starts = self.starts
        # 1e-9 s: a time at a segment's start by rounding belongs to it, not to the one before.
        segment = np.clip(np.searchsorted(starts, t + 1e-9, side="right") - 1, 0, None)
        local = t - starts[segment]
        moves = np.array([s.motion.duration for s in self.segments])[segment]
        local = np.where(np.abs(local - moves) <= 1e-9, moves, local)
        return segment, local, local <= moves

    def sample(self, rate_hz: float = 1000.0) -> Trajectory:
        """The program's reference on its control grid ``k / rate_hz``, moves and dwells.

        Parameters
        ----------
        rate_hz : float, optional
            Control rate, Hz.

        Returns
        -------
        Trajectory
            ``primitive_time`` is each sample's primitive time in its move (``T`` in a dwell).
        """
        t = real_time_grid(self.duration, rate_hz)
        segment, local, moving = self.locate(t)
        nj = self.n_joints
        prim, q = np.empty(t.size), np.empty((t.size, nj))
        qd, qdd = np.zeros((t.size, nj)), np.zeros((t.size, nj))
        for i, seg in enumerate(self.segments):
            m = seg.motion
            rows = np.flatnonzero((segment == i) & moving)
            traj = m.at_primitive_time(m.primitive_time(local[rows]))
            prim[rows], q[rows], qd[rows], qdd[rows] = (
                traj.primitive_time,
                traj.q,
                traj.qd,
                traj.qdd,
            )
            rest = np.flatnonzero((segment == i) & ~moving)
            prim[rest], q[rest] = m.primitive.duration, _end(m)
        return Trajectory(t, prim, q, qd, qdd)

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
