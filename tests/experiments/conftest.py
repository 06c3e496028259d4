"""The one reduced `bmc demo --plant mujoco` run that the MuJoCo pipeline's and the three-joint
arm's tests all read (it is deterministic for its seed: running it twice would check nothing
more)."""

from __future__ import annotations

import contextlib
import io
from types import SimpleNamespace

import pytest

# 30 trials (not 100) keep the run at a fraction of the full demo's cost; PD stays worst by 4.7x
# or more in velocity RMS (measured) since every other method carries a feedforward that learning
# or identification brought within ~10 % of the torque, and the three-joint arm's claims
# (tests/experiments/test_arm.py) were measured at this budget.
DEMO_TRIALS = 30


@pytest.fixture(scope="session")
def mujoco_demo(tmp_path_factory):
    """`bmc demo --plant mujoco --conditions paper,mujoco --trials 30`: its output folder ``out``,
    the ``lines`` it printed (the three-joint arm's progress among them) and its ``trials``."""
    pytest.importorskip("mujoco")
    from bmc.cli import main
    from bmc.experiments.demo import MUJOCO_CONDITION

    out = tmp_path_factory.mktemp("demo_mujoco")
    args = ["demo", "--plant", "mujoco", "--conditions", f"paper,{MUJOCO_CONDITION}"]
    stdout = io.StringIO()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(stdout):
        # MuJoCo writes MUJOCO_LOG.TXT to the working directory when it warns: not the repo's.
        mp.chdir(tmp_path_factory.mktemp("cwd"))
        assert main([*args, "--trials", str(DEMO_TRIALS), "--out", str(out)]) == 0
    return SimpleNamespace(out=out, lines=stdout.getvalue().splitlines(), trials=DEMO_TRIALS)
