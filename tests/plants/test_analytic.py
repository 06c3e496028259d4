"""The analytic plant of eq. (1) (bmc.plants.analytic) and its refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.plants.analytic import (
    COULOMB_VELOCITY_SCALE,
    DEMO_CONDITIONS,
    AnalyticPlant,
    PlantConditions,
    demo_plant,
)
from bmc.plants.two_link import TwoLinkArm
from bmc.trial import Reference, TrialLog
from helpers import assert_log_layout


def quintic(scales=(0.8, 1.2), start_deg=(-30.0, 10.0), duration=2.5, dt=1e-3, phi_deg=80.0):
    """Eq. (6) on a linear time scale, sampled at ``k dt``: the paper's Case 2 by default."""
    n = round(duration / dt) + 1
    t = dt * np.arange(n)
    s = t / duration
    phi = np.deg2rad(phi_deg)
    m = np.asarray(scales)
    q = np.deg2rad(start_deg) + np.outer(phi * (6 * s**5 - 15 * s**4 + 10 * s**3), m)
    qd = np.outer(phi * 30 * s**2 * (1 - s) ** 2 / duration, m)
    qdd = np.outer(phi * 60 * s * (1 - s) * (1 - 2 * s) / duration**2, m)
    return Reference(t=t, q=q, qd=qd, dt=dt, qdd=qdd)


# ---------------------------------------------------------------------------------------------
# An independent fine integrator: eq. (1) written out in scalars from the arm's constants, RK4
# with many substeps, driven by the torque the plant logged (held over each control period).
# ---------------------------------------------------------------------------------------------


