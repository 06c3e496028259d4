"""The plain C trial loop (the benchmark reference) against the analytic plant's numba loop."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.ilc.record import TrialErrors
from bmc.plants import c_reference
from bmc.plants.analytic import DEMO_CONDITIONS, AnalyticPlant, demo_plant
from bmc.plants.c_reference import CReferencePlant, compile_trial_loop
from bmc.trial import quintic_reference

needs_cc = pytest.mark.skipif(c_reference.c_compiler() is None, reason="no C compiler")

# The C source does the numba loop's operations in the same order without fused multiply-adds,
# so only libm's tanh, exp, sin and cos may differ from numba's, by an ulp (~1e-16 relative) per
# call. The closed loop under PD feedback is stable: such rounding does not grow over the trial's
# 2,500 steps beyond ~1e-13 rad; 1e-11 leaves a margin and still catches any changed term (one
# wrong sign or constant moves the state by more than 1e-6).
STATE_TOLERANCE = 1e-11


@needs_cc
@pytest.mark.parametrize("condition", DEMO_CONDITIONS)
def test_c_trial_matches_the_analytic_plant(condition):
    python = demo_plant(condition, seed=3)
    c = CReferencePlant(python.arm, python.conditions, python.substeps)
    reference, controller = quintic_reference(), HybridController()
    # A feedforward off the oracle by a smooth error, so that the feedback acts as well.
    feedforward = python.oracle(reference) * 0.9
    for trial in (0, 5):
        a = python.run_trial(reference, feedforward, controller, trial=trial)
        b = c.run_trial(reference, feedforward, controller, trial=trial)
        for name in ("q_true", "qd_true", "q", "qd", "torque", "feedback"):
            np.testing.assert_allclose(
                getattr(b, name), getattr(a, name), rtol=0, atol=STATE_TOLERANCE, err_msg=name
            )
        errors = [
            TrialErrors.measure(
                trial, 1.0, reference, x.q, x.qd, q_true=x.q_true, qd_true=x.qd_true
            )
            for x in (a, b)
        ]
        np.testing.assert_allclose(errors[1].qd_true_rms, errors[0].qd_true_rms, atol=1e-11)
        # Not a trivial trial: the arm moved and the feedback worked.
        assert np.ptp(a.q_true[:, 0]) > 0.5
        assert np.max(np.abs(a.feedback)) > 0.1


@needs_cc
def test_c_trial_reports_a_non_finite_state_like_the_plant():
    plant = AnalyticPlant()
    c = CReferencePlant()
    reference, controller = quintic_reference(), HybridController()
    wild = np.full((reference.n_samples, 2), 1e300)
    messages = []
    for p in (plant, c):
        with pytest.raises(BmcError, match="non-finite") as err:
            p.run_trial(reference, wild, controller)
        messages.append(str(err.value))
    assert messages[0] == messages[1]


@needs_cc
def test_c_loop_refuses_a_strided_array():
    plant = AnalyticPlant()
    reference, controller = quintic_reference(), HybridController()
    args = list(plant.loop_arguments(reference, plant.oracle(reference), controller))
    args[15] = np.empty((reference.n_samples, 4))[:, ::2]
    with pytest.raises(BmcError, match="argument 15: expected a C-contiguous float64"):
        compile_trial_loop()(*args)


def test_no_compiler_means_no_loop(monkeypatch):
    monkeypatch.setenv("CC", "bmc-no-such-compiler")
    compile_trial_loop.cache_clear()
    try:
        assert compile_trial_loop() is None
        with pytest.raises(BmcError, match="expected a C compiler"):
            CReferencePlant()
    finally:
        compile_trial_loop.cache_clear()
