"""Basis sets (eq. 24): basis motions with their torques, the stacked system ``B(t)``, and
its conditioning limits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from bmc.errors import BmcError, DegenerateBasisError
from bmc.motion.limits import JointLimits
from bmc.motion.motion import Motion
from bmc.motion.primitive import Primitive
from bmc.numerics.blas import chunk_instants, parallel_map
from bmc.numerics.interp import stencil
from bmc.structure import PaperTwoLink, Structure
from bmc.validation import finite_array, integer, number, per_joint

__all__ = [
    "DEFAULT_GRID_SAMPLES",
    "MAX_CONDITION",
    "MAX_TORQUE_NM",
    "MIN_RECORD_RATE_HZ",
    "PATH_TOLERANCE_RAD",
    "BasisMotion",
    "BasisSet",
    "Coverage",
    "ErrorModel",
    "basis_coverage",
    "basis_system",
    "beyond_basis",
    "beyond_motions",
    "check_conditioning",
    "fit_friction",
    "friction_system",
    "row_errors",
    "sampled_speeds",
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

#: Slowest sample rate of a basis record, Hz (its largest step at most ``1 / 50`` s). Records are
#: interpolated by cubic stencils, whose error falls as the fourth power of the step: exact
#: torques of Table I sampled at 10, 50, 100 Hz compose Table II to 8e-3, 2.5e-5, 1.2e-6 of
#: peak. At 50 Hz that is 40 times below the ~1e-3 of a learned torque's own error.
MIN_RECORD_RATE_HZ = 50.0

#: Largest torque magnitude a record may hold, N·m: ten times the largest joint torques of
#: industrial arms (~1e4 N·m at the base of a 2-tonne payload robot); beyond it the value is a
#: typo or a unit error, and its square would overflow the solves of eq. (26).
MAX_TORQUE_NM = 1e5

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
        step = float(np.max(np.diff(t)))
        if step > 1.0 / MIN_RECORD_RATE_HZ * (1.0 + 1e-9):
            i = int(np.argmax(np.diff(t))) + 1
            raise BmcError(
                f"{label}: t_s steps by {step:.6g} s at row {i} ({1.0 / step:.3g} Hz); expected "
                f"records at {MIN_RECORD_RATE_HZ:g} Hz or faster (steps <= "
                f"{1.0 / MIN_RECORD_RATE_HZ:g} s) for composition's interpolation"
            )
        tau = finite_array(f"{label}: tau", self.tau, (t.size, self.motion.n_joints))
        if np.max(np.abs(tau)) > MAX_TORQUE_NM:
            row, joint = np.unravel_index(int(np.argmax(np.abs(tau))), tau.shape)
            raise BmcError(
                f"{label}: tau{joint + 1}_Nm = {tau[row, joint]:.6g} at t = {t[row]:.6g} s; "
                f"expected |torque| <= {MAX_TORQUE_NM:g} N·m"
            )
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

    def torque_at_primitive_time(
        self, t: np.ndarray, *, hold_rate_hz: float | None = None
    ) -> np.ndarray:
        """The recorded torque at the real times ``r(t)`` of primitive times ``t``.

        Cubic interpolation of interior samples; the first and last samples are the torque at rest,
        where Coulomb friction steps, and are used only at ``t = 0`` and ``t = T`` (see
        :mod:`bmc.numerics.interp`).

        A record held at rate ``f`` (sample ``k`` held over ``[t_k, t_k + 1/f)``) is the torque
        that works when held: sample ``k`` stands for the continuous torque at ``t_k + 1/(2f)``
        (where a held torque acts, :func:`bmc.numerics.interp.mid_period`), a shift in real time.
        Its first sample is then a torque in motion, interpolated as an interior sample (the
        motion's torque extrapolated for ``r(t) < 1/(2f)``); its last, held after the motion, is
        the torque at rest and is used only at ``t = T``.

        Parameters
        ----------
        t : numpy.ndarray, shape (N,)
            Primitive times, s.
        hold_rate_hz : float, optional
            The rate the record was held at, Hz; ``None``: its samples are instantaneous torques.

        Returns
        -------
        numpy.ndarray, shape (N, n_joints)
            N·m.
        """
        t = np.asarray(t, dtype=float)
        real = self.motion.time_scale.derivatives(t)[0]
        if hold_rate_hz is None:
            return stencil(self.t, real)(self.tau)
        # Sample k acts at t_k + 1/(2f). The first is a torque in motion: a pseudo-sample a period
        # before it (never used, the stencil keeps off end samples) makes it interior, so that
        # r(t) < 1/(2f) extrapolates the motion's torque from the first samples. The last, held
        # after the motion, is the torque at rest: at t = T (a query at an end takes it).
        acts = np.concatenate(([self.t[0] - 0.5 / hold_rate_hz], self.t + 0.5 / hold_rate_hz))
        real = np.where(t >= self.motion.primitive.duration, acts[-1], real)
        return stencil(acts, real)(np.vstack((self.tau[:1], self.tau)))


@dataclass(frozen=True, eq=False)
class BasisSet:
    """Basis motions that share one primitive, with the structure they are composed under.

    Parameters
    ----------
    motions : sequence of BasisMotion
        At least enough motions to determine ``p(t)``; names must be unique.
    structure : Structure, optional
        Defaults to :class:`~bmc.structure.PaperTwoLink`.
    hold_rate_hz : float, optional
        The control rate the records were held at, Hz, > 0 (each torque sample held over one
        period, as ILC learns it): sample ``k`` is then the torque that works when held over
        ``[t_k, t_k + 1/f)`` and stands for the continuous torque at ``t_k + 1/(2f)``
        (:meth:`BasisMotion.torque_at_primitive_time`); the p-table says so and composition
        gives held torques too (:func:`bmc.compose.compose`). ``None`` (the default): samples are
        instantaneous torques.
    torque_limit_nm : array_like, shape (n_joints,), optional
        The largest torque each joint's drive gives, N·m, > 0: what a composed torque (plus
        its band) must stay within (``bmc check --program``, :mod:`bmc.retime`).
    joint_limits : JointLimits, optional
        The arm's joint range: the basis motions stay within it, and so must the targets and
        programs composed from the set (``bmc compose``, ``bmc check``, ``bmc retime``).
    """

    motions: tuple[BasisMotion, ...]
    structure: Structure = field(default_factory=PaperTwoLink)
    hold_rate_hz: float | None = None
    torque_limit_nm: np.ndarray | None = None
    joint_limits: JointLimits | None = None

    def __post_init__(self) -> None:
        motions = tuple(self.motions)
        object.__setattr__(self, "motions", motions)
        if self.hold_rate_hz is not None:
            rate = number("basis set: hold_rate_hz", self.hold_rate_hz, low=0.0, low_open=True,
                          unit="Hz")  # fmt: skip
            object.__setattr__(self, "hold_rate_hz", rate)
        if self.torque_limit_nm is not None:
            limit = per_joint(
                "basis set: torque_limit_nm", self.torque_limit_nm, self.structure.n_joints
            )
            object.__setattr__(self, "torque_limit_nm", limit)
        limits = self.joint_limits
        if limits is not None and not isinstance(limits, JointLimits):
            raise BmcError(f"basis set: joint_limits: expected JointLimits, got {limits!r:.60}")
        if limits is not None and limits.n_joints != self.structure.n_joints:
            raise BmcError(
                f"basis set: joint_limits: expected {self.structure.n_joints} joints (the "
                f"structure's), got {limits.n_joints}"
            )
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
            if limits is not None:  # a range its own motions leave is a wrong range
                limits.check(b.motion, role)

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


def basis_system(
    basis: BasisSet, t: np.ndarray, *, workers: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (24) at primitive times ``t``: ``B(t)`` and ``tau_BM(t)`` with ``tau_BM = B p``.

    Parameters
    ----------
    basis : BasisSet
        Basis motions with torques; each must have ``N_x2 = 0`` (a linear time scale under the
        paper's structure) so that eq. (24) holds instant by instant.
    t : numpy.ndarray, shape (N,)
        Primitive times, s.
    workers : int, optional
        Threads the motions' regressors are evaluated on.

    Returns
    -------
    b : numpy.ndarray, shape (N, n_motions n_joints, n_unknowns)
        The rows ``N_i1(t)`` of every basis motion, stacked (eq. 25).
    y : numpy.ndarray, shape (N, n_motions n_joints)
        The basis torques at the real times ``r_i(t)``, N·m, stacked alike (records held at
        ``basis.hold_rate_hz`` shifted by half a period in real time).
    """
    structure = basis.structure
    t = np.asarray(t, dtype=float)
    nj, nu = structure.n_joints, structure.n_unknowns
    b_all = np.empty((t.size, len(basis.motions) * nj, nu))
    y_all = np.empty((t.size, len(basis.motions) * nj))
    # A chunk of instants at a time: the stacked regressors' temporaries stay small and reused.
    chunk = chunk_instants(nj * 2 * nu * 8)

    def rows(i: int) -> None:
        b, sl = basis.motions[i], slice(i * nj, (i + 1) * nj)
        for k in range(0, t.size, chunk):
            n1, n2 = structure.regressors(b.motion, t[k : k + chunk])
            if np.any(n2 != 0.0):
                raise BmcError(
                    f"basis motion {b.motion.name!r}: its N_x2 is not zero (a nonlinear time "
                    f"scale under the {structure.kind} structure); eq. (24) needs beta = 0 for "
                    "basis motions"
                )
            b_all[k : k + chunk, sl] = n1
        y_all[:, sl] = b.torque_at_primitive_time(t, hold_rate_hz=basis.hold_rate_hz)

    parallel_map(rows, range(len(basis.motions)), workers=workers)
    return b_all, y_all


