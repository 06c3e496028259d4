"""Issue 13's learning items as regression tests: `bmc ilc`, `bmc learn`, `bmc design`, specs.

Each case asserts the exit code, the first line of the message and what is on disk afterwards.
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import numpy as np
import pytest

from bmc.cli import main
from bmc.files.columns import read_csv, write_csv
from bmc.files.spec import load_spec
from bmc.plants.analytic import demo_plant
from helpers import SHIPPED_ENVELOPE, reduced_spec

ANGLES = ["t_s", "q1_rad", "q2_rad", "qd1_rad_s", "qd2_rad_s"]


def _snapshot(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def _run(capsys, argv) -> tuple[int, list[str], list[str]]:
    capsys.readouterr()
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse's refusals
        code = exc.code
    captured = capsys.readouterr()
    return code, captured.out.strip().splitlines(), captured.err.strip().splitlines()


def _error(err: list[str]) -> str:
    """The one ``bmc: error:`` line (progress lines may come before it)."""
    lines = [e for e in err if e.startswith("bmc: error:")]
    assert len(lines) == 1, err
    return lines[0]


def _spec(tmp_path: Path, *edits: tuple[str, str], max_trials: int = 12) -> Path:
    path = reduced_spec(tmp_path / "motion.toml", ("b",), max_trials=max_trials)
    text = path.read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    path.write_text(text)
    return path


@pytest.fixture
def session(tmp_path, capsys):
    spec = _spec(tmp_path)
    state = tmp_path / "state"
    assert _run(capsys, ["ilc", "init", spec, "--state", state])[0] == 0
    return state


def _log(state: Path, trial: int, path: Path, *, ff: str | None = None, **edit) -> Path:
    """Run the session's feedforward of ``trial`` on the simulated arm; log it as a runner does,
    echoing the feedforward's ``trial`` column."""
    ref_cols = read_csv(state / "reference.csv", ANGLES)
    spec = load_spec(state / "spec.toml")
    ref = spec.reference(spec.motions[0])
    ff_cols = read_csv(
        state / (ff or f"feedforward_{trial:03d}.csv"), ["tau1_Nm", "tau2_Nm", "trial"]
    )
    tau = np.column_stack((ff_cols["tau1_Nm"], ff_cols["tau2_Nm"]))
    log = demo_plant("paper", 0).run_trial(ref, tau, spec.controller, trial=trial)
    cols = {"t_s": ref_cols["t_s"], "trial": ff_cols["trial"].astype(int)}
    cols.update(
        q1_rad=log.q[:, 0], q2_rad=log.q[:, 1], qd1_rad_s=log.qd[:, 0], qd2_rad_s=log.qd[:, 1]
    )
    cols.update(edit)
    write_csv(path, cols)
    return path


# 1. A log is tied to the feedforward it ran


def test_feedforward_carries_its_trial_number_last(session):
    text = (session / "feedforward_000.csv").read_text()
    assert text.startswith("t_s,tau1_Nm,tau2_Nm,trial\n0.0,0.0,0.0,0\n")


def test_a_replayed_log_is_refused_and_changes_nothing(session, tmp_path, capsys):
    log = _log(session, 0, tmp_path / "log0.csv")
    code, out, _ = _run(capsys, ["ilc", "step", "--state", session, "--log", log])
    assert code == 0 and out[-1].startswith("next: run trial 1 with")
    before = _snapshot(session)
    # Given again (a rerun after `step` was killed once it had written its state): a replay.
    code, out, err = _run(capsys, ["ilc", "step", "--state", session, "--log", log])
    assert code == 2 and out == [] and len(err) == 1
    assert err[0] == (
        f"bmc: error: {log}: trial: the log of trial 0, which the session has already taken (a "
        "replay); expected trial = 1, the log of feedforward_001.csv"
    )
    assert _snapshot(session) == before


