"""The paper's two-joint horizontal structure: ``N_x1`` of eq. (20) and ``N_x2`` of eq. (21).

With eq. (17)'s typo mended (the Coriolis terms carry ``eta_x'^2``), the unknown series is
eq. (22): ``p = [a11 η̈, a η̈, a22 η̈, a η̇², d1 η̇, d2 η̇, rho1 sgn η̇, rho2 sgn η̇]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmc.errors import BmcError, OutsideClassError
from bmc.motion.motion import Motion
from bmc.motion.primitive import Quintic, quintic_at
from bmc.motion.time_scale import INVERSE_FAILURE, refine_inverse
from bmc.numerics.compiled import njit
from bmc.numerics.interp import uniform_stencil_at
from bmc.numerics.poly import horner_at, horner_into
from bmc.structure.base import Structure
from bmc.structure.friction import FrictionDictionary, check_friction

__all__ = ["PaperTwoLink"]

# Columns of [N_x1 | N_x2] that can be non-zero: eq. (20)'s eight and eq. (21)'s inertial three.
_USED_COLUMNS = 11

# Samples per block of the fused pass: the time scale is inverted a block at a time (vectorised
# Newton steps), from a Taylor step off the previous block; its values stay in the L1 cache.
_BLOCK = 32


@njit(cache=True)
def _regressor_row(sm, sn, q2, alpha, beta, out):  # pragma: no cover - compiled
    """Write the non-zero entries of ``[N_x1 | N_x2]`` at one instant into ``out`` (2, 16).

    The one copy of eqs. (20) and (21): the array path and the fused composition call it. The
    entries it does not write are zero, whatever the instant.
    """
    c2, s2 = np.cos(q2), np.sin(q2)
    a2 = alpha * alpha
    # eq. (20)
    out[0, 0] = sm * a2
    out[0, 1] = (2.0 * sm + sn) * a2 * c2
    out[0, 2] = sn * a2
    out[0, 3] = -(2.0 * sm * sn + sn * sn) * a2 * s2
    out[0, 4] = sm * alpha
    out[0, 6] = np.sign(sm * alpha)
    out[1, 1] = sm * a2 * c2
    out[1, 2] = (sm + sn) * a2
    out[1, 3] = sm * sm * a2 * s2
    out[1, 5] = sn * alpha
    out[1, 7] = np.sign(sn * alpha)
    # eq. (21), columns 8-10: -alpha³ beta times eq. (20)'s inertial columns without alpha².
    k = -alpha * beta
    for j in range(2):
        for u in range(3):
            out[j, 8 + u] = k * out[j, u]


@njit(cache=True)
def stacked_entries(sm, sn, q2, alpha, beta):  # pragma: no cover - compiled
    out = np.zeros((q2.size, 2, 16))
    for i in range(q2.size):
        _regressor_row(sm, sn, q2[i], alpha[i], beta[i], out[i])
    return out


@njit(cache=True, error_model="numpy")
def _fused(shape, motion, real, grid, series, condition):  # pragma: no cover - compiled
    """Eq. (27) for one target in one pass over its samples; see ``PaperTwoLink.fused_eq27``.

    ``shape`` is the quintic's ``(phi, T)``, ``motion`` the scales and start of joint 2 with the
    time scale's coefficients, ``grid`` the p-table's ``(t_0, t_K-1, (K-1) / (t_K-1 - t_0))``.
    """
    phi, big_t = shape
    (sm, sn, start2), coefficients = motion
    first_sample, last_sample, inverse_step = grid
    size = series.shape[0]
    end = horner_at(coefficients, big_t)[0]
    m = real.size
    prim = np.empty(m)
    tau = np.empty((m, 2))
    cond = np.empty(m)
    row = np.zeros((2, 16))
    value = np.empty(_USED_COLUMNS)
    work = np.empty((4, _BLOCK))
    rate = np.empty((2, _BLOCK))
    converged = True
    # The previous block's last sample: its real and primitive times, dr/dt and d²r/dt² there.
    anchor_real, anchor_t = 0.0, 0.0
    anchor_dr, anchor_ddr = horner_at(coefficients, 0.0)[1:]
    for b in range(0, m, _BLOCK):
        n = min(_BLOCK, m - b)
        block_real, block_t = real[b : b + n], prim[b : b + n]
        # Newton starts from the second-order Taylor step of r's inverse from the anchor:
        # at 1 kHz, within ~1e-5 s of the root, so that two vectorised steps converge.
        for i in range(n):
            move = (block_real[i] - anchor_real) / anchor_dr
            block_t[i] = anchor_t + move - 0.5 * anchor_ddr * move * move / anchor_dr
        ok = refine_inverse(coefficients, block_real, block_t, end, big_t, work)
        converged = converged and ok
        horner_into(coefficients, block_t, work[0], rate[0], rate[1])
        anchor_real, anchor_t = block_real[n - 1], block_t[n - 1]
        anchor_dr, anchor_ddr = rate[0, n - 1], rate[1, n - 1]
        for i in range(n):
            t = block_t[i]
            q2 = sn * quintic_at(phi, big_t, t)[0] + start2
            _regressor_row(sm, sn, q2, 1.0 / rate[0, i], rate[1, i], row)
            r, w0, w1, w2, w3 = uniform_stencil_at(first_sample, last_sample, inverse_step, size, t)
            for c in range(_USED_COLUMNS):
                value[c] = (
                    w0 * series[r, c]
                    + w1 * series[r + 1, c]
                    + w2 * series[r + 2, c]
                    + w3 * series[r + 3, c]
                )
            for j in range(2):
                acc = 0.0
                for c in range(_USED_COLUMNS):
                    acc += row[j, c] * value[c]
                tau[b + i, j] = acc
            cond[b + i] = (
                w0 * condition[r]
                + w1 * condition[r + 1]
                + w2 * condition[r + 2]
                + w3 * condition[r + 3]
            )
    return prim, tau, cond, converged


@dataclass(frozen=True)
class PaperTwoLink(Structure):
    """Eqs. (20)–(22): two joints in a horizontal plane, ``H`` of eq. (4), viscous and Coulomb.

    Any motion of the paper's class with two joints is in its class.

    Parameters
    ----------
    friction : FrictionDictionary, optional
        Friction columns beyond eq. (5)'s viscous and Coulomb terms
        (:mod:`bmc.structure.friction`); none by default, the paper's structure.
    """

    friction: FrictionDictionary | None = None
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

    def __post_init__(self) -> None:
        check_friction("PaperTwoLink", self.friction)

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
        return stacked_entries(float(m), float(n), q2, alpha, beta)

    def fused_eq27(
        self, motion: Motion, real: np.ndarray, *, grid_t: np.ndarray, series, condition
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Eq. (27) in one compiled pass: a quintic primitive and a polynomial time scale.

        Per sample it inverts the time scale, builds eqs. (20)–(21)'s non-zero entries and
        applies them to the p-table's series interpolated there; the ``(M, 2, 16)`` regressor
        array of :meth:`stacked_regressors` is never made. See :meth:`Structure.fused_eq27`.

        Parameters
        ----------
        motion : Motion
            The target, checked to be of the class.
        real : numpy.ndarray, shape (M,)
            Its real-time grid, s, increasing, on ``[0, r(T)]``.
        grid_t : numpy.ndarray, shape (K,)
            The p-table's uniform primitive-time grid, s.
        series : numpy.ndarray, shape (K, 16)
            ``[p, ∫p]`` on the grid.
        condition : numpy.ndarray, shape (K,)
            ``cond B`` on the grid.

        Returns
        -------
        (primitive_time, tau, condition) or None
            ``None`` for other primitives and time scales.
        """
        coefficients = motion.time_scale.polynomial_coefficients
        primitive = motion.primitive
        if coefficients is None or not isinstance(primitive, Quintic):
            return None
        m, n = motion.scales
        first, last = grid_t[0], grid_t[-1]
        prim, tau, cond, converged = _fused(
            (primitive.amplitude, primitive.duration),
            ((m, n, motion.start[1]), coefficients),
            real,
            (first, last, (grid_t.size - 1) / (last - first)),
            series,
            condition,
        )
        if not converged:
            raise BmcError(INVERSE_FAILURE)
        return prim, tau, cond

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
