"""The `bmc learn` pipeline: basis set + learning.json + figure; resume after SIGKILL."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bmc.cli import main
from bmc.files.basis import load_basis
from bmc.files.target import save_target
from bmc.motion.paper import table_ii
from helpers import SRC, reduced_spec


def test_learn_writes_a_basis_set_that_compose_reads(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["learn", "--out", str(out), "--trials", "6"]) == 0  # the default spec
    text = capsys.readouterr().out
    assert "motion d:" in text and "figure:" in text
    basis = load_basis(out / "basis.toml")
    assert [b.motion.name for b in basis.motions] == ["a", "b", "c", "d"]
    doc = json.loads((out / "learning.json").read_text())
    assert doc["condition"] == "paper" and doc["max_trials"] == 6
    for name, m in doc["motions"].items():
        assert len(m["record"]) == m["trials"] == 6, name
        assert {"qd_rms", "qd_max", "q_rms", "q_max", "qd_true_rms"} <= set(m["record"][0])
        assert m["record"][-1]["qd_rms"][0] < m["record"][0]["qd_rms"][0]
    for ext in ("png", "svg"):
        assert (out / f"learning_curves.{ext}").stat().st_size > 0
    save_target(tmp_path / "case2.toml", table_ii()[1])
    tau = tmp_path / "tau.csv"
    assert (
        main(
            [
                "compose",
                "--basis",
                str(out / "basis.toml"),
                "--target",
                str(tmp_path / "case2.toml"),
                "--out",
                str(tau),
            ]
        )
        == 0
    )
    assert tau.read_text().startswith("t_s,tau1_Nm,tau2_Nm\n")


def test_learn_rejects_a_bad_spec_with_one_line(tmp_path, capsys):
    spec = reduced_spec(tmp_path / "spec.toml")
    spec.write_text(spec.read_text().replace("cutoff_Hz", "cutof_Hz"))
    assert main(["learn", str(spec), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("bmc: error:") and "cutof_Hz" in err[0]


def _bmc(args, **kw):
    env = dict(os.environ, PYTHONPATH=str(SRC))
    return subprocess.Popen(
        [sys.executable, "-m", "bmc", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        **kw,
    )


def _outputs(out: Path) -> dict[str, str]:
    names = ["basis.toml", "a.csv", "b.csv", "learning.json"]
    return {n: (out / n).read_text().replace(str(out), "OUT") for n in names}


def test_sigkill_mid_run_then_resume_equals_an_uninterrupted_run(tmp_path):
    # Noise on, so that resuming must line up the per-(seed, trial) noise keys as well.
    spec = reduced_spec(tmp_path / "spec.toml", ("a", "b"), max_trials=40)
    common = [str(spec), "--plant-condition", "noise", "--seed", "5"]
    whole = tmp_path / "whole"
    assert main(["learn", *common, "--out", str(whole)]) == 0

    cut = tmp_path / "cut"
    state = cut / "checkpoints" / "a" / "state.json"
    proc = _bmc(["learn", *common, "--out", str(cut)])
    try:
        # Poll the checkpoint (no timing in the assertion: the deadline only bounds a hang).
        deadline = time.monotonic() + 120
        trial = 0
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                trial = json.loads(state.read_text())["trial"]
            except (FileNotFoundError, json.JSONDecodeError, KeyError):
                trial = 0
            if trial >= 3:
                break
            time.sleep(0.002)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:  # pragma: no cover
            proc.kill()
    if proc.returncode != -signal.SIGKILL:
        pytest.fail(f"the run ended before it was killed (status {proc.returncode})")
    saved = json.loads(state.read_text())
    assert 3 <= saved["trial"] and saved["status"] == "running"
    assert not (cut / "learning.json").exists()

    # The resume needs no process of its own (only the kill does): the same command in-process.
    assert main(["learn", *common, "--out", str(cut)]) == 0
    assert _outputs(cut) == _outputs(whole)