def test_a_log_without_the_trial_column_or_of_another_trial_is_refused(session, tmp_path, capsys):
    good = read_csv(_log(session, 0, tmp_path / "good.csv"), ANGLES)
    before = _snapshot(session)
    write_csv(tmp_path / "bare.csv", good)
    code, _, err = _run(capsys, ["ilc", "step", "--state", session, "--log", tmp_path / "bare.csv"])
    assert code == 2 and len(err) == 1
    assert err[0].startswith(f"bmc: error: {tmp_path / 'bare.csv'}: missing column 'trial'; ")
    assert "expected trial = 0 on every row" in err[0]
    n = good["t_s"].size
    write_csv(tmp_path / "future.csv", {**good, "trial": np.full(n, 3)})
    code, _, err = _run(
        capsys, ["ilc", "step", "--state", session, "--log", tmp_path / "future.csv"]
    )
    assert code == 2 and "the log of trial 3, expected trial = 0" in err[0]
    mixed = np.zeros(n, dtype=int)
    mixed[700:] = 1
    write_csv(tmp_path / "mixed.csv", {**good, "trial": mixed})
    code, _, err = _run(
        capsys, ["ilc", "step", "--state", session, "--log", tmp_path / "mixed.csv"]
    )
    assert code == 2 and "got 0 and 1 at data row 701" in err[0]
    assert _snapshot(session) == before


def test_a_log_of_an_arm_that_never_moved_is_refused(session, tmp_path, capsys):
    ref = read_csv(session / "reference.csv", ANGLES)
    n = ref["t_s"].size
    still = {"t_s": ref["t_s"], "trial": np.zeros(n, dtype=int)}
    # At rest at the first posture, the encoder flickering by one count on joint 1.
    count = 2 * np.pi / 4096
    still["q1_rad"] = ref["q1_rad"][0] + count * (np.arange(n) % 2)
    still["q2_rad"] = np.full(n, ref["q2_rad"][0])
    write_csv(tmp_path / "still.csv", still)
    before = _snapshot(session)
    code, out, err = _run(
        capsys, ["ilc", "step", "--state", session, "--log", tmp_path / "still.csv"]
    )
    assert code == 2 and out == [] and len(err) == 1
    assert err[0].startswith(
        f"bmc: error: {tmp_path / 'still.csv'}: the arm did not move: q1_rad spans 0.00153 rad, "
        "q2_rad spans 0 rad (within one encoder count"
    )
    assert "the reference 1.4, 1.4 rad" in err[0]
    assert _snapshot(session) == before


@pytest.mark.parametrize(
    ("column", "expected"),
    [
        ("qd1_rad_s", "qd1_rad_s = 1e+300 at data row 11 (t = 0.01 s); expected a measured "),
        ("q2_rad", "q2_rad is 1e+300 rad from the reference at t = 0.01 s (limit max_error_rad"),
    ],
)
def test_a_wild_value_in_a_log_is_one_number_with_its_row(
    session, tmp_path, capsys, column, expected
):
    cols = read_csv(_log(session, 0, tmp_path / "good.csv"), [*ANGLES, "trial"])
    cols[column][10] = 1e300
    cols["trial"] = cols["trial"].astype(int)
    write_csv(tmp_path / "wild.csv", cols)
    before = _snapshot(session)
    code, _, err = _run(capsys, ["ilc", "step", "--state", session, "--log", tmp_path / "wild.csv"])
    assert code == 2 and len(err) == 1 and "array" not in err[0]
    assert err[0].startswith(f"bmc: error: {tmp_path / 'wild.csv'}: {expected}"), err[0]
    assert _snapshot(session) == before


def test_errors_csv_writes_the_trial_as_an_integer(session, tmp_path, capsys):
    for k in range(2):
        log = _log(session, k, tmp_path / f"log{k}.csv")
        assert _run(capsys, ["ilc", "step", "--state", session, "--log", log])[0] == 0
    rows = (session / "errors.csv").read_text().splitlines()
    assert rows[0].startswith("trial,gain,") and [r.split(",")[0] for r in rows[1:]] == ["0", "1"]


# 2. One exit rule for learning that diverged: 1, and no learned output


