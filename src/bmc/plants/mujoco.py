"""MuJoCo as the physics plant: the same protocol as the analytic arm, dynamics bmc did not write.

The shipped model ``bmc/data/pa10_two_link.xml`` is the PA-10-like default arm (docs/plants.md) with
the parameters of :class:`~bmc.plants.two_link.TwoLinkArm`: joint ``damping`` for the viscous
friction ``d``, ``frictionloss`` for the Coulomb friction ``ρ``, ``armature`` for the reflected
rotor inertias (on *both* joints), no gravity, RK4 with one 1 ms physics step per 1 kHz control
period.

How it relates to the analytic plant:

- Inertia. MuJoCo's armature adds to the diagonal of ``H``. With armature on, the model equals
  ``TwoLinkArm(joint2_rotor=True)`` (rotor 1 in ``a11``, rotor 2 in ``H22``); with it off, it
  equals ``TwoLinkArm(rotor_inertia=(0, 0))``, *not* the default ``TwoLinkArm()``, which folds
  rotor 1 into ``a11``. The paper-structure arm (rotor 1 only) is not one of the two switches.
- Viscous friction is MuJoCo's joint damping, integrated explicitly by RK4, as in the analytic
  plant.
- Coulomb friction. ``frictionloss`` is a dry-friction *constraint* solved at every RK4 stage:
  the force is ``-(q̈ + b q̇) / R`` clipped to ``[-ρ, ρ]``, with ``b = 2 / τ_c`` from
  ``solreffriction`` (``τ_c`` = 20 ms by default) and ``R`` from ``solimpfriction`` (impedance 0.9:
  while it sticks, the joint behaves ~10 times heavier and creeps with a ~10 ms time constant). It
  follows the sign of ``q̈ + b q̇``, not of ``q̇``, so it is neither ``ρ sgn(q̇)`` nor the analytic
  plant's ``ρ tanh(q̇/ε)``: on the paper's motions it equals ``ρ sgn(q̇)`` (to 1e-14 N·m) except
  where a joint moves slower than ~8e-3 rad/s, the first and last few tens of ms, where the two
  differ by up to ``2ρ`` (see the tests for the figures).
- Measurement and saturation are the analytic plant's, from the same code
  (:mod:`bmc.plants.measure`): the same velocity-noise stream for the same ``(seed, trial)``,
  encoder rounding, actuator torque limits, and the same friction drift factors scaling
  ``damping`` and ``frictionloss``. Stribeck friction has no MuJoCo counterpart and is refused.

A user's MJCF may replace the shipped one: any serial (or branched) arm of ``n`` hinge joints and
nothing else, with either no actuators (torque is applied as ``qfrc_applied``) or ``n`` unlimited
``motor`` actuators, one per joint (torque is applied as ``ctrl = u / gear``). Its gravity,
joint ``damping``, ``frictionloss`` and ``armature`` act as they are written; the controller must
have ``n`` gains.

A URDF (``.urdf``) is compiled by MuJoCo's own URDF reader (:func:`compile_urdf`), with what a
URDF cannot say set as the shipped MJCFs set it: one unlimited ``motor`` (gear 1) on every moving
joint, RK4 with a :data:`URDF_TIMESTEP` step, Newton's solver at tolerance 1e-10, contacts off,
gravity ``-9.81 m/s²`` along ``z`` (MuJoCo's default, also Pinocchio's). Each joint's
``<dynamics damping>`` becomes its viscous damping and ``<dynamics friction>`` its
``frictionloss``; where a joint has no ``<dynamics>`` or leaves one out, the URDF standard's
default holds: :data:`URDF_DEFAULT_DAMPING` and :data:`URDF_DEFAULT_FRICTION` (no friction). A
URDF has no rotor inertia (``armature`` 0). Its ``<limit lower upper>`` become MuJoCo's joint
limits (a constraint that acts only at the limit); ``<limit effort velocity>`` are not applied:
actuator limits are :attr:`PlantConditions.torque_limit` and the controller's. The URDF must hold
the arm's dynamics only: every moving joint a revolute one and no mesh MuJoCo would have to
read; :func:`bmc.files.robots.write_arm_urdf` writes such a copy of a real arm's (geometry
dropped, grippers fixed).

Requires the ``mujoco`` package (tested with 4.0.1); it is imported when a plant is made.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np

from bmc.control import HybridController, feedback_law, saturate
from bmc.errors import BmcError
from bmc.numerics.compiled import njit
from bmc.plants.analytic import PlantConditions
from bmc.plants.base import OracleFromInverseDynamics, trial_arguments
from bmc.plants.measure import drift_factors, measure, velocity_noise
from bmc.trial import Reference, TrialLog, check_trial
from bmc.validation import time_series

__all__ = [
    "DEFAULT_MODEL",
    "SHIPPED_MODELS",
    "URDF_DEFAULT_DAMPING",
    "URDF_DEFAULT_FRICTION",
    "URDF_TIMESTEP",
    "MujocoPlant",
    "compile_urdf",
    "default_model_path",
]

DEFAULT_MODEL = "pa10_two_link.xml"
"""File name of the shipped two-joint MJCF in the package's ``bmc/data`` folder."""
SHIPPED_MODELS = (DEFAULT_MODEL, "planar3.xml")
"""The MJCF files shipped in ``bmc/data``: the two-joint arm and a three-joint planar arm that
moves in a vertical plane (gravity on every joint; ``MujocoPlant(gravity=False)`` lays it flat)."""

