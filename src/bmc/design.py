"""Basis-motion design: choose basis motions that keep the noise amplification of eq. (26) low.

The paper's Table I basis has ``cond B(t)`` of 1,092–4,249: motions (b), (c), (d) differ only by
their time scale, and the solve of eq. (26) multiplies the learned torques' errors. This module
chooses the basis motions instead, within the user's bounds, so that an error of the basis torques
reaches the composed torques of the targets as little as possible. It designs for any structure
(:class:`~bmc.structure.Structure`): the paper's eq. (20) by default, or the structure derived
from an arm's kinematic model (:class:`~bmc.structure.ModelStructure`, ``n`` joints) that the
envelope names.

The objective
-------------
For a basis of ``M`` motions with linear time scales (``beta = 0``, so that eq. (24) holds instant
by instant) and a target ``x``, an error ``e(t)`` of the ``n M`` stacked basis torques (``n``
joints) reaches the composed torque of eq. (27) as

``delta tau_x(t) = N_x1(t) B(t)^+ e(t) + N_x2(t) ∫_0^t B(s)^+ e(s) ds``

with ``B^+`` the inverse of eq. (26) (the least-squares pseudo-inverse for more motions than the
fewest, ``ceil(n_unknowns / n)``). Each basis-torque row ``r`` carries an error of size
``sigma_j`` (N·m, the ``basis_error_Nm`` of its joint ``j``; 1 by default, which makes the gain
dimensionless): ``e = S u``, ``S = diag(sigma)``. The *noise amplification* of target ``x`` at
primitive time ``t`` is

``g_x(t) = ||N_x1(t) B(t)^+ S||_2 + ||N_x2(t) J(t)||_2``,  ``J(t) = ∫_0^t B(s)^+ S ds``

(matrix 2-norms, the largest singular value). The first term is the exact gain of an error at
``t`` (for errors independent across rows with unit variance, the largest standard deviation of
the composed torque in any direction). The second is the gain, through eq. (27)'s integral term, of
an error that stays constant over ``[0, t]``: learned torques are Q-filtered and their errors are
smooth, and for the Table II targets this term is the larger one (up to ~8x the first with the
paper's basis). The sum bounds the constant-error gain by the triangle inequality and gives no
credit for cancellation between the terms, which an error that is not constant would undo. For
linear-time-scale targets ``N_x2 = 0`` and ``g_x`` is exact for any error. ``J`` is integrated by
the trapezoidal rule on the grid. ``g_x`` does not depend on how the structure parameterises
``p(t)`` (a change of the unknowns' units scales the columns of ``N_x1`` and ``B`` alike), so the
paper's and a model's structure compare on the same footing.

The design's objective is the worst case ``max_x max_t g_x(t)`` over the targets and a uniform grid
of ``samples`` primitive times on ``[0, T]`` (101 by default: ``B(t)^+`` is smooth, and the worst
case on the 20 ms grid is within 0.01 % of that on a 1 ms grid, measured for Table I and a
design). ``cond B(t)`` (2-norm, unscaled, as :func:`bmc.compose.p_table` reports it) is reported
beside it; unlike ``g_x`` it depends on the units of ``p``.

The optimiser
-------------
Each basis motion is its scales ``s_j`` and starts ``q0_j`` per joint and its rate ``gamma``
(``r(t) = gamma t``). The bounds are kept by construction: the optimiser moves fractions in
``[0, 1]``, per motion one per joint spread over its allowed scales (``[scale_min, scale_max]``
without ``(-scale_abs_min, scale_abs_min)``), one per joint whose start enters ``N_x1``, placing
the start in the interval of starts whose path stays inside the joint range and inside
``[start_deg_min, start_deg_max]``, and one placing ``gamma`` log-uniformly between the smallest
rate that keeps the peak real-time speed ``|s_j| max|eta_dot| / gamma`` under each joint's speed
limit (and ``rate_min``) and ``rate_max``. A start that does not enter ``N_x1`` is set to the
middle of its feasible interval: eq. (20) depends on joint 2's angle only, and a serial arm's
regressor does not depend on the first joint's angle when its axis is parallel to gravity or
gravity is off. Which starts enter is measured, not assumed: a start enters when moving it by
1 rad changes ``N_x1`` of any of a few seeded probe motions by more than :data:`START_RTOL` of
its size (:func:`start_dependence`). For the paper's structure the variables are
``(m, n, q02, gamma)`` per motion, ``4 M`` in all; for an ``n``-joint model, up to ``(2 n + 1) M``.
A scale for which an interval is empty is penalised by the violation.

SciPy's ``differential_evolution`` (seeded, deferred updating, vectorised over the population, no
gradient polish) minimises ``log`` of the objective, and a bounded Nelder–Mead simplex refines its
best member (the objective is a maximum, not smooth). Per generation, the basis regressors of the
whole population are built at once (:func:`population_regressors`): under the paper structure by
its compiled eq. (20) (:class:`~bmc.structure.PaperTwoLink`'s own kernel), under any other by the
structure's :meth:`~bmc.structure.Structure.regressors` per candidate motion (for the two-joint
:class:`~bmc.structure.ModelStructure`, ~0.4 ms per motion on a 51-sample grid: the cost of a
model design). A compiled kernel then evaluates the population's gains in parallel (``B^+`` by
Cholesky of ``B^T B``; it agrees with :func:`amplification` to ~1e-9). The result is rounded
inward of every bound: scales to 1e-4, starts to 1e-3 degrees, and rates to multiples of
``1 / (rate_Hz T)`` so that every basis motion lasts a whole number of control periods
(``[controller] rate_Hz`` of the spec); its objective is then recomputed by :func:`amplification`
with SVD pseudo-inverses. The run is deterministic for the envelope's seed.

The envelope (TOML)
-------------------
Strict like every bmc file: an unknown key is an error. Angles in degrees only where the key says
so; a list has one value per joint of the structure::

    [primitive]                      # as in a basis manifest
    kind = "quintic"
    amplitude_deg = 80.0
    duration_s = 2.0

    [structure]                      # optional, as in a basis manifest: "paper_two_link" (the
    kind = "model"                   # default) or "model" with a .urdf / MJCF .xml file
    model = "pa10_two_link.xml"      # relative to the envelope, and the optional switches
    rotor_inertia = true             # rotor_inertia, viscous, coulomb, gravity (true if absent)

    [bounds]                         # one value per joint where a list
    start_deg_min = [-55.0, -110.0]  # q0 of a basis motion, degrees
    start_deg_max = [40.0, 120.0]
    scale_min = [-1.5, -1.5]         # s_j; a negative scale moves the joint the other way
    scale_max = [1.5, 1.5]
    scale_abs_min = [0.25, 0.25]     # optional (0.1 each): smallest |scale|, static friction
    joint_min_deg = [-55.0, -110.0]  # every basis motion and target stays inside, degrees
    joint_max_deg = [40.0, 120.0]
    speed_limit_rad_s = [2.0, 2.5]   # peak real-time joint speed of a basis motion, rad/s
    rate_min = 0.6                   # linear time scale r(t) = rate t (eq. 23): rate range
    rate_max = 2.0

    [design]
    n_motions = 4                    # >= ceil(n_unknowns / n_joints): 4 for eq. (22)'s 8
    seed = 0                         # optional (0): the optimiser's seed
    max_iterations = 100             # optional (100): differential-evolution generations
    population = 10                  # optional (10): population per design variable
    polish_evaluations = 4000        # optional (4000): Nelder-Mead evaluations after it
    samples = 101                    # optional (101): primitive-time grid of the objective
    basis_error_Nm = [1.0, 1.0]      # optional (1 each): basis-torque error per joint, N·m

    [[target]]                       # zero or more, as in a target TOML
    name = "1"                       # optional
    scales = [0.8, 1.2]
    start_deg = [-30.0, 10.0]
    time_scale = { kind = "polynomial", coefficients = [0.0, 1.1, -0.475, 0.275] }

    [target_range]                   # optional: random targets
    scale_min = [-1.2, -1.2]
    scale_max = [1.2, 1.2]
    start_deg_min = [-50.0, -100.0]  # a start is drawn within this and the joint range
    start_deg_max = [30.0, 100.0]
    time_scales = [{ kind = "linear", rate = 1.25 }]   # sample k takes entry k mod len
    samples = 5
    seed = 0

    [[reference]]                    # optional: the basis to compare with, as [[target]]
    name = "a"                       # (linear time scales); Table I by default under the
    scales = [1.0, 1.4]              # paper structure, none by default under another
    start_deg = [-50.0, 5.0]
    time_scale = { kind = "linear", rate = 1.0 }

    [controller]                     # optional: copied into the spec; else the shipped spec's
    [law]                            # optional, likewise
    [learning]                       # optional, likewise

At least one target is needed (``[[target]]`` or ``[target_range]``), and every target must stay
inside the joint range. The ``time_scale_only`` structure of a manifest fixes the path, which
leaves nothing to design, and is refused.

The learning spec that ``bmc design`` writes (:func:`spec_text`) is read by
:func:`bmc.ilc.load_spec`; it carries the envelope's ``[structure]`` (none for the paper's), which
``bmc learn`` writes into the learned basis manifest. For an arm other than the paper's two
joints the envelope needs its own ``[controller]`` and ``[law]`` (the shipped spec's are the
paper's arm's); they are checked when the envelope is read.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import re
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.optimize import differential_evolution, minimize

from bmc._checks import finite_array
from bmc.errors import BmcError, FileFormatError
from bmc.io import (
    _load_toml,
    _motion,
    _primitive,
    _structure,
    _structure_toml,
    _Table,
    _time_scale,
    atomic_write,
    file_reference,
)
from bmc.motion import Motion
from bmc.primitives import Primitive, Quintic
from bmc.structure import ModelStructure, PaperTwoLink, Structure, TimeScaleOnly
from bmc.structure.two_link import _stacked as _paper_stacked
from bmc.timescale import Linear, TimeScale

__all__ = [
    "DEFAULT_SAMPLES",
    "DEFAULT_SCALE_ABS_MIN",
    "START_RTOL",
    "Amplification",
    "Design",
    "Envelope",
    "TargetRange",
    "add_design_parser",
    "amplification",
    "design_basis",
    "load_envelope",
    "main_design",
    "paper_basis",
    "population_regressors",
    "spec_text",
    "start_dependence",
]

#: Samples of the primitive-time grid on which the objective is evaluated (20 ms for T = 2 s).
DEFAULT_SAMPLES = 101

#: Smallest ``|scale|`` of each joint of a basis motion unless the envelope says otherwise: 0.1 of
#: the primitive's amplitude (8 degrees for the paper's), below which static friction dominates.
DEFAULT_SCALE_ABS_MIN = 0.1

#: Relative change of ``N_x1`` above which a joint's start enters it (:func:`start_dependence`).
#: A start the structure ignores changes ``N_x1`` by rounding at most (measured exactly 0 for
#: eq. 20 and for Pinocchio's regressor, which works in joint frames); a start that enters changes
#: it by a fraction of order 1 when moved by 1 rad (0.75–1.2 for the shipped MJCF, eq. 20 and the
#: three-joint arm of the tests), so 1e-9 sits in a gap of eight orders of magnitude or more.
START_RTOL = 1e-9

# Gain given to a basis whose B^T B loses positive definiteness in double precision (a pivot
# below 1e-15 of its largest diagonal: cond B above ~3e7, past compose.MAX_CONDITION).
_SINGULAR_GAIN = 1e12
# The penalised objective of a candidate with an empty interval: above log(_SINGULAR_GAIN).
_INFEASIBLE = 40.0
# Rounding of the written design: scales, starts (degrees); rates go to the control grid.
_ROUND = {"scale": 1e-4, "start_deg": 1e-3}
# Objective evaluations of the Nelder-Mead refinement after differential evolution, by default.
_POLISH_EVALUATIONS = 4000
# Most basis motions: 12, or twice the fewest for a structure that needs more than six.
_MAX_MOTIONS = 12
_LEARNING_TABLES = ("controller", "law", "learning")
# Probe motions of start_dependence (seeded) and the shift of a start, rad.
_START_PROBES = 3
_START_SHIFT = 1.0


# ---------------------------------------------------------------------------------------------
# The objective


@dataclass(frozen=True, eq=False)
class Amplification:
    """Noise amplification ``g_x(t)`` of a basis for a set of targets (see the module docstring).

    Parameters
    ----------
    t : numpy.ndarray, shape (N,)
        Primitive times, s.
    instant : numpy.ndarray, shape (K, N)
        ``||N_x1(t) B(t)^+ S||_2`` per target: the composed-torque error, N·m, for basis-torque
        errors of the size ``S`` (with the default 1 N·m per joint, N·m per N·m).
    integral : numpy.ndarray, shape (K, N)
        ``||N_x2(t) ∫_0^t B^+ S||_2`` per target, likewise.
    condition : numpy.ndarray, shape (N,)
        ``cond B(t)`` (2-norm, unscaled).
    targets : tuple of str
        Target names, in order.
    """

    t: np.ndarray
    instant: np.ndarray
    integral: np.ndarray
    condition: np.ndarray
    targets: tuple[str, ...]

    def __post_init__(self) -> None:
        t = finite_array("Amplification.t", self.t, (None,))
        k = len(self.targets)
        object.__setattr__(self, "t", t)
        for name in ("instant", "integral"):
            value = np.array(getattr(self, name), dtype=float)
            if value.shape != (k, t.size):
                raise BmcError(
                    f"Amplification.{name}: expected shape ({k}, {t.size}), got {value.shape}"
                )
            object.__setattr__(self, name, value)
        cond = np.array(self.condition, dtype=float)
        if cond.shape != t.shape:
            raise BmcError(f"Amplification.condition: expected shape ({t.size},), got {cond.shape}")
        object.__setattr__(self, "condition", cond)

    @property
    def gain(self) -> np.ndarray:
        """``g_x(t) = instant + integral``.

        Returns
        -------
        numpy.ndarray, shape (K, N)
        """
        return self.instant + self.integral

    @property
    def worst(self) -> float:
        """The objective: ``max_x max_t g_x(t)``.

        Returns
        -------
        float
        """
        return float(np.max(self.gain))

    @property
    def worst_at(self) -> tuple[str, float]:
        """Where the worst case is: the target's name and the primitive time, s.

        Returns
        -------
        tuple of (str, float)
        """
        k, i = np.unravel_index(int(np.argmax(self.gain)), self.gain.shape)
        return self.targets[k], float(self.t[i])

    @property
    def max_condition(self) -> float:
        """``max_t cond B(t)``.

        Returns
        -------
        float
        """
        return float(np.max(self.condition))


def amplification(
    basis: Sequence[Motion],
    targets: Sequence[Motion],
    samples: int = DEFAULT_SAMPLES,
    basis_error=None,
    structure: Structure | None = None,
) -> Amplification:
    """Noise amplification of a basis for targets (module docstring), by SVD pseudo-inverses.

    Parameters
    ----------
    basis : sequence of Motion
        Basis motions; each must have ``N_x2 = 0`` (a linear time scale under the paper's
        structure, eq. 23).
    targets : sequence of Motion
        Targets of the structure's class with the basis' primitive.
    samples : int, optional
        Uniform primitive-time grid on ``[0, T]``.
    basis_error : array_like, shape (n_joints,), optional
        Error size of the basis torques per joint, N·m (``S`` of the module docstring); 1 each by
        default.
    structure : Structure, optional
        Defaults to :class:`~bmc.structure.PaperTwoLink`.

    Returns
    -------
    Amplification
    """
    structure = structure or PaperTwoLink()
    basis, targets = list(basis), list(targets)
    if not basis or not targets:
        raise BmcError("amplification: expected one or more basis motions and targets")
    nj = structure.n_joints
    if len(basis) * nj < structure.n_unknowns:
        raise BmcError(
            f"amplification: {len(basis)} basis motions give {len(basis) * nj} equations for "
            f"{structure.n_unknowns} unknowns; expected at least "
            f"{math.ceil(structure.n_unknowns / nj)} motions"
        )
    if not (isinstance(samples, int) and samples >= 3):
        raise BmcError(f"samples: expected an integer >= 3, got {samples!r}")
    sigma = np.ones(nj) if basis_error is None else finite_array("basis_error", basis_error, (nj,))
    primitive = basis[0].primitive
    t = np.linspace(0.0, primitive.duration, samples)
    blocks = []
    for m in basis:
        if m.primitive != primitive:
            raise BmcError(f"basis motion {m.name!r}: its primitive differs from the first's")
        n1, n2 = structure.regressors(m, t)
        if np.any(n2 != 0.0):
            raise BmcError(
                f"basis motion {m.name!r}: its N_x2 is not zero (a nonlinear time scale); "
                "eq. (24) needs beta = 0 for basis motions"
            )
        blocks.append(n1)
    b = np.concatenate(blocks, axis=1)
    u, s, vt = np.linalg.svd(b, full_matrices=False)
    with np.errstate(divide="ignore"):
        cond = s[:, 0] / s[:, -1]
        pinv = np.einsum("nki,nk,njk->nij", vt, 1.0 / s, u)
    pinv = pinv * np.tile(sigma, len(basis))
    integral = cumulative_trapezoid(pinv, t, axis=0, initial=0.0)
    inst, integ = [], []
    for x in targets:
        if x.primitive != primitive:
            raise BmcError(f"target {x.name!r}: its primitive differs from the basis motions'")
        structure.check_motion(x, f"target {x.name!r}")
        n1, n2 = structure.regressors(x, t)
        inst.append(np.linalg.norm(n1 @ pinv, 2, axis=(1, 2)))
        integ.append(np.linalg.norm(n2 @ integral, 2, axis=(1, 2)))
    return Amplification(
        t, np.array(inst), np.array(integ), np.where(np.isfinite(cond), cond, np.inf),
        tuple(x.name for x in targets),
    )  # fmt: skip


def start_dependence(structure: Structure, primitive: Primitive) -> np.ndarray:
    """Which joints' starts enter ``N_x1`` of eq. (19) for a linear time scale.

    A start enters when moving it by 1 rad changes ``N_x1`` of one of a few seeded probe motions
    (scales of 0.5–1.5 either way, starts in ``[-pi/2, pi/2]``, rate 1) on an 11-sample grid by
    more than :data:`START_RTOL` of the largest entry. Eq. (20) gives ``[False, True]``; an arm
    whose first axis is parallel to gravity (or without gravity) gives ``False`` for joint 1.

    Parameters
    ----------
    structure : Structure
        Any structure whose class holds every motion with its joint count.
    primitive : Primitive
        The shared primitive.

    Returns
    -------
    numpy.ndarray of bool, shape (n_joints,)
    """
    n = structure.n_joints
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, primitive.duration, 11)
    enters = np.zeros(n, dtype=bool)
    for _ in range(_START_PROBES):
        scales = rng.uniform(0.5, 1.5, n) * rng.choice((-1.0, 1.0), n)
        start = rng.uniform(-0.5 * np.pi, 0.5 * np.pi, n)
        base = structure.regressors(Motion(primitive, scales, start, Linear(1.0)), t)[0]
        size = float(np.max(np.abs(base)))
        for j in range(n):
            moved = start.copy()
            moved[j] += _START_SHIFT
            other = structure.regressors(Motion(primitive, scales, moved, Linear(1.0)), t)[0]
            enters[j] |= bool(np.max(np.abs(other - base)) > START_RTOL * size)
    return enters


@numba.njit(cache=True, parallel=True)
def _paper_rows(params, eta):  # pragma: no cover - compiled
    """``B(t)`` of eq. (25) under eq. (20) for ``params[p] = [(m, n, q02, alpha), …]``."""
    size, nm, n_t = params.shape[0], params.shape[1], eta.size
    out = np.empty((size, n_t, 2 * nm, 8))
    zero = np.zeros(n_t)
    for p in numba.prange(size):
        for i in range(nm):
            sm, sn, q02, al = params[p, i, 0], params[p, i, 1], params[p, i, 2], params[p, i, 3]
            rows = _paper_stacked(sm, sn, sn * eta + q02, np.full(n_t, al), zero)
            out[p, :, 2 * i : 2 * i + 2, :] = rows[:, :, :8]
    return out


def population_regressors(
    structure: Structure, primitive: Primitive, params: np.ndarray, t: np.ndarray
) -> np.ndarray:
    """``B(t)`` of eq. (25) for each candidate basis of a population (linear time scales).

    Parameters
    ----------
    structure : Structure
        The structure; :class:`~bmc.structure.PaperTwoLink` is evaluated by its compiled eq. (20)
        for the whole population at once, any other by its
        :meth:`~bmc.structure.Structure.regressors` per motion.
    primitive : Primitive
        The shared primitive.
    params : numpy.ndarray, shape (P, M, 2 n_joints + 1)
        Per candidate and motion ``[s_1 … s_n, q0_1 … q0_n, gamma]`` (scales, starts in rad, the
        rate of ``r(t) = gamma t``).
    t : numpy.ndarray, shape (N,)
        Primitive times, s.

    Returns
    -------
    numpy.ndarray, shape (P, N, M n_joints, n_unknowns)
        Motion ``i``'s rows are ``i n … (i + 1) n − 1``, joint by joint (eq. 25's order).
    """
    n, nu = structure.n_joints, structure.n_unknowns
    params = np.asarray(params, dtype=float)
    if params.ndim != 3 or params.shape[2] != 2 * n + 1:
        raise BmcError(
            f"population_regressors: params: expected shape (P, M, {2 * n + 1}), got {params.shape}"
        )
    if isinstance(structure, PaperTwoLink):
        eta = primitive.derivatives(t)[0]
        kernel = np.stack(
            (params[..., 0], params[..., 1], params[..., 3], 1.0 / params[..., 4]), axis=-1
        )
        return _paper_rows(np.ascontiguousarray(kernel), eta)
    size, nm = params.shape[0], params.shape[1]
    out = np.empty((size, t.size, nm * n, nu))
    for p in range(size):
        for i in range(nm):
            x = params[p, i]
            motion = Motion(primitive, x[:n], x[n : 2 * n], Linear(float(x[2 * n])))
            out[p, :, i * n : (i + 1) * n, :] = structure.regressors(motion, t)[0]
    return out


@numba.njit(cache=True)
def _largest_eigenvalue(g):  # pragma: no cover - compiled
    """Largest eigenvalue of a small symmetric matrix (closed form up to 2 x 2)."""
    if g.shape[0] == 1:
        return g[0, 0]
    if g.shape[0] == 2:
        half = 0.5 * (g[0, 0] - g[1, 1])
        return 0.5 * (g[0, 0] + g[1, 1]) + np.sqrt(half * half + g[0, 1] * g[0, 1])
    return np.linalg.eigvalsh(g)[-1]


@numba.njit(cache=True, parallel=True, fastmath=False)
def _population_worst(b, n1, n2, sigma, dt):  # pragma: no cover - compiled
    """``max_x max_t g_x(t)`` for each candidate's ``B(t)``, ``b[p]`` of shape (N, rows, nu).

    ``n1``, ``n2``: the targets' ``N_x1``, ``N_x2``, (K, N, n_joints, nu); ``sigma``: the error
    size of each basis-torque row, (rows,); ``dt``: the grid step, s.
    """
    size, n_t, rows, nu = b.shape
    n_targets, nj = n1.shape[0], n1.shape[2]
    out = np.empty(size)
    for p in numba.prange(size):
        mm = np.empty((nu, nu))
        low = np.zeros((nu, nu))
        bp = np.empty((nu, rows))
        prev = np.zeros((nu, rows))
        acc = np.zeros((nu, rows))
        c = np.empty((nu, nu))
        d = np.empty((nu, nu))
        y = np.empty((nj, nu))
        g2 = np.empty((nj, nj))
        worst = 0.0
        singular = False
        for ti in range(n_t):
            bt = b[p, ti]
            # B^+ = (B^T B)^-1 B^T by Cholesky; a pivot lost to rounding counts as singular.
            for u in range(nu):
                for v in range(u + 1):
                    s = 0.0
                    for r in range(rows):
                        s += bt[r, u] * bt[r, v]
                    mm[u, v] = s
            scale = 0.0
            for u in range(nu):
                scale = max(scale, mm[u, u])
            for u in range(nu):
                for v in range(u + 1):
                    s = mm[u, v]
                    for w in range(v):
                        s -= low[u, w] * low[v, w]
                    if u == v:
                        if not s > 1e-15 * scale:
                            singular = True
                            break
                        low[u, u] = np.sqrt(s)
                    else:
                        low[u, v] = s / low[v, v]
                if singular:
                    break
            if singular:
                break
            for r in range(rows):
                for u in range(nu):  # forward: L z = B^T[:, r]
                    s = bt[r, u]
                    for w in range(u):
                        s -= low[u, w] * bp[w, r]
                    bp[u, r] = s / low[u, u]
                for u in range(nu - 1, -1, -1):  # backward: L^T x = z
                    s = bp[u, r]
                    for w in range(u + 1, nu):
                        s -= low[w, u] * bp[w, r]
                    bp[u, r] = s / low[u, u]
                for u in range(nu):
                    bp[u, r] *= sigma[r]
            # J(t) by the trapezoidal rule.
            if ti > 0:
                for u in range(nu):
                    for r in range(rows):
                        acc[u, r] += 0.5 * dt * (prev[u, r] + bp[u, r])
            for u in range(nu):
                for r in range(rows):
                    prev[u, r] = bp[u, r]
            # Gram matrices: ||N G||_2^2 = lambda_max(N G G^T N^T).
            for u in range(nu):
                for v in range(u + 1):
                    s1 = 0.0
                    s2 = 0.0
                    for r in range(rows):
                        s1 += bp[u, r] * bp[v, r]
                        s2 += acc[u, r] * acc[v, r]
                    c[u, v] = s1
                    c[v, u] = s1
                    d[u, v] = s2
                    d[v, u] = s2
            for k in range(n_targets):
                g = 0.0
                for which in range(2):
                    nk = n1[k, ti] if which == 0 else n2[k, ti]
                    gram = c if which == 0 else d
                    for a in range(nj):
                        for u in range(nu):
                            s1 = 0.0
                            for v in range(nu):
                                s1 += gram[u, v] * nk[a, v]
                            y[a, u] = s1
                    for a in range(nj):
                        for e in range(a, nj):
                            s1 = 0.0
                            for u in range(nu):
                                s1 += nk[a, u] * y[e, u]
                            g2[a, e] = s1
                            g2[e, a] = s1
                    g += np.sqrt(max(_largest_eigenvalue(g2), 0.0))
                if g > worst:
                    worst = g
        if singular or not worst < _SINGULAR_GAIN:
            worst = _SINGULAR_GAIN
        out[p] = worst
    return out


# ---------------------------------------------------------------------------------------------
# The envelope


def _path_extent(primitive: Primitive) -> tuple[float, float, float]:
    """``min eta``, ``max eta`` (rad) and ``max |eta_dot|`` (rad/s) on ``[0, T]``."""
    t = np.linspace(0.0, primitive.duration, 4001)
    eta, eta_dot, _ = primitive.derivatives(t)
    return float(eta.min()), float(eta.max()), float(np.max(np.abs(eta_dot)))


def _start_interval(scale, lo_start, hi_start, joint_min, joint_max, eta_min, eta_max):
    """Starts ``q0`` with ``q0 + scale eta`` inside the joint range, within the start bounds."""
    reach_low = np.minimum(scale * eta_min, scale * eta_max)
    reach_high = np.maximum(scale * eta_min, scale * eta_max)
    return np.maximum(lo_start, joint_min - reach_low), np.minimum(hi_start, joint_max - reach_high)


def _outside_joint_range(motion: Motion, joint_min, joint_max) -> str:
    """A one-line reason why ``motion`` leaves the joint range, or an empty string."""
    t = np.linspace(0.0, motion.primitive.duration, 2001)
    q = motion.at_primitive_time(t).q
    for j in range(motion.n_joints):
        low, high = float(q[:, j].min()), float(q[:, j].max())
        if low < joint_min[j] - 1e-9 or high > joint_max[j] + 1e-9:
            return (
                f"joint {j + 1} spans [{math.degrees(low):.4g}, {math.degrees(high):.4g}] deg, "
                f"outside the joint range [{math.degrees(joint_min[j]):.4g}, "
                f"{math.degrees(joint_max[j]):.4g}] deg"
            )
    return ""


def _pair_bounds(owner: str, low_name: str, high_name: str, low, high, strict: bool) -> None:
    bad = np.asarray(low) >= np.asarray(high) if strict else np.asarray(low) > np.asarray(high)
    if np.any(bad):
        relation = "below" if strict else "at most"
        high_values, low_values = np.round(high, 12).tolist(), np.round(low, 12).tolist()
        raise BmcError(
            f"{owner}.{low_name}: expected values {relation} {owner}.{high_name} "
            f"{high_values}, got {low_values}"
        )


def _integer(owner: str, name: str, value, low: int, high: int | None = None) -> int:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float | np.integer)
        or value != int(value)
        or value < low
        or (high is not None and value > high)
    ):
        span = f">= {low}" if high is None else f"in [{low}, {high}]"
        shown = f"{value:g}" if isinstance(value, float) else repr(value)
        raise BmcError(f"{owner}.{name}: expected an integer {span}, got {shown}")
    return int(value)


@dataclass(frozen=True, eq=False)
class TargetRange:
    """Random targets: scales and starts drawn uniformly, time scales taken in turn.

    Parameters
    ----------
    scale_min, scale_max : array_like, shape (n_joints,)
        Scale range per joint.
    start_min, start_max : array_like, shape (n_joints,)
        Start range per joint, rad; each start is drawn within it and the interval that keeps the
        target's path inside the envelope's joint range.
    time_scales : tuple of TimeScale
        Sample ``k`` takes ``time_scales[k % len]``.
    samples : int
        How many targets, >= 1.
    seed : int
        Seed of ``numpy.random.default_rng``, >= 0.
    """

    scale_min: np.ndarray
    scale_max: np.ndarray
    start_min: np.ndarray
    start_max: np.ndarray
    time_scales: tuple[TimeScale, ...]
    samples: int
    seed: int = 0

    def __post_init__(self) -> None:
        owner = "target_range"
        n = None
        for name in ("scale_min", "scale_max", "start_min", "start_max"):
            value = finite_array(f"{owner}.{name}", getattr(self, name), (n,))
            n = value.size
            object.__setattr__(self, name, value)
        _pair_bounds(owner, "scale_min", "scale_max", self.scale_min, self.scale_max, False)
        _pair_bounds(
            owner, "start_deg_min", "start_deg_max",
            np.rad2deg(self.start_min), np.rad2deg(self.start_max), False,
        )  # fmt: skip
        ts = tuple(self.time_scales)
        if not ts or not all(isinstance(x, TimeScale) for x in ts):
            raise BmcError(f"{owner}.time_scales: expected one or more time scales, got {ts!r}")
        object.__setattr__(self, "time_scales", ts)
        object.__setattr__(self, "samples", _integer(owner, "samples", self.samples, 1, 10000))
        object.__setattr__(self, "seed", _integer(owner, "seed", self.seed, 0))

    def motions(self, primitive: Primitive, joint_min, joint_max) -> list[Motion]:
        """Draw the targets.

        Parameters
        ----------
        primitive : Primitive
            The primitive they share.
        joint_min, joint_max : array_like, shape (n_joints,)
            Joint range, rad, that every target stays inside.

        Returns
        -------
        list of Motion
            Named ``"range1"``, ``"range2"``, ….
        """
        rng = np.random.default_rng(self.seed)
        eta_min, eta_max, _ = _path_extent(primitive)
        out: list[Motion] = []
        for k in range(self.samples):
            scales = rng.uniform(self.scale_min, self.scale_max)
            lo, hi = _start_interval(
                scales, self.start_min, self.start_max, joint_min, joint_max, eta_min, eta_max
            )
            if np.any(lo > hi):
                j = int(np.argmax(lo > hi))
                raise BmcError(
                    f"target_range: a scale of {scales[j]:.4g} on joint {j + 1} leaves no start "
                    f"in [start_deg_min, start_deg_max] inside the joint range; narrow "
                    "target_range.scale_min/max or widen the ranges"
                )
            start = rng.uniform(lo, hi)
            ts = self.time_scales[k % len(self.time_scales)]
            out.append(Motion(primitive, scales, start, ts, f"range{k + 1}"))
        return out


@dataclass(frozen=True, eq=False)
class Envelope:
    """What ``bmc design`` may choose from and what it designs for (the module docstring's TOML).

    Every per-joint array has one value per joint of ``structure`` (``n``).

    Parameters
    ----------
    primitive : Primitive
        The shared primitive.
    start_min, start_max : array_like, shape (n,)
        Start posture range of a basis motion per joint, rad.
    scale_min, scale_max : array_like, shape (n,)
        Scale range per joint (sign allowed), ``scale_min < scale_max``.
    scale_abs_min : array_like, shape (n,)
        Smallest ``|scale|`` per joint, >= 0: a joint that barely moves sees static (Stribeck)
        friction rather than the Coulomb step ``rho sgn(eta_dot)``, whose column (``sgn(m)`` in
        eq. 20) a tiny scale would otherwise exploit.
    joint_min, joint_max : array_like, shape (n,)
        Joint range, rad, that every basis motion and target stays inside.
    speed_limit : array_like, shape (n,)
        Peak real-time speed of a basis motion per joint, rad/s, > 0.
    rate_min, rate_max : float
        Range of the basis motions' linear time-scale rate ``gamma`` (``r(t) = gamma t``, eq. 23),
        ``0 < rate_min < rate_max``.
    n_motions : int
        Basis motions to design, at least ``ceil(n_unknowns / n)`` (4 for eq. 22's 8 unknowns,
        6 for the shipped MJCF's 11 with rotor inertias) and at most 12 (or twice the fewest).
    targets : tuple of Motion
        The targets to design for (listed and drawn), each inside the joint range and in the
        structure's class.
    basis_error : array_like, shape (n,), optional
        Basis-torque error size per joint, N·m (``S``); 1 each by default.
    seed : int, optional
        Seed of the optimiser, >= 0.
    max_iterations : int, optional
        Differential-evolution generations, >= 1.
    population : int, optional
        Population per design variable, >= 5.
    samples : int, optional
        Primitive-time grid of the objective, >= 11.
    learning : dict, optional
        The ``controller``, ``law`` and ``learning`` tables for the spec, as parsed from TOML;
        a missing one is taken from the shipped default spec.
    structure : Structure, optional
        The dynamics structure designed for; :class:`~bmc.structure.PaperTwoLink` by default.
        :class:`~bmc.structure.TimeScaleOnly` is refused (its path is fixed).
    reference : tuple of Motion, optional
        A basis to compare the design with (linear time scales, at least ``ceil(n_unknowns /
        n)`` motions). Empty by default: Table I under the paper structure, none otherwise
        (:meth:`comparison`).
    polish_evaluations : int, optional
        Objective evaluations of the Nelder–Mead refinement, >= 0 (0: none).
    """

    primitive: Primitive
    start_min: np.ndarray
    start_max: np.ndarray
    scale_min: np.ndarray
    scale_max: np.ndarray
    scale_abs_min: np.ndarray
    joint_min: np.ndarray
    joint_max: np.ndarray
    speed_limit: np.ndarray
    rate_min: float
    rate_max: float
    n_motions: int
    targets: tuple[Motion, ...]
    basis_error: np.ndarray | None = None
    seed: int = 0
    max_iterations: int = 100
    population: int = 10
    samples: int = DEFAULT_SAMPLES
    learning: dict = field(default_factory=dict)
    structure: Structure = field(default_factory=PaperTwoLink)
    reference: tuple[Motion, ...] = ()
    polish_evaluations: int = _POLISH_EVALUATIONS

    def __post_init__(self) -> None:
        if not isinstance(self.primitive, Primitive):
            raise BmcError(f"primitive: expected a Primitive, got {type(self.primitive).__name__}")
        structure = self.structure
        if not isinstance(structure, Structure) or isinstance(structure, TimeScaleOnly):
            raise BmcError(
                "structure: expected the paper_two_link or a model structure (a time_scale_only "
                f"structure fixes the path, which leaves nothing to design), got {structure!r}"
            )
        n = structure.n_joints
        deg = {"start_min": "start_deg_min", "start_max": "start_deg_max"}
        deg |= {"joint_min": "joint_min_deg", "joint_max": "joint_max_deg"}
        for name in (*deg, "scale_min", "scale_max", "scale_abs_min", "speed_limit"):
            key = {"speed_limit": "speed_limit_rad_s"}.get(name, deg.get(name, name))
            value = finite_array(f"bounds.{key}", getattr(self, name), (n,))
            object.__setattr__(self, name, value)
        if np.any(self.speed_limit <= 0):
            raise BmcError(
                f"bounds.speed_limit_rad_s: expected values > 0 rad/s, got "
                f"{self.speed_limit.tolist()}"
            )
        d = np.rad2deg
        _pair_bounds("bounds", "joint_min_deg", "joint_max_deg",
                     d(self.joint_min), d(self.joint_max), True)  # fmt: skip
        _pair_bounds("bounds", "start_deg_min", "start_deg_max",
                     d(self.start_min), d(self.start_max), False)  # fmt: skip
        _pair_bounds("bounds", "scale_min", "scale_max", self.scale_min, self.scale_max, True)
        if np.any(self.scale_abs_min < 0) or np.any(self._scale_pieces()[4] <= 0):
            raise BmcError(
                "bounds.scale_abs_min: expected values >= 0 that leave scales in [scale_min, "
                f"scale_max], got {self.scale_abs_min.tolist()}"
            )
        for name in ("rate_min", "rate_max"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise BmcError(f"bounds.{name}: expected a number > 0, got {value!r}")
            object.__setattr__(self, name, float(value))
        _pair_bounds("bounds", "rate_min", "rate_max", self.rate_min, self.rate_max, True)
        least = self.least_motions
        object.__setattr__(
            self,
            "n_motions",
            _integer("design", "n_motions", self.n_motions, least, max(_MAX_MOTIONS, 2 * least)),
        )
        object.__setattr__(self, "seed", _integer("design", "seed", self.seed, 0))
        object.__setattr__(
            self,
            "max_iterations",
            _integer("design", "max_iterations", self.max_iterations, 1, 10000),
        )
        object.__setattr__(self, "population", _integer("design", "population", self.population, 5))
        object.__setattr__(self, "samples", _integer("design", "samples", self.samples, 11, 10001))
        object.__setattr__(
            self,
            "polish_evaluations",
            _integer("design", "polish_evaluations", self.polish_evaluations, 0, 10**6),
        )
        err = np.ones(n) if self.basis_error is None else self.basis_error
        err = finite_array("design.basis_error_Nm", err, (n,))
        if np.any(err <= 0):
            raise BmcError(f"design.basis_error_Nm: expected values > 0 N·m, got {err.tolist()}")
        object.__setattr__(self, "basis_error", err)
        targets = tuple(self.targets)
        if not targets:
            raise BmcError("target: expected one or more [[target]] tables or a [target_range]")
        for i, x in enumerate(targets):
            label = f"target[{i}] {x.name!r}"
            self._check_motion(x, label)
            why = _outside_joint_range(x, self.joint_min, self.joint_max)
            if why:
                raise BmcError(f"{label}: {why}")
        object.__setattr__(self, "targets", targets)
        reference = tuple(self.reference)
        for i, x in enumerate(reference):
            label = f"reference[{i}] {x.name!r}"
            self._check_motion(x, label)
            if not isinstance(x.time_scale, Linear):
                raise BmcError(f"{label}: expected a linear time scale (eq. 23)")
        if reference and len(reference) < least:
            raise BmcError(
                f"reference: {len(reference)} motions for {structure.n_unknowns} unknowns; "
                f"expected at least {least}"
            )
        object.__setattr__(self, "reference", reference)
        unknown = sorted(set(self.learning) - set(_LEARNING_TABLES))
        if unknown:
            raise BmcError(f"learning: unknown table {unknown[0]!r}; expected {_LEARNING_TABLES}")
        self._check_feasible()

    def _check_motion(self, motion, label: str) -> None:
        if not isinstance(motion, Motion) or motion.n_joints != self.n_joints:
            raise BmcError(f"{label}: expected a Motion with {self.n_joints} joints")
        if motion.primitive != self.primitive:
            raise BmcError(f"{label}: its primitive differs from the envelope's")
        self.structure.check_motion(motion, label)

    def _check_feasible(self) -> None:
        """Some basis motion satisfies the bounds: the scale closest to 0 must fit."""
        eta_min, eta_max, speed = self._extent
        lo1, hi1, lo2, _, _ = self._scale_pieces()
        s = np.where((hi1 >= lo1) & ((lo2 > self.scale_max) | (-hi1 < lo2)), hi1, lo2)
        lo, hi = _start_interval(
            s, self.start_min, self.start_max, self.joint_min, self.joint_max, eta_min, eta_max
        )
        if np.any(lo > hi):
            j = int(np.argmax(lo > hi))
            raise BmcError(
                f"bounds: no start in [start_deg_min, start_deg_max] keeps joint {j + 1} inside "
                f"[joint_min_deg, joint_max_deg] even at scale {s[j]:.4g}"
            )
        need = float(np.max(np.abs(s) * speed / self.speed_limit))
        if need > self.rate_max:
            raise BmcError(
                f"bounds.rate_max: {self.rate_max:g} is too fast for speed_limit_rad_s even at the "
                f"smallest scales {s.tolist()} (needs rate >= {need:.4g})"
            )

    @property
    def n_joints(self) -> int:
        """Joints of the structure (``n``).

        Returns
        -------
        int
        """
        return self.structure.n_joints

    @property
    def least_motions(self) -> int:
        """The fewest basis motions: ``ceil(n_unknowns / n_joints)`` (eq. 24's rows per motion).

        Returns
        -------
        int
        """
        return math.ceil(self.structure.n_unknowns / self.structure.n_joints)

    def comparison(self) -> tuple[str, tuple[Motion, ...]] | None:
        """The basis the design is compared with, and its label.

        Returns
        -------
        tuple of (str, tuple of Motion), or None
            The envelope's ``reference`` (``"reference basis"``) if any; else Table I on the
            envelope's primitive (``"paper's Table I basis"``) under the paper structure; else
            ``None``.
        """
        if self.reference:
            return "reference basis", self.reference
        if isinstance(self.structure, PaperTwoLink):
            return "paper's Table I basis", tuple(paper_basis(self.primitive))
        return None

    @functools.cached_property
    def _extent(self) -> tuple[float, float, float]:
        return _path_extent(self.primitive)

    @functools.cached_property
    def free_starts(self) -> np.ndarray:
        """Joints whose start is a design variable: those that enter ``N_x1``.

        Returns
        -------
        numpy.ndarray of bool, shape (n,)
            :func:`start_dependence` of the structure; ``[False, True]`` for eq. (20).
        """
        return start_dependence(self.structure, self.primitive)

    def _scale_pieces(self):
        """The allowed scales ``[lo1, hi1] ∪ [lo2, hi2]`` per joint and their total length."""
        lo1, hi1 = self.scale_min, np.minimum(self.scale_max, -self.scale_abs_min)
        lo2, hi2 = np.maximum(self.scale_min, self.scale_abs_min), self.scale_max
        return lo1, hi1, lo2, hi2, np.maximum(hi1 - lo1, 0.0) + np.maximum(hi2 - lo2, 0.0)

    def scales_of(self, w: np.ndarray) -> np.ndarray:
        """Scales of fractions ``w`` in ``[0, 1]`` spread over the allowed scales.

        The allowed scales per joint are ``[scale_min, scale_max]`` without
        ``(-scale_abs_min, scale_abs_min)``: one interval or two.

        Parameters
        ----------
        w : numpy.ndarray, shape (..., n)
            Fractions per joint.

        Returns
        -------
        numpy.ndarray, shape (..., n)
        """
        lo1, hi1, lo2, _, total = self._scale_pieces()
        first = np.maximum(hi1 - lo1, 0.0)
        z = np.clip(w, 0.0, 1.0) * total
        return np.where(z < first, lo1 + z, lo2 + (z - first))

    @property
    def variables_per_motion(self) -> int:
        """Design variables of one basis motion: ``n`` scales, the free starts, the rate.

        Returns
        -------
        int
            ``n + count(free_starts) + 1``: 4 under eq. (20).
        """
        return self.n_joints + int(np.count_nonzero(self.free_starts)) + 1

    @property
    def n_variables(self) -> int:
        """Design variables: fractions of each motion's scales, free starts and rate.

        Returns
        -------
        int
            ``n_motions * variables_per_motion``.
        """
        return self.n_motions * self.variables_per_motion

    def decode(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Basis motions of design vectors, with the bounds kept by construction.

        Parameters
        ----------
        x : numpy.ndarray, shape (n_variables,) or (P, n_variables)
            Per motion ``[w_1 … w_n, u_j for each free start j, v]``, fractions in ``[0, 1]``:
            of the allowed scales (:meth:`scales_of`), of the start intervals of the joints in
            :attr:`free_starts` (the others take the middle) and (log-uniformly) of the rate
            interval.

        Returns
        -------
        params : numpy.ndarray, shape (P, n_motions, 2 n + 1)
            Per motion ``[s_1 … s_n, q0_1 … q0_n, gamma]`` (starts in rad, rate dimensionless).
        violation : numpy.ndarray, shape (P,)
            Sum of the lengths by which intervals are empty (rad, and rate); 0 when feasible.
        """
        n, free = self.n_joints, self.free_starts
        x = np.atleast_2d(np.asarray(x, dtype=float))
        x = x.reshape(-1, self.n_motions, self.variables_per_motion)
        eta_min, eta_max, speed = self._extent
        scales = self.scales_of(x[..., :n])
        lo, hi = _start_interval(
            scales, self.start_min, self.start_max, self.joint_min, self.joint_max, eta_min, eta_max
        )
        violation = np.sum(np.maximum(lo - hi, 0.0), axis=(1, 2))
        frac = np.full((*x.shape[:2], n), 0.5)
        frac[..., free] = np.clip(x[..., n:-1], 0.0, 1.0)
        start = np.where(lo <= hi, lo + frac * (hi - lo), 0.5 * (lo + hi))
        rate_lo = np.maximum(self.rate_min, np.max(np.abs(scales) * speed / self.speed_limit, -1))
        violation += np.sum(np.maximum(rate_lo - self.rate_max, 0.0), axis=1)
        rate_lo = np.minimum(rate_lo, self.rate_max)
        rate = rate_lo * (self.rate_max / rate_lo) ** np.clip(x[..., -1], 0.0, 1.0)
        return np.concatenate((scales, start, rate[..., None]), axis=-1), violation

    def violations(self, motion: Motion) -> str:
        """A one-line reason why ``motion`` breaks a bound of a basis motion, or ``""``.

        Parameters
        ----------
        motion : Motion
            A candidate basis motion.

        Returns
        -------
        str
        """
        slack = 1e-9
        if not isinstance(motion.time_scale, Linear):
            return "its time scale is not linear"
        if motion.n_joints != self.n_joints:
            return f"it has {motion.n_joints} joints, the structure {self.n_joints}"
        rate = motion.time_scale.rate
        if not self.rate_min - slack <= rate <= self.rate_max + slack:
            return f"rate {rate:g} outside [{self.rate_min:g}, {self.rate_max:g}]"
        for j in range(self.n_joints):
            s, q0 = motion.scales[j], motion.start[j]
            if not self.scale_min[j] - slack <= s <= self.scale_max[j] + slack:
                return f"joint {j + 1}: scale {s:g} outside the scale range"
            if abs(s) < self.scale_abs_min[j] - slack:
                return f"joint {j + 1}: scale {s:g} below scale_abs_min"
            if not self.start_min[j] - slack <= q0 <= self.start_max[j] + slack:
                return f"joint {j + 1}: start {math.degrees(q0):g} deg outside the start range"
        why = _outside_joint_range(motion, self.joint_min, self.joint_max)
        if why:
            return why
        peak = np.max(np.abs(motion.at_primitive_time(_grid(self.primitive, 4001)).qd), axis=0)
        over = peak > self.speed_limit * (1 + slack)
        if np.any(over):
            j = int(np.argmax(over))
            return f"joint {j + 1}: peak speed {peak[j]:.4g} rad/s above the speed limit"
        return ""


def _grid(primitive: Primitive, samples: int) -> np.ndarray:
    return np.linspace(0.0, primitive.duration, samples)


def _numbers(table: _Table, key: str, what: str, n: int, required=True, default=None):
    value = table.get(key, "numbers", what, default=default, required=required)
    if value is not None and len(value) != n:
        raise FileFormatError(f"{table.where}.{key}: expected {n} values ({what}), got {value!r}")
    return value


def _envelope_structure(table: _Table | None, path: Path) -> Structure:
    """The ``[structure]`` table, parsed as a basis manifest's (:func:`bmc.io.load_basis`)."""
    if table is not None and table.data.get("kind") == "time_scale_only":
        raise FileFormatError(
            f'{path} structure.kind: expected "paper_two_link" or "model", got '
            "'time_scale_only' (its path is fixed, which leaves nothing to design)"
        )
    return _structure(table, [], path)


def _motions(tables, primitive: Primitive, default: str) -> list[Motion]:
    out = []
    for i, t in enumerate(tables or []):
        name = t.get("name", "string", default=f"{default}{i + 1}", required=False)
        out.append(_motion(t, primitive, f"{t.where}", name))
        t.done()
    return out


def load_envelope(path: str | os.PathLike) -> Envelope:
    """Read an envelope TOML strictly (the format is in the module docstring).

    Parameters
    ----------
    path : path-like
        The envelope. A model file of ``[structure]`` is relative to its folder.

    Returns
    -------
    Envelope
        Its ``controller``, ``law`` and ``learning`` tables are checked by loading a spec with
        them and the structure (:func:`bmc.ilc.load_spec`, model files relative to the
        envelope's folder).

    Raises
    ------
    FileFormatError
        On a missing or unknown key or a bad value: one line naming the file and the field.
    """
    path = Path(path)
    doc = _Table(_load_toml(path), str(path))
    try:
        primitive = _primitive(doc.get("primitive", "table", "[primitive] as in a manifest"))
        structure_table = doc.get("structure", "table", required=False)
        bounds = doc.get("bounds", "table", "[bounds] of the basis motions")
        design = doc.get("design", "table", "[design] with n_motions")
        target_tables = doc.get("target", "tables", required=False)
        reference_tables = doc.get("reference", "tables", required=False)
        range_table = doc.get("target_range", "table", required=False)
        learning = {}
        for name in _LEARNING_TABLES:
            table = doc.get(name, "table", required=False)
            if table is not None:
                learning[name] = dict(table.data)
        # A law's model file is the envelope's, relative to it: hold it absolute, so that the
        # spec names it from wherever it is written.
        law = learning.get("law", {})
        if isinstance(law.get("guess_model"), str):
            law["guess_model"] = str((path.parent / law["guess_model"]).resolve())
        doc.done()
        structure = _envelope_structure(structure_table, path)
        n = structure.n_joints
        rad = np.deg2rad
        per_joint = "one per joint"
        degrees = "degrees, one per joint"
        b = {
            "start_min": rad(_numbers(bounds, "start_deg_min", degrees, n)),
            "start_max": rad(_numbers(bounds, "start_deg_max", degrees, n)),
            "scale_min": _numbers(bounds, "scale_min", per_joint, n),
            "scale_max": _numbers(bounds, "scale_max", per_joint, n),
            "scale_abs_min": _numbers(
                bounds, "scale_abs_min", per_joint, n, required=False,
                default=[DEFAULT_SCALE_ABS_MIN] * n,
            ),
            "joint_min": rad(_numbers(bounds, "joint_min_deg", degrees, n)),
            "joint_max": rad(_numbers(bounds, "joint_max_deg", degrees, n)),
            "speed_limit": _numbers(bounds, "speed_limit_rad_s", "rad/s, one per joint", n),
            "rate_min": bounds.get("rate_min", "number", "linear time-scale rate"),
            "rate_max": bounds.get("rate_max", "number", "linear time-scale rate"),
        }  # fmt: skip
        bounds.done()
        opts = {
            "n_motions": design.get("n_motions", "number", "basis motions"),
            "seed": design.get("seed", "number", default=0, required=False),
            "max_iterations": design.get("max_iterations", "number", default=100, required=False),
            "population": design.get("population", "number", default=10, required=False),
            "polish_evaluations": design.get(
                "polish_evaluations", "number", default=_POLISH_EVALUATIONS, required=False
            ),
            "samples": design.get("samples", "number", default=DEFAULT_SAMPLES, required=False),
            "basis_error": _numbers(
                design, "basis_error_Nm", "N·m, one per joint", n, required=False,
                default=[1.0] * n,
            ),
        }  # fmt: skip
        design.done()
        targets = _motions(target_tables, primitive, "target")
        reference = _motions(reference_tables, primitive, "reference")
        if range_table is not None:
            # The draws need a sound joint range; the Envelope checks the rest below.
            _pair_bounds("bounds", "joint_min_deg", "joint_max_deg",
                         np.rad2deg(b["joint_min"]), np.rad2deg(b["joint_max"]), True)  # fmt: skip
            r = range_table
            spec = TargetRange(
                _numbers(r, "scale_min", per_joint, n),
                _numbers(r, "scale_max", per_joint, n),
                rad(_numbers(r, "start_deg_min", degrees, n)),
                rad(_numbers(r, "start_deg_max", degrees, n)),
                tuple(_time_scale(x) for x in r.get("time_scales", "tables", "time scales")),
                r.get("samples", "number", "how many targets"),
                r.get("seed", "number", default=0, required=False),
            )
            r.done()
            targets += spec.motions(primitive, b["joint_min"], b["joint_max"])
        envelope = Envelope(
            primitive, **b, **opts, targets=tuple(targets), learning=learning,
            structure=structure, reference=tuple(reference),
        )  # fmt: skip
    except FileFormatError:
        raise
    except BmcError as exc:
        raise FileFormatError(f"{path}: {exc}") from None
    try:
        _validate_learning(envelope, path)
    except BmcError as exc:
        raise FileFormatError(f"{path}: [controller]/[law]/[learning]: {exc}") from None
    return envelope


# ---------------------------------------------------------------------------------------------
# The spec (TOML) that `bmc learn` runs

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.match(key) else json.dumps(key, ensure_ascii=False)


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        inner = ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items())
        return "{ " + inner + " }" if inner else "{}"
    raise BmcError(f"learning settings: cannot write a value of type {type(value).__name__}")


def _learning_tables(envelope: Envelope) -> dict:
    """The envelope's ``controller``, ``law``, ``learning`` tables, the shipped spec's if absent."""
    from bmc.ilc import default_spec_path

    default = _load_toml(default_spec_path())
    return {name: envelope.learning.get(name, default.get(name)) for name in _LEARNING_TABLES}


def _control_rate(envelope: Envelope) -> float:
    """The spec's control rate, Hz (``[controller] rate_Hz``, 1000 by default)."""
    rate = _learning_tables(envelope)["controller"].get("rate_Hz", 1000.0)
    return float(rate)


def _floats(values) -> str:
    return "[" + ", ".join(repr(float(f"{float(v):.12g}")) for v in values) + "]"


def spec_text(
    envelope: Envelope,
    motions: Sequence[Motion],
    header: Sequence[str] = (),
    path: str | os.PathLike = "spec.toml",
) -> str:
    """A learning spec in the shipped spec's format, with the envelope's learning settings.

    Parameters
    ----------
    envelope : Envelope
        Gives the primitive, the ``controller``, ``law`` and ``learning`` tables (the shipped
        default spec's where the envelope has none; a ``guess_model``, relative to the envelope,
        is named from ``path`` like the structure's model) and the structure, written as the
        spec's ``[structure]`` table (none for the paper's), which ``bmc learn`` writes into the
        basis manifest.
    motions : sequence of Motion
        The basis motions, linear time scales.
    header : sequence of str, optional
        Comment lines for the top of the file (without ``#``).
    path : path-like, optional
        Where the spec is to be written: the structure's model file is named relative to its
        folder when it lies inside it, absolute otherwise (as :func:`bmc.io.save_basis` names it
        in a manifest). ``spec.toml`` in the current folder by default.

    Returns
    -------
    str
        TOML that :func:`bmc.ilc.load_spec` reads.
    """
    prim = envelope.primitive
    if not isinstance(prim, Quintic):
        raise BmcError(f"primitive: only the quintic has a file form, got {prim!r}")
    lines = [f"# {h}" if h else "#" for h in header]
    lines += [
        "[primitive]",
        'kind = "quintic"',
        f"amplitude_deg = {float(f'{math.degrees(prim.amplitude):.12g}')!r}",
        f"duration_s = {prim.duration!r}",
        "",
    ]
    for name, table in _learning_tables(envelope).items():
        if table is None:
            continue
        lines.append(f"[{name}]")
        lines += [
            f"{_toml_key(k)} = "
            + (file_reference(v, path) if k == "guess_model" else _toml_value(v))
            for k, v in table.items()
        ]
        lines.append("")
    lines += _structure_toml(envelope.structure, Path(path))
    for m in motions:
        if not isinstance(m.time_scale, Linear):
            raise BmcError(f"motion {m.name!r}: expected a linear time scale (eq. 23)")
        lines += [
            "[[motion]]",
            f'name = "{m.name}"',
            f"scales = {_floats(m.scales)}",
            f"start_deg = {_floats(np.rad2deg(m.start))}",
            f'time_scale = {{ kind = "linear", rate = {float(f"{m.time_scale.rate:.12g}")!r} }}',
            "",
        ]
    return "\n".join(lines)


def _load_spec_text(text: str, folder: Path):
    """Load spec text as a spec in ``folder`` would load (its model files relative to it)."""
    from bmc.ilc import load_spec

    with tempfile.TemporaryDirectory(prefix="bmc-design-") as scratch:
        path = Path(scratch) / "spec.toml"
        path.write_text(text, encoding="utf-8")
        try:
            return load_spec(path, folder)
        except BmcError as exc:
            raise BmcError(str(exc).replace(f"{path}: ", "").replace(str(path), "spec")) from None


def _validate_learning(envelope: Envelope, path: Path) -> None:
    """Load a spec with the envelope's learning settings and structure, as if written at ``path``.

    Its one motion is the first target on a linear time scale: the tables are checked against
    the structure's joint count (an arm other than two joints needs its own ``[controller]`` and
    ``[law]``; the shipped spec's are the paper's arm's).
    """
    x = envelope.targets[0]
    probe = Motion(envelope.primitive, x.scales, x.start, Linear(1.0), "probe")
    _load_spec_text(spec_text(envelope, [probe], path=path), path.parent)


# ---------------------------------------------------------------------------------------------
# The design


def paper_basis(primitive: Primitive) -> list[Motion]:
    """The paper's Table I basis motions (scales, starts, rates) on ``primitive``.

    Parameters
    ----------
    primitive : Primitive
        The primitive to run them on (the paper's is ``phi = 80 deg``, ``T = 2 s``).

    Returns
    -------
    list of Motion
    """
    from bmc.experiments.paper import table_i

    return [Motion(primitive, m.scales, m.start, m.time_scale, m.name) for m in table_i()]


@dataclass(frozen=True, eq=False)
class Design:
    """A designed basis and how it compares with a reference basis.

    Parameters
    ----------
    envelope : Envelope
        What it was designed within and for.
    motions : tuple of Motion
        The designed basis motions, named ``"a"``, ``"b"``, …, linear time scales.
    amplification : Amplification
        Of the design for the envelope's targets.
    reference : Amplification or None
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
    amplification: Amplification
    reference: Amplification | None
    evaluations: int
    seconds: float


def _round_inward(envelope: Envelope, params: np.ndarray) -> list[Motion]:
    """Motions of decoded parameters, rounded for the file and kept inside every bound."""
    eta_min, eta_max, speed = envelope._extent
    n = envelope.n_joints
    step_s, step_q = _ROUND["scale"], _ROUND["start_deg"]
    # A basis motion lasts a whole number of control periods (its record covers [0, r(T)] on the
    # control grid): rates are multiples of 1 / (rate_Hz T).
    step_r = 1.0 / (_control_rate(envelope) * envelope.primitive.duration)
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
            envelope.rate_min, float(np.max(np.abs(scales) * speed / envelope.speed_limit))
        )
        high = math.floor(envelope.rate_max / step_r + 1e-6)
        steps = min(max(round(rate / step_r), math.ceil(rate_lo / step_r - 1e-6)), high)
        rate = steps * step_r
        out.append(
            Motion.from_degrees(
                envelope.primitive,
                [float(f"{v:.12g}") for v in scales],
                [float(f"{v:.12g}") for v in start_deg],
                Linear(float(f"{rate:.12g}")),
                chr(ord("a") + i),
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


def design_basis(envelope: Envelope) -> Design:
    """Choose basis motions that minimise the worst-case noise amplification for the targets.

    Deterministic for the envelope's seed (see the module docstring for the objective and the
    optimiser).

    Parameters
    ----------
    envelope : Envelope
        Bounds, targets, structure and optimiser settings.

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
        amplification(motions, envelope.targets, **kwargs),
        None if comparison is None else amplification(comparison[1], envelope.targets, **kwargs),
        evaluations,
        seconds,
    )


