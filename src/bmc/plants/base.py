"""What the plants share: an oracle from inverse dynamics and the checks of a trial's arguments."""

from __future__ import annotations

import numpy as np

from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.trial import (
    Reference,
    check_trial,
)
from bmc.validation import time_series

__all__ = ["OracleFromInverseDynamics", "trial_arguments"]


class OracleFromInverseDynamics:
    """The ``oracle`` of a simulated plant that has an ``inverse_dynamics(q, qd, qdd)`` method."""

    def oracle(self, reference: Reference) -> np.ndarray:
        """The ``oracle`` feedforward: the plant's own nominal inverse dynamics along the reference.

        Sampled at the control instants, without drift (no feedforward can know it, eq. 1) and
        without regard to the torque being held over each period.

        Parameters
        ----------
        reference : Reference
            The reference; its ``qdd`` is used when given, otherwise ``q̈_r`` is the second-order
            finite difference of ``q̇_r`` (error of order ``dt² d³q̇_r/dt³``).

        Returns
        -------
        numpy.ndarray, shape (N, n_joints)
            Feedforward torque, N·m.
        """
        if not isinstance(reference, Reference):
            raise BmcError(f"oracle: expected a Reference, got {type(reference).__name__}")
        qdd = reference.qdd
        if qdd is None:
            qdd = np.gradient(reference.qd, reference.dt, axis=0, edge_order=2)
        return self.inverse_dynamics(reference.q, reference.qd, qdd)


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
