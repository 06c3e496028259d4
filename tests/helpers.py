"""Helpers several test modules share: error measures, noisy basis sets, edited copies of the
shipped spec and envelopes, and the paths of the test and package data."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import bmc
from bmc.basis import BasisMotion, BasisSet
from bmc.files.spec import default_spec_path
from bmc.numerics.filtering import zero_phase_lowpass

__all__ = [
    "PACKAGE_DATA",
    "SHIPPED_ENVELOPE",
    "SRC",
    "TEST_DATA",
    "edited_envelope",
    "noisy_basis",
    "one_motion_spec",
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
