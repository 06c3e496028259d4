"""Robust composition of learned, noisy basis torques (beyond the paper).

The plain solve of eq. (26) treats every instant on its own, and with ``cond B(t)`` in the
thousands it turns the small errors of learned torques (the Q-filter's rounding of the Coulomb
step where the arm starts and stops, the residue of learning, noise) into composed-torque errors
many times larger. The paper names filtering of basis torques as the open problem. Here ``p(t)``
on the whole primitive grid is the minimiser of

``Σ_t w_t² |W (B(t) p(t) − tau_BM(t))|² + λ² Σ_t |(p(t) − Φ(t) c) / s|²``

- ``Φ(t) c`` is eq. (22)'s own form of ``p``: a known profile per entry (``η̈``, ``η̇²``, ``η̇``,
  ``sgn η̇``) times a constant, with ``c`` fitted by weighted least squares to the same basis
  torques; ``s`` is each entry's physical size (``|c_u| max |Φ_u|``), so ``λ`` is in N·m.
- ``W`` weighs each basis torque by the inverse of its estimated error (``BasisMotion.tau_error``)
  when asked (``weigh_rows``): weighted least squares for a basis of any size.
- ``w_t`` fades the instants where the primitive is near rest (speed below ``rest_speed`` of its
  peak): there the learned torques carry the rounded Coulomb step and ``p`` falls back on its
  eq. (22) form, whose Coulomb entries are the step ``rho sgn η̇`` itself. This is the treatment of
  the friction step where the arm starts and stops.
- ``λ`` is chosen from the data by leave-one-motion-out cross-validation: each basis motion in
  turn is composed from the others and compared with its own recorded torque.

``λ → 0`` (with ``w = 1``) is the plain eq. (26); ``λ → ∞`` is eq. (22) with fitted constants.

With friction columns (:mod:`bmc.structure.friction`), their constants ``θ`` join ``c`` in the
same weighted fit, and ``p`` is solved for the torques less ``F θ``. The fit uses every row,
not only the rows beyond ``p(t)``'s unknowns as the plain solve must
(:func:`bmc.basis.fit_friction`), and does not fade the near-rest instants, where friction
shows: on the demo's learned ``friction`` basis this cut the composed velocity error of every
Table II case 2.8–8.1-fold against the projection's constants (the condition has no noise
or drift: every seed gives these figures).
Optionally the basis torques are low-pass filtered (zero-phase) first.

The table's error model (:class:`~bmc.compose.ErrorModel`) carries what
:func:`bmc.uncertainty.band` needs beyond the row errors: the part of the leave-one-motion-out
residuals that the row errors do not explain (``model_error``), and ``p``'s misfit to eq. (22)'s
form (``form_misfit``), the one evidence of a structure error in ``∫p``, which no basis motion of
a linear time scale samples.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from bmc.basis import (
    DEFAULT_GRID_SAMPLES,
    MAX_CONDITION,
    BasisSet,
    ErrorModel,
    basis_system,
    check_conditioning,
    friction_system,
    row_errors,
)
from bmc.compose import PTable
from bmc.errors import BmcError, DegenerateBasisError
from bmc.numerics.blas import by_instants, parallel_map
from bmc.numerics.filtering import zero_phase_lowpass
from bmc.parallel import thread_cores
from bmc.validation import finite_array, integer, set_fields

__all__ = [
    "INCONSISTENT_LEVEL",
    "RobustSettings",
    "RobustTable",
    "inconsistent_motion",
    "relative_cv_error",
    "robust_p_table",
]

#: Leave-one-motion-out error, relative to the RMS of the basis torques, above which a basis
#: is inconsistent (a motion's torque the others cannot explain): 10 %. Measured on the demo's
#: 18 learned bases at seeds 0-4 (90 bases, structure errors included): at most 9.2 %
#: (``realistic``'s designed basis, 8.8-9.2 %), the others at most 6.3 %. One motion's torque
#: scaled by 1.2 raises it to 12.1-16.7 % (three bases at five seeds), by 2 to 41-55 % and by
#: 10 to 96-155 % (nine bases, seed 0). The gap around 10 % is narrow at the low end.
INCONSISTENT_LEVEL = 0.1

# Size of B (bytes) from which a robust table is solved on threads (bmc.numerics.blas).
_THREADED_BYTES = 16 << 20

# Bytes of a motion's weighted rows factored at once by _fit_factors: ~2,400 rows of 108
# columns (measured on 14,007 x 108 rows, one thread: chunks of 1,000-2,000 rows 0.031 s, of
# 4,000 0.041-0.046 s, the whole 0.065 s).
_QR_CHUNK_BYTES = 2 << 20


@dataclass(frozen=True)
class RobustSettings:
    """How robust composition regularises, weighs and chooses its weight.

    Parameters
    ----------
    weights : sequence of float
        Candidate regularisation weights ``λ``, N·m, all > 0; cross-validation picks one.
    rest_speed : float
        Fraction of the primitive's peak speed below which instants fade (``w_t = speed /
        rest_speed``), in [0, 1). Default 0.1: the Q-filter's rounding of the Coulomb step spans
        the first and last ~5 % of a basis motion, where the quintic's speed is below ~10 % of
        its peak. 0 turns the fading off.
    prefilter_hz : float or None
        Zero-phase low-pass of every basis torque before composition, Hz; ``None`` for none.
    weigh_rows : bool
        Weigh each basis torque row by the inverse of its ``tau_error`` (weighted least
        squares). Off by default: the learning law's estimate of a learned torque's error is
        rough, and on the demo's stribeck condition weighing by it doubled the worst case's
        error; turn it on when the errors are known (e.g. from repeated trials).
    max_condition : float
        Largest ``cond B(t)`` accepted, as for the plain solve (:data:`bmc.compose.MAX_CONDITION`).
    samples : int
        Samples of the primitive grid of the table.
    cv_samples : int
        Samples of the (coarser) grid cross-validation runs on.
    """

    weights: tuple[float, ...] = tuple(np.logspace(-3.0, 3.0, 13))
    rest_speed: float = 0.1
    prefilter_hz: float | None = None
    weigh_rows: bool = False
    max_condition: float = MAX_CONDITION
    samples: int = DEFAULT_GRID_SAMPLES
    cv_samples: int = 401

    def __post_init__(self) -> None:
        w = finite_array("RobustSettings.weights", self.weights, (None,))
        if w.size < 1 or np.any(w <= 0):
            raise BmcError(f"RobustSettings.weights: expected one or more values > 0, got {w}")
        set_fields(self, weights=tuple(float(x) for x in w))
        if not (0.0 <= self.rest_speed < 1.0):
            raise BmcError(
                f"RobustSettings.rest_speed: expected a value in [0, 1), got {self.rest_speed!r}"
            )
        if self.prefilter_hz is not None and not self.prefilter_hz > 0:
            raise BmcError(
                "RobustSettings.prefilter_hz: expected a cutoff > 0 Hz or None, "
                f"got {self.prefilter_hz!r}"
            )
        for name in ("samples", "cv_samples"):
            value = integer(f"RobustSettings.{name}", getattr(self, name), low=11)
            set_fields(self, **{name: value})


@dataclass(frozen=True, eq=False)
class RobustTable:
    """A robust p-table and how it was chosen.

    Parameters
    ----------
    table : PTable
        The p-table; :func:`bmc.compose.compose` composes from it as from a plain one.
    weight : float
        The chosen ``λ``, N·m.
    weights : numpy.ndarray, shape (K,)
        The candidates.
    cv_error : numpy.ndarray, shape (K,)
        Leave-one-motion-out RMS error of each candidate, N·m (weighted as the fit).
    motion_cv_error : numpy.ndarray, shape (n_motions,)
        At the chosen weight, each basis motion's RMS error when composed from the others, N·m
        (weighted as the fit): a motion whose torque the others cannot explain stands out.
    coefficients : numpy.ndarray, shape (n_unknowns,)
        ``c``: eq. (22)'s constants fitted to the basis torques.
    scale : numpy.ndarray, shape (n_unknowns,)
        ``s``: each entry's physical size.
    """

    table: PTable
    weight: float
    weights: np.ndarray
    cv_error: np.ndarray
    motion_cv_error: np.ndarray
    coefficients: np.ndarray
    scale: np.ndarray

    @property
    def edge(self) -> str:
        """Whether cross-validation chose an end of the candidate weights, in words.

        Returns
        -------
        str
            ``"top"``: the largest weight, so ``p`` is (nearly) eq. (22)'s form with the fitted
            constants, a parametric fit; ``"bottom"``: the smallest, nearly the plain eq. (26);
            ``""`` otherwise.
        """
        if self.weight >= np.max(self.weights):
            return "top"
        return "bottom" if self.weight <= np.min(self.weights) else ""


def _fading(basis: BasisSet, t: np.ndarray, rest_speed: float) -> np.ndarray:
    speed = np.abs(basis.primitive.derivatives(t)[1])
    speed /= speed.max()
    return np.ones_like(speed) if rest_speed == 0 else np.minimum(speed / rest_speed, 1.0)


def _row_weights(sigma: np.ndarray) -> np.ndarray:
    # Rows of unknown error (0) weigh as the typical known one; with none known, all weigh 1.
    known = sigma[sigma > 0]
    if known.size == 0:
        return np.ones_like(sigma)
    sigma = np.where(sigma > 0, sigma, np.median(known))
    return sigma.mean() / sigma


def _fit_factors(b, y, shapes, w, nj, f=None, *, workers=1):
    """Each basis motion's share of :func:`_fit`'s least squares, reduced to a square factor.

    The weighted design rows of motion ``i`` (all instants) and its right-hand side, ``[A_i |
    y_i]``, are replaced by the ``R`` of their QR factorisation: ``Q`` is orthogonal, so any
    stack of these factors poses the same least-squares problem as the stack of the motions'
    rows, on ``k + 1`` rows per motion instead of ``n_instants n_joints``. Leaving one motion out
    is then a solve on the others' factors (measured on an 18-motion UR5 basis, cold
    ``bmc compose`` on the loaded 2-core machine: 5.7 s of ``lstsq`` became ~1.8 s of QR).
    Returns ``(factors, n_rows)``: shape (n_motions, k + 1, k + 1), and the rows the unreduced
    problem has (for its ``rcond``).

    With friction columns ``f``, every instant weighs 1 (see :func:`_fit`).
    """
    if f is not None:
        w = np.ones_like(w)
    n, rows, k = b.shape
    k1 = k + 1 + (0 if f is None else f.shape[2])

    # ~2 MB of rows a chunk: a tall QR runs ~2x faster on chunks that stay in cache, each
    # reduced to its R and the R's stacked and reduced again (the same least-squares problem,
    # to rounding). A small table is one chunk, factored as a whole.
    per = max(1, (_QR_CHUNK_BYTES // (8 * k1)) // nj)

    def reduced(block: np.ndarray) -> np.ndarray:
        # Fewer rows than columns (a grid of few instants): the rows are their own factor.
        return np.linalg.qr(block, mode="r") if block.shape[0] >= k1 else block

    def factor(i):
        sl = slice(i * nj, (i + 1) * nj)
        parts = []
        for start in range(0, n, per):
            at = slice(start, start + per)
            wi = w[at, None, None]
            columns = [(b[at, sl] * shapes[at, None, :]) * wi]
            if f is not None:
                columns.append(f[at, sl] * wi)
            columns.append((y[at, sl] * w[at, None])[:, :, None])
            parts.append(reduced(np.concatenate(columns, axis=2).reshape(-1, k1)))
        return parts[0] if len(parts) == 1 else reduced(np.vstack(parts))

    # One motion at a time (building all motions' at once costs two more copies of B, ~150 MB
    # for a six-joint arm's table), on ``workers`` threads.
    factors = parallel_map(factor, range(rows // nj), workers=workers)
    width = max(r.shape[0] for r in factors)  # zero rows change no least-squares problem
    return np.stack([np.pad(r, ((0, width - r.shape[0]), (0, 0))) for r in factors]), n * rows


def _fit(factors, keep, n_unknowns, n_rows, friction=False):
    """``c`` of eq. (22) by weighted least squares over all instants, on the kept motions.

    ``factors`` are :func:`_fit_factors`'; ``keep`` the motions whose rows enter. With friction
    columns their constants ``θ`` are fitted with ``c`` in the same least squares, every instant
    weighing 1: the near-rest instants that ``w`` fades are where the friction functions differ
    from the Coulomb step, the information ``θ`` needs. Returns ``(c, θ)`` (``θ`` ``None``
    without friction columns).
    """
    stacked = factors[keep].reshape(-1, factors.shape[2])
    a, rhs = stacked[:, :-1], stacked[:, -1]
    if not friction:
        # The cut-off lstsq's default gives the unreduced problem (eps times its larger size).
        rcond = np.finfo(float).eps * max(n_rows, a.shape[1])
        c, *_ = np.linalg.lstsq(a, rhs, rcond=rcond)
        return c, None
    # 1e-10: the friction functions overlap (bmc.basis.fit_friction); what they cannot tell
    # apart gets the minimum norm.
    both, *_ = np.linalg.lstsq(a, rhs, rcond=1e-10)
    return both[:n_unknowns], both[n_unknowns:]


def _normal(b, y, w, rows):
    """The weighted normal equations of the given rows at every instant: ``(BᵀB, Bᵀy, B)``.

    They do not depend on the regularisation weight: computed once for all candidate weights.
    """
    bw = np.take(b, rows, axis=1)  # a copy, weighted in place: one B-sized array, not two
    bw *= w[:, None, None]
    bt = np.swapaxes(bw, 1, 2)
    # Batched matrix products, not einsum: einsum does not use BLAS here, ~10x slower for the
    # ~100 x 90 matrices of a six-joint arm.
    return bt @ bw, (bt @ (y[:, rows] * w[:, None])[:, :, None])[:, :, 0], bw


def _normal_without(whole, b, y, w, held):
    """:func:`_normal` of every row but ``held``: the whole one's less the held rows' share.

    ``whole`` is ``_normal`` of every row. Only the Gram matrix and ``Bᵀy`` (no ``B``): what
    cross-validation solves with.
    """
    gram, bty, _ = _normal(b, y, w, held)
    return whole[0] - gram, whole[1] - bty, None


def _ridge(normal, shapes, w, c, scale, weight, sensitivities=False):
    """The per-instant minimiser of the objective (module note) for a fixed ``c``.

    ``normal`` is :func:`_normal`'s. With ``sensitivities``, also ``∂p/∂y`` (of the weighted
    rows) and ``∂p/∂c``.
    """
    gram, bty, bw = normal
    d = (weight / scale) ** 2
    lhs = gram + np.diag(d)[None]
    rhs = bty + d * shapes * c
    p = np.linalg.solve(lhs, rhs[..., None])[..., 0]
    if not sensitivities:
        return p
    inv = np.linalg.inv(lhs)
    dp_dy = inv @ np.swapaxes(bw, 1, 2)
    dp_dy *= w[:, None, None]
    dp_dc = inv * (d * shapes)[:, None, :]
    return p, dp_dy, dp_dc


def _ridge_path(normal, shapes, c, scale, weights):
    """:func:`_ridge`'s ``p`` for every weight, from one eigendecomposition per instant.

    With ``S = diag(scale)`` the system is ``S⁻¹ (S G S + λ² I) S⁻¹ p = Bᵀy + λ² S⁻² Φc``: with
    ``S G S = V Λ Vᵀ``, ``p = S V (Vᵀ S Bᵀy + λ² Vᵀ S⁻¹ Φc) / (Λ + λ²)``, a product per weight.
    One symmetric eigendecomposition costs ~8 LU solves; cross-validation's 13 weights cost 13
    (measured on an 18-motion UR5 basis: 12.4 s of solves became 3.3 s). ``normal`` is
    :func:`_normal`'s; yields ``p`` per weight, in order.
    """
    gram, bty, _ = normal
    lam, v = np.linalg.eigh(gram * scale[None, :, None] * scale[None, None, :])
    vt = np.swapaxes(v, 1, 2)
    alpha = (vt @ (scale * bty)[..., None])[..., 0]
    beta = (vt @ (shapes * (c / scale))[..., None])[..., 0]
    for weight in weights:
        l2 = weight**2
        yield scale * (v @ ((alpha + l2 * beta) / (lam + l2))[..., None])[..., 0]


def _system(basis: BasisSet, samples: int, settings: RobustSettings, system=None, *, workers=1):
    """The grid, weighted ``B``, ``y``, ``F``, the profiles and the fading; ``system`` is
    :func:`bmc.basis.basis_system` on that grid when already computed."""
    t = np.linspace(0.0, basis.primitive.duration, samples)
    b, y = basis_system(basis, t, workers=workers) if system is None else system
    f = None if basis.structure.friction is None else friction_system(basis, t)
    shapes = basis.structure.shapes(basis.primitive, t)
    sigma = row_errors(basis)
    rw = np.repeat(_row_weights(sigma if settings.weigh_rows else 0 * sigma)[None], t.size, axis=0)
    fading = _fading(basis, t, settings.rest_speed)
    if np.all(rw == 1.0):  # rows unweighted (the default): no copy of B (~150 MB for six joints)
        return t, b, y, f, shapes, fading
    if f is not None:
        f = f * rw[:, :, None]
    return t, b * rw[:, :, None], y * rw, f, shapes, fading


def _coefficient_covariance(b, shapes, w, rw, sigma, *, workers=1):
    """Covariance of the fitted ``c`` for independent errors ``sigma`` on every row and instant.

    The two Gram matrices are summed over chunks of instants (:func:`by_instants`): one chunk,
    and the same products, for a small table.
    """

    def grams(b, shapes, w):
        a = b * shapes[:, None, :]  # rows already carry rw
        a *= w[:, None, None]
        a = a.reshape(-1, a.shape[2])
        # y enters the fit as w rw y: a row's error sigma becomes w rw sigma.
        scale = (np.repeat(w[:, None], rw.size, axis=1) * (rw * sigma)[None]).ravel()
        return (a.T @ a)[None], ((a * scale[:, None] ** 2).T @ a)[None]

    gram, middle = (g.sum(axis=0) for g in by_instants(grams, b, shapes, w, workers=workers))
    gram_inv = np.linalg.pinv(gram)
    return gram_inv @ middle @ gram_inv


def _smooth(x: np.ndarray, width: int) -> np.ndarray:
    kernel = np.ones(width) / width
    pad = np.pad(x, ((width // 2, width - 1 - width // 2), (0, 0)), mode="edge")
    return np.stack([np.convolve(pad[:, j], kernel, mode="valid") for j in range(x.shape[1])], 1)


def _unexplained(residuals: np.ndarray, sigma: np.ndarray, nj: int) -> np.ndarray:
    """RMS of the leave-one-motion-out residuals that the row errors do not explain, per joint.

    ``residuals`` (K, n_rows), N·m, are pooled over motions per joint and smoothed over ~2 % of
    ``T`` (one instant's residual is one sample of a variance): ``s(t)``. A row's error is known
    only as its RMS ``σ`` over the motion (``tau_error``), not its profile in time. Spread evenly
    (white noise) it explains ``σ²`` of ``s`` at every instant; shaped like the residual (a
    learned torque errs most where the arm starts and stops, as the residual does) it explains
    ``σ² s(t) / mean(s)``. Both profiles have the RMS ``σ``, and which holds is unknown: each
    instant credits the row errors with the smaller, so the model term keeps whatever either
    reading leaves unexplained. Returns (K, nj), N·m.
    """
    k = residuals.shape[0]
    mean_sq = _smooth((residuals**2).reshape(k, -1, nj).mean(axis=1), max(3, k // 50))
    own = (sigma**2).reshape(-1, nj).mean(axis=0)
    level = mean_sq.mean(axis=0)
    # Exact torques leave no residual at all: nothing to explain, nothing shaped.
    shaped = np.divide(mean_sq, level, out=np.zeros_like(mean_sq), where=level > 0)
    return np.sqrt(np.maximum(mean_sq - own * np.minimum(shaped, 1.0), 0.0))


def _scale(c: np.ndarray, shapes: np.ndarray) -> np.ndarray:
    s = np.abs(c) * np.abs(shapes).max(axis=0)
    if not s.max() > 0:
        raise BmcError("robust composition: the basis torques fit eq. (22) with all constants 0")
    # An entry whose constant fits to zero still needs a finite size: 1e-6 of the largest.
    return np.maximum(s, 1e-6 * s.max())


def _prefiltered(basis: BasisSet, cutoff_hz: float) -> BasisSet:
    motions = []
    for b in basis.motions:
        dt = float(np.median(np.diff(b.t)))
        if np.max(np.abs(np.diff(b.t) - dt)) > 1e-6 * dt:
            raise BmcError(
                f"basis motion {b.motion.name!r}: prefiltering needs a uniform t_s, got steps "
                f"from {np.diff(b.t).min():.6g} to {np.diff(b.t).max():.6g} s"
            )
        tau = zero_phase_lowpass(b.tau, dt, cutoff_hz, what="RobustSettings.prefilter_hz")
        motions.append(replace(b, tau=tau))
    return replace(basis, motions=tuple(motions))


def robust_p_table(
    basis: BasisSet,
    settings: RobustSettings | None = None,
    *,
    errors: bool = True,
    workers: int | None = None,
) -> RobustTable:
    """Robust ``p(t)``: regularised toward eq. (22)'s form, weight chosen by cross-validation.

    Parameters
    ----------
    basis : BasisSet
        Basis motions with (learned) torques, under a structure with eq. (22) profiles
        (:meth:`~bmc.structure.Structure.shapes`), e.g. the paper's two-link structure. Each
        motion's ``tau_error``, when given, weighs its rows.
    settings : RobustSettings, optional
        Candidate weights, rest fading, prefilter, grids.
    errors : bool, optional
        Build the error model a band is computed from (:class:`~bmc.basis.ErrorModel`). Without
        it the table has ``errors = None`` and the same ``p`` to the bit; for a seven-joint arm
        its sensitivities are ~400 MB and a sixth of the solve.
    workers : int, optional
        Threads a large table is solved on (:mod:`bmc.numerics.blas`; the same result to the
        bit); by default :func:`bmc.parallel.thread_cores`. A small table (the paper's
        structure) is solved in this thread whatever it says.

    Returns
    -------
    RobustTable

    Raises
    ------
    BmcError
        If the structure has no eq. (22) form, or the basis has fewer than two motions.
    """
    settings = settings if settings is not None else RobustSettings()
    structure = basis.structure
    if structure.shapes(basis.primitive, np.zeros(1)) is None:
        raise BmcError(
            f"robust composition: the {structure.kind} structure has no eq. (22) form of p to "
            "regularise toward; use the plain p_table"
        )
    if len(basis.motions) < 2:
        raise BmcError("robust composition: expected two or more basis motions to cross-validate")
    if structure.friction is not None and len(basis.motions) < structure.required_motions():
        # The joint fit could fill them in from eq. (22)'s form alone; the rule is the plain
        # solve's, so that one basis set is refused or accepted by both solvers alike.
        raise DegenerateBasisError(
            f"basis set: {len(basis.motions)} motions for friction columns, which need "
            f"{structure.required_motions()}; add basis motions"
        )
    if settings.prefilter_hz is not None:
        basis = _prefiltered(basis, settings.prefilter_hz)
    nj = structure.n_joints
    every = np.arange(len(basis.motions) * nj)
    t = np.linspace(0.0, basis.primitive.duration, settings.samples)
    # Threads pay for a large table only: a seven-joint arm's B takes ~200 MB, the paper's
    # structure's 1 MB, where starting them costs more than the work.
    large = t.size * every.size * structure.n_unknowns * 8 > _THREADED_BYTES
    if workers is None:
        workers = thread_cores()
    workers = integer("robust_p_table: workers", workers, low=1) if large else 1
    system = basis_system(basis, t, workers=workers)  # the table's grid: solved on below too
    s = by_instants(lambda b: np.linalg.svd(b, compute_uv=False), system[0], workers=workers)
    with np.errstate(divide="ignore"):
        cond = np.where(s[:, -1] > 0, s[:, 0] / s[:, -1], np.inf)
    # Regularisation would solve a degenerate B(t) by inventing p from the prior: refuse it.
    check_conditioning(t, cond, settings.max_condition)

    # Leave one motion out: compose it from the others and compare with its own torque.
    sigma = row_errors(basis)
    rw = _row_weights(sigma if settings.weigh_rows else 0 * sigma)
    t_cv, b, y, f, shapes, w = _system(basis, settings.cv_samples, settings, workers=workers)
    motions = np.arange(len(basis.motions))
    factors, n_rows = _fit_factors(b, y, shapes, w, nj, f, workers=workers)
    # Gram matrix and Bᵀy of every row (not its weighted copy of B): the folds subtract theirs.
    whole = None if f is not None else _normal(b, y, w, every)[:2]

    def fold(i):
        """Motion ``i``'s residuals (N·m of the raw torque) composed from the others:
        ``(held rows, (n_weights, K, nj))``."""
        held = every[i * nj : (i + 1) * nj]
        c, theta = _fit(factors, motions != i, structure.n_unknowns, n_rows, f is not None)
        y_rigid = y if theta is None else y - f @ theta
        scale = _scale(c, shapes)
        rest = np.setdiff1d(every, held)

        def at(b_k, y_k, w_k, shapes_k, *whole_k):
            """The residuals at a chunk of instants (``_k``), from ``whole``'s rows there."""
            if whole_k:
                normal = _normal_without(whole_k, b_k, y_k, w_k, held)
            else:  # the friction constants change y with each left-out motion
                normal = _normal(b_k, y_k, w_k, rest)
            # The rows carry their weights: divided out, residuals in N·m of the raw torque.
            return np.stack(
                [
                    ((b_k[:, held] @ p[:, :, None])[:, :, 0] - y_k[:, held]) / rw[held]
                    for p in _ridge_path(normal, shapes_k, c, scale, settings.weights)
                ],
                axis=1,
            )

        # A chunk of instants at a time (by_instants): the folds are the threads.
        arrays = (b, y_rigid, w, shapes) + (whole if theta is None else ())
        return held, np.swapaxes(by_instants(at, *arrays, workers=1), 0, 1)

    sq = np.zeros(len(settings.weights))
    residuals = np.zeros((len(settings.weights), t_cv.size, every.size))
    # The folds on separate cores; summed in their order, as one after another would be.
    for held, by_weight in parallel_map(fold, motions, workers=workers):
        for k, res in enumerate(by_weight):
            residuals[k][:, held] = res
            # The score weighs rows as the fit does: a noisy motion's own noise must not drown it.
            sq[k] += np.sum((w[:, None] * res * rw[held]) ** 2)
    cv = np.sqrt(sq / (w.size * every.size))
    best = int(np.argmin(cv))
    scored = (w[:, None] * residuals[best] * rw[None, :]) ** 2
    motion_cv = np.sqrt(scored.reshape(w.size, -1, nj).mean(axis=(0, 2)))

    t, b, y, f, shapes, w = _system(basis, settings.samples, settings, system)
    factors, n_rows = _fit_factors(b, y, shapes, w, nj, f, workers=workers)
    c, theta = _fit(factors, motions >= 0, structure.n_unknowns, n_rows, f is not None)
    y_rigid = y if theta is None else y - f @ theta
    scale = _scale(c, shapes)

    def final(b, y, w, shapes):
        normal = _normal(b, y, w, every)
        return _ridge(normal, shapes, w, c, scale, settings.weights[best], errors)

    solved = by_instants(final, b, y_rigid, w, shapes, workers=workers)
    model = None
    if errors:
        p, dp_dyw, dp_dc = solved
        model = ErrorModel(
            sensitivity=dp_dyw if np.all(rw == 1.0) else dp_dyw * rw[None, None, :],
            row_error=sigma,
            prior_sensitivity=dp_dc,
            coefficient_covariance=_coefficient_covariance(
                b, shapes, w, rw, sigma, workers=workers
            ),
            model_t=t_cv,
            model_error=_unexplained(residuals[best], sigma, nj),
            form_misfit=p - shapes * c,
        )
    else:
        p = solved
    coefficients = None if theta is None else theta.reshape(nj, -1)
    table = PTable.from_p(
        structure,
        basis.primitive,
        t,
        p,
        cond,
        errors=model,
        friction_coefficients=coefficients,
        hold_rate_hz=basis.hold_rate_hz,
    )
    return RobustTable(
        table, settings.weights[best], np.array(settings.weights), cv, motion_cv, c, scale
    )


def relative_cv_error(basis: BasisSet, robust: RobustTable) -> float:
    """The chosen weight's leave-one-motion-out error over the RMS of the basis torques.

    Parameters
    ----------
    basis : BasisSet
        The basis set ``robust`` was computed from.
    robust : RobustTable
        Its robust p-table.

    Returns
    -------
    float
        Dimensionless; above :data:`INCONSISTENT_LEVEL` the basis is inconsistent.
    """
    rms = np.sqrt(np.mean(np.concatenate([b.tau for b in basis.motions]) ** 2))
    return float(np.min(robust.cv_error) / rms) if rms > 0 else 0.0


def inconsistent_motion(basis: BasisSet, settings: RobustSettings | None = None):
    """The basis motion without which the others are most consistent, and their level then.

    Each motion in turn is left out and the others' :func:`relative_cv_error` computed: the
    motion whose absence lowers it most is the one the others cannot explain. It costs one
    robust p-table per motion.

    Parameters
    ----------
    basis : BasisSet
        Three or more basis motions.
    settings : RobustSettings, optional
        As for :func:`robust_p_table`.

    Returns
    -------
    name : str
        The motion.
    level : float
        The others' relative error without it.
    """
    levels = []
    for i in range(len(basis.motions)):
        rest = replace(basis, motions=basis.motions[:i] + basis.motions[i + 1 :])
        try:
            # The cross-validation error only: no error model.
            levels.append(relative_cv_error(rest, robust_p_table(rest, settings, errors=False)))
        except BmcError:  # the others alone are degenerate: this motion is needed
            levels.append(np.inf)
    best = int(np.argmin(levels))
    return basis.motions[best].motion.name, float(levels[best])
