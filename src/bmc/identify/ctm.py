"""The computed-torque method's feedforward: eq. (5) with identified constants, for a target."""

from __future__ import annotations

import numpy as np

from bmc.errors import BmcError
from bmc.identify.model import ModelIdentification
from bmc.identify.paper import Identification, _regressor, _state, to_theta
from bmc.identify.recursive import RecursiveIdentification
from bmc.motion.motion import Motion, Trajectory, real_time_grid
from bmc.trial import Reference
from bmc.validation import number

__all__ = ["ctm_torque"]


def ctm_torque(parameters, target, rate_hz: float = 1000.0) -> np.ndarray:
    """The computed-torque feedforward of a target: eq. (5), or a model, with estimated constants.

    Parameters
    ----------
    parameters : PaperParameters, Identification, RecursiveIdentification or ModelIdentification
        The constants of eq. (5) (an estimation result's ``parameters``), or the parameters of
        a kinematic model (:func:`estimate_model`), for any arm.
    target : Motion or Trajectory or Reference
        The target. A :class:`~bmc.motion.Motion` is sampled on its real-time control grid
        ``k / rate_hz``; a :class:`~bmc.motion.Trajectory` or :class:`~bmc.trial.Reference`
        (with ``qdd``) must already lie on that grid.
    rate_hz : float
        Control rate, Hz, > 0.

    Returns
    -------
    numpy.ndarray, shape (N, n_joints)
        Feedforward torque at the control instants, N·m (Coulomb friction ``rho sgn(q̇_r)``,
        zero at rest).

    Raises
    ------
    BmcError
        If an argument has the wrong type, the target's joints are not the parameters' (two for
        eq. 5), or its samples are not on the grid ``k / rate_hz``.
    """
    model = isinstance(parameters, ModelIdentification)
    if isinstance(parameters, Identification | RecursiveIdentification):
        parameters = parameters.parameters
    theta = parameters.theta if model else to_theta(parameters)
    nj = parameters.structure.n_joints if model else 2
    rate_hz = number("rate_hz", rate_hz, low=0.0, low_open=True, unit="Hz")
    if isinstance(target, Motion):
        if target.n_joints != nj:
            raise BmcError(f"target: expected a {nj}-joint motion, got {target.n_joints} joints")
        traj = target.sample(float(rate_hz))
        t, q, qd, qdd = traj.t, traj.q, traj.qd, traj.qdd
    elif isinstance(target, Trajectory | Reference):
        qdd = target.qdd
        if qdd is None:
            raise BmcError("target.qdd: expected the reference accelerations, got None")
        t, q, qd = target.t, target.q, target.qd
        grid = real_time_grid(float(t[-1]), float(rate_hz))
        if grid.shape != t.shape or np.max(np.abs(grid - t)) > 1e-6 / rate_hz:
            raise BmcError(
                f"target.t: expected the control grid k / rate at rate = {rate_hz:g} Hz "
                f"from 0 to {float(t[-1]):.6g} s"
            )
    else:
        raise BmcError(
            f"target: expected a Motion, Trajectory or Reference, got {type(target).__name__}"
        )
    q = _state("target.q", q, None, nj)
    qd = _state("target.qd", qd, q.shape[0], nj)
    qdd = _state("target.qdd", qdd, q.shape[0], nj)
    regress = parameters.structure.torque_regressor if model else _regressor
    return regress(q, qd, qdd) @ theta
