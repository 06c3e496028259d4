"""A learned inverse-dynamics model: the baseline a user might pick instead of composition.

Gaussian-process regression (scikit-learn) maps a joint state ``(q, q̇, q̈)`` to the torque that
the basis motions' learning found for it: the same data BMC composes from (each basis motion's
reference and learned torque), no structure. Each learned torque is held over its control period,
so it is paired with the reference's state at mid-period, where a held torque acts
(:func:`bmc.numerics.interp.mid_period`), and the model is evaluated there on a target, as the
computed-torque method is (:func:`bmc.identify.ctm.ctm_torque`).

One GP per joint, an anisotropic squared-exponential kernel over the standardised inputs plus
white noise, hyperparameters by maximum marginal likelihood. Exact GP regression costs ``O(n³)``
in the number of training samples, so the model is fitted to evenly spaced samples of the basis
motions (:data:`FIT_SAMPLES` in all: about every 60th sample of Table I's four motions);
neighbouring samples 1 ms apart carry almost the same state.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bmc.errors import BmcError
from bmc.numerics.interp import mid_period
from bmc.trial import Reference
from bmc.validation import finite_array, integer, set_fields

__all__ = ["FIT_SAMPLES", "LearnedDynamics", "fit_learned_dynamics", "learned_torque"]

#: Training samples of the GP over all basis motions. On Table I's motions (the ``paper`` and
#: ``stribeck`` conditions, seed 0) 150, 200 and 400 samples track the Table II targets alike
#: (within 0.6-2.1x of each other, no size best in every case), while the fit of the two joints
#: takes 0.5 s at 150 and 1.3 s at 200 (one BLAS thread; ``O(n³)``); samples ~60 ms apart still
#: resolve 1-3 s of motion.
FIT_SAMPLES = 150


@dataclass(frozen=True, eq=False)
class LearnedDynamics:
    """A fitted GP inverse-dynamics model.

    Parameters
    ----------
    models : tuple of sklearn.gaussian_process.GaussianProcessRegressor
        One per joint, fitted on the standardised inputs.
    mean, scale : numpy.ndarray, shape (3 n_joints,)
        The inputs' standardisation ``(x - mean) / scale``: ``x = (q, q̇, q̈)`` in rad, rad/s and
        rad/s².
    samples : int
        Training samples the models were fitted to.
    """

    models: tuple
    mean: np.ndarray
    scale: np.ndarray
    samples: int

    def __post_init__(self) -> None:
        models = tuple(self.models)
        if not models:
            raise BmcError("LearnedDynamics.models: expected one model per joint, got none")
        width = 3 * len(models)
        mean = finite_array("LearnedDynamics.mean", self.mean, (width,))
        scale = finite_array("LearnedDynamics.scale", self.scale, (width,))
        if np.any(scale <= 0):
            raise BmcError("LearnedDynamics.scale: expected standard deviations > 0")
        set_fields(
            self,
            models=models,
            mean=mean,
            scale=scale,
            samples=integer("samples", self.samples, low=1),
        )

    @property
    def n_joints(self) -> int:
        """Joints of the arm."""
        return len(self.models)


def fit_learned_dynamics(
    references: Sequence[Reference],
    torques: Sequence[np.ndarray],
    *,
    samples: int = FIT_SAMPLES,
    seed: int = 0,
) -> LearnedDynamics:
    """Fit the GP model to motions' references and the torques learned for them.

    Parameters
    ----------
    references : sequence of Reference
        Each motion's reference at the control instants (with ``qdd``), shape (N_i, n_joints).
    torques : sequence of numpy.ndarray, shape (N_i, n_joints)
        Each motion's learned torque, held over each control period, N·m.
    samples : int, optional
        Training samples over all motions (evenly spaced in each, in proportion to its length).
    seed : int, optional
        Seed of the optimiser's random state (the fit is otherwise deterministic).

    Returns
    -------
    LearnedDynamics

    Raises
    ------
    BmcError
        If no motion is given, a torque does not match its reference, or a reference lacks
        accelerations.
    """
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    samples = integer("samples", samples, low=10)
    seed = integer("seed", seed, low=0)
    if not references or len(references) != len(torques):
        raise BmcError(
            f"learned dynamics: expected one torque per reference (at least one), got "
            f"{len(references)} references and {len(torques)} torques"
        )
    states = [_state(ref) for ref in references]
    joints = {x.shape[1] // 3 for x in states}
    if len(joints) != 1:
        raise BmcError(
            f"learned dynamics: references: expected one number of joints, got {sorted(joints)}"
        )
    for i, (x, tau) in enumerate(zip(states, torques, strict=True)):
        if np.shape(tau) != (x.shape[0], x.shape[1] // 3):
            raise BmcError(
                f"learned dynamics: torque {i}: expected shape {(x.shape[0], x.shape[1] // 3)}, "
                f"got {np.shape(tau)}"
            )
    total = sum(x.shape[0] for x in states)
    # Rounded first, then made unique: a short motion asked for more samples than it has gives
    # each of its samples once.
    picks = [
        np.unique(
            np.round(np.linspace(0, x.shape[0] - 1, max(2, round(samples * x.shape[0] / total))))
        ).astype(int)
        for x in states
    ]
    x = np.concatenate([s[p] for s, p in zip(states, picks, strict=True)])
    y = np.concatenate([np.asarray(t, float)[p] for t, p in zip(torques, picks, strict=True)])
    mean = x.mean(axis=0)
    # A joint that does not move in any motion has no spread: leave its inputs unscaled.
    spread = x.std(axis=0)
    scale = np.where(spread > 0, spread, 1.0)
    z = (x - mean) / scale
    models = []
    for j in range(y.shape[1]):
        kernel = ConstantKernel(1.0) * RBF(np.ones(z.shape[1]), (1e-2, 1e5)) + WhiteKernel(
            1e-2, (1e-8, 1e1)
        )
        gp = GaussianProcessRegressor(kernel, normalize_y=True, random_state=seed)
        with warnings.catch_warnings():
            # A length scale at its upper bound is an input the torque does not depend on (a
            # joint's angle, for a joint without gravity): the fit is right, not unconverged.
            warnings.simplefilter("ignore", ConvergenceWarning)
            models.append(gp.fit(z, y[:, j]))
    return LearnedDynamics(tuple(models), mean, scale, int(x.shape[0]))


def learned_torque(model: LearnedDynamics, reference: Reference) -> np.ndarray:
    """The model's feedforward for a target: its mean prediction at each period's middle.

    Parameters
    ----------
    model : LearnedDynamics
        The fitted model.
    reference : Reference
        The target's reference at the control instants (with ``qdd``).

    Returns
    -------
    numpy.ndarray, shape (N, n_joints)
        Torque to hold over each control period, N·m.

    Raises
    ------
    BmcError
        If the reference's joints are not the model's, or it lacks accelerations.
    """
    if not isinstance(model, LearnedDynamics):
        raise BmcError(f"model: expected a LearnedDynamics, got {type(model).__name__}")
    x = _state(reference)
    if x.shape[1] != 3 * model.n_joints:
        raise BmcError(
            f"reference: expected {model.n_joints} joints, got {reference.q.shape[1]} joints"
        )
    z = (x - model.mean) / model.scale
    return np.column_stack([gp.predict(z) for gp in model.models])


def _state(reference: Reference) -> np.ndarray:
    """``(q, q̇, q̈)`` at mid-period, shape (N, 3 n_joints)."""
    if not isinstance(reference, Reference):
        raise BmcError(f"reference: expected a Reference, got {type(reference).__name__}")
    if reference.qdd is None:
        raise BmcError("reference.qdd: expected the reference accelerations, got None")
    return np.hstack(mid_period(reference.q, reference.qd, reference.qdd, reference.dt))
