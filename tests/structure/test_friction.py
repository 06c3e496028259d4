"""Friction columns (bmc.structure.friction): composition stays exact on friction eq. (5) lacks."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bmc.basis import BasisMotion, BasisSet, basis_system, fit_friction, friction_system
from bmc.compose import compose, p_table
from bmc.errors import BmcError, DegenerateBasisError
from bmc.motion.paper import table_i, table_ii
from bmc.plants.analytic import AnalyticPlant, PlantConditions
from bmc.plants.two_link import TwoLinkArm
from bmc.robust import robust_p_table
from bmc.structure import FrictionDictionary, PaperTwoLink
from helpers import EXTRA_MOTIONS

#: The issue's bound on exact basis torques: 1e-3 of the target's peak RMS torque. The default
#: dictionary's measured error is ~2e-4 (its Gaussians a factor 2 apart fit a Stribeck law of
#: any characteristic speed in range to a few per cent of its small excess).
EXACT_BOUND = 1e-3


def _basis(plant, motions, structure):
    records = []
    for m in motions:
        traj = m.sample(1000.0)
        tau = plant.inverse_dynamics(traj.q, traj.qd, traj.qdd)
        records.append(BasisMotion(m, traj.t, tau, traj.q))
    return BasisSet(tuple(records), structure)


def _worst_error(plant, table) -> float:
    """Largest per-joint RMS error over Table II, relative to the target's peak RMS torque.

    The first and last samples (the arm at rest, where sgn 0 = 0 and tanh(0) = 0 agree but the
    interpolated torque steps) are left out.
    """
    worst = 0.0
    for target in table_ii():
        traj = target.sample(1000.0)
        exact = plant.inverse_dynamics(traj.q, traj.qd, traj.qdd)
        err = compose(table, target).tau - exact
        rms = np.sqrt(np.mean(err[1:-1] ** 2, axis=0)).max()
        worst = max(worst, rms / np.sqrt(np.mean(exact**2, axis=0)).max())
    return worst


def _stribeck_plant(rng) -> AnalyticPlant:
    """An arm with Stribeck friction of random law and size, viscous and Coulomb rescaled."""
    base = TwoLinkArm()
    arm = dataclasses.replace(
        base,
        viscous=base.viscous * rng.uniform(0.5, 2.0, 2),
        coulomb=base.coulomb * rng.uniform(0.5, 2.0, 2),
    )
    conditions = PlantConditions(
        stribeck=True,
        static_ratio=float(rng.uniform(1.1, 2.0)),
        stribeck_velocity=float(np.exp(rng.uniform(np.log(0.01), np.log(0.4)))),
    )
    return AnalyticPlant(arm=arm, conditions=conditions)


def test_dictionary_functions_are_odd_bounded_and_vanish_at_rest_and_speed():
    d = FrictionDictionary()
    half = np.linspace(0.0, 3.0, 301)
    v = np.concatenate((-half[::-1], half))[:, None]
    g = d.functions(v)[:, 0]
    assert g.shape == (602, d.n_functions)
    np.testing.assert_array_equal(g, -g[::-1])  # odd
    assert np.all(np.abs(g) <= 1.0)
    np.testing.assert_array_equal(d.functions(np.zeros((1, 1))), 0.0)
    # At 3 rad/s, 5.9 times the largest speed: the Gaussians at most exp(-5.9²) = 1.2e-15, the
    # exponentials exp(-5.9), which keeps them apart from the structure's own Coulomb column.
    assert np.abs(g[-1, : len(d.speeds_rad_s)]).max() < 2e-15
    assert np.abs(g[-1]).max() < np.exp(-5.8)


@pytest.mark.parametrize(
    "speeds", [(), (0.1, 0.1), (0.2, 0.1), (-0.1,), (0.0, 0.1), (np.inf,), (np.nan,)]
)
def test_dictionary_refuses_bad_speeds(speeds):
    with pytest.raises(BmcError, match="friction_speeds_rad_s"):
        FrictionDictionary(speeds)


def test_structures_refuse_a_friction_that_is_not_a_dictionary():
    with pytest.raises(BmcError, match=r"PaperTwoLink\.friction"):
        PaperTwoLink(friction=0.1)


def test_columns_are_the_functions_of_the_motions_own_velocity():
    d = FrictionDictionary((0.05, 0.2))
    motion = table_i()[2]
    t = np.linspace(0.0, 2.0, 11)
    cols = d.columns(motion, t)
    qd = motion.at_primitive_time(t).qd
    k = d.n_functions
    np.testing.assert_allclose(cols[:, 0, :k], d.functions(qd)[:, 0], rtol=0, atol=0)
    np.testing.assert_allclose(cols[:, 1, k:], d.functions(qd)[:, 1], rtol=0, atol=0)
    np.testing.assert_array_equal(cols[:, 0, k:], 0.0)
    np.testing.assert_array_equal(cols[:, 1, :k], 0.0)


def test_fit_recovers_known_constants_from_a_synthetic_system():
    """Eq. (19) with constants: y = B p(t) + F theta with random B, p, F and known theta."""
    rng = np.random.default_rng(3)
    n, rows, nu, nc = 200, 10, 8, 6
    b = rng.normal(size=(n, rows, nu))
    f = rng.normal(size=(n, rows, nc))
    theta = rng.normal(size=nc)
    y = np.einsum("nij,nj->ni", b, rng.normal(size=(n, nu))) + f @ theta
    found, rank = fit_friction(b, y, f)
    assert rank == nc
    # Rounding of a well-conditioned least-squares problem: ~1e-15 relative; 1e-10 leaves room.
    np.testing.assert_allclose(found, theta, rtol=1e-10, atol=1e-12)


def test_fit_refuses_a_basis_with_no_equation_to_spare():
    """Table I gives 8 equations for 8 unknowns: p(t) absorbs any friction."""
    structure = PaperTwoLink(FrictionDictionary())
    basis = _basis(AnalyticPlant(), table_i(), structure)
    t = np.linspace(0.0, 2.0, 21)
    b, y = basis_system(basis, t)
    with pytest.raises(DegenerateBasisError, match="add basis motions"):
        fit_friction(b, y, friction_system(basis, t))
    with pytest.raises(DegenerateBasisError):
        p_table(basis)


@pytest.mark.parametrize(
    "conditions", [PlantConditions(stribeck=True), PlantConditions.friction()], ids=str
)
def test_stribeck_arm_composes_to_the_bound_only_with_friction_columns(conditions):
    """Stribeck friction (the demo's stribeck and friction plants have the same law): 1-3 %
    without friction columns, <= 1e-3 with them."""
    plant = AnalyticPlant(conditions=conditions)
    motions = [*table_i(), *EXTRA_MOTIONS]
    without = _worst_error(plant, p_table(_basis(plant, motions, PaperTwoLink())))
    structure = PaperTwoLink(FrictionDictionary())
    plain = _worst_error(plant, p_table(_basis(plant, motions, structure)))
    robust = _worst_error(plant, robust_p_table(_basis(plant, motions, structure)).table)
    assert without > 5e-3  # the structure's own error: measured 0.95 %
    assert plain <= EXACT_BOUND
    assert robust <= EXACT_BOUND


def test_friction_columns_keep_an_eq5_arm_exact():
    """On the arm of eq. (5) exactly (sgn Coulomb, no Stribeck) the columns fit theta = 0."""
    arm = TwoLinkArm()
    motions = [*table_i(), *EXTRA_MOTIONS]
    table = p_table(_basis(arm, motions, PaperTwoLink(FrictionDictionary())))
    # Exact torques leave only rounding and interpolation: the paper structure alone composes
    # them to ~5e-12; the fitted constants add their own rounding (a 40-column fit).
    assert _worst_error(arm, table) < 1e-8
    assert np.abs(table.friction_coefficients).max() < 1e-6


@pytest.mark.parametrize("seed", range(3))
def test_random_stribeck_laws_compose_exactly(seed):
    """Random Stribeck speed (10 mrad/s-0.4 rad/s), break-away ratio and friction sizes."""
    plant = _stribeck_plant(np.random.default_rng(100 + seed))
    structure = PaperTwoLink(FrictionDictionary())
    basis = _basis(plant, [*table_i(), *EXTRA_MOTIONS], structure)
    assert _worst_error(plant, p_table(basis)) <= EXACT_BOUND
    assert _worst_error(plant, robust_p_table(basis).table) <= EXACT_BOUND


@pytest.mark.parametrize("rotor", [False, True])
def test_rotor_basis_with_friction_columns_composes_exactly(rotor):
    """The demo's BMC_friction: the seven designed rotor-column motions under the arm's model
    structure with friction columns, on the Stribeck arm with and without joint 2's rotor."""
    from bmc.experiments.demo import designed_rotor_spec_path
    from bmc.files.spec import load_spec

    spec = load_spec(designed_rotor_spec_path())
    structure = dataclasses.replace(spec.structure, friction=FrictionDictionary())
    plant = AnalyticPlant(TwoLinkArm(joint2_rotor=rotor), PlantConditions.friction())
    basis = _basis(plant, spec.motions, structure)
    assert _worst_error(plant, p_table(basis)) <= EXACT_BOUND
    assert _worst_error(plant, robust_p_table(basis).table) <= EXACT_BOUND


def test_friction_columns_need_one_motion_more():
    from bmc.basis import basis_coverage

    structure = PaperTwoLink(FrictionDictionary())
    assert PaperTwoLink().required_motions() == 4
    assert structure.required_motions() == 5
    assert not basis_coverage(structure, table_i()).suffices
    assert basis_coverage(structure, [*table_i(), *EXTRA_MOTIONS]).suffices
