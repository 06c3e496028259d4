"""The regressor applied without the regressor (bmc.structure.chain): one batched Newton–Euler
pass against Pinocchio's computeJointTorqueRegressor, and the model structure's eq. (27) by it
against the same eq. (27) by the stacked regressors."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.compose import PTable, _general_eq27
from bmc.experiments.exact import random_targets
from bmc.motion.paper import PRIMITIVE
from bmc.structure import ModelStructure
from bmc.structure.chain import contracted_torque, joint_transform
from helpers import TEST_DATA

pin = pytest.importorskip("pinocchio")

# Both sides are recursions over the same bodies in double precision: they differ by rounding,
# measured 3e-16–1e-15 of the largest torque. 1e-12 leaves a margin of 1,000x; a wrong axis,
# sign or frame is off by order one.
ROUNDING = 1e-12


def _inertias(model, seed: int):
    """Random inertias (off-centre, full tensors): every parameter acts."""
    rng = np.random.default_rng(seed)
    for k in range(1, model.njoints):
        a = rng.normal(size=(3, 3))
        model.inertias[k] = pin.Inertia(
            rng.uniform(0.5, 3.0), rng.uniform(-0.2, 0.2, 3), 0.01 * (a @ a.T + np.eye(3))
        )
    return model


def mixed_tree():
    """Every one-degree-of-freedom joint the pass covers, on a tree with a branch at the base:
    revolute about x and an unaligned axis, unbounded, prismatic along y and an unaligned axis,
    placements rotated and offset; gravity along a tilted axis."""
    model = pin.Model()
    model.gravity = pin.Motion(np.array([1.0, -2.0, -9.0]), np.zeros(3))
    rng = np.random.default_rng(3)

    def placement():
        return pin.SE3(pin.exp3(rng.normal(size=3)), rng.uniform(-0.4, 0.4, 3))

    tilted = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    joints = [
        (0, pin.JointModelRX()),
        (1, pin.JointModelRevoluteUnaligned(tilted)),
        (2, pin.JointModelPY()),
        (0, pin.JointModelPrismaticUnaligned(tilted[::-1].copy())),  # a second branch
        (4, pin.JointModelRUBZ()),
        (3, pin.JointModelRZ()),
    ]
    for i, (parent, joint) in enumerate(joints):
        index = model.addJoint(parent, joint, placement(), f"j{i + 1}")
        model.appendBodyToJoint(index, pin.Inertia.Identity(), pin.SE3.Identity())
    return _inertias(model, 4)


MODELS = {
    "six": lambda: _inertias(pin.buildSampleModelManipulator(), 1),
    "planar3": lambda: _inertias(pin.buildModelFromUrdf(str(TEST_DATA / "planar3.urdf")), 2),
    "mixed": mixed_tree,
}


def _regressor_applied(s: ModelStructure, q, scales, xm, xc, xg):
    """Pinocchio's three regressors at each sample, times the parameter vectors."""
    free, fdata = s._free
    heavy, hdata = s._heavy
    zero = np.zeros(s.n_joints)
    out = np.empty(q.shape)
    for i, qi in enumerate(q):
        config = s._configuration(qi)
        out[i] = (
            pin.computeJointTorqueRegressor(free, fdata, config, zero, scales) @ xm[i].ravel()
            + pin.computeJointTorqueRegressor(free, fdata, config, scales, zero) @ xc[i].ravel()
            + pin.computeJointTorqueRegressor(heavy, hdata, config, zero, zero) @ xg[i].ravel()
        )
    return out


