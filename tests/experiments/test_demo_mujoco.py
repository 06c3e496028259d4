"""The pipeline on MuJoCo: ILC converges on every Table I motion, `bmc demo --plant mujoco` and
`bmc learn --plant mujoco` end to end, and the plant and condition flags' errors."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from bmc.cli import main
from bmc.experiments.demo import CONDITIONS, METHODS, MUJOCO_CONDITION, condition_plant
from bmc.experiments.learn import make_plant
from bmc.files.spec import default_spec_path, load_spec
from bmc.ilc.learner import Learner
from bmc.ilc.loop import learn
from bmc.plants.analytic import AnalyticPlant
from bmc.plants.mujoco import MujocoPlant, default_model_path
from helpers import one_motion_spec

# The shipped spec's own budget. Measured on the shipped MJCF (no noise), RMS velocity error of
# both joints, first -> best trial of 40: a 1.41 -> 7.5e-4 (1,880-fold), b 1.16 -> 5.1e-4
# (2,305-fold), c 1.00 -> 1.9e-3 (522-fold), d 0.83 -> 4.4e-3 (186-fold); MuJoCo's oracle leaves
# 1.5e-3, 1.4e-3, 1.1e-3, 7.0e-4 rad/s. Motions a and b end below the oracle (learning also learns
# the torque held over each period), c and d, slower (time scales 1.2 and 1.5, so a smaller first
# error), do not reach it in 40 trials (d does in 100: 7.5e-4). The bound is the issue's: each
# motion cuts its error 100-fold or comes within 2x of the oracle; d, the closest, has 1.9x margin.
ILC_TRIALS = 40
MIN_FOLD = 100.0
FLOOR_FACTOR = 2.0


@pytest.fixture(scope="module", autouse=True)
def _in_tmp(tmp_path_factory):
    # MuJoCo writes MUJOCO_LOG.TXT to the working directory when it warns: keep it out of the repo.
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(tmp_path_factory.mktemp("cwd"))
        yield


@pytest.fixture(scope="module")
def spec():
    return load_spec(default_spec_path())


@pytest.mark.parametrize("motion", ["a", "b", "c", "d"])
def test_ilc_converges_on_mujoco_for_every_table_i_motion(spec, motion):
    plant = make_plant("mujoco")
    learner = Learner(spec.learner.law, replace(spec.learner.settings, max_trials=ILC_TRIALS))
    ref = spec.reference(next(m for m in spec.motions if m.name == motion))
    result = learn(plant, ref, learner, spec.controller)
    assert result.success and result.backoffs == 0, result.message
    first = float(np.hypot(*result.record[0].qd_rms))
    best = float(np.hypot(*result.record[result.best_trial].qd_rms))
    oracle = plant.run_trial(ref, plant.oracle(ref), spec.controller, trial=0)
    floor = float(np.sqrt(np.mean(np.sum((oracle.qd_true - ref.qd) ** 2, axis=1))))
    assert first / best >= MIN_FOLD or best <= FLOOR_FACTOR * floor, (first, best, floor)


# ---------------------------------------------------------------------------------------------
# One mapping from names to plants.
# ---------------------------------------------------------------------------------------------


def test_condition_plants():
    plant = condition_plant(MUJOCO_CONDITION, seed=3)
    assert isinstance(plant, MujocoPlant) and plant.model_path is None
    assert plant.frictionloss and plant.armature
    c = plant.conditions
    assert not (c.drift or c.quantisation or c.velocity_noise or c.saturation or c.stribeck)
    for name in CONDITIONS:
        assert isinstance(condition_plant(name), AnalyticPlant), name
    noisy = make_plant("mujoco", condition="noise", seed=4).conditions
    assert noisy.drift and noisy.quantisation and noisy.velocity_noise and noisy.seed == 4


# ---------------------------------------------------------------------------------------------
# `bmc demo --plant mujoco`, reduced: 30 trials per learning run, the paper condition beside it.
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def demo_out(mujoco_demo):
    return mujoco_demo.out


def test_demo_mujoco_rows(demo_out, mujoco_demo):
    metrics = json.loads((demo_out / "metrics.json").read_text())
    assert metrics["trials"] == mujoco_demo.trials
    conds = metrics["conditions"]
    assert list(conds) == ["paper", MUJOCO_CONDITION]
    assert conds["paper"]["plant"] == "analytic" and conds["paper"]["model"] is None
    mj = conds[MUJOCO_CONDITION]
    assert mj["plant"] == "mujoco" and mj["model"] == default_model_path()
    assert sorted(mj["cases"]) == ["1", "2", "3", "4", "5"]
    for row in mj["cases"].values():
        assert sorted(row) == sorted(METHODS)
    basis = demo_out / "basis" / MUJOCO_CONDITION / "basis.toml"
    assert main(["check", "--basis", str(basis)]) == 0


def test_demo_mujoco_report(demo_out):
    md = (demo_out / "report.md").read_text()
    assert re.search(rf"^\| {MUJOCO_CONDITION} +\| .* [0-5]/5 +\|$", md, flags=re.M)
    assert f"**{MUJOCO_CONDITION}** runs the same pipeline on MuJoCo" in md
    assert md.count(f"### {MUJOCO_CONDITION}\n") == 2  # velocity and angle tables
    assert f"\n| {MUJOCO_CONDITION} " in md  # a row of CTM's constants (columns padded)
    html = (demo_out / "report.html").read_text()
    assert f"<h3>{MUJOCO_CONDITION}</h3>" in html


def test_demo_mujoco_physics(demo_out):
    """Feedback alone is the worst method with a structure or a model in every case, on MuJoCo as
    on the analytic arm (GP, which has neither, may be worse)."""
    conds = json.loads((demo_out / "metrics.json").read_text())["conditions"]
    for name, cond in conds.items():
        for case, row in cond["cases"].items():
            for key in ("vel_rms", "pos_rms"):
                worst = max(row[m][key] for m in METHODS if m != "GP")
                assert row["PD"][key] == worst, (name, case, key)


# ---------------------------------------------------------------------------------------------
# `bmc learn --plant mujoco` and the flags' errors.
# ---------------------------------------------------------------------------------------------


def test_learn_on_mujoco_records_the_model_and_refuses_another_plant_on_resume(tmp_path, capsys):
    spec = one_motion_spec(tmp_path / "spec.toml")
    out = tmp_path / "out"
    assert main(["learn", str(spec), "--plant", "mujoco", "--trials", "3", "--out", str(out)]) == 0
    assert "plant: mujoco" in capsys.readouterr().out
    doc = json.loads((out / "learning.json").read_text())
    assert doc["plant"] == "mujoco" and doc["model"] == default_model_path()
    assert len(doc["model_sha256"]) == 64 and doc["motions"]["a"]["trials"] == 3
    # The checkpoints were made on MuJoCo: the analytic plant must not resume them.
    assert main(["learn", str(spec), "--trials", "3", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "other settings (model_sha256: saved" in err[0], err


def two_slides_and_a_hinge(tmp_path: Path) -> Path:
    path = tmp_path / "three.xml"
    body = '<body><joint type="{}" axis="0 0 1"/><geom size="0.1" mass="1"/>{}</body>'
    inner = body.format("hinge", "")
    for kind in ("slide", "hinge"):
        inner = body.format(kind, inner)
    path.write_text(f"<mujoco><worldbody>{inner}</worldbody></mujoco>")
    return path


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["learn", "--plant", "mujoco", "--plant-condition", "stribeck"], "no Stribeck"),
        (["learn", "--plant", "mujoco", "--plant-condition", "realistic"], "got 'realistic'"),
        (["learn", "--plant", "mujoco", "--plant-condition", "rotor"], "armature"),
        (["learn", "--model", "MODEL"], "--model: expected --plant mujoco"),
        (["learn", "--plant", "mujoco", "--model", "MODEL"], "found 3 joint(s)"),
        (["demo", "--conditions", MUJOCO_CONDITION], "only with --plant mujoco"),
        (["demo", "--model", "MODEL"], "--model: expected --plant mujoco"),
        (["demo", "--plant", "mujoco", "--model", "MODEL"], "found 3 joint(s)"),
        (["demo", "--plant", "mujoco", "--model", "MODEL", "--conditions", "paper"], "condition"),
    ],
)
def test_plant_flag_errors_are_one_line(tmp_path, capsys, args, message):
    model = str(two_slides_and_a_hinge(tmp_path))
    out = tmp_path / "out"
    argv = [model if a == "MODEL" else a for a in args] + ["--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("bmc: error:") and message in err[0], err
    assert not out.exists()  # refused before any work
