"""The design envelope: the targets a basis must compose, the joint ranges, the motions' bounds."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from bmc.design.objective import (
    DEFAULT_SAMPLES,
    start_dependence,
)
from bmc.errors import BmcError
from bmc.motion.limits import joint_range
from bmc.motion.motion import Motion
from bmc.motion.primitive import Primitive
from bmc.motion.time_scale import Linear, TimeScale
from bmc.structure import PaperTwoLink, Structure, TimeScaleOnly
from bmc.validation import finite_array, integer, number, ordered_bounds, set_fields

__all__ = [
    "DEFAULT_CONTROL_RATE_HZ",
    "DEFAULT_SCALE_ABS_MIN",
    "LEARNING_TABLES",
    "POLISH_EVALUATIONS",
    "Envelope",
    "TargetRange",
    "paper_basis",
]

#: The learning spec's tables an envelope may carry into the spec ``bmc design`` writes.
LEARNING_TABLES = ("controller", "law", "learning")

#: Objective evaluations of the Nelder-Mead refinement after differential evolution, by default.
POLISH_EVALUATIONS = 4000
#: The shipped learning spec's control rate, Hz (``[controller] rate_Hz``).
DEFAULT_CONTROL_RATE_HZ = 1000.0


#: Smallest ``|scale|`` of each joint of a basis motion unless the envelope says otherwise: 0.1 of
#: the primitive's amplitude (8 degrees for the paper's), below which static friction dominates.
DEFAULT_SCALE_ABS_MIN = 0.1

# Most basis motions: 12, or twice the fewest for a structure that needs more than six.
_MAX_MOTIONS = 12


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
    lowest, highest = joint_range(motion)
    for j in range(motion.n_joints):
        low, high = float(lowest[j]), float(highest[j])
        if low < joint_min[j] - 1e-9 or high > joint_max[j] + 1e-9:
            return (
                f"joint {j + 1} spans [{math.degrees(low):.4g}, {math.degrees(high):.4g}] deg, "
                f"outside the joint range [{math.degrees(joint_min[j]):.4g}, "
                f"{math.degrees(joint_max[j]):.4g}] deg"
            )
    return ""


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
        ordered_bounds(
            owner, "scale_min", "scale_max", self.scale_min, self.scale_max, strict=False
        )
        ordered_bounds(
            owner, "start_deg_min", "start_deg_max",
            np.rad2deg(self.start_min), np.rad2deg(self.start_max), strict=False,
        )  # fmt: skip
        ts = tuple(self.time_scales)
        if not ts or not all(isinstance(x, TimeScale) for x in ts):
            raise BmcError(f"{owner}.time_scales: expected one or more time scales, got {ts!r}")
        set_fields(self, time_scales=ts)
        set_fields(self, samples=integer(f"{owner}.samples", self.samples, low=1, high=10000))
        set_fields(self, seed=integer(f"{owner}.seed", self.seed, low=0))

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
    slope_min, slope_max : float
        Range of the basis motions' linear time-scale slope ``gamma`` (``r(t) = gamma t``,
        eq. 23; the file's ``rate_min``, ``rate_max``), ``0 < slope_min < slope_max``.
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
    slope_min: float
    slope_max: float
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
    polish_evaluations: int = POLISH_EVALUATIONS

    @property
    def control_rate_hz(self) -> float:
        """The learning spec's control rate, Hz (``[controller] rate_Hz``; the shipped spec's 1000).

        Returns
        -------
        float
        """
        controller = self.learning.get("controller") or {}
        return float(controller.get("rate_Hz", DEFAULT_CONTROL_RATE_HZ))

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
        ordered_bounds("bounds", "joint_min_deg", "joint_max_deg",
                     d(self.joint_min), d(self.joint_max), strict=True)  # fmt: skip
        ordered_bounds("bounds", "start_deg_min", "start_deg_max",
                     d(self.start_min), d(self.start_max), strict=False)  # fmt: skip
        ordered_bounds(
            "bounds", "scale_min", "scale_max", self.scale_min, self.scale_max, strict=True
        )
        if np.any(self.scale_abs_min < 0) or np.any(self._scale_pieces()[4] <= 0):
            raise BmcError(
                "bounds.scale_abs_min: expected values >= 0 that leave scales in [scale_min, "
                f"scale_max], got {self.scale_abs_min.tolist()}"
            )
        # The file's keys: a linear time scale's slope is its `rate` there.
        set_fields(
            self,
            slope_min=number("bounds.rate_min", self.slope_min, low=0.0, low_open=True),
            slope_max=number("bounds.rate_max", self.slope_max, low=0.0, low_open=True),
        )
        ordered_bounds(
            "bounds", "rate_min", "rate_max", self.slope_min, self.slope_max, strict=True
        )
        least = self.least_motions
        set_fields(
            self,
            n_motions=integer(
                "design.n_motions", self.n_motions, low=least, high=max(_MAX_MOTIONS, 2 * least)
            ),
        )
        set_fields(self, seed=integer("design.seed", self.seed, low=0))
        set_fields(
            self,
            max_iterations=integer("design.max_iterations", self.max_iterations, low=1, high=10000),
        )
        set_fields(self, population=integer("design.population", self.population, low=5))
        set_fields(self, samples=integer("design.samples", self.samples, low=11, high=10001))
        set_fields(
            self,
            polish_evaluations=integer(
                "design.polish_evaluations", self.polish_evaluations, low=0, high=10**6
            ),
        )
        err = np.ones(n) if self.basis_error is None else self.basis_error
        err = finite_array("design.basis_error_Nm", err, (n,))
        if np.any(err <= 0):
            raise BmcError(f"design.basis_error_Nm: expected values > 0 N·m, got {err.tolist()}")
        set_fields(self, basis_error=err)
        targets = tuple(self.targets)
        if not targets:
            raise BmcError("target: expected one or more [[target]] tables or a [target_range]")
        for i, x in enumerate(targets):
            label = f"target[{i}] {x.name!r}"
            self._check_motion(x, label)
            why = _outside_joint_range(x, self.joint_min, self.joint_max)
            if why:
                raise BmcError(f"{label}: {why}")
        set_fields(self, targets=targets)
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
        set_fields(self, reference=reference)
        unknown = sorted(set(self.learning) - set(LEARNING_TABLES))
        if unknown:
            raise BmcError(f"learning: unknown table {unknown[0]!r}; expected {LEARNING_TABLES}")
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
        if need > self.slope_max:
            raise BmcError(
                f"bounds.rate_max: {self.slope_max:g} is too fast for speed_limit_rad_s even at "
                f"the smallest scales {s.tolist()} (needs rate >= {need:.4g})"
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
        """The fewest basis motions: :meth:`~bmc.structure.Structure.required_motions`.

        ``ceil(n_unknowns / n_joints)`` (eq. 24's rows per motion), one more with friction
        columns.

        Returns
        -------
        int
        """
        return self.structure.required_motions()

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
        rate_lo = np.maximum(self.slope_min, np.max(np.abs(scales) * speed / self.speed_limit, -1))
        violation += np.sum(np.maximum(rate_lo - self.slope_max, 0.0), axis=1)
        rate_lo = np.minimum(rate_lo, self.slope_max)
        rate = rate_lo * (self.slope_max / rate_lo) ** np.clip(x[..., -1], 0.0, 1.0)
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
        rate = motion.time_scale.slope
        if not self.slope_min - slack <= rate <= self.slope_max + slack:
            return f"rate {rate:g} outside [{self.slope_min:g}, {self.slope_max:g}]"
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
    from bmc.motion.paper import table_i

    return [Motion(primitive, m.scales, m.start, m.time_scale, m.name) for m in table_i()]
