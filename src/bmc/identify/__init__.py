"""The baselines that identify or learn the arm: the computed-torque method's constants (CTM) and
a learned inverse-dynamics model (GP)."""

from bmc.identify.ctm import (
    ctm_torque,
)
from bmc.identify.learned import (
    FIT_SAMPLES,
    LearnedDynamics,
    fit_learned_dynamics,
    learned_torque,
)
from bmc.identify.model import (
    ModelIdentification,
    estimate_model,
)
from bmc.identify.paper import (
    THETA_NAMES,
    Identification,
    estimate,
    from_theta,
    regressor,
    to_theta,
)
from bmc.identify.recursive import (
    RecursiveIdentification,
    estimate_recursive,
)
from bmc.identify.signals import (
    DEFAULT_MIN_SPEED,
    DifferentiationFilter,
    LogSignals,
    log_signals,
)

__all__ = [
    "DEFAULT_MIN_SPEED",
    "FIT_SAMPLES",
    "THETA_NAMES",
    "DifferentiationFilter",
    "Identification",
    "LearnedDynamics",
    "LogSignals",
    "ModelIdentification",
    "RecursiveIdentification",
    "ctm_torque",
    "estimate",
    "estimate_model",
    "estimate_recursive",
    "fit_learned_dynamics",
    "from_theta",
    "learned_torque",
    "log_signals",
    "regressor",
    "to_theta",
]
