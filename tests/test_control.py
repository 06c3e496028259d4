"""The hybrid controller of eq. (2)."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.control import PAPER_KP, PAPER_KV, HybridController, feedback_law, saturate
from bmc.errors import BmcError
from bmc.plants.analytic import AnalyticPlant, PlantConditions
from bmc.trial import quintic_reference


def test_defaults_are_the_papers_gains():
    c = HybridController()
    np.testing.assert_array_equal(c.kv, [1.4, 0.4])
    np.testing.assert_array_equal(c.kp, [23.0, 2.9])
    assert (PAPER_KV, PAPER_KP) == ((1.4, 0.4), (23.0, 2.9))
    assert c.torque_limit is None
    np.testing.assert_array_equal(c.limit_array, [np.inf, np.inf])


def test_feedback_is_eq2():
    rng = np.random.default_rng(0)
    q, qd, q_r, qd_r, tau = (rng.normal(size=(50, 2)) for _ in range(5))
    c = HybridController(kv=(2.0, 0.5), kp=(30.0, 4.0))
    expected = -np.array([2.0, 0.5]) * (qd - qd_r) - np.array([30.0, 4.0]) * (q - q_r)
    # Same arithmetic in another order: agreement to a few ulps of values ~100 N·m.
    np.testing.assert_allclose(c.feedback(q, qd, q_r, qd_r), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c.torque(q, qd, q_r, qd_r, tau), expected + tau, rtol=0, atol=1e-12)


def test_compiled_law_equals_python_law():
    args = (1.4, 23.0, 0.013, -0.27)
    assert feedback_law(*args) == feedback_law.py_func(*args)
    assert saturate(7.5, 5.0) == 5.0
    assert saturate(-7.5, 5.0) == -5.0
    assert saturate(3.0, np.inf) == 3.0


def test_torque_limit_clips():
    c = HybridController(torque_limit=(5.0, 1.0))
    zero = np.zeros((3, 2))
    tau = np.array([[10.0, -10.0], [-3.0, 0.5], [4.99, -0.99]])
    u = c.torque(zero, zero, zero, zero, tau)
    np.testing.assert_array_equal(u, [[5.0, -1.0], [-3.0, 0.5], [4.99, -0.99]])
    np.testing.assert_array_equal(HybridController(torque_limit=2.0).limit_array, [2.0, 2.0])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"kv": (0.0, 0.4)}, "kv"),
        ({"kv": (-1.4, 0.4)}, "kv"),
        ({"kp": (23.0, np.nan)}, "kp"),
        ({"kp": (23.0, 2.9, 1.0)}, "kp"),
        ({"torque_limit": (5.0, -1.0)}, "torque_limit"),
        ({"torque_limit": "big"}, "torque_limit"),
    ],
)
def test_bad_gains_raise_naming_the_field(kwargs, field):
    with pytest.raises(BmcError, match=rf"HybridController\.{field}:"):
        HybridController(**kwargs)


def test_loop_uses_the_same_law():
    """The compiled trial loop's feedback and torque equal the controller's numpy methods."""
    plant = AnalyticPlant(conditions=PlantConditions.noise(seed=5))
    ref = quintic_reference()
    c = HybridController(torque_limit=(9.0, 3.0))
    log = plant.run_trial(ref, plant.oracle(ref), c, trial=1)
    # Identical formulas on identical inputs: agreement to rounding of torques ~10 N·m.
    np.testing.assert_allclose(log.feedback, c.feedback(log.q, log.qd, ref.q, ref.qd), atol=1e-12)
    u = c.torque(log.q, log.qd, ref.q, ref.qd, log.feedforward)
    np.testing.assert_allclose(log.torque, u, atol=1e-12)
    assert np.any(np.abs(log.torque[:, 0]) == 9.0)  # the limit was reached, so it was exercised
