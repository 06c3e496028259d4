"""What the plants share: an oracle from inverse dynamics and the checks of a trial's arguments."""

from __future__ import annotations

import numpy as np

from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.numerics.interp import mid_period
from bmc.trial import (
    Reference,
    check_trial,
)
from bmc.validation import time_series

__all__ = ["OracleFromInverseDynamics", "trial_arguments"]


class OracleFromInverseDynamics:
    """The ``oracle`` of a simulated plant that has an ``inverse_dynamics(q, qd, qdd)`` method."""

    def oracle(self, reference: Reference) -> np.ndarray:
        """The ``oracle`` feedforward: the plant's own nominal inverse dynamics where it acts.

        The controller holds each torque over its control period ``[t_k, t_k + dt)`` (zero-order
        hold), and a held torque acts, to second order in ``dt``, as the continuous torque at
        mid-period: sample ``k`` is the inverse dynamics at ``t_k + dt/2``, the reference's state
        there interpolated from its samples (:func:`bmc.numerics.interp.mid_period`, a quintic
        Hermite per period); the last sample, held after the reference ends, is the inverse
        dynamics at the last sample's state (at rest, for a motion that ends at rest). Without
        drift (no feedforward can know it, eq. 1). On the ``paper`` plant it tracks Table II to
        about 2e-6 rad/s, against about 2e-3 rad/s for :meth:`oracle_at_instants`.

        Parameters
        ----------
        reference : Reference
            The reference; its ``qdd`` is used when given, otherwise ``q̈_r`` is the second-order
            finite difference of ``q̇_r`` (error of order ``dt² d³q̇_r/dt³``).

        Returns
        -------
        numpy.ndarray, shape (N, n_joints)
            Feedforward torque to hold over each control period, N·m.
        """
        q, qd, qdd = _reference_state(reference, "oracle")
        return self.inverse_dynamics(*mid_period(q, qd, qdd, reference.dt))

    def oracle_at_instants(self, reference: Reference) -> np.ndarray:
        """The plant's own nominal inverse dynamics at the control instants ``t_k``.

        The torque a continuous-time controller would need; held over each period it lags the
        torque that acts by ``dt/2`` (a tracking error first order in ``dt``). The demo keeps it
        as ``oracle_instants`` for comparison with :meth:`oracle`.

        Parameters
        ----------
        reference : Reference
            The reference; ``qdd`` as for :meth:`oracle`.

        Returns
        -------
        numpy.ndarray, shape (N, n_joints)
            Feedforward torque at the control instants, N·m.
        """
        return self.inverse_dynamics(*_reference_state(reference, "oracle_at_instants"))


def _reference_state(reference, owner: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A reference's angles, velocities and accelerations at its samples (``qdd`` by finite
    differences of ``qd`` when the reference has none)."""
    if not isinstance(reference, Reference):
        raise BmcError(f"{owner}: expected a Reference, got {type(reference).__name__}")
    qdd = reference.qdd
    if qdd is None:
        qdd = np.gradient(reference.qd, reference.dt, axis=0, edge_order=2)
    return reference.q, reference.qd, qdd


def trial_arguments(
    reference, feedforward, controller, trial, n_joints: int
) -> tuple[np.ndarray, int]:
    """Check the arguments of :meth:`Plant.run_trial`; the feedforward as an array and the trial.

    Parameters
    ----------
    reference : Reference
        The reference.
    feedforward : array_like, shape (N, n_joints)
        Feedforward torque at the control instants, N·m.
    controller : HybridController
        The controller of eq. (2).
    trial : int
        Trial index, >= 0.
    n_joints : int
        The plant's number of joints: the reference and the controller must have as many.

    Returns
    -------
    feedforward : numpy.ndarray, shape (N, n_joints)
        C-contiguous.
    trial : int
    """
    if not isinstance(reference, Reference):
        raise BmcError(
            f"run_trial: reference: expected a Reference, got {type(reference).__name__}"
        )
    if not isinstance(controller, HybridController):
        raise BmcError(
            f"run_trial: controller: expected a HybridController, got {type(controller).__name__}"
        )
    if reference.n_joints != n_joints:
        raise BmcError(
            f"run_trial: reference: expected {n_joints} joints (the plant's), "
            f"got {reference.n_joints}"
        )
    if controller.n_joints != n_joints:
        raise BmcError(
            f"run_trial: controller: expected gains for {n_joints} joints (the plant's), "
            f"got {controller.n_joints}"
        )
    trial = check_trial(trial)
    ff = time_series("run_trial", "feedforward", feedforward, reference.n_samples, n_joints)
    return np.ascontiguousarray(ff), trial
