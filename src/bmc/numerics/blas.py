"""How bmc solves p-tables: the BLAS and memory settings of its many small factorisations."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np

__all__ = ["solving"]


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
