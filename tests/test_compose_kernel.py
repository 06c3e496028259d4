"""The fused pass of eq. (27) (PaperTwoLink.fused_eq27) against the general path."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.compose import PTable, compose, p_table
from bmc.experiments.exact import exact_basis, random_targets
from bmc.motion.motion import Motion
from bmc.motion.paper import PRIMITIVE, table_i
from bmc.motion.time_scale import Linear
from bmc.plants.two_link import TwoLinkArm
from bmc.structure import PaperTwoLink, Structure


class _GeneralTwoLink(PaperTwoLink):
    """The paper's structure without its fused pass: compose takes the general path."""

    fused_eq27 = Structure.fused_eq27


@pytest.fixture(scope="module")
def tables():
    fused = p_table(exact_basis(TwoLinkArm(), table_i()))
    general = PTable(_GeneralTwoLink(), fused.primitive, fused.t, fused.series, fused.condition)
    return fused, general


def _targets():
    rng = np.random.default_rng(7)
    cubic = random_targets(rng, PRIMITIVE, 6)
    linear = [
        Motion(PRIMITIVE, m.scales, m.start, Linear(rng.uniform(0.5, 2.0)), f"linear{i}")
        for i, m in enumerate(cubic)
    ]
    return cubic + linear


@pytest.mark.parametrize("rate", [1000.0, 250.0, 37.0])
def test_fused_pass_equals_the_general_path(tables, rate):
    fused, general = tables
    assert fused.structure.fused_eq27 is not general.structure.fused_eq27
    for target in _targets():
        a, b = compose(fused, target, rate), compose(general, target, rate)
        np.testing.assert_array_equal(a.t, b.t)
        # Both invert r(t) by Newton to 1e-13 s (stopping after different steps), then do the
        # same arithmetic in another order: 1e-12 of the peak torque and of the condition
        # number is rounding, far below any interpolation or model error.
        np.testing.assert_allclose(a.primitive_time, b.primitive_time, rtol=0, atol=1e-12)
        peak = np.max(np.abs(b.tau))
        np.testing.assert_allclose(a.tau, b.tau, rtol=0, atol=1e-12 * peak)
        np.testing.assert_allclose(a.condition, b.condition, rtol=1e-12)


def test_non_uniform_table_takes_the_general_path(tables):
    fused, general = tables
    t = fused.t.copy()
    t[1:-1] += 1e-6 * np.sin(np.arange(1, t.size - 1))  # no longer uniform
    bent = PTable(fused.structure, fused.primitive, t, fused.series, fused.condition)
    bent_general = PTable(general.structure, fused.primitive, t, fused.series, fused.condition)
    target = _targets()[0]
    np.testing.assert_array_equal(compose(bent, target).tau, compose(bent_general, target).tau)
