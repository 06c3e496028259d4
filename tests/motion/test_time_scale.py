"""Time scales: conditions (9), alpha and beta of eq. (16), and the inverse map to 1e-9 s."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from bmc.errors import BmcError
from bmc.motion.time_scale import CallableTimeScale, Linear, Polynomial


def test_paper_case1_alpha_beta():
    ts = Polynomial((0.0, 1.1, -0.475, 0.275))
    ts.validate(2.0)
    assert ts.end_time(2.0) == pytest.approx(2.5, abs=1e-15)
    t = np.array([0.0, 1.0, 2.0])
    alpha, beta = ts.alpha_beta(t)
    # dr/dt = 1.1 - 0.95 t + 0.825 t², d²r/dt² = -0.95 + 1.65 t (eq. 16).
    np.testing.assert_allclose(1.0 / alpha, [1.1, 0.975, 2.5], rtol=1e-15)
    np.testing.assert_allclose(beta, [-0.95, 0.7, 2.35], rtol=1e-14)


def test_linear():
    ts = Linear(1.5)
    assert ts.is_linear and ts.end_time(2.0) == 3.0
    np.testing.assert_array_equal(
        ts.primitive_time(np.array([0.0, 1.5, 3.0]), 2.0), [0.0, 1.0, 2.0]
    )


def test_origin_condition():
    with pytest.raises(BmcError, match=r"\(9\)\(i\) r\(0\) = 0 fails"):
        Polynomial((0.1, 1.0)).validate(2.0)


def test_monotone_condition_names_the_time():
    # dr/dt = 1 - 1.5 t + 0.5 t² has its minimum -0.125 at t = 1.5.
    ts = Polynomial((0.0, 1.0, -0.75, 1.0 / 6.0))
    with pytest.raises(BmcError, match=r"\(9\)\(iii\) dr/dt > 0 fails at t = 1.5 s"):
        ts.validate(2.0)


def test_monotone_condition_callable():
    ts = CallableTimeScale(lambda t: t - 0.3 * t**2, lambda t: 1 - 0.6 * t, lambda t: -0.6 + 0 * t)
    with pytest.raises(BmcError, match=r"\(9\)\(iii\)"):
        ts.validate(2.0)


def test_non_c2_callable_is_rejected():
    # r = t + 0.1 max(t - 1, 0)^2: C¹, but d²r/dt² jumps from 0 to 0.2 at t = 1.
    ts = CallableTimeScale(
        lambda t: t + 0.1 * np.maximum(t - 1, 0) ** 2,
        lambda t: 1 + 0.2 * np.maximum(t - 1, 0),
        lambda t: np.where(t > 1, 0.2, 0.0),
    )
    with pytest.raises(BmcError, match=r"\(9\)\(ii\)"):
        ts.validate(2.0)


def test_inconsistent_callable_is_rejected():
    ts = CallableTimeScale(lambda t: 2 * t, lambda t: np.ones_like(t), lambda t: np.zeros_like(t))
    with pytest.raises(BmcError, match="first derivative does not match"):
        ts.validate(1.0)


@settings(max_examples=60, deadline=None)
@given(
    a=st.floats(0.3, 3.0),
    b=st.floats(-1.0, 1.0),
    c=st.floats(-1.0, 1.0),
    duration=st.floats(0.5, 4.0),
)
def test_inverse_is_accurate(a, b, c, duration):
    ts = Polynomial((0.0, a, b / duration, c / duration**2))
    t = np.linspace(0.0, duration, 501)
    rate = ts.derivatives(t)[1]
    assume(rate.min() > 0.05)  # otherwise not a valid time scale; validation is tested above
    real = np.linspace(0.0, ts.end_time(duration), 997)
    back = ts.primitive_time(real, duration)
    r, dr, _ = ts.derivatives(back)
    # The issue's accuracy: the primitive time is within 1e-9 s of the root, |r(t) - real| / r'.
    assert np.max(np.abs(r - real) / dr) < 1e-9
    assert back[0] == 0.0 and back[-1] == duration


def test_inverse_rejects_real_time_outside():
    with pytest.raises(BmcError, match="real time"):
        Polynomial((0.0, 1.0, 0.1)).primitive_time(np.array([0.0, 5.0]), 2.0)


def test_callable_inverse():
    ts = CallableTimeScale(
        lambda t: t + 0.1 * np.sin(t), lambda t: 1 + 0.1 * np.cos(t), lambda t: -0.1 * np.sin(t)
    )
    ts.validate(2.0)
    real = np.linspace(0, ts.end_time(2.0), 301)
    back = ts.primitive_time(real, 2.0)
    # Same accuracy requirement as for polynomials.
    assert np.max(np.abs(ts.derivatives(back)[0] - real)) < 1e-9


def test_linear_time_scale_whose_end_overflows_is_refused():
    # Its closed form meets (9)(i)-(iii) for any slope > 0; only r(T) = slope T can overflow.
    from bmc.errors import BmcError
    from bmc.motion.motion import Motion
    from bmc.motion.paper import PRIMITIVE
    from bmc.motion.time_scale import Linear

    with pytest.raises(BmcError, match=r"condition \(9\)\(iii\).*overflows"):
        Motion(PRIMITIVE, [0.5, 0.5], [0.0, 0.0], Linear(1e308), "x")
    Motion(PRIMITIVE, [0.5, 0.5], [0.0, 0.0], Linear(1e300), "fine")  # r(T) = 2e300: finite
