"""Warm starts through files: `bmc ilc init --from-basis/--from-guess`, `bmc learn --warm-start`."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from bmc.basis import BasisSet
from bmc.cli import main
from bmc.experiments.exact import exact_basis
from bmc.files.basis import load_basis, save_basis
from bmc.files.columns import read_csv, write_csv
from bmc.files.ptable_cache import cached_robust_p_table
from bmc.files.spec import load_spec
from bmc.files.warm import basis_digest
from bmc.ilc.warm import composed_feedforward, guess_feedforward
from bmc.motion.paper import table_i
from bmc.plants.analytic import demo_plant
from bmc.plants.two_link import TwoLinkArm
from helpers import reduced_spec

# A motion of the class that is no basis motion (Table II's case 2, within Table I's reach).
TARGET = """
[[motion]]
name = "two"
scales = [0.8, 1.2]
start_deg = [-30.0, 10.0]
time_scale = { kind = "linear", rate = 1.25 }
"""


@pytest.fixture(scope="module")
def basis_path(tmp_path_factory) -> Path:
    """Table I with the default arm's exact torques, held at 1 kHz, as files."""
    path = tmp_path_factory.mktemp("basis") / "basis.toml"
    basis = exact_basis(TwoLinkArm(), table_i(), held=True)
    save_basis(path, BasisSet(basis.motions, basis.structure, basis.hold_rate_hz))
    return path


def _target_spec(tmp_path: Path, edit=None) -> Path:
    path = reduced_spec(tmp_path / "target.toml", ())
    text = path.read_text() + TARGET
    for old, new in edit or ():
        assert old in text
        text = text.replace(old, new)
    path.write_text(text)
    return path


def _torque(path: Path) -> np.ndarray:
    cols = read_csv(path, ["t_s", "tau1_Nm", "tau2_Nm", "trial"])
    assert np.all(cols["trial"] == 0)
    return np.column_stack((cols["tau1_Nm"], cols["tau2_Nm"]))


def _meta(state: Path) -> dict:
    return json.loads((state / "state.json").read_text())["meta"]


def test_init_from_basis_writes_the_composition_and_records_it(tmp_path, basis_path, capsys):
    spec_path, state = _target_spec(tmp_path), tmp_path / "s"
    argv = ["ilc", "init", str(spec_path), "--state", str(state)]
    assert main([*argv, "--from-basis", str(basis_path)]) == 0
    assert "composed from" in capsys.readouterr().out
    spec = load_spec(spec_path)
    ref = spec.reference(spec.motions[0])
    table = cached_robust_p_table(load_basis(basis_path), basis_path).table
    np.testing.assert_array_equal(
        _torque(state / "feedforward_000.csv"), composed_feedforward(table, spec.motions[0], ref)
    )
    assert _meta(state)["start"] == {
        "kind": "basis",
        "basis": str(basis_path.resolve()),
        "basis_sha256": basis_digest(basis_path),
        "solver": "robust",
    }
    # The first trial of the composed start tracks far better than the zero start's.
    plant = demo_plant("paper")
    warm = plant.run_trial(ref, _torque(state / "feedforward_000.csv"), spec.controller, trial=0)
    zero = plant.run_trial(ref, np.zeros_like(ref.q), spec.controller, trial=0)
    assert np.max(np.abs(warm.q - ref.q)) < np.max(np.abs(zero.q - ref.q)) / 50
    # And a step of it runs under the warm learner.
    log = tmp_path / "log.csv"
    cols = {"t_s": warm.t, "trial": np.zeros(warm.t.size, dtype=int), "q1_rad": warm.q[:, 0],
            "q2_rad": warm.q[:, 1]}  # fmt: skip
    write_csv(log, cols)
    assert main(["ilc", "step", "--state", str(state), "--log", str(log)]) == 0
    assert (state / "feedforward_001.csv").exists()


def test_init_from_guess_writes_eq5_with_the_laws_guess(tmp_path):
    spec_path, state = _target_spec(tmp_path), tmp_path / "s"
    assert main(["ilc", "init", str(spec_path), "--state", str(state), "--from-guess"]) == 0
    spec = load_spec(spec_path)
    ref = spec.reference(spec.motions[0])
    expected = guess_feedforward(spec.learner.law, ref)
    np.testing.assert_array_equal(_torque(state / "feedforward_000.csv"), expected)
    assert _meta(state)["start"] == {
        "kind": "guess",
        "law": "inverse_model",
        "guess": {"a11": 4.0, "a22": 0.8, "a": 0.9},
    }


