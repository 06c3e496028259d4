"""The arm's eq. (5) dynamics against Pinocchio's RNEA for an equivalent two-link planar model."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.plants.two_link import TwoLinkArm
from helpers import pinocchio_two_link

pin = pytest.importorskip("pinocchio")

# Torques are tens of N·m and both sides evaluate closed forms in double precision (rounding
# ~1e-14 N·m); 1e-10 N·m leaves room for that and catches any wrong term (the smallest, a rotor
# inertia times an acceleration, is ~0.2 N·m at these states).
TORQUE_TOL = 1e-10


@pytest.mark.parametrize("joint2_rotor", [False, True])
def test_inverse_dynamics_equals_rnea(joint2_rotor):
    arm = TwoLinkArm(viscous=(0.0, 0.0), coulomb=(0.0, 0.0), joint2_rotor=joint2_rotor)
    model = pinocchio_two_link(arm)
    data = model.createData()
    rng = np.random.default_rng(3)
    n = 64
    q = rng.uniform(-np.pi, np.pi, (n, 2))
    qd = rng.uniform(-3.0, 3.0, (n, 2))
    qdd = rng.uniform(-10.0, 10.0, (n, 2))
    ours = arm.inverse_dynamics(q, qd, qdd)
    theirs = np.array([pin.rnea(model, data, q[i], qd[i], qdd[i]) for i in range(n)])
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=TORQUE_TOL)


@pytest.mark.parametrize("joint2_rotor", [False, True])
def test_mass_matrix_equals_crba(joint2_rotor):
    arm = TwoLinkArm(joint2_rotor=joint2_rotor)
    model = pinocchio_two_link(arm)
    data = model.createData()
    q = np.random.default_rng(4).uniform(-np.pi, np.pi, (16, 2))
    ours = arm.mass_matrix(q)
    theirs = []
    for qi in q:
        m = pin.crba(model, data, qi)
        theirs.append(np.triu(m) + np.triu(m, 1).T)  # crba fills the upper triangle
    # Entries are ~1–6 kg·m², rounding ~1e-15; the tolerance of the torque test, per unit q̈.
    np.testing.assert_allclose(ours, np.array(theirs), rtol=0, atol=TORQUE_TOL)


def test_rotor_switch_matters():
    """The comparison can fail: joint 2's rotor on one side only breaks it."""
    arm = TwoLinkArm(viscous=(0.0, 0.0), coulomb=(0.0, 0.0), joint2_rotor=True)
    model = pinocchio_two_link(TwoLinkArm(joint2_rotor=False))
    data = model.createData()
    q, qd, qdd = np.array([0.3, 0.5]), np.array([0.1, -0.2]), np.array([1.0, 2.0])
    diff = arm.inverse_dynamics(q, qd, qdd)[0] - pin.rnea(model, data, q, qd, qdd)
    np.testing.assert_allclose(diff, arm.rotor_inertia[1] * np.array([0.0, qdd[1]]), atol=1e-12)
