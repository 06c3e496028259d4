"""The known dynamics structure: for a motion, the matrices ``N_x1(t)`` and ``N_x2(t)`` of eq. (19).

A structure says how a motion's torque depends on the unknown time series ``p(t)``:
``tau_x(t) = N_x1(t) p(t) + N_x2(t) ∫_0^t p``. The composition code works with any structure.
:class:`ModelStructure` derives it for any arm from a kinematic model (Pinocchio, imported lazily).
"""

from bmc.structure.base import Structure
from bmc.structure.friction import FrictionDictionary
from bmc.structure.model import ModelStructure
from bmc.structure.time_scale_only import TimeScaleOnly
from bmc.structure.two_link import PaperTwoLink

__all__ = [
    "FrictionDictionary",
    "ModelStructure",
    "PaperTwoLink",
    "Structure",
    "TimeScaleOnly",
]
