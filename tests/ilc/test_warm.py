"""Warm starts (issue 14, part 1): learning's first feedforward from a basis set or a guess."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bmc.errors import BmcError
from bmc.experiments.demo import learn_basis
from bmc.files.spec import default_spec_path, load_spec
from bmc.ilc.laws import ArimotoLaw, InertiaGuess, InverseModelLaw, ModelInertiaGuess
from bmc.ilc.learner import Learner, LearnerSettings, LearnerStatus
from bmc.ilc.loop import learn
from bmc.ilc.warm import composed_feedforward, guess_feedforward, warm_learner
from bmc.motion.paper import table_ii
from bmc.plants.analytic import AnalyticPlant, PlantConditions, demo_plant
from bmc.plants.two_link import TwoLinkArm
from bmc.robust import robust_p_table
from helpers import PACKAGE_DATA


@pytest.fixture(scope="module")
def spec():
    return load_spec(default_spec_path())


def test_guess_of_the_true_constants_is_the_frictionless_arms_oracle(spec):
    arm = TwoLinkArm(viscous=(0.0, 0.0), coulomb=(0.0, 0.0))
    p = arm.paper_parameters
    law = InverseModelLaw(InertiaGuess(p.a11, p.a22, p.a), controller=spec.controller)
    ref = spec.reference(table_ii()[0])
    # The guess start is the law's constants as given: guess_scale is the law's step size.
    for scale in (1.0, 0.5):
        tau = guess_feedforward(replace(law, guess_scale=scale), ref)
        np.testing.assert_allclose(tau, AnalyticPlant(arm).oracle(ref), rtol=0, atol=1e-9)


def test_model_guess_inverse_dynamics_is_its_mass_matrix_and_bias():
    guess = ModelInertiaGuess(PACKAGE_DATA / "planar3.xml")
    rng = np.random.default_rng(1)
    q, qdd = rng.uniform(-1, 1, (4, 3)), rng.uniform(-2, 2, (4, 3))
    zero = np.zeros_like(q)
    inertial = guess.inverse_dynamics(q, zero, qdd) - guess.inverse_dynamics(q, zero, zero)
    expected = np.einsum("nij,nj->ni", guess.mass_matrix(q), qdd)
    np.testing.assert_allclose(inertial, expected, rtol=0, atol=1e-10)
    np.testing.assert_allclose(guess.mass_product(q, qdd), inertial, rtol=0, atol=1e-10)


def test_two_link_guess_product_is_its_mass_matrix_to_the_bit():
    guess = InertiaGuess(4.0, 0.8, 0.9)
    rng = np.random.default_rng(2)
    q, x = rng.uniform(-3, 3, (500, 2)), rng.uniform(-2, 2, (500, 2))
    # The same products summed in the same order: one ulp at most (the demo's metrics.json was
    # the same to the bit with it; einsum's own inner loop may contract differently elsewhere).
    expected = np.einsum("nij,nj->ni", guess.mass_matrix(q), x)
    np.testing.assert_array_max_ulp(guess.mass_product(q, x), expected, maxulp=1)


def test_guess_start_needs_the_inverse_model_law(spec):
    ref = spec.reference(spec.motions[0])
    with pytest.raises(BmcError, match=r'^law\.kind: .*kind = "arimoto"') as info:
        guess_feedforward(ArimotoLaw(), ref)
    assert "\n" not in str(info.value)


def test_composition_of_an_exact_basis_is_near_the_oracle(spec, paper_table, arm):
    target = table_ii()[1]
    ref = spec.reference(target)
    tau = composed_feedforward(paper_table, target, ref)
    assert tau.shape == ref.q.shape
    exact = AnalyticPlant(arm).oracle_at_instants(ref)  # the table's records are not held
    # Away from rest, where eq. (5)'s sgn and the plant's tanh agree.
    moving = np.all(np.abs(ref.qd) > 0.05, axis=1)
    assert np.max(np.abs(tau - exact)[moving]) < 1e-6 * np.max(np.abs(exact))


def test_warm_learner_keeps_a_start_at_the_floor_as_converged(spec):
    plant = demo_plant("paper")
    ref = spec.reference(table_ii()[0])
    learner = Learner(spec.learner.law, replace(spec.learner.settings, max_trials=12))
    assert warm_learner(learner).settings.min_fold == 1.0
    # From the plant's own inverse dynamics no trial is better than the first: the spec's
    # learner calls that diverged; a warm start's keeps the start as its best.
    cold = learn(plant, ref, learner, spec.controller, tau0=plant.oracle(ref))
    warm = learn(plant, ref, warm_learner(learner), spec.controller, tau0=plant.oracle(ref))
    assert cold.status is LearnerStatus.DIVERGED
    assert warm.status is LearnerStatus.CONVERGED and warm.best_trial == 0
    np.testing.assert_array_equal(warm.tau, plant.oracle(ref))


def _arm_pm20(seed: int = 20) -> TwoLinkArm:
    """An arm whose every constant is the default's times a seeded draw in [0.8, 1.2]."""
    rng = np.random.default_rng(seed)
    base = TwoLinkArm()
    names = ("link_length", "mass", "com", "inertia", "rotor_inertia", "viscous", "coulomb")
    return TwoLinkArm(**{n: np.asarray(getattr(base, n)) * rng.uniform(0.8, 1.2, 2) for n in names})


def test_composed_start_on_an_arm_off_by_20_percent(spec):
    """Issue 14's must-show on one case: Table II target 1 on an arm with ±20 % parameters, from
    the basis learned on that arm: the composed start's first trial has at most 1/20 of the zero
    start's RMS velocity error, and ILC from it reaches the zero start's 40-trial error within 5
    trials."""
    plant = AnalyticPlant(_arm_pm20(), PlantConditions.paper(0))
    learner = Learner(spec.learner.law, replace(spec.learner.settings, max_trials=40))
    basis, _, _ = learn_basis("arm ±20 %", spec.motions, plant, spec, learner, lambda _: None)
    target = table_ii()[0]
    ref = spec.reference(target)
    zero = learn(plant, ref, learner, spec.controller)
    tau0 = composed_feedforward(robust_p_table(basis).table, target, ref)
    five = Learner(learner.law, replace(learner.settings, max_trials=5))
    warm = learn(plant, ref, warm_learner(five), spec.controller, tau0=tau0)
    assert warm.record[0].score <= zero.record[0].score / 20
    assert min(r.score for r in warm.record) <= zero.record[zero.best_trial].score


def test_learner_start_refuses_a_first_feedforward_of_another_shape(spec):
    learner = Learner(spec.learner.law, LearnerSettings())
    with pytest.raises(BmcError, match=r"tau0: expected shape \(10, 2\)"):
        learner.start(10, np.zeros((9, 2)))