def test_zero_start_is_recorded_and_the_options_exclude_each_other(tmp_path, basis_path, capsys):
    spec_path = _target_spec(tmp_path)
    assert main(["ilc", "init", str(spec_path), "--state", str(tmp_path / "z")]) == 0
    assert _meta(tmp_path / "z")["start"] == {"kind": "zero"}
    both = ["--from-guess", "--from-basis", str(basis_path)]
    with pytest.raises(SystemExit) as exc:  # argparse's refusal
        main(["ilc", "init", str(spec_path), "--state", str(tmp_path / "b"), *both])
    assert exc.value.code == 2
    assert "not allowed with" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("edit", "guess", "expected"),
    [
        ([('kind = "inverse_model"', 'kind = "arimoto"\nphi = [1.4, 0.4]\n#'),
          ("guess = {", "# guess = {"), ("guess_scale =", "# guess_scale =")], True,
         r'law.kind: a guess start needs .* kind = "inverse_model"'),
        ([("torque_limit_Nm = [60.0, 20.0]", "torque_limit_Nm = [6.0, 2.0]")], False,
         "torque_limit_Nm = 6 N·m"),
        ([("amplitude_deg = 80.0", "amplitude_deg = 70.0")], False,
         "cannot compose motion 'two'.*primitive"),
    ],
    ids=["law-without-guess", "beyond-torque-limit", "other-primitive"],
)  # fmt: skip
def test_a_start_that_cannot_be_made_writes_nothing(
    tmp_path, basis_path, capsys, edit, guess, expected
):
    spec_path, state = _target_spec(tmp_path, edit), tmp_path / "s"
    start = ["--from-guess"] if guess else ["--from-basis", str(basis_path)]
    assert main(["ilc", "init", str(spec_path), "--state", str(state), *start]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("bmc: error:")
    assert re.search(expected, err[0]), err[0]
    assert not state.exists()


def test_a_far_off_log_names_the_limit_that_accepts_it(tmp_path, capsys):
    spec_path, state = _target_spec(tmp_path), tmp_path / "s"
    assert main(["ilc", "init", str(spec_path), "--state", str(state)]) == 0
    spec = load_spec(spec_path)
    ref = spec.reference(spec.motions[0])
    q = ref.q.copy()
    q[:, 0] += 1.66 * np.sin(np.pi * ref.t / ref.t[-1])  # the 1.66 rad of issue 14's first trial
    log = tmp_path / "log.csv"
    write_csv(log, {"t_s": ref.t, "trial": np.zeros(ref.t.size, dtype=int), "q1_rad": q[:, 0],
                    "q2_rad": q[:, 1]})  # fmt: skip
    step = ["ilc", "step", "--state", str(state), "--log", str(log)]
    capsys.readouterr()
    assert main(step) == 2
    line = capsys.readouterr().err.strip()
    assert "\n" not in line and "limit max_error_rad = 1.5" in line
    assert "--max-error-rad 1.7 accepts it" in line
    assert main([*step, "--max-error-rad", "1.7"]) == 0


def test_learn_warm_start_records_the_start_and_refuses_resuming_another(
    tmp_path, basis_path, capsys
):
    spec_path, out = _target_spec(tmp_path), tmp_path / "out"
    learn = ["learn", str(spec_path), "--out", str(out), "--trials", "3"]
    assert main([*learn, "--warm-start", str(basis_path)]) == 0
    doc = json.loads((out / "learning.json").read_text())
    assert doc["start"]["kind"] == "basis" and doc["start"]["basis_sha256"] == basis_digest(
        basis_path
    )
    assert np.linalg.norm(doc["motions"]["two"]["first_qd_rms_rad_s"]) < 0.05
    capsys.readouterr()
    assert main([*learn, "--warm-start", "guess"]) == 2
    err = capsys.readouterr().err
    assert "checkpoint was made with other settings (start:" in err
    zero = tmp_path / "zero"
    assert main(["learn", str(spec_path), "--out", str(zero), "--trials", "1"]) == 0
    assert json.loads((zero / "learning.json").read_text())["start"] == {"kind": "zero"}
