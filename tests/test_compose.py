"""Composition, eqs. (24)–(27): exactness on exact basis torques, TST, MST, structure-free TST,
random targets, and the errors for degenerate bases and targets outside the class."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bmc.basis import BasisMotion, BasisSet
from bmc.compose import compose, compose_many, p_table
from bmc.errors import BmcError, DegenerateBasisError, OutsideClassError
from bmc.experiments.exact import exact_basis, exact_torque, random_targets
from bmc.motion.motion import Motion
from bmc.motion.paper import PRIMITIVE, table_i, table_ii
from bmc.motion.time_scale import Linear, Polynomial
from bmc.plants.two_link import TwoLinkArm
from bmc.structure import TimeScaleOnly
from helpers import relative_error

# Basis records at 1 kHz are interpolated by cubics (error h⁴|tau''''|/24 ≈ 1e-13 relative), the
# solve multiplies that by cond B ≤ 4,250, and Simpson's rule adds ~1e-12: measured ~5e-11.
# 1e-8 is 200 times that, and 1,000 times tighter than the 1e-5.
EXACT = 1e-8


def test_paper_basis_conditioning(paper_table):
    # DESIGN.md §1 states cond B(t) of Table I is about 1,100–4,250 over [0, T].
    cond = paper_table.condition
    assert 1000 < cond.min() < 1200 and 4000 < cond.max() < 4500


@pytest.mark.parametrize("case", range(5))
def test_table_ii_is_exact(arm, paper_table, case):
    target = table_ii()[case]
    comp = compose(paper_table, target)
    traj, exact = exact_torque(arm, target)
    np.testing.assert_array_equal(comp.t, traj.t)
    assert relative_error(comp.tau, exact) < EXACT
    # The end samples are at rest; there too the composition is exact (sgn 0 = 0 in p and tau).
    assert relative_error(comp.tau, exact, trim=0) < EXACT


def test_tst_only(arm, paper_table):
    # Same path as basis motion (b), another (nonlinear) time scale: the TST special case.
    target = Motion.from_degrees(
        PRIMITIVE, (1.0, 1.0), (-50.0, 5.0), Polynomial((0.0, 0.8, 0.3, -0.05)), name="tst"
    )
    comp = compose(paper_table, target)
    assert relative_error(comp.tau, exact_torque(arm, target)[1]) < EXACT


def test_mst_only(arm, paper_table):
    # Same time scale as basis motion (b), other scales and start: the MST special case.
    target = Motion.from_degrees(PRIMITIVE, (-0.7, 1.3), (20.0, -30.0), Linear(1.0), name="mst")
    comp = compose(paper_table, target)
    assert relative_error(comp.tau, exact_torque(arm, target)[1]) < EXACT


def test_structure_free_tst_with_rotor_inertia():
    """TST needs no structure: it stays exact on the arm whose joint-2 rotor breaks eq. (4)."""
    arm = TwoLinkArm(joint2_rotor=True)
    scales, start = (1.0, 1.2), np.deg2rad((-40.0, 10.0))
    rates = [Linear(1.0), Linear(1.3), Linear(1.7), Polynomial((0.0, 1.0, 0.15))]
    motions = [Motion(PRIMITIVE, scales, start, ts, f"m{i}") for i, ts in enumerate(rates)]
    basis = exact_basis(arm, motions, structure=TimeScaleOnly(motions[0]))
    table = p_table(basis)
    target = Motion(PRIMITIVE, scales, start, Polynomial((0.0, 1.1, -0.475, 0.275)), "x")
    comp = compose(table, target)
    # The fourth motion's beta = 0.3 s⁻¹ is small, so cond B is larger than for the paper's basis;
    # the same 1e-8 bound holds (measured ~1e-11).
    assert relative_error(comp.tau, exact_torque(arm, target)[1]) < EXACT
    off_path = Motion(PRIMITIVE, (1.0, 1.0), start, Linear(1.0), "off")
    with pytest.raises(OutsideClassError, match="one path only"):
        compose(table, off_path)


def test_structure_free_tst_needs_a_nonlinear_motion():
    scales, start = (1.0, 1.2), (0.0, 0.0)
    motions = [
        Motion(PRIMITIVE, scales, start, Linear(r), f"m{i}")
        for i, r in enumerate((1, 1.2, 1.4, 1.6))
    ]
    basis = exact_basis(TwoLinkArm(), motions, structure=TimeScaleOnly(motions[0]))
    # With beta = 0 in every row, the D column of B(t) is zero: singular at every instant.
    with pytest.raises(
        DegenerateBasisError, match=r"degenerates at primitive time t = .* s \(condition number inf"
    ):
        p_table(basis)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_random_targets_are_exact(arm, paper_table, seed):
    targets = random_targets(np.random.default_rng(seed), PRIMITIVE, 3)
    for comp in compose_many(paper_table, targets):
        assert relative_error(comp.tau, exact_torque(arm, comp.target)[1]) < EXACT


def test_degenerate_basis_names_time_and_condition(arm):
    b = table_i()[1]
    same = [Motion(b.primitive, b.scales, b.start, b.time_scale, n) for n in "wxyz"]
    with pytest.raises(
        DegenerateBasisError, match=r"t = [0-9.]+ s \(condition number [0-9.e+inf]+ > limit"
    ):
        p_table(exact_basis(arm, same))


def test_too_few_basis_motions(arm):
    with pytest.raises(DegenerateBasisError, match="6 equations per instant for 8 unknowns"):
        p_table(exact_basis(arm, table_i()[:3]))


def test_basis_motion_must_have_linear_time_scale(arm):
    motions = [*table_i()[:3], table_ii()[0]]
    with pytest.raises(BmcError, match="N_x2 is not zero"):
        p_table(exact_basis(arm, motions))


def test_target_outside_class(paper_table):
    three = Motion(PRIMITIVE, (1.0, 1.0, 1.0), (0.0, 0.0, 0.0), Linear(1.0), "three")
    with pytest.raises(OutsideClassError, match="3 joints"):
        compose(paper_table, three)
    from bmc.motion.primitive import Quintic

    other = Motion(Quintic(1.0, 2.0), (1.0, 1.0), (0.0, 0.0), Linear(1.0), "other")
    with pytest.raises(OutsideClassError, match="primitive"):
        compose(paper_table, other)


def test_basis_record_validation(arm):
    motion = table_i()[0]
    traj, tau = exact_torque(arm, motion)
    with pytest.raises(BmcError, match="must cover"):
        BasisMotion(motion, traj.t[:-10], tau[:-10])
    t = traj.t.copy()
    t[5] = t[4]
    with pytest.raises(BmcError, match="increase strictly; it does not at row 5"):
        BasisMotion(motion, t, tau)
    with pytest.raises(BmcError, match=r"q\d_rad .* do the manifest and the data match"):
        BasisMotion(motion, traj.t, tau, np.rad2deg(traj.q))
    bad = tau.copy()
    bad[3, 1] = np.nan
    with pytest.raises(BmcError, match="finite"):
        BasisMotion(motion, traj.t, bad)


def test_basis_set_validation(arm, paper_basis):
    with pytest.raises(BmcError, match="unique"):
        BasisSet(paper_basis.motions[:1] * 2)
    three = Motion(PRIMITIVE, (1.0, 1.0, 1.0), (0.0, 0.0, 0.0), Linear(1.0), "three")
    rec = BasisMotion(three, np.linspace(0, 2, 201), np.zeros((201, 3)))
    with pytest.raises(BmcError, match="3 joints"):
        BasisSet((rec,))
