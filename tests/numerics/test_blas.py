"""How the commands solve p-tables (bmc.numerics.blas): one BLAS thread and numpy's huge-page
advice off inside ``solving``, both restored after; independent items and instants on threads,
with the serial run's results."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_info

from bmc.errors import BmcError
from bmc.numerics.blas import by_instants, chunk_instants, parallel_map, solving


def test_solving_one_blas_thread_no_huge_pages_restored_after():
    # numpy's private switch, which solving() uses only where it exists.
    advise = getattr(np._core.multiarray, "_set_madvise_hugepage", None)
    if advise is None:
        pytest.skip("this numpy has no huge-page switch; solving() leaves memory as it is")
    before = advise(True)
    try:
        with solving():
            assert advise(False) is False  # off inside
            blas = [p for p in threadpool_info() if p["user_api"] == "blas"]
            assert blas and all(p["num_threads"] == 1 for p in blas)
        assert advise(True) is True  # restored
    finally:
        advise(before)


def test_parallel_map_keeps_order_one_blas_thread_and_raises_the_items_error():
    def fn(x):
        blas = [p for p in threadpool_info() if p["user_api"] == "blas"]
        return x * x, all(p["num_threads"] == 1 for p in blas)

    out = parallel_map(fn, range(7), workers=2)
    assert [v for v, _ in out] == [x * x for x in range(7)]
    assert all(one for _, one in out)

    def bad(x):
        if x == 3:
            raise BmcError("item 3")
        return x

    with pytest.raises(BmcError, match="item 3"):
        parallel_map(bad, range(5), workers=2)


def test_by_instants_equals_the_whole_call_bit_for_bit():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((301, 60, 50))
    y = rng.standard_normal((301, 60))
    # More instants than one chunk holds (a, y: ~24 kB an instant), so that chunks are joined.
    assert chunk_instants(a[:1].nbytes + y[:1].nbytes) < 301

    def fn(a, y):
        gram = np.swapaxes(a, 1, 2) @ a
        return np.linalg.eigh(gram)[0], np.linalg.solve(gram, (np.swapaxes(a, 1, 2) @ y[..., None]))

    whole = fn(a, y)
    for workers in (1, 2):
        parts = by_instants(fn, a, y, workers=workers)
        # The same LAPACK call on each matrix: equal to the bit, not to a tolerance.
        assert all(np.array_equal(p, w) for p, w in zip(parts, whole, strict=True))
    single = by_instants(lambda a: np.linalg.svd(a, compute_uv=False), a, workers=2)
    assert np.array_equal(single, np.linalg.svd(a, compute_uv=False))
