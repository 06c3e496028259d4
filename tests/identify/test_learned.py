"""The learned inverse-dynamics baseline (method GP): it interpolates the data it was fitted to,
does not extrapolate far from it, and refuses malformed data."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.errors import BmcError
from bmc.experiments.demo import condition_plant
from bmc.files.spec import default_spec_path, load_spec
from bmc.identify.learned import LearnedDynamics, fit_learned_dynamics, learned_torque
from bmc.motion.paper import table_ii
from bmc.trial import Reference


@pytest.fixture(scope="module")
def fitted():
    """The GP fitted to the exact (oracle) torques of Table I's four motions on the paper arm."""
    spec = load_spec(default_spec_path())
    plant = condition_plant("paper")
    refs = [spec.reference(m) for m in spec.motions]
    torques = [plant.oracle(ref) for ref in refs]
    return spec, plant, refs, torques, fit_learned_dynamics(refs, torques)


def _relative_error(tau, exact) -> float:
    # RMS over the motion, relative to its peak torque (the ends, where the torque starts and
    # stops in a few ms, are up to 9 % off on the data: the sampled fit sees them once).
    return float(np.sqrt(np.mean((tau - exact) ** 2)) / np.max(np.abs(exact)))


def test_the_gp_interpolates_the_motions_it_was_fitted_to(fitted):
    """Between its 150 training samples (about every 60th), on the same four motions, the GP
    reproduces the exact torque (measured RMS 0.51-0.64 % of peak). The bound 2 % is what a
    feedforward needs to beat PD by an order of magnitude; a fit that failed would be off by its
    whole range."""
    _, _, refs, torques, model = fitted
    assert isinstance(model, LearnedDynamics) and model.n_joints == 2 and model.samples <= 160
    for ref, exact in zip(refs, torques, strict=True):
        assert _relative_error(learned_torque(model, ref), exact) < 0.02


def test_the_gp_does_not_reach_the_targets(fitted):
    """Off the basis motions' states (the Table II targets) the same model is far off: worse
    than on its own data by more than 10x in the worst target (measured RMS 4.3-33 % of peak
    against at most 0.64 %), the gap composition's structure closes."""
    spec, plant, refs, torques, model = fitted
    on_data = max(
        _relative_error(learned_torque(model, r), t) for r, t in zip(refs, torques, strict=True)
    )
    off = [spec.reference(target) for target in table_ii()]
    off_data = max(_relative_error(learned_torque(model, r), plant.oracle(r)) for r in off)
    assert off_data > 10 * on_data


def test_bad_data_is_refused(fitted):
    _, _, refs, torques, model = fitted
    with pytest.raises(BmcError, match="one torque per reference"):
        fit_learned_dynamics(refs, torques[:-1])
    with pytest.raises(BmcError, match=r"torque 1: expected shape \(\d+, 2\)"):
        fit_learned_dynamics(refs[:2], [torques[0], torques[1][:, :1]])
    bare = Reference(t=refs[0].t, q=refs[0].q, qd=refs[0].qd)
    with pytest.raises(BmcError, match=r"reference\.qdd: expected the reference accelerations"):
        learned_torque(model, bare)
    three = Reference(t=refs[0].t, q=np.tile(refs[0].q[:, :1], 3), qd=np.tile(refs[0].qd[:, :1], 3),
                      qdd=np.tile(refs[0].qdd[:, :1], 3))  # fmt: skip
    with pytest.raises(BmcError, match="reference: expected 2 joints, got 3 joints"):
        learned_torque(model, three)
    with pytest.raises(BmcError, match="samples: expected an integer >= 10"):
        fit_learned_dynamics(refs, torques, samples=3)
    with pytest.raises(BmcError, match="references: expected one number of joints, got \\[1, 2\\]"):
        one = Reference(
            t=refs[0].t, q=refs[0].q[:, :1], qd=refs[0].qd[:, :1], qdd=refs[0].qdd[:, :1]
        )
        fit_learned_dynamics([refs[0], one], [torques[0], torques[0][:, :1]])
    with pytest.raises(BmcError, match="scale: expected standard deviations > 0"):
        LearnedDynamics(model.models, model.mean, 0 * model.scale, 10)


def test_every_sample_of_a_short_motion_once(fitted):
    """Asked for more samples than the motions have, the fit takes each sample once."""
    _, _, refs, torques, _ = fitted
    short = [Reference(t=r.t[:6], q=r.q[:6], qd=r.qd[:6], qdd=r.qdd[:6]) for r in refs[:2]]
    model = fit_learned_dynamics(short, [t[:6] for t in torques[:2]], samples=50)
    assert model.samples == 12
