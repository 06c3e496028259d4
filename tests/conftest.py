"""Shared fixtures: the default arm, the paper's basis set with exact torques, and its p-table.

Before anything imports numpy or numba: one OpenBLAS thread and OpenMP threads that sleep when
idle. The tests check results, not speed (benchmarks do that), and on the shared 2-core machine
idle BLAS and OpenMP threads spin: measured, a `bmc design` run took 28 s of CPU with spinning
threads and 6 s without, and structure/test_model.py 27 s against 16 s. Neither changes what is
checked: the parallel loops are over independent candidates, and the suite passes with the same
tolerances either way (the bit-for-bit checks of the shipped designs included).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

import pytest

from bmc.compose import p_table
from bmc.experiments.exact import exact_basis
from bmc.motion.paper import table_i
from bmc.plants.two_link import TwoLinkArm


@pytest.fixture(scope="session")
def arm() -> TwoLinkArm:
    return TwoLinkArm()


@pytest.fixture(scope="session")
def paper_basis(arm):
    return exact_basis(arm, table_i())


@pytest.fixture(scope="session")
def paper_table(paper_basis):
    return p_table(paper_basis)
