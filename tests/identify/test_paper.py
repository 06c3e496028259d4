"""The computed-torque baseline: eq. (5)'s regressor, estimation from trial logs, CTM torque."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.identify.ctm import ctm_torque
from bmc.identify.paper import (
    THETA_NAMES,
    Identification,
    estimate,
    from_theta,
    regressor,
    to_theta,
)
from bmc.identify.recursive import estimate_recursive
from bmc.identify.signals import DEFAULT_MIN_SPEED, DifferentiationFilter, log_signals
from bmc.motion.motion import Motion
from bmc.motion.paper import KP, KV, PRIMITIVE, table_i, table_ii
from bmc.motion.time_scale import Linear
from bmc.numerics.interp import mid_period
from bmc.plants.analytic import demo_plant
from bmc.plants.two_link import TwoLinkArm
from bmc.trial import Reference

RATE = 1000.0


def _reference(motion: Motion) -> Reference:
    traj = motion.sample(RATE)
    return Reference(t=traj.t, q=traj.q, qd=traj.qd, dt=1.0 / RATE, qdd=traj.qdd)


def _basis_logs(condition: str, feedforward: str = "oracle"):
    """One trial per Table I basis motion on the default plant, trial index = motion index."""
    plant = demo_plant(condition)
    controller = HybridController(KV, KP)
    logs = []
    for i, motion in enumerate(table_i()):
        ref = _reference(motion)
        ff = plant.oracle(ref) if feedforward == "oracle" else np.zeros((ref.n_samples, 2))
        logs.append(plant.run_trial(ref, ff, controller, trial=i))
    return plant, logs


@pytest.fixture(scope="module")
def paper_logs():
    return _basis_logs("paper")


@pytest.fixture(scope="module")
def paper_estimate(paper_logs):
    return estimate(paper_logs[1])


def _relative(result, truth) -> np.ndarray:
    ref = to_theta(truth)
    return (result.theta - ref) / ref


# ---------------------------------------------------------------------------------------------
# The regressor of eq. (5).
# ---------------------------------------------------------------------------------------------


def test_regressor_matches_the_arms_inverse_dynamics():
    rng = np.random.default_rng(4)
    n = 500
    q = rng.uniform(-np.pi, np.pi, (n, 2))
    qd = rng.uniform(-3.0, 3.0, (n, 2))
    qd[:20] = 0.0  # at rest sgn(0) = 0 in both implementations
    qd[20:40, 1] = 0.0
    qdd = rng.uniform(-10.0, 10.0, (n, 2))
    for arm in (
        TwoLinkArm(),
        TwoLinkArm(mass=(5.0, 3.0), com=(0.2, 0.1), viscous=(0.5, 2.0), coulomb=(1.0, 0.3)),
    ):
        tau = arm.inverse_dynamics(q, qd, qdd)
        y = regressor(q, qd, qdd)
        assert y.shape == (n, 2, len(THETA_NAMES))
        # Two implementations of the same sums over O(10) terms of O(100) N·m: rounding ~1e-13.
        np.testing.assert_allclose(y @ to_theta(arm.paper_parameters), tau, rtol=0, atol=1e-11)


def test_theta_round_trip_and_order():
    truth = TwoLinkArm().paper_parameters
    theta = to_theta(truth)
    assert theta[1] == truth.a and theta[2] == truth.a22  # [a11, a, a22, ...] as eq. (22)
    assert from_theta(theta) == truth


# ---------------------------------------------------------------------------------------------
# Signal processing.
# ---------------------------------------------------------------------------------------------


def test_filter_reproduces_a_smooth_motion_and_its_documented_cutoffs():
    traj = table_i()[0].sample(RATE)
    log = SimpleNamespace(t=traj.t, q=traj.q, torque=np.zeros_like(traj.q))
    s = log_signals(log, min_speed=DEFAULT_MIN_SPEED)
    keep = s.valid[:, 0]
    # The degree-4 fit is exact for quartics; on the quintic its bias is of sixth-derivative
    # order, measured 3e-7 of the peak acceleration. 1e-5 leaves room and catches a wrong scale.
    peak = np.abs(traj.qdd).max()
    assert np.abs(s.qdd - traj.qdd)[keep].max() < 1e-5 * peak
    assert np.abs(s.qd - traj.qd)[keep].max() < 1e-5 * np.abs(traj.qd).max()
    filt = DifferentiationFilter()
    assert filt.window_samples(1e-3) == 101
    # The module notes quote these to 0.1 Hz; the grid of cutoff() has 0.025 Hz steps.
    for deriv, hz in ((0, 16.8), (1, 12.4), (2, 14.0)):
        assert filt.cutoff(1e-3, deriv) == pytest.approx(hz, abs=0.06)


def test_rows_at_low_speed_are_left_out(paper_logs):
    log = paper_logs[1][0]
    s = log_signals(log)
    half = DifferentiationFilter().window_samples(1e-3) // 2 + 1
    for j in range(2):
        slow = np.flatnonzero(np.abs(s.qd[:, j]) < DEFAULT_MIN_SPEED)
        assert slow.size  # the motion starts and ends at rest
        for k in slow:  # the window around a slow sample is not used
            assert not s.valid[max(k - half, 0) : k + half + 1, j].any()
    assert 0 < s.n_rows < 2 * log.n_samples


# ---------------------------------------------------------------------------------------------
# Batch estimation.
# ---------------------------------------------------------------------------------------------

# Error budget of the paper condition (no noise, eq. 5 exact up to the plant's tanh friction,
# below 1e-20 N·m above min_speed): the filter's gains deviate from ideal by at most 3.2e-4 at
# 2 Hz and 2e-5 at 1 Hz, where the quintics' content lies, and they act nearly alike on both
# sides of eq. (5); the half-period alignment of the held torque leaves a second-order residue
# (pi f dt)² = 4e-5 at 2 Hz. Measured: 1.5e-6 (oracle runs), 5.8e-6 (PD-only runs). 1e-4 bounds
# the budget.
PAPER_RTOL = 1e-4


def test_recovers_the_arm_from_the_basis_motion_logs(paper_logs, paper_estimate):
    plant, _ = paper_logs
    result = paper_estimate
    assert isinstance(result, Identification)
    assert result.success, result.message
    rel = _relative(result, plant.arm.paper_parameters)
    assert np.abs(rel).max() < PAPER_RTOL, dict(zip(THETA_NAMES, rel, strict=True))
    # Measured 8.0: Table I excites all seven constants well (unit-norm columns).
    assert 1.0 <= result.condition_number < 100.0
    # Residual: the same budget in torque, against a peak torque of ~10 N·m. Measured 2e-6 N·m.
    assert np.all(result.residual_rms < 1e-4)
    assert 0 < result.n_samples < 2 * sum(log.n_samples for log in paper_logs[1])
    rel_dict = result.relative_error(plant.arm.paper_parameters)
    assert list(rel_dict) == list(THETA_NAMES)


def test_recovers_the_arm_from_pd_only_logs():
    plant, logs = _basis_logs("paper", feedforward="none")
    result = estimate(logs)
    assert result.success, result.message
    # The same budget as above (PAPER_RTOL); the arm lags its reference, but every joint moves.
    assert np.abs(_relative(result, plant.arm.paper_parameters)).max() < PAPER_RTOL


def test_noise_condition_stays_within_the_friction_drift():
    plant, logs = _basis_logs("noise")
    result = estimate(logs)
    assert result.success, result.message
    truth = plant.arm.paper_parameters
    rel = _relative(result, truth)
    # Sensor noise alone moves the estimate by <= 5e-5 (measured without drift); the friction
    # drift of 2 % per trial is what shows, and a constant friction cannot fit four trials with
    # different ones: its misfit leaks into the inertia columns, measured up to 1.4e-3 (a).
    assert np.abs(rel[:3]).max() < 1e-2
    # Each friction estimate lies in the span of the four trials' drift factors (a weighted mean
    # of them), widened by 1 % for that leakage; measured, rho1 lies 0.2 % outside the span.
    factors = np.array([plant.friction_factors(i) for i in range(len(logs))])  # (trial, kind, j)
    for name, kind, j in (("d1", 0, 0), ("d2", 0, 1), ("rho1", 1, 0), ("rho2", 1, 1)):
        ratio = getattr(result.parameters, name) / getattr(truth, name)
        low, high = factors[:, kind, j].min(), factors[:, kind, j].max()
        assert low - 0.01 <= ratio <= high + 0.01, (name, ratio, low, high)


def test_rotor_condition_biases_a22_by_a_measured_amount(paper_estimate):
    plant, logs = _basis_logs("rotor")
    result = estimate(logs)
    arm = plant.arm
    truth = arm.paper_parameters
    rel = _relative(result, truth)
    # Joint 2's rotor adds J2 = 0.2125 kg·m² to H22 but not to H12 (eq. 4 forces H22 = a22 part of
    # H12): no a22 fits both, and least squares lands between them. Measured +16.6 % (a11 -3.5 %).
    bias = (result.parameters.a22 - truth.a22) / arm.rotor_inertia[1]
    assert 0.1 < bias < 0.9, bias  # strictly between "H12's a22" and "H22's a22 + J2"
    assert 0.05 < rel[2] < arm.rotor_inertia[1] / truth.a22
    # The broken structure shows in the residual, 1e4 times that of the paper condition
    # (measured 0.025 N·m against 2e-6 N·m): a user can see it in their own data.
    assert np.all(result.residual_rms > 1e3 * paper_estimate.residual_rms)


# ---------------------------------------------------------------------------------------------
# Recursive estimation.
# ---------------------------------------------------------------------------------------------


def test_recursive_estimate_converges_to_the_batch_one(paper_logs, paper_estimate):
    _, logs = paper_logs
    rls = estimate_recursive(logs)
    assert rls.success, rls.message
    assert rls.n_samples == paper_estimate.n_samples
    # Without forgetting RLS minimises the batch cost plus |θ|²/P0 with P0 = 1e6: a relative
    # perturbation ~1e-10 against rows summing to ~1e4 (measured 1.5e-10).
    np.testing.assert_allclose(rls.theta, paper_estimate.theta, rtol=1e-7)
    assert rls.history.shape == (sum(log.n_samples for log in logs), len(THETA_NAMES))
    np.testing.assert_array_equal(rls.history[-1], rls.theta)
    assert np.all(np.diff(rls.t) > 0)
    # The first basis log alone (2 s) already determines the arm on noise-free data: measured
    # 1e-6 from the batch estimate at its end; 1e-4 is PAPER_RTOL's budget.
    end_of_first = logs[0].n_samples - 1
    err = np.abs(rls.history[end_of_first] - paper_estimate.theta) / np.abs(paper_estimate.theta)
    assert err.max() < PAPER_RTOL


def test_recursive_estimate_with_forgetting(paper_logs, paper_estimate):
    plant, logs = paper_logs
    start = from_theta(0.5 * to_theta(plant.arm.paper_parameters))
    rls = estimate_recursive(logs, forgetting=0.9995, initial=start, initial_covariance=10.0)
    # A memory of ~2000 rows (1 s) of noise-free data still determines the arm: the truth is in
    # every window, measured 1.4e-6 from the batch estimate; bound by PAPER_RTOL's budget.
    np.testing.assert_allclose(rls.theta, paper_estimate.theta, rtol=PAPER_RTOL)


# ---------------------------------------------------------------------------------------------
# The CTM feedforward.
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", range(5))
def test_ctm_torque_with_true_parameters_is_the_inverse_dynamics(case):
    arm = TwoLinkArm()
    target = table_ii()[case]
    params = arm.paper_parameters
    tau = ctm_torque(params, target, RATE, at_instants=True)
    traj = target.sample(RATE)
    assert tau.shape == (traj.t.size, 2)
    # Two implementations of eq. (5) on the same samples: rounding only.
    exact = arm.inverse_dynamics(traj.q, traj.qd, traj.qdd)
    np.testing.assert_allclose(tau, exact, rtol=0, atol=1e-11)
    np.testing.assert_allclose(ctm_torque(params, traj, RATE, at_instants=True), exact, atol=1e-11)
    ref = _reference(target)
    np.testing.assert_allclose(ctm_torque(params, ref, RATE, at_instants=True), exact, atol=1e-11)
    # By default the torque to hold over [t_k, t_k + dt): eq. (5) at t_k + dt/2, the state there
    # interpolated (quintic Hermite). Against the motion's exact state at mid-period: case 1's
    # cubic r(t) makes the path no polynomial, an O(dt⁴) error in q̈, measured below 1e-9 N·m.
    # Off rest (|q̇| > 0.02 rad/s) so that sgn(q̇) is the same at both.
    mid = np.minimum(traj.t + 0.5 / RATE, target.duration)
    state = target.at_primitive_time(target.primitive_time(mid))
    held = arm.inverse_dynamics(state.q, state.qd, state.qdd)
    moving = np.all(np.abs(state.qd) > 0.02, axis=1)
    for source in (target, traj, ref):
        tau = ctm_torque(params, source, RATE)
        np.testing.assert_allclose(tau[moving], held[moving], rtol=0, atol=1e-8)
        np.testing.assert_allclose(tau[-1], exact[-1], rtol=0, atol=1e-11)  # at rest at the end


@pytest.mark.parametrize("case", range(5))
def test_ctm_with_the_true_constants_is_the_hold_aware_oracle(case):
    """In the paper condition CTM's model is the plant's own: with the exact constants of eq. (5)
    it is the plant's (hold-aware) oracle, wherever the plant's smoothed Coulomb law is
    ``rho sgn(v)`` to rounding (``2 rho exp(-2|v|/eps) < 1e-16`` N·m for |v| > 0.04 rad/s)."""
    plant = demo_plant("paper")
    ref = _reference(table_ii()[case])
    ctm = ctm_torque(TwoLinkArm().paper_parameters, ref, RATE)
    oracle = plant.oracle(ref)
    _, qd_mid, _ = mid_period(ref.q, ref.qd, ref.qdd, ref.dt)
    moving = np.all(np.abs(qd_mid) > 0.04, axis=1)
    assert moving.mean() > 0.75  # all but the ends, near rest
    np.testing.assert_allclose(ctm[moving], oracle[moving], rtol=0, atol=1e-11)
    assert not np.allclose(
        ctm, ctm_torque(TwoLinkArm().paper_parameters, ref, RATE, at_instants=True)
    )


def test_ctm_torque_takes_an_estimation_result(paper_estimate):
    target = table_ii()[3]
    tau = ctm_torque(paper_estimate, target, RATE)
    exact = ctm_torque(TwoLinkArm().paper_parameters, target, RATE)
    # Each constant errs by < PAPER_RTOL, and the torque is a sum of terms no larger than the peak
    # over a handful of constants: PAPER_RTOL of the peak bounds it with margin.
    assert np.abs(tau - exact).max() < PAPER_RTOL * np.abs(exact).max()


# ---------------------------------------------------------------------------------------------
# Bad input.
# ---------------------------------------------------------------------------------------------


def _still_joint2_log():
    """A trial of the default arm in which joint 2 is held still and joint 1 moves."""
    motion = Motion.from_degrees(PRIMITIVE, (1.0, 0.0), (-50.0, 5.0), Linear(1.0), name="still2")
    plant = demo_plant("paper")
    ref = _reference(motion)
    return plant.run_trial(ref, plant.oracle(ref), HybridController(KV, KP))


def test_rank_deficient_data_name_the_undetermined_constants():
    # With joint 2 still, d2 and rho2 have no data, and a constant elbow angle makes a11 and a
    # collinear (h11 = a11 + 2a cos q2): the hold-aware oracle tracks to 1e-6 rad/s, so q2
    # no longer wanders the 1e-4 rad that told them apart numerically with the instant oracle.
    with pytest.raises(
        BmcError, match=r"rank-deficient.*do not determine a11, a, d2, rho2"
    ) as info:
        estimate([_still_joint2_log()])
    assert "\n" not in str(info.value)
    with pytest.raises(BmcError, match=r"rank-deficient"):
        estimate_recursive([_still_joint2_log()])


def _log(n=400, **change):
    t = np.arange(n) * 1e-3
    q = 0.01 * np.column_stack((np.sin(t), np.cos(t)))  # slower than min_speed throughout
    return SimpleNamespace(**{"t": t, "q": q, "torque": np.zeros((n, 2)), **change})


@pytest.mark.parametrize(
    ("call", "pattern"),
    [
        (
            lambda: regressor(np.zeros((5, 2)), np.zeros((4, 2)), np.zeros((5, 2))),
            r"regressor: qd: expected shape \(5, 2\)",
        ),
        (
            lambda: regressor(np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((5, 3))),
            r"regressor: q: expected shape \(N, 2\)",
        ),
        (
            lambda: regressor(np.zeros((5, 2)), np.full((5, 2), np.nan), np.zeros((5, 2))),
            r"regressor: qd: expected finite values",
        ),
        (
            lambda: estimate([_log(q=np.full((400, 2), np.nan))]),
            r"logs\[0\]\.q: expected finite values",
        ),
        (
            lambda: estimate([_log(torque=np.zeros((399, 2)))]),
            r"logs\[0\]\.torque: expected shape \(400, 2\)",
        ),
        (lambda: estimate([_log(), _log(n=20)]), r"logs\[1\]\.t: expected at least 101 samples"),
        (
            lambda: estimate([_log(t=np.arange(400) ** 1.01 * 1e-3)]),
            r"logs\[0\]\.t: expected uniformly increasing",
        ),
        (
            lambda: estimate([SimpleNamespace(t=np.zeros(3), q=np.zeros((3, 2)))]),
            r"logs\[0\]: expected a TrialLog .* without torque",
        ),
        (lambda: estimate([]), r"logs: expected at least one trial log"),
        (
            lambda: estimate([_log()]),
            r"logs: expected at least 7 rows",
        ),  # never faster than 0.05 rad/s
        (lambda: estimate([_log()], min_speed=-1.0), r"min_speed: expected a number >= 0 rad/s"),
        (lambda: estimate([_log()], filter="savgol"), r"filter: expected a DifferentiationFilter"),
        (
            lambda: DifferentiationFilter(window=0.0),
            r"DifferentiationFilter\.window: expected a number > 0 s",
        ),
        (
            lambda: DifferentiationFilter(polyorder=1),
            r"DifferentiationFilter\.polyorder: expected an integer in \[2, 6\]",
        ),
        (
            lambda: estimate_recursive([_log()], forgetting=0.0),
            r"forgetting: expected a factor in \(0, 1\]",
        ),
        (
            lambda: estimate_recursive([_log()], initial_covariance=np.inf),
            r"initial_covariance: expected a finite number > 0",
        ),
        (lambda: from_theta(np.zeros(6)), r"theta: expected shape \(7\)"),
        (lambda: to_theta(np.zeros(7)), r"parameters: expected a PaperParameters"),
        (
            lambda: ctm_torque(TwoLinkArm().paper_parameters, "case1"),
            r"target: expected a Motion, Trajectory or Reference",
        ),
        (
            lambda: ctm_torque(TwoLinkArm().paper_parameters, table_ii()[0], rate_hz=0.0),
            r"rate_hz: expected a number > 0 Hz",
        ),
        (
            lambda: ctm_torque(TwoLinkArm().paper_parameters, table_ii()[0].sample(500.0), 1000.0),
            r"target\.t: expected the control grid k / rate at rate = 1000 Hz",
        ),
        (
            lambda: ctm_torque(
                TwoLinkArm().paper_parameters,
                Reference.from_samples(np.zeros((5, 2)), np.zeros((5, 2))),
            ),
            r"target\.qdd: expected the reference accelerations",
        ),
    ],
)
def test_bad_input_raises_one_line_naming_the_field(call, pattern):
    with pytest.raises(BmcError, match=pattern) as info:
        call()
    assert "\n" not in str(info.value)
