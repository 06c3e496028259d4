"""The design objective: the worst-case noise gain of a basis over a population of targets."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid

from bmc.errors import BmcError
from bmc.motion.motion import Motion
from bmc.motion.primitive import Primitive
from bmc.motion.time_scale import Linear
from bmc.numerics.compiled import njit, prange
from bmc.structure import PaperTwoLink, Structure
from bmc.structure.two_link import stacked_entries
from bmc.validation import finite_array, integer, set_fields

__all__ = [
    "DEFAULT_SAMPLES",
    "START_RTOL",
    "WorstCaseGain",
    "population_regressors",
    "start_dependence",
    "worst_case_gain",
]

_START_SHIFT = 1.0

# Probe motions of start_dependence (seeded) and the shift of a start, rad.
_START_PROBES = 3

#: Relative change of ``N_x1`` above which a joint's start enters it (:func:`start_dependence`).
#: A start the structure ignores changes ``N_x1`` by rounding at most (measured exactly 0 for
#: eq. 20 and for Pinocchio's regressor, which works in joint frames); a start that enters changes
#: it by a fraction of order 1 when moved by 1 rad (0.75–1.2 for the shipped MJCF, eq. 20 and the
#: three-joint arm of the tests), so 1e-9 sits in a gap of eight orders of magnitude or more.
START_RTOL = 1e-9


#: Samples of the primitive-time grid on which the objective is evaluated (20 ms for T = 2 s).
DEFAULT_SAMPLES = 101

# Gain given to a basis whose B^T B loses positive definiteness in double precision (a pivot
# below 1e-15 of its largest diagonal: cond B above ~3e7, past compose.MAX_CONDITION).
_SINGULAR_GAIN = 1e12


# The objective


@dataclass(frozen=True, eq=False)
class WorstCaseGain:
    """The worst-case 2-norm noise gain ``g_x(t)`` of a basis for a set of targets (eq. 24-25).

    Parameters
    ----------
    t : numpy.ndarray, shape (N,)
        Primitive times, s.
    instant : numpy.ndarray, shape (K, N)
        ``||N_x1(t) B(t)^+ S||_2`` per target: the composed-torque error, N·m, for basis-torque
        errors of the size ``S`` (with the default 1 N·m per joint, N·m per N·m).
    integral : numpy.ndarray, shape (K, N)
        ``||N_x2(t) ∫_0^t B^+ S||_2`` per target, likewise.
    condition : numpy.ndarray, shape (N,)
        ``cond B(t)`` (2-norm, unscaled).
    targets : tuple of str
        Target names, in order.
    """

    t: np.ndarray
    instant: np.ndarray
    integral: np.ndarray
    condition: np.ndarray
    targets: tuple[str, ...]

    def __post_init__(self) -> None:
        t = finite_array("WorstCaseGain.t", self.t, (None,))
        k = len(self.targets)
        set_fields(self, t=t)
        for name in ("instant", "integral"):
            value = np.array(getattr(self, name), dtype=float)
            if value.shape != (k, t.size):
                raise BmcError(
                    f"WorstCaseGain.{name}: expected shape ({k}, {t.size}), got {value.shape}"
                )
            object.__setattr__(self, name, value)
        cond = np.array(self.condition, dtype=float)
        if cond.shape != t.shape:
            raise BmcError(f"WorstCaseGain.condition: expected shape ({t.size},), got {cond.shape}")
        set_fields(self, condition=cond)

    @property
    def gain(self) -> np.ndarray:
        """``g_x(t) = instant + integral``.

        Returns
        -------
        numpy.ndarray, shape (K, N)
        """
        return self.instant + self.integral

    @property
    def worst(self) -> float:
        """The objective: ``max_x max_t g_x(t)``.

        Returns
        -------
        float
        """
        return float(np.max(self.gain))

    @property
    def worst_at(self) -> tuple[str, float]:
        """Where the worst case is: the target's name and the primitive time, s.

        Returns
        -------
        tuple of (str, float)
        """
        k, i = np.unravel_index(int(np.argmax(self.gain)), self.gain.shape)
        return self.targets[k], float(self.t[i])

    @property
    def max_condition(self) -> float:
        """``max_t cond B(t)``.

        Returns
        -------
        float
        """
        return float(np.max(self.condition))


def worst_case_gain(
    basis: Sequence[Motion],
    targets: Sequence[Motion],
    *,
    samples: int = DEFAULT_SAMPLES,
    basis_error=None,
    structure: Structure | None = None,
) -> WorstCaseGain:
    """Noise amplification of a basis for targets (module docstring), by SVD pseudo-inverses.

    Parameters
    ----------
    basis : sequence of Motion
        Basis motions; each must have ``N_x2 = 0`` (a linear time scale under the paper's
        structure, eq. 23).
    targets : sequence of Motion
        Targets of the structure's class with the basis' primitive.
    samples : int, optional
        Uniform primitive-time grid on ``[0, T]``.
    basis_error : array_like, shape (n_joints,), optional
        Error size of the basis torques per joint, N·m (``S`` of the module docstring); 1 each by
        default.
    structure : Structure, optional
        Defaults to :class:`~bmc.structure.PaperTwoLink`.

    Returns
    -------
    WorstCaseGain
    """
    structure = structure or PaperTwoLink()
    basis, targets = list(basis), list(targets)
    if not basis or not targets:
        raise BmcError("worst_case_gain: expected one or more basis motions and targets")
    nj = structure.n_joints
    if len(basis) < structure.required_motions():
        raise BmcError(
            f"worst_case_gain: {len(basis)} basis motions give {len(basis) * nj} equations for "
            f"{structure.n_unknowns} unknowns; expected at least "
            f"{structure.required_motions()} motions"
        )
    samples = integer("samples", samples, low=3)
    sigma = np.ones(nj) if basis_error is None else finite_array("basis_error", basis_error, (nj,))
    primitive = basis[0].primitive
    t = np.linspace(0.0, primitive.duration, samples)
    blocks = []
    for m in basis:
        if m.primitive != primitive:
            raise BmcError(f"basis motion {m.name!r}: its primitive differs from the first's")
        n1, n2 = structure.regressors(m, t)
        if np.any(n2 != 0.0):
            raise BmcError(
                f"basis motion {m.name!r}: its N_x2 is not zero (a nonlinear time scale); "
                "eq. (24) needs beta = 0 for basis motions"
            )
        blocks.append(n1)
    b = np.concatenate(blocks, axis=1)
    u, s, vt = np.linalg.svd(b, full_matrices=False)
    with np.errstate(divide="ignore"):
        cond = s[:, 0] / s[:, -1]
        pinv = np.einsum("nki,nk,njk->nij", vt, 1.0 / s, u)
    pinv = pinv * np.tile(sigma, len(basis))
    integral = cumulative_trapezoid(pinv, t, axis=0, initial=0.0)
    inst, integ = [], []
    for x in targets:
        if x.primitive != primitive:
            raise BmcError(f"target {x.name!r}: its primitive differs from the basis motions'")
        structure.check_motion(x, f"target {x.name!r}")
        n1, n2 = structure.regressors(x, t)
        inst.append(np.linalg.norm(n1 @ pinv, 2, axis=(1, 2)))
        integ.append(np.linalg.norm(n2 @ integral, 2, axis=(1, 2)))
    return WorstCaseGain(
        t, np.array(inst), np.array(integ), np.where(np.isfinite(cond), cond, np.inf),
        tuple(x.name for x in targets),
    )  # fmt: skip


def start_dependence(structure: Structure, primitive: Primitive) -> np.ndarray:
    """Which joints' starts enter ``N_x1`` of eq. (19) for a linear time scale.

    A start enters when moving it by 1 rad changes ``N_x1`` of one of a few seeded probe motions
    (scales of 0.5–1.5 either way, starts in ``[-pi/2, pi/2]``, rate 1) on an 11-sample grid by
    more than :data:`START_RTOL` of the largest entry. Eq. (20) gives ``[False, True]``; an arm
    whose first axis is parallel to gravity (or without gravity) gives ``False`` for joint 1.

    Parameters
    ----------
    structure : Structure
        Any structure whose class holds every motion with its joint count.
    primitive : Primitive
        The shared primitive.

    Returns
    -------
    numpy.ndarray of bool, shape (n_joints,)
    """
    n = structure.n_joints
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, primitive.duration, 11)
    enters = np.zeros(n, dtype=bool)
    for _ in range(_START_PROBES):
        scales = rng.uniform(0.5, 1.5, n) * rng.choice((-1.0, 1.0), n)
        start = rng.uniform(-0.5 * np.pi, 0.5 * np.pi, n)
        base = structure.regressors(Motion(primitive, scales, start, Linear(1.0)), t)[0]
        size = float(np.max(np.abs(base)))
        for j in range(n):
            moved = start.copy()
            moved[j] += _START_SHIFT
            other = structure.regressors(Motion(primitive, scales, moved, Linear(1.0)), t)[0]
            enters[j] |= bool(np.max(np.abs(other - base)) > START_RTOL * size)
    return enters


@njit(cache=True, parallel=True)
def _paper_rows(params, eta):  # pragma: no cover - compiled
    """``B(t)`` of eq. (25) under eq. (20) for ``params[p] = [(m, n, q02, alpha), …]``."""
    size, nm, n_t = params.shape[0], params.shape[1], eta.size
    out = np.empty((size, n_t, 2 * nm, 8))
    zero = np.zeros(n_t)
    for p in prange(size):
        for i in range(nm):
            sm, sn, q02, al = params[p, i, 0], params[p, i, 1], params[p, i, 2], params[p, i, 3]
            rows = stacked_entries(sm, sn, sn * eta + q02, np.full(n_t, al), zero)
            out[p, :, 2 * i : 2 * i + 2, :] = rows[:, :, :8]
    return out


def population_regressors(
    structure: Structure, primitive: Primitive, params: np.ndarray, t: np.ndarray
) -> np.ndarray:
    """``B(t)`` of eq. (25) for each candidate basis of a population (linear time scales).

    Parameters
    ----------
    structure : Structure
        The structure; :class:`~bmc.structure.PaperTwoLink` is evaluated by its compiled eq. (20)
        for the whole population at once, any other by its
        :meth:`~bmc.structure.Structure.regressors` per motion.
    primitive : Primitive
        The shared primitive.
    params : numpy.ndarray, shape (P, M, 2 n_joints + 1)
        Per candidate and motion ``[s_1 … s_n, q0_1 … q0_n, gamma]`` (scales, starts in rad, the
        rate of ``r(t) = gamma t``).
    t : numpy.ndarray, shape (N,)
        Primitive times, s.

    Returns
    -------
    numpy.ndarray, shape (P, N, M n_joints, n_unknowns)
        Motion ``i``'s rows are ``i n … (i + 1) n − 1``, joint by joint (eq. 25's order).
    """
    n, nu = structure.n_joints, structure.n_unknowns
    params = np.asarray(params, dtype=float)
    if params.ndim != 3 or params.shape[2] != 2 * n + 1:
        raise BmcError(
            f"population_regressors: params: expected shape (P, M, {2 * n + 1}), got {params.shape}"
        )
    if isinstance(structure, PaperTwoLink):
        eta = primitive.derivatives(t)[0]
        kernel = np.stack(
            (params[..., 0], params[..., 1], params[..., 3], 1.0 / params[..., 4]), axis=-1
        )
        return _paper_rows(np.ascontiguousarray(kernel), eta)
    size, nm = params.shape[0], params.shape[1]
    out = np.empty((size, t.size, nm * n, nu))
    for p in range(size):
        for i in range(nm):
            x = params[p, i]
            motion = Motion(primitive, x[:n], x[n : 2 * n], Linear(float(x[2 * n])))
            out[p, :, i * n : (i + 1) * n, :] = structure.regressors(motion, t)[0]
    return out


@njit(cache=True)
def _largest_eigenvalue(g):  # pragma: no cover - compiled
    """Largest eigenvalue of a small symmetric matrix (closed form up to 2 x 2)."""
    if g.shape[0] == 1:
        return g[0, 0]
    if g.shape[0] == 2:
        half = 0.5 * (g[0, 0] - g[1, 1])
        return 0.5 * (g[0, 0] + g[1, 1]) + np.sqrt(half * half + g[0, 1] * g[0, 1])
    return np.linalg.eigvalsh(g)[-1]


@njit(cache=True, parallel=True, fastmath=False)
def _population_worst(b, n1, n2, sigma, dt):  # pragma: no cover - compiled
    """``max_x max_t g_x(t)`` for each candidate's ``B(t)``, ``b[p]`` of shape (N, rows, nu).

    ``n1``, ``n2``: the targets' ``N_x1``, ``N_x2``, (K, N, n_joints, nu); ``sigma``: the error
    size of each basis-torque row, (rows,); ``dt``: the grid step, s.
    """
    size, n_t, rows, nu = b.shape
    n_targets, nj = n1.shape[0], n1.shape[2]
    out = np.empty(size)
    for p in prange(size):
        mm = np.empty((nu, nu))
        low = np.zeros((nu, nu))
        bp = np.empty((nu, rows))
        prev = np.zeros((nu, rows))
        acc = np.zeros((nu, rows))
        c = np.empty((nu, nu))
        d = np.empty((nu, nu))
        y = np.empty((nj, nu))
        g2 = np.empty((nj, nj))
        worst = 0.0
        singular = False
        for ti in range(n_t):
            bt = b[p, ti]
            # B^+ = (B^T B)^-1 B^T by Cholesky; a pivot lost to rounding counts as singular.
            for u in range(nu):
                for v in range(u + 1):
                    s = 0.0
                    for r in range(rows):
                        s += bt[r, u] * bt[r, v]
                    mm[u, v] = s
            scale = 0.0
            for u in range(nu):
                scale = max(scale, mm[u, u])
            for u in range(nu):
                for v in range(u + 1):
                    s = mm[u, v]
                    for w in range(v):
                        s -= low[u, w] * low[v, w]
                    if u == v:
                        if not s > 1e-15 * scale:
                            singular = True
                            break
                        low[u, u] = np.sqrt(s)
                    else:
                        low[u, v] = s / low[v, v]
                if singular:
                    break
            if singular:
                break
            for r in range(rows):
                for u in range(nu):  # forward: L z = B^T[:, r]
                    s = bt[r, u]
                    for w in range(u):
                        s -= low[u, w] * bp[w, r]
                    bp[u, r] = s / low[u, u]
                for u in range(nu - 1, -1, -1):  # backward: L^T x = z
                    s = bp[u, r]
                    for w in range(u + 1, nu):
                        s -= low[w, u] * bp[w, r]
                    bp[u, r] = s / low[u, u]
                for u in range(nu):
                    bp[u, r] *= sigma[r]
            # J(t) by the trapezoidal rule.
            if ti > 0:
                for u in range(nu):
                    for r in range(rows):
                        acc[u, r] += 0.5 * dt * (prev[u, r] + bp[u, r])
            for u in range(nu):
                for r in range(rows):
                    prev[u, r] = bp[u, r]
            # Gram matrices: ||N G||_2^2 = lambda_max(N G G^T N^T).
            for u in range(nu):
                for v in range(u + 1):
                    s1 = 0.0
                    s2 = 0.0
                    for r in range(rows):
                        s1 += bp[u, r] * bp[v, r]
                        s2 += acc[u, r] * acc[v, r]
                    c[u, v] = s1
                    c[v, u] = s1
                    d[u, v] = s2
                    d[v, u] = s2
            for k in range(n_targets):
                g = 0.0
                for which in range(2):
                    nk = n1[k, ti] if which == 0 else n2[k, ti]
                    gram = c if which == 0 else d
                    for a in range(nj):
                        for u in range(nu):
                            s1 = 0.0
                            for v in range(nu):
                                s1 += gram[u, v] * nk[a, v]
                            y[a, u] = s1
                    for a in range(nj):
                        for e in range(a, nj):
                            s1 = 0.0
                            for u in range(nu):
                                s1 += nk[a, u] * y[e, u]
                            g2[a, e] = s1
                            g2[e, a] = s1
                    g += np.sqrt(max(_largest_eigenvalue(g2), 0.0))
                if g > worst:
                    worst = g
        if singular or not worst < _SINGULAR_GAIN:
            worst = _SINGULAR_GAIN
        out[p] = worst
    return out
