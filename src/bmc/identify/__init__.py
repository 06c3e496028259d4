"""Identification of the arm's constants for the computed-torque baseline (CTM)."""

from bmc.identify.ctm import (
    ctm_torque,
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
    "THETA_NAMES",
    "DifferentiationFilter",
    "Identification",
    "LogSignals",
    "ModelIdentification",
    "RecursiveIdentification",
    "ctm_torque",
    "estimate",
    "estimate_model",
    "estimate_recursive",
    "from_theta",
    "log_signals",
    "regressor",
    "to_theta",
]
