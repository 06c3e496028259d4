"""The state at mid-period (bmc.numerics.interp.mid_period): quintic Hermite between samples."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.errors import BmcError
from bmc.numerics.interp import mid_period


def test_exact_for_a_quintic_and_the_last_sample_kept():
    dt = 1e-2
    t = dt * np.arange(41)
    c = np.array([[0.3, -1.0], [1.2, 0.4], [-0.7, 2.0], [0.5, -0.3], [-2.0, 0.9], [1.1, 0.6]])
    powers = np.arange(6)

    def state(x):
        q = (x[:, None] ** powers) @ c
        qd = (powers[1:] * x[:, None] ** (powers[1:] - 1)) @ c[1:]
        qdd = (powers[2:] * (powers[2:] - 1) * x[:, None] ** (powers[2:] - 2)) @ c[2:]
        return q, qd, qdd

    samples = state(t)
    got = mid_period(*samples, dt)
    want = state(t[:-1] + dt / 2)
    for g, w, s in zip(got, want, samples, strict=True):
        np.testing.assert_allclose(g[:-1], w, rtol=0, atol=1e-11)  # a quintic: rounding only
        np.testing.assert_array_equal(g[-1], s[-1])  # held after the end: the last state


def test_sixth_order_in_the_angle():
    """For a non-polynomial path the angle errs by O(dt⁶): halving dt divides it by ~64."""
    errors = []
    for dt in (0.05, 0.025):
        t = dt * np.arange(round(2 / dt) + 1)[:, None]
        q, _, _ = mid_period(np.sin(t), np.cos(t), -np.sin(t), dt)
        errors.append(np.abs(q[:-1] - np.sin(t[:-1] + dt / 2)).max())
    assert 50 < errors[0] / errors[1] < 80, errors


def test_refusals():
    with pytest.raises(BmcError, match=r"mid_period: expected q, qd, qdd of one shape"):
        mid_period(np.zeros((3, 2)), np.zeros((3, 1)), np.zeros((3, 2)), 1e-3)
    with pytest.raises(BmcError, match=r"mid_period: dt: expected a number of s > 0"):
        mid_period(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2)), 0.0)
