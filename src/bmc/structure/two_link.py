"""The paper's two-joint horizontal structure: ``N_x1`` of eq. (20) and ``N_x2`` of eq. (21).

With eq. (17)'s typo mended (the Coriolis terms carry ``eta_x'^2``), the unknown series is
eq. (22): ``p = [a11 η̈, a η̈, a22 η̈, a η̇², d1 η̇, d2 η̇, rho1 sgn η̇, rho2 sgn η̇]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from bmc.errors import OutsideClassError
from bmc.motion import Motion
from bmc.structure.base import Structure

__all__ = ["PaperTwoLink"]


@numba.njit(cache=True)
def _regressors(m, n, q2, alpha, beta):  # pragma: no cover - compiled
    size = q2.size
    n1 = np.zeros((size, 2, 8))
    n2 = np.zeros((size, 2, 8))
    for i in range(size):
        c2, s2 = np.cos(q2[i]), np.sin(q2[i])
        al = alpha[i]
        a2 = al * al
        # eq. (20)
        n1[i, 0, 0] = m * a2
        n1[i, 0, 1] = (2.0 * m + n) * a2 * c2
        n1[i, 0, 2] = n * a2
        n1[i, 0, 3] = -(2.0 * m * n + n * n) * a2 * s2
        n1[i, 0, 4] = m * al
        n1[i, 0, 6] = np.sign(m * al)
        n1[i, 1, 1] = m * a2 * c2
        n1[i, 1, 2] = (m + n) * a2
        n1[i, 1, 3] = m * m * a2 * s2
        n1[i, 1, 5] = n * al
        n1[i, 1, 7] = np.sign(n * al)
        # eq. (21): -alpha³ beta times the inertial columns of eq. (20) without their alpha².
        k = -al * beta[i]
        for j in range(2):
            for u in range(3):
                n2[i, j, u] = k * n1[i, j, u]
    return n1, n2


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

    def regressors(self, motion: Motion, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``N_x1(t)`` (eq. 20) and ``N_x2(t)`` (eq. 21) at primitive times ``t``.

        Parameters
        ----------
        motion : Motion
            Two-joint motion with scales ``m, n``.
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        n1, n2 : numpy.ndarray, shape (N, 2, 8)
        """
        t = np.asarray(t, dtype=float)
        m, n = motion.scales
        alpha, beta = motion.time_scale.alpha_beta(t)
        q2 = n * motion.primitive.derivatives(t)[0] + motion.start[1]
        return _regressors(float(m), float(n), q2, alpha, beta)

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