@pytest.mark.parametrize("name", sorted(MODELS))
def test_contracted_torque_is_the_regressor_applied(name):
    s = ModelStructure(MODELS[name]())
    assert s._chain is not None
    n, bodies = s.n_joints, s.model.njoints - 1
    rng = np.random.default_rng(0)
    q = rng.uniform(-2.0, 2.0, (40, n))
    scales = rng.uniform(0.5, 1.5, n) * rng.choice((-1.0, 1.0), n)
    xm, xc, xg = rng.normal(size=(3, 40, bodies, 10))
    expected = _regressor_applied(s, q, scales, xm, xc, xg)
    inertia, coriolis, gravity = (x.transpose(1, 2, 0) for x in (xm, xc, xg))
    got = contracted_torque(
        s._chain, q, scales=scales, inertia=inertia, coriolis=coriolis, gravity=gravity
    )
    assert np.abs(got - expected).max() <= ROUNDING * np.abs(expected).max()
    # Without the gravity block: the same less Y_g x_g.
    without = contracted_torque(
        s._chain, q, scales=scales, inertia=inertia, coriolis=coriolis, gravity=None
    )
    less = _regressor_applied(s, q, scales, xm, xc, np.zeros_like(xg))
    assert np.abs(without - less).max() <= ROUNDING * np.abs(less).max()


@pytest.mark.parametrize("name", sorted(MODELS))
def test_fused_eq27_is_the_stacked_regressors_applied(name):
    """Eq. (27) of a nonlinear target from a table's arrays (random series: eq. 27 is linear in
    them, and every column then acts): the fused pass gives the torque and the condition number
    of the general path (stacked regressors, stencil) to rounding."""
    s = ModelStructure(MODELS[name]())
    rng = np.random.default_rng(1)
    grid = np.linspace(0.0, PRIMITIVE.duration, 401)
    series = rng.normal(size=(grid.size, 2 * s.n_unknowns))
    table = PTable(s, PRIMITIVE, grid, series, rng.uniform(1.0, 10.0, grid.size))
    target = random_targets(rng, PRIMITIVE, 1, n_joints=s.n_joints)[0]
    assert not target.time_scale.is_linear
    real = np.linspace(0.0, target.time_scale.end_time(PRIMITIVE.duration), 1201)
    prim, tau, cond = s.fused_eq27(
        target, real, grid_t=table.t, series=table.series, condition=table.condition
    )
    np.testing.assert_array_equal(prim, target.primitive_time(real))
    expected, expected_cond = _general_eq27(table, target, prim)
    assert np.abs(tau - expected).max() <= ROUNDING * np.abs(expected).max()
    np.testing.assert_allclose(cond, expected_cond, rtol=ROUNDING)


def test_helical_joint_falls_back_to_the_regressor():
    """A joint that both turns and slides is outside the pass: eq. (27) takes the regressors."""
    model = pin.Model()
    model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
    model.addJoint(1, pin.JointModelHZ(0.3), pin.SE3.Identity(), "j2")
    for k in (1, 2):
        model.appendBodyToJoint(k, pin.Inertia.Random(), pin.SE3.Identity())
    s = ModelStructure(model)
    assert s._chain is None
    target = random_targets(np.random.default_rng(2), PRIMITIVE, 1, n_joints=2)[0]
    grid = np.linspace(0.0, PRIMITIVE.duration, 11)
    assert s.fused_eq27(target, grid, grid_t=grid, series=None, condition=None) is None


@pytest.mark.parametrize("name", sorted(MODELS))
def test_joint_transforms_are_pinocchios(name):
    """The frames the pass moves along are Pinocchio's liMi at random configurations (the
    structure checks one configuration before it takes the pass; here, many)."""
    s = ModelStructure(MODELS[name]())
    data = s.model.createData()
    q = np.random.default_rng(3).uniform(-3.0, 3.0, (25, s.n_joints))
    frames = [joint_transform(s._chain, i, q[:, i]) for i in range(s.n_joints)]
    for sample, qi in enumerate(q):
        pin.forwardKinematics(s.model, data, s._configuration(qi))
        for i, (rotation, origin) in enumerate(frames):
            # Rotations are products of a few exact-to-rounding factors: ~1e-16.
            np.testing.assert_allclose(rotation[sample], data.liMi[i + 1].rotation, atol=1e-12)
            np.testing.assert_allclose(origin[sample], data.liMi[i + 1].translation, atol=1e-12)
