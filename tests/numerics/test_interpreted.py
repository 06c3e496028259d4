"""What the kernels run as when interpreted (``NUMBA_DISABLE_JIT=1``, as ``bmc compose`` at a
controller's rate): whole-array forms of the loops over points, each against the compiled kernel.

The array forms are chosen at import; here they are called directly, beside the compiled kernels
of the same process."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.motion import time_scale
from bmc.motion.primitive import _quintic, quintic_at
from bmc.numerics import interp, poly

# The same operations on the same doubles in the same order: equal to the last bit, except
# where noted.


def test_horner_by_arrays_is_horner():
    x = np.linspace(-1.0, 3.0, 1001)
    c = np.array([0.0, 1.5, -0.6, 0.3, 0.01])
    for got, expected in zip(poly._horner_by_arrays(c, x), poly.horner(c, x), strict=True):
        np.testing.assert_array_equal(got, expected)


def test_quintic_at_on_arrays_is_the_kernel():
    t = np.linspace(0.0, 2.0, 1001)
    for got, expected in zip(quintic_at(1.2, 2.0, t), _quintic(1.2, 2.0, t), strict=True):
        np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("ordered", [True, False])
def test_locate_by_arrays_is_locate(ordered):
    x = np.sort(np.random.default_rng(0).uniform(0.0, 2.0, 40))
    # Inside, at and beyond the ends, and exactly on samples.
    xq = np.concatenate(([x[0] - 0.1, x[0], x[-1], x[-1] + 0.1], x[5:9], np.linspace(0, 2, 301)))
    if ordered:
        xq = np.sort(xq)
    index, weight = interp._locate_by_arrays(x, xq)
    expected_index, expected_weight = interp._locate(x, xq)
    np.testing.assert_array_equal(index, expected_index)
    np.testing.assert_array_equal(weight, expected_weight)


def test_numpy_interp_is_linear():
    xp = np.sort(np.random.default_rng(1).uniform(0.0, 2.0, 30))
    fp = np.cos(xp)
    xq = np.linspace(-0.5, 2.5, 501)
    # The same formula; numpy.interp may round the slope's product differently: one ulp.
    np.testing.assert_allclose(np.interp(xq, xp, fp), interp.linear(xp, fp, xq), rtol=0, atol=1e-15)


def test_snap_to_ends_by_arrays_is_snapped():
    end, duration = 3.0, 2.0
    real = np.array([0.0, 1e-13, 1e-3, 1.5, 3.0 - 1e-13, 3.0, 3.0 + 1e-10])
    t = np.array([1e-9, 2e-9, 0.01, 1.0, 1.99999, 2.0000001, 2.1])
    got, expected = t.copy(), t.copy()
    time_scale._snap_to_ends_by_arrays(real, got, end, duration)
    time_scale._snap_to_ends(real, expected, end, duration)
    np.testing.assert_array_equal(got, expected)


def test_interpreted_inverse_of_a_polynomial_time_scale(monkeypatch):
    """Interpreted, a polynomial r(t) is inverted by Newton's method over whole arrays (the
    generic path): the compiled kernel's primitive times to Newton's tolerance."""
    scale = time_scale.Polynomial((0.0, 1.5, -0.6, 0.3))
    real = np.linspace(0.0, scale.end_time(2.0), 3001)
    compiled = scale.primitive_time(real, 2.0)
    monkeypatch.setattr(time_scale, "INTERPRETED", True)
    interpreted = scale.primitive_time(real, 2.0)
    # Both stop once Newton's next step is below 2e-14 s (NEWTON_ERROR); the ends are exact.
    np.testing.assert_allclose(interpreted, compiled, rtol=0, atol=1e-13)
    assert interpreted[0] == 0.0 and interpreted[-1] == 2.0


@pytest.mark.parametrize("width", [1, 2, 7])
def test_stencil_applied_by_arrays_is_the_kernel(monkeypatch, width):
    rng = np.random.default_rng(2)
    x = np.linspace(0.0, 2.0, 201)
    at = interp.stencil(x, np.sort(rng.uniform(0.0, 2.0, 301)))
    y = rng.normal(size=(201, width))
    compiled = at(y), at(y[:, 0])
    monkeypatch.setattr(interp, "INTERPRETED", True)
    for got, expected in zip((at(y), at(y[:, 0])), compiled, strict=True):
        np.testing.assert_array_equal(got, expected)
    # A series too wide to gather at once: the rows one at a time, the same doubles.
    monkeypatch.setattr(interp, "_GATHER_LIMIT", 10)
    np.testing.assert_array_equal(at(y), compiled[0])
