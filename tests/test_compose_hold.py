"""Composition under the control hold: records held at a rate, composed torques held likewise."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bmc.basis import BasisSet
from bmc.compose import compose, p_table
from bmc.errors import BmcError
from bmc.experiments.exact import exact_basis, exact_torque, random_targets
from bmc.motion.paper import PRIMITIVE, table_i, table_ii
from bmc.robust import robust_p_table
from bmc.uncertainty import band
from helpers import relative_error

RATE = 1000.0

# As for instantaneous records (test_compose.EXACT): cubic interpolation of 1 kHz records (~1e-13
# relative), times cond B <= 4,250, plus Simpson's ~1e-12; the half period before a held record's
# first sample is extrapolated by the same cubic, no larger. Measured 4.2e-11 (plain) and 4.3e-11
# (robust) over Table II, every sample (the last, held after the motion, at rest).
EXACT = 1e-8


@pytest.fixture(scope="module")
def held_basis(arm):
    return exact_basis(arm, table_i(), rate_hz=RATE, held=True)


@pytest.mark.parametrize("solver", ["plain", "robust"])
@pytest.mark.parametrize("case", range(5))
def test_held_records_compose_the_held_torque(arm, held_basis, solver, case):
    """Records of the torques that work when held (what ILC learns exactly), with their hold
    rate: the composed torque is the target's torque to hold, eq. (27) at mid-period."""
    table = p_table(held_basis) if solver == "plain" else robust_p_table(held_basis).table
    assert table.hold_rate_hz == RATE
    target = table_ii()[case]
    comp = compose(table, target, RATE)
    traj, held = exact_torque(arm, target, RATE, held=True)
    np.testing.assert_array_equal(comp.t, traj.t)  # still the control instants
    assert relative_error(comp.tau, held, trim=0) < EXACT
    # The held torque differs from the torque at the instants by dt/2 of its slope: ~1e-2.
    assert relative_error(comp.tau, exact_torque(arm, target, RATE)[1]) > 1e-3


@pytest.mark.parametrize("rate_hz", [250.0, 4000.0])
def test_the_half_period_is_each_ones_own_in_real_time(arm, held_basis, rate_hz):
    """Records held at 1 kHz compose targets to hold at another rate, on nonlinear time scales
    (half a period in real time is dt / (2 r'(t)) in primitive time, different for each)."""
    table = p_table(held_basis)
    for target in random_targets(np.random.default_rng(3), PRIMITIVE, 4):
        held = exact_torque(arm, target, rate_hz, held=True)[1]
        assert relative_error(compose(table, target, rate_hz).tau, held, trim=0) < EXACT


def test_without_the_hold_rate_samples_are_instantaneous(arm, paper_basis, held_basis):
    """Absent the key, today's composition: instantaneous records compose exactly, and held
    records read as instantaneous ones miss the target's held torque by the difference of the
    half periods in primitive time, dt / (2 r'(t)), of basis motions and target (case 1:
    measured 4.1e-4 of peak, 10^4 times the composition's own error)."""
    table = p_table(paper_basis)
    assert table.hold_rate_hz is None
    target = table_ii()[0]
    comp = compose(table, target, RATE)
    assert relative_error(comp.tau, exact_torque(arm, target, RATE)[1], trim=0) < EXACT
    # The fused pass inverts r(t) itself: the same times to rounding.
    np.testing.assert_allclose(comp.primitive_time, target.primitive_time(comp.t), atol=1e-14)
    unheld = dataclasses.replace(held_basis, hold_rate_hz=None)
    wrong = compose(p_table(unheld), target, RATE).tau
    assert relative_error(wrong, exact_torque(arm, target, RATE, held=True)[1]) > 1e-4


def test_band_of_a_held_composition(held_basis):
    """The band is evaluated where the held torque was: at the samples' primitive times."""
    robust = robust_p_table(held_basis)
    comp = compose(robust.table, table_ii()[2], RATE)
    shifted = table_ii()[2].primitive_time(np.minimum(comp.t + 0.5 / RATE, comp.target.duration))
    np.testing.assert_allclose(comp.primitive_time, shifted, rtol=0, atol=1e-14)
    assert band(robust.table, comp).shape == comp.tau.shape


@pytest.mark.parametrize("value", [0.0, -1000.0, float("inf"), float("nan"), True, "1000"])
def test_hold_rate_is_a_positive_number(paper_basis, value):
    with pytest.raises(BmcError, match=r"hold_rate_hz: expected a number > 0 Hz"):
        BasisSet(paper_basis.motions, paper_basis.structure, value)
