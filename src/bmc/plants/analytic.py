"""The analytic two-joint plant of eq. (1), simulated trial by trial in a numba-compiled loop.

The arm (:class:`~bmc.plants.two_link.TwoLinkArm`) gives ``H(q)``, the gyroscopic terms and the
friction constants; :class:`PlantConditions` switches on what the paper's structure (eq. 5) leaves
out: Stribeck friction, a trial-to-trial friction drift (the poorly reproducible ``ξ`` of eq. 1),
encoder quantisation, velocity noise and torque saturation. Joint 2's rotor inertia, the fifth
departure, is a property of the arm (``TwoLinkArm.joint2_rotor``) because the arm's own
``mass_matrix`` and ``inverse_dynamics`` must include it; it lives there only.

Friction model, per joint, with ``v`` the joint velocity::

    f(v) = d v + (ρ + (ρ_s - ρ) exp(-(v / v_s)²)) tanh(v / ε)

``ρ_s = ρ`` without Stribeck friction. ``tanh(v/ε)`` regularises ``sgn(v)`` with the velocity scale
``ε = COULOMB_VELOCITY_SCALE = 2e-3 rad/s``. An exact stick is a complementarity problem between the
two coupled joints whose events a fixed-step integrator would step across, losing its order; the
smooth law keeps RK4's fourth order. Its price: a resting arm under a torque below break-away creeps
at ``ε atanh(|τ|/ρ)`` (2.9 mrad/s at 90 % of ``ρ``), and it differs from the ``ρ sgn(v)`` of
:meth:`TwoLinkArm.inverse_dynamics` by at most ``2ρ exp(-2|v|/ε)``: below 1.2e-8 N·m wherever
``|v| >= 0.02 rad/s`` (on the paper's motions, all but the first and last ~4 % of the time).
:meth:`AnalyticPlant.inverse_dynamics` and the oracle use the plant's own law. The stiffness near
rest, ``∂f/∂v ≈ ρ/ε``, bounds the RK4 substep; :class:`AnalyticPlant` checks the bound. With
``ε = 2e-3 rad/s`` three substeps at 1 kHz keep ``h λ <= 2.0`` (limit 2.5) in every demonstration
condition, and three substeps keep a 2.5 s trial well inside its 1 ms budget.

Integration is classical RK4 with ``substeps`` steps per control period, the torque held over the
period (so each RK4 step sees a smooth right-hand side). The measurement is
:func:`bmc.plants.measure.measure`, shared with the MuJoCo plant: measured angles are rounded to the
encoder count ``δ = 2π / counts``; measured velocities get white Gaussian noise and are rounded to
``δ / dt``, the resolution of a velocity counted by the same encoder over one control period.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bmc.control import HybridController, feedback_law, saturate
from bmc.errors import BmcError
from bmc.numerics.compiled import njit
from bmc.plants.base import OracleFromInverseDynamics, trial_arguments
from bmc.plants.conditions import DEMO_CONDITIONS
from bmc.plants.measure import drift_factors, measure, velocity_noise
from bmc.plants.two_link import TwoLinkArm
from bmc.trial import Reference, TrialLog, check_trial
from bmc.validation import number, per_joint, set_fields

__all__ = [
    "COULOMB_VELOCITY_SCALE",
    "DEMO_CONDITIONS",
    "AnalyticPlant",
    "PlantConditions",
    "demo_plant",
]

COULOMB_VELOCITY_SCALE = 2e-3
"""``ε`` of the ``tanh(v/ε)`` regularisation of ``sgn(v)``, rad/s (see the module notes)."""

# RK4's stability interval on the negative real axis ends at -2.785; keep a margin so a trial near
# rest (where friction is stiffest) is damped correctly, not merely stable.
_RK4_STIFFNESS_LIMIT = 2.5
# The drift factor exp(σ z) is bounded by this many standard deviations in the stiffness check.
_DRIFT_SIGMAS = 5.0

# Indices into the parameter vector the compiled loop takes.
_A11, _A22, _A, _ROTOR2, _D1, _D2, _RHO1, _RHO2, _EX1, _EX2, _IVS, _IEPS = range(12)


# ---------------------------------------------------------------------------------------------
# Compiled core: friction, forward dynamics of eq. (1), the trial loop (which measures with
# bmc.plants.measure.measure). Kept to a few small functions because each compiled function costs
# start-up time.
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def _friction(v, d, rho, excess, inv_vs, inv_eps):
    """Joint friction ``d v + (ρ + excess·exp(-(v/v_s)²)) tanh(v/ε)``, N·m (module notes).

    Takes ``1/v_s`` and ``1/ε`` because a multiplication is shorter than a division on the
    dependency chain of the RK4 stages.
    """
    x = v * inv_eps
    # tanh(x) rounds to ±1 in double precision for |x| > 19.1; skipping it there saves most calls.
    if x > 19.1:
        s = 1.0
    elif x < -19.1:
        s = -1.0
    else:
        s = np.tanh(x)
    f = d * v + rho * s
    if excess != 0.0:
        x = v * inv_vs
        # Beyond (v/v_s)² = 40 the term is below 1e-17·excess, under the rounding of f: skip exp.
        if x * x < 40.0:
            f = f + excess * np.exp(-x * x) * s
    return f


# The same law on arrays, for the numpy-level models (the oracle): one formula, two callers.
_friction_array = np.vectorize(_friction.py_func, otypes=[float])


@njit(cache=True)
def _accel(c2, s2, v1, v2, u1, u2, p):
    """Joint accelerations of eq. (1) at ``cos q2 = c2``, ``sin q2 = s2``, rad/s².

    ``ξ`` enters through the friction constants of ``p`` (scaled by the trial's drift).
    """
    a = p[_A]
    h11 = p[_A11] + 2.0 * a * c2
    h12 = p[_A22] + a * c2
    h22 = p[_A22] + p[_ROTOR2]
    f1 = _friction(v1, p[_D1], p[_RHO1], p[_EX1], p[_IVS], p[_IEPS])
    f2 = _friction(v2, p[_D2], p[_RHO2], p[_EX2], p[_IVS], p[_IEPS])
    r1 = u1 + a * s2 * (2.0 * v1 * v2 + v2 * v2) - f1
    r2 = u2 - a * s2 * v1 * v1 - f2
    inv_det = 1.0 / (h11 * h22 - h12 * h12)
    return (h22 * r1 - h12 * r2) * inv_det, (h11 * r2 - h12 * r1) * inv_det


@njit(cache=True)
def _turn(c, s, d):
    """``(cos(x + d), sin(x + d))`` from ``c = cos x``, ``s = sin x``.

    sin and cos are half the cost of a right-hand side, and the RK4 stages move ``q2`` by tiny
    angles, so the loop takes them exactly once per control period and turns them by the stage
    offsets. For ``|d| <= 0.02`` rad the Taylor polynomials below are exact to double precision
    (next terms ``d⁹/9! < 2e-21``, ``d¹⁰/10! < 3e-24``); larger offsets use ``np.cos``/``np.sin``.
    """
    if abs(d) <= 0.02:
        d2 = d * d
        cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0 - d2 * (1.0 / 40320.0))))
        sd = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0))))
    else:
        cd = np.cos(d)
        sd = np.sin(d)
    return c * cd - s * sd, s * cd + c * sd


@njit(cache=True)
def _trial_loop(
    q0,
    qd0,
    ff,
    qr,
    qdr,
    kv,
    kp,
    ctrl_limit,
    act_limit,
    p,
    substeps,
    dt,
    q_step,
    v_step,
    noise,
    q_m,
    qd_m,
    q_t,
    qd_t,
    torque,
    fb,
):
    """Run one trial in place; return the first sample index whose state is not finite, or -1."""
    n = ff.shape[0]
    h = dt / substeps
    hh = 0.5 * h
    h6 = h / 6.0
    x1, x2, v1, v2 = q0[0], q0[1], qd0[0], qd0[1]
    u = np.empty(2)
    for k in range(n):
        q_t[k, 0], q_t[k, 1], qd_t[k, 0], qd_t[k, 1] = x1, x2, v1, v2
        for j in range(2):
            qm, vm = measure(q_t[k, j], qd_t[k, j], noise[k, j], q_step, v_step)
            q_m[k, j] = qm
            qd_m[k, j] = vm
            fb[k, j] = feedback_law(kv[j], kp[j], qm - qr[k, j], vm - qdr[k, j])
            u[j] = saturate(saturate(ff[k, j] + fb[k, j], ctrl_limit[j]), act_limit[j])
            torque[k, j] = u[j]
        if k == n - 1:
            break  # the last torque is logged; no state after the trial is needed
        u1, u2 = u[0], u[1]
        # Exact once per period; _turn carries it through the substeps (rounding ~1e-16 each).
        cx, sx = np.cos(x2), np.sin(x2)
        for _ in range(substeps):
            # RK4 on the first-order form (q, q̇): y, z, w are the stage velocities, a and b the
            # stage accelerations of joints 1 and 2.
            a1, b1 = _accel(cx, sx, v1, v2, u1, u2, p)
            y1, y2 = v1 + hh * a1, v2 + hh * b1
            c, s = _turn(cx, sx, hh * v2)
            a2, b2 = _accel(c, s, y1, y2, u1, u2, p)
            z1, z2 = v1 + hh * a2, v2 + hh * b2
            c, s = _turn(cx, sx, hh * y2)
            a3, b3 = _accel(c, s, z1, z2, u1, u2, p)
            w1, w2 = v1 + h * a3, v2 + h * b3
            c, s = _turn(cx, sx, h * z2)
            a4, b4 = _accel(c, s, w1, w2, u1, u2, p)
            dx2 = h6 * (v2 + 2.0 * (y2 + z2) + w2)
            x1 += h6 * (v1 + 2.0 * (y1 + z1) + w1)
            x2 += dx2
            cx, sx = _turn(cx, sx, dx2)
            v1 += h6 * (a1 + 2.0 * (a2 + a3) + a4)
            v2 += h6 * (b1 + 2.0 * (b2 + b3) + b4)
        if not (np.isfinite(x1) and np.isfinite(x2) and np.isfinite(v1) and np.isfinite(v2)):
            return k + 1
    return -1


# ---------------------------------------------------------------------------------------------
# Conditions and the plant.
# ---------------------------------------------------------------------------------------------


def _check_bool(name: str, value) -> None:
    if not isinstance(value, bool | np.bool_):
        raise BmcError(f"PlantConditions.{name}: expected True or False, got {value!r}")


@dataclass(frozen=True, eq=False)
class PlantConditions:
    """Departures of the simulated arm from the paper's structure (eq. 5); all off by default.

    With every switch off this is the *paper-structure* condition: the plant's dynamics are eq. (5)
    exactly, up to the ``tanh`` regularisation of ``sgn`` (module notes). Joint 2's rotor inertia is
    switched on the arm, ``TwoLinkArm(joint2_rotor=True)``.

    Parameters
    ----------
    stribeck : bool
        Stribeck friction: Coulomb friction rises to ``static_ratio·ρ`` at low speed,
        ``ρ + (ρ_s - ρ) exp(-(v/v_s)²)``, the friction the paper blames for its oscillation below
        0.25 rad/s (Section V).
    static_ratio : float
        ``ρ_s / ρ``, >= 1. Default 1.4: break-away friction 20–50 % above Coulomb friction is the
        usual range for geared joints (Armstrong-Hélouvy 1991); 1.4 sits in it.
    stribeck_velocity : float
        ``v_s``, rad/s, > 0. Default 0.1 rad/s: the excess is 2 % of its peak at 0.2 rad/s and 0.2 %
        at 0.25 rad/s, so it acts in the paper's low-speed band below 0.25 rad/s and not beyond.
    drift : bool
        Trial-to-trial friction drift, the poorly reproducible ``ξ`` of eq. (1): in trial ``i`` each
        joint's viscous and Coulomb (and static) friction are scaled by independent factors
        ``exp(σ z)``, ``z ~ N(0, 1)`` drawn from ``(seed, i)``, constant over the trial.
    drift_std : float
        ``σ``, in [0, 0.5]. Default 0.02: "a few percent", the trial-to-trial scatter of joint
        friction at a steady working temperature, small as the paper says (a warm-up, which changes
        friction by tens of percent, is not modelled). With the oracle feedforward the ``noise``
        condition leaves an RMS true velocity error of (1.9, 3.8)e-3 rad/s on the paper's Case 2
        (mean of 5 trials), against (0.5, 0.8)e-3 rad/s without drift.
    quantisation : bool
        Encoder quantisation of the measured angle (and the matching velocity resolution).
    encoder_counts : int
        Counts per output revolution, >= 4. Default ``2**20`` (6.0e-6 rad): a 20-bit output
        encoder, or a 2¹³-count motor encoder behind a ~128:1 harmonic drive. The measured velocity
        is rounded to ``2π / counts / dt`` (6.0e-3 rad/s at 1 kHz).
    velocity_noise : bool
        White Gaussian noise on the measured velocity.
    velocity_noise_std : float
        Its standard deviation, rad/s, >= 0. Default 1e-3 rad/s, so that with the 1 kHz rounding
        above the measured velocity's error has an RMS of 2.0e-3 rad/s, that of a 20-bit encoder
        counted over 1 ms; through the paper's low ``K_v`` it moves the true arm very little.
    saturation : bool
        Actuator torque saturation at ``±torque_limit``.
    torque_limit : array_like, shape (n_joints,)
        Saturation torque per joint, N·m, > 0; as many values as the plant has joints when
        ``saturation`` is on. Default ``(60, 20)`` for the two-joint arm: 2.5 and 2.1 times the
        largest oracle torque of the paper's Table I and II motions on the arm with joint 2's
        rotor and Stribeck friction (24.4 and 9.5 N·m), so saturation bites only on a bad
        feedforward.
    seed : int
        Seed of the drift and the noise, >= 0; the trial index is the second key.

    Raises
    ------
    BmcError
        If a field has the wrong type or lies outside its range.
    """

    stribeck: bool = False
    static_ratio: float = 1.4
    stribeck_velocity: float = 0.1
    drift: bool = False
    drift_std: float = 0.02
    quantisation: bool = False
    encoder_counts: int = 2**20
    velocity_noise: bool = False
    velocity_noise_std: float = 1e-3
    saturation: bool = False
    torque_limit: np.ndarray = (60.0, 20.0)
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("stribeck", "drift", "quantisation", "velocity_noise", "saturation"):
            _check_bool(name, getattr(self, name))
        number("PlantConditions.static_ratio", self.static_ratio, low=1.0)
        number("PlantConditions.stribeck_velocity", self.stribeck_velocity, low=0.0, low_open=True)
        number("PlantConditions.drift_std", self.drift_std, low=0.0, high=0.5)
        number("PlantConditions.velocity_noise_std", self.velocity_noise_std, low=0.0)
        for name, low in (("encoder_counts", 4), ("seed", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
                raise BmcError(
                    f"PlantConditions.{name}: expected an integer >= {low}, got {value!r}"
                )
            object.__setattr__(self, name, int(value))
        limit = per_joint("PlantConditions.torque_limit", self.torque_limit)
        set_fields(self, torque_limit=limit)

    def actuator_limit(self, n_joints: int) -> np.ndarray:
        """The actuators' symmetric torque limit for a plant of ``n_joints`` joints.

        Parameters
        ----------
        n_joints : int
            The plant's number of joints.

        Returns
        -------
        numpy.ndarray, shape (n_joints,)
            ``torque_limit`` when ``saturation`` is on, ``inf`` otherwise, N·m.

        Raises
        ------
        BmcError
            If saturation is on and ``torque_limit`` does not have ``n_joints`` values.
        """
        if not self.saturation:
            return np.full(n_joints, np.inf)
        if self.torque_limit.size != n_joints:
            raise BmcError(
                f"PlantConditions.torque_limit: expected {n_joints} values (one per joint of the "
                f"plant), got {self.torque_limit.size}"
            )
        return np.array(self.torque_limit)

    @classmethod
    def paper(cls, seed: int = 0) -> PlantConditions:
        """The paper-structure condition: every switch off.

        Parameters
        ----------
        seed : int
            Seed (unused while noise and drift are off; kept for symmetry).

        Returns
        -------
        PlantConditions
        """
        return cls(seed=seed)

    @classmethod
    def noise(cls, seed: int = 0) -> PlantConditions:
        """Sensor noise (quantisation and velocity noise) plus trial-to-trial friction drift.

        Parameters
        ----------
        seed : int
            Seed of the noise and drift.

        Returns
        -------
        PlantConditions
        """
        return cls(drift=True, quantisation=True, velocity_noise=True, seed=seed)

    @classmethod
    def stribeck_noise(cls, seed: int = 0) -> PlantConditions:
        """The ``noise`` condition plus Stribeck friction.

        Parameters
        ----------
        seed : int
            Seed of the noise and drift.

        Returns
        -------
        PlantConditions
        """
        return cls(stribeck=True, drift=True, quantisation=True, velocity_noise=True, seed=seed)

    @classmethod
    def friction(cls, seed: int = 0) -> PlantConditions:
        """Stribeck friction with encoder quantisation only: no velocity noise, no drift.

        What the paper's structure lacks shows here undisguised: no noise for a structure
        error to hide behind, and the quantised encoder of a real arm.

        Parameters
        ----------
        seed : int
            Seed (unused while noise and drift are off; kept for symmetry).

        Returns
        -------
        PlantConditions
        """
        return cls(stribeck=True, quantisation=True, seed=seed)

    @classmethod
    def realistic(cls, seed: int = 0) -> PlantConditions:
        """Every switch on (use it with ``TwoLinkArm(joint2_rotor=True)``).

        Parameters
        ----------
        seed : int
            Seed of the noise and drift.

        Returns
        -------
        PlantConditions
        """
        return cls(
            stribeck=True,
            drift=True,
            quantisation=True,
            velocity_noise=True,
            saturation=True,
            seed=seed,
        )


@dataclass(frozen=True, eq=False)
class AnalyticPlant(OracleFromInverseDynamics):
    """The two-joint arm of eq. (1) under the hybrid controller of eq. (2), one trial at a time.

    Implements :class:`bmc.trial.Plant`.

    Parameters
    ----------
    arm : TwoLinkArm
        The arm: inertia of eq. (4) (with joint 2's rotor when ``arm.joint2_rotor``), viscous and
        Coulomb friction.
    conditions : PlantConditions
        The switches beyond the paper's structure; all off by default.
    substeps : int
        RK4 steps per control period, >= 1. Default 3 (333 µs at 1 kHz): the fewest that keep the
        friction's stiffness near rest inside RK4's stability interval with a margin in every
        demonstration condition; a 2.5 s trial is then within about 2e-10 rad of a 256-substep one.

    Raises
    ------
    BmcError
        If a field has the wrong type. :meth:`run_trial` raises it when ``substeps`` is too few
        for the friction's stiffness at the reference's control period.
    """

    arm: TwoLinkArm = field(default_factory=TwoLinkArm)
    conditions: PlantConditions = field(default_factory=PlantConditions)
    n_joints = 2
    """Number of joints: the arm of eq. (1) has two."""
    substeps: int = 3
    _stiffness: float = field(init=False, repr=False)
    _nominal: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.arm, TwoLinkArm):
            raise BmcError(
                f"AnalyticPlant.arm: expected a TwoLinkArm, got {type(self.arm).__name__}"
            )
        if not isinstance(self.conditions, PlantConditions):
            raise BmcError(
                "AnalyticPlant.conditions: expected a PlantConditions, "
                f"got {type(self.conditions).__name__}"
            )
        s = self.substeps
        if isinstance(s, bool) or not isinstance(s, int | np.integer) or s < 1:
            raise BmcError(f"AnalyticPlant.substeps: expected an integer >= 1, got {s!r}")
        set_fields(self, substeps=int(s))
        set_fields(self, _stiffness=self._friction_stiffness())
        # Without drift every trial has the nominal parameters: built once, not once a trial.
        nominal = self._parameters(np.ones((2, self.n_joints)))
        nominal.flags.writeable = False  # shared by every trial's loop arguments
        set_fields(self, _nominal=nominal)

    # -- parameters --------------------------------------------------------------------------

    def friction_factors(self, trial: int = 0) -> np.ndarray:
        """The friction drift factors of one trial (``ξ`` of eq. 1).

        Parameters
        ----------
        trial : int
            Trial index, >= 0.

        Returns
        -------
        numpy.ndarray, shape (2, 2)
            Row 0 scales the viscous friction of joints 1 and 2, row 1 their Coulomb (and static)
            friction; all ones when ``conditions.drift`` is off.
        """
        c = self.conditions
        return drift_factors(
            c.seed, check_trial(trial), c.drift_std if c.drift else 0.0, self.n_joints
        )

    def _parameters(self, factors: np.ndarray) -> np.ndarray:
        """The parameter vector of the compiled loop, friction scaled by ``factors``."""
        arm, c = self.arm, self.conditions
        pp = arm.paper_parameters
        viscous = arm.viscous * factors[0]
        coulomb = arm.coulomb * factors[1]
        excess = (c.static_ratio - 1.0) * coulomb if c.stribeck else np.zeros(2)
        rotor2 = arm.rotor_inertia[1] if arm.joint2_rotor else 0.0
        p = np.empty(12)
        p[[_A11, _A22, _A, _ROTOR2]] = pp.a11, pp.a22, pp.a, rotor2
        p[[_D1, _D2, _RHO1, _RHO2, _EX1, _EX2]] = (*viscous, *coulomb, *excess)
        p[[_IVS, _IEPS]] = 1.0 / c.stribeck_velocity, 1.0 / COULOMB_VELOCITY_SCALE
        return p

    def _friction_stiffness(self) -> float:
        """Largest eigenvalue of ``H⁻¹ ∂f/∂q̇`` over postures, 1/s: the stiffest rate near rest."""
        c = self.conditions
        worst = np.exp(_DRIFT_SIGMAS * c.drift_std) if c.drift else 1.0
        p = self._parameters(np.full((2, 2), worst))
        # ∂f/∂v is largest at v = 0: d + (ρ + excess)/ε.
        slope = np.array([p[_D1], p[_D2]]) + (p[[_RHO1, _RHO2]] + p[[_EX1, _EX2]]) * p[_IEPS]
        q = np.column_stack((np.zeros(181), np.linspace(-np.pi, np.pi, 181)))
        h_inv = np.linalg.inv(self.arm.mass_matrix(q))
        return float(np.max(np.real(np.linalg.eigvals(h_inv * slope[None, None, :]))))

    # -- models on numpy arrays --------------------------------------------------------------

    def friction(self, qd, trial: int | None = None) -> np.ndarray:
        """Joint friction of the plant, ``d q̇ + (ρ + (ρ_s - ρ) e^{-(q̇/v_s)²}) tanh(q̇/ε)``.

        Parameters
        ----------
        qd : array_like, shape (N, 2)
            Joint velocities, rad/s.
        trial : int, optional
            Apply this trial's drift factors; ``None`` for the nominal friction.

        Returns
        -------
        numpy.ndarray, shape (N, 2)
            Friction torque, N·m.
        """
        qd = np.atleast_2d(np.asarray(qd, dtype=float))
        factors = np.ones((2, 2)) if trial is None else self.friction_factors(trial)
        p = self._parameters(factors)
        out = np.empty_like(qd)
        for j, (d, rho, ex) in enumerate(((_D1, _RHO1, _EX1), (_D2, _RHO2, _EX2))):
            out[:, j] = _friction_array(qd[:, j], p[d], p[rho], p[ex], p[_IVS], p[_IEPS])
        return out

    def inverse_dynamics(self, q, qd, qdd, trial: int | None = None) -> np.ndarray:
        """Torque that realises ``(q, q̇, q̈)`` on this plant: eq. (1) with ``ξ`` of ``trial``.

        Equals :meth:`TwoLinkArm.inverse_dynamics` except in the friction: ``tanh(q̇/ε)`` for
        ``sgn(q̇)`` (within ``2ρ exp(-2|q̇|/ε)``), Stribeck friction and drift when switched on.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (N, 2)
            Joint angles (rad), velocities (rad/s) and accelerations (rad/s²).
        trial : int, optional
            Apply this trial's friction drift; ``None`` for the nominal plant.

        Returns
        -------
        numpy.ndarray, shape (N, 2)
            Torque, N·m.
        """
        q, qd, qdd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, qdd))
        arm = self.arm
        # The rigid-body part is the arm's own eq. (5), so there is one formula for it.
        rigid = arm.inverse_dynamics(q, qd, qdd) - (arm.viscous * qd + arm.coulomb * np.sign(qd))
        return rigid + self.friction(qd, trial)

    # -- one trial ---------------------------------------------------------------------------

    def run_trial(
        self,
        reference: Reference,
        feedforward: np.ndarray,
        controller: HybridController,
        *,
        trial: int = 0,
    ) -> TrialLog:
        """Run one trial of eq. (2) on eq. (1) from the reference's initial state.

        Parameters
        ----------
        reference : Reference
            The reference ``q_r, q̇_r`` at ``t_k = k dt``; the arm starts at ``q_r[0], q̇_r[0]``
            (the ILC reset axiom).
        feedforward : array_like, shape (N, 2)
            Feedforward torque ``τ`` at the control instants, N·m.
        controller : HybridController
            Gains and torque limit of eq. (2).
        trial : int
            Trial index, >= 0: with ``conditions.seed`` it fixes the noise and the friction drift.

        Returns
        -------
        TrialLog
            ``u_k`` from the measured state at ``t_k``, held over ``[t_k, t_{k+1})``.

        Raises
        ------
        BmcError
            On a bad argument, too few substeps for ``reference.dt``, or a state that became
            non-finite (a wildly wrong feedforward without torque limits).
        """
        args = self.loop_arguments(reference, feedforward, controller, trial=trial)
        bad = self._run_loop(args)
        if bad >= 0:
            raise BmcError(
                f"run_trial: the simulated state became non-finite at t = {reference.t[bad]:.4g} "
                "s; expected a feedforward the arm can follow (set torque limits to bound it)"
            )
        q_m, qd_m, q_t, qd_t, torque, fb = args[-6:]
        ff, trial = args[2], check_trial(trial)
        return TrialLog(
            t=reference.t,
            q=q_m,
            qd=qd_m,
            q_true=q_t,
            qd_true=qd_t,
            torque=torque,
            feedforward=ff,
            feedback=fb,
            trial=trial,
        )

    def loop_arguments(
        self,
        reference: Reference,
        feedforward: np.ndarray,
        controller: HybridController,
        *,
        trial: int = 0,
    ) -> tuple:
        """The arguments of the compiled trial loop for one trial, its output arrays last.

        :meth:`run_trial` hands them to the numba loop; the plain C reference of the same loop
        (:mod:`bmc.plants.c_reference`) takes the same ones.

        Parameters
        ----------
        reference : Reference
            The reference, as for :meth:`run_trial`.
        feedforward : array_like, shape (N, 2)
            Feedforward torque at the control instants, N·m.
        controller : HybridController
            Gains and torque limit of eq. (2).
        trial : int
            Trial index, >= 0 (the noise and drift key).

        Returns
        -------
        tuple
            ``q0, qd0, ff, q_r, qd_r, kv, kp, controller limit, actuator limit, parameters,
            substeps, dt, q_step, v_step, noise`` and six empty ``(N, 2)`` outputs: measured
            angles and velocities, true angles and velocities, torque, feedback.

        Raises
        ------
        BmcError
            On a bad argument, or too few substeps for ``reference.dt``.
        """
        ff, trial = trial_arguments(reference, feedforward, controller, trial, self.n_joints)
        n = reference.n_samples
        dt = reference.dt
        h_lambda = dt / self.substeps * self._stiffness
        if h_lambda > _RK4_STIFFNESS_LIMIT:
            need = int(np.ceil(dt * self._stiffness / _RK4_STIFFNESS_LIMIT))
            raise BmcError(
                f"AnalyticPlant.substeps: expected >= {need} for dt = {dt:g} s (friction near rest "
                f"is stiff, {self._stiffness:.3g} 1/s), got {self.substeps}"
            )
        c = self.conditions
        p = self._parameters(self.friction_factors(trial)) if c.drift else self._nominal
        noise = velocity_noise(
            c.seed, trial, n, c.velocity_noise_std if c.velocity_noise else 0.0, self.n_joints
        )
        q_step = 2.0 * np.pi / c.encoder_counts if c.quantisation else 0.0
        return (
            reference.q[0],
            reference.qd[0],
            ff,
            reference.q,
            reference.qd,
            controller.kv,
            controller.kp,
            controller.limit_array,
            c.actuator_limit(self.n_joints),
            p,
            self.substeps,
            dt,
            q_step,
            q_step / dt,
            noise,
            *(np.empty((n, 2)) for _ in range(6)),
        )

    def _run_loop(self, args: tuple) -> int:
        """Run the compiled trial loop on :meth:`loop_arguments`; the first non-finite sample."""
        return _trial_loop(*args)


def demo_plant(name: str, seed: int = 0, substeps: int = 3) -> AnalyticPlant:
    """The default arm under one of the named demonstration conditions.

    Parameters
    ----------
    name : str
        One of :data:`DEMO_CONDITIONS`: ``paper`` (all off: eq. 5's structure), ``noise`` (encoder
        quantisation, velocity noise, friction drift), ``stribeck`` (``noise`` plus Stribeck
        friction), ``friction`` (Stribeck friction and encoder quantisation, nothing else),
        ``rotor`` (``paper`` plus joint 2's rotor inertia, which breaks eq. 4's structure),
        ``realistic`` (everything, with torque saturation).
    seed : int
        Seed of the noise and drift, >= 0.
    substeps : int
        RK4 steps per control period.

    Returns
    -------
    AnalyticPlant

    Raises
    ------
    BmcError
        If ``name`` is not one of :data:`DEMO_CONDITIONS`.
    """
    makers = {
        "paper": (False, PlantConditions.paper),
        "noise": (False, PlantConditions.noise),
        "stribeck": (False, PlantConditions.stribeck_noise),
        "friction": (False, PlantConditions.friction),
        "rotor": (True, PlantConditions.paper),
        "realistic": (True, PlantConditions.realistic),
    }
    if name not in makers:
        raise BmcError(
            f"demo_plant: name: expected one of {', '.join(DEMO_CONDITIONS)}, got {name!r}"
        )
    rotor, make = makers[name]
    return AnalyticPlant(TwoLinkArm(joint2_rotor=rotor), make(seed), substeps)
