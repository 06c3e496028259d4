"""Iterative learning control of the basis torques: laws, the learner, the simulated loop."""

from bmc.ilc.laws import (
    ArimotoLaw,
    InertiaGuess,
    InverseModelLaw,
    ModelInertiaGuess,
    NaiveLaw,
    QFilter,
    measured_velocity,
    torque_error,
)
from bmc.ilc.learner import (
    STATUSES,
    Learner,
    LearnerSettings,
    LearnerState,
    LearningResult,
)
from bmc.ilc.loop import (
    evaluate,
    learn,
)
from bmc.ilc.record import (
    TrialErrors,
)
from bmc.ilc.spec import (
    IlcSpec,
)

__all__ = [
    "STATUSES",
    "ArimotoLaw",
    "IlcSpec",
    "InertiaGuess",
    "InverseModelLaw",
    "Learner",
    "LearnerSettings",
    "LearnerState",
    "LearningResult",
    "ModelInertiaGuess",
    "NaiveLaw",
    "QFilter",
    "TrialErrors",
    "evaluate",
    "learn",
    "measured_velocity",
    "torque_error",
]