def friction_system(basis: BasisSet, t: np.ndarray) -> np.ndarray:
    """The friction columns ``F_i(t)`` of every basis motion, stacked as ``B(t)`` (eq. 25).

    Parameters
    ----------
    basis : BasisSet
        A basis set whose structure has a friction dictionary.
    t : numpy.ndarray, shape (N,)
        Primitive times, s.

    Returns
    -------
    numpy.ndarray, shape (N, n_motions n_joints, n_joints n_functions)
    """
    friction = basis.structure.friction
    return np.concatenate([friction.columns(b.motion, t) for b in basis.motions], axis=1)


def fit_friction(b: np.ndarray, y: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, int]:
    """The friction constants ``θ`` of ``tau_BM(t) = B(t) p(t) + F(t) θ`` at every instant.

    ``p(t)`` is free at each instant and ``θ`` is shared by all: for any ``θ`` the best ``p(t)``
    is ``B(t)^+ (tau_BM − F θ)``, which leaves the residual ``(I − B B^+)(tau_BM − F θ)``.
    ``θ`` minimises its sum of squares over all instants: only the equations beyond those that
    determine ``p(t)`` (rows beyond its unknowns) tell friction apart. Directions of ``θ`` the
    basis does not sample (a speed no basis motion passes through) get the minimum norm.

    Parameters
    ----------
    b : numpy.ndarray, shape (N, n_rows, n_unknowns)
        ``B(t)`` (eq. 25).
    y : numpy.ndarray, shape (N, n_rows)
        ``tau_BM(t)``, N·m.
    f : numpy.ndarray, shape (N, n_rows, n_constants)
        ``F(t)`` (:func:`friction_system`).

    Returns
    -------
    theta : numpy.ndarray, shape (n_constants,)
        N·m.
    rank : int
        How many combinations of ``θ`` the basis determines (the identifiable set's size).

    Raises
    ------
    DegenerateBasisError
        If ``B(t)`` has no more rows than unknowns anywhere: then ``p(t)`` absorbs any friction.
    """
    u, s, _ = np.linalg.svd(b, full_matrices=False)
    # Directions of B's range, numerically: singular values above rounding of the largest.
    kept = s > s[:, :1] * (max(b.shape[1:]) * np.finfo(float).eps)
    u = u * kept[:, None, :]
    if not np.any(b.shape[1] - kept.sum(axis=1) > 0):
        raise DegenerateBasisError(
            f"basis set: friction columns need more equations than unknowns at some instant; "
            f"the basis gives {b.shape[1]} for {b.shape[2]} unknowns of p(t); add basis motions"
        )

    def residual(a):
        return a - u @ (np.swapaxes(u, 1, 2) @ a)

    lhs = residual(f).reshape(-1, f.shape[2])
    rhs = residual(y[:, :, None]).reshape(-1)
    # 1e-10: the dictionary's functions overlap (condition ~1e3 on the default speeds); below
    # this a direction is rounding, and the minimum-norm solution leaves it out.
    theta, _, rank, _ = np.linalg.lstsq(lhs, rhs, rcond=1e-10)
    return theta, int(rank)


