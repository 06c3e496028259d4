"""The computed-torque method's feedforward: eq. (5) with identified constants, for a target."""

from __future__ import annotations

import numpy as np

from bmc.errors import BmcError
from bmc.identify.model import ModelIdentification
from bmc.identify.paper import Identification, _regressor, _state, to_theta
from bmc.identify.recursive import RecursiveIdentification
from bmc.motion.motion import Motion, Trajectory, real_time_grid
from bmc.numerics.interp import mid_period
from bmc.trial import Reference
from bmc.validation import number

__all__ = ["ctm_torque"]


def ctm_torque(
    parameters, target, rate_hz: float = 1000.0, *, at_instants: bool = False
) -> np.ndarray:
    """The computed-torque feedforward of a target: eq. (5), or a model, with estimated constants.

    Each sample is the torque to hold over its control period ``[t_k, t_k + dt)``: the model at
    mid-period ``t_k + dt/2``, where a held torque acts (:func:`bmc.numerics.interp.mid_period`,
    as the plants' ``oracle``); the last sample, held after the motion, is the model at the last
    sample's state (at rest). ``at_instants`` gives the model at the control instants instead.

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
    at_instants : bool, optional
        Evaluate the model at the control instants ``t_k`` (the torque a continuous-time
        controller would need), not at mid-period.

    Returns
    -------
    numpy.ndarray, shape (N, n_joints)
        Feedforward torque for each control period, N·m (Coulomb friction ``rho sgn(q̇_r)``,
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
    if not isinstance(at_instants, bool):
        raise BmcError(f"at_instants: expected true or false, got {at_instants!r}")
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
    if not at_instants:
        q, qd, qdd = mid_period(q, qd, qdd, 1.0 / rate_hz)
    regress = parameters.structure.torque_regressor if model else _regressor
    return regress(q, qd, qdd) @ theta
