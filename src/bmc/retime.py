"""Fastest timing within torque limits from learned data: time scales chosen by composition.

A move's path ``q = scales eta(t) + start`` is fixed by its postures; its time scale ``r(t)``
(eqs. 8–11) decides how fast the path is run, and with it the torque (eqs. 15–16: real speeds
carry ``alpha = 1/r'``, accelerations ``alpha²`` and ``alpha³ beta``). This is Hollerbach's
dynamic time scaling, with one change: the torque of a candidate time scale is *composed* from the
basis set (eq. 27), so no dynamic parameter is used, only learned torques. Any time scale that
meets conditions (9) gives a motion of the class, so every candidate is composable.

Two families are searched, per move:

``linear``
    ``r(t) = D t / T``: the shortest real duration ``D`` such that the required torque stays within
    the limits at every control sample of every joint. Composed torque scales roughly as
    ``1/D²``, so the search runs on ``log D`` against ``log`` of the peak ratio (a regula falsi,
    Illinois variant) inside a bracket that always holds a feasible end: the result is feasible.
``polynomial``
    ``r(t) = D rho(t/T)``, ``rho(s) = a s + b s² + (1 − a − b) s³`` (degree <= 3, ``rho(0) = 0``,
    ``rho(1) = 1``): for each shape ``(a, b)`` with ``rho' > 0`` on ``[0, 1]`` (conditions 9) the
    shortest feasible ``D`` as above, minimised over the shape by Nelder–Mead from the linear
    optimum (``a = 1, b = 0``). It is never longer than the linear optimum.

The required torque is the composed torque plus its predicted band (:func:`bmc.uncertainty.band`,
``margin="band"``), or the composed torque over a factor (``margin=0.9``: at most 90 % of the
limit). The search itself takes any required-torque function (:func:`fastest`): the same optimum
from a plant's true inverse dynamics is the reference the composed one is measured against.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from bmc.compose import MIN_SAMPLES, PTable, compose
from bmc.errors import BmcError
from bmc.motion.motion import Motion
from bmc.motion.program import Program, Segment
from bmc.motion.time_scale import Linear, Polynomial
from bmc.uncertainty import band
from bmc.validation import number, per_joint

__all__ = [
    "MARGIN_BAND",
    "Need",
    "Retiming",
    "composed_need",
    "fastest",
    "retime_program",
    "retime_segment",
    "with_duration",
]

#: ``margin`` that adds the predicted 90 % band to the composed torque.
MARGIN_BAND = "band"

#: A required-torque function: a motion to its required torque at its samples, shape
#: ``(M, n_joints)``, N·m, >= 0 (``|tau|`` plus a margin).
Need = Callable[[Motion], np.ndarray]

# Relative width of the final bracket on a duration: 1e-4 (0.1 ms on a 1 s move) is far below
# what a controller's grid resolves (1 ms at 1 kHz).
_TOLERANCE = 1e-4

# How much slower than the given move the search looks for a feasible duration before it
# concludes that the torque at low speed (Coulomb friction, gravity) exceeds the limit.
_MAX_SLOWDOWN = 1e3

# How far beyond the 1/D² estimate of the boundary the bracket's first steps go, relative.
_OVERSHOOT = 0.02

# Polynomial shapes whose local rate rho' falls below this (relative to the mean rate 1) are not
# searched: their real speed there is > 1000x the mean, never within a torque limit.
_MIN_SHAPE_RATE = 1e-3

# Nelder-Mead's budget of shapes. Each costs one bracketed duration search (~4-8 torque
# evaluations from the previous optimum): a few hundred evaluations in all.
_SHAPES = 40


@dataclass(frozen=True, eq=False)
class Retiming:
    """The fastest time scales of one move within the torque limits.

    Parameters
    ----------
    motion : Motion
        The move as given.
    linear : Motion
        The same path with the shortest feasible linear time scale.
    linear_peak : float
        Largest ratio of required torque to limit along ``linear``, over samples and joints,
        <= 1.
    polynomial : Motion or None
        The same path with the best polynomial time scale of degree <= 3 found (``linear``
        itself when no shape is faster); ``None`` when it was not asked for.
    polynomial_peak : float or None
        The same ratio along ``polynomial``.
    evaluations : int
        Required-torque evaluations (compositions) the search made.
    """

    motion: Motion
    linear: Motion
    linear_peak: float
    polynomial: Motion | None
    polynomial_peak: float | None
    evaluations: int

    @property
    def best(self) -> Motion:
        """The shorter of :attr:`linear` and :attr:`polynomial`.

        Returns
        -------
        Motion
        """
        if self.polynomial is not None and self.polynomial.duration < self.linear.duration:
            return self.polynomial
        return self.linear


def with_duration(motion: Motion, duration: float, shape: tuple[float, float] = (1.0, 0.0)):
    """``motion``'s path run with the time scale ``r(t) = D rho(t / T)``.

    Parameters
    ----------
    motion : Motion
        The path (primitive, scales, start, name are kept).
    duration : float
        ``D = r(T)``, s, > 0.
    shape : (float, float), optional
        ``(a, b)`` of ``rho(s) = a s + b s² + (1 − a − b) s³``; ``(1, 0)`` (the default) gives
        the linear time scale of slope ``D / T``.

    Returns
    -------
    Motion
        With a :class:`~bmc.motion.time_scale.Linear` time scale for ``(1, 0)``, a
        :class:`~bmc.motion.time_scale.Polynomial` one otherwise (checked against conditions 9).
    """
    big_t = motion.primitive.duration
    a, b = (float(x) for x in shape)
    if a == 1.0 and b == 0.0:
        ts = Linear(duration / big_t)
    else:
        c = 1.0 - a - b
        ts = Polynomial(
            (0.0, duration * a / big_t, duration * b / big_t**2, duration * c / big_t**3)
        )
    return Motion(motion.primitive, motion.scales, motion.start, ts, motion.name)


def _min_shape_rate(a: float, b: float) -> float:
    """Smallest ``rho'(s) = a + 2 b s + 3 c s²`` on ``[0, 1]``, ``c = 1 − a − b``."""
    c = 1.0 - a - b
    values = [a, a + 2.0 * b + 3.0 * c]
    if c > 0.0 and 0.0 < -b / (3.0 * c) < 1.0:
        s = -b / (3.0 * c)
        values.append(a + 2.0 * b * s + 3.0 * c * s * s)
    return min(values)


