"""The paper's structure, eqs. (19)–(22), against the arm's inverse dynamics (eq. 5)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson

from bmc.motion.motion import Motion
from bmc.motion.paper import PRIMITIVE, table_ii
from bmc.motion.time_scale import Linear
from bmc.structure import PaperTwoLink, TimeScaleOnly


def _true_p(arm, t):
    """p(t) of eq. (22) for the arm's constants."""
    _, d, dd = PRIMITIVE.derivatives(t)
    c = arm.paper_parameters.as_array()
    series = np.stack([dd, dd, dd, d**2, d, d, np.sign(d), np.sign(d)], axis=1)
    return c * series


@pytest.mark.parametrize("case", range(5))
def test_eq19_reproduces_eq5(arm, case):
    """N_x1 p + N_x2 ∫p equals the inverse dynamics of eq. (5) along every Table II target."""
    motion = table_ii()[case]
    t = np.linspace(0.0, PRIMITIVE.duration, 4001)
    n1, n2 = PaperTwoLink().regressors(motion, t)
    p = _true_p(arm, t)
    integral = cumulative_simpson(p, x=t, axis=0, initial=0.0)
    tau = np.einsum("nij,nj->ni", n1, p) + np.einsum("nij,nj->ni", n2, integral)
    traj = motion.at_primitive_time(t)
    exact = arm.inverse_dynamics(traj.q, traj.qd, traj.qdd)
    # Simpson's rule on a 0.5 ms grid integrates a11 eta_ddot to ~1e-12; 1e-9 of peak leaves margin.
    assert np.max(np.abs(tau - exact)) < 1e-9 * np.abs(exact).max()


def test_n2_vanishes_for_linear_time_scales():
    motion = Motion(PRIMITIVE, (1.0, 1.4), (0.0, 0.0), Linear(1.3))
    _, n2 = PaperTwoLink().regressors(motion, np.linspace(0, 2, 11))
    assert np.all(n2 == 0.0)


def test_coulomb_columns_follow_direction():
    # Eq. (20): sgn(m alpha) and sgn(n alpha) carry the motion's direction.
    motion = table_ii()[3]  # m, n < 0
    n1, _ = PaperTwoLink().regressors(motion, np.array([1.0]))
    assert n1[0, 0, 6] == -1.0 and n1[0, 1, 7] == -1.0


def test_time_scale_only_rows():
    path = Motion(PRIMITIVE, (1.0, 1.0), (0.0, 0.0), Linear(1.2))
    s = TimeScaleOnly(path)
    n1, n2 = s.regressors(path, np.array([0.5]))
    a = 1 / 1.2
    # Eq. (13): tau_j = alpha² A_j + alpha B_j + C_j - alpha³ beta D_j, joint by joint.
    np.testing.assert_allclose(n1[0, 0], [a * a, 0, a, 0, 1, 0, 0, 0])
    np.testing.assert_allclose(n1[0, 1], [0, a * a, 0, a, 0, 1, 0, 0])
    assert s.unknowns[:2] == ("A1", "A2") and np.all(n2 == 0)