def sampled_speeds(motions: Sequence[Motion], *, samples: int = 401) -> np.ndarray:
    """The largest joint speed ``|q̇_j|`` each joint reaches over ``motions``, rad/s.

    Friction columns are fitted where the basis motions move; a target whose joints go faster
    leaves that range, where the fitted friction law is an extrapolation. Every motion of the
    class starts and ends at rest, so the range is ``[0, max]`` per joint.

    Parameters
    ----------
    motions : sequence of Motion
        Motions sharing one primitive.
    samples : int, optional
        Primitive times on ``[0, T]``; 401 (5 ms for ``T = 2 s``) finds a smooth peak to ~1e-5.

    Returns
    -------
    numpy.ndarray, shape (n_joints,)
    """
    motions = list(motions)
    t = np.linspace(0.0, motions[0].primitive.duration, samples)
    return np.max([np.abs(m.at_primitive_time(t).qd).max(axis=0) for m in motions], axis=0)


def beyond_basis(basis: BasisSet, target: Motion) -> list[tuple[str, float]]:
    """Where ``target`` leaves what the basis motions sample: each joint's scale and speed.

    Composition is exact for any motion of the class when the structure and the torques are,
    but learned torques and friction columns carry what the basis motions sampled: a target
    that moves a joint farther or faster extrapolates them (a target in degrees typed as scales
    goes ~57 times beyond). Joint postures are not compared: the structure's ``N_x`` carries
    them exactly, and ``p(t)`` does not depend on them.

    Parameters
    ----------
    basis : BasisSet
        The basis set.
    target : Motion
        A motion of its class.

    Returns
    -------
    list of (str, float)
        One line and its factor (target over basis, > 1) per joint and quantity beyond the
        basis, largest factor first; empty when the target stays within.
    """
    return beyond_motions([b.motion for b in basis.motions], target)