URDF_TIMESTEP = 1e-3
"""Physics step of a model compiled from a URDF, s: one RK4 step per 1 kHz control period, as in
the shipped MJCFs (:attr:`MujocoPlant.timestep` changes it)."""
URDF_DEFAULT_DAMPING = 0.0
"""Viscous damping of a URDF joint without ``<dynamics damping>``, N·m·s/rad: the URDF
standard's default (MuJoCo's reader applies it)."""
URDF_DEFAULT_FRICTION = 0.0
"""Dry friction (``frictionloss``) of a URDF joint without ``<dynamics friction>``, N·m: the URDF
standard's default."""

# A physics step must divide the control period: to this fraction of the period (a step written
# in decimals in an MJCF, 0.000333…, is exact to ~1e-16 relative).
_STEP_TOLERANCE = 1e-9

_HINGE = 3  # mjtJoint.mjJNT_HINGE
_JOINT_TYPES = {0: "free", 1: "ball", 2: "slide", 3: "hinge"}


def _mujoco():
    """Import mujoco on first use, so the rest of bmc works without it."""
    try:
        import mujoco
    except ImportError:
        raise BmcError(
            "MujocoPlant: expected the mujoco package (pip install mujoco), it is not installed"
        ) from None
    return mujoco


def default_model_path(name: str = DEFAULT_MODEL) -> str:
    """Return the path of a shipped MJCF (to load, view or edit a copy).

    Parameters
    ----------
    name : str, optional
        One of :data:`SHIPPED_MODELS`: the PA-10-like two-joint arm (the default) or the
        three-joint planar arm of the n-joint examples.

    Returns
    -------
    str
        Path of ``bmc/data/<name>`` in the installed package.
    """
    if name not in SHIPPED_MODELS:
        raise BmcError(f"default_model_path: name: expected one of {SHIPPED_MODELS}, got {name!r}")
    return str(resources.files("bmc") / "data" / name)


def compile_urdf(path: str | os.PathLike) -> Any:
    """Compile a URDF for the plant: MuJoCo's reader, then motors, integrator and solver.

    See the module documentation for what is added and what the URDF's ``<dynamics>`` and
    ``<limit>`` become.

    Parameters
    ----------
    path : str or os.PathLike
        The URDF: moving joints revolute, no meshes to read (geometry is not needed).

    Returns
    -------
    mujoco.MjModel
        With one motor per joint, in the joints' order.

    Raises
    ------
    ValueError
        MuJoCo's own parse and compile errors (:class:`MujocoPlant` reports them as one line).
    """
    mujoco = _mujoco()
    spec = mujoco.MjSpec.from_file(os.fspath(path))
    spec.option.timestep = URDF_TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.tolerance = 1e-10
    spec.option.iterations = 50
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    for joint in spec.joints:
        motor = spec.add_actuator()
        motor.name = f"{joint.name}_motor"
        motor.target = joint.name
        motor.trntype = mujoco.mjtTrn.mjTRN_JOINT
        motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        motor.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    return spec.compile()


