"""Real arms through the pipeline (issue 15): the UR5 and the Panda of example-robot-data on
MuJoCo from their URDFs. Short runs only: a few trials per motion, one target; the demo
(`bmc demo --robot`) runs the full budget and all three targets."""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from bmc.cli import main
from bmc.experiments.arm import arm_targets, robot_files, run_arm
from bmc.files.envelope import load_envelope
from bmc.files.spec import load_spec
from bmc.structure.model import load_model
from helpers import skip_without_robots

pytest.importorskip("mujoco")
pytest.importorskip("pinocchio")
skip_without_robots()


@pytest.mark.parametrize(("robot", "joints", "motions"), [("ur5", 6, 17), ("panda", 7, 18)])
def test_shipped_basis_and_targets_stay_inside_the_arm(robot, joints, motions, tmp_path):
    """The designed spec and the envelope's targets, on the URDF written beside them: every
    basis motion and target inside the URDF's joint limits and below its speed limits."""
    spec = load_spec(robot_files(robot, tmp_path))
    assert spec.structure.n_joints == joints and len(spec.motions) == motions
    assert len(spec.motions) == spec.structure.required_motions() + 2  # two spares
    model = load_model(tmp_path / f"{robot}.urdf")
    envelope = load_envelope(tmp_path / f"{robot}_envelope.toml")
    assert [m.name for m in envelope.targets] == [m.name for m in arm_targets(robot)]
    for motion in (*spec.motions, *envelope.targets):
        t = np.linspace(0.0, motion.primitive.duration, 401)
        eta, eta_dot, _ = motion.primitive.derivatives(t)
        q = np.outer(eta, motion.scales) + motion.start
        assert np.all(q > model.lowerPositionLimit) and np.all(q < model.upperPositionLimit)
        alpha, _ = motion.time_scale.alpha_beta(t)
        speed = np.abs(np.outer(alpha * eta_dot, motion.scales))
        assert np.all(speed < model.velocityLimit), motion.name


def test_learn_on_the_ur5_plant_from_its_urdf(tmp_path):
    """`bmc learn --plant mujoco --model ur5.urdf`: one motion of the shipped spec, 4 trials."""
    spec = robot_files("ur5", tmp_path)
    head, first, *_ = spec.read_text().split("[[motion]]")
    one = tmp_path / "one.toml"
    one.write_text(head + "[[motion]]" + first)
    args = ["learn", str(one), "--out", str(tmp_path / "out"), "--plant", "mujoco", "--model",
            str(tmp_path / "ur5.urdf"), "--plant-condition", "noise", "--trials", "4"]  # fmt: skip
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert main(args) == 0
    doc = json.loads((tmp_path / "out" / "learning.json").read_text())
    assert doc["model"].endswith("ur5.urdf") and doc["condition"] == "noise"
    (motion,) = doc["motions"].values()
    # From a zero feedforward the arm sags under gravity (0.1 rad/s RMS velocity error on joints
    # 2 and 3); the CAD guess's inverse model cuts the error 2-6x a trial at first (measured
    # 10.7-fold after 4 trials, the first included).
    assert motion["trials"] == 4 and motion["fold"] > 4


def test_ur5_pipeline_short(tmp_path):
    """run_arm(robot="ur5") at 6 trials on target 1: the whole pipeline and its report section.

    The figures of the full budget are the demo's; here only what a short run must already
    show: exact composition, every method far better than PD, the metrics and the section."""
    from bmc.report.arm import arm_section, plot_arm_figures

    arm = run_arm(robot="ur5", trials=6, out=tmp_path, targets=arm_targets("ur5")[:1],
                  log_line=lambda line: None)  # fmt: skip
    m = arm.metrics
    assert (m["name"], m["model"], m["n_joints"], m["basis_motions"]) == ("ur5", "ur5.urdf", 6, 17)
    # Exact basis torques (MuJoCo's inverse dynamics, URDF damping 0) compose the exact torque:
    # the issue asks 1e-8 of peak (measured 1.7e-11).
    assert m["exact_composition_error"] < 1e-8
    assert m["basis_trials"] <= 17 * 6
    row = m["cases"]["1"]
    # Measured at 6 trials: BMC 59x, CTM 109x and ILC 20x better than PD alone (ILC on the
    # target has had 6 trials; BMC composes from 17 motions of 6 trials each).
    for method in ("BMC", "CTM", "ILC"):
        assert row[method]["vel_rms"] * 10 < row["PD"]["vel_rms"], method
    assert (tmp_path / "basis" / "ur5" / "basis.toml").is_file()
    assert (tmp_path / "robots" / "ur5" / "ur5_guess.urdf").is_file()
    section = arm_section(m, "figures")
    assert section.startswith("## A real arm: the UR5") and "figures/ur5_error.png" in section
    written = plot_arm_figures(arm, tmp_path / "figures")
    assert {p.name for p in written} >= {"ur5_tracking.png", "ur5_error.png", "ur5_band.svg"}


def test_demo_refuses_an_unknown_robot(capsys):
    with pytest.raises(SystemExit) as info:  # argparse's refusal, before any work
        main(["demo", "--robot", "ur5,kuka"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "expected one or more of ur5, panda" in err
