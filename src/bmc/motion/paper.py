"""The paper's setup (Section IV): primitive, basis motions (Table I), targets (Table II), gains."""

from __future__ import annotations

import numpy as np

from bmc.motion.motion import Motion
from bmc.motion.primitive import Quintic
from bmc.motion.time_scale import Linear, Polynomial

__all__ = ["KP", "KV", "PRIMITIVE", "table_i", "table_ii"]

#: ``phi = 80 deg``, ``T = 2.0 s``.
PRIMITIVE = Quintic(amplitude=float(np.deg2rad(80.0)), duration=2.0)

#: Feedback gains of eq. (2): ``K_v`` in N·m·s/rad and ``K_p`` in N·m/rad.
KV = (1.4, 0.4)
KP = (23.0, 2.9)


def table_i() -> list[Motion]:
    """The four basis motions (a)–(d) of Table I (eq. 23 with motion (a)'s typo mended).

    Returns
    -------
    list of Motion
    """
    rows = [("a", 1.0, 1.0, 1.4), ("b", 1.0, 1.0, 1.0), ("c", 1.2, 1.0, 1.0), ("d", 1.5, 1.0, 1.0)]
    return [
        Motion.from_degrees(PRIMITIVE, (m, n), (-50.0, 5.0), Linear(rate), name=name)
        for name, rate, m, n in rows
    ]


def table_ii() -> list[Motion]:
    """The five target motions of Table II, named ``"1"`` … ``"5"``.

    Returns
    -------
    list of Motion
        Cases 1–3 last 2.5 s, Cases 4–5 last 1.7 s.
    """
    rows = [
        ("1", Polynomial((0.0, 1.1, -0.475, 0.275)), (0.8, 1.2), (-30.0, 10.0)),
        ("2", Linear(1.25), (0.8, 1.2), (-30.0, 10.0)),
        ("3", Polynomial((0.0, 2.5, -1.175, 0.275)), (0.8, 1.2), (-30.0, 10.0)),
        ("4", Polynomial((0.0, 0.9, -0.075, 0.025)), (-0.9, -1.1), (30.0, -10.0)),
        ("5", Polynomial((0.0, 0.9, -0.075, 0.025)), (-0.8, -1.2), (30.0, -10.0)),
    ]
    return [
        Motion.from_degrees(PRIMITIVE, scales, start, ts, name=name)
        for name, ts, scales, start in rows
    ]
