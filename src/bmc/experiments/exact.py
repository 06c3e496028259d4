"""Basis sets and targets whose torques are exact: the inverse dynamics of a known arm.

Used by the embedded demo, the benchmarks and the exactness tests: with exact basis torques,
eq. (27) must reproduce a target's exact torque to interpolation and integration accuracy.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from bmc.basis import BasisMotion, BasisSet
from bmc.compose import compose, p_table
from bmc.motion.motion import Motion
from bmc.motion.primitive import Primitive
from bmc.motion.time_scale import Polynomial
from bmc.plants.two_link import TwoLinkArm
from bmc.structure import PaperTwoLink, Structure

__all__ = ["exact_basis", "exact_composition_error", "exact_torque", "random_targets"]


def exact_torque(arm: TwoLinkArm, motion: Motion, rate_hz: float = 1000.0, *, held: bool = False):
    """The arm's exact torque along ``motion`` on its real-time grid.

    Parameters
    ----------
    arm : TwoLinkArm or MujocoPlant
        Anything with ``inverse_dynamics(q, qd, qdd)``: the arm whose inverse dynamics give the
        torque.
    motion : Motion
        A motion with the arm's number of joints.
    rate_hz : float, optional
        Sample rate, Hz.
    held : bool, optional
        The torque to hold over each period ``[t_k, t_k + 1/rate_hz)``, what ILC learns exactly:
        the inverse dynamics at mid-period ``t_k + 1/(2 rate_hz)`` from the motion's exact state
        there (the last sample, held after the motion, at ``r(T)``, at rest). By default the
        torque at the instants ``t_k``.

    Returns
    -------
    trajectory : Trajectory
        The motion sampled at ``rate_hz`` (at the instants ``t_k``).
    tau : numpy.ndarray, shape (N, 2)
        Torque, N·m.
    """
    traj = motion.sample(rate_hz)
    state = traj
    if held:
        acts = np.minimum(traj.t + 0.5 / rate_hz, motion.duration)
        state = motion.at_primitive_time(motion.primitive_time(acts))
    return traj, arm.inverse_dynamics(state.q, state.qd, state.qdd)


def exact_basis(
    arm: TwoLinkArm,
    motions: Sequence[Motion],
    *,
    rate_hz: float = 1000.0,
    structure: Structure | None = None,
    held: bool = False,
) -> BasisSet:
    """A basis set whose torques are the arm's exact inverse dynamics, sampled at ``rate_hz``.

    Parameters
    ----------
    arm : TwoLinkArm
        The arm.
    motions : sequence of Motion
        Basis motions.
    rate_hz : float, optional
        Sample rate of the records, Hz.
    structure : Structure, optional
        Defaults to :class:`~bmc.structure.PaperTwoLink`.
    held : bool, optional
        Records of the torques to hold at ``rate_hz`` (:func:`exact_torque`), in a basis set
        with ``hold_rate_hz = rate_hz``; instantaneous torques by default.

    Returns
    -------
    BasisSet
    """
    records = []
    for m in motions:
        traj, tau = exact_torque(arm, m, rate_hz, held=held)
        records.append(BasisMotion(m, traj.t, tau, traj.q))
    return BasisSet(tuple(records), structure or PaperTwoLink(), rate_hz if held else None)


def exact_composition_error(
    arm,
    motions: Sequence[Motion],
    targets: Sequence[Motion],
    *,
    rate_hz: float = 1000.0,
    structure: Structure | None = None,
) -> float:
    """What composition itself contributes: targets composed from exact basis torques.

    Parameters
    ----------
    arm : TwoLinkArm or MujocoPlant
        Anything with ``inverse_dynamics(q, qd, qdd)``; its structure must be ``structure``.
    motions : sequence of Motion
        Basis motions.
    targets : sequence of Motion
        Targets.
    rate_hz : float, optional
        Sample rate, Hz.
    structure : Structure, optional
        Defaults to :class:`~bmc.structure.PaperTwoLink`.

    Returns
    -------
    float
        The largest error of any target's composed torque (eq. 27, plain solve) against its exact
        torque, relative to that target's peak torque.
    """
    table = p_table(exact_basis(arm, motions, rate_hz=rate_hz, structure=structure))
    worst = 0.0
    for target in targets:
        exact = exact_torque(arm, target, rate_hz)[1]
        err = np.abs(compose(table, target, rate_hz).tau - exact)
        worst = max(worst, float(err.max() / np.abs(exact).max()))
    return worst


def random_targets(
    rng: np.random.Generator,
    primitive: Primitive,
    count: int,
    *,
    n_joints: int = 2,
) -> list[Motion]:
    """Random targets of the paper's class: scales in ±[0.5, 1.3], starts in ±40°, cubic ``r(t)``.

    The time scale's rate ``dr/dt = a + b t + c t²`` is drawn until it stays above 0.4 on
    ``[0, T]`` (condition 9(iii) with margin) and below 2.5.

    Parameters
    ----------
    rng : numpy.random.Generator
        Random source.
    primitive : Primitive
        The primitive the targets share.
    count : int
        How many targets.
    n_joints : int, optional
        Joints per target.

    Returns
    -------
    list of Motion
    """
    big_t = primitive.duration
    t = np.linspace(0.0, big_t, 201)
    out = []
    while len(out) < count:
        a = rng.uniform(0.5, 2.0)
        b, c = rng.uniform(-1.5, 1.5, size=2) / np.array([big_t, big_t**2])
        rate = a + b * t + c * t**2
        if rate.min() < 0.4 or rate.max() > 2.5:
            continue
        scales = rng.uniform(0.5, 1.3, n_joints) * rng.choice([-1.0, 1.0], n_joints)
        start = np.deg2rad(rng.uniform(-40.0, 40.0, n_joints))
        ts = Polynomial((0.0, a, b / 2.0, c / 3.0))
        out.append(Motion(primitive, scales, start, ts, f"random{len(out)}"))
    return out
