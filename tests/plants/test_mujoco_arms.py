"""MuJoCo plants, ILC and identification for arms of any number of joints (issue: any serial arm).

Cross-checks against Pinocchio, which bmc did not write either: MuJoCo's inverse dynamics and
mass matrix of the shipped three-joint arm and of a six-joint arm equal Pinocchio's RNEA and CRBA
of the same MJCF; the model-regressor identification recovers the arm's base parameters from its
own trial logs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.experiments.arm import ARM_MODEL, arm_spec_path, arm_targets
from bmc.files.spec import load_spec
from bmc.identify.ctm import ctm_torque
from bmc.identify.model import estimate_model
from bmc.ilc.laws import ModelInertiaGuess
from bmc.plants.analytic import PlantConditions
from bmc.plants.mujoco import MujocoPlant, default_model_path
from bmc.structure import ModelStructure
from bmc.structure.model import load_model
from bmc.trial import Reference, quintic_reference
from helpers import TEST_DATA

pin = pytest.importorskip("pinocchio")

PLANAR3 = default_model_path(ARM_MODEL)
ARM6 = str(TEST_DATA / "arm6.xml")
MODELS = {"planar3": PLANAR3, "arm6": ARM6}

# Both sides run exact recursive algorithms on the same numbers (measured 1.8e-15 and 7.1e-15
# N·m on torques of 11-16 N·m): 1e-10 leaves room for rounding and nothing else.
TORQUE_TOL = 1e-10


def _states(n: int, size: int = 7, seed: int = 1):
    rng = np.random.default_rng(seed)
    return tuple(rng.uniform(-2.0, 2.0, (size, n)) for _ in range(3))


def _pinocchio_torque(path, q, qd, qdd, gravity: bool, damping) -> np.ndarray:
    model = load_model(path)  # reads armature as Pinocchio's rotor inertia
    if not gravity:
        model.gravity = pin.Motion.Zero()
    data = model.createData()
    rigid = np.array([pin.rnea(model, data, *x) for x in zip(q, qd, qdd, strict=True)])
    return rigid + damping * qd


@pytest.mark.parametrize("name", list(MODELS))
@pytest.mark.parametrize("gravity", [True, False])
def test_inverse_dynamics_equals_pinocchio(name, gravity):
    plant = MujocoPlant(MODELS[name], frictionloss=False, gravity=gravity)
    q, qd, qdd = _states(plant.n_joints)
    expected = _pinocchio_torque(MODELS[name], q, qd, qdd, gravity, plant.model.dof_damping.copy())
    np.testing.assert_allclose(
        plant.inverse_dynamics(q, qd, qdd), expected, rtol=0, atol=TORQUE_TOL
    )
    if gravity:  # gravity does act: off, the torque differs
        off = MujocoPlant(MODELS[name], frictionloss=False, gravity=False)
        assert np.max(np.abs(off.inverse_dynamics(q, qd, qdd) - expected)) > 1.0


def test_model_inertia_guess_is_mujocos_mass_matrix():
    import mujoco

    plant = MujocoPlant(ARM6)
    q = _states(6)[0]
    guess = ModelInertiaGuess(ARM6)
    data = mujoco.MjData(plant.model)
    full = np.empty((6, 6))
    for qi, h in zip(q, guess.mass_matrix(q), strict=True):
        data.qpos[:] = qi
        mujoco.mj_forward(plant.model, data)
        mujoco.mj_fullM(plant.model, data, full)
        np.testing.assert_allclose(h, full, rtol=0, atol=1e-12)  # CRBA on both sides
    assert guess.n_joints == 6


def _reference(n: int) -> Reference:
    scales = (0.8, -1.0, 1.2, 0.6, -0.7, 0.9)[:n]
    starts = (-20.0, 30.0, -10.0, 15.0, -25.0, 5.0)[:n]
    return quintic_reference(scales=scales, start_deg=starts, slope=1.25)


@pytest.mark.parametrize("name", list(MODELS))
def test_oracle_trial_tracks_and_repeats(name):
    plant = MujocoPlant(MODELS[name], conditions=PlantConditions.noise(3))
    n = plant.n_joints
    ref = _reference(n)
    controller = HybridController(np.full(n, 2.0), np.full(n, 30.0))
    oracle = plant.run_trial(ref, plant.oracle(ref), controller, trial=4)
    pd = plant.run_trial(ref, np.zeros_like(ref.q), controller, trial=4)

    def rms(log):
        return np.sqrt(np.mean((log.qd_true - ref.qd) ** 2))

    # The oracle ignores the torque's hold over each period and the noise; PD alone lags by
    # tenths of rad/s. Measured ratios 60-300; 20 says the feedforward does the work.
    assert rms(oracle) * 20 < rms(pd)
    again = plant.run_trial(ref, plant.oracle(ref), controller, trial=4)
    np.testing.assert_array_equal(again.q, oracle.q)  # the same (seed, trial), the same trial
    assert oracle.q.shape == (ref.n_samples, n)
    assert np.any(oracle.q != oracle.q_true)  # quantisation and noise reach the measurement


def test_joint_counts_must_match():
    plant = MujocoPlant(PLANAR3)
    ref = _reference(3)
    with pytest.raises(BmcError, match=r"controller: expected gains for 3 joints .*got 2"):
        plant.run_trial(ref, np.zeros_like(ref.q), HybridController())
    two = quintic_reference()
    with pytest.raises(BmcError, match=r"reference: expected 3 joints .*got 2"):
        plant.run_trial(two, np.zeros_like(two.q), HybridController((1, 1, 1), (9, 9, 9)))
    limited = MujocoPlant(PLANAR3, conditions=PlantConditions(saturation=True))
    with pytest.raises(BmcError, match=r"PlantConditions\.torque_limit: expected 3 values"):
        limited.run_trial(ref, np.zeros_like(ref.q), HybridController((1, 1, 1), (9, 9, 9)))
    with pytest.raises(BmcError, match=r"MujocoPlant\.gravity: expected True or False"):
        MujocoPlant(PLANAR3, gravity=1)


def test_model_identification_recovers_base_parameters():
    """Trials on the arm (frictionloss off, no noise) give back its base parameters."""
    plant = MujocoPlant(PLANAR3, frictionloss=False)
    structure = ModelStructure.from_file(PLANAR3, coulomb=False)
    spec = load_spec(arm_spec_path())
    logs = []
    for motion in spec.motions[:6]:
        ref = spec.reference(motion)
        logs.append(plant.run_trial(ref, plant.oracle(ref), spec.controller))
    ident = estimate_model(logs, structure)
    assert ident.success, ident.message
    model = load_model(PLANAR3)
    theta = np.concatenate([model.inertias[k].toDynamicParameters() for k in range(1, 4)])
    truth = structure.constants(
        theta, rotor=plant.model.dof_armature, viscous=plant.model.dof_damping
    )
    estimate = structure.constants(
        ident.theta[:30], rotor=ident.theta[30:33], viscous=ident.theta[33:36]
    )
    # The Savitzky-Golay derivatives of the logged angles err by ~1e-4 relative (identify.py's
    # notes); the base parameters come back to that order (measured 3e-5 of the largest).
    np.testing.assert_allclose(estimate, truth, rtol=0, atol=1e-3 * np.abs(truth).max())
    target = arm_targets()[0]
    exact = plant.oracle(spec.reference(target))
    ctm = ctm_torque(ident, target, spec.rate_hz)
    assert np.max(np.abs(ctm - exact)) < 1e-3 * np.abs(exact).max()


def test_model_identification_rejects_other_arms():
    structure = ModelStructure.from_file(PLANAR3)
    ref = quintic_reference()
    log = MujocoPlant().run_trial(ref, np.zeros_like(ref.q), HybridController())
    with pytest.raises(BmcError, match=r"logs\[0\]: expected 3 joints \(the structure's\), got 2"):
        estimate_model([log], structure)


def test_three_joint_session_through_files(tmp_path):
    """`bmc ilc init` / `step` on the three-joint spec: one column per joint, models found."""
    from bmc.cli import main
    from bmc.files.columns import joint_array, joint_columns, read_csv, write_csv

    state = tmp_path / "state"
    motion = ["--motion", "m1"]
    assert main(["ilc", "init", str(arm_spec_path()), "--state", str(state), *motion]) == 0
    names = ["t_s", *joint_columns("q", "rad", 3), *joint_columns("qd", "rad_s", 3)]
    assert (state / "reference.csv").read_text().startswith(",".join(names) + "\n")
    spec = load_spec(arm_spec_path())
    ref = spec.reference(spec.motion("m1"))
    plant = MujocoPlant(PLANAR3)
    feedforward = state / "feedforward_000.csv"
    for trial in range(2):
        cols = read_csv(feedforward, ["t_s", *joint_columns("tau", "Nm", 3)])
        ff = joint_array(cols, "tau", "Nm", 3)
        log = plant.run_trial(ref, ff, spec.controller, trial=trial)
        # The runner echoes the trial number of the feedforward it ran.
        write_csv(tmp_path / "log.csv", {"t_s": log.t, "trial": np.full(log.t.size, trial),
                                         "q1_rad": log.q[:, 0], "q2_rad": log.q[:, 1],
                                         "q3_rad": log.q[:, 2]})  # fmt: skip
        # The session's copy of the spec names planar3.xml relative to the original's folder.
        assert main(["ilc", "step", "--state", str(state), "--log", str(tmp_path / "log.csv")]) == 0
        feedforward = state / f"feedforward_{trial + 1:03d}.csv"
    errors = read_csv(state / "errors.csv", ["trial", "qd1_rms_rad_s", "qd3_rms_rad_s"])
    # Learning from zero feedforward: the second trial tracks better than the first.
    assert errors["qd1_rms_rad_s"][1] < errors["qd1_rms_rad_s"][0]
    write_csv(tmp_path / "bad.csv", {"t_s": log.t, "q1_rad": log.q[:, 0], "q2_rad": log.q[:, 1]})
    assert main(["ilc", "step", "--state", str(state), "--log", str(tmp_path / "bad.csv")]) == 2


def test_ilc_learns_on_the_six_joint_arm_under_gravity():
    """The inverse-model law with the model file's inertia guess, on six joints with gravity."""
    from bmc.ilc.laws import InverseModelLaw, QFilter
    from bmc.ilc.learner import Learner, LearnerSettings
    from bmc.ilc.loop import learn

    plant = MujocoPlant(ARM6)
    ref = _reference(6)
    kv = np.array([3.0, 3.0, 1.5, 0.3, 0.3, 0.1])
    controller = HybridController(kv, 20.0 * kv)
    law = InverseModelLaw(ModelInertiaGuess(ARM6), 0.5, controller, QFilter(20.0))
    result = learn(plant, ref, Learner(law, LearnerSettings(max_trials=20)), controller)
    # Measured 89-fold in 20 trials (zero feedforward sags by tenths of rad/s under gravity).
    assert result.fold > 30
    assert result.tau.shape == (ref.n_samples, 6)


