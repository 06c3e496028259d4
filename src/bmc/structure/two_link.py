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
from bmc.numerics.poly import horner_at
from bmc.structure.base import Structure
from bmc.structure.friction import FrictionDictionary, check_friction

__all__ = ["PaperTwoLink"]

# Columns of [N_x1 | N_x2] that can be non-zero: eq. (20)'s eight and eq. (21)'s inertial three.
_USED_COLUMNS = 11

# Samples per block of the fused pass: the time scale is inverted a block at a time (vectorised
# Newton steps), from a Taylor step off the previous block; its values stay in the L1 cache.
_BLOCK = 32

# The columns of rows 0 and 1 of [N_x1 | N_x2] that can be non-zero, in _entries' order.
_ROW0 = (0, 1, 2, 3, 4, 6, 8, 9, 10)
_ROW1 = (1, 2, 3, 5, 7, 9, 10)


# Cody-Waite split of pi/2 (fdlibm's): the first two parts have 33 significant bits, so that
# j * part is exact for the few quadrants of a joint angle and each subtraction loses nothing.
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_TWO_OVER_PI = 6.36619772367581382433e-01


@njit(cache=True)
def _sincos(x):  # pragma: no cover - compiled
    """``cos x`` and ``sin x`` for a joint angle ``|x| < 1e5`` rad, within ~1 ulp of libm's.

    numba's ``np.cos``/``np.sin`` call libm one value at a time (no SVML here), which keeps a
    loop over samples scalar; this pass is arithmetic and selects only, so the loop vectorises.
    fdlibm's kernels: minimax polynomials on ``[-pi/4, pi/4]`` after reduction by quadrant.
    """
    j = np.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - j * _PIO2_1) - j * _PIO2_2) - j * _PIO2_3
    z = r * r
    sin_r = r + r * z * (
        -1.66666666666666324348e-01
        + z
        * (
            8.33333333332248946124e-03
            + z
            * (
                -1.98412698298579493134e-04
                + z
                * (
                    2.75573137070700676789e-06
                    + z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)
                )
            )
        )
    )
    cos_r = (1.0 - 0.5 * z) + z * z * (
        4.16666666666666019037e-02
        + z
        * (
            -1.38888888888741095749e-03
            + z
            * (
                2.48015872894767294178e-05
                + z
                * (
                    -2.75573143513906633035e-07
                    + z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)
                )
            )
        )
    )
    # Quadrant q = j mod 4: (cos, sin) is (c, s), (-s, c), (-c, -s) or (s, -c).
    q = np.int64(j) & 3
    odd = (q & 1) == 1
    cos_sign = 1.0 - 2.0 * ((q + 1) >> 1 & 1)
    sin_sign = 1.0 - 2.0 * (q >> 1)
    return cos_sign * (sin_r if odd else cos_r), sin_sign * (cos_r if odd else sin_r)


@njit(cache=True)
def _entries(sm, sn, sign_m, sign_n, c2, s2, alpha, beta):  # pragma: no cover - compiled
    """The non-zero entries of ``[N_x1 | N_x2]`` at one instant: the one copy of eqs. (20), (21).

    ``sign_m, sign_n`` are ``sgn m, sgn n``: eq. (20)'s ``sgn(m alpha)`` and ``sgn(n alpha)``, as
    ``alpha = 1 / (dr/dt) > 0`` by condition (9)(iii); taken once per motion, they keep the
    per-sample work free of branches. Returns row 0's columns 0, 1, 2, 3, 4, 6, 8, 9, 10 and row
    1's columns 1, 2, 3, 5, 7, 9, 10 (the others are zero whatever the instant).
    """
    a2 = alpha * alpha
    # eq. (20)
    e00 = sm * a2
    e01 = (2.0 * sm + sn) * a2 * c2
    e02 = sn * a2
    e03 = -(2.0 * sm * sn + sn * sn) * a2 * s2
    e11 = sm * a2 * c2
    e12 = (sm + sn) * a2
    e13 = sm * sm * a2 * s2
    # eq. (21), columns 8-10: -alpha³ beta times eq. (20)'s inertial columns without alpha².
    k = -alpha * beta
    return (
        (e00, e01, e02, e03, sm * alpha, sign_m, k * e00, k * e01, k * e02),
        (e11, e12, e13, sn * alpha, sign_n, k * e11, k * e12),
    )


@njit(cache=True)
def stacked_entries(sm, sn, q2, alpha, beta):  # pragma: no cover - compiled
    """``[N_x1 | N_x2]`` of eqs. (20), (21) at each instant, shape ``(N, 2, 16)``.

    Parameters
    ----------
    sm, sn : float
        The motion's scales ``m, n``.
    q2 : numpy.ndarray, shape (N,)
        Joint 2's angle, rad.
    alpha, beta : numpy.ndarray, shape (N,)
        Eq. (16)'s ``alpha > 0`` and ``beta``.

    Returns
    -------
    numpy.ndarray, shape (N, 2, 16)
    """
    out = np.zeros((q2.size, 2, 16))
    sign_m, sign_n = np.sign(sm), np.sign(sn)
    for i in range(q2.size):
        row0, row1 = _entries(
            sm, sn, sign_m, sign_n, np.cos(q2[i]), np.sin(q2[i]), alpha[i], beta[i]
        )
        for u in range(9):
            out[i, 0, _ROW0[u]] = row0[u]
        for u in range(7):
            out[i, 1, _ROW1[u]] = row1[u]
    return out