class _Search:
    """The peak ratio ``max need / limit`` of candidate durations and shapes, counted."""

    def __init__(self, need: Need, motion: Motion, limit: np.ndarray, floor_s: float):
        self.need, self.motion, self.limit, self.floor_s = need, motion, limit, floor_s
        self.evaluations = 0

    def peak(self, duration: float, shape: tuple[float, float]) -> tuple[float, int]:
        """The peak ratio and the joint where it is."""
        self.evaluations += 1
        need = np.asarray(self.need(with_duration(self.motion, duration, shape)), dtype=float)
        ratio = np.max(need / self.limit[None, :], axis=0)
        j = int(np.argmax(ratio))
        return float(ratio[j]), j

    def whole_periods(self, d: float, peak: float, shape, period: float | None):
        """``d`` rounded up to whole periods and still feasible, with its peak ratio."""
        if period is None:
            return d, peak
        # 1e-9: a duration a whole number of periods by rounding stays that number.
        k = math.ceil(d / period - 1e-9)
        while True:
            rounded = k * period
            if abs(rounded - d) <= 1e-12 * d:
                return d, peak
            peak, _ = self.peak(rounded, shape)
            if peak <= 1.0:
                return rounded, peak
            k += 1

    def shortest(self, start: float, shape: tuple[float, float]) -> tuple[float, float]:
        """The shortest feasible duration of one shape near ``start``, and its peak ratio.

        Raises
        ------
        BmcError
            If no duration up to ``_MAX_SLOWDOWN`` times ``start`` is feasible.
        """
        d, (r, j) = start, self.peak(start, shape)
        lo = hi = None  # (log D, log ratio) of the largest infeasible and smallest feasible
        while lo is None or hi is None:
            point = (math.log(d), math.log(r) if r > 0 else -math.inf)
            if r <= 1.0:
                hi, hi_peak = point, r
                if d <= self.floor_s:
                    return d, r
            else:
                # Slower and hardly lower (< 10 % for a longer duration): the torque at low
                # speed, not the motion's, is beyond the limit.
                floor = lo is not None and d > math.exp(lo[0]) and r > 0.9 * math.exp(lo[1])
                lo = point
                if floor or d >= start * _MAX_SLOWDOWN:
                    name = f" {self.motion.name!r}" if self.motion.name else ""
                    raise BmcError(
                        f"retime: move{name}: joint {j + 1} needs {r:.3g} x its torque limit "
                        f"{self.limit[j]:g} N·m even over {d:.4g} s; expected a limit above "
                        "the torque at low speed (friction, gravity)"
                    )
            # Torque ~ 1/D²: the ratio's square root is the step to the boundary; a little beyond
            # it, so that the step crosses it.
            beyond = 1.0 + (_OVERSHOOT if r > 1.0 else -_OVERSHOOT)
            factor = math.sqrt(r) * beyond if r > 0 else 0.5
            factor = min(max(factor, 0.25), 4.0)
            d = max(d * factor, self.floor_s)
            r, j = self.peak(d, shape)
        # Illinois regula falsi on (log D, log ratio): the bracket keeps a feasible end.
        side = 0
        while hi[0] - lo[0] > _TOLERANCE:
            (x0, y0), (x1, y1) = lo, hi
            x = (
                x1 - y1 * (x1 - x0) / (y1 - y0)
                if math.isfinite(y1) and y1 != y0
                else 0.5 * (x0 + x1)
            )
            # Stay strictly inside; a step at an end is a bisection.
            if not x0 + 0.01 * (x1 - x0) < x < x1 - 0.01 * (x1 - x0):
                x = 0.5 * (x0 + x1)
            r, _ = self.peak(math.exp(x), shape)
            y = math.log(r) if r > 0 else -math.inf
            if r <= 1.0:
                hi, hi_peak = (x, y), r
                if side == 1:
                    lo = (lo[0], lo[1] / 2.0)
                side = 1
            else:
                lo = (x, y)
                if side == -1 and math.isfinite(hi[1]):
                    hi = (hi[0], hi[1] / 2.0)
                side = -1
        return math.exp(hi[0]), hi_peak