def beyond_motions(motions: Sequence[Motion], target: Motion) -> list[tuple[str, float]]:
    """:func:`beyond_basis` from the basis motions alone (a saved table keeps no torques).

    Parameters
    ----------
    motions : sequence of Motion
        The basis motions.
    target : Motion
        A motion of their class.

    Returns
    -------
    list of (str, float)
        As :func:`beyond_basis`.
    """
    found = []
    quantities = (
        ("|scale|", "", np.max([np.abs(m.scales) for m in motions], axis=0), np.abs(target.scales)),
        ("speed", " rad/s", sampled_speeds(motions), sampled_speeds([target])),
    )
    for what, unit, have, need in quantities:
        for j, (h, n) in enumerate(zip(have, need, strict=True), start=1):
            # 1e-9 relative: a target on a basis motion's own path reaches it to rounding.
            if n > h * (1.0 + 1e-9):
                factor = n / h if h > 0 else np.inf
                found.append(
                    (
                        f"joint {j} {what} {n:.4g}{unit} is {factor:.3g}x the largest the basis "
                        f"samples ({h:.4g}{unit})",
                        float(factor),
                    )
                )
    return sorted(found, key=lambda item: -item[1])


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


@dataclass(frozen=True, eq=False)
class Coverage:
    """Whether basis motions determine ``p(t)`` over ``[0, T]`` (from :func:`basis_coverage`).

    Parameters
    ----------
    n_unknowns : int
        Entries of ``p(t)``.
    required_motions : int
        ``ceil(n_unknowns / n_joints)``.
    n_motions : int
        Basis motions given.
    t : numpy.ndarray, shape (N,)
        Primitive times checked, s.
    condition : numpy.ndarray, shape (N,)
        ``cond B(t)`` (2-norm; ``inf`` where singular or with too few rows).
    suffices : bool
        Whether every ``cond B(t)`` is at most the limit and every motion's ``N_x2`` vanishes.
    message : str
        One line that says why (or why not).
    """

    n_unknowns: int
    required_motions: int
    n_motions: int
    t: np.ndarray
    condition: np.ndarray
    suffices: bool
    message: str


