"""Structure-free time-scale transformation (TST, eq. 13; the paper's reference [13]).

On one joint path, eq. (13) gives every motion's torque as
``tau = alpha² A(t) + alpha B(t) + C(t) − alpha³ beta D(t)`` with four unknown torque series per
joint (``A = H q̈_r + (Ḣ/2 + S) q̇_r``, ``B = B q̇_r``, ``C = f_c(q̇_r)``, ``D = H q̇_r``) and no
knowledge of the dynamics at all. Three linear time scales and one nonlinear one determine them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmc.errors import OutsideClassError
from bmc.motion.motion import Motion
from bmc.structure.base import Structure

__all__ = ["TimeScaleOnly"]


@dataclass(frozen=True)
class TimeScaleOnly(Structure):
    """Eq. (13) on a fixed path: unknowns ``A_j, B_j, C_j, D_j`` per joint, ``N_x2 = 0``.

    Parameters
    ----------
    path : Motion
        Any motion on the path; every basis motion and target must share its primitive, scales
        and start.
    """

    path: Motion
    kind = "time_scale_only"

    @property
    def n_joints(self) -> int:
        """Number of joints of the path.

        Returns
        -------
        int
        """
        return self.path.n_joints

    @property
    def unknowns(self) -> tuple[str, ...]:
        """``A1 … An, B1 … Bn, C1 … Cn, D1 … Dn``.

        Returns
        -------
        tuple of str
        """
        return tuple(f"{s}{j + 1}" for s in "ABCD" for j in range(self.n_joints))

    def stacked_regressors(self, motion: Motion, t: np.ndarray) -> np.ndarray:
        """Return ``[alpha² I, alpha I, I, −alpha³ beta I | 0]`` at primitive times ``t``.

        Parameters
        ----------
        motion : Motion
            A motion on the path.
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        numpy.ndarray, shape (N, n_joints, 8 n_joints)
        """
        t = np.asarray(t, dtype=float)
        alpha, beta = motion.time_scale.alpha_beta(t)
        nj = self.n_joints
        factors = np.stack((alpha**2, alpha, np.ones_like(alpha), -(alpha**3) * beta), axis=1)
        out = np.zeros((t.size, nj, 8 * nj))
        out[:, :, : 4 * nj] = np.einsum("nk,ij->nikj", factors, np.eye(nj)).reshape(t.size, nj, -1)
        return out

    def check_motion(self, motion: Motion, role: str) -> None:
        """Only motions on the path are in the class.

        Parameters
        ----------
        motion : Motion
            A basis motion or a target.
        role : str
            For the message.
        """
        if not self.path.same_path(motion):
            raise OutsideClassError(
                f"{role}: structure-free TST composes motions on one path only; expected scales "
                f"{self.path.scales.tolist()} and start {self.path.start.tolist()} rad, got "
                f"{motion.scales.tolist()} and {motion.start.tolist()} rad"
            )