def fastest(
    need: Need,
    motion: Motion,
    limit_nm,
    *,
    polynomial: bool = True,
    floor_s: float = 1e-3,
    period_s: float | None = None,
) -> Retiming:
    """The fastest linear and cubic time scales of a move's path within torque limits.

    Parameters
    ----------
    need : callable
        A motion to its required torque at its samples, shape ``(M, n_joints)``, N·m
        (:func:`composed_need`, or a plant's ``|inverse dynamics|`` for reference).
    motion : Motion
        The move; its path is kept, its time scale replaced.
    limit_nm : array_like, shape (n_joints,)
        Torque limit per joint, N·m, > 0.
    polynomial : bool, optional
        Also search the polynomial time scales of degree <= 3 (module note).
    floor_s : float, optional
        The shortest duration considered, s (> 0): a move feasible even then is returned with it.
    period_s : float, optional
        A control period, s: each result's duration is rounded up to a whole number of them
        (and checked again), so that a program whose dwells are whole periods samples every
        retimed move at the instants its own grid does, where the search checked its torque.

    Returns
    -------
    Retiming

    Raises
    ------
    BmcError
        If ``limit_nm`` does not have one value > 0 per joint, or no duration up to 1000 times
        the move's is feasible.
    """
    if not isinstance(motion, Motion):
        raise BmcError(f"retime: motion: expected a Motion, got {type(motion).__name__}")
    limit = per_joint("retime: limit_nm", limit_nm, motion.n_joints)
    floor_s = number("retime: floor_s", floor_s, low=0.0, low_open=True, unit="s")
    if period_s is not None:
        period_s = number("retime: period_s", period_s, low=0.0, low_open=True, unit="s")
    search = _Search(need, motion, limit, floor_s)
    d_lin, p_lin = search.shortest(motion.duration, (1.0, 0.0))
    d_lin, p_lin = search.whole_periods(d_lin, p_lin, (1.0, 0.0), period_s)
    linear = with_duration(motion, d_lin)
    if not polynomial:
        return Retiming(motion, linear, p_lin, None, None, search.evaluations)
    best = {"d": d_lin, "peak": p_lin, "shape": (1.0, 0.0)}

    def objective(x: np.ndarray) -> float:
        shape = (float(x[0]), float(x[1]))
        if _min_shape_rate(*shape) < _MIN_SHAPE_RATE:
            return math.inf
        d, peak = search.shortest(best["d"], shape)
        if d < best["d"]:
            best.update(d=d, peak=peak, shape=shape)
        return d

    minimize(
        objective,
        np.array([1.0, 0.0]),
        method="Nelder-Mead",
        options={
            "initial_simplex": np.array([[1.0, 0.0], [1.3, 0.0], [1.0, 0.3]]),
            "maxfev": _SHAPES,
            "xatol": 1e-3,
            "fatol": _TOLERANCE * d_lin,
        },
    )
    best["d"], best["peak"] = search.whole_periods(best["d"], best["peak"], best["shape"], period_s)
    poly = with_duration(motion, best["d"], best["shape"])
    return Retiming(motion, linear, p_lin, poly, best["peak"], search.evaluations)


