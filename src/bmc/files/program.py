"""Program files (TOML): a start posture and point-to-point segments with optional dwells."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from bmc.errors import BmcError, FileFormatError
from bmc.files.atomic import atomic_write
from bmc.files.target import _time_scale, _time_scale_table
from bmc.files.toml import _FILE_DIGITS, _load_toml, _Table, _toml_text
from bmc.motion.limits import JointLimits
from bmc.motion.primitive import Primitive
from bmc.motion.program import Program, Segment, move
from bmc.motion.time_scale import Linear
from bmc.numerics.rounding import significant

__all__ = ["load_program", "save_program"]


def load_program(
    path: str | os.PathLike, primitive: Primitive, *, joint_limits: JointLimits | None = None
) -> Program:
    """Read a program: ``name``, ``start_deg`` and one ``[[segment]]`` table per move.

    Each segment has ``to_deg`` (the posture it moves to, at rest) and either ``duration_s``
    (a linear time scale of that real duration, ``rate = duration_s / T``) or ``time_scale``
    (as in a target), an optional ``dwell_s`` (rest after the move, 0 by default) and an
    optional ``name`` (its number by default).

    Parameters
    ----------
    path : path-like
        The program TOML.
    primitive : Primitive
        The basis set's primitive, which every move shares.
    joint_limits : JointLimits, optional
        The arm's joint range (a basis manifest's): a move that leaves it is refused.

    Returns
    -------
    Program
    """
    path = Path(path)
    doc = _Table(_load_toml(path), str(path))
    name = doc.get("name", "string", default=path.stem, required=False)
    here = np.deg2rad(doc.get("start_deg", "numbers", "degrees, one per joint"))
    tables = doc.get("segment", "tables", "one [[segment]] per move")
    doc.done()
    segments = []
    for i, t in enumerate(tables, start=1):
        where = f"{path} segment {i}"
        label = t.get("name", "string", default=str(i), required=False)
        to = np.deg2rad(t.get("to_deg", "numbers", "degrees, one per joint", length=here.size))
        duration = t.get("duration_s", "number", "seconds", required=False)
        scale = t.get("time_scale", "table", required=False)
        dwell = t.get("dwell_s", "number", "seconds", default=0.0, required=False)
        if (duration is None) == (scale is None):
            raise FileFormatError(
                f"{where}: expected one of duration_s (a linear move of that length) or "
                "time_scale, got " + ("both" if duration is not None else "neither")
            )
        t.done()
        try:
            if duration is not None and not duration > 0:
                raise BmcError(f"duration_s: expected a number of seconds > 0, got {duration!r}")
            ts = _time_scale(scale) if scale is not None else Linear(duration / primitive.duration)
            segments.append(Segment(move(primitive, here, to, ts, name=label), dwell))
        except BmcError as exc:
            if isinstance(exc, FileFormatError):
                raise
            raise FileFormatError(f"{where}: {exc}") from None
        here = to
    try:
        program = Program(tuple(segments), name)
        if joint_limits is not None:
            joint_limits.check_program(program, "program")
    except BmcError as exc:
        raise FileFormatError(f"{path}: {exc}") from None
    return program


def save_program(path: str | os.PathLike, program: Program) -> None:
    """Write a program as :func:`load_program` reads it (every segment with its time scale).

    Parameters
    ----------
    path : path-like
        Destination.
    program : Program
        A program whose moves have linear or polynomial time scales.
    """
    doc: dict = {
        "name": program.name,
        "start_deg": significant(np.rad2deg(program.segments[0].motion.start), _FILE_DIGITS),
        "segment": [],
    }
    for seg in program.segments:
        m = seg.motion
        end = m.start + m.scales * m.primitive.derivatives(np.array([m.primitive.duration]))[0][0]
        entry = {
            "name": m.name,
            "to_deg": significant(np.rad2deg(end), _FILE_DIGITS),
            "time_scale": _time_scale_table(m.time_scale),
        }
        if seg.dwell_s:
            entry["dwell_s"] = float(seg.dwell_s)
        doc["segment"].append(entry)
    atomic_write(path, _toml_text(doc))
