"""Learning laws, the learner and its checkpoints (bmc.ilc), on the simulated arm."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.experiments.learn import EVALUATION_TRIALS
from bmc.files.checkpoint import load_state
from bmc.files.columns import read_csv, write_csv
from bmc.files.spec import default_spec_path, load_spec
from bmc.ilc.laws import ArimotoLaw, InertiaGuess, InverseModelLaw, NaiveLaw, QFilter
from bmc.ilc.learner import Learner, LearnerSettings
from bmc.ilc.loop import evaluate, learn
from bmc.ilc.record import TrialErrors
from bmc.motion.paper import KP, KV
from bmc.plants.analytic import demo_plant
from bmc.trial import Reference


@pytest.fixture(scope="module")
def spec():
    return load_spec(default_spec_path())


def _ramp_reference(n=2001, dt=1e-3):
    t = dt * np.arange(n)
    q = np.column_stack((0.1 * t, -0.2 * t))
    qd = np.tile([0.1, -0.2], (n, 1))
    return Reference(t, q, qd, dt, np.zeros((n, 2)))


# ---------------------------------------------------------------------------------------------
# Laws: signs, filter


def test_corrections_add_torque_where_the_joint_lags():
    # Δq = q - q_r (eq. 2): a joint behind its reference has Δq < 0, Δq̇ < 0 and needs more torque.
    ref = _ramp_reference()
    lag = 0.01 * np.ones((ref.n_samples, 2))
    q, qd = ref.q - lag, ref.qd - lag
    tau = np.zeros((ref.n_samples, 2))
    ctl = HybridController(KV, KP)
    naive = NaiveLaw(ctl).update(tau, ref, q, qd)
    np.testing.assert_allclose(naive, 0.01 * (np.array(KV) + np.array(KP)) * np.ones_like(tau))
    # u_fb of eq. (2) from the controller itself: the naive law adds exactly the feedback.
    np.testing.assert_allclose(naive, ctl.feedback(q, qd, ref.q, ref.qd))
    ari = ArimotoLaw((2.0, 1.0), (3.0, 0.5), QFilter(None)).update(tau, ref, q, qd, gain=0.5)
    np.testing.assert_allclose(ari, 0.5 * 0.01 * np.array([5.0, 1.5]) * np.ones_like(tau))
    # A lagging acceleration (Δq̇ falling) also adds torque through Ĥ Δq̈; constant Δq̇ adds none.
    guess = InertiaGuess(4.0, 0.8, 0.9)
    law = InverseModelLaw(guess, 0.5, ctl, QFilter(None))
    inv = law.update(tau, ref, q, qd)
    np.testing.assert_allclose(inv, naive, atol=1e-12)  # Δq̈ = 0 exactly: only rounding
    t = ref.t[:, None]
    slow = law.update(tau, ref, ref.q - 0.5 * t**2 * [1, 1], ref.qd - t * [1, 1])
    h = guess.mass_matrix(ref.q)
    expected = 0.5 * h.sum(axis=2) + ctl.feedback(ref.q - 0.5 * t**2, ref.qd - t, ref.q, ref.qd)
    # np.gradient of a linear ramp is exact; 1e-9 covers rounding of t² over 2 s.
    np.testing.assert_allclose(slow[5:-5], expected[5:-5], atol=1e-9)


def test_q_filter_is_zero_phase_and_low_pass():
    dt = 1e-3
    t = dt * np.arange(3001)
    slow = np.sin(2 * np.pi * 1.0 * t)
    fast = 0.1 * np.sin(2 * np.pi * 200.0 * t)
    out = QFilter(20.0).apply(np.column_stack((slow + fast, slow)), dt)
    # Butterworth order 4 forward-backward: |H(1 Hz)|² = 1 - 1e-10; no lag at all. The 0.1 at
    # 200 Hz is cut by (20/200)^8 = 1e-8. The ends are padded, so compare the inside.
    inner = slice(300, -300)
    np.testing.assert_allclose(out[inner, 0], slow[inner], atol=1e-6)
    np.testing.assert_allclose(out[inner, 1], slow[inner], atol=1e-6)
    np.testing.assert_array_equal(QFilter(None).apply(slow[:, None], dt), slow[:, None])
    with pytest.raises(BmcError, match="Nyquist"):
        QFilter(600.0).apply(slow[:, None], dt)


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: QFilter(-1.0), "QFilter.cutoff_hz"),
        (lambda: InertiaGuess(1.0, 0.8, 0.9), "InertiaGuess"),  # H not positive definite
        (lambda: InverseModelLaw(InertiaGuess(4, 0.8, 0.9), 1.5), "guess_scale"),
        (lambda: ArimotoLaw((1.0, -1.0)), "ArimotoLaw.phi"),
        (lambda: ArimotoLaw((1.0,), (0.0, 0.0)), r"ArimotoLaw.psi: .*1 \(one per joint\)"),
        (
            lambda: InverseModelLaw(
                InertiaGuess(4, 0.8, 0.9), 0.5, HybridController((1.0,), (1.0,))
            ),
            "InverseModelLaw.guess: expected an inertia guess for the controller's 1 joints",
        ),
        (
            lambda: Learner(ArimotoLaw(), LearnerSettings(torque_limit=(1.0, 2.0, 3.0))),
            "Learner.settings.torque_limit: expected 2 values",
        ),
        (lambda: LearnerSettings(growth=1.0), "LearnerSettings.growth"),
        (lambda: LearnerSettings(backoff=1.0), "LearnerSettings.backoff"),
        (lambda: LearnerSettings(torque_limit=(1.0, 0.0)), "LearnerSettings.torque_limit"),
        (lambda: TrialErrors(0, 1.0, (np.nan,), (0.0,), (0.0,), (0.0,)), "TrialErrors.q_rms"),
    ],
)
def test_values_validate_and_name_the_field(make, field):
    with pytest.raises(BmcError, match=field):
        make()


def test_csv_reads_back_every_double_exactly(tmp_path):
    # Checkpoint resume is exact only if the learner's torque equals its file's content.
    x = (
        np.random.default_rng(1).normal(scale=7.0, size=(500, 2))
        * 10.0 ** np.arange(-6, 4, 0.02)[:, None]
    )
    write_csv(tmp_path / "x.csv", {"a": x[:, 0], "b": x[:, 1]})
    back = read_csv(tmp_path / "x.csv", ["a", "b"])
    np.testing.assert_array_equal(np.column_stack((back["a"], back["b"])), x)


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
    assert any("back off" in r.event for r in result.record)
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
    whole = learn(plant, ref, learner, spec.controller, checkpoint=tmp_path / "whole")

    def stop_at_5(state):
        if state.trial == 5:
            raise _Interrupt

    with pytest.raises(_Interrupt):
        learn(
            plant,
            ref,
            learner,
            spec.controller,
            checkpoint=tmp_path / "cut",
            on_checkpoint=stop_at_5,
        )
    state, _ = load_state(tmp_path / "cut", ref.t, 2)
    assert state.trial == 5 and state.status == "running"
    resumed = learn(plant, ref, learner, spec.controller, checkpoint=tmp_path / "cut")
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
        learn(plant, ref, learner, spec.controller, checkpoint=tmp_path / "cut", meta={"seed": 9})