def _load(model_path) -> tuple[Any, str]:
    """Load an MJCF or URDF file (the shipped MJCF for ``None``); return the model and its path."""
    mujoco = _mujoco()
    if model_path is None:
        path = default_model_path()
    elif isinstance(model_path, str | os.PathLike):
        path = os.fspath(model_path)
    else:
        raise BmcError(
            f"MujocoPlant.model_path: expected a path to an MJCF or URDF file or None, got "
            f"{model_path!r}"
        )
    if not os.path.isfile(path):
        raise BmcError(f"MujocoPlant.model_path: expected an MJCF or URDF file, no file at {path}")
    try:
        if path.lower().endswith(".urdf"):
            model = compile_urdf(path)
        else:
            model = mujoco.MjModel.from_xml_path(path)
    except ValueError as exc:  # MuJoCo's parse and compile errors
        # MuJoCo's whole message, its lines joined: the first alone ("XML parse error 14:")
        # names neither the error nor the line.
        lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
        text = "".join(f"{a} " if a.endswith(":") else f"{a}; " for a in lines).rstrip("; ")
        raise BmcError(
            f"MujocoPlant.model_path: could not load {path}: {text or type(exc).__name__}"
        ) from None
    return model, path


def _check_joints(model, path: str) -> int:
    """The number of joints: every joint a hinge with one degree of freedom; at least one."""
    types = [_JOINT_TYPES.get(int(t), str(int(t))) for t in model.jnt_type]
    if model.njnt < 1 or model.nv != model.njnt or any(t != "hinge" for t in types):
        found = ", ".join(types) if types else "none"
        raise BmcError(
            f"MujocoPlant.model_path: expected one or more hinge joints and nothing else, found "
            f"{model.njnt} joint(s) ({found}) in {path}"
        )
    return int(model.njnt)


