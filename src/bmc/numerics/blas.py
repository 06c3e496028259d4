"""How bmc solves p-tables: the BLAS and memory settings of its many small factorisations."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor

import numpy as np

__all__ = ["by_instants", "chunk_instants", "parallel_map", "solving"]

# Bytes of the arrays a chunk of by_instants takes: its temporaries then fit in the
# allocator's reused memory, and the chunks still outnumber the threads for a large table.
_CHUNK_BYTES = 4 << 20


@contextlib.contextmanager
def solving() -> Iterator[None]:
    """How a command solves p-tables: one BLAS thread, and numpy's huge-page advice off.

    - One BLAS thread: a table's thousands of ~100 x 90 factorisations gain nothing from more,
      and on a loaded 2-core machine threads made a six-joint table 5x slower.
    - numpy advises the kernel to back its large arrays with transparent huge pages. Where the
      kernel then compacts memory at each fault (``defrag`` set to ``madvise``, a common
      default), a robust solve's gigabytes of temporaries cost more system time than half its
      arithmetic: the UR5's took 10.4 s, 3.5 s of it in the kernel, and 7.6 s (0.9 s) without
      the advice. Its arrays are each touched a few times: huge pages save nothing there.
      Restored on exit.

    Yields
    ------
    None
    """
    from threadpoolctl import threadpool_limits

    # numpy's own switch (its NUMPY_MADVISE_HUGEPAGE variable, read at import); absent, nothing.
    advise = getattr(np._core.multiarray, "_set_madvise_hugepage", None)
    previous = advise(False) if advise is not None else None
    try:
        with threadpool_limits(limits=1, user_api="blas"):
            yield
    finally:
        if advise is not None:
            advise(previous)


def parallel_map(fn: Callable, items: Iterable, *, workers: int) -> list:
    """``[fn(x) for x in items]`` on ``workers`` threads, in order.

    numpy releases the interpreter's lock in its LAPACK and BLAS calls, so the batched
    factorisations of independent items (a table's cross-validation folds, its instants) run
    on separate cores: 1.7-1.8x on two for ``eigh``, ``svd``, ``inv`` and ``matmul`` of
    ~100 x 100 matrices. Each item's arithmetic is the serial run's, so the results are too.
    With more than one thread, BLAS is limited to one thread meanwhile (``threadpoolctl``; the
    limit is process-wide, so two such maps at once from threads of their own may restore it
    out of order), and the items run under numpy's default error state, not the caller's
    ``numpy.errstate``. With one, the items run here, as the caller has set both.

    Parameters
    ----------
    fn : callable
        Of one item.
    items : iterable
    workers : int
        Threads; 1 runs the items in this thread.

    Returns
    -------
    list
        ``fn``'s results, in the items' order.
    """
    items = list(items)
    if workers <= 1 or len(items) <= 1:
        return [fn(x) for x in items]
    from threadpoolctl import threadpool_limits

    # One BLAS thread each: the threads are the parallelism (see solving()).
    with (
        threadpool_limits(limits=1, user_api="blas"),
        ThreadPoolExecutor(min(workers, len(items))) as pool,
    ):
        return list(pool.map(fn, items))


def chunk_instants(bytes_per_instant: int) -> int:
    """Instants a chunk of work takes (:func:`by_instants`): ~4 MB of arrays, at least 16.

    Parameters
    ----------
    bytes_per_instant : int
        Bytes the chunk's arrays take per instant.

    Returns
    -------
    int
    """
    return max(16, _CHUNK_BYTES // max(bytes_per_instant, 1))


def by_instants(fn: Callable, *arrays: np.ndarray, workers: int, bytes_per_instant: int = 0):
    """``fn(*arrays)`` for a function of independent instants (axis 0), run a chunk of
    instants at a time on ``workers`` threads (:func:`parallel_map`), its outputs joined.

    A chunk holds ~4 MB of the arrays: its temporaries, freed, are reused, where a whole
    table's (hundreds of MB for six joints) are mapped afresh by the allocator each time and
    the kernel zeroes every page again (seconds of system time for one robust table).

    Parameters
    ----------
    fn : callable
        Of the arrays, returning an array or a tuple of arrays, each joined along axis 0 (a
        row per instant, or per chunk for a partial sum).
    *arrays : numpy.ndarray
        Of equal length along axis 0.
    workers : int
        Threads.
    bytes_per_instant : int, optional
        What ``fn`` touches per instant, where more than ``arrays`` (the rows of a table it
        interpolates there); by default the arrays' own.

    Returns
    -------
    numpy.ndarray or tuple of numpy.ndarray
        As ``fn(*arrays)``.
    """
    n = arrays[0].shape[0]
    if n == 0:
        return fn(*arrays)
    chunk = chunk_instants(max(bytes_per_instant, sum(a[:1].nbytes for a in arrays)))
    starts = range(0, n, chunk)
    parts = parallel_map(lambda k: fn(*(a[k : k + chunk] for a in arrays)), starts, workers=workers)
    if len(parts) == 1:
        return parts[0]
    if isinstance(parts[0], tuple):
        return tuple(np.concatenate(column) for column in zip(*parts, strict=True))
    return np.concatenate(parts)
