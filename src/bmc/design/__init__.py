"""Basis-motion design: the objective, the envelope, the search."""

from bmc.design.envelope import (
    DEFAULT_CONTROL_RATE_HZ,
    DEFAULT_SCALE_ABS_MIN,
    Envelope,
    TargetRange,
    paper_basis,
)
from bmc.design.objective import (
    DEFAULT_SAMPLES,
    START_RTOL,
    Amplification,
    amplification,
    population_regressors,
    start_dependence,
)
from bmc.design.search import (
    Design,
    design_basis,
)

__all__ = [
    "DEFAULT_CONTROL_RATE_HZ",
    "DEFAULT_SAMPLES",
    "DEFAULT_SCALE_ABS_MIN",
    "START_RTOL",
    "Amplification",
    "Design",
    "Envelope",
    "TargetRange",
    "amplification",
    "design_basis",
    "paper_basis",
    "population_regressors",
    "start_dependence",
]
