"""The PA-10-like two-joint arm in a horizontal plane (DESIGN.md §5), its eq. (1) dynamics.

The values are illustrative: masses and centres of mass follow a public PA-10 model, link inertias
are those of uniform rods, and the friction values are assumed. No trustworthy public set of the
PA-10's dynamic parameters exists.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmc.errors import BmcError

__all__ = ["PaperParameters", "TwoLinkArm"]


def _pair(name: str, value, *, positive: bool = True) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise BmcError(f"{name}: expected 2 finite values, got {value!r}") from None
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise BmcError(f"{name}: expected 2 finite values, got {value!r}")
    if positive and np.any(arr < 0):
        raise BmcError(f"{name}: expected values >= 0, got {value!r}")
    return arr


@dataclass(frozen=True)
class PaperParameters:
    """The unknown constants of eq. (5): inertia ``a11, a22, a``, friction ``d1, d2, rho1, rho2``.

    Parameters
    ----------
    a11, a22, a : float
        Inertia constants of eq. (4), kg·m².
    d1, d2 : float
        Viscous friction, N·m·s/rad.
    rho1, rho2 : float
        Coulomb friction, N·m.
    """

    a11: float
    a22: float
    a: float
    d1: float
    d2: float
    rho1: float
    rho2: float

    def __post_init__(self) -> None:
        for name in ("a11", "a22", "a", "d1", "d2", "rho1", "rho2"):
            value = getattr(self, name)
            if not np.isfinite(value):
                raise BmcError(f"PaperParameters.{name}: expected a finite number, got {value!r}")

    def as_array(self) -> np.ndarray:
        """Return ``[a11, a, a22, a, d1, d2, rho1, rho2]``-ordered constants of eq. (22).

        Returns
        -------
        numpy.ndarray
            Shape ``(8,)``: the constant factor of each entry of ``p(t)`` in eq. (22).
        """
        return np.array(
            [self.a11, self.a, self.a22, self.a, self.d1, self.d2, self.rho1, self.rho2]
        )


@dataclass(frozen=True)
class TwoLinkArm:
    """A two-joint arm in a horizontal plane: rigid links, rotors, viscous and Coulomb friction.

    Parameters
    ----------
    link_length : array_like, shape (2,)
        Link lengths, m (only link 1's enters the planar dynamics).
    mass : array_like, shape (2,)
        Link masses including locked distal links, kg.
    com : array_like, shape (2,)
        Distance of each link's centre of mass from its joint, m.
    inertia : array_like, shape (2,)
        Link inertia about its centre of mass, kg·m².
    rotor_inertia : array_like, shape (2,)
        Reflected rotor inertia of each joint, kg·m². Joint 1's adds to ``a11``; joint 2's adds to
        ``H22`` alone, which breaks the paper's structure (eq. 4), so it only acts when
        ``joint2_rotor`` is true.
    viscous : array_like, shape (2,)
        Viscous friction ``d1, d2``, N·m·s/rad.
    coulomb : array_like, shape (2,)
        Coulomb friction ``rho1, rho2``, N·m.
    joint2_rotor : bool
        Whether joint 2's rotor inertia acts (the ``rotor`` condition).
    """

    link_length: np.ndarray = (0.45, 0.48)
    mass: np.ndarray = (11.92, 9.46)
    com: np.ndarray = (0.151, 0.230)
    inertia: np.ndarray = (0.20, 0.18)
    rotor_inertia: np.ndarray = (0.75, 0.2125)
    viscous: np.ndarray = (3.0, 1.0)
    coulomb: np.ndarray = (3.0, 1.2)
    joint2_rotor: bool = False

    def __post_init__(self) -> None:
        for name in (
            "link_length",
            "mass",
            "com",
            "inertia",
            "rotor_inertia",
            "viscous",
            "coulomb",
        ):
            object.__setattr__(self, name, _pair(f"TwoLinkArm.{name}", getattr(self, name)))

    @property
    def paper_parameters(self) -> PaperParameters:
        """The constants of eq. (5) this arm has, ``a22`` without joint 2's rotor inertia.

        Returns
        -------
        PaperParameters
            ``a = m2 l1 lc2``, ``a22 = I2 + m2 lc2²``,
            ``a11 = I1 + m1 lc1² + I2 + m2 (l1² + lc2²) + rotor1``, and the friction constants.
        """
        m1, m2 = self.mass
        lc1, lc2 = self.com
        i1, i2 = self.inertia
        l1 = self.link_length[0]
        return PaperParameters(
            a11=float(i1 + m1 * lc1**2 + i2 + m2 * (l1**2 + lc2**2) + self.rotor_inertia[0]),
            a22=float(i2 + m2 * lc2**2),
            a=float(m2 * l1 * lc2),
            d1=float(self.viscous[0]),
            d2=float(self.viscous[1]),
            rho1=float(self.coulomb[0]),
            rho2=float(self.coulomb[1]),
        )

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix ``H(q)`` of eq. (4), plus joint 2's rotor inertia when it acts.

        Parameters
        ----------
        q : numpy.ndarray, shape (N, 2)
            Joint angles, rad.

        Returns
        -------
        numpy.ndarray, shape (N, 2, 2)
            ``H(q)``, kg·m².
        """
        p = self.paper_parameters
        c2 = np.cos(np.asarray(q, dtype=float)[:, 1])
        h = np.empty((c2.size, 2, 2))
        h[:, 0, 0] = p.a11 + 2.0 * p.a * c2
        h[:, 0, 1] = h[:, 1, 0] = p.a22 + p.a * c2
        h[:, 1, 1] = p.a22 + (self.rotor_inertia[1] if self.joint2_rotor else 0.0)
        return h

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Joint torque that realises ``(q, q̇, q̈)`` exactly: the right-hand side of eq. (5).

        Parameters
        ----------
        q, qd, qdd : numpy.ndarray, shape (N, 2)
            Joint angles (rad), velocities (rad/s) and accelerations (rad/s²).

        Returns
        -------
        numpy.ndarray, shape (N, 2)
            Torque, N·m, with Coulomb friction ``rho sgn(q̇)`` (zero at rest).
        """
        q, qd, qdd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, qdd))
        p = self.paper_parameters
        h = self.mass_matrix(q)
        s2 = np.sin(q[:, 1])
        gyro = np.column_stack(
            (-p.a * s2 * (2.0 * qd[:, 0] * qd[:, 1] + qd[:, 1] ** 2), p.a * s2 * qd[:, 0] ** 2)
        )
        friction = self.viscous * qd + self.coulomb * np.sign(qd)
        return np.einsum("nij,nj->ni", h, qdd) + gyro + friction