def _diverging(tmp_path: Path) -> Path:
    """A spec that gives up at the first error growth (no back-off), under the naive law."""
    path = _spec(tmp_path, ("max_backoffs = 3", "max_backoffs = 0"))
    text = re.sub(
        r"\[law\].*?\n\[learning\]",
        '[law]\nkind = "naive"\ncutoff_Hz = 20.0\n\n[learning]',
        path.read_text(),
        flags=re.S,
    )
    path.write_text(text)
    return path


def test_ilc_step_that_diverges_exits_1_and_writes_no_learned_feedforward(tmp_path, capsys):
    state = tmp_path / "state"
    assert _run(capsys, ["ilc", "init", _diverging(tmp_path), "--state", state])[0] == 0
    assert (
        _run(
            capsys, ["ilc", "step", "--state", state, "--log", _log(state, 0, tmp_path / "l0.csv")]
        )[0]
        == 0
    )
    # Trial 1's log strays further (within max_error_rad): error growth with no back-off left.
    cols = read_csv(_log(state, 1, tmp_path / "l1.csv"), [*ANGLES, "trial"])
    cols["trial"] = cols["trial"].astype(int)
    cols["qd1_rad_s"] = cols["qd1_rad_s"] + 3.0
    write_csv(tmp_path / "l1.csv", cols)
    code, out, err = _run(capsys, ["ilc", "step", "--state", state, "--log", tmp_path / "l1.csv"])
    assert code == 1 and out[0].startswith("trial 1: RMS velocity error")
    assert len(err) == 1 and err[0].startswith("bmc: error: learning failed: diverged: error grew")
    assert err[0].endswith("; no learned feedforward")
    assert not (state / "learned.csv").exists()
    assert json.loads((state / "state.json").read_text())["status"] == "diverged"
    assert len((state / "errors.csv").read_text().splitlines()) == 3
    before = _snapshot(state)
    code, _, err = _run(capsys, ["ilc", "step", "--state", state, "--log", tmp_path / "l1.csv"])
    assert code == 2 and err[0].startswith(f"bmc: error: {state}: learning has stopped as diverged")
    assert _snapshot(state) == before


