"""The quintic primitive of eq. (6) and user C² primitives."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.errors import BmcError
from bmc.motion.primitive import CallablePrimitive, Quintic


def test_quintic_boundary_values():
    q = Quintic(amplitude=1.3, duration=2.0)
    eta, d, dd = q.derivatives(np.array([0.0, 1.0, 2.0]))
    # Eq. (6): 0 at start, phi at the end, phi/2 at mid-time; at rest, unaccelerated, at both ends.
    np.testing.assert_allclose(eta, [0.0, 0.65, 1.3], atol=1e-15)
    np.testing.assert_allclose(d[[0, 2]], 0.0, atol=1e-15)
    np.testing.assert_allclose(dd[[0, 2]], 0.0, atol=1e-15)
    # Peak speed of the quintic is 15/8 phi/T, at mid-time.
    assert d[1] == pytest.approx(15.0 / 8.0 * 1.3 / 2.0, rel=1e-14)


def test_quintic_derivatives_match_differences():
    q = Quintic(amplitude=np.deg2rad(80.0), duration=2.0)
    t = np.linspace(0.1, 1.9, 50)
    h = 1e-5
    eta_p, d_p, _ = q.derivatives(t + h)
    eta_m, d_m, _ = q.derivatives(t - h)
    _, d, dd = q.derivatives(t)
    # Central differences err by h²/6 |f'''| ≈ 1e-10 here; 1e-8 leaves room for rounding (1e-16/h).
    np.testing.assert_allclose((eta_p - eta_m) / (2 * h), d, atol=1e-8)
    np.testing.assert_allclose((d_p - d_m) / (2 * h), dd, atol=1e-8)


@pytest.mark.parametrize(
    "amplitude, duration", [(0.0, 2.0), (-1.0, 2.0), (1.0, 0.0), (np.nan, 1.0)]
)
def test_quintic_rejects_bad_values(amplitude, duration):
    with pytest.raises(BmcError, match="primitive"):
        Quintic(amplitude, duration)


def _sine_primitive(**kw):
    # eta = phi sin²(pi t / 2T): C∞, starts at rest.
    phi, big_t = 1.0, 2.0
    w = np.pi / (2 * big_t)
    return CallablePrimitive(
        eta=kw.get("eta", lambda t: phi * np.sin(w * t) ** 2),
        eta_dot=kw.get("eta_dot", lambda t: phi * w * np.sin(2 * w * t)),
        eta_ddot=kw.get("eta_ddot", lambda t: 2 * phi * w**2 * np.cos(2 * w * t)),
        duration=big_t,
        name="sine",
    )


def test_callable_primitive_accepted_and_evaluated():
    p = _sine_primitive()
    eta = p.derivatives(np.array([0.0, 2.0]))[0]
    np.testing.assert_allclose(eta, [0.0, 1.0], atol=1e-15)


def test_callable_primitive_wrong_derivative():
    with pytest.raises(BmcError, match="first derivative does not match"):
        _sine_primitive(eta_dot=lambda t: 2.0 * np.sin(np.pi / 4 * t))


def test_callable_primitive_must_start_at_rest():
    with pytest.raises(BmcError, match="start at rest"):
        CallablePrimitive(lambda t: t, lambda t: np.ones_like(t), lambda t: np.zeros_like(t), 1.0)


def test_callable_primitive_not_c2():
    # eta = t³ for t < 1, a linear continuation after: C¹ but eta'' jumps from 6 to 0 at t = 1.
    def eta(t):
        return np.where(t < 1, t**3, 1 + 3 * (t - 1))

    def eta_dot(t):
        return np.where(t < 1, 3 * t**2, 3.0)

    def eta_ddot(t):
        return np.where(t < 1, 6 * t, 0.0)

    with pytest.raises(BmcError, match=r"second derivative jumps.*\(9\)\(ii\)"):
        CallablePrimitive(eta, eta_dot, eta_ddot, 2.0)
