"""Basis-motion torque composition: basis set → p-table (eq. 26) → target torque (eq. 27).

A :class:`BasisSet` holds basis motions with their recorded torques, each on its own real-time grid.
:func:`p_table` samples every basis torque at the same primitive times, stacks eq. (24),
``tau_BM(t) = B(t) p(t)``, and solves it at each instant (eq. 26; least squares when there are more
equations than unknowns). :func:`compose` evaluates eq. (27) for a target on its real-time grid:
``tau_x = N_x1 p + N_x2 ∫_0^t p``. TST and MST are the special cases of a target on a basis path or
with a basis motion's time scale; :class:`~bmc.structure.TimeScaleOnly` is TST without structure.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numba
import numpy as np
from scipy.integrate import cumulative_simpson

from bmc._checks import finite_array
from bmc._interp import stencil
from bmc.errors import BmcError, DegenerateBasisError, OutsideClassError
from bmc.motion import Motion, real_time_grid
from bmc.primitives import Primitive
from bmc.structure import PaperTwoLink, Structure

__all__ = [
    "DEFAULT_GRID_SAMPLES",
    "MAX_CONDITION",
    "PATH_TOLERANCE_RAD",
    "BasisMotion",
    "BasisSet",
    "Composition",
    "ErrorModel",
    "PTable",
    "basis_system",
    "check_conditioning",
    "compose",
    "compose_many",
    "p_table",
    "row_errors",
]

#: Samples of the common primitive grid on ``[0, T]`` (1 ms steps for the paper's ``T = 2 s``).
DEFAULT_GRID_SAMPLES = 2001

#: Largest condition number of ``B(t)`` that :func:`p_table` accepts. Above it the solve of eq. (26)
#: multiplies the basis torques' relative error (1e-4 or more for learned data, 1e-16 for rounding)
#: by at least 1e6: the composed torque is then noise, whatever the data.
MAX_CONDITION = 1e6

#: Largest deviation of a basis record's joint angles from its motion, rad (about 3 degrees): a
#: learned motion tracks to milliradians, so more means the data belong to another motion.
PATH_TOLERANCE_RAD = 0.05

# Time columns may miss [0, r(T)] by this much, s: a logged time printed to the microsecond.
_COVER_SLACK_S = 1e-6


@dataclass(frozen=True, eq=False)
class BasisMotion:
    """A basis motion with its recorded (learned) feedforward torque.

    Parameters
    ----------
    motion : Motion
        The motion; its time scale must be linear for the paper's structure (eq. 23).
    t : numpy.ndarray, shape (K,)
        Real time of the samples, s, strictly increasing, covering ``[0, r(T)]``.
    tau : numpy.ndarray, shape (K, n_joints)
        Feedforward torque, N·m.
    q : numpy.ndarray, shape (K, n_joints), optional
        Recorded joint angles, rad. When given they must follow the motion to within
        :data:`PATH_TOLERANCE_RAD`, which catches a manifest that does not match its data (or
        angles in degrees).
    tau_error : numpy.ndarray, shape (n_joints,), optional
        Estimated RMS error of the recorded torque per joint, N·m (e.g. from the learning record).
        Robust composition weighs the motion's rows by its inverse; the predicted band of a
        composed torque grows with it.
    """

    motion: Motion
    t: np.ndarray
    tau: np.ndarray
    q: np.ndarray | None = None
    tau_error: np.ndarray | None = None

    def __post_init__(self) -> None:
        label = f"basis motion {self.motion.name!r}"
        t = finite_array(f"{label}: t_s", self.t, (None,))
        if t.size < 2 or np.any(np.diff(t) <= 0):
            i = int(np.argmax(np.diff(t) <= 0)) + 1 if t.size >= 2 else 0
            raise BmcError(f"{label}: t_s must increase strictly; it does not at row {i}")
        end = self.motion.duration
        if t[0] > _COVER_SLACK_S or t[-1] < end - _COVER_SLACK_S:
            raise BmcError(
                f"{label}: t_s must cover [0, {end:.6g}] s (the motion's r(T)), "
                f"covers [{t[0]:.6g}, {t[-1]:.6g}] s"
            )
        tau = finite_array(f"{label}: tau", self.tau, (t.size, self.motion.n_joints))
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "tau", tau)
        if self.tau_error is not None:
            err = finite_array(f"{label}: tau_error_Nm", self.tau_error, (self.motion.n_joints,))
            if np.any(err <= 0):
                raise BmcError(
                    f"{label}: tau_error_Nm: expected values > 0 N·m, got {err.tolist()}"
                )
            object.__setattr__(self, "tau_error", err)
        if self.q is not None:
            q = finite_array(f"{label}: q", self.q, tau.shape)
            object.__setattr__(self, "q", q)
            inside = t <= end
            ref = self.motion.at_primitive_time(self.motion.primitive_time(t[inside])).q
            dev = np.abs(q[inside] - ref)
            if np.max(dev) > PATH_TOLERANCE_RAD:
                row, joint = np.unravel_index(int(np.argmax(dev)), dev.shape)
                raise BmcError(
                    f"{label}: q{joint + 1}_rad = {q[row, joint]:.6g} at t = {t[row]:.6g} s is "
                    f"{dev[row, joint]:.3g} rad from the motion's {ref[row, joint]:.6g} rad "
                    f"(tolerance {PATH_TOLERANCE_RAD} rad); do the manifest and the data match?"
                )

    def torque_at_primitive_time(self, t: np.ndarray) -> np.ndarray:
        """The recorded torque at the real times ``r(t)`` of primitive times ``t``.

        Cubic interpolation of interior samples; the first and last samples are the torque at rest,
        where Coulomb friction steps, and are used only at ``t = 0`` and ``t = T`` (see
        :mod:`bmc._interp`).

        Parameters
        ----------
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        numpy.ndarray, shape (N, n_joints)
            N·m.
        """
        real = self.motion.time_scale.derivatives(np.asarray(t, dtype=float))[0]
        return stencil(self.t, real)(self.tau)


@dataclass(frozen=True, eq=False)
class BasisSet:
    """Basis motions that share one primitive, with the structure they are composed under.

    Parameters
    ----------
    motions : sequence of BasisMotion
        At least enough motions to determine ``p(t)``; names must be unique.
    structure : Structure, optional
        Defaults to :class:`~bmc.structure.PaperTwoLink`.
    """

    motions: tuple[BasisMotion, ...]
    structure: Structure = field(default_factory=PaperTwoLink)

    def __post_init__(self) -> None:
        motions = tuple(self.motions)
        object.__setattr__(self, "motions", motions)
        if not motions:
            raise BmcError("basis set: expected at least one motion, got none")
        names = [b.motion.name for b in motions]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise BmcError(f"basis set: motion names must be unique, {sorted(dup)} repeat")
        first = motions[0].motion.primitive
        for b in motions:
            role = f"basis motion {b.motion.name!r}"
            if b.motion.primitive != first:
                raise BmcError(
                    f"{role}: every basis motion must share one primitive, got {b.motion.primitive}"
                )
            if b.motion.n_joints != self.structure.n_joints:
                raise BmcError(
                    f"{role}: has {b.motion.n_joints} joints, the {self.structure.kind} structure "
                    f"{self.structure.n_joints}"
                )
            self.structure.check_motion(b.motion, role)

    @property
    def primitive(self) -> Primitive:
        """The shared primitive.

        Returns
        -------
        Primitive
        """
        return self.motions[0].motion.primitive


@dataclass(frozen=True, eq=False)
class ErrorModel:
    """How errors of the basis torques reach ``p(t)``: what a predicted band is built from.

    Parameters
    ----------
    sensitivity : numpy.ndarray, shape (N, n_unknowns, n_rows)
        ``∂p(t) / ∂tau_BM(t)`` at each grid instant (``B(t)^+`` for the plain solve of eq. 26).
    row_error : numpy.ndarray, shape (n_rows,)
        Estimated RMS error of each basis torque row, N·m (``BasisMotion.tau_error``; 0 where
        unknown).
    prior_sensitivity : numpy.ndarray, shape (N, n_unknowns, n_unknowns), optional
        ``∂p(t) / ∂c`` for robust composition's fitted constants ``c``.
    coefficient_covariance : numpy.ndarray, shape (n_unknowns, n_unknowns), optional
        Covariance of ``c`` for independent row errors of size ``row_error``.
    model_t : numpy.ndarray, shape (K,), optional
        Primitive times of ``model_error``, s.
    model_error : numpy.ndarray, shape (K, n_joints), optional
        RMS error of composition that the row errors do not explain, per joint, N·m: the excess
        of leave-one-motion-out residuals over their predicted size.
    form_misfit : numpy.ndarray, shape (N, n_unknowns), optional
        ``p(t) − Φ(t) c`` on the table's grid (robust composition): how far ``p`` departs from
        eq. (22)'s form with the fitted constants. Zero where the structure holds and the
        torques are exact; a structure error (a rotor inertia the structure lacks) shows in it
        as the part of ``p`` no constant of eq. (22) explains.
    """

    sensitivity: np.ndarray
    row_error: np.ndarray
    prior_sensitivity: np.ndarray | None = None
    coefficient_covariance: np.ndarray | None = None
    model_t: np.ndarray | None = None
    model_error: np.ndarray | None = None
    form_misfit: np.ndarray | None = None


def row_errors(basis: BasisSet) -> np.ndarray:
    """Each basis torque row's estimated error, N·m: ``tau_error`` stacked, 0 where unknown.

    Parameters
    ----------
    basis : BasisSet
        The basis set.

    Returns
    -------
    numpy.ndarray, shape (n_motions n_joints,)
    """
    return np.concatenate(
        [np.zeros(b.motion.n_joints) if b.tau_error is None else b.tau_error for b in basis.motions]
    )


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
    """

    structure: Structure
    primitive: Primitive
    t: np.ndarray
    series: np.ndarray
    condition: np.ndarray
    errors: ErrorModel | None = None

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

    @classmethod
    def from_p(
        cls,
        structure: Structure,
        primitive: Primitive,
        t,
        p,
        condition,
        errors: ErrorModel | None = None,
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

        Returns
        -------
        PTable
        """
        integral = cumulative_simpson(p, x=t, axis=0, initial=0.0)
        return cls(structure, primitive, t, np.hstack((p, integral)), condition, errors)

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
        Primitive time of each sample, s.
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


@numba.njit(cache=True, fastmath=True)
def _eq27(index, weight, series, stacked):  # pragma: no cover - compiled
    """Eq. (27) at each sample: ``[N1 | N2] [p; ∫p]``, the series interpolated by a stencil."""
    size, nj, nc = stacked.shape
    tau = np.empty((size, nj))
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
    return tau


def basis_system(basis: BasisSet, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (24) at primitive times ``t``: ``B(t)`` and ``tau_BM(t)`` with ``tau_BM = B p``.

    Parameters
    ----------
    basis : BasisSet
        Basis motions with torques; each must have ``N_x2 = 0`` (a linear time scale under the
        paper's structure) so that eq. (24) holds instant by instant.
    t : numpy.ndarray, shape (N,)
        Primitive times, s.

    Returns
    -------
    b : numpy.ndarray, shape (N, n_motions n_joints, n_unknowns)
        The rows ``N_i1(t)`` of every basis motion, stacked (eq. 25).
    y : numpy.ndarray, shape (N, n_motions n_joints)
        The basis torques at the real times ``r_i(t)``, N·m, stacked alike.
    """
    structure = basis.structure
    blocks, torques = [], []
    for b in basis.motions:
        n1, n2 = structure.regressors(b.motion, t)
        if np.any(n2 != 0.0):
            raise BmcError(
                f"basis motion {b.motion.name!r}: its N_x2 is not zero (a nonlinear time scale "
                f"under the {structure.kind} structure); eq. (24) needs beta = 0 for basis motions"
            )
        blocks.append(n1)
        torques.append(b.torque_at_primitive_time(t))
    return np.concatenate(blocks, axis=1), np.concatenate(torques, axis=1)


def check_conditioning(t: np.ndarray, condition: np.ndarray, max_condition: float = MAX_CONDITION):
    """Raise :class:`DegenerateBasisError` where ``cond B(t)`` exceeds ``max_condition``.

    Parameters
    ----------
    t : numpy.ndarray, shape (N,)
        Primitive times, s.
    condition : numpy.ndarray, shape (N,)
        ``cond B(t)``.
    max_condition : float, optional
        The limit (:data:`MAX_CONDITION`).

    Raises
    ------
    DegenerateBasisError
        Naming the worst primitive time and its condition number.
    """
    worst = int(np.argmax(condition))
    if not condition[worst] <= max_condition:
        raise DegenerateBasisError(
            f"basis set: B(t) degenerates at primitive time t = {t[worst]:.6g} s "
            f"(condition number {condition[worst]:.3g} > limit {max_condition:.3g}); "
            "choose basis motions that differ more"
        )


def p_table(
    basis: BasisSet,
    samples: int = DEFAULT_GRID_SAMPLES,
    max_condition: float = MAX_CONDITION,
) -> PTable:
    """Solve eq. (26), ``p(t) = B(t)^-1 tau_BM(t)``, on a uniform primitive grid.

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
    if not (isinstance(samples, int) and samples >= 3):
        raise BmcError(f"samples: expected an integer >= 3, got {samples!r}")
    rows = len(basis.motions) * structure.n_joints
    if rows < structure.n_unknowns:
        raise DegenerateBasisError(
            f"basis set: {len(basis.motions)} motions give {rows} equations per instant for "
            f"{structure.n_unknowns} unknowns of the {structure.kind} structure; add basis motions"
        )
    t = np.linspace(0.0, basis.primitive.duration, samples)
    p, pinv, cond = _solve(*basis_system(basis, t))
    check_conditioning(t, cond, max_condition)
    errors = ErrorModel(pinv, row_errors(basis))
    return PTable.from_p(structure, basis.primitive, t, p, cond, errors)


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


def compose(table: PTable, target: Motion, rate: float = 1000.0) -> Composition:
    """Compose the target's feedforward torque by eq. (27) on its real-time grid at ``rate``.

    Parameters
    ----------
    table : PTable
        From :func:`p_table`.
    target : Motion
        A motion of the table's class, with the table's primitive.
    rate : float, optional
        Output sample rate, Hz (the control rate).

    Returns
    -------
    Composition

    Raises
    ------
    OutsideClassError
        If the target is not composable from this table.
    """
    _check_target(table, target)
    real = real_time_grid(target.duration, rate)
    prim = target.primitive_time(real)
    at = stencil(table.t, prim)
    tau = _eq27(at.index, at.weight, table.series, table.structure.stacked_regressors(target, prim))
    return Composition(target, real, prim, tau, at(table.condition))


def compose_many(
    table: PTable, targets: Sequence[Motion], rate: float = 1000.0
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
    rate : float, optional
        Output sample rate, Hz.

    Returns
    -------
    list of Composition
        One per target, in order.
    """
    return [compose(table, target, rate) for target in targets]
