"""The joint-torque regressor applied to parameter vectors, over many samples at once (internal).

:class:`~bmc.structure.ModelStructure` composes a target by eq. (27): per sample,
``tau = Y_M(q)[s] x_M + Y_C(q)[s, s] x_C + Y_g(q) x_g`` with the regressor blocks of its module
note and per-sample parameter vectors ``x`` (the p-table's series interpolated there, weighted by
the time scale). ``Y(q, qd, qdd) x`` is the inverse dynamics of the arm whose inertial parameters
are ``x`` (rigid-body dynamics are linear in them), so the regressor itself is never needed: one
recursive Newton–Euler pass computes the three products together, vectorised over the samples
(the loop runs over the bodies only). Pinocchio's ``computeJointTorqueRegressor`` costs ~3 µs a
call, three calls a sample; this pass costs about 1 µs a sample for six joints.

Conventions are Pinocchio's: spatial motions ``(linear, angular)`` and forces ``(force, moment)``
in each joint's frame; a body's ten parameters ``(m, m c, I)`` about its joint frame's origin in
``Inertia.toDynamicParameters`` order ``m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz``; joint
``i``'s placement in its parent's frame at zero configuration, then its motion: a rotation about
its axis (revolute) or a translation along it (prismatic).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Chain", "contracted_torque", "joint_transform"]

# Slots of the stacked motions of the pass: the Coriolis block's velocity, which is also the
# inertia block's acceleration (both start at rest at the base and gain S s at each joint, and
# neither has a velocity product), and the Coriolis block's acceleration. The gravity block's
# acceleration is apart: it is linear alone in every frame (the base's, against gravity, carried
# by rotations only).
_VEL, _ACC = range(2)


@dataclass(frozen=True)
class Chain:
    """The kinematics of a tree of one-degree-of-freedom joints, as the pass needs them.

    Parameters
    ----------
    parent : numpy.ndarray of int, shape (n,)
        Each joint's parent joint, ``-1`` for the base; parents come before their children.
    rotation : numpy.ndarray, shape (n, 3, 3)
        Each joint frame's orientation in its parent's at zero configuration.
    translation : numpy.ndarray, shape (n, 3)
        Each joint frame's origin in its parent's, m.
    axis : numpy.ndarray, shape (n, 3)
        Each joint's unit axis in its own frame.
    revolute : numpy.ndarray of bool, shape (n,)
        Revolute (rotation about the axis, rad) or prismatic (translation along it, m).
    gravity : numpy.ndarray, shape (3,)
        The gravity acceleration in the base frame, m/s² (the gravity block's; Pinocchio's
        ``model.gravity.linear``).
    """

    parent: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    axis: np.ndarray
    revolute: np.ndarray
    gravity: np.ndarray


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a × b`` of vectors along the first axis, shapes (3, ...) broadcasting."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    for k, (i, j) in enumerate(((1, 2), (2, 0), (0, 1))):
        np.multiply(a[i], b[j], out=out[k])
        out[k] -= a[j] * b[i]
    return out


def _turn(w: np.ndarray, axis: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Vectors ``w`` (3, ..., N) turned about the unit ``axis`` by the angles whose cosines and
    sines are ``c``, ``s`` (N,) (Rodrigues; two components mixed for an axis along x, y or z)."""
    k = int(np.argmax(np.abs(axis)))
    if abs(axis[k]) == 1.0:
        s = s * axis[k]
        a, b = (k + 1) % 3, (k + 2) % 3
        out = np.empty_like(w)
        out[a] = c * w[a] - s * w[b]
        out[b] = s * w[a] + c * w[b]
        out[k] = w[k]
        return out
    u = axis.reshape((3,) + (1,) * (w.ndim - 1))
    along = (1.0 - c) * np.sum(u * w, axis=0)
    return c * w + s * _cross(u, w) + along * u


def _joint_origin(chain: Chain, i: int, q: np.ndarray) -> np.ndarray:
    """Joint ``i``'s origin in its parent's frame at positions ``q`` (N,): (3, N), or (3, 1)
    for a revolute joint (its placement's)."""
    if chain.revolute[i]:
        return chain.translation[i][:, None]
    return chain.translation[i][:, None] + np.outer(chain.rotation[i] @ chain.axis[i], q)


