"""References for retiming (tests and the docs' table): the same optimum from a plant's true
inverse dynamics, TOPP-RA on the true model, and the retimed program run on the plant."""

from __future__ import annotations

import numpy as np

from bmc.motion.motion import Motion, real_time_grid
from bmc.plants.analytic import AnalyticPlant


def true_need(plant: AnalyticPlant, rate_hz: float = 1000.0, *, held: bool = True):
    """``|inverse dynamics|`` of the plant (nominal friction) where each control sample's torque
    acts: mid-period for held torques, as :func:`bmc.compose.compose` evaluates them."""

    def need(motion: Motion) -> np.ndarray:
        real = real_time_grid(motion.duration, rate_hz)
        if held:
            real = np.minimum(real + 0.5 / rate_hz, motion.duration)
        traj = motion.at_primitive_time(motion.primitive_time(real))
        return np.abs(plant.inverse_dynamics(traj.q, traj.qd, traj.qdd))

    return need


def topp_ra(plant: AnalyticPlant, motion: Motion, limit, speed_limit=None, *, grid: int = 1001):
    """TOPP-RA's time-optimal duration of the move's path on the plant's true model, s, and the
    largest ratio of the true torque to its limit along the result.

    The path is ``q(s) = scales eta(s) + start`` over the primitive time ``s ∈ [0, T]``, any
    profile ``ṡ(s) >= 0`` from rest to rest (no time-scale family). Torque limits act on the
    plant's rigid-body dynamics plus its friction. Friction is a function of ``q̇ = q'(s) ṡ``,
    not of TOPP's ``ṡ²``: it enters as a path term from the previous solution's ``ṡ`` and the
    solve repeats until the duration settles (to 1e-6; a handful of passes).
    """
    from dataclasses import replace

    import toppra
    import toppra.algorithm
    import toppra.constraint

    toppra.setup_logging("WARNING")
    limit = np.asarray(limit, dtype=float)
    rigid = replace(plant.arm, viscous=(0.0, 0.0), coulomb=(0.0, 0.0))
    big_t = motion.primitive.duration

    class Path(toppra.interpolator.AbstractGeometricPath):
        def __call__(self, s, order=0):
            s = np.atleast_1d(np.asarray(s, dtype=float))
            eta = motion.primitive.derivatives(s)[order]
            out = np.asarray(eta)[:, None] * motion.scales[None, :]
            if order == 0:
                out = out + motion.start[None, :]
            return out

        @property
        def dof(self):
            return motion.n_joints

        @property
        def path_interval(self):
            return np.array([0.0, big_t])

    path = Path()
    s = np.linspace(0.0, big_t, grid)

    def inv_dyn(q, v, a):
        return rigid.inverse_dynamics(q[None], v[None], a[None])[0]

    eye = np.vstack((np.eye(motion.n_joints), -np.eye(motion.n_joints)))
    g = np.concatenate((limit, limit))
    sd_prev = np.zeros(grid)
    duration = np.inf
    for _ in range(20):

        def friction(p, x, sd=sd_prev):
            return plant.friction(p(x, 1) * np.interp(x, s, sd))[0]

        constraints = [
            toppra.constraint.SecondOrderConstraint(
                inv_dyn, lambda q: eye, lambda q: g, motion.n_joints, friction
            )
        ]
        if speed_limit is not None:
            v = np.asarray(speed_limit, dtype=float)
            constraints.append(toppra.constraint.JointVelocityConstraint(np.column_stack((-v, v))))
        algo = toppra.algorithm.TOPPRA(constraints, path, gridpoints=s, solver_wrapper="seidel")
        algo.compute_parameterization(0.0, 0.0)
        sd = algo.problem_data.sd_vec
        if sd is None:
            raise RuntimeError("TOPP-RA: no parametrisation")
        new = float(np.sum(2.0 * np.diff(s) / (sd[1:] + sd[:-1])))
        sd_prev = sd
        if abs(new - duration) <= 1e-6 * new:
            duration = new
            break
        duration = new
    # The true torque along the result at the grid points (constant ṡ² slope between them).
    sdd = np.diff(sd**2) / (2.0 * np.diff(s))
    sdd = np.concatenate((sdd, sdd[-1:]))
    qs, qss = path(s, 1), path(s, 2)
    tau = plant.inverse_dynamics(
        path(s), qs * sd[:, None], qs * sdd[:, None] + qss * sd[:, None] ** 2
    )
    return duration, float(np.max(np.abs(tau) / limit[None, :]))


def run_on_plant(plant: AnalyticPlant, table, program, limit, controller, *, rate_hz=1000.0):
    """Run ``program`` with its composed feedforward on ``plant`` with actuator saturation at
    ``limit``: the applied torque's peak over the limit per joint, the number of samples where
    feedforward plus feedback (before saturation) leaves the limit, and the RMS velocity error.
    """
    from dataclasses import replace

    from bmc.compose import compose_program
    from bmc.trial import Reference

    limit = np.asarray(limit, dtype=float)
    saturated = AnalyticPlant(
        plant.arm, replace(plant.conditions, saturation=True, torque_limit=limit), plant.substeps
    )
    comp = compose_program(table, program, rate_hz)
    traj = program.sample(rate_hz)
    ref = Reference.from_samples(traj.q, traj.qd, qdd=traj.qdd)
    log = saturated.run_trial(ref, comp.tau, controller)
    commanded = log.feedforward + log.feedback
    return {
        "applied_peak": float(np.max(np.abs(log.torque) / limit[None, :])),
        "commanded_peak": float(np.max(np.abs(commanded) / limit[None, :])),
        "violations": int(np.sum(np.any(np.abs(commanded) > limit[None, :], axis=1))),
        "vel_rms": float(np.sqrt(np.mean(np.sum((log.qd_true - ref.qd) ** 2, axis=1)))),
    }
