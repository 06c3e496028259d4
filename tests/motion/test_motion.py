"""Motions of eq. (14): sampling on primitive and real-time grids, derivatives of eq. (15)."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.errors import BmcError
from bmc.motion.motion import Motion, real_time_grid
from bmc.motion.paper import PRIMITIVE, table_ii
from bmc.motion.time_scale import Linear


def test_real_time_grid():
    np.testing.assert_allclose(real_time_grid(2.5, 1000.0)[[0, -1]], [0.0, 2.5])
    assert real_time_grid(2.5, 1000.0).size == 2501
    assert (
        real_time_grid(0.0105, 1000.0).size == 11
    )  # 0 … 10 ms; the partial period is not a sample
    with pytest.raises(BmcError, match="rate"):
        real_time_grid(1.0, 0.0)


@pytest.mark.parametrize("case", range(5))
def test_real_time_derivatives_match_differences(case):
    motion = table_ii()[case]
    traj = motion.sample(1000.0)
    assert traj.t[-1] == pytest.approx(motion.duration)
    dt = 1e-3
    # Central differences of q at 1 kHz err by dt²/6 |q'''| (< 1e-5 rad/s here) and of q' by
    # dt²/6 |q''''| (< 1e-4 rad/s²).
    np.testing.assert_allclose((traj.q[2:] - traj.q[:-2]) / (2 * dt), traj.qd[1:-1], atol=1e-5)
    np.testing.assert_allclose((traj.qd[2:] - traj.qd[:-2]) / (2 * dt), traj.qdd[1:-1], atol=1e-4)


def test_motion_follows_eq14():
    motion = table_ii()[0]
    traj = motion.at_primitive_time(np.array([0.0, 2.0]))
    # q = m eta + q0: starts at q0, ends at q0 + scales * phi.
    np.testing.assert_allclose(traj.q[0], np.deg2rad([-30.0, 10.0]))
    np.testing.assert_allclose(
        traj.q[1], np.deg2rad([-30.0, 10.0]) + np.array([0.8, 1.2]) * np.deg2rad(80)
    )
    np.testing.assert_allclose(traj.t, [0.0, 2.5])


def test_motion_validation():
    with pytest.raises(BmcError, match="start: expected shape"):
        Motion(PRIMITIVE, (1.0, 1.0), (0.0,), Linear(1.0))
    with pytest.raises(BmcError, match="scales: expected finite"):
        Motion(PRIMITIVE, (1.0, np.nan), (0.0, 0.0), Linear(1.0))
    with pytest.raises(BmcError, match="time_scale"):
        Motion(PRIMITIVE, (1.0, 1.0), (0.0, 0.0), "linear")
