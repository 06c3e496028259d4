"""The paper's two-joint horizontal structure: ``N_x1`` of eq. (20) and ``N_x2`` of eq. (21).

With eq. (17)'s typo mended (the Coriolis terms carry ``eta_x'^2``), the unknown series is
eq. (22): ``p = [a11 η̈, a η̈, a22 η̈, a η̇², d1 η̇, d2 η̇, rho1 sgn η̇, rho2 sgn η̇]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmc.errors import OutsideClassError
from bmc.motion.motion import Motion
from bmc.numerics.compiled import njit
from bmc.structure.base import Structure

__all__ = ["PaperTwoLink"]


@njit(cache=True)
def _stacked(sm, sn, q2, alpha, beta):  # pragma: no cover - compiled
    size = q2.size
    out = np.zeros((size, 2, 16))
    for i in range(size):
        c2, s2 = np.cos(q2[i]), np.sin(q2[i])
        al = alpha[i]
        a2 = al * al
        # eq. (20)
        out[i, 0, 0] = sm * a2
        out[i, 0, 1] = (2.0 * sm + sn) * a2 * c2
        out[i, 0, 2] = sn * a2
        out[i, 0, 3] = -(2.0 * sm * sn + sn * sn) * a2 * s2
        out[i, 0, 4] = sm * al
        out[i, 0, 6] = np.sign(sm * al)
        out[i, 1, 1] = sm * a2 * c2
        out[i, 1, 2] = (sm + sn) * a2
        out[i, 1, 3] = sm * sm * a2 * s2
        out[i, 1, 5] = sn * al
        out[i, 1, 7] = np.sign(sn * al)
        # eq. (21), columns 8-10: -alpha³ beta times eq. (20)'s inertial columns without alpha².
        k = -al * beta[i]
        for j in range(2):
            for u in range(3):
                out[i, j, 8 + u] = k * out[i, j, u]
    return out


@dataclass(frozen=True)
class PaperTwoLink(Structure):
    """Eqs. (20)–(22): two joints in a horizontal plane, ``H`` of eq. (4), viscous and Coulomb.

    Any motion of the paper's class with two joints is in its class.
    """

    kind = "paper_two_link"
    n_joints = 2
    unknowns = (
        "a11*eta_ddot",
        "a*eta_ddot",
        "a22*eta_ddot",
        "a*eta_dot^2",
        "d1*eta_dot",
        "d2*eta_dot",
        "rho1*sgn(eta_dot)",
        "rho2*sgn(eta_dot)",
    )

    def stacked_regressors(self, motion: Motion, t: np.ndarray) -> np.ndarray:
        """Return ``[N_x1 | N_x2]``: eq. (20) in columns 0–7, eq. (21) in columns 8–15.

        Parameters
        ----------
        motion : Motion
            Two-joint motion with scales ``m, n``.
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        numpy.ndarray, shape (N, 2, 16)
        """
        t = np.asarray(t, dtype=float)
        m, n = motion.scales
        alpha, beta = motion.time_scale.alpha_beta(t)
        q2 = n * motion.primitive.derivatives(t)[0] + motion.start[1]
        return _stacked(float(m), float(n), q2, alpha, beta)

    def shapes(self, primitive, t: np.ndarray) -> np.ndarray:
        """Eq. (22)'s profiles: ``[η̈, η̈, η̈, η̇², η̇, η̇, sgn η̇, sgn η̇]``.

        Parameters
        ----------
        primitive : Primitive
            The shared primitive.
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        numpy.ndarray, shape (N, 8)
        """
        _, d, dd = primitive.derivatives(np.asarray(t, dtype=float))
        sgn = np.sign(d)
        return np.stack((dd, dd, dd, d * d, d, d, sgn, sgn), axis=1)

    def check_motion(self, motion: Motion, role: str) -> None:
        """Two-joint motions of the paper's class are composable; others are not.

        Parameters
        ----------
        motion : Motion
            A basis motion or a target.
        role : str
            For the message.
        """
        if motion.n_joints != 2:
            raise OutsideClassError(
                f"{role}: the paper_two_link structure has 2 joints, the motion has "
                f"{motion.n_joints}"
            )