# ---------------------------------------------------------------------------------------------
# The command


def _summary(label: str, amp: Amplification) -> str:
    name, at = amp.worst_at
    return (
        f"{label}: worst-case noise amplification {amp.worst:.4g} (target {name!r} at "
        f"t = {at:.3g} s); max cond B(t) {amp.max_condition:.4g}"
    )


def _structure_line(structure: Structure) -> list[str]:
    """A header line naming a structure other than the paper's (none for the paper's)."""
    if isinstance(structure, PaperTwoLink):
        return []
    what = f"kind {structure.kind!r}"
    if isinstance(structure, ModelStructure):
        name = Path(structure.source).name if structure.source else "a model built in code"
        switches = ", ".join(
            f"{k} {'on' if getattr(structure, k) else 'off'}"
            for k in ("rotor_inertia", "viscous", "coulomb", "gravity")
        )
        what = f"model {name} ({switches})"
    return [
        f"Designed for the structure {what}: {structure.n_unknowns} unknowns, "
        f"{structure.n_joints} joints ([structure] below; `bmc learn` writes it into the basis "
        "manifest, so that the learned basis composes under it)."
    ]


def main_design(
    envelope_path: str | os.PathLike,
    out_path: str | os.PathLike,
    progress: Callable[[str], object] = print,
) -> int:
    """Run ``bmc design ENVELOPE.toml --out SPEC.toml``: design, write the spec, print the figures.

    Parameters
    ----------
    envelope_path : path-like
        The envelope TOML (module docstring).
    out_path : path-like
        The learning spec to write, atomically; :func:`bmc.ilc.load_spec` reads it and
        ``bmc learn`` runs it.
    progress : callable, optional
        Receives each line of the summary.

    Returns
    -------
    int
        0 on success (errors raise :class:`~bmc.errors.BmcError`).
    """
    envelope = load_envelope(envelope_path)
    progress(
        f"designing {envelope.n_motions} basis motions for {len(envelope.targets)} targets "
        f"(seed {envelope.seed}, {envelope.max_iterations} generations)"
    )
    design = design_basis(envelope)
    lines = [_summary("design", design.amplification)]
    comparison = envelope.comparison()
    if comparison is not None:
        label = comparison[0]
        lines.append(_summary(label, design.reference))
        short = "Table I" if label.endswith("Table I basis") else f"the {label}"
        ratio = design.reference.worst / design.amplification.worst
        lines.append(f"the design amplifies basis-torque errors {ratio:.3g}x less than {short}")
    header = [
        f"Basis motions designed by `bmc design` from {Path(envelope_path).name} "
        f"(seed {envelope.seed}, {len(envelope.targets)} targets, {envelope.samples} samples).",
        *_structure_line(envelope.structure),
        *lines,
        "Noise amplification: max over targets and primitive time of ||N_x1 B^+ S|| + "
        "||N_x2 (integral of B^+ S)|| (see bmc.design).",
        "",
    ]
    text = spec_text(envelope, design.motions, header, out_path)
    # The written file must load (its model files relative to its folder): fail before writing.
    spec = _load_spec_text(text, Path(out_path).parent)
    if len(spec.motions) != len(design.motions):  # pragma: no cover - spec_text writes them all
        raise BmcError("design: the spec lost motions")
    atomic_write(out_path, text)
    for line in lines:
        progress(line)
    for m in design.motions:
        progress(
            f"motion {m.name}: scales {np.round(m.scales, 4).tolist()}, start "
            f"{np.round(np.rad2deg(m.start), 3).tolist()} deg, rate {m.time_scale.rate:g}"
        )
    progress(
        f"{out_path}: {len(design.motions)} motions; optimiser {design.seconds:.1f} s, "
        f"{design.evaluations} evaluations; run it with `bmc learn {out_path} --out DIR`"
    )
    return 0


def add_design_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``design`` command to the ``bmc`` parser's subparsers.

    The parsed arguments are ``envelope`` and ``out`` (both :class:`pathlib.Path`); the handler is
    ``main_design(args.envelope, args.out)``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``parser.add_subparsers()``.

    Returns
    -------
    argparse.ArgumentParser
        The ``design`` subparser.
    """
    p = subparsers.add_parser(
        "design",
        help="choose basis motions that keep noise amplification low; write a learning spec",
        description="Choose basis motions within ENVELOPE's bounds that minimise the worst-case "
        "noise amplification of composition for its targets, and write a learning spec that "
        "`bmc learn` runs. Compares with the paper's Table I basis.",
    )
    p.add_argument("envelope", type=Path, help="design envelope (TOML); see bmc.design")
    p.add_argument("--out", required=True, type=Path, help="learning spec to write (TOML)")
    return p
