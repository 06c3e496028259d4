"""MuJoCo as a plant: the shipped MJCF against the analytic arm, the protocol, bad user models."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.motion.paper import table_ii
from bmc.plants.analytic import AnalyticPlant, PlantConditions
from bmc.plants.two_link import TwoLinkArm
from bmc.trial import Reference

pytest.importorskip("mujoco")

from bmc.plants.mujoco import MujocoPlant, default_model_path
from helpers import assert_log_layout

# Both sides evaluate the same closed-form rigid-body terms in double precision on torques of
# ~20 N·m (rounding ~1e-14 N·m); 1e-9 N·m is the bound, and any wrong term (the smallest,
# rotor 2's inertia times an acceleration, is ~0.1 N·m here) is far above it.
TORQUE_TOL = 1e-9
# Trials of 2.5 s: the bound. Measured: 2e-16 rad with identical integrators, 2e-13 rad
# between MuJoCo's 1 ms RK4 step and the analytic plant's three 1/3 ms RK4 substeps.
TRIAL_TOL = 1e-6


def reference(case: int) -> Reference:
    """Table II case ``case`` (1-based) at 1 kHz, with its exact accelerations."""
    tr = table_ii()[case - 1].sample(1000.0)
    return Reference(t=tr.t, q=tr.q, qd=tr.qd, qdd=tr.qdd)


def rotorless_arm() -> TwoLinkArm:
    """The analytic arm the MJCF equals with armature off: no rotor on either joint.

    ``TwoLinkArm()`` folds rotor 1 into ``a11``; the MJCF without armature has no rotor at all.
    """
    return TwoLinkArm(rotor_inertia=(0.0, 0.0), coulomb=(0.0, 0.0))


def rotor_arm(coulomb: bool = False) -> TwoLinkArm:
    """The analytic arm the MJCF equals with armature on: rotors on both joints."""
    return TwoLinkArm(joint2_rotor=True, coulomb=TwoLinkArm().coulomb if coulomb else (0.0, 0.0))


# ---------------------------------------------------------------------------------------------
# Inverse dynamics and trials against the analytic arm.
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("armature", [False, True])
def test_inverse_dynamics_equals_analytic_arm(case, armature):
    tr = table_ii()[case - 1].sample(1000.0)
    arm = rotor_arm() if armature else rotorless_arm()
    plant = MujocoPlant(frictionloss=False, armature=armature)
    ours = arm.inverse_dynamics(tr.q, tr.qd, tr.qdd)  # Coulomb friction zero on this arm
    theirs = plant.inverse_dynamics(tr.q, tr.qd, tr.qdd)
    np.testing.assert_allclose(theirs, ours, rtol=0, atol=TORQUE_TOL)
    # The instant oracle is the same inverse dynamics at the control instants.
    np.testing.assert_allclose(
        plant.oracle_at_instants(reference(case)), ours, rtol=0, atol=TORQUE_TOL
    )


def test_switches_zero_the_model_fields():
    on = MujocoPlant()
    assert default_model_path().endswith("pa10_two_link.xml")
    np.testing.assert_array_equal(on.model.opt.gravity, 0.0)  # a horizontal plane
    np.testing.assert_array_equal(on.model.dof_armature, TwoLinkArm().rotor_inertia)
    np.testing.assert_array_equal(on.model.dof_frictionloss, TwoLinkArm().coulomb)
    np.testing.assert_array_equal(on.model.dof_damping, TwoLinkArm().viscous)
    off = MujocoPlant(frictionloss=False, armature=False)
    np.testing.assert_array_equal(off.model.dof_armature, 0.0)
    np.testing.assert_array_equal(off.model.dof_frictionloss, 0.0)
    np.testing.assert_array_equal(off.model.dof_damping, TwoLinkArm().viscous)


@pytest.mark.parametrize(
    ("armature", "timestep", "substeps"),
    [
        (True, 1e-3 / 3, 3),  # the same RK4 on the same ODE: equal to rounding
        (True, None, 3),  # each plant's default integration
        (False, None, 3),
    ],
)
def test_trial_equals_analytic_plant_without_frictionloss(armature, timestep, substeps):
    ref = reference(2)
    arm = rotor_arm() if armature else rotorless_arm()
    analytic = AnalyticPlant(arm=arm, substeps=substeps)
    mj = MujocoPlant(frictionloss=False, armature=armature, timestep=timestep)
    ff = analytic.oracle(ref)
    c = HybridController()
    ours, theirs = analytic.run_trial(ref, ff, c), mj.run_trial(ref, ff, c)
    # The same RK4 step on the same ODE agrees to rounding (measured 2.2e-16 rad): 1e-12 holds a
    # regression to account; otherwise the 1e-6 rad (measured 1.9e-13).
    tol = 1e-12 if timestep is not None else TRIAL_TOL
    assert np.abs(theirs.q_true - ours.q_true).max() <= tol
    # Velocities: the same integration error over the trial, per second of it.
    np.testing.assert_allclose(theirs.qd_true, ours.qd_true, rtol=0, atol=TRIAL_TOL)
    np.testing.assert_allclose(theirs.torque, ours.torque, rtol=0, atol=TORQUE_TOL)


def test_noise_and_drift_are_the_analytic_plants():
    cond = PlantConditions.noise(seed=3)
    ref = reference(2)
    analytic = AnalyticPlant(arm=rotor_arm(), conditions=cond)
    mj = MujocoPlant(frictionloss=False, conditions=cond)
    ff = analytic.oracle(ref)
    c = HybridController()
    ours, theirs = analytic.run_trial(ref, ff, c, trial=2), mj.run_trial(ref, ff, c, trial=2)
    np.testing.assert_array_equal(mj.friction_factors(2), analytic.friction_factors(2))
    np.testing.assert_allclose(theirs.q_true, ours.q_true, rtol=0, atol=TRIAL_TOL)
    # The true states agree to ~1e-15 rad, so rounding to the encoder count gives the same
    # measurement unless a state lies within that of a rounding boundary (odds ~1e-9 a sample):
    # equal noise streams give equal measurements.
    np.testing.assert_allclose(theirs.q, ours.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(theirs.qd, ours.qd, rtol=0, atol=1e-9)
    # The drift was applied for the trial only: the model's nominal friction is back.
    np.testing.assert_array_equal(mj.model.dof_damping, TwoLinkArm().viscous)


def test_frictionloss_against_the_analytic_coulomb_model():
    """MuJoCo's dry-friction constraint against ``ρ sgn(v)`` and the analytic ``ρ tanh(v/ε)``.

    Measured on Table II Case 2: the inverse dynamics agree with ``ρ sgn(v)`` to 5e-15 N·m
    wherever both joints move faster than 0.02 rad/s (92 % of the samples), and differ by up to
    3.5 N·m (joint 1) and 1.3 N·m (joint 2) in the first 24 ms and the last 42 ms, where MuJoCo's
    force follows the sign of ``q̈ + b v`` (``b ≈ 2/τ_c``), not of ``v``: it may even push a joint
    that decelerates to rest. With the analytic oracle as
    the feedforward, the MuJoCo trial departs from the analytic trial by at most (0.70, 1.23)
    mrad, RMS (0.95, 1.15)e-3 rad/s in velocity, while the (hold-aware) oracle tracks the
    analytic arm to (0.32, 0.54) µrad: the friction laws differ. Over all five cases: 0.7–1.6 mrad.
    """
    ref = reference(2)
    arm = rotor_arm(coulomb=True)
    mj = MujocoPlant()
    sgn_model = arm.inverse_dynamics(ref.q, ref.qd, ref.qdd)
    theirs = mj.inverse_dynamics(ref.q, ref.qd, ref.qdd)
    moving = np.all(np.abs(ref.qd) >= 0.02, axis=1)
    # Where it slides, the constraint saturates at exactly ±ρ (solver residue ~1e-14 N·m).
    np.testing.assert_allclose(theirs[moving], sgn_model[moving], rtol=0, atol=TORQUE_TOL)
    # Near rest it is a different law: differences of the order of ρ (loose: 0.5ρ–2ρ).
    gap = np.abs(theirs - sgn_model).max(axis=0)
    assert np.all(gap > 0.5 * arm.coulomb) and np.all(gap <= 2.0 * arm.coulomb + 1e-9), gap

    analytic = AnalyticPlant(arm=arm)
    ff = analytic.oracle(ref)
    c = HybridController()
    ours = analytic.run_trial(ref, ff, c)
    trial = mj.run_trial(ref, ff, c)
    dq = np.abs(trial.q_true - ours.q_true).max(axis=0)
    # Loose: the measured (0.70, 1.23) mrad within a factor ~3 either way; far above the
    # integration errors (< 1e-7 rad), so the friction laws, not the integrators, differ.
    assert np.all(dq > 2e-4) and np.all(dq < 4e-3), dq
    # Without frictionloss the MuJoCo trial follows an arm without Coulomb friction, (0.27, 0.44)
    # rad from the analytic one: the switch matters.
    off = MujocoPlant(frictionloss=False).run_trial(ref, ff, c)
    assert np.all(np.abs(off.q_true - ours.q_true).max(axis=0) > 5 * dq)


def test_own_oracle_tracks_on_mujoco():
    ref = reference(2)
    mj = MujocoPlant()
    log = mj.run_trial(ref, mj.oracle(ref), HybridController())
    err = np.abs(log.q_true - ref.q).max(axis=0)
    # The oracle at mid-period, where the held torque acts: measured (0.24, 0.41) µrad, the
    # analytic plant's size; the instant oracle, held, lags by dt/2: (0.40, 0.59) mrad.
    assert np.all(err < 5e-6), err
    instant = mj.run_trial(ref, mj.oracle_at_instants(ref), HybridController())
    assert np.all(np.abs(instant.q_true - ref.q).max(axis=0) > 100 * err)


# ---------------------------------------------------------------------------------------------
# The protocol.
# ---------------------------------------------------------------------------------------------


def test_protocol_reset_axiom_and_log_layout():
    plant = MujocoPlant(conditions=PlantConditions.noise(seed=2))
    ref = reference(4)
    ff = plant.oracle(ref)
    log = plant.run_trial(ref, ff, HybridController(), trial=3)
    assert_log_layout(plant, log, ref, ff, trial=3)
    step = 2 * np.pi / plant.conditions.encoder_counts
    # Rounding to the nearest count: at most half a count (plus rounding of q/δ ~1e-16 relative).
    assert np.max(np.abs(log.q - log.q_true)) <= 0.5 * step * (1 + 1e-9)
    again = plant.run_trial(ref, ff, HybridController(), trial=3)
    np.testing.assert_array_equal(again.qd, log.qd)
    other = plant.run_trial(ref, ff, HybridController(), trial=4)
    assert not np.array_equal(other.q_true, log.q_true)  # drift and noise of another trial


def test_torque_limits_saturate():
    ref = reference(4)
    ff = np.tile([500.0, -500.0], (ref.n_samples, 1))
    plant = MujocoPlant(conditions=PlantConditions(saturation=True))
    limit = plant.conditions.torque_limit
    log = plant.run_trial(ref, ff, HybridController(torque_limit=(10.0, 70.0)))
    # Both limits act: the controller's 10 N·m on joint 1, the actuator's 20 N·m on joint 2.
    np.testing.assert_array_equal(log.torque[:, 0], 10.0)
    np.testing.assert_array_equal(log.torque[:, 1], -limit[1])


@pytest.mark.parametrize("path", [None, "no_actuators"])
def test_runaway_state_raises(tmp_path, monkeypatch, path):
    # MuJoCo would zero the huge control (motors) or reset the state (qfrc_applied) and go on.
    monkeypatch.chdir(tmp_path)  # its warning writes MUJOCO_LOG.TXT to the working directory
    plant = MujocoPlant(None if path is None else write(tmp_path, mjcf()))
    ref = reference(4)
    ff = np.full((ref.n_samples, 2), 1e200)
    with pytest.raises(BmcError, match=r"non-finite or unbounded at t = 0\.001 s"):
        plant.run_trial(ref, ff, HybridController())


# ---------------------------------------------------------------------------------------------
# User models.
# ---------------------------------------------------------------------------------------------

_BODY = """
<body name="b{i}" pos="{x} 0 0">
  <joint name="j{i}" type="{kind}" axis="0 0 1" damping="{d}"/>
  <inertial pos="{c} 0 0" mass="{m}" diaginertia="0.01 {inertia} {inertia}"/>
  {inner}
