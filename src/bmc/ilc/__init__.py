"""Iterative learning control of the basis torques: laws, the learner, the simulated loop."""

from bmc.ilc.laws import (
    ArimotoLaw,
    InertiaGuess,
    InverseModelLaw,
    LearningLaw,
    ModelInertiaGuess,
    NaiveLaw,
    QFilter,
    measured_velocity,
    torque_error,
)
from bmc.ilc.learner import (
    Learner,
    LearnerSettings,
    LearnerState,
    LearnerStatus,
    LearningResult,
)
from bmc.ilc.loop import (
    Checkpoint,
    evaluate,
    learn,
)
from bmc.ilc.record import (
    BACKOFF,
    TrialErrors,
)
from bmc.ilc.spec import (
    IlcSpec,
)

__all__ = [
    "BACKOFF",
    "ArimotoLaw",
    "Checkpoint",
    "IlcSpec",
    "InertiaGuess",
    "InverseModelLaw",
    "Learner",
    "LearnerSettings",
    "LearnerState",
    "LearnerStatus",
    "LearningLaw",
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