def fine_trajectory(plant: AnalyticPlant, log: TrialLog, dt: float, substeps: int = 30):
    arm, cond = plant.arm, plant.conditions
    pp = arm.paper_parameters
    a11, a22, a = pp.a11, pp.a22, pp.a
    h22 = a22 + (arm.rotor_inertia[1] if arm.joint2_rotor else 0.0)
    factors = plant.friction_factors(log.trial)
    d = [float(x) for x in arm.viscous * factors[0]]
    rho = [float(x) for x in arm.coulomb * factors[1]]
    rho_s = [r * (cond.static_ratio if cond.stribeck else 1.0) for r in rho]
    vs, eps = cond.stribeck_velocity, COULOMB_VELOCITY_SCALE

    def friction(v, j):
        coulomb = rho[j] + (rho_s[j] - rho[j]) * math.exp(-((v / vs) ** 2))
        return d[j] * v + coulomb * math.tanh(v / eps)

    def deriv(x, u):
        q2, v1, v2 = x[1], x[2], x[3]
        c2, s2 = math.cos(q2), math.sin(q2)
        h11, h12 = a11 + 2 * a * c2, a22 + a * c2
        r1 = u[0] + a * s2 * (2 * v1 * v2 + v2 * v2) - friction(v1, 0)
        r2 = u[1] - a * s2 * v1 * v1 - friction(v2, 1)
        det = h11 * h22 - h12 * h12
        return (v1, v2, (h22 * r1 - h12 * r2) / det, (h11 * r2 - h12 * r1) / det)

    h = dt / substeps
    x = (*log.q_true[0], *log.qd_true[0])
    out = [x[:2]]
    for u in log.torque[:-1].tolist():
        for _ in range(substeps):
            k1 = deriv(x, u)
            k2 = deriv([x[i] + 0.5 * h * k1[i] for i in range(4)], u)
            k3 = deriv([x[i] + 0.5 * h * k2[i] for i in range(4)], u)
            k4 = deriv([x[i] + h * k3[i] for i in range(4)], u)
            x = tuple(x[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(4))
        out.append(x[:2])
    return np.array(out)


@pytest.mark.parametrize("name", ["paper", "realistic"])
def test_integration_matches_fine_reference(name):
    plant = demo_plant(name, seed=11)
    ref = quintic()
    log = plant.run_trial(ref, plant.oracle(ref), HybridController(), trial=2)
    assert np.isclose(log.t[-1], 2.5)
    fine = fine_trajectory(plant, log, ref.dt)
    # Issue 3's bound. Measured: 1.5e-10 rad (paper), 9e-11 rad (realistic) with 3 substeps; the
    # 30-substep reference agrees with a 60-substep one to 4e-14 rad.
    np.testing.assert_allclose(log.q_true, fine, rtol=0, atol=1e-7)


def test_inverse_dynamics_inverts_the_simulated_dynamics():
    """The plant's own inverse dynamics (the oracle's model) undoes eq. (1) at random states."""
    plant = demo_plant("realistic")
    rng = np.random.default_rng(1)
    n = 40
    q = rng.uniform(-np.pi, np.pi, (n, 2))
    qd = rng.uniform(-2.0, 2.0, (n, 2))
    qd[:10] *= 1e-3  # include the regularised, Stribeck part of the friction law near rest
    u = rng.uniform(-20.0, 20.0, (n, 2))
    h = plant.arm.mass_matrix(q)
    bias = plant.inverse_dynamics(q, qd, np.zeros((n, 2)))
    qdd = np.linalg.solve(h, (u - bias)[..., None])[..., 0]
    # Linear in q̈, so inverting is exact up to rounding of ~20 N·m torques.
    np.testing.assert_allclose(plant.inverse_dynamics(q, qd, qdd), u, rtol=0, atol=1e-10)


def test_friction_law_agrees_with_the_arms_away_from_rest():
    arm = TwoLinkArm()
    plant = AnalyticPlant(arm)
    v = np.concatenate((np.linspace(0.02, 3.0, 50), -np.linspace(0.02, 3.0, 50)))
    qd = np.column_stack((v, v[::-1]))
    expected = arm.viscous * qd + arm.coulomb * np.sign(qd)
    # tanh vs sgn: 2ρ exp(-2|v|/ε) ≤ 1.24e-8 N·m for |v| ≥ 0.02 rad/s (module notes).
    np.testing.assert_allclose(plant.friction(qd), expected, rtol=0, atol=1.3e-8)
    np.testing.assert_array_equal(plant.friction(np.zeros((1, 2))), [[0.0, 0.0]])


def test_stribeck_friction_exceeds_coulomb_at_low_speed_only():
    arm = TwoLinkArm()
    cond = PlantConditions(stribeck=True)
    plant = AnalyticPlant(arm, cond)
    slow = np.full((1, 2), 10 * COULOMB_VELOCITY_SCALE)  # tanh(10) = 1 - 4e-9
    excess = plant.friction(slow) - arm.viscous * slow - arm.coulomb
    expected = (
        (cond.static_ratio - 1) * arm.coulomb * np.exp(-((slow / cond.stribeck_velocity) ** 2))
    )
    np.testing.assert_allclose(excess, expected, rtol=1e-7)  # tanh(10) leaves 4e-9 relative
    fast = np.full((1, 2), 0.3)
    # Beyond 3 v_s the excess is 0.4 ρ e⁻⁹ < 2e-4 N·m.
    np.testing.assert_allclose(
        plant.friction(fast), arm.viscous * fast + arm.coulomb, rtol=0, atol=2e-4
    )
    np.testing.assert_allclose(plant.friction(-slow), -plant.friction(slow))  # odd


def test_oracle_tracking_in_paper_condition():
    plant = AnalyticPlant()
    ref = quintic()
    log = plant.run_trial(ref, plant.oracle_at_instants(ref), HybridController())
    angle = np.max(np.abs(log.q_true - ref.q), axis=0)
    vel_rms = np.sqrt(np.mean((log.qd_true - ref.qd) ** 2, axis=0))
    # Measured: max angle error (4.0e-4, 5.8e-4) rad, RMS velocity error (4.9e-4, 7.7e-4) rad/s,
    # all from holding the torque over each period (next test); bounds give 1.7–2.5x room.
    assert np.all(angle < 1e-3), angle
    assert np.all(vel_rms < 1.3e-3), vel_rms


def test_oracle_residue_is_the_torque_hold():
    """Halving dt halves the instant oracle's error (a hold delay of dt/2); a midpoint oracle
    removes it, and the hold-aware oracle is that midpoint oracle."""
    plant = AnalyticPlant()
    c = HybridController()
    errors = []
    for dt in (1e-3, 5e-4):
        ref = quintic(dt=dt)
        log = plant.run_trial(ref, plant.oracle_at_instants(ref), c)
        errors.append(np.max(np.abs(log.q_true - ref.q)))
    # First order in dt: measured ratio 2.001. A model error would not shrink with dt.
    assert 1.9 < errors[0] / errors[1] < 2.1, errors
    ref = quintic()
    midpoint = plant.oracle_at_instants(quintic(dt=5e-4))[1::2]  # at t_k + dt/2, k < N - 1
    held = plant.oracle(ref)
    # The reference's state at mid-period by quintic Hermite: exact for the quintic, to rounding
    # of the angles divided by dt in q̇ (~1e-13 rad/s), which the regularised Coulomb law's slope
    # near rest (ρ/ε = 1,500 N·m·s/rad) magnifies: measured 9.5e-9 N·m, there only.
    np.testing.assert_allclose(held[:-1], midpoint, rtol=0, atol=1e-7)
    np.testing.assert_allclose(held[-1], plant.oracle_at_instants(ref)[-1], rtol=0, atol=1e-12)
    log = plant.run_trial(ref, held, c)
    # Second order: measured 5.2e-7 rad, against 5.8e-4 rad for the oracle at t_k.
    assert np.max(np.abs(log.q_true - ref.q)) < 1e-6


# The hold-aware oracle's residue is second order in dt: a held torque is the mid-period torque's
# mean only to dt²/24 of its second derivative, and the dynamics are not linear over a period.
# Measured on the paper plant (vel_rms of the demo's tracking_metrics, rad/s): Table II cases
# 1-5 at 1.48, 1.16, 0.92, 1.99, 2.14e-6; the instant oracle at 1.37, 0.92, 1.19, 1.87, 1.80e-3.
# 1e-5 (the bound) is 4.7x the worst hold-aware case; 1e-4 is 9x under the instant best.
HELD_ORACLE_VEL_RMS = 1e-5
INSTANT_ORACLE_VEL_RMS = 1e-4


@pytest.mark.parametrize("case", range(5))
def test_hold_aware_oracle_tracks_table_ii_in_the_paper_condition(case):
    from bmc.experiments.demo import tracking_metrics
    from bmc.files.spec import default_spec_path, load_spec
    from bmc.motion.paper import table_ii

    spec = load_spec(default_spec_path())
    plant = demo_plant("paper")
    ref = spec.reference(table_ii()[case])
    held = plant.run_trial(ref, plant.oracle(ref), spec.controller, trial=0)
    instant = plant.run_trial(ref, plant.oracle_at_instants(ref), spec.controller, trial=0)
    assert tracking_metrics(held, ref)["vel_rms"] <= HELD_ORACLE_VEL_RMS
    assert tracking_metrics(instant, ref)["vel_rms"] > INSTANT_ORACLE_VEL_RMS


def test_oracle_without_accelerations_differentiates_the_velocities():
    """A reference without qdd: both oracles take q̈ by second-order differences of q̇ (exact for
    the quintic's quartic q̇ up to O(dt²) at the ends)."""
    plant = AnalyticPlant()
    ref = quintic()
    bare = Reference(t=ref.t, q=ref.q, qd=ref.qd, dt=ref.dt)
    np.testing.assert_allclose(plant.oracle(bare), plant.oracle(ref), rtol=0, atol=1e-4)
    np.testing.assert_allclose(
        plant.oracle_at_instants(bare), plant.oracle_at_instants(ref), rtol=0, atol=1e-4
    )
    with pytest.raises(BmcError, match="oracle: expected a Reference"):
        plant.oracle(ref.q)


def test_reset_axiom_and_log_layout():
    plant = demo_plant("noise", seed=2)
    ref = quintic(duration=0.5)
    ff = plant.oracle(ref)
    log = plant.run_trial(ref, ff, HybridController(), trial=3)
    assert_log_layout(plant, log, ref, ff, trial=3)


def test_measurement_noise_levels():
    cond = PlantConditions.noise(seed=4)
    plant = AnalyticPlant(conditions=cond)
    ref = quintic()
    log = plant.run_trial(ref, plant.oracle(ref), HybridController(), trial=0)
    step = 2 * np.pi / cond.encoder_counts
    # Rounding to the nearest count: at most half a count (plus rounding of q/δ ~1e-16 relative).
    assert np.max(np.abs(log.q - log.q_true)) <= 0.5 * step * (1 + 1e-9)
    counts = log.q / step
    np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-6)
    v_err = np.sqrt(np.mean((log.qd - log.qd_true) ** 2))
    expected = math.hypot(cond.velocity_noise_std, step / ref.dt / math.sqrt(12))
    # Gaussian noise plus uniform rounding to δ/dt: RMS 2.0e-3 rad/s; 5002 samples give ~1 %
    # statistical spread, 10 % allows for the rounding not being exactly uniform.
    assert abs(v_err / expected - 1) < 0.1, (v_err, expected)


