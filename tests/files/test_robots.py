"""Finding real arms' URDFs in example-robot-data (bmc.files.robots): the package's own files,
the arm-only copy (fingers fixed, no geometry), and one-line refusals naming the extra."""

from __future__ import annotations

import importlib.metadata

import numpy as np
import pytest

from bmc.errors import BmcError
from bmc.files import robots
from bmc.files.robots import ROBOTS, robot_urdf, write_arm_urdf
from helpers import skip_without_robots


def test_missing_extra_names_it(monkeypatch):
    def absent(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(robots.importlib.metadata, "distribution", absent)
    with pytest.raises(BmcError, match=r"pip install \.\[robots\]") as info:
        robot_urdf("ur5")
    assert "\n" not in str(info.value)


def test_unknown_robot():
    with pytest.raises(BmcError, match="expected one of ur5, panda, got 'kuka'"):
        robot_urdf("kuka")


# The rest needs the extra installed.
pin = pytest.importorskip("pinocchio")
skip_without_robots()


@pytest.mark.parametrize(("name", "joints", "arm_joints"), [("ur5", 6, 6), ("panda", 9, 7)])
def test_urdfs_found_and_reduced(name, joints, arm_joints, tmp_path):
    source = robot_urdf(name)
    assert source.is_file() and "site-packages" in source.parts
    full = pin.buildModelFromUrdf(str(source))
    assert full.nv == joints
    arm = write_arm_urdf(name, tmp_path / f"{name}.urdf")
    text = arm.read_text()
    assert "<visual" not in text and "<collision" not in text and "mesh" not in text
    model = pin.buildModelFromUrdf(str(arm))
    assert model.nv == arm_joints
    assert not any(j in model.names for j in ROBOTS[name].locked)
    # The fingers ride on the hand: the arm's total mass is the package model's.
    mass = sum(model.inertias[k].mass for k in range(1, model.njoints))
    full_mass = sum(full.inertias[k].mass for k in range(1, full.njoints))
    assert mass == pytest.approx(full_mass, rel=1e-12)


def test_cad_guess_scales_masses_and_inertias(tmp_path):
    """A guess of the arm: masses x1.2 and inertias about the centres of mass x0.8, centres kept."""
    exact = pin.buildModelFromUrdf(str(write_arm_urdf("panda", tmp_path / "panda.urdf")))
    guess = pin.buildModelFromUrdf(
        str(write_arm_urdf("panda", tmp_path / "g.urdf", mass_scale=1.2, inertia_scale=0.8))
    )
    # The last body is the hand with the fixed fingers merged in: its inertia about the merged
    # centre of mass holds parallel-axis terms, which scale with the masses, not the inertias.
    for a, b in zip(exact.inertias[1:-1], guess.inertias[1:-1], strict=True):
        # One rounding of each product, then Pinocchio's frame changes (~1e-16 relative).
        assert b.mass == pytest.approx(1.2 * a.mass, rel=1e-12)
        np.testing.assert_allclose(b.lever, a.lever, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(b.inertia, 0.8 * a.inertia, rtol=1e-9, atol=1e-15)
    with pytest.raises(BmcError, match=r"write_arm_urdf\.mass_scale"):
        write_arm_urdf("ur5", tmp_path / "x.urdf", mass_scale=0.0)
