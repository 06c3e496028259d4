"""A small sweep on a LocalCluster in the test process: its records, its summary, a rerun."""

from __future__ import annotations

import json
import os

from bmc.experiments.demo import METHODS
from bmc.files.sweep import load_sweep
from bmc.motion.paper import table_ii
from bmc.sweep.engine import record_path, run_sweep
from bmc.sweep.tasks import sweep_tasks
from sweep_helpers import mujoco_trial_angles, record_texts


def test_every_task_has_its_records(undisturbed, sweep_file):
    tasks = sweep_tasks(load_sweep(sweep_file))
    assert len(tasks) == 2 and undisturbed.result.computed == 2
    assert set(undisturbed.texts) == {record_path(undisturbed.out, t).name for t in tasks}
    cases = [m.name for m in table_ii()]
    for task in tasks:
        records = [
            json.loads(line) for line in undisturbed.texts[f"{task.task_id}.jsonl"].splitlines()
        ]
        assert [(r["case"], r["method"]) for r in records] == [
            (c, m) for c in cases for m in METHODS
        ]
        assert {r["seed"] for r in records} == {task.seed}
        # The perturbed arm is recorded with every record, and it is not the default arm.
        assert all(r["perturbation"] == task.perturbation.as_dict() for r in records)
        assert not task.perturbation.is_identity
    assert "2 to run on a local cluster of 2 worker processes" in undisturbed.lines[0]


def test_physics_holds_at_every_seed(undisturbed):
    # What holds in the paper condition whatever the seed: the oracle is far below PD, and BMC
    # composes what ILC learned to within a few times ILC's own error.
    records = [
        json.loads(line) for text in undisturbed.texts.values() for line in text.splitlines()
    ]
    by = {(r["task"], r["case"], r["method"]): r["vel_rms"] for r in records}
    for task, case, method in by:
        if method == "PD":
            assert by[task, case, "oracle"] < 1e-3 * by[task, case, "PD"]
            assert by[task, case, "BMC"] < 0.1 * by[task, case, "PD"]


def test_rerun_skips_every_task(undisturbed, sweep_file, tmp_path):
    # A rerun with every record in place starts no cluster and rewrites no record.
    stamps = {p: p.stat().st_mtime_ns for p in (undisturbed.out / "records").iterdir()}
    lines = []
    result = run_sweep(load_sweep(sweep_file), undisturbed.out, workers=2, log_line=lines.append)
    assert (result.skipped, result.computed, result.failed) == (2, 0, {})
    assert lines == ["sweep: 2 tasks, all done already"]
    assert {p: p.stat().st_mtime_ns for p in (undisturbed.out / "records").iterdir()} == stamps
    assert record_texts(undisturbed.out) == undisturbed.texts


def test_mujoco_runs_in_a_worker_process_as_here():
    """MuJoCo (and the numba kernels around it) in a Dask worker process: the same trial, bit
    for bit, as in the test process."""
    from bmc.sweep.engine import local_cluster

    with local_cluster(1) as client:
        there = client.submit(mujoco_trial_angles, pure=False).result(timeout=120)
        pid = client.run(os.getpid)
    assert os.getpid() not in pid.values()
    assert there == mujoco_trial_angles()
