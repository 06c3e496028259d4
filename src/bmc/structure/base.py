"""The interface every dynamics structure implements."""

from __future__ import annotations

import numpy as np

from bmc.motion.motion import Motion
from bmc.structure.friction import FrictionDictionary

__all__ = ["Structure"]


class Structure:
    """Interface of a dynamics structure: regressors ``N_x1``, ``N_x2`` of eq. (19) for a motion.

    Attributes
    ----------
    kind : str
        The name used in basis manifests (``[structure] kind = ...``).
    n_joints : int
        Number of joints.
    unknowns : tuple of str
        Names of the entries of ``p(t)``, in order.
    friction : FrictionDictionary or None
        Friction columns beyond the structure's own terms (:mod:`bmc.structure.friction`),
        constants fitted with ``p(t)``; ``None`` (the default) for none.
    """

    kind: str
    n_joints: int
    unknowns: tuple[str, ...]
    friction: FrictionDictionary | None = None

    @property
    def n_unknowns(self) -> int:
        """Length of ``p(t)``.

        Returns
        -------
        int
        """
        return len(self.unknowns)

    def required_motions(self) -> int:
        """The fewest basis motions that can determine ``p(t)`` (and the friction constants).

        Each basis motion gives ``n_joints`` equations of eq. (24) per instant:
        ``ceil(n_unknowns / n_joints)`` determine ``p(t)``, and friction columns need one motion
        more, whose equations tell friction apart (:func:`bmc.basis.fit_friction`). Whether a
        given set of that many (or more) motions makes ``B(t)`` regular over ``[0, T]`` is
        :func:`bmc.basis.basis_coverage`'s question.

        Returns
        -------
        int
        """
        return -(-self.n_unknowns // self.n_joints) + (self.friction is not None)

    def stacked_regressors(self, motion: Motion, t: np.ndarray) -> np.ndarray:
        """Return ``[N_x1(t) | N_x2(t)]`` of eq. (19), side by side, at primitive times ``t``.

        Eq. (19) reads ``tau_x = [N_x1 | N_x2] [p; ∫_0^t p]``; one array keeps the composition's
        inner loop contiguous.

        Parameters
        ----------
        motion : Motion
            The motion ``x``.
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        numpy.ndarray, shape (N, n_joints, 2 n_unknowns)
        """
        raise NotImplementedError

    def regressors(self, motion: Motion, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``N_x1(t)`` and ``N_x2(t)`` of eq. (19) for ``motion`` at primitive times ``t``.

        Parameters
        ----------
        motion : Motion
            The motion ``x``.
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        n1, n2 : numpy.ndarray, shape (N, n_joints, n_unknowns)
        """
        both = self.stacked_regressors(motion, t)
        return both[:, :, : self.n_unknowns], both[:, :, self.n_unknowns :]

    def fused_eq27(
        self, motion: Motion, real: np.ndarray, *, grid_t: np.ndarray, series, condition
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Eq. (27) for ``motion`` in one compiled pass, where the structure has one.

        :func:`bmc.compose.compose` calls it first and, on ``None`` (the default: no fused pass
        for this structure, primitive or time scale), inverts the time scale, builds
        :meth:`stacked_regressors` and interpolates the p-table itself. A fused pass must give
        the same values to rounding.

        Parameters
        ----------
        motion : Motion
            The target, already checked to be of the class.
        real : numpy.ndarray, shape (M,)
            Its real-time grid, s, increasing, on ``[0, r(T)]``.
        grid_t : numpy.ndarray, shape (K,)
            The p-table's primitive-time grid, s, uniform.
        series : numpy.ndarray, shape (K, 2 n_unknowns)
            ``[p, ∫p]`` on the grid.
        condition : numpy.ndarray, shape (K,)
            ``cond B`` on the grid.

        Returns
        -------
        (primitive_time, tau, condition) or None
            Shapes (M,), (M, n_joints) and (M,): the primitive time (s), the torque (N·m) and
            the condition number interpolated as :func:`bmc.numerics.interp.stencil` does.
        """
        return None

    def shapes(self, primitive, t: np.ndarray) -> np.ndarray | None:
        """The known time profile of each entry of ``p(t)``, when the structure has one.

        Eq. (22) writes every entry of ``p`` as an unknown constant times a known function of the
        primitive (``a11 η̈``, ``a η̇²``, ``rho1 sgn η̇``, …). Robust composition
        (:mod:`bmc.robust`) regularises ``p(t)`` toward that form. Structures without such a form
        return ``None``.

        Parameters
        ----------
        primitive : Primitive
            The shared primitive.
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        numpy.ndarray, shape (N, n_unknowns), or None
        """
        return None

    def check_motion(self, motion: Motion, role: str) -> None:
        """Raise :class:`~bmc.errors.OutsideClassError` if ``motion`` is outside the class.

        Parameters
        ----------
        motion : Motion
            A basis motion or a target.
        role : str
            ``"basis motion 'a'"``, ``"target"``…, for the message.
        """
        raise NotImplementedError
