"""The hybrid controller of eq. (2): low-gain PD feedback plus a feedforward torque.

``u = -K_v Δq̇ - K_p Δq + τ`` with ``Δq = q - q_r`` and diagonal gains. The paper keeps the gains
small so that the feedforward part dominates; its gains are the defaults. The law itself lives in
:func:`feedback_law` and :func:`saturate`, compiled with numba so the plants' trial loops call the
very same code that :meth:`HybridController.feedback` runs on numpy arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmc.numerics.compiled import njit
from bmc.validation import per_joint, set_fields

__all__ = ["PAPER_KP", "PAPER_KV", "HybridController", "feedback_law", "saturate"]

PAPER_KV = (1.4, 0.4)
"""The paper's velocity gains ``K_v = diag(1.4, 0.4)``, N·m·s/rad (Section IV)."""
PAPER_KP = (23.0, 2.9)
"""The paper's position gains ``K_p = diag(23.0, 2.9)``, N·m/rad (Section IV)."""


@njit(cache=True)
def feedback_law(kv, kp, dq, dqd):
    """Feedback part of eq. (2), ``-K_v Δq̇ - K_p Δq``, for one joint or elementwise.

    Compiled for scalars (the trial loops call it per joint); :meth:`HybridController.feedback`
    runs its Python form on arrays, so eq. (2) is written once.

    Parameters
    ----------
    kv, kp : float or numpy.ndarray
        Velocity gain (N·m·s/rad) and position gain (N·m/rad).
    dq, dqd : float or numpy.ndarray
        Angle error ``Δq = q - q_r`` (rad) and velocity error ``Δq̇`` (rad/s).

    Returns
    -------
    float or numpy.ndarray
        Feedback torque, N·m.
    """
    return -kv * dqd - kp * dq


@njit(cache=True)
def saturate(u, limit):
    """Clip a torque to ``[-limit, limit]`` (``limit = inf`` leaves it unchanged).

    Parameters
    ----------
    u : float or numpy.ndarray
        Torque, N·m.
    limit : float or numpy.ndarray
        Symmetric limit, N·m, > 0.

    Returns
    -------
    float or numpy.ndarray
        The clipped torque, N·m.
    """
    return np.minimum(np.maximum(u, -limit), limit)


@dataclass(frozen=True, eq=False)
class HybridController:
    """The hybrid PD + feedforward controller of eq. (2) with diagonal gains.

    The number of joints is the length of ``kv``; a plant runs only a controller with as many.

    Parameters
    ----------
    kv : array_like, shape (n_joints,)
        Diagonal of ``K_v``, N·m·s/rad, > 0. The paper's ``(1.4, 0.4)`` by default.
    kp : array_like, shape (n_joints,) or float
        Diagonal of ``K_p``, N·m/rad, > 0 (one value for every joint). The paper's
        ``(23.0, 2.9)`` by default.
    torque_limit : array_like, shape (n_joints,) or float, optional
        The controller's own symmetric limit on ``u`` per joint, N·m, > 0; ``None`` for none.
        A plant may saturate further (its actuators).

    Raises
    ------
    BmcError
        If a gain or limit is not finite and positive or has the wrong shape.
    """

    kv: np.ndarray = PAPER_KV
    kp: np.ndarray = PAPER_KP
    torque_limit: np.ndarray | None = None

    def __post_init__(self) -> None:
        kv = per_joint("HybridController.kv", self.kv)
        set_fields(self, kv=kv)
        set_fields(self, kp=per_joint("HybridController.kp", self.kp, kv.size))
        if self.torque_limit is not None:
            limit = per_joint("HybridController.torque_limit", self.torque_limit, kv.size)
            set_fields(self, torque_limit=limit)

    @property
    def n_joints(self) -> int:
        """Number of joints, the length of the gains."""
        return int(self.kv.size)

    @property
    def limit_array(self) -> np.ndarray:
        """The torque limit as an array for compiled loops: ``inf`` where there is none.

        Returns
        -------
        numpy.ndarray, shape (n_joints,)
            N·m.
        """
        if self.torque_limit is None:
            return np.full(self.n_joints, np.inf)
        return np.array(self.torque_limit)

    def feedback(self, q, qd, q_r, qd_r) -> np.ndarray:
        """Feedback part of eq. (2), ``-K_v (q̇ - q̇_r) - K_p (q - q_r)``.

        Parameters
        ----------
        q, qd : array_like, shape (N, n_joints) or (n_joints,)
            Measured angles (rad) and velocities (rad/s).
        q_r, qd_r : array_like, shape (N, n_joints) or (n_joints,)
            Reference angles (rad) and velocities (rad/s).

        Returns
        -------
        numpy.ndarray, shape (N, n_joints) or (n_joints,)
            Feedback torque, N·m.
        """
        dq = np.asarray(q, dtype=float) - np.asarray(q_r, dtype=float)
        dqd = np.asarray(qd, dtype=float) - np.asarray(qd_r, dtype=float)
        return feedback_law.py_func(self.kv, self.kp, dq, dqd)

    def torque(self, q, qd, q_r, qd_r, feedforward) -> np.ndarray:
        """Total torque of eq. (2), ``u = -K_v Δq̇ - K_p Δq + τ``, after the torque limit.

        Parameters
        ----------
        q, qd : array_like, shape (N, n_joints) or (n_joints,)
            Measured angles (rad) and velocities (rad/s).
        q_r, qd_r : array_like, shape (N, n_joints) or (n_joints,)
            Reference angles (rad) and velocities (rad/s).
        feedforward : array_like, shape (N, n_joints) or (n_joints,)
            Feedforward torque ``τ``, N·m.

        Returns
        -------
        numpy.ndarray, shape (N, n_joints) or (n_joints,)
            Torque ``u``, N·m, clipped to ``±torque_limit``.
        """
        u = self.feedback(q, qd, q_r, qd_r) + np.asarray(feedforward, dtype=float)
        return saturate.py_func(u, self.limit_array)
