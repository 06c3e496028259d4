"""Shared fixtures: the default arm, the paper's basis set with exact torques, and its p-table."""

from __future__ import annotations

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