def test_bmc_learn_that_diverges_exits_1_and_leaves_no_basis_set(tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, err = _run(capsys, ["learn", _diverging(tmp_path), "--out", out])
    assert code == 1 and stdout[1].startswith("motion b: diverged after")
    assert _error(err) == (
        f"bmc: error: learning failed: diverged for motion(s) b; no basis set written "
        f"(checkpoints kept in {out / 'checkpoints'})"
    )
    assert not any(line.startswith("basis:") for line in stdout)
    for name in ("basis.toml", "b.csv", "learning.json"):
        assert not (out / name).exists(), name
    state = json.loads((out / "checkpoints" / "b" / "state.json").read_text())
    assert state["status"] == "diverged"
    # Run again on the same folder: the checkpoint is resumed, the outcome and the rule the same.
    code, _, err = _run(capsys, ["learn", _diverging(tmp_path), "--out", out])
    assert code == 1 and _error(err).startswith("bmc: error: learning failed: diverged")
    assert not (out / "basis.toml").exists()


def test_a_step_killed_after_its_state_is_repaired_by_the_next(tmp_path, capsys):
    spec = _spec(tmp_path, max_trials=1)
    state = tmp_path / "state"
    assert _run(capsys, ["ilc", "init", spec, "--state", state])[0] == 0
    log = _log(state, 0, tmp_path / "l0.csv")
    code, out, _ = _run(capsys, ["ilc", "step", "--state", state, "--log", log])
    assert code == 0 and out[-1].endswith(f"learned feedforward: {state / 'learned.csv'}")
    whole = _snapshot(state)
    # Killed after state.json, before errors.csv and learned.csv: the rerun refuses, and repairs.
    (state / "learned.csv").unlink()
    (state / "errors.csv").unlink()
    code, _, err = _run(capsys, ["ilc", "step", "--state", state, "--log", log])
    assert code == 2 and err[0].startswith(
        f"bmc: error: {state}: learning has stopped (trial budget"
    )
    assert _snapshot(state) == whole


# 4. and 5. Specs: a primitive a joint can do; messages that name the file


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (
            ("amplitude_deg = 80.0", "amplitude_deg = 8000.0"),
            "primitive.amplitude_deg: expected a number of degrees in (0, 360] (at most one "
            "turn), got 8000.0",
        ),
        (
            ("amplitude_deg = 80.0", "amplitude_deg = -80.0"),
            "primitive.amplitude_deg: expected a number of degrees in (0, 360]",
        ),
        (
            ("duration_s = 2.0 ", "duration_s = 0.0 "),
            "primitive.duration_s: expected a number of seconds in [1e-06, 600], got 0.0",
        ),
        (
            ("duration_s = 2.0 ", "duration_s = 2000.0 "),
            "primitive.duration_s: expected a number of seconds in [1e-06, 600], got 2000.0",
        ),
        (
            ("rate = 1.0 }", "rate = 1e-4 }"),
            "motion 'b': Reference.t: expected shape (N,) with N >= 2, got (1,)",
        ),
        (("rate = 1.0 }", "rate = 1e-300 }"), "motion 'b': trajectory.qdd: expected finite values"),
    ],
    ids=[
        "amplitude 8000",
        "amplitude negative",
        "duration 0",
        "duration 2000",
        "rate 1e-4",
        "rate 1e-300",
    ],
)
def test_a_spec_out_of_what_a_joint_can_do_is_refused_naming_the_file(
    tmp_path, capsys, edit, expected
):
    spec = _spec(tmp_path, edit)
    state = tmp_path / "state"
    code, out, err = _run(capsys, ["ilc", "init", spec, "--state", state])
    assert code == 2 and out == [] and len(err) == 1, err
    assert err[0].startswith(f"bmc: error: {spec}") and expected in err[0], err[0]
    assert "np.int64" not in err[0]
    assert not state.exists()
    code, _, err = _run(capsys, ["learn", spec, "--out", tmp_path / "out"])
    assert code == 2 and len(err) == 1 and expected in err[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("value", ["-1", "0"])
def test_trials_names_the_bound_that_holds(tmp_path, capsys, value):
    code, _, err = _run(capsys, ["learn", "--out", tmp_path / "out", "--trials", value])
    assert code == 2
    assert err == [
        f"bmc: error: bmc learn: argument --trials: expected an integer >= 1, got '{value}'"
    ]
    assert not (tmp_path / "out").exists()


def test_a_bad_mjcf_gives_mujocos_whole_message_on_one_line(tmp_path, capsys):
    pytest.importorskip("mujoco")
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco>\n<worldbody>\n<body>\n</worldbody>\n")
    code, _, err = _run(
        capsys, ["learn", "--out", tmp_path / "out", "--plant", "mujoco", "--model", bad]
    )
    assert code == 2 and len(err) == 1
    assert err[0].startswith(
        f"bmc: error: MujocoPlant.model_path: could not load {bad}: XML parse error"
    )
    assert "XML_ERROR_MISMATCHED_ELEMENT" in err[0] and "Line number=3" in err[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("where", ["under a file", "a folder", "the envelope"])
def test_design_refuses_an_unwritable_out_before_it_optimises(tmp_path, capsys, where):
    envelope = tmp_path / "env.toml"
    envelope.write_text(SHIPPED_ENVELOPE.read_text())
    (tmp_path / "file").write_text("x")
    out = {
        "under a file": tmp_path / "file" / "spec.toml",
        "a folder": tmp_path,
        "the envelope": envelope,
    }[where]
    expected = {
        "under a file": f"--out {out}: {tmp_path / 'file'} is not a folder",
        "a folder": f"--out {out}: is a folder",
        "the envelope": f"--out {out}: is the envelope itself",
    }[where]
    before = _snapshot(tmp_path)
    code, stdout, err = _run(capsys, ["design", envelope, "--out", out])
    # Refused before the optimiser started: it prints its first line only once it begins.
    assert code == 2 and stdout == [] and len(err) == 1
    assert err[0].startswith(f"bmc: error: {expected}"), err[0]
    assert _snapshot(tmp_path) == before
