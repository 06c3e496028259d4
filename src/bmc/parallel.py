"""Independent tasks in forked worker processes, their results as a serial run's (the demo's
learning runs, the report's figures).

A task is a module-level function of a *context* (an experiment's plants, specs, motions) and a
small key. The workers are forked after the context exists, so they inherit it instead of
receiving a pickled copy (a :class:`~bmc.structure.ModelStructure` holds Pinocchio objects that
cannot be pickled). A result travels back pickled, except the objects of ``shared`` (the
structures, motions and primitives the context holds): those are sent as references and resolve
to the caller's own objects, so a result refers to the same motion and structure objects a
serial run's would. Each task runs the same code on the same inputs as in a serial run, and every
plant keys its randomness by ``(seed, trial)``, so the numbers are the same bit for bit.

Each worker limits its BLAS to one thread (``threadpoolctl``): the workers are the parallelism.
With one worker, or where processes cannot be forked, the tasks run in the calling process, one
after another, in submission order.
"""

from __future__ import annotations

import io
import multiprocessing
import os
import pickle
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ProcessPoolExecutor

from threadpoolctl import threadpool_limits

__all__ = ["TaskPool", "thread_cores", "usable_cores"]

# Set in each worker by the pool's initializer (inherited through fork, never pickled).
_WORKER: dict = {}
_ABSENT = object()


def usable_cores() -> int:
    """The number of cores this process may run on (its CPU affinity where the OS tells it).

    Returns
    -------
    int
        >= 1.
    """
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def thread_cores() -> int:
    """The threads this process's own work may spread over: 1 in a :class:`TaskPool` worker
    (the pool's workers already use the cores), else :func:`usable_cores`.

    Returns
    -------
    int
        >= 1.
    """
    return 1 if _WORKER else usable_cores()


class TaskPool:
    """Run ``task(context, *key)`` for many keys, in forked workers or in this process.

    Parameters
    ----------
    task : callable
        A module-level function ``task(context, *key)``.
    context : object
        What every task needs; inherited by the workers, not pickled.
    shared : iterable of object
        Objects of the context that results may refer to: sent back as references.
    workers : int
        Worker processes, >= 1; 1 runs every task in this process when it is submitted.
    """

    def __init__(self, task: Callable, context, shared: Iterable, workers: int) -> None:
        self._task, self._context = task, context
        self._shared = {id(obj): obj for obj in shared}
        self._executor = None
        if workers > 1 and "fork" in multiprocessing.get_all_start_methods():
            self._executor = ProcessPoolExecutor(
                max_workers=workers,
                mp_context=multiprocessing.get_context("fork"),
                initializer=_start_worker,
                initargs=(task, context, self._shared),
            )

    def submit(self, *key) -> Future:
        """Start ``task(context, *key)``; its future gives the task's result.

        Parameters
        ----------
        *key
            Small picklable arguments naming the task.

        Returns
        -------
        concurrent.futures.Future
            Its ``result()`` is the task's return value, or raises the task's exception.
        """
        if self._executor is None:
            future = Future()
            try:
                # One BLAS thread, as in a worker: a BLAS splits its sums by thread count, so the
                # numbers are the same with one worker or many, on any machine.
                with threadpool_limits(limits=1, user_api="blas"):
                    future.set_result(self._task(self._context, *key))
            except Exception as exc:  # handed to the caller through result(), as a worker's
                future.set_exception(exc)
            return future
        decoded = Future()
        inner = self._executor.submit(_run_in_worker, key)
        inner.add_done_callback(lambda done: _settle(decoded, done, self._shared))
        return decoded

    def __enter__(self) -> TaskPool:
        return self

    def __exit__(self, *exc) -> None:
        if self._executor is not None:
            # On an error nothing more is needed: drop what has not started.
            self._executor.shutdown(wait=True, cancel_futures=exc[0] is not None)


def _settle(decoded: Future, done: Future, shared: dict) -> None:
    """Complete the caller's future from a worker's: its result decoded against ``shared``."""
    try:
        decoded.set_result(_loads(done.result(), shared))
    except BaseException as exc:  # the task's own error, or a worker that died
        decoded.set_exception(exc)


def _start_worker(task: Callable, context, shared: dict) -> None:
    # The workers already use the cores: one BLAS thread each, or threads outnumber the cores
    # and the small solves of the tasks spend their time waiting for one another. The thread
    # count does not change the results here (metrics.json compared with 1 and 2 threads).
    _WORKER.update(task=task, context=context, shared=shared, limits=threadpool_limits(1))


def _run_in_worker(key: tuple) -> bytes:
    result = _WORKER["task"](_WORKER["context"], *key)
    buffer = io.BytesIO()
    _SharedPickler(buffer, _WORKER["shared"]).dump(result)
    return buffer.getvalue()


class _SharedPickler(pickle.Pickler):
    def __init__(self, file, shared: dict) -> None:
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self._shared = shared

    def persistent_id(self, obj):
        # Forked memory: an inherited object has the id it has in the caller.
        return id(obj) if self._shared.get(id(obj), _ABSENT) is obj else None


class _SharedUnpickler(pickle.Unpickler):
    def __init__(self, file, shared: dict) -> None:
        super().__init__(file)
        self._shared = shared

    def persistent_load(self, pid):
        return self._shared[pid]


def _loads(data: bytes, shared: dict):
    return _SharedUnpickler(io.BytesIO(data), shared).load()
