"""The sweep engine: a sweep's tasks on Dask distributed, their records, resume, the summary.

:func:`run_sweep` runs every task of a sweep (:func:`bmc.sweep.tasks.sweep_tasks`) on a Dask
cluster: a ``LocalCluster`` of one single-threaded worker process per core by default, or an
existing cluster's scheduler (``tcp://host:port``). The client writes each task's records to
``DIR/records/<task-id>.jsonl`` as the task ends, atomically
(:func:`bmc.files.atomic.atomic_write`), so that a killed client loses at most the tasks then
running, and the workers need no shared file system. A rerun on the same ``DIR`` skips each task
whose record file parses and is that task's, whole, and recomputes a missing or corrupt one. A
task whose worker dies is run again by the scheduler on another worker (up to its
``allowed-failures``, 3 by default); a task that raises is retried :data:`RETRIES` times. Since a
task's numbers depend only on its definition, the records of a disturbed sweep equal an
undisturbed one's.

Dask is imported when a sweep runs, not when this module is: ``bmc --help`` stays fast.
"""

from __future__ import annotations

import contextlib
import logging
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from bmc.errors import BmcError, FileFormatError
from bmc.files.atomic import atomic_write
from bmc.files.sweep import SweepSpec, claim_folder, parse_records, read_records
from bmc.parallel import usable_cores
from bmc.progress import progress_bar
from bmc.report.sweep import write_sweep_summary
from bmc.sweep.tasks import Task, expected_cases, run_task, sweep_tasks

__all__ = ["RETRIES", "SweepResult", "local_cluster", "record_path", "run_sweep"]

#: Times the scheduler runs a task again after it raised (a worker's death is counted apart, by
#: the scheduler's ``distributed.scheduler.allowed-failures``).
RETRIES = 2

# The local cluster's workers: glibc's own malloc trim threshold, and no statistical profiler
# (local_cluster's notes).
_WORKER_CONFIG = {
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    "distributed.worker.profile.enabled": False,
}

# How long a client waits for an existing scheduler before it gives up, s.
_CONNECT_TIMEOUT_S = 10


@dataclass(frozen=True, eq=False)
class SweepResult:
    """What a sweep did.

    Parameters
    ----------
    tasks : tuple of Task
        Every task of the sweep.
    skipped : int
        Tasks whose records were there already (a resumed sweep).
    computed : int
        Tasks run now.
    failed : dict of str to str
        Task id to its one-line error, for the tasks that failed (no record written).
    records : list of dict
        Every record of the sweep's finished tasks, in the tasks' order.
    files : list of pathlib.Path
        The summary's files.
    wall_s : float
        Wall time of the sweep, s.
    """

    tasks: tuple[Task, ...]
    skipped: int
    computed: int
    failed: dict[str, str]
    records: list[dict]
    files: list[Path]
    wall_s: float


@contextlib.contextmanager
def local_cluster(workers: int):
    """A ``LocalCluster`` of ``workers`` single-threaded processes and a client to it.

    No dashboard; the scheduler's HTTP endpoint takes a free port without a warning when 8787
    is taken; Dask's logs below errors are silenced. The workers run without Dask's statistical
    profiler, and keep glibc's own malloc trim threshold: the profiler, which samples the task's
    stack every 10 ms, and the 64 KiB threshold Dask's nanny sets by default
    (``MALLOC_TRIM_THRESHOLD_``) each made a task 5–11 % slower in CPU time (a 30-trial task,
    means over four to six runs); with neither, a task costs in a worker what it costs alone.

    Parameters
    ----------
    workers : int
        Worker processes, >= 1.

    Yields
    ------
    distributed.Client
        Connected to the cluster; both are closed when the context ends.
    """
    import dask
    from distributed import Client, LocalCluster

    with (
        warnings.catch_warnings(),
        dask.config.set(_WORKER_CONFIG),
    ):
        warnings.filterwarnings("ignore", message="Port .* is already in use", category=UserWarning)
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
    with cluster, Client(cluster) as client:
        yield client


