"""Target motion files (TOML): a motion's scales, start and time scale."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from bmc.errors import BmcError, FileFormatError
from bmc.files.atomic import atomic_write
from bmc.files.toml import _FILE_DIGITS, _load_toml, _Table, _toml_text
from bmc.motion.limits import JointLimits
from bmc.motion.motion import Motion
from bmc.motion.primitive import Primitive, Quintic
from bmc.motion.time_scale import Linear, Polynomial, TimeScale
from bmc.numerics.rounding import significant

__all__ = ["load_target", "save_target"]


def save_target(path: str | os.PathLike, motion: Motion) -> None:
    """Write a target motion as TOML (``name``, ``scales``, ``start_deg``, ``time_scale``).

    Parameters
    ----------
    path : path-like
        Destination.
    motion : Motion
        A motion with a linear or polynomial time scale.
    """
    atomic_write(path, _toml_text(_motion_table(motion, _FILE_DIGITS)))


def _time_scale_table(ts: TimeScale) -> dict:
    """The file form of a linear or polynomial time scale: ``{kind = "linear", rate = 1.2}``."""
    if isinstance(ts, Linear):
        return {"kind": "linear", "rate": float(ts.slope)}
    if isinstance(ts, Polynomial):
        return {"kind": "polynomial", "coefficients": [float(c) for c in ts.coefficients]}
    raise BmcError(
        f"time_scale: only linear and polynomial time scales have a file form, got {ts!r}"
    )


def _motion_table(motion: Motion, digits: int) -> dict:
    """A motion's table in a target, manifest or spec; scales and starts to ``digits`` digits."""
    return {
        "name": motion.name,
        "scales": significant(motion.scales, digits),
        "start_deg": significant(np.rad2deg(motion.start), digits),
        "time_scale": _time_scale_table(motion.time_scale),
    }


def _primitive_table(primitive: Primitive, digits: int | None = None) -> dict:
    """The ``[primitive]`` table; the amplitude to ``digits`` digits (exact when ``None``)."""
    if not isinstance(primitive, Quintic):
        raise BmcError(f"primitive: only the quintic has a file form, got {primitive!r}")
    amplitude = math.degrees(primitive.amplitude)
    if digits is not None:
        [amplitude] = significant([amplitude], digits)
    return {"kind": "quintic", "amplitude_deg": amplitude, "duration_s": float(primitive.duration)}


def _time_scale(table: _Table) -> TimeScale:
    kind = table.get("kind", "string", '"linear" or "polynomial"')
    if kind == "linear":
        slope = table.get("rate", "number", "a positive number")
        if not slope > 0:  # the file's name for Linear.slope
            raise FileFormatError(f"{table.where}.rate: expected a number > 0, got {slope!r}")
        ts: TimeScale = Linear(slope)
    elif kind == "polynomial":
        ts = Polynomial(tuple(table.get("coefficients", "numbers", "numbers, lowest power first")))
    else:
        raise FileFormatError(
            f'{table.where}.kind: expected "linear" or "polynomial", got {kind!r}'
        )
    table.done()
    return ts


# What one point-to-point move of a joint can be: at most a turn (the scales, |m| <= a few, carry
# the rest; 8000 is a unit slip), over at most ten minutes (a learning run repeats it 40 times;
# 2000 is milliseconds typed as seconds). Every reader of a [primitive] table comes through here.
_MAX_AMPLITUDE_DEG = 360.0
_MAX_DURATION_S = 600.0


def _primitive(table: _Table) -> Primitive:
    kind = table.get("kind", "string", '"quintic"')
    if kind != "quintic":
        raise FileFormatError(f'{table.where}.kind: expected "quintic", got {kind!r}')
    amplitude = table.get("amplitude_deg", "number", "degrees")
    if not 0 < amplitude <= _MAX_AMPLITUDE_DEG:
        raise FileFormatError(
            f"{table.where}.amplitude_deg: expected a number of degrees in (0, "
            f"{_MAX_AMPLITUDE_DEG:g}] (at most one turn), got {amplitude!r}"
        )
    duration = table.get("duration_s", "number", "seconds")
    if not 1e-6 <= duration <= _MAX_DURATION_S:
        raise FileFormatError(
            f"{table.where}.duration_s: expected a number of seconds in [1e-06, "
            f"{_MAX_DURATION_S:g}], got {duration!r}"
        )
    prim = Quintic(math.radians(amplitude), duration)
    table.done()
    return prim


def _motion(table: _Table, primitive: Primitive, where: str, name: str = "") -> Motion:
    scales = table.get("scales", "numbers", "one per joint")
    start = table.get("start_deg", "numbers", "degrees, one per joint")
    if len(start) != len(scales):
        raise FileFormatError(
            f"{where}.start_deg: expected {len(scales)} values (one per joint, as scales), "
            f"got {len(start)}"
        )
    ts = _time_scale(table.get("time_scale", "table"))
    try:
        return Motion.from_degrees(primitive, scales, start, ts, name=name)
    except BmcError as exc:
        if isinstance(exc, FileFormatError):
            raise
        raise FileFormatError(f"{where}: {exc}") from None


def load_target(
    path: str | os.PathLike, primitive: Primitive, *, joint_limits: JointLimits | None = None
) -> Motion:
    """Read a target motion: ``scales``, ``start_deg``, ``time_scale`` (and an optional ``name``).

    Parameters
    ----------
    path : path-like
        The target TOML.
    primitive : Primitive
        The basis set's primitive, which the target shares.
    joint_limits : JointLimits, optional
        The arm's joint range (a basis manifest's): a target that leaves it is refused.

    Returns
    -------
    Motion
    """
    path = Path(path)
    doc = _Table(_load_toml(path), str(path))
    name = doc.get("name", "string", default=path.stem, required=False)
    motion = _motion(doc, primitive, str(path), name)
    doc.done()
    if joint_limits is not None:
        try:
            joint_limits.check(motion, f"target {name!r}")
        except BmcError as exc:
            raise FileFormatError(f"{path}: {exc}") from None
    return motion