def test_same_seed_and_trial_same_log_other_trial_other_log():
    ref = quintic(duration=1.0)
    c = HybridController()
    plant = demo_plant("realistic", seed=7)
    ff = plant.oracle(ref)
    first = plant.run_trial(ref, ff, c, trial=5)
    again = demo_plant("realistic", seed=7).run_trial(ref, ff, c, trial=5)
    for name in ("q", "qd", "q_true", "qd_true", "torque", "feedback"):
        np.testing.assert_array_equal(getattr(first, name), getattr(again, name), err_msg=name)
    other = plant.run_trial(ref, ff, c, trial=6)
    assert not np.array_equal(first.qd - first.qd_true, other.qd - other.qd_true)  # noise
    assert not np.array_equal(first.q_true, other.q_true)  # drift moves the true arm
    assert not np.array_equal(plant.friction_factors(5), plant.friction_factors(6))
    reseeded = demo_plant("realistic", seed=8).run_trial(ref, ff, c, trial=5)
    assert not np.array_equal(first.qd, reseeded.qd)
    factors = np.array([plant.friction_factors(i) for i in range(200)])
    # exp(σ z): log-factors have std σ; 800 draws give a ~2.5 % spread on it.
    sigma = plant.conditions.drift_std
    assert abs(np.std(np.log(factors)) / sigma - 1) < 0.1
    # Without noise and drift the trial index changes nothing.
    paper = AnalyticPlant()
    np.testing.assert_array_equal(
        paper.run_trial(ref, ff, c, trial=0).q_true, paper.run_trial(ref, ff, c, trial=9).q_true
    )