def test_motors_listed_in_another_order_drive_their_own_joints(tmp_path):
    """Each joint's torque goes to the motor on that joint, whatever the motors' order."""
    text = Path(PLANAR3).read_text()
    motors = [line for line in text.splitlines() if "<motor name=" in line]
    shuffled = text
    for old, new in zip(motors, (motors[2], motors[0], motors[1]), strict=True):
        shuffled = shuffled.replace(old, new.replace("motor", "MOTOR", 1), 1)
    path = tmp_path / "planar3.xml"
    path.write_text(shuffled.replace("MOTOR", "motor"))
    ref = _reference(3)
    controller = HybridController((3.0, 1.2, 0.4), (60.0, 25.0, 8.0))
    plant, reordered = MujocoPlant(PLANAR3), MujocoPlant(path)
    assert list(reordered.model.actuator_trnid[:, 0]) == [2, 0, 1]
    ff = plant.oracle(ref)
    np.testing.assert_array_equal(
        reordered.run_trial(ref, ff, controller).q_true, plant.run_trial(ref, ff, controller).q_true
    )


def test_a_runaway_state_is_caught_without_mujocos_warnings():
    """The control step itself refuses a state beyond 1e10 (MuJoCo may not warn first), and a
    state after one of the warnings it is given to watch (and only those)."""
    from bmc.plants.mujoco import _control_step

    refs, gains, noise = np.zeros((1, 3, 1)), np.ones((5, 1)), np.zeros((1, 1))
    log, force, motors = np.empty((1, 6, 1)), np.zeros(1), np.zeros(1, dtype=np.int64)
    warnings, kinds = np.zeros(7, dtype=np.int32), np.array([3, 4, 5, 6])
    args = (refs, gains, noise, 0.0, 0.0, False, log, force, motors, warnings, kinds)
    assert _control_step(0, np.array([1.0]), np.array([2.0]), *args)
    assert not _control_step(0, np.array([1.0]), np.array([2e10]), *args)
    assert not _control_step(0, np.array([np.nan]), np.array([0.0]), *args)
    warnings[2] = 1  # a warning not watched
    assert _control_step(0, np.array([1.0]), np.array([2.0]), *args)
    warnings[5] = 1
    assert not _control_step(0, np.array([1.0]), np.array([2.0]), *args)


