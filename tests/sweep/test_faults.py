"""The sweep against a scheduler and a worker started as separate processes on 127.0.0.1, and
its faults: a corrupt record, a killed worker, a killed ``bmc sweep``. In each the records equal
the undisturbed sweep's, byte for byte (tests/sweep/conftest.py)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from types import SimpleNamespace

import pytest

from bmc.files.sweep import load_sweep
from bmc.sweep.engine import run_sweep
from sweep_helpers import record_texts, subprocess_env


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(process: subprocess.Popen) -> None:
    """Stop a process this module started, and its children (its own session), by its id."""
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGTERM)
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


def _wait(condition, what: str, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """`dask scheduler` and `dask worker` (one single-threaded worker under its nanny)."""
    from distributed import Client

    log = tmp_path_factory.mktemp("dask") / "dask.log"
    address = f"tcp://127.0.0.1:{_free_port()}"
    common = {"env": subprocess_env(), "start_new_session": True, "stdout": subprocess.DEVNULL}
    processes = []
    with open(log, "w") as stderr:
        try:
            processes.append(subprocess.Popen(
                [sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port",
                 address.rsplit(":", 1)[1], "--no-dashboard"], stderr=stderr, **common))  # fmt: skip
            processes.append(subprocess.Popen(
                [sys.executable, "-m", "dask", "worker", address, "--nthreads", "1",
                 "--nworkers", "1", "--host", "127.0.0.1", "--no-dashboard"],
                stderr=stderr, **common))  # fmt: skip
            client = Client(address, timeout=60)
            client.wait_for_workers(1, timeout=120)
            yield SimpleNamespace(address=address, client=client)
            client.close()
        finally:
            for process in reversed(processes):
                _stop(process)


def test_the_sweep_on_a_separate_scheduler_and_worker(cluster, undisturbed, sweep_file, tmp_path):
    lines = []
    result = run_sweep(
        load_sweep(sweep_file), tmp_path, scheduler=cluster.address, log_line=lines.append
    )
    assert (result.computed, result.failed) == (2, {})
    assert lines == [f"sweep: 2 tasks (0 done already), 2 to run on {cluster.address}"]
    assert record_texts(tmp_path) == undisturbed.texts
    assert (tmp_path / "summary.json").read_text() == (undisturbed.out / "summary.json").read_text()


def test_a_corrupt_record_is_recomputed(cluster, undisturbed, sweep_file, tmp_path):
    out = tmp_path / "sweep"
    shutil.copytree(undisturbed.out, out)
    corrupt, kept = sorted((out / "records").glob("*.jsonl"))
    corrupt.write_text(corrupt.read_text()[:-200])  # a record file cut short
    stamp = kept.stat().st_mtime_ns
    result = run_sweep(load_sweep(sweep_file), out, scheduler=cluster.address, log_line=print)
    assert (result.skipped, result.computed, result.failed) == (1, 1, {})
    assert kept.stat().st_mtime_ns == stamp
    assert record_texts(out) == undisturbed.texts


def test_a_failing_task_leaves_no_record(cluster, sweep_file, tmp_path, capsys):
    # Two learning trials cannot learn the basis: each task raises (three times, with its
    # retries), `bmc sweep` says so in one line and exits with 1; the summary has no task.
    from bmc.cli import main

    short = tmp_path / "short.toml"
    short.write_text(sweep_file.read_text().replace("trials = 15", "trials = 2"))
    out = tmp_path / "out"
    assert main(["sweep", str(short), "--out", str(out), "--scheduler", cluster.address]) == 1
    captured = capsys.readouterr()
    err = captured.err.splitlines()
    assert len(err) == 1 and err[0].startswith(
        "bmc: error: 2 of 2 tasks failed (first: demo [paper]"
    )
    assert "is not learned in 2 trials" in err[0]
    assert captured.out.count("sweep: task paper seed") == 2
    assert record_texts(out) == {}
    assert json.loads((out / "summary.json").read_text())["tasks"] == 0


def test_a_killed_worker_loses_nothing(cluster, undisturbed, sweep_file, tmp_path):
    (before,) = cluster.client.run(os.getpid).values()
    done = {}

    def sweep():
        try:
            done["result"] = run_sweep(
                load_sweep(sweep_file), tmp_path, scheduler=cluster.address, log_line=print
            )
        except BaseException as exc:  # reported by the assertion below
            done["error"] = exc

    thread = threading.Thread(target=sweep)
    thread.start()
    _wait(lambda: any(cluster.client.processing().values()), "a task to start")
    time.sleep(0.5)  # inside the task: a task takes over a second
    os.kill(before, signal.SIGKILL)
    thread.join(timeout=300)
    assert "error" not in done, done.get("error")
    assert done["result"].failed == {}
    cluster.client.wait_for_workers(1, timeout=60)
    (after,) = cluster.client.run(os.getpid).values()
    assert after != before  # the nanny started a new worker; the scheduler ran the task again
    assert record_texts(tmp_path) == undisturbed.texts


def test_a_killed_sweep_resumes(cluster, undisturbed, sweep_file, tmp_path):
    # SIGKILL to `bmc sweep` and its local cluster (its own session) once one task's records are
    # written, then the same sweep again (on the separate cluster, which costs no new worker):
    # the written record is kept, the other computed.
    out = tmp_path / "sweep"
    process = subprocess.Popen(
        [sys.executable, "-m", "bmc", "sweep", str(sweep_file), "--out", str(out), "--workers", "1"],
        env=subprocess_env(), start_new_session=True, stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        _wait(lambda: len(record_texts(out)) >= 1, "the first record file", timeout_s=180)
    finally:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    (written,) = sorted((out / "records").glob("*.jsonl"))
    stamp = written.stat().st_mtime_ns
    result = run_sweep(load_sweep(sweep_file), out, scheduler=cluster.address, log_line=print)
    assert (result.skipped, result.computed, result.failed) == (1, 1, {})
    assert written.stat().st_mtime_ns == stamp
    assert record_texts(out) == undisturbed.texts