</body>"""


def mjcf(kinds=("hinge", "hinge"), actuators="", option='timestep="0.001" integrator="RK4"'):
    """A chain of the default arm's links with the given joint kinds (extra links repeat link 2)."""
    arm = TwoLinkArm()
    inner = ""
    for i in reversed(range(len(kinds))):
        j = min(i, 1)
        inner = _BODY.format(
            i=i + 1,
            x=0.0 if i == 0 else arm.link_length[0],
            kind=kinds[i],
            d=arm.viscous[j],
            c=arm.com[j],
            m=arm.mass[j],
            inertia=arm.inertia[j],
            inner=inner,
        )
    return (
        f'<mujoco><option {option} gravity="0 0 0"/><worldbody>{inner}</worldbody>'
        f"<actuator>{actuators}</actuator></mujoco>"
    )


def write(tmp_path, text, name="arm.xml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("actuators", "option"),
    [
        ("", 'timestep="0.001" integrator="RK4"'),  # torque applied as qfrc_applied
        (
            '<motor joint="j1" gear="2"/><motor joint="j2" gear="0.5"/>',
            'timestep="0.0005" integrator="RK4"',
        ),  # ctrl = u / gear, two physics steps a period
    ],
)
def test_user_model_with_two_hinges_runs(tmp_path, actuators, option):
    path = write(tmp_path, mjcf(actuators=actuators, option=option))
    user = MujocoPlant(path)
    shipped = MujocoPlant(frictionloss=False, armature=False)
    ref = reference(2)
    ff = shipped.oracle(ref)
    np.testing.assert_allclose(user.oracle(ref), ff, rtol=0, atol=TORQUE_TOL)
    c = HybridController()
    # The same arm (no armature, no frictionloss); a 0.5 ms step differs from the 1 ms one by
    # RK4's error on this smooth ODE (measured 1e-13 rad).
    np.testing.assert_allclose(
        user.run_trial(ref, ff, c).q_true, shipped.run_trial(ref, ff, c).q_true, atol=TRIAL_TOL
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            mjcf(("hinge", "slide")),
            r"expected one or more hinge joints and nothing else, found 2 joint\(s\) "
            r"\(hinge, slide\)",
        ),
        (mjcf(("free", "hinge")), r"found 2 joint\(s\) \(free, hinge\)"),
        ("<mujoco><worldbody/></mujoco>", r"found 0 joint\(s\) \(none\)"),
        (
            mjcf(actuators='<position joint="j1"/><motor joint="j2"/>'),
            r"expected actuator 0 to be a <motor>",
        ),
        (
            mjcf(actuators='<motor joint="j1"/>'),
            r"expected no actuators or 2 motors \(one per joint\), found 1",
        ),
        (
            mjcf(actuators='<motor joint="j1" ctrlrange="-1 1"/><motor joint="j2"/>'),
            "without ctrlrange/forcerange",
        ),
        (
            mjcf(actuators='<motor joint="j1"/><motor joint="j1"/>'),
            "one motor with a nonzero gear per joint",
        ),
        ("<mujoco><worldbody><bad/></worldbody></mujoco>", "could not load"),
    ],
)
def test_bad_user_model_raises(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(BmcError, match=r"MujocoPlant\.model_path: .*" + message) as info:
        MujocoPlant(path)
    assert "\n" not in str(info.value)  # one line


def test_bad_arguments_raise(tmp_path):
    with pytest.raises(BmcError, match=r"MujocoPlant\.model_path: expected an MJCF or URDF file"):
        MujocoPlant(tmp_path / "missing.xml")
    with pytest.raises(BmcError, match=r"MujocoPlant\.model_path: expected a path"):
        MujocoPlant(3)
    with pytest.raises(BmcError, match=r"MujocoPlant\.conditions\.stribeck: expected False"):
        MujocoPlant(conditions=PlantConditions(stribeck=True))
    with pytest.raises(BmcError, match=r"MujocoPlant\.conditions: expected a PlantConditions"):
        MujocoPlant(conditions="noise")
    with pytest.raises(BmcError, match=r"MujocoPlant\.frictionloss: expected True or False"):
        MujocoPlant(frictionloss="yes")
    with pytest.raises(BmcError, match=r"MujocoPlant\.timestep: expected a number > 0"):
        MujocoPlant(timestep=0.0)
    ref = reference(4)
    zero = np.zeros((ref.n_samples, 2))
    c = HybridController()
    for h in (7e-4, 2e-3):  # does not divide 1 ms; longer than it
        with pytest.raises(BmcError, match=r"MujocoPlant\.timestep: expected a step that divides"):
            MujocoPlant(timestep=h).run_trial(ref, zero, c)
    plant = MujocoPlant()
    with pytest.raises(BmcError, match="reference: expected a Reference"):
        plant.run_trial(ref.q, zero, c)
    with pytest.raises(BmcError, match="controller: expected a HybridController"):
        plant.run_trial(ref, zero, None)
    with pytest.raises(BmcError, match=r"run_trial\.feedforward: expected shape"):
        plant.run_trial(ref, zero[1:], c)
    with pytest.raises(BmcError, match="trial: expected an integer >= 0"):
        plant.run_trial(ref, zero, c, trial=-1)
    with pytest.raises(BmcError, match=r"inverse_dynamics\.qd: expected shape"):
        plant.inverse_dynamics(ref.q, ref.qd[1:], ref.qdd)
