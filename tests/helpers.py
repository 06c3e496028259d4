"""Helpers several test modules share: error measures, noisy basis sets, edited copies of the
shipped spec and envelopes, and the paths of the test and package data."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np

import bmc
from bmc.basis import BasisMotion, BasisSet
from bmc.files.spec import default_spec_path
from bmc.motion.motion import Motion
from bmc.motion.paper import PRIMITIVE
from bmc.motion.time_scale import Linear
from bmc.numerics.filtering import zero_phase_lowpass

__all__ = [
    "EXTRA_MOTIONS",
    "PACKAGE_DATA",
    "PICK3",
    "SHIPPED_ENVELOPE",
    "SRC",
    "TEST_DATA",
    "assert_log_layout",
    "assert_one_line_refusal",
    "edited_envelope",
    "noisy_basis",
    "one_motion_spec",
    "pinocchio_two_link",
    "reduced_spec",
    "relative_error",
]

#: The folder of the imported bmc's sources (what a subprocess must import too).
SRC = Path(bmc.__file__).resolve().parents[1]
#: The files bmc ships (``src/bmc/data``).
PACKAGE_DATA = Path(bmc.__file__).resolve().parent / "data"
#: The models only the tests use.
TEST_DATA = Path(__file__).resolve().parent / "data"
#: The shipped design envelope of the paper's structure.
SHIPPED_ENVELOPE = PACKAGE_DATA / "design_envelope.toml"

#: The retime page's worked example: three moves on the default arm, two dwells.
PICK3 = """name = "pick3"
start_deg = [-40.0, 10.0]

[[segment]]
to_deg = [20.0, 45.0]
duration_s = 1.6
dwell_s = 0.3

[[segment]]
to_deg = [-10.0, -20.0]
duration_s = 2.0
dwell_s = 0.2

[[segment]]
to_deg = [-40.0, 10.0]
duration_s = 2.2
"""

#: Two basis motions beyond Table I: friction columns need equations beyond p(t)'s unknowns.
EXTRA_MOTIONS = (
    Motion.from_degrees(PRIMITIVE, (0.6, 1.3), (-50.0, 5.0), Linear(1.3), name="e"),
    Motion.from_degrees(PRIMITIVE, (1.3, 0.6), (-50.0, 5.0), Linear(0.8), name="f"),
)


def skip_without_robots() -> None:
    """Skip the calling test module where the robots extra (example-robot-data) is missing."""
    import pytest

    try:
        importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip(
            "example-robot-data (the robots extra) is not installed", allow_module_level=True
        )


def relative_error(composed: np.ndarray, exact: np.ndarray, trim: int = 1) -> float:
    """Largest error relative to the exact torque's peak, away from the first and last samples.

    The end samples are the torque at rest, where Coulomb friction steps (sgn 0 = 0).
    """
    err = np.abs(composed - exact)[trim : len(exact) - trim]
    return float(err.max() / np.abs(exact).max())


def noisy_basis(basis, sigma, seed, smooth_hz=None, known=True):
    """The basis with Gaussian torque noise of std ``sigma`` N·m (optionally low-passed), and
    ``tau_error = sigma`` when ``known``: noise of known size."""
    rng = np.random.default_rng(seed)
    out = []
    for b in basis.motions:
        noise = rng.normal(scale=sigma, size=b.tau.shape)
        if smooth_hz is not None:
            noise = zero_phase_lowpass(noise, 1e-3, smooth_hz)
            noise *= sigma / noise.std(axis=0)
        out.append(BasisMotion(b.motion, b.t, b.tau + noise, b.q, (sigma,) * 2 if known else None))
    return BasisSet(tuple(out))


def reduced_spec(path: Path, motions=("a", "b"), max_trials=40) -> Path:
    """The shipped spec with fewer motions and another budget."""
    text = default_spec_path().read_text()
    head, *blocks = text.split("[[motion]]")
    keep = [b for b in blocks if any(f'name = "{m}"' in b for m in motions)]
    head = head.replace("max_trials = 40", f"max_trials = {max_trials}")
    path.write_text(head + "".join("[[motion]]" + b for b in keep))
    return path


def one_motion_spec(path: Path) -> Path:
    """The shipped spec with motion a only."""
    head, *blocks = default_spec_path().read_text().split("[[motion]]")
    path.write_text(head + "[[motion]]" + next(b for b in blocks if 'name = "a"' in b))
    return path


def edited_envelope(tmp_path, old, new, source=SHIPPED_ENVELOPE):
    """A copy of an envelope in ``tmp_path`` with one edit (``old`` must be in it)."""
    text = Path(source).read_text()
    assert old in text
    path = tmp_path / "env.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def assert_one_line_refusal(info, field: str, path) -> None:
    """A refused file's error (``pytest.raises``'s ``info``): one line naming the field and the
    file."""
    message = str(info.value)
    assert "\n" not in message and field in message
    assert str(path) in message


def assert_log_layout(plant, log, reference, feedforward, trial: int) -> None:
    """A trial log as the plant protocol lays it out: the reference's grid and initial state,
    the feedforward given, (N, 2) signals, and torque = feedforward + feedback."""
    from bmc.trial import Plant

    assert isinstance(plant, Plant)
    assert log.trial == trial
    np.testing.assert_array_equal(log.t, reference.t)
    np.testing.assert_array_equal(log.q_true[0], reference.q[0])
    np.testing.assert_array_equal(log.qd_true[0], reference.qd[0])
    np.testing.assert_array_equal(log.feedforward, feedforward)
    for name in ("q", "qd", "q_true", "qd_true", "torque", "feedforward", "feedback"):
        assert getattr(log, name).shape == (reference.n_samples, 2), name
    np.testing.assert_allclose(log.torque, log.feedforward + log.feedback, rtol=0, atol=1e-12)


def pinocchio_two_link(arm, *, gravity: bool = False):
    """The two-link arm as a Pinocchio model: two revolute-z joints in a horizontal plane, joint 2
    at ``l1`` along link 1's x axis, reflected rotor inertias as armature.

    With ``gravity`` Pinocchio's default gravity (along -z) is kept: it has no effect on joints
    that turn about z, but a structure read from the model sees it.
    """
    import pinocchio as pin

    model = pin.Model()
    if not gravity:
        model.gravity = pin.Motion.Zero()
    parent, placement = 0, pin.SE3.Identity()
    for j in range(2):
        joint = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{j + 1}")
        # Only the z inertia enters a planar motion about parallel z axes; x, y are set equal.
        inertia = pin.Inertia(
            float(arm.mass[j]), np.array([arm.com[j], 0.0, 0.0]), float(arm.inertia[j]) * np.eye(3)
        )
        model.appendBodyToJoint(joint, inertia, pin.SE3.Identity())
        parent = joint
        placement = pin.SE3(np.eye(3), np.array([arm.link_length[0], 0.0, 0.0]))
    rotor2 = arm.rotor_inertia[1] if arm.joint2_rotor else 0.0
    model.armature = np.array([arm.rotor_inertia[0], rotor2])
    return model