def test_torque_limits_saturate():
    ref = quintic(duration=0.5)
    ff = np.tile([500.0, -500.0], (ref.n_samples, 1))
    plant = demo_plant("realistic")
    limit = plant.conditions.torque_limit
    log = plant.run_trial(ref, ff, HybridController())
    np.testing.assert_array_equal(log.torque, np.tile([limit[0], -limit[1]], (ref.n_samples, 1)))
    tight = plant.run_trial(ref, ff, HybridController(torque_limit=(10.0, 70.0)))
    # Both limits act: the controller's 10 N·m on joint 1, the actuator's 20 N·m on joint 2.
    np.testing.assert_array_equal(tight.torque[:, 0], 10.0)
    np.testing.assert_array_equal(tight.torque[:, 1], -limit[1])


def test_runaway_state_raises():
    ref = quintic(duration=0.2)
    ff = np.full((ref.n_samples, 2), 1e200)
    with pytest.raises(BmcError, match="non-finite"):
        AnalyticPlant().run_trial(ref, ff, HybridController())


def test_too_few_substeps_raises():
    ref = quintic(duration=0.2)
    # Paper condition: stiffness 3.6e3 /s near rest; one 1 ms step gives hλ = 3.6 > 2.5.
    with pytest.raises(BmcError, match=r"AnalyticPlant\.substeps: expected >= 2"):
        AnalyticPlant(substeps=1).run_trial(ref, np.zeros((ref.n_samples, 2)), HybridController())


