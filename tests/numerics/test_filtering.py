"""The shared zero-phase low-pass against scipy's sosfiltfilt, which it reimplements with caching."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from bmc.errors import BmcError
from bmc.numerics.filtering import zero_phase_lowpass


@pytest.mark.parametrize(
    ("shape", "order"), [((2500,), 4), ((2500, 2), 4), ((800, 3), 4), ((800, 7), 6)]
)
def test_equals_sosfiltfilt(shape, order):
    x = np.random.default_rng(0).normal(size=shape).cumsum(axis=0)
    sos = butter(order, 20.0, fs=1000.0, output="sos")
    # Same operations in the same order: equal to the last bit (odd column counts run their last
    # column alone, three sections the loop over sections).
    np.testing.assert_array_equal(
        zero_phase_lowpass(x, 1e-3, 20.0, order=order), sosfiltfilt(sos, x, axis=0)
    )


def test_bad_cutoff_and_short_signal():
    with pytest.raises(BmcError, match=r"Q\.cutoff: expected a cutoff in \(0, 500\) Hz"):
        zero_phase_lowpass(np.zeros(100), 1e-3, 600.0, what="Q.cutoff")
    with pytest.raises(BmcError, match="more than 15 samples"):
        zero_phase_lowpass(np.zeros(10), 1e-3, 20.0)
