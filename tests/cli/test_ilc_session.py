"""A real robot, trial by trial, through files: `bmc ilc init` / `bmc ilc step`."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from bmc.cli import main
from bmc.files.columns import read_csv, write_csv
from bmc.files.spec import load_spec
from bmc.ilc.loop import learn
from bmc.plants.analytic import demo_plant
from bmc.trial import Reference
from helpers import reduced_spec

TRIALS = 12


@pytest.fixture
def session(tmp_path):
    spec = reduced_spec(tmp_path / "motion.toml", ("b",), max_trials=TRIALS)
    state = tmp_path / "state"
    assert main(["ilc", "init", str(spec), "--state", str(state)]) == 0
    return spec, state


def _reference(state: Path) -> Reference:
    cols = read_csv(state / "reference.csv", ["t_s", "q1_rad", "q2_rad", "qd1_rad_s", "qd2_rad_s"])
    q = np.column_stack((cols["q1_rad"], cols["q2_rad"]))
    qd = np.column_stack((cols["qd1_rad_s"], cols["qd2_rad_s"]))
    return Reference(cols["t_s"], q, qd)


def _feedforward(path: Path) -> np.ndarray:
    cols = read_csv(path, ["t_s", "tau1_Nm", "tau2_Nm"])
    return np.column_stack((cols["tau1_Nm"], cols["tau2_Nm"]))


def _robot_trial(plant, ref, ff, trial, path: Path, velocities=True) -> None:
    """The 'robot': run one trial and log it as a user would (the measured signals only)."""
    log = plant.run_trial(
        ref, ff, load_spec(path.parent / "state" / "spec.toml").controller, trial=trial
    )
    # The runner echoes the trial number of the feedforward it ran.
    cols = {"t_s": log.t, "trial": np.full(log.t.size, trial), "q1_rad": log.q[:, 0],
            "q2_rad": log.q[:, 1]}  # fmt: skip
    if velocities:
        cols.update(qd1_rad_s=log.qd[:, 0], qd2_rad_s=log.qd[:, 1])
    write_csv(path, cols)


def _snapshot(state: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(state.iterdir())}


def test_init_writes_reference_and_first_feedforward(session):
    _, state = session
    ref = _reference(state)
    assert ref.n_samples == 2001 and ref.t[-1] == 2.0
    assert (
        (state / "reference.csv").read_text().startswith("t_s,q1_rad,q2_rad,qd1_rad_s,qd2_rad_s\n")
    )
    ff = state / "feedforward_000.csv"
    assert ff.read_text().startswith("t_s,tau1_Nm,tau2_Nm,trial\n0.0,0.0,0.0,0\n")
    np.testing.assert_array_equal(_feedforward(ff), 0.0)


def test_init_refuses_an_existing_session_and_an_ambiguous_spec(session, tmp_path, capsys):
    spec, state = session
    assert main(["ilc", "init", str(spec), "--state", str(state)]) == 2
    two = reduced_spec(tmp_path / "two.toml", ("a", "b"))
    assert main(["ilc", "init", str(two), "--state", str(tmp_path / "s2")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("bmc: error:") for e in err)
    assert "already holds" in err[0] and "--motion" in err[1]


@pytest.mark.parametrize("velocities", [True, False])
def test_step_loop_converges_like_the_in_memory_learner(session, tmp_path, velocities):
    spec_path, state = session
    plant = demo_plant("paper", 0)
    ref = _reference(state)
    ff_path = state / "feedforward_000.csv"
    for k in range(TRIALS):
        log = tmp_path / f"trial{k}.csv"
        _robot_trial(plant, ref, _feedforward(ff_path), k, log, velocities)
        assert main(["ilc", "step", "--state", str(state), "--log", str(log)]) == 0
        ff_path = state / (f"feedforward_{k + 1:03d}.csv" if k + 1 < TRIALS else "learned.csv")
    errors = read_csv(state / "errors.csv", ["trial", "qd1_rms_rad_s", "qd2_rms_rad_s"])
    assert errors["trial"].tolist() == list(range(TRIALS))
    # The same law and settings in memory, on the spec's own (unrounded) reference and signals.
    spec = load_spec(spec_path)
    mem_ref = spec.reference(spec.motions[0])
    if velocities:
        mem = learn(plant, mem_ref, spec.learner, spec.controller)
        mem_qd = np.array([r.qd_rms for r in mem.record])
    else:
        # Without velocity columns both differentiate the angles.
        learner = spec.learner
        state_ = learner.start(mem_ref.n_samples)
        while state_.status == "running":
            log = plant.run_trial(mem_ref, state_.tau, spec.controller, trial=state_.trial)
            state_ = learner.advance(state_, mem_ref, log.q)
        mem_qd = np.array([r.qd_rms for r in state_.record])
    file_qd = np.column_stack((errors["qd1_rms_rad_s"], errors["qd2_rms_rad_s"]))
    # CSVs hold exact doubles, so the file loop repeats the in-memory learner to rounding (1e-13).
    np.testing.assert_allclose(file_qd, mem_qd, rtol=1e-13)
    assert file_qd[-1].max() < file_qd[0].min() / 20  # it learned: ~100-fold in 12 trials
    learned = _feedforward(state / "learned.csv")
    assert learned.shape == (ref.n_samples, 2)
    # Learning has stopped: one more step is refused and changes nothing.
    before = _snapshot(state)
    assert main(["ilc", "step", "--state", str(state), "--log", str(tmp_path / "trial0.csv")]) == 2
    assert _snapshot(state) == before


def _good_log(tmp_path, state) -> dict[str, np.ndarray]:
    plant = demo_plant("paper", 0)
    ref = _reference(state)
    _robot_trial(plant, ref, _feedforward(state / "feedforward_000.csv"), 0, tmp_path / "good.csv")
    return read_csv(
        tmp_path / "good.csv", ["t_s", "trial", "q1_rad", "q2_rad", "qd1_rad_s", "qd2_rad_s"]
    )


def _drop(cols, rows):
    return {k: np.delete(v, rows) for k, v in cols.items()}


BAD_LOGS = {
    "missing samples": (lambda c: _drop(c, [700, 701]), "missing samples"),
    "wrong length": (lambda c: _drop(c, np.arange(1900, 2001)), "wrong length"),
    "time base": (lambda c: {**c, "t_s": c["t_s"] * 1000.0}, "time base"),  # in ms
    "time offset": (lambda c: {**c, "t_s": c["t_s"] + 12.5}, "time base"),  # robot clock
    "degrees": (
        lambda c: {**c, "q1_rad": np.rad2deg(c["q1_rad"]), "q2_rad": np.rad2deg(c["q2_rad"])},
        "degrees",
    ),
    "missing column": (
        lambda c: {k: v for k, v in c.items() if k != "q2_rad"},
        "missing column 'q2_rad'",
    ),
    "one velocity": (
        lambda c: {k: v for k, v in c.items() if k != "qd2_rad_s"},
        "qd1_rad_s but not",
    ),
    "other motion": (lambda c: {**c, "q1_rad": c["q1_rad"] + 2.0}, "from the reference"),
}


@pytest.mark.parametrize("case", [*BAD_LOGS, "nan"])
def test_bad_log_gets_one_line_and_leaves_the_state_untouched(session, tmp_path, capsys, case):
    _, state = session
    cols = _good_log(tmp_path, state)
    bad = tmp_path / "bad.csv"
    if case == "nan":
        write_csv(bad, cols)
        lines = bad.read_text().splitlines()
        fields = lines[500].split(",")
        fields[1] = "nan"
        lines[500] = ",".join(fields)
        bad.write_text("\n".join(lines) + "\n")
        expected = "finite"
    else:
        change, expected = BAD_LOGS[case]
        write_csv(bad, change(cols))
    before = _snapshot(state)
    capsys.readouterr()
    assert main(["ilc", "step", "--state", str(state), "--log", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("bmc: error:"), err
    assert expected in err[0], err[0]
    assert _snapshot(state) == before
    # The good log still steps afterwards.
    assert main(["ilc", "step", "--state", str(state), "--log", str(tmp_path / "good.csv")]) == 0


def test_step_refuses_a_torque_above_the_limit(tmp_path, capsys):
    spec = reduced_spec(tmp_path / "motion.toml", ("b",), max_trials=TRIALS)
    spec.write_text(
        spec.read_text().replace("torque_limit_Nm = [60.0, 20.0]", "torque_limit_Nm = [3.0, 3.0]")
    )
    state = tmp_path / "state"
    assert main(["ilc", "init", str(spec), "--state", str(state)]) == 0
    capsys.readouterr()
    _robot_trial(
        demo_plant("paper", 0),
        _reference(state),
        _feedforward(state / "feedforward_000.csv"),
        0,
        tmp_path / "t0.csv",
    )
    assert main(["ilc", "step", "--state", str(state), "--log", str(tmp_path / "t0.csv")]) == 0
    out = capsys.readouterr().out
    assert "refused" in out and "back off" in out
    # What is written next is the best torque tested (here the first), never the refused one.
    for f in state.glob("feedforward_*.csv"):
        assert np.max(np.abs(_feedforward(f))) <= 3.0
    np.testing.assert_array_equal(_feedforward(state / "feedforward_001.csv"), 0.0)
