"""Warm starts: learning's first feedforward from what is already known, not zero.

A zero first feedforward leaves the whole torque to the feedback of eq. (2): with the paper's low
gains its first trial lags the reference by about a radian, the most dangerous trial on a real
robot. Two better starts need no trial at all:

- the composition of the motion from a basis set learned before (eq. 27; any motion of the
  class, not only a basis motion), :func:`composed_feedforward`;
- eq. (5) with the learning law's rough constants, :func:`guess_feedforward`.

Both are torques held over each control period, evaluated where they act (half a period on), as
the learned torques they start. A warm start is already near the floor learning can reach, so it
cannot be expected to improve ``min_fold``-fold on its first trial: :func:`warm_learner` sets
``min_fold`` to 1 (learning that cannot improve on a warm start keeps it as its best, and stops as
converged, not diverged).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from bmc.compose import PTable, compose
from bmc.errors import BmcError
from bmc.ilc.laws import InverseModelLaw, LearningLaw
from bmc.ilc.learner import Learner
from bmc.motion.motion import Motion
from bmc.numerics.interp import mid_period
from bmc.trial import Reference

__all__ = ["composed_feedforward", "guess_feedforward", "warm_learner"]


def guess_feedforward(law: LearningLaw, reference: Reference) -> np.ndarray:
    """The first feedforward of eq. (5) with the learning law's rough constants.

    For the inverse-model law, the guess's inverse dynamics as given: eq. (5) with the constants
    ``(a11, a22, a)`` of an :class:`InertiaGuess` and no friction (the guess has none); the model
    file's rigid-body inverse dynamics (inertia, Coriolis, gravity) for a
    :class:`ModelInertiaGuess`. ``guess_scale`` is not applied: it is the law's step size on the
    corrections (an over-estimated inertia makes the iteration diverge), not a belief about the
    arm; a feedforward from a guess within a factor two of the truth is nearer the arm's torque
    than zero. On the default arm (Table II targets, ``paper`` and ``stribeck``) the first trial's
    RMS velocity error was 0.36–0.50 of the zero start's with the full guess, 0.69–0.78 with
    half of it. Each sample is the torque held over ``[t_k, t_k + dt)``, evaluated at mid-period.

    Parameters
    ----------
    law : InverseModelLaw
        The learning law; the Arimoto and naive laws have no constants of the arm.
    reference : Reference
        The reference, with its accelerations ``qdd``.

    Returns
    -------
    numpy.ndarray, shape (N, n_joints)
        N·m.

    Raises
    ------
    BmcError
        If the law is not the inverse-model law, or the reference has no accelerations.
    """
    if not isinstance(law, InverseModelLaw):
        raise BmcError(
            f'law.kind: a guess start needs the law\'s rough constants, kind = "inverse_model" '
            f'with a guess; got kind = "{law.kind}", which has none (start from a basis set)'
        )
    if reference.qdd is None:
        raise BmcError("reference.qdd: expected the reference accelerations, got None")
    q, qd, qdd = mid_period(reference.q, reference.qd, reference.qdd, reference.dt)
    return law.guess.inverse_dynamics(q, qd, qdd)


def composed_feedforward(table: PTable, motion: Motion, reference: Reference) -> np.ndarray:
    """The first feedforward composed from a basis set's p-table (eq. 27) at the reference's rate.

    Parameters
    ----------
    table : PTable
        The basis set's table (:func:`bmc.robust.robust_p_table` or :func:`bmc.compose.p_table`).
    motion : Motion
        The motion learned, of the table's class.
    reference : Reference
        Its reference at the control rate (``IlcSpec.reference``).

    Returns
    -------
    numpy.ndarray, shape (N, n_joints)
        N·m, one torque per control period of the reference.

    Raises
    ------
    OutsideClassError
        If the motion is not composable from the table.
    BmcError
        If the composition's grid is not the reference's.
    """
    comp = compose(table, motion, 1.0 / reference.dt)
    if comp.t.shape != reference.t.shape or np.max(np.abs(comp.t - reference.t)) > 1e-9:
        raise BmcError(
            f"motion {motion.name!r}: its composition has {comp.t.size} samples, the reference "
            f"{reference.t.size}; expected the reference's control instants"
        )
    return comp.tau


def warm_learner(learner: Learner) -> Learner:
    """The learner of a warm start: ``min_fold`` 1, the rest unchanged.

    A warm start may already sit near the noise floor: learning that cannot make it
    ``min_fold`` times better has not diverged; its best trial (the start itself at worst) stands.

    Parameters
    ----------
    learner : Learner
        The spec's learner.

    Returns
    -------
    Learner
    """
    return Learner(learner.law, replace(learner.settings, min_fold=1.0))