# Reassociation and FMA contraction only: the values are finite (the p-table is checked), so
# no NaN or infinity semantics are given up; rounding differs from the array path at 1e-16.
@njit(cache=True, fastmath={"reassoc", "contract", "nsz"})
def _apply_block(first, weight, entry, series, condition, n, tau, cond):  # pragma: no cover
    """Eq. (27) at a block's samples from their stencils and regressor entries (struct of arrays).

    The eleven columns are interpolated into scalars, not an array: numba leaves LLVM's SLP
    vectoriser off, and a store-and-reload per column costs more than the arithmetic.
    """
    for i in range(n):
        r = first[i]
        w0, w1, w2, w3 = weight[0, i], weight[1, i], weight[2, i], weight[3, i]
        s0, s1, s2, s3 = series[r], series[r + 1], series[r + 2], series[r + 3]
        v0 = w0 * s0[0] + w1 * s1[0] + w2 * s2[0] + w3 * s3[0]
        v1 = w0 * s0[1] + w1 * s1[1] + w2 * s2[1] + w3 * s3[1]
        v2 = w0 * s0[2] + w1 * s1[2] + w2 * s2[2] + w3 * s3[2]
        v3 = w0 * s0[3] + w1 * s1[3] + w2 * s2[3] + w3 * s3[3]
        v4 = w0 * s0[4] + w1 * s1[4] + w2 * s2[4] + w3 * s3[4]
        v5 = w0 * s0[5] + w1 * s1[5] + w2 * s2[5] + w3 * s3[5]
        v6 = w0 * s0[6] + w1 * s1[6] + w2 * s2[6] + w3 * s3[6]
        v7 = w0 * s0[7] + w1 * s1[7] + w2 * s2[7] + w3 * s3[7]
        v8 = w0 * s0[8] + w1 * s1[8] + w2 * s2[8] + w3 * s3[8]
        v9 = w0 * s0[9] + w1 * s1[9] + w2 * s2[9] + w3 * s3[9]
        v10 = w0 * s0[10] + w1 * s1[10] + w2 * s2[10] + w3 * s3[10]
        # Columns _ROW0 and _ROW1, written out.
        e = entry[:, i]
        tau[i, 0] = (
            e[0] * v0
            + e[1] * v1
            + e[2] * v2
            + e[3] * v3
            + e[4] * v4
            + e[5] * v6
            + e[6] * v8
            + e[7] * v9
            + e[8] * v10
        )
        tau[i, 1] = (
            e[9] * v1 + e[10] * v2 + e[11] * v3 + e[12] * v5 + e[13] * v7 + e[14] * v9 + e[15] * v10
        )
        cond[i] = (
            w0 * condition[r]
            + w1 * condition[r + 1]
            + w2 * condition[r + 2]
            + w3 * condition[r + 3]
        )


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
    sign_m, sign_n = np.sign(sm), np.sign(sn)
    m = real.size
    prim = np.empty(m)
    tau = np.empty((m, 2))
    cond = np.empty(m)
    # The block's samples, struct of arrays: stencils and regressor entries.
    first = np.empty(_BLOCK, dtype=np.int64)
    weight = np.empty((4, _BLOCK))
    entry = np.empty((16, _BLOCK))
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
        ok = refine_inverse(coefficients, block_real, block_t, end, big_t)
        converged = converged and ok
        # Everything of a sample but the table's values: branch-free, one vectorised pass.
        for i in range(n):
            t = block_t[i]
            dr, ddr = horner_at(coefficients, t)[1:]
            c2, s2 = _sincos(sn * quintic_at(phi, big_t, t)[0] + start2)
            row0, row1 = _entries(sm, sn, sign_m, sign_n, c2, s2, 1.0 / dr, ddr)
            for u in range(9):
                entry[u, i] = row0[u]
            for u in range(7):
                entry[9 + u, i] = row1[u]
            f, w0, w1, w2, w3 = uniform_stencil_at(first_sample, last_sample, inverse_step, size, t)
            first[i] = f
            weight[0, i] = w0
            weight[1, i] = w1
            weight[2, i] = w2
            weight[3, i] = w3
        anchor_real, anchor_t = block_real[n - 1], block_t[n - 1]
        anchor_dr, anchor_ddr = horner_at(coefficients, anchor_t)[1:]
        _apply_block(first, weight, entry, series, condition, n, tau[b : b + n], cond[b : b + n])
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
            # A tuple: the time scale's degree is compiled in (see refine_inverse).
            ((m, n, motion.start[1]), tuple(coefficients.tolist())),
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
