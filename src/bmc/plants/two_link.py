"""The two-link arm's exact dynamics (eq. 3-5) from its physical constants."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from bmc.parameters import PaperParameters
from bmc.validation import per_joint, set_fields

__all__ = ["TwoLinkArm"]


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
            value = per_joint(f"TwoLinkArm.{name}", getattr(self, name), 2, allow_zero=True)
            set_fields(self, **{name: value})

    @cached_property
    def paper_parameters(self) -> PaperParameters:
        """The constants of eq. (5) this arm has, ``a22`` without joint 2's rotor inertia.

        Computed once (every inverse dynamics and every trial reads them).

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