def composed_need(
    table: PTable, *, margin: str | float = MARGIN_BAND, rate_hz: float = 1000.0
) -> Need:
    """The required torque of a motion from composition: ``|tau| + band`` or ``|tau| / margin``.

    Parameters
    ----------
    table : PTable
        From :func:`bmc.compose.p_table` or :func:`bmc.robust.robust_p_table`.
    margin : {"band"} or float, optional
        ``"band"``: add the predicted 90 % band (:func:`bmc.uncertainty.band`) to ``|tau|``; a
        factor in ``(0, 1]``: ``|tau|`` may reach that fraction of the limit.
    rate_hz : float, optional
        Control rate, Hz: the torque is checked at every sample the controller gets
        (:func:`bmc.compose.compose`, held torques where the table's records were held).

    Returns
    -------
    callable
        A :data:`Need`.

    Raises
    ------
    BmcError
        If ``margin`` is neither ``"band"`` nor a factor in ``(0, 1]``.
    """
    if isinstance(margin, str):
        if margin != MARGIN_BAND:
            raise BmcError(f"margin: expected 'band' or a factor in (0, 1], got {margin!r}")
    else:
        margin = number("margin", margin, low=0.0, low_open=True, high=1.0)

    def need(motion: Motion) -> np.ndarray:
        comp = compose(table, motion, rate_hz)
        if margin == MARGIN_BAND:
            return np.abs(comp.tau) + band(table, comp)
        return np.abs(comp.tau) / margin

    return need


def retime_segment(
    table: PTable,
    motion: Motion,
    limit_nm,
    *,
    margin: str | float = MARGIN_BAND,
    rate_hz: float = 1000.0,
    polynomial: bool = True,
) -> Retiming:
    """The fastest time scales of a move whose composed torque stays within the limits.

    For every joint at every control sample, composed ``|tau|`` plus its band (or over the margin
    factor) <= ``limit_nm``; see the module note for the two families and the search.

    Parameters
    ----------
    table : PTable
        The basis set's p-table.
    motion : Motion
        A rest-to-rest move of the table's class (:func:`bmc.motion.program.move`).
    limit_nm : array_like, shape (n_joints,)
        Drive torque limits, N·m, > 0.
    margin : {"band"} or float, optional
        See :func:`composed_need`.
    rate_hz : float, optional
        Control rate, Hz.
    polynomial : bool, optional
        Also search the polynomial time scales of degree <= 3.

    Returns
    -------
    Retiming

    Raises
    ------
    BmcError
        On a bad margin or limit, a move outside the table's class, or limits below the torque
        at low speed.
    """
    rate_hz = number("rate_hz", rate_hz, low=0.0, low_open=True, unit="Hz")
    need = composed_need(table, margin=margin, rate_hz=rate_hz)
    # compose() needs MIN_SAMPLES samples: no shorter move is a trajectory at this rate.
    return fastest(
        need,
        motion,
        limit_nm,
        polynomial=polynomial,
        floor_s=MIN_SAMPLES / rate_hz,
        period_s=1.0 / rate_hz,
    )


def retime_program(
    table: PTable,
    program: Program,
    limit_nm,
    *,
    margin: str | float = MARGIN_BAND,
    rate_hz: float = 1000.0,
    polynomial: bool = True,
) -> Program:
    """A program with every move retimed (:func:`retime_segment`'s best), its dwells kept.

    Parameters
    ----------
    table : PTable
        The basis set's p-table.
    program : Program
        The program.
    limit_nm : array_like, shape (n_joints,)
        Drive torque limits, N·m, > 0.
    margin : {"band"} or float, optional
        See :func:`composed_need`.
    rate_hz : float, optional
        Control rate, Hz.
    polynomial : bool, optional
        Search the polynomial time scales too (else linear ones only).

    Returns
    -------
    Program
        The same postures and dwells; each move with its fastest time scale.

    Raises
    ------
    BmcError
        As :func:`retime_segment`, naming the segment.
    """
    if not isinstance(program, Program):
        raise BmcError(f"retime_program: expected a Program, got {type(program).__name__}")
    segments = []
    for i, seg in enumerate(program.segments, start=1):
        try:
            found = retime_segment(
                table, seg.motion, limit_nm, margin=margin, rate_hz=rate_hz, polynomial=polynomial
            )
        except BmcError as exc:
            raise type(exc)(f"program segment {i} ({seg.motion.name!r}): {exc}") from None
        segments.append(Segment(found.best, seg.dwell_s))
    return Program(tuple(segments), program.name)
