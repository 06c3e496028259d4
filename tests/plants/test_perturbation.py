"""Plant perturbations: validated, applied to the arm's constants, the identity exact, and drawn
within their ranges from a seeded generator."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.errors import BmcError
from bmc.experiments.demo import condition_plant
from bmc.plants.perturbation import Perturbation, PerturbationRanges
from bmc.plants.two_link import TwoLinkArm


def test_apply_scales_the_constants():
    arm = TwoLinkArm()
    p = Perturbation(mass=(1.1, 0.9), inertia=(0.8, 1.2), friction=(1.05, 0.95), rotor=True)
    new = p.apply(arm)
    np.testing.assert_array_equal(new.mass, arm.mass * [1.1, 0.9])
    np.testing.assert_array_equal(new.inertia, arm.inertia * [0.8, 1.2])
    np.testing.assert_array_equal(new.viscous, arm.viscous * [1.05, 0.95])
    np.testing.assert_array_equal(new.coulomb, arm.coulomb * [1.05, 0.95])
    np.testing.assert_array_equal(new.rotor_inertia, arm.rotor_inertia)
    np.testing.assert_array_equal(new.link_length, arm.link_length)
    assert new.joint2_rotor and not Perturbation(rotor=False).apply(new).joint2_rotor
    assert Perturbation().apply(new).joint2_rotor  # None keeps the condition's rotor


def test_the_identity_is_exact():
    assert Perturbation().is_identity and not Perturbation(rotor=False).is_identity
    plain = condition_plant("realistic", 3)
    same = condition_plant("realistic", 3, perturbation=Perturbation())
    perturbed = Perturbation().apply(plain.arm)
    for name in ("mass", "inertia", "viscous", "coulomb", "rotor_inertia"):
        np.testing.assert_array_equal(getattr(same.arm, name), getattr(plain.arm, name))
        np.testing.assert_array_equal(getattr(perturbed, name), getattr(plain.arm, name))
    assert perturbed.joint2_rotor and same.conditions.seed == 3


def test_a_perturbed_plant_keeps_its_condition():
    p = Perturbation(mass=(1.2, 1.2))
    plant = condition_plant("stribeck", 2, perturbation=p)
    assert plant.conditions.stribeck and plant.conditions.seed == 2
    np.testing.assert_array_equal(plant.arm.mass, TwoLinkArm().mass * 1.2)
    with pytest.raises(BmcError, match="demo perturbation: expected none for the 'mujoco'"):
        condition_plant("mujoco", perturbation=p)
    with pytest.raises(BmcError, match="expected a Perturbation"):
        condition_plant("paper", perturbation={"mass": 1.2})


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: Perturbation(mass=(1.0, 0.0)), "Perturbation.mass"),
        (lambda: Perturbation(inertia=(1.0, np.nan)), "Perturbation.inertia"),
        (lambda: Perturbation(friction=(1.0, 1.0, 1.0)), "Perturbation.friction"),
        (lambda: Perturbation(rotor=1), "Perturbation.rotor"),
        (lambda: PerturbationRanges(mass=0.95), "PerturbationRanges.mass"),
        (lambda: PerturbationRanges(friction=-0.1), "PerturbationRanges.friction"),
        (lambda: PerturbationRanges(rotor="yes"), "PerturbationRanges.rotor"),
        (lambda: Perturbation.from_dict({"mass": [1.0, 1.0]}), "Perturbation: expected the keys"),
    ],
)
def test_bad_values_are_refused(make, field):
    with pytest.raises(BmcError, match=field):
        make()


def test_draws_lie_in_their_ranges_and_round_trip():
    ranges = PerturbationRanges(mass=0.1, inertia=0.2, friction=0.3, rotor="either")
    rng = np.random.default_rng(0)
    draws = [ranges.draw(rng) for _ in range(200)]
    for name, half in (("mass", 0.1), ("inertia", 0.2), ("friction", 0.3)):
        values = np.array([getattr(p, name) for p in draws])
        assert np.all(np.abs(values - 1.0) <= half) and np.ptp(values) > 1.5 * half
    assert 60 < sum(p.rotor for p in draws) < 140
    assert all(Perturbation.from_dict(p.as_dict()) == p for p in draws)
    assert ranges.draw(np.random.default_rng(5)) == ranges.draw(np.random.default_rng(5))
