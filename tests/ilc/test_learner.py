"""The learner and its checkpoints (bmc.ilc.learner, bmc.ilc.loop), on the simulated arm."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.experiments.learn import EVALUATION_TRIALS
from bmc.files.checkpoint import StateFolder, load_state
from bmc.files.spec import default_spec_path, load_spec
from bmc.ilc.laws import NaiveLaw
from bmc.ilc.learner import Learner
from bmc.ilc.loop import evaluate, learn
from bmc.motion.paper import KP, KV
from bmc.plants.analytic import demo_plant


@pytest.fixture(scope="module")
def spec():
    return load_spec(default_spec_path())


# ---------------------------------------------------------------------------------------------
# Must show: convergence, the oracle floor, divergence detected


def test_paper_condition_cuts_velocity_error_100_fold_within_40_trials(spec):
    plant = demo_plant("paper", 0)
    assert spec.learner.settings.max_trials == 40
    for motion in spec.motions:
        result = learn(plant, spec.reference(motion), spec.learner, spec.controller)
        assert result.success and result.trials <= 40
        first = np.array(result.record[0].qd_rms)
        best = np.array(result.record[result.best_trial].qd_rms)
        # The figure, per joint. Measured: 2,400 (a) … 175 (d, joint 2) -fold.
        assert np.all(first / best >= 100.0), (motion.name, first / best)
        # No noise: the measured signals are the true ones.
        assert result.record[-1].qd_rms == result.record[-1].qd_true_rms


def test_stribeck_condition_learns_to_within_2x_of_the_oracle_floor(spec):
    plant = demo_plant("stribeck", 0)
    for motion in spec.motions:
        ref = spec.reference(motion)
        result = learn(plant, ref, spec.learner, spec.controller)
        assert result.success
        # Same plant, seed and trial keys for both; true velocities, averaged over 5 fresh trials
        # (the trial-to-trial drift makes one trial's figure scatter by ~30 %).
        learned = evaluate(plant, ref, result.tau, spec.controller, EVALUATION_TRIALS)
        oracle = evaluate(plant, ref, plant.oracle(ref), spec.controller, EVALUATION_TRIALS)
        err = np.hypot(*np.mean([e.qd_true_rms for e in learned], axis=0))
        floor = np.hypot(*np.mean([e.qd_true_rms for e in oracle], axis=0))
        # The bound. Measured on seed 0: 1.2-1.7x.
        assert err <= 2.0 * floor, (motion.name, err, floor)


def test_naive_law_is_detected_as_diverging_and_stopped(spec):
    plant = demo_plant("paper", 0)
    ctl = HybridController(KV, KP)
    learner = Learner(NaiveLaw(ctl), replace(spec.learner.settings, max_trials=200))
    result = learn(plant, spec.reference(spec.motions[0]), learner, ctl)
    assert not result.success and result.status == "diverged"
    assert "diverged" in result.message
    # Stopped well before the budget, after at least one back-off (which halves the gain): the
    # error grew 2x within a few trials at gain 1, and at gain 0.5 it still never fell below the
    # first trial's. Measured: 11 trials, one back-off.
    assert result.trials < 40
    assert result.backoffs >= 1 and result.gain <= 0.5
    assert any(r.backed_off for r in result.record)
    # Never a torque from a diverged trial: the best tested one, here the first (zero) torque.
    scores = [r.score for r in result.record]
    assert result.best_trial == int(np.argmin(scores)) == 0
    np.testing.assert_array_equal(result.tau, 0.0)
    assert max(scores) > 1.4 * scores[0]  # it grew: 1.40 -> 2.07 rad/s at gain 1 (measured)


def test_torque_above_the_limit_is_refused(spec):
    plant = demo_plant("paper", 0)
    settings = replace(spec.learner.settings, torque_limit=np.array([2.0, 2.0]))
    learner = Learner(spec.learner.law, settings)
    result = learn(plant, spec.reference(spec.motions[0]), learner, spec.controller)
    refused = [r for r in result.record if "refused" in r.event]
    assert refused, [r.event for r in result.record]
    assert np.max(np.abs(result.tau)) <= 2.0


# ---------------------------------------------------------------------------------------------
# Checkpoints


class _Interrupt(Exception):
    pass


def test_resume_from_checkpoint_equals_an_uninterrupted_run(spec, tmp_path):
    plant = demo_plant("noise", 3)  # noise on: the per-(seed, trial) keys must line up on resume
    ref = spec.reference(spec.motions[1])
    learner = Learner(spec.learner.law, replace(spec.learner.settings, max_trials=12))

    def folder(name, meta=None):
        return StateFolder(tmp_path / name, ref.t, ref.n_joints, meta or {})

    whole = learn(plant, ref, learner, spec.controller, checkpoint=folder("whole"))

    class StopAfter5(StateFolder):
        def save(self, state):
            super().save(state)
            if state.trial == 5:
                raise _Interrupt

    with pytest.raises(_Interrupt):
        learn(
            plant, ref, learner, spec.controller, checkpoint=StopAfter5(tmp_path / "cut", ref.t, 2)
        )
    state, _ = load_state(tmp_path / "cut", ref.t, 2)
    assert state.trial == 5 and state.status == "running"
    resumed = learn(plant, ref, learner, spec.controller, checkpoint=folder("cut"))
    np.testing.assert_array_equal(resumed.tau, whole.tau)
    assert resumed.record == whole.record
    assert (resumed.status, resumed.trials, resumed.best_trial) == (
        whole.status,
        whole.trials,
        whole.best_trial,
    )
    # Only the named files stay: the next torque and the best one.
    assert len(list((tmp_path / "cut").glob("feedforward_*.csv"))) <= 2
    # A checkpoint made with other settings is refused, not silently mixed in.
    with pytest.raises(BmcError, match="other settings"):
        learn(plant, ref, learner, spec.controller, checkpoint=folder("cut", {"seed": 9}))
