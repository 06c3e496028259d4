"""Basis-motion torque composition: the p-table of eq. (26) and a target's torque by eq. (27)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bmc.basis import (
    DEFAULT_GRID_SAMPLES,
    MAX_CONDITION,
    BasisSet,
    ErrorModel,
    basis_system,
    check_conditioning,
    fit_friction,
    friction_system,
    row_errors,
)
from bmc.errors import BmcError, DegenerateBasisError, OutsideClassError
from bmc.motion.motion import Motion, real_time_grid
from bmc.motion.primitive import Primitive
from bmc.motion.program import Program
from bmc.numerics.compiled import INTERPRETED, njit
from bmc.numerics.interp import stencil
from bmc.structure import Structure
from bmc.validation import finite_array, integer, number

__all__ = [
    "MAX_RATE_HZ",
    "MAX_SAMPLES",
    "MIN_SAMPLES",
    "Composition",
    "PTable",
    "ProgramComposition",
    "compose",
    "compose_many",
    "compose_program",
    "output_rate",
    "p_table",
]

#: Fastest output rate :func:`compose` gives, Hz. Torque loops of industrial drives run at
#: 8-40 kHz; a feedforward sampled faster than 100 kHz holds nothing a drive could use.
MAX_RATE_HZ = 1e5

#: Fewest samples of a composed torque: fewer cannot represent the motion (a motion of the
#: class starts and ends at rest and moves between).
MIN_SAMPLES = 10

#: Most samples of a composed torque: 2.8 h of motion at 1 kHz, 80 MB per joint as float64.
MAX_SAMPLES = 10_000_000

# Samples evaluated at once on the general path: bounds its (chunk, n_joints, 2 n_unknowns)
# regressor array (48 MB for six joints and 90 unknowns).
_CHUNK = 1 << 15

# A grid whose samples lie within this fraction of a step of t_0 + k h is uniform: linspace
# misplaces them by rounding (~1e-16), and weights computed from k h then agree with those of the
# samples themselves to rounding (the fused pass of eq. 27 needs a uniform grid).
_UNIFORM_TOLERANCE = 1e-12


@dataclass(frozen=True, eq=False)
class PTable:
    """``p(t)`` of eq. (26) on a common primitive grid, with its running integral and conditioning.

    Parameters
    ----------
    structure : Structure
        The structure ``p`` belongs to.
    primitive : Primitive
        The shared primitive.
    t : numpy.ndarray, shape (N,)
        Primitive-time grid on ``[0, T]``, s, uniform.
    series : numpy.ndarray, shape (N, 2 n_unknowns)
        ``[p(t), ∫_0^t p]`` side by side (the integral by composite Simpson), the vector that
        ``[N_x1 | N_x2]`` multiplies in eq. (19).
    condition : numpy.ndarray, shape (N,)
        Condition number of ``B(t)`` (2-norm).
    errors : ErrorModel, optional
        How basis-torque errors reach ``p``; :func:`bmc.uncertainty.band` needs it.
    friction_coefficients : numpy.ndarray, shape (n_joints, n_functions), optional
        The constants ``θ`` of the structure's friction columns (:mod:`bmc.structure.friction`),
        N·m; given exactly when the structure has them.
    hold_rate_hz : float, optional
        The rate the basis records were held at (``BasisSet.hold_rate_hz``), Hz: ``p`` is then
        that of the continuous torques held torques stand for, and :func:`compose` gives held
        torques. ``None``: the records were instantaneous torques.
    """

    structure: Structure
    primitive: Primitive
    t: np.ndarray
    series: np.ndarray
    condition: np.ndarray
    errors: ErrorModel | None = None
    friction_coefficients: np.ndarray | None = None
    hold_rate_hz: float | None = None

    def __post_init__(self) -> None:
        t = finite_array("p-table t", self.t, (None,))
        if t.size < 6 or np.any(np.diff(t) <= 0):
            raise BmcError("p-table t: expected at least 6 strictly increasing primitive times")
        object.__setattr__(self, "t", t)
        nu = self.structure.n_unknowns
        object.__setattr__(
            self, "series", finite_array("p-table series", self.series, (t.size, 2 * nu))
        )
        cond = np.array(self.condition, dtype=float)
        if cond.shape != t.shape:
            raise BmcError(f"p-table condition: expected shape ({t.size},), got {cond.shape}")
        object.__setattr__(self, "condition", cond)
        friction = self.structure.friction
        if (friction is None) != (self.friction_coefficients is None):
            raise BmcError(
                "p-table friction_coefficients: expected them exactly when the structure has "
                "friction columns"
            )
        if friction is not None:
            shape = (self.structure.n_joints, friction.n_functions)
            object.__setattr__(
                self,
                "friction_coefficients",
                finite_array("p-table friction_coefficients", self.friction_coefficients, shape),
            )
        if self.hold_rate_hz is not None:
            rate = number(
                "p-table hold_rate_hz", self.hold_rate_hz, low=0.0, low_open=True, unit="Hz"
            )
            object.__setattr__(self, "hold_rate_hz", rate)
        step = (t[-1] - t[0]) / (t.size - 1)
        ideal = t[0] + step * np.arange(t.size)
        object.__setattr__(
            self, "_uniform", bool(np.max(np.abs(t - ideal)) <= _UNIFORM_TOLERANCE * step)
        )

    @classmethod
    def from_p(
        cls,
        structure: Structure,
        primitive: Primitive,
        t,
        p,
        condition,
        *,
        errors: ErrorModel | None = None,
        friction_coefficients: np.ndarray | None = None,
        hold_rate_hz: float | None = None,
    ) -> PTable:
        """A p-table from ``p(t)``: its running integral by composite Simpson.

        Parameters
        ----------
        structure : Structure
            The structure ``p`` belongs to.
        primitive : Primitive
            The shared primitive.
        t : numpy.ndarray, shape (N,)
            Uniform primitive-time grid, s.
        p : numpy.ndarray, shape (N, n_unknowns)
            ``p(t)``.
        condition : numpy.ndarray, shape (N,)
            Condition number of ``B(t)``.
        errors : ErrorModel, optional
            How basis-torque errors reach ``p``.
        friction_coefficients : numpy.ndarray, shape (n_joints, n_functions), optional
            As for :class:`PTable`.
        hold_rate_hz : float, optional
            The rate the basis records were held at, Hz.

        Returns
        -------
        PTable
        """
        # scipy.integrate costs ~0.3 s to import: composing from a read table does not pay it.
        from scipy.integrate import cumulative_simpson

        integral = cumulative_simpson(p, x=t, axis=0, initial=0.0)
        series = np.hstack((p, integral))
        return cls(
            structure,
            primitive,
            t,
            series,
            condition,
            errors,
            friction_coefficients,
            hold_rate_hz,
        )

    @property
    def p(self) -> np.ndarray:
        """``p(t)`` of eq. (26).

        Returns
        -------
        numpy.ndarray, shape (N, n_unknowns)
        """
        return self.series[:, : self.structure.n_unknowns]

    @property
    def integral(self) -> np.ndarray:
        """``∫_0^t p``.

        Returns
        -------
        numpy.ndarray, shape (N, n_unknowns)
        """
        return self.series[:, self.structure.n_unknowns :]


@dataclass(frozen=True, eq=False)
class Composition:
    """A composed feedforward torque, sampled on the target's real-time grid.

    Parameters
    ----------
    target : Motion
        The target motion.
    t : numpy.ndarray, shape (M,)
        Real time, s.
    primitive_time : numpy.ndarray, shape (M,)
        Primitive time at which each sample was evaluated, s (half a period after ``t`` for a
        table of held records, :func:`compose`).
    tau : numpy.ndarray, shape (M, n_joints)
        Feedforward torque, N·m (eq. 27).
    condition : numpy.ndarray, shape (M,)
        Condition number of ``B`` at each sample (interpolated from the p-table).
    """

    target: Motion
    t: np.ndarray
    primitive_time: np.ndarray
    tau: np.ndarray
    condition: np.ndarray


def _solve(b: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve ``b[k] p[k] = y[k]`` at every instant by SVD: least squares, ``b^+``, the condition."""
    u, s, vt = np.linalg.svd(b, full_matrices=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = s[:, 0] / s[:, -1]
        # B^+ = V S^-1 U^T, as batched matrix products (a three-operand einsum is far slower).
        pinv = (np.swapaxes(vt, 1, 2) / s[:, None, :]) @ np.swapaxes(u, 1, 2)
    p = (pinv @ y[:, :, None])[:, :, 0]
    return p, pinv, np.where(np.isfinite(cond), cond, np.inf)


@njit(cache=True, fastmath=True)
def _eq27(index, weight, series, condition, stacked):  # pragma: no cover - compiled
    """Eq. (27) at each sample: ``[N1 | N2] [p; ∫p]``, the series interpolated by a stencil.

    The condition number is interpolated by the same stencil in the same pass.
    """
    size, nj, nc = stacked.shape
    tau = np.empty((size, nj))
    cond = np.empty(size)
    row = np.empty(nc)
    for s in range(size):
        w0, w1, w2, w3 = weight[s, 0], weight[s, 1], weight[s, 2], weight[s, 3]
        r0, r1, r2, r3 = index[s, 0], index[s, 1], index[s, 2], index[s, 3]
        # Unrolled stencil over contiguous columns: the compiler vectorises both loops.
        for c in range(nc):
            row[c] = (
                w0 * series[r0, c] + w1 * series[r1, c] + w2 * series[r2, c] + w3 * series[r3, c]
            )
        for j in range(nj):
            acc = 0.0
            for c in range(nc):
                acc += stacked[s, j, c] * row[c]
            tau[s, j] = acc
        cond[s] = w0 * condition[r0] + w1 * condition[r1] + w2 * condition[r2] + w3 * condition[r3]
    return tau, cond


def p_table(
    basis: BasisSet,
    samples: int = DEFAULT_GRID_SAMPLES,
    max_condition: float = MAX_CONDITION,
) -> PTable:
    """Solve eq. (26), ``p(t) = B(t)^-1 tau_BM(t)``, on a uniform primitive grid.

    With friction columns in the structure, their constants ``θ`` are fitted first
    (:func:`bmc.basis.fit_friction`) and eq. (26) solves ``B(t) p(t) = tau_BM(t) − F(t) θ``.

    Parameters
    ----------
    basis : BasisSet
        Basis motions with torques. Each must have ``N_x2 = 0`` (a linear time scale for the
        paper's structure), so that eq. (24) holds instant by instant.
    samples : int, optional
        Grid samples on ``[0, T]``, odd is best for Simpson's rule.
    max_condition : float, optional
        Largest acceptable condition number of ``B(t)``; see :data:`MAX_CONDITION`.

    Returns
    -------
    PTable

    Raises
    ------
    DegenerateBasisError
        Too few equations for the unknowns, or ``cond B(t) > max_condition`` somewhere (the message
        names the worst primitive time and its condition number).
    """
    structure = basis.structure
    samples = integer("samples", samples, low=3)
    nj = structure.n_joints
    rows = len(basis.motions) * nj
    if rows < structure.n_unknowns:
        raise DegenerateBasisError(
            f"basis set: {len(basis.motions)} motions give {rows} equations per instant for "
            f"{structure.n_unknowns} unknowns of the {structure.kind} structure; add basis motions"
        )
    t = np.linspace(0.0, basis.primitive.duration, samples)
    b, y = basis_system(basis, t)
    theta = None
    if structure.friction is not None:
        theta, _ = fit_friction(b, y, f := friction_system(basis, t))
        y = y - f @ theta
        theta = theta.reshape(nj, -1)
    p, pinv, cond = _solve(b, y)
    check_conditioning(t, cond, max_condition)
    errors = ErrorModel(pinv, row_errors(basis))
    return PTable.from_p(
        structure,
        basis.primitive,
        t,
        p,
        cond,
        errors=errors,
        friction_coefficients=theta,
        hold_rate_hz=basis.hold_rate_hz,
    )


def _check_target(table: PTable, target: Motion) -> None:
    if target.primitive != table.primitive:
        raise OutsideClassError(
            f"target: its primitive {target.primitive} differs from the basis set's "
            f"{table.primitive}"
        )
    if target.n_joints != table.structure.n_joints:
        raise OutsideClassError(
            f"target: has {target.n_joints} joints, the basis set {table.structure.n_joints}"
        )
    table.structure.check_motion(target, "target")


def compose(table: PTable, target: Motion, rate_hz: float = 1000.0) -> Composition:
    """Compose the target's feedforward torque by eq. (27) on its real-time grid at ``rate_hz``.

    Parameters
    ----------
    table : PTable
        From :func:`p_table`.
    target : Motion
        A motion of the table's class, with the table's primitive.
    rate_hz : float, optional
        Output sample rate, Hz (the control rate).

    Returns
    -------
    Composition
        When the table's records were held (``table.hold_rate_hz``), sample ``k`` is the
        torque to hold over ``[t_k, t_k + 1/rate_hz)``: eq. (27) at ``t_k + 1/(2 rate_hz)``
        (the last sample, held after the motion, at ``r(T)``); its ``primitive_time`` is where
        each sample was evaluated.

    Raises
    ------
    OutsideClassError
        If the target is not composable from this table.
    """
    _check_target(table, target)
    real = _output_grid(target.duration, rate_hz, "target")
    prim, tau, condition = _evaluate(table, target, _acting(table, target, real, rate_hz))
    return Composition(target, real, prim, tau, condition)


def output_rate(rate_hz, *, name: str = "rate_hz") -> float:
    """An output rate :func:`compose` accepts: a number in ``(0, MAX_RATE_HZ]``, Hz.

    Parameters
    ----------
    rate_hz : float
        The rate, Hz.
    name : str, optional
        What the message calls it (a command's flag, ``--rate``).

    Returns
    -------
    float

    Raises
    ------
    BmcError
        Naming ``name`` and the range.
    """
    return number(name, rate_hz, low=0.0, low_open=True, high=MAX_RATE_HZ, unit="Hz")


def _output_grid(duration: float, rate_hz, what: str) -> np.ndarray:
    """The control instants of an output, its rate and size within what a controller uses."""
    rate_hz = output_rate(rate_hz)
    samples = math.floor(duration * rate_hz) + 1
    if not MIN_SAMPLES <= samples <= MAX_SAMPLES:
        raise BmcError(
            f"rate_hz: {rate_hz:g} Hz over the {what}'s {duration:.6g} s gives {samples} "
            f"samples; expected {MIN_SAMPLES} to {MAX_SAMPLES:.0e} (another rate, or a {what} of "
            "another duration)"
        )
    return real_time_grid(duration, rate_hz)


def _acting(table: PTable, target: Motion, real: np.ndarray, rate_hz: float) -> np.ndarray:
    """Where each output sample's torque acts: the sample's time, or half a period on when the
    table's records were held (the last, held after the motion, at ``r(T)``)."""
    if table.hold_rate_hz is None:
        return real
    return np.minimum(real + 0.5 / rate_hz, target.duration)


def _evaluate(table: PTable, target: Motion, real: np.ndarray):
    """Eq. (27) (with the friction columns) at real times ``real`` of ``target``.

    Returns ``(primitive_time, tau, condition)``; refuses a torque that is not finite.
    """
    fused = None
    if table._uniform:
        fused = table.structure.fused_eq27(
            target, real, grid_t=table.t, series=table.series, condition=table.condition
        )
    if fused is None:
        prim = target.primitive_time(real)
        parts = [
            _general_eq27(table, target, prim[k : k + _CHUNK]) for k in range(0, prim.size, _CHUNK)
        ]
        tau = np.concatenate([tau for tau, _ in parts])
        condition = np.concatenate([cond for _, cond in parts])
    else:
        prim, tau, condition = fused
    if table.structure.friction is not None:
        qd = target.at_primitive_time(prim).qd
        tau = tau + table.structure.friction.torque(table.friction_coefficients, qd)
    if not np.all(np.isfinite(tau)):
        raise OutsideClassError(
            f"target {target.name!r}: its composed torque is not finite (scales "
            f"[{', '.join(f'{v:.6g}' for v in target.scales)}], duration {target.duration:.6g} s): "
            "the target is far outside what the basis set samples"
        )
    return prim, tau, condition


def _general_eq27(table: PTable, target: Motion, prim: np.ndarray):
    """Eq. (27) at primitive times ``prim`` by the structure's regressors: ``(tau, condition)``."""
    at = stencil(table.t, prim)
    stacked = table.structure.stacked_regressors(target, prim)
    if INTERPRETED:
        # The kernel's loops as plain Python take seconds for six joints (3,000 samples times
        # 180 columns); numpy does the same sums in milliseconds.
        row = np.einsum("sa,sac->sc", at.weight, table.series[at.index])
        tau = (stacked @ row[:, :, None])[:, :, 0]
        return tau, np.sum(at.weight * table.condition[at.index], axis=1)
    return _eq27(at.index, at.weight, table.series, table.condition, stacked)


@dataclass(frozen=True, eq=False)
class ProgramComposition:
    """A program's feedforward torque on one control grid, moves and dwells.

    Parameters
    ----------
    program : Program
        The program.
    t : numpy.ndarray, shape (M,)
        Program time from 0, s, at the control rate.
    tau : numpy.ndarray, shape (M, n_joints)
        Feedforward torque, N·m: eq. (27) during a move, the torque at rest at its end during
        its dwell.
    condition : numpy.ndarray, shape (M,)
        ``cond B`` where each sample was composed.
    primitive_time : numpy.ndarray, shape (M,)
        Where in its move each sample was composed, s (``T`` in a dwell).
    """

    program: Program
    t: np.ndarray
    tau: np.ndarray
    condition: np.ndarray
    primitive_time: np.ndarray

    @property
    def segment(self) -> np.ndarray:
        """Index of the segment each sample belongs to (its move or its dwell).

        Returns
        -------
        numpy.ndarray of int, shape (M,)
        """
        return self.program.locate(self.t)[0]

    @property
    def moving(self) -> np.ndarray:
        """Whether each sample is in its segment's move (not its dwell).

        Returns
        -------
        numpy.ndarray of bool, shape (M,)
        """
        return self.program.locate(self.t)[2]


def compose_program(table: PTable, program: Program, rate_hz: float = 1000.0) -> ProgramComposition:
    """Compose a program's feedforward torque at ``rate_hz`` over its whole duration (eq. 27).

    Every move is a motion of the class (:func:`bmc.motion.program.move`); the program's
    control instants ``k / rate_hz`` that fall in a move are composed at their time in the move,
    those in a dwell take the torque at rest at the move's end (``t = T``: no Coulomb friction,
    gravity where the structure has it). Held records give held torques, as :func:`compose`.

    Parameters
    ----------
    table : PTable
        From :func:`p_table` or :func:`bmc.robust.robust_p_table`.
    program : Program
        Moves with the table's primitive.
    rate_hz : float, optional
        Output sample rate, Hz.

    Returns
    -------
    ProgramComposition

    Raises
    ------
    OutsideClassError
        If a move is not composable from this table (the message names the segment).
    """
    if not isinstance(program, Program):
        raise BmcError(f"compose_program: expected a Program, got {type(program).__name__}")
    t = _output_grid(program.duration, rate_hz, "program")
    segment, local, moving = program.locate(t)
    tau, condition = np.empty((t.size, program.n_joints)), np.empty(t.size)
    prim = np.empty(t.size)
    for i, seg in enumerate(program.segments):
        motion = seg.motion
        rows, rest = (
            np.flatnonzero((segment == i) & moving),
            np.flatnonzero((segment == i) & ~moving),
        )
        try:
            _check_target(table, motion)
            acts = _acting(table, motion, local[rows], rate_hz)
            prim[rows], tau[rows], condition[rows] = _evaluate(table, motion, acts)
            end, at_rest, cond_rest = _evaluate(table, motion, np.array([motion.duration]))
        except BmcError as exc:
            raise type(exc)(f"program segment {i + 1} ({motion.name!r}): {exc}") from None
        prim[rest], tau[rest], condition[rest] = end[0], at_rest[0], cond_rest[0]
    return ProgramComposition(program, t, tau, condition, prim)


def compose_many(
    table: PTable, targets: Sequence[Motion], rate_hz: float = 1000.0
) -> list[Composition]:
    """Compose several targets from one p-table (eq. 27).

    Each target is evaluated on its own: its regressors stay in cache, which is faster than one
    large stacked evaluation.

    Parameters
    ----------
    table : PTable
        From :func:`p_table`.
    targets : sequence of Motion
        Targets of the table's class.
    rate_hz : float, optional
        Output sample rate, Hz.

    Returns
    -------
    list of Composition
        One per target, in order.
    """
    return [compose(table, target, rate_hz) for target in targets]