def joint_transform(chain: Chain, i: int, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint ``i``'s frame in its parent's at positions ``q``, as the pass moves along it.

    Parameters
    ----------
    chain : Chain
        The kinematics.
    i : int
        The joint.
    q : numpy.ndarray, shape (N,)
        Its positions, rad or m.

    Returns
    -------
    rotation : numpy.ndarray, shape (N, 3, 3)
        The frame's orientation (``R_placement R_joint(q)``).
    origin : numpy.ndarray, shape (N, 3)
        Its origin, m.
    """
    q = np.asarray(q, dtype=float)
    turned = np.repeat(np.eye(3)[:, :, None], q.size, axis=2)  # columns e_k, one per sample
    if chain.revolute[i]:
        turned = _turn(turned, chain.axis[i], np.cos(q), np.sin(q))
    rotation = np.einsum("ab,bkn->nak", chain.rotation[i], turned)
    origin = np.broadcast_to(_joint_origin(chain, i, q), (3, q.size)).T
    return rotation, origin


def _inertia_times(theta: np.ndarray, lin: np.ndarray, ang: np.ndarray):
    """The spatial inertias of parameters ``theta`` (10, ...) times motions ``(lin, ang)``
    (3, ...): momentum ``(m v + w × h, I w + h × v)``."""
    m, h = theta[0], theta[1:4]
    xx, xy, yy, xz, yz, zz = theta[4:10]
    w0, w1, w2 = ang
    angular = _cross(h, lin)
    for k, row in enumerate(((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))):
        angular[k] += row[0] * w0
        angular[k] += row[1] * w1
        angular[k] += row[2] * w2
    linear = _cross(ang, h)
    linear += m * lin
    return linear, angular


def contracted_torque(
    chain: Chain,
    q: np.ndarray,
    *,
    scales: np.ndarray,
    inertia: np.ndarray,
    coriolis: np.ndarray,
    gravity: np.ndarray | None,
) -> np.ndarray:
    """``Y(q, 0, s) x_M + Y(q, s, 0) x_C`` without gravity, plus ``Y(q, 0, 0) x_g`` with it.

    ``Y`` is the rigid bodies' joint-torque regressor (Pinocchio's
    ``computeJointTorqueRegressor``), evaluated at each sample's posture with the one scale
    vector ``s`` as joint acceleration (inertia block) or velocity (Coriolis block).

    Parameters
    ----------
    chain : Chain
        The arm's kinematics.
    q : numpy.ndarray, shape (N, n)
        Joint positions, rad or m.
    scales : numpy.ndarray, shape (n,)
        ``s``, rad or m (per unit of the primitive).
    inertia, coriolis : numpy.ndarray, shape (n, 10, N)
        ``x_M`` and ``x_C``: each body's parameter vector at each sample (samples last: every
        array of the pass is a slab of samples per component).
    gravity : numpy.ndarray, shape (n, 10, N), or None
        ``x_g``; ``None`` leaves the gravity block out.

    Returns
    -------
    numpy.ndarray, shape (N, n)
        Joint torques (N·m) or forces (N).
    """
    size, n = q.shape
    c, s = np.cos(q.T), np.sin(q.T)
    # Each joint's motions in its own frame, the two slots stacked: (3, 2, N) linear and
    # angular; the gravity block's linear acceleration (3, N).
    lin, ang, fall, shift = [], [], [], []
    base_lin, base_ang = np.zeros((3, 2, size)), np.zeros((3, 2, size))
    base_fall = np.repeat(-chain.gravity[:, None], size, axis=1)  # the base against gravity
    for i in range(n):
        u, scale = chain.axis[i], scales[i]
        rotation = chain.rotation[i]
        p = _joint_origin(chain, i, q[:, i])[:, None, :]  # (3, 1, N or 1): every slot
        shift.append(p)
        parent = chain.parent[i]
        if parent < 0:
            plin, pang, pfall = base_lin, base_ang, base_fall
        else:
            plin, pang, pfall = lin[parent], ang[parent], fall[parent]
        # Parent to child: angular R^T w, linear R^T (v + w × p), with R = R_placement R_joint.
        wi = np.tensordot(rotation.T, pang, 1)
        vi = np.tensordot(rotation.T, plin + _cross(pang, p), 1)
        gi = rotation.T @ pfall
        if chain.revolute[i]:
            wi, vi = _turn(wi, u, c[i], -s[i]), _turn(vi, u, c[i], -s[i])
            gi = _turn(gi, u, c[i], -s[i])
        # The joint's own motion: qd = s (Coriolis velocity; qdd = s of the inertia block) and
        # the velocity product v × (S s) in the Coriolis acceleration (the parent's velocity
        # suffices: (S s) × (S s) = 0).
        su = (scale * u)[:, None]
        if chain.revolute[i]:
            vi[:, _ACC] += _cross(vi[:, _VEL], su)
            wi[:, _ACC] += _cross(wi[:, _VEL], su)
            wi[:, _VEL] += su
        else:
            vi[:, _ACC] += _cross(wi[:, _VEL], su)
            vi[:, _VEL] += su
        lin.append(vi)
        ang.append(wi)
        fall.append(gi)
    force, moment = [], []
    for i in range(n):
        # I a for the accelerations, v ×* (I v) for the Coriolis block's velocity: its two
        # slots share its parameters.
        vl, vw = lin[i][:, _VEL], ang[i][:, _VEL]
        f, mo = _inertia_times(inertia[i], vl, vw)
        flin, fang = _inertia_times(coriolis[i][:, None], lin[i], ang[i])
        pl, pa = flin[:, _VEL], fang[:, _VEL]
        f += flin[:, _ACC] + _cross(vw, pl)
        mo += fang[:, _ACC] + _cross(vw, pa) + _cross(vl, pl)
        if gravity is not None:
            # A linear acceleration alone: (m a, h × a).
            f += gravity[i, 0] * fall[i]
            mo += _cross(gravity[i, 1:4], fall[i])
        force.append(f)
        moment.append(mo)
    tau = np.empty((size, n))
    for i in range(n - 1, -1, -1):
        u = chain.axis[i]
        f, mo = force[i], moment[i]
        tau[:, i] = u @ (mo if chain.revolute[i] else f)
        parent = chain.parent[i]
        if parent >= 0:
            # Child to parent: R f, R n + p × (R f).
            if chain.revolute[i]:
                f, mo = _turn(f, u, c[i], s[i]), _turn(mo, u, c[i], s[i])
            rf = np.tensordot(chain.rotation[i], f, 1)
            rm = np.tensordot(chain.rotation[i], mo, 1)
            force[parent] += rf
            moment[parent] += rm + _cross(shift[i][:, 0], rf)
    return tau
