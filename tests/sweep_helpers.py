"""Helpers of the sweep tests (tests/sweep/): the small sweep file, reading a sweep's records,
and the environment of a subprocess that runs this bmc."""

from __future__ import annotations

import os
from pathlib import Path

from helpers import SRC

__all__ = ["SWEEP_TOML", "mujoco_trial_angles", "record_texts", "subprocess_env"]

SWEEP_TOML = """\
conditions = ["paper"]
seeds = 2
evaluation_trials = 2
trials = 15

[perturbations]
draws = 1
"""


def record_texts(out: Path) -> dict[str, str]:
    """A sweep folder's record files: name to text."""
    return {p.name: p.read_text() for p in sorted((Path(out) / "records").glob("*.jsonl"))}


def subprocess_env() -> dict[str, str]:
    """The environment of a subprocess that must import this bmc (and one BLAS thread)."""
    path = os.pathsep.join(p for p in (str(SRC), os.environ.get("PYTHONPATH", "")) if p)
    return os.environ | {"PYTHONPATH": path, "OPENBLAS_NUM_THREADS": "1"}


def mujoco_trial_angles() -> bytes:
    """A MuJoCo trial of the demo's plant, its logged angles as bytes (run in a worker: a module the workers can import by name)."""
    from bmc.control import HybridController
    from bmc.experiments.demo import condition_plant
    from bmc.trial import quintic_reference

    plant = condition_plant("mujoco")
    reference = quintic_reference()
    log = plant.run_trial(reference, plant.oracle(reference), HybridController(), trial=3)
    return log.q_true.tobytes()