def test_model_inertia_guess_reads_continuous_joints_and_caches_safely(tmp_path):
    urdf = (TEST_DATA / "planar3.urdf").read_text()
    bounded = ModelInertiaGuess(TEST_DATA / "planar3.urdf")
    path = tmp_path / "cont.urdf"
    path.write_text(urdf.replace('type="revolute"', 'type="continuous"'))
    continuous = ModelInertiaGuess(path)  # Pinocchio's configuration is (cos, sin) per joint
    q = _states(3)[0]
    h = continuous.mass_matrix(q)
    np.testing.assert_allclose(h, bounded.mass_matrix(q), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="read-only"):
        h[0, 0, 0] = 999.0
    q2 = q.copy()
    q2[3, 1] += 1e-3  # another reference is computed afresh, not taken from the cache
    assert not np.array_equal(continuous.mass_matrix(q2), h)
    with pytest.raises(BmcError, match=r"^law\.guess_model: file not found"):
        ModelInertiaGuess(tmp_path / "missing.xml")


def test_sessions_step_every_joint_and_older_sessions_still_step(tmp_path, capsys):
    import json

    from bmc.cli import main
    from bmc.files.columns import write_csv

    state = tmp_path / "state"
    assert main(["ilc", "init", str(arm_spec_path()), "--state", str(state), "--motion", "m2"]) == 0
    spec = load_spec(arm_spec_path())
    ref = spec.reference(spec.motion("m2"))
    log = MujocoPlant(PLANAR3).run_trial(ref, np.zeros_like(ref.q), spec.controller)
    write_csv(
        tmp_path / "log.csv",
        {
            "t_s": log.t,
            "trial": np.zeros(log.t.size, dtype=int),
            **{f"q{j + 1}_rad": log.q[:, j] for j in range(3)},
        },
    )
    doc = json.loads((state / "state.json").read_text())
    del doc["meta"]["folder"]  # as a session begun before specs could name model files
    (state / "state.json").write_text(json.dumps(doc))
    (state / "planar3.xml").write_bytes(Path(PLANAR3).read_bytes())  # beside its spec copy
    capsys.readouterr()
    assert main(["ilc", "step", "--state", str(state), "--log", str(tmp_path / "log.csv")]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert line.count(",") == 4  # three joints' velocity errors and three joints' angle errors


def test_joint_count_mismatch_is_refused_before_any_work(tmp_path, capsys):
    from bmc.cli import main

    out = tmp_path / "out"
    spec = str(arm_spec_path())
    assert main(["learn", spec, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "the spec's motions and gains have 3 joints, the analytic arm has 2" in err
    assert "--plant mujoco --model FILE.xml" in err and not out.exists()
    assert main(["demo", "--plant", "mujoco", "--model", PLANAR3, "--out", str(out)]) == 2
    assert "the MJCF" in capsys.readouterr().err and not out.exists()
