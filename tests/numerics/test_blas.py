"""How the commands solve p-tables (bmc.numerics.blas.solving): one BLAS thread and numpy's
huge-page advice off inside, both restored after."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_info

from bmc.numerics.blas import solving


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