def test_demo_plants():
    for name in DEMO_CONDITIONS:
        plant = demo_plant(name, seed=1)
        assert plant.arm.joint2_rotor == (name in ("rotor", "realistic"))
        c = plant.conditions
        noisy = name in ("noise", "stribeck", "realistic")
        assert c.velocity_noise == c.drift == noisy
        assert c.quantisation == (noisy or name == "friction")
        assert c.stribeck == (name in ("stribeck", "friction", "realistic"))
        assert c.saturation == (name == "realistic")
    with pytest.raises(BmcError, match="demo_plant: name"):
        demo_plant("hot")


# ---------------------------------------------------------------------------------------------
# Bad inputs: one BmcError naming the field.
# ---------------------------------------------------------------------------------------------


def test_bad_run_trial_arguments_raise():
    plant = AnalyticPlant()
    ref = quintic(duration=0.1)
    c = HybridController()
    n = ref.n_samples
    with pytest.raises(BmcError, match=r"run_trial\.feedforward: expected shape"):
        plant.run_trial(ref, np.zeros((n - 1, 2)), c)
    bad = np.zeros((n, 2))
    bad[3, 1] = np.nan
    with pytest.raises(BmcError, match=r"run_trial\.feedforward: expected finite.*row 3"):
        plant.run_trial(ref, bad, c)
    with pytest.raises(BmcError, match="trial: expected an integer"):
        plant.run_trial(ref, np.zeros((n, 2)), c, trial=-1)
    with pytest.raises(BmcError, match="reference: expected a Reference"):
        plant.run_trial(ref.q, np.zeros((n, 2)), c)
    with pytest.raises(BmcError, match="controller: expected a HybridController"):
        plant.run_trial(ref, np.zeros((n, 2)), (1.4, 0.4))
    three = HybridController(kv=(1.0, 1.0, 1.0), kp=(9.0, 9.0, 9.0))
    with pytest.raises(BmcError, match=r"controller: expected gains for 2 joints .*got 3"):
        plant.run_trial(ref, np.zeros((n, 2)), three)
    ref3 = Reference(ref.t, np.zeros((n, 3)), np.zeros((n, 3)), ref.dt)
    with pytest.raises(BmcError, match=r"reference: expected 2 joints .*got 3"):
        plant.run_trial(ref3, np.zeros((n, 3)), three)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"stribeck": 1}, "stribeck"),
        ({"static_ratio": 0.9}, "static_ratio"),
        ({"stribeck_velocity": 0.0}, "stribeck_velocity"),
        ({"drift_std": -0.01}, "drift_std"),
        ({"encoder_counts": 2.5}, "encoder_counts"),
        ({"velocity_noise_std": np.nan}, "velocity_noise_std"),
        ({"torque_limit": (60.0, 0.0)}, "torque_limit"),
        ({"torque_limit": None}, "torque_limit"),
        ({"seed": -1}, "seed"),
    ],
)
def test_bad_conditions_raise_naming_the_field(kwargs, field):
    with pytest.raises(BmcError, match=rf"PlantConditions\.{field}:"):
        PlantConditions(**kwargs)


def test_bad_plant_fields_raise():
    with pytest.raises(BmcError, match=r"AnalyticPlant\.substeps"):
        AnalyticPlant(substeps=0)
    with pytest.raises(BmcError, match=r"AnalyticPlant\.arm"):
        AnalyticPlant(arm="PA-10")
    with pytest.raises(BmcError, match=r"AnalyticPlant\.conditions"):
        AnalyticPlant(conditions={"stribeck": True})