def _actuator_gears(model, path: str, n_joints: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Gear of the motor on each joint and that motor's index, each ``(n_joints,)``.

    ``None`` for a model without actuators. A motor list need not follow the joints' order.
    """
    mujoco = _mujoco()
    if model.nu == 0:
        return None
    where = f"in {path}"
    if model.nu != n_joints:
        raise BmcError(
            f"MujocoPlant.model_path: expected no actuators or {n_joints} motors (one per joint), "
            f"found {model.nu} {where}"
        )
    gears = np.zeros(n_joints)
    motors = np.zeros(n_joints, dtype=np.int64)
    for i in range(n_joints):
        is_motor = (
            model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
            and model.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_NONE
            and model.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_FIXED
            and model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_NONE
            and model.actuator_gainprm[i, 0] == 1.0
        )
        if not is_motor:
            raise BmcError(
                f"MujocoPlant.model_path: expected actuator {i} to be a <motor> on a joint {where}"
            )
        if model.actuator_ctrllimited[i] or model.actuator_forcelimited[i]:
            raise BmcError(
                f"MujocoPlant.model_path: expected actuator {i} without ctrlrange/forcerange "
                f"{where}; use PlantConditions.torque_limit for actuator limits"
            )
        joint = int(model.actuator_trnid[i, 0])
        gear = float(model.actuator_gear[i, 0])
        if gears[joint] != 0.0 or gear == 0.0:
            raise BmcError(
                f"MujocoPlant.model_path: expected one motor with a nonzero gear per joint {where}"
            )
        gears[joint] = gear
        motors[joint] = i
    return gears, motors


# A state beyond this (rad, rad/s) is a diverged simulation, whatever MuJoCo's warnings say.
_STATE_BOUND = 1e10


@njit(cache=True)
def _control_step(
    k, x, v, refs, gains, noise, q_step, v_step, sensed, log, force, motors, warnings, kinds
):  # pragma: no cover
    """Eq. (2) at control instant ``k`` for every joint: log the instant, set the actuators.

    ``refs[k]`` holds ``q_r, q̇_r, τ`` (rows), ``gains`` ``K_v, K_p``, the controller's and the
    actuators' limits and ``1 / gear`` (rows), ``log[k]`` receives the true and measured angle
    and velocity, the feedback and the torque (rows); joint ``j``'s torque goes to
    ``force[motors[j]]``. The same :func:`feedback_law`, :func:`saturate` and :func:`measure` as
    the analytic plant's compiled loop. Returns False when the state is not finite or beyond
    :data:`_STATE_BOUND`, or when MuJoCo counted one of the warnings ``kinds`` (indices into
    ``warnings``, the live view ``MjData.warning.number``): checked here rather than by Python
    after each step, whose attribute reads cost a quarter of a physics step.
    """
    ok = True
    for w in kinds:
        if warnings[w] != 0:
            ok = False
    for j in range(x.size):
        xj, vj = x[j], v[j]
        if not (abs(xj) <= _STATE_BOUND and abs(vj) <= _STATE_BOUND):
            ok = False
        log[k, 0, j] = xj
        log[k, 1, j] = vj
        if sensed:
            xj, vj = measure(xj, vj, noise[k, j], q_step, v_step)
        log[k, 2, j] = xj
        log[k, 3, j] = vj
        fb = feedback_law(gains[0, j], gains[1, j], xj - refs[k, 0, j], vj - refs[k, 1, j])
        u = saturate(saturate(refs[k, 2, j] + fb, gains[2, j]), gains[3, j])
        log[k, 4, j] = fb
        log[k, 5, j] = u
        force[motors[j]] = u * gains[4, j]
    return ok


def _check_bool(name: str, value) -> None:
    if not isinstance(value, bool | np.bool_):
        raise BmcError(f"MujocoPlant.{name}: expected True or False, got {value!r}")


@dataclass(frozen=True, eq=False)
class MujocoPlant(OracleFromInverseDynamics):
    """A MuJoCo model of hinge joints under the hybrid controller of eq. (2), one trial at a time.

    Implements :class:`bmc.trial.Plant`. The plant owns its ``MjModel`` and changes its
    friction fields for each trial's drift, so one plant must not run trials in two threads at once.

    Parameters
    ----------
    model_path : str or os.PathLike, optional
        An MJCF file (``.xml``) with one or more hinge joints and no other joint, or a URDF
        (``.urdf``) of revolute joints (compiled by :func:`compile_urdf`); ``None`` for the
        shipped PA-10-like two-joint arm.
    conditions : PlantConditions
        Sensor noise, quantisation, friction drift and actuator saturation, applied as in
        :class:`~bmc.plants.analytic.AnalyticPlant`. ``stribeck`` must be off.
    frictionloss : bool
        Keep the model's ``frictionloss`` (MuJoCo's dry friction); ``False`` zeroes it.
    armature : bool
        Keep the model's ``armature`` (rotor inertia); ``False`` zeroes it.
    gravity : bool
        Keep the model's gravity (``<option gravity>``); ``False`` zeroes it, which makes a
        vertical arm a horizontal one.
    timestep : float, optional
        Physics time step, s, > 0; ``None`` for the model's own (1 ms in the shipped models and
        a compiled URDF).
        It must divide the control period of each reference.

    Raises
    ------
    BmcError
        If the file cannot be loaded, has a joint that is not a hinge, has actuators other than
        one unlimited motor per joint, or a field has the wrong type or range.
    """

    model_path: str | os.PathLike | None = None
    conditions: PlantConditions = field(default_factory=PlantConditions)
    frictionloss: bool = True
    armature: bool = True
    gravity: bool = True
    timestep: float | None = None
    model: Any = field(init=False, repr=False)
    """The compiled ``mujoco.MjModel`` with the switches applied."""
    n_joints: int = field(init=False)
    """Number of joints (hinges) of the model."""
    _gears: np.ndarray | None = field(init=False, repr=False)
    _motors: np.ndarray = field(init=False, repr=False)
    _damping: np.ndarray = field(init=False, repr=False)
    _frictionloss: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.conditions, PlantConditions):
            raise BmcError(
                "MujocoPlant.conditions: expected a PlantConditions, "
                f"got {type(self.conditions).__name__}"
            )
        if self.conditions.stribeck:
            raise BmcError(
                "MujocoPlant.conditions.stribeck: expected False (MuJoCo's joint friction has "
                "no Stribeck law)"
            )
        _check_bool("frictionloss", self.frictionloss)
        _check_bool("armature", self.armature)
        _check_bool("gravity", self.gravity)
        model, path = _load(self.model_path)
        n_joints = _check_joints(model, path)
        actuators = _actuator_gears(model, path, n_joints)
        if self.timestep is not None:
            h = self.timestep
            ok = isinstance(h, int | float | np.integer | np.floating) and not isinstance(h, bool)
            if not ok or not np.isfinite(h) or h <= 0:
                raise BmcError(f"MujocoPlant.timestep: expected a number > 0 s, got {h!r}")
            model.opt.timestep = float(h)
        # Zeroing the fields (not editing the XML) keeps one file for every condition.
        if not self.frictionloss:
            model.dof_frictionloss[:] = 0.0
        if not self.armature:
            model.dof_armature[:] = 0.0
        if not self.gravity:
            model.opt.gravity[:] = 0.0
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "n_joints", n_joints)
        gears, motors = actuators if actuators is not None else (None, np.arange(n_joints))
        object.__setattr__(self, "_gears", gears)
        object.__setattr__(self, "_motors", motors)
        object.__setattr__(self, "_damping", model.dof_damping.copy())
        object.__setattr__(self, "_frictionloss", model.dof_frictionloss.copy())

    # -- parameters --------------------------------------------------------------------------

    def substeps(self, dt: float) -> int:
        """Return the number of physics steps per control period.

        Parameters
        ----------
        dt : float
            Control period, s.

        Returns
        -------
        int
            ``dt / timestep``, >= 1.

        Raises
        ------
        BmcError
            If the model's time step is longer than ``dt`` or does not divide it.
        """
        h = float(self.model.opt.timestep)
        k = round(dt / h)
        if k < 1 or abs(k * h - dt) > _STEP_TOLERANCE * dt:
            raise BmcError(
                f"MujocoPlant.timestep: expected a step that divides the control period "
                f"{dt:g} s, got {h:g} s"
            )
        return int(k)

    def friction_factors(self, trial: int = 0) -> np.ndarray:
        """The friction drift factors of one trial (``ξ`` of eq. 1), as in the analytic plant.

        Parameters
        ----------
        trial : int
            Trial index, >= 0.

        Returns
        -------
        numpy.ndarray, shape (2, n_joints)
            Row 0 scales each joint's ``damping``, row 1 its ``frictionloss``; all ones when
            ``conditions.drift`` is off.
        """
        c = self.conditions
        std = c.drift_std if c.drift else 0.0
        return drift_factors(c.seed, check_trial(trial), std, self.n_joints)

    def _set_friction(self, factors: np.ndarray) -> None:
        self.model.dof_damping[:] = self._damping * factors[0]
        self.model.dof_frictionloss[:] = self._frictionloss * factors[1]

    # -- models on numpy arrays --------------------------------------------------------------

    def inverse_dynamics(self, q, qd, qdd, trial: int | None = None) -> np.ndarray:
        """Joint torque that realises ``(q, q̇, q̈)`` on the model: ``mujoco.mj_inverse``.

        Includes the armature, damping and (soft) frictionloss of the model as switched, and
        whatever else the model holds (gravity, joint limits).

        Parameters
        ----------
        q, qd, qdd : array_like, shape (N, n_joints)
            Joint angles (rad), velocities (rad/s) and accelerations (rad/s²).
        trial : int, optional
            Apply this trial's friction drift; ``None`` for the nominal plant.

        Returns
        -------
        numpy.ndarray, shape (N, n_joints)
            Torque at the joints (``qfrc_inverse``), N·m.
        """
        mujoco = _mujoco()
        q, qd, qdd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, qdd))
        n = q.shape[0]
        for name, x in (("q", q), ("qd", qd), ("qdd", qdd)):
            time_series("inverse_dynamics", name, x, n, self.n_joints)
        nominal = np.ones((2, self.n_joints))
        factors = nominal if trial is None else self.friction_factors(trial)
        model = self.model
        data = mujoco.MjData(model)
        out = np.empty((n, self.n_joints))
        self._set_friction(factors)
        try:
            for i in range(n):
                data.qpos[:] = q[i]
                data.qvel[:] = qd[i]
                data.qacc[:] = qdd[i]
                mujoco.mj_inverse(model, data)
                out[i] = data.qfrc_inverse
        finally:
            self._set_friction(nominal)
        return out

    # -- one trial ---------------------------------------------------------------------------

    def run_trial(
        self,
        reference: Reference,
        feedforward: np.ndarray,
        controller: HybridController,
        *,
        trial: int = 0,
    ) -> TrialLog:
        """Run one trial of eq. (2) on the MuJoCo model from the reference's initial state.

        Parameters
        ----------
        reference : Reference
            The reference ``q_r, q̇_r`` at ``t_k = k dt``; the arm starts at ``q_r[0], q̇_r[0]``
            (the ILC reset axiom).
        feedforward : array_like, shape (N, n_joints)
            Feedforward torque ``τ`` at the control instants, N·m.
        controller : HybridController
            Gains and torque limit of eq. (2).
        trial : int
            Trial index, >= 0: with ``conditions.seed`` it fixes the noise and the friction drift.

        Returns
        -------
        TrialLog
            ``u_k`` from the measured state at ``t_k``, held over ``[t_k, t_{k+1})`` for
            ``dt / timestep`` physics steps.

        Raises
        ------
        BmcError
            On a bad argument, a time step that does not divide ``reference.dt``, or a torque or
            state that became non-finite or unbounded (any of MuJoCo's bad-position,
            bad-velocity, bad-acceleration and bad-control warnings, or ``|q|, |q̇| > 1e10``).
        """
        mujoco = _mujoco()
        nj = self.n_joints
        ff, trial = trial_arguments(reference, feedforward, controller, trial, nj)
        n = reference.n_samples
        dt = reference.dt
        nstep = self.substeps(dt)
        c = self.conditions
        std = c.velocity_noise_std if c.velocity_noise else 0.0
        noise = velocity_noise(c.seed, trial, n, std, nj)
        q_step = 2.0 * np.pi / c.encoder_counts if c.quantisation else 0.0
        # Without quantisation and noise, measure is the identity: skip its calls.
        sensed = q_step > 0.0 or bool(noise.any())
        refs = np.ascontiguousarray(np.stack([reference.q, reference.qd, ff], axis=1))
        gears = np.ones(nj) if self._gears is None else self._gears
        gains = np.stack(
            [controller.kv, controller.kp, controller.limit_array, c.actuator_limit(nj), 1 / gears]
        )
        log = np.empty((n, 6, nj))

        model = self.model
        data = mujoco.MjData(model)
        data.qpos[:] = reference.q[0]
        data.qvel[:] = reference.qd[0]
        force = data.qfrc_applied if self._gears is None else data.ctrl
        qpos, qvel = data.qpos, data.qvel
        warn = mujoco.mjtWarning
        kinds = np.array(
            [warn.mjWARN_BADQPOS, warn.mjWARN_BADQVEL, warn.mjWARN_BADQACC, warn.mjWARN_BADCTRL],
            dtype=np.int64,
        )
        warnings = data.warning.number  # a live view: MuJoCo's counts as it steps
        v_step = q_step / dt
        motors = self._motors
        self._set_friction(self.friction_factors(trial))
        try:
            for k in range(n):
                # MuJoCo zeroes a huge control and resets the state after a huge acceleration,
                # position or velocity, and only warns: catch those and a state run away.
                ok = _control_step(
                    k, qpos, qvel, refs, gains, noise, q_step, v_step, sensed, log, force,
                    motors, warnings, kinds,
                )  # fmt: skip
                if not ok:
                    raise BmcError(
                        f"run_trial: the simulated state became non-finite or unbounded at t = "
                        f"{reference.t[k]:.4g} s; expected a feedforward the arm can follow "
                        "(set torque limits to bound it)"
                    )
                if k == n - 1:
                    break  # the last torque is logged; no state after the trial is needed
                mujoco.mj_step(model, data, nstep)
        finally:
            self._set_friction(np.ones((2, nj)))
        return TrialLog(
            t=reference.t,
            q=log[:, 2],
            qd=log[:, 3],
            q_true=log[:, 0],
            qd_true=log[:, 1],
            torque=log[:, 5],
            feedforward=ff,
            feedback=log[:, 4],
            trial=trial,
        )