def record_path(out: str | Path, task: Task) -> Path:
    """Where a task's records are: ``out/records/<task-id>.jsonl``.

    Parameters
    ----------
    out : path-like
        The sweep's folder.
    task : Task
        The task.

    Returns
    -------
    pathlib.Path
    """
    return Path(out) / "records" / f"{task.task_id}.jsonl"


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    stream: TextIO | None = None,
    log_line=print,
) -> SweepResult:
    """Run a sweep's tasks that have no records yet, then write its summary.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    out : path-like
        Its folder: ``sweep.json``, ``records/``, ``summary.{json,md,html}`` and the figure.
    scheduler : str, optional
        An existing Dask scheduler's address (``tcp://host:port``); by default a
        ``LocalCluster`` is started for the sweep and stopped after it.
    workers : int, optional
        The local cluster's worker processes, >= 1 (one thread each); one per usable core by
        default, at most one per task. Not with ``scheduler``.
    stream : text stream, optional
        Where the progress bar is drawn when it is a terminal (``sys.stderr`` from the CLI).
    log_line : callable, optional
        Receives a line when the sweep starts and one per failed task.

    Returns
    -------
    SweepResult

    Raises
    ------
    BmcError
        If ``out`` is another sweep's or not a sweep's folder, ``workers`` is given with
        ``scheduler`` or is not an integer >= 1, or the scheduler cannot be reached.
    """
    start = time.perf_counter()
    if workers is not None and scheduler is not None:
        raise BmcError("--workers: expected it only without --scheduler (the cluster has its own)")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)):
        raise BmcError(f"--workers: expected an integer >= 1, got {workers!r}")
    if workers is not None and workers < 1:
        raise BmcError(f"--workers: expected an integer >= 1, got {workers}")
    out = Path(out)
    tasks = sweep_tasks(spec)
    claim_folder(out, spec, write=False)  # refused before a cluster starts; written once it is up
    expected = expected_cases()
    todo = [task for task in tasks if _records(out, task, expected) is None]
    skipped = len(tasks) - len(todo)
    failed: dict[str, str] = {}
    if todo:
        n = min(workers or usable_cores(), len(todo))
        where = scheduler or f"a local cluster of {n} worker process{'es' * (n > 1)}"
        log_line(
            f"sweep: {len(tasks)} tasks ({skipped} done already), {len(todo)} to run on {where}"
        )
        with (
            progress_bar(
                stream, total=len(tasks), label="sweep", unit="task", initial=skipped
            ) as bar,
            _client(scheduler, n) as client,
        ):
            claim_folder(out, spec)
            failed = _run(client, todo, out, expected, bar, log_line)
    else:
        claim_folder(out, spec)
        log_line(f"sweep: {len(tasks)} tasks, all done already")
    records = []
    for task in tasks:
        records.extend(_records(out, task, expected) or [])
    files = write_sweep_summary(out, records, spec.as_dict())
    return SweepResult(
        tuple(tasks),
        skipped,
        len(todo) - len(failed),
        failed,
        records,
        files,
        time.perf_counter() - start,
    )


def _run(client, todo: list[Task], out: Path, expected, bar, log_line) -> dict[str, str]:
    """Submit the tasks, write each one's records as it ends; the failures' messages."""
    from distributed import as_completed

    futures = {
        client.submit(
            run_task, task.text(), key=f"bmc-sweep-{task.task_id}", retries=RETRIES, pure=False
        ): task
        for task in todo
    }
    failed = {}
    for future in as_completed(futures):
        task = futures[future]
        try:
            message = _store(out, task, future.result(), expected)
        except Exception as exc:  # the task's own error, or its worker killed too often
            message = _one_line(exc)
        future.release()
        if message is not None:
            failed[task.task_id] = message
            log_line(f"sweep: task {task.condition} seed {task.seed} draw {task.draw}: {message}")
        bar.set_postfix(failed=len(failed), refresh=False)
        bar.update(1)
    return failed


def _store(out: Path, task: Task, text: str, expected) -> str | None:
    """Write a finished task's records; a message instead when they are not the task's."""
    try:
        records = parse_records(text, f"task {task.task_id}")
    except FileFormatError as exc:
        return str(exc)
    if not task.matches(records, expected):
        return f"task {task.task_id}: its records are not one per case and method of the task"
    atomic_write(record_path(out, task), text)
    return None


def _records(out: Path, task: Task, expected) -> list[dict] | None:
    """A task's records from its file: ``None`` if missing, corrupt or another task's."""
    path = record_path(out, task)
    if not path.exists():
        return None
    try:
        records = read_records(path)
    except (FileFormatError, OSError):
        return None
    return records if task.matches(records, expected) else None


@contextlib.contextmanager
def _client(scheduler: str | None, workers: int):
    """A Dask client: to ``scheduler``, or to a local cluster of ``workers`` processes."""
    if scheduler is None:
        with local_cluster(workers) as client:
            yield client
        return
    from distributed import Client

    try:
        client = Client(scheduler, timeout=_CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise BmcError(
            f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({_one_line(exc)})"
        ) from None
    with client:
        yield client


def _one_line(exc: BaseException) -> str:
    """An exception as one line: its message, or its type's name."""
    text = " ".join(str(exc).split())
    return text or type(exc).__name__