def basis_coverage(
    structure: Structure,
    motions: Sequence[Motion],
    *,
    samples: int = 201,
    max_condition: float | None = None,
) -> Coverage:
    """Whether ``motions`` suffice as a basis set for ``structure`` over ``[0, T]``.

    Only the motions are needed, not their torques: ``B(t)`` of eq. (25) stacks their ``N_x1``.
    They suffice when there are at least ``ceil(n_unknowns / n_joints)`` of them, each has a
    linear time scale (``N_x2 = 0``, so that eq. 24 holds instant by instant), and
    ``cond B(t) <= max_condition`` on a uniform grid of ``samples`` primitive times.

    Parameters
    ----------
    structure : Structure
        Any structure.
    motions : sequence of Motion
        Candidate basis motions sharing one primitive.
    samples : int, optional
        Grid samples on ``[0, T]``. ``B(t)`` is smooth; 201 (10 ms for ``T = 2 s``) finds its
        worst condition to within a few per cent.
    max_condition : float, optional
        The limit; default :data:`bmc.compose.MAX_CONDITION`.

    Returns
    -------
    Coverage
    """
    if max_condition is None:
        max_condition = MAX_CONDITION
    motions = list(motions)
    if not motions:
        raise BmcError("basis_coverage: motions: expected at least one motion, got none")
    samples = integer("basis_coverage: samples", samples, low=2)
    nu = structure.n_unknowns
    required = structure.required_motions()
    t = np.linspace(0.0, motions[0].primitive.duration, samples)
    blocks = []
    nonlinear = []
    for m in motions:
        structure.check_motion(m, f"basis motion {m.name!r}")
        n1, n2 = structure.regressors(m, t)
        if np.any(n2 != 0.0):
            nonlinear.append(m.name)
        blocks.append(n1)
    b = np.concatenate(blocks, axis=1)
    if b.shape[1] < nu:
        cond = np.full(t.size, np.inf)
    else:
        sv = np.linalg.svd(b, compute_uv=False)
        with np.errstate(divide="ignore", invalid="ignore"):
            cond = sv[:, 0] / sv[:, -1]
        cond = np.where(np.isfinite(cond), cond, np.inf)
    worst = int(np.argmax(cond))
    if len(motions) < required:
        ok, msg = False, f"{len(motions)} motions for {nu} unknowns; needs at least {required}"
    elif nonlinear:
        ok, msg = False, f"basis motions {nonlinear} have nonlinear time scales (N_x2 != 0)"
    elif not cond[worst] <= max_condition:
        ok, msg = (
            False,
            f"B(t) degenerates at t = {t[worst]:.4g} s (condition {cond[worst]:.3g} > "
            f"{max_condition:.3g})",
        )
    else:
        ok = True
        msg = (
            f"{len(motions)} motions (at least {required} needed) give cond B(t) at most "
            f"{cond[worst]:.4g} (t = {t[worst]:.4g} s)"
        )
    return Coverage(nu, required, len(motions), t, cond, ok, msg)
