"""The search for a basis: a population-based global search, then a local polish."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TextIO

import numpy as np
from scipy.optimize import differential_evolution, minimize
from tqdm import tqdm

from bmc.design.envelope import (
    Envelope,
    _grid,
    _start_interval,
)
from bmc.design.objective import (
    WorstCaseGain,
    _population_worst,
    population_regressors,
    worst_case_gain,
)
from bmc.errors import BmcError
from bmc.motion.motion import Motion
from bmc.motion.time_scale import Linear
from bmc.numerics.rounding import significant
from bmc.progress import progress_bar

__all__ = ["DESIGN_DIGITS", "Design", "design_basis"]

#: Significant digits of a designed motion's numbers: the search puts motions on a grid whose
#: products leave noise in the 13th digit and beyond; 12 digits keep the grid's values (and the
#: spec file writes them so).
DESIGN_DIGITS = 12

# The penalised objective of a candidate with an empty interval: above log(_SINGULAR_GAIN).
_INFEASIBLE = 40.0
# Rounding of the written design: scales, starts (degrees); rates go to the control grid.
_ROUND = {"scale": 1e-4, "start_deg": 1e-3}


@dataclass(frozen=True, eq=False)
class Design:
    """A designed basis and how it compares with a reference basis.

    Parameters
    ----------
    envelope : Envelope
        What it was designed within and for.
    motions : tuple of Motion
        The designed basis motions, named ``"a"``, ``"b"``, …, linear time scales.
    worst_case_gain : WorstCaseGain
        Of the design for the envelope's targets.
    reference : WorstCaseGain or None
        Of the envelope's comparison basis (:meth:`Envelope.comparison`: Table I on the
        envelope's primitive under the paper structure by default) for the same targets, under
        the same structure; ``None`` without one.
    evaluations : int
        Objective evaluations of the optimiser.
    seconds : float
        Wall time of the optimiser, s.
    """

    envelope: Envelope
    motions: tuple[Motion, ...]
    worst_case_gain: WorstCaseGain
    reference: WorstCaseGain | None
    evaluations: int
    seconds: float


def _round_inward(envelope: Envelope, params: np.ndarray) -> list[Motion]:
    """Motions of decoded parameters, rounded for the file and kept inside every bound."""
    eta_min, eta_max, speed = envelope._extent
    n = envelope.n_joints
    step_s, step_q = _ROUND["scale"], _ROUND["start_deg"]
    # A basis motion lasts a whole number of control periods (its record covers [0, r(T)] on the
    # control grid): rates are multiples of 1 / (rate_Hz T).
    step_r = 1.0 / (envelope.control_rate_hz * envelope.primitive.duration)
    least = np.ceil(envelope.scale_abs_min / step_s - 1e-6) * step_s
    out = []
    for i, row in enumerate(params):
        scales, start, rate = row[:n], row[n : 2 * n], row[2 * n]
        scales = np.round(scales / step_s) * step_s
        scales = np.where(np.abs(scales) < least, np.where(scales < 0, -least, least), scales)
        scales = np.clip(scales, envelope.scale_min, envelope.scale_max)
        lo, hi = _start_interval(
            scales, envelope.start_min, envelope.start_max, envelope.joint_min,
            envelope.joint_max, eta_min, eta_max,
        )  # fmt: skip
        # Starts on the rounding grid inside [lo, hi] (the interval is wider than a step: the
        # optimum's start is inside it, and a scale step moves it by ~1e-4 of the amplitude).
        start_deg = np.round(np.rad2deg(start) / step_q) * step_q
        lo_deg = np.ceil(np.rad2deg(lo) / step_q - 1e-6) * step_q
        hi_deg = np.floor(np.rad2deg(hi) / step_q + 1e-6) * step_q
        start_deg = np.clip(start_deg, lo_deg, hi_deg)
        rate_lo = max(
            envelope.slope_min, float(np.max(np.abs(scales) * speed / envelope.speed_limit))
        )
        high = math.floor(envelope.slope_max / step_r + 1e-6)
        steps = min(max(round(rate / step_r), math.ceil(rate_lo / step_r - 1e-6)), high)
        rate = steps * step_r
        out.append(
            Motion.from_degrees(
                envelope.primitive,
                significant(scales, DESIGN_DIGITS),
                significant(start_deg, DESIGN_DIGITS),
                Linear(*significant([rate], DESIGN_DIGITS)),
                name=chr(ord("a") + i),
            )
        )
    return out


@dataclass(frozen=True, eq=False)
class _ObjectiveData:
    """What every evaluation of the objective shares: the grid and the targets' regressors."""

    t: np.ndarray  # (N,) primitive times, s
    n1: np.ndarray  # (K, N, n, nu) targets' N_x1
    n2: np.ndarray  # (K, N, n, nu) targets' N_x2
    sigma: np.ndarray  # (n_motions n,) error size of each basis-torque row, N·m

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])


