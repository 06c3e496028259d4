"""The motions of the class: primitives, time scales, motions, programs, joint limits, and the
paper's Tables I and II."""

from bmc.motion.limits import (
    JointLimits,
    joint_range,
)
from bmc.motion.motion import (
    Motion,
    Trajectory,
    real_time_grid,
)
from bmc.motion.paper import (
    KP,
    KV,
    PRIMITIVE,
    table_i,
    table_ii,
)
from bmc.motion.primitive import (
    CallablePrimitive,
    Primitive,
    Quintic,
)
from bmc.motion.program import (
    Program,
    Segment,
    move,
)
from bmc.motion.time_scale import (
    CallableTimeScale,
    Linear,
    Polynomial,
    TimeScale,
)

__all__ = [
    "KP",
    "KV",
    "PRIMITIVE",
    "CallablePrimitive",
    "CallableTimeScale",
    "JointLimits",
    "Linear",
    "Motion",
    "Polynomial",
    "Primitive",
    "Program",
    "Quintic",
    "Segment",
    "TimeScale",
    "Trajectory",
    "joint_range",
    "move",
    "real_time_grid",
    "table_i",
    "table_ii",
]
