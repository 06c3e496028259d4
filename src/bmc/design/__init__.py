"""Basis-motion design: the objective, the envelope, the search."""

from bmc.design.envelope import (
    DEFAULT_CONTROL_RATE_HZ,
    DEFAULT_SCALE_ABS_MIN,
    LEARNING_TABLES,
    POLISH_EVALUATIONS,
    Envelope,
    TargetRange,
    paper_basis,
)
from bmc.design.objective import (
    DEFAULT_SAMPLES,
    START_RTOL,
    WorstCaseGain,
    population_regressors,
    start_dependence,
    worst_case_gain,
)
from bmc.design.search import (
    DESIGN_DIGITS,
    Design,
    design_basis,
)

__all__ = [
    "DEFAULT_CONTROL_RATE_HZ",
    "DEFAULT_SAMPLES",
    "DEFAULT_SCALE_ABS_MIN",
    "DESIGN_DIGITS",
    "LEARNING_TABLES",
    "POLISH_EVALUATIONS",
    "START_RTOL",
    "Design",
    "Envelope",
    "TargetRange",
    "WorstCaseGain",
    "design_basis",
    "paper_basis",
    "population_regressors",
    "start_dependence",
    "worst_case_gain",
]