def _objective_data(envelope: Envelope) -> _ObjectiveData:
    structure, n = envelope.structure, envelope.n_joints
    t = _grid(envelope.primitive, envelope.samples)
    shape = (len(envelope.targets), t.size, n, structure.n_unknowns)
    n1, n2 = np.empty(shape), np.empty(shape)
    for k, x in enumerate(envelope.targets):
        n1[k], n2[k] = structure.regressors(x, t)
    return _ObjectiveData(t, n1, n2, np.tile(envelope.basis_error, envelope.n_motions))


def _population_objective(envelope: Envelope, data: _ObjectiveData, x: np.ndarray) -> np.ndarray:
    """``log max_x max_t g_x(t)`` per candidate (P, n_variables), penalised when infeasible."""
    params, violation = envelope.decode(x)
    value = _INFEASIBLE + violation
    feasible = violation <= 0
    if np.any(feasible):
        b = population_regressors(envelope.structure, envelope.primitive, params[feasible], data.t)
        worst = _population_worst(b, data.n1, data.n2, data.sigma, data.dt)
        value[feasible] = np.log(worst)
    return value


def design_basis(envelope: Envelope, *, progress: TextIO | None = None) -> Design:
    """Choose basis motions that minimise the worst-case noise amplification for the targets.

    Deterministic for the envelope's seed (see the module docstring for the objective and the
    optimiser).

    Parameters
    ----------
    envelope : Envelope
        Bounds, targets, structure and optimiser settings.
    progress : text stream, optional
        Where a progress bar of the search's generations goes, on a terminal only
        (``sys.stderr`` from the command line); none by default.

    Returns
    -------
    Design

    Raises
    ------
    BmcError
        If no design satisfies the bounds.
    """
    data = _objective_data(envelope)
    bounds = [(0.0, 1.0)] * envelope.n_variables
    evaluations = 0

    def objective(x: np.ndarray) -> np.ndarray:
        nonlocal evaluations
        pop = np.asarray(x, dtype=float)
        single = pop.ndim == 1
        pop = pop.reshape(envelope.n_variables, -1).T
        evaluations += pop.shape[0]
        value = _population_objective(envelope, data, pop)
        return value[0] if single else value

    start = time.perf_counter()
    total = envelope.max_iterations
    with progress_bar(progress, total=total, label="design", unit="generation") as bar:
        result = differential_evolution(
            objective,
            bounds,
            seed=envelope.seed,
            maxiter=envelope.max_iterations,
            popsize=envelope.population,
            recombination=0.9,
            tol=1e-8,
            polish=False,
            vectorized=True,
            updating="deferred",
            callback=_advance(bar),
        )
    best = result.x
    if envelope.polish_evaluations:
        # The objective is a maximum, not smooth: a simplex refines the best member far better
        # than the default gradient polish (measured: ~3 against ~4.5 for the shipped envelope).
        local = minimize(
            objective,
            result.x,
            method="Nelder-Mead",
            bounds=bounds,
            options={"maxfev": envelope.polish_evaluations, "xatol": 1e-7, "fatol": 1e-10},
        )
        best = local.x if local.fun <= result.fun else result.x
    seconds = time.perf_counter() - start
    params, violation = envelope.decode(best)
    if violation[0] > 0:
        raise BmcError(
            "bounds: the optimiser found no basis motions inside them; widen the scale, start, "
            "joint or rate ranges or the speed limits"
        )
    motions = tuple(_round_inward(envelope, params[0]))
    for m in motions:
        why = envelope.violations(m)
        if why:  # pragma: no cover - rounding inward keeps every bound
            raise BmcError(f"design: motion {m.name!r} breaks a bound after rounding: {why}")
    kwargs = {
        "samples": envelope.samples,
        "basis_error": envelope.basis_error,
        "structure": envelope.structure,
    }
    comparison = envelope.comparison()
    return Design(
        envelope,
        motions,
        worst_case_gain(motions, envelope.targets, **kwargs),
        None if comparison is None else worst_case_gain(comparison[1], envelope.targets, **kwargs),
        evaluations,
        seconds,
    )


def _advance(bar: tqdm) -> Callable[[object], None]:
    """A differential-evolution callback that advances the bar and never stops the search."""

    def callback(intermediate_result: object) -> None:
        bar.update(1)  # returns True on a redraw, which would stop the search if passed on

    return callback
