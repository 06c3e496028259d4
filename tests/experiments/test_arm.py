"""The three-joint example (bmc.experiments.arm) as `bmc demo --plant mujoco` runs it: learned
basis, composed targets, CTM and ILC on the targets, on MuJoCo under gravity."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("mujoco")


def test_three_joint_arm_end_to_end(mujoco_demo):
    """The demo's arm section (30 trials, every target of :func:`bmc.experiments.arm.arm_targets`;
    target 1 is learned and run exactly as by ``run_arm(targets=arm_targets()[:1])``: the plant
    keys its noise by seed and trial, not by what ran before)."""
    m = json.loads((mujoco_demo.out / "metrics.json").read_text())["arm3"]
    assert m["n_joints"] == 3 and m["n_unknowns"] == 25 and m["basis_motions"] == 10
    # Exact basis torques compose the exact torque (issue: 1e-6 of peak; measured 3.8e-12).
    assert m["exact_composition_error"] < 1e-8
    row = m["cases"]["1"]
    # Measured at 30 trials: BMC 1.06x ILC, 4.4x better than plain, PD 80x worse.
    assert row["BMC"]["vel_rms"] < 2.0 * row["ILC"]["vel_rms"]
    assert row["BMC"]["vel_rms"] * 2 < row["BMC_plain"]["vel_rms"]
    assert row["BMC"]["vel_rms"] * 20 < row["PD"]["vel_rms"]
    assert row["CTM"]["vel_rms"] * 20 < row["PD"]["vel_rms"]
    assert m["band_coverage"]["1"] >= 0.9
    assert any("[planar3] target 1:" in line for line in mujoco_demo.lines)
