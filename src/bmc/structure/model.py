"""A structure derived from a kinematic model: ``N_x1``, ``N_x2`` of eq. (19) for any serial arm.

The paper writes the structure of a two-joint horizontal arm by hand (eqs. 20–22). Its premise
holds for any arm: the kinematics are known, the inertial parameters are not. Rigid-body dynamics
are linear in the ten inertial parameters of each body, ``tau = Y(q, q̇, q̈) theta``, with the
joint-torque regressor ``Y`` (Pinocchio's ``computeJointTorqueRegressor``), and ``Y`` is linear in
``q̈`` and quadratic in ``q̇``. Along a motion of the paper's class, ``q = s eta(t) + q0`` with the
real-time derivatives of eq. (15), ``q̇ = s alpha eta_dot`` and
``q̈ = s (alpha² eta_ddot − alpha³ beta eta_dot)``, so

``tau = alpha² Y_M(q)[s] (theta eta_ddot) + alpha² Y_C(q)[s, s] (theta eta_dot²) + Y_g(q) theta
− alpha³ beta Y_M(q)[s] (theta eta_dot)``

with ``Y_M(q)[s] = Y(q, 0, s)`` and ``Y_C(q)[s, s] = Y(q, s, 0)`` without gravity, and
``Y_g(q) = Y(q, 0, 0)`` with it. The unknown series ``p(t)`` (eq. 19) are then

- ``theta eta_ddot`` (inertia; ``N_x1`` column ``alpha² Y_M[s]``, ``N_x2`` column
  ``−alpha³ beta Y_M[s]`` against ``∫_0^t theta eta_ddot = theta eta_dot``, since
  ``eta_dot(0) = 0``, exactly as the paper's eq. 21),
- ``theta eta_dot²`` (Coriolis and centrifugal; ``N_x1`` column ``alpha² Y_C[s, s]``),
- ``theta`` (gravity; ``N_x1`` column ``Y_g(q(t))``): these entries **do not vary with primitive
  time**. They are entries of ``p`` like the others, solved instant by instant by eq. (26), with
  profile 1 in :meth:`ModelStructure.shapes` (robust composition regularises them toward a
  constant) and ``N_x2`` column 0 (their integral is never used),
- per joint, the reflected rotor inertia ``I_r,j eta_ddot`` (``I_r,j q̈_j``: columns
  ``s_j alpha²`` and ``−s_j alpha³ beta``, joined to the inertia block, where it may merge with a
  link parameter, as joint 1's rotor does in the paper's ``a11``), the viscous friction
  ``d_j eta_dot`` (column ``s_j alpha``) and the Coulomb friction ``rho_j sgn(eta_dot)`` (column
  ``sgn(s_j alpha)``).

Identifiable set
----------------
Most of the ``10 n`` parameters of a block never act alone. Each block (inertia with rotors,
Coriolis, gravity) is reduced separately: its regressor is sampled at :data:`RANK_SAMPLES`
random postures and scales (seeded, so the structure is reproducible), the numerical rank ``r``
is the number of singular values above :data:`RANK_RTOL` times the largest singular value of all
blocks (an absolute floor, so that a block that vanishes, such as gravity on a horizontal arm,
keeps no entry), and a column-pivoted QR picks ``r`` parameters whose columns span the block. Each
kept entry is a *base parameter*: the named parameter plus a fixed combination of the dependent
ones (:meth:`ModelStructure.constants` computes them). The blocks cannot merge with one another:
flipping the sign of ``s`` flips ``Y_M`` and the viscous and Coulomb columns but not ``Y_C`` or
``Y_g``, and the linear time scale separates ``alpha²``, ``alpha`` and ``1``.

A basis set then needs at least ``ceil(n_unknowns / n_joints)`` motions with linear time scales
(:meth:`Structure.required_motions`); :func:`bmc.basis.basis_coverage` says whether given basis
motions make ``B(t)`` of eq. (25) well conditioned over ``[0, T]``.

Pinocchio is imported lazily, only when a :class:`ModelStructure` is built.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bmc.errors import BmcError, OutsideClassError
from bmc.motion.motion import Motion
from bmc.numerics.interp import stencil
from bmc.structure.base import Structure
from bmc.structure.chain import Chain, contracted_torque, joint_transform
from bmc.structure.friction import FrictionDictionary, check_friction
from bmc.validation import set_fields

__all__ = [
    "RANK_RTOL",
    "RANK_SAMPLES",
    "ModelStructure",
    "configuration",
    "load_model",
]

#: Relative tolerance of the numerical rank: a singular value of a sampled block counts when it
#: exceeds this times the largest singular value of all blocks. Structural dependencies leave
#: singular values at rounding level (~1e-15 relative); the smallest genuine ones of the arms in
#: the tests are above 1e-4 relative, so 1e-9 sits in a gap of ten orders of magnitude.
RANK_RTOL = 1e-9

#: Random postures and scales at which each block's regressor is sampled for its rank. Each gives
#: ``n_joints`` rows; 40 postures give 40 ``n_joints`` rows, over three times the ``11 n_joints``
#: columns of the largest block, so a generic draw reaches the block's full rank.
RANK_SAMPLES = 40

# The ten dynamic parameters of a body, in Pinocchio's order (Inertia.toDynamicParameters).
_PARAMETERS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")

# The blocks of p, in order (reduction_arrays' names).
_BLOCKS = ("inertia", "coriolis", "gravity")

# Largest residual of a dependent column against its base columns, relative to the block's
# largest singular value: above it the rank decision and the QR disagree.
_DEPENDENCY_RTOL = 1e-7

# Samples per pass of :meth:`ModelStructure.fused_eq27`: its arrays take ~8 kB a sample for
# seven joints, so a pass stays near 30 MB (a 3 s target at 1 kHz is one pass).
_FUSED_CHUNK = 1 << 12

# The configuration at which a joint's transform is compared with its chain's (any angle off
# the axes and away from zero would do: a wrong axis or sign shows there).
_CHECK_ANGLE = 0.7


def _pinocchio():
    try:
        import pinocchio
    except ImportError:
        raise BmcError(
            "structure kind 'model': needs Pinocchio (pip install pin), which is not installed"
        ) from None
    return pinocchio


def load_model(path: str | os.PathLike, field: str = "structure.model"):
    """Build a Pinocchio model from a URDF (``.urdf``) or MJCF (``.xml``) file.

    Parameters
    ----------
    path : path-like
        The model file. Fixed joints are merged into their parent body; every moving joint must
        have one degree of freedom.
    field : str, optional
        The file's field, named in every message (``"law.guess_model"`` for an inertia guess).

    Returns
    -------
    pinocchio.Model
        With Pinocchio's default gravity, ``−9.81 m/s²`` along ``z``: Pinocchio does not read
        MJCF's ``<option gravity>``, so a model meant to move without gravity needs the
        structure's ``gravity = false`` (a horizontal arm needs nothing: gravity does not act).

    Raises
    ------
    BmcError
        If Pinocchio is missing, the file does not exist, its suffix is neither ``.urdf`` nor
        ``.xml``, or Pinocchio cannot parse it.
    """
    pin = _pinocchio()
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".urdf", ".xml"):
        raise BmcError(f"{field}: expected a .urdf or .xml (MJCF) file, got {path.name!r}")
    if not path.is_file():
        raise BmcError(f"{field}: file not found: {path}")
    if suffix == ".urdf":
        build = pin.buildModelFromUrdf
    else:
        build = getattr(pin, "buildModelFromMJCF", None)
        if build is None:
            raise BmcError(f"{field}: {path}: this Pinocchio ({pin.__version__}) cannot read MJCF")
    try:
        return build(str(path))
    except (RuntimeError, ValueError) as exc:
        message = " ".join(str(exc).split())
        raise BmcError(f"{field}: {path}: Pinocchio cannot read it ({message})") from None


def configuration(model, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration vector of joint angles ``q`` (``cos, sin`` of unbounded ones).

    Parameters
    ----------
    model : pinocchio.Model
        The model.
    q : numpy.ndarray, shape (nv,)
        Joint angles (rad) or positions (m).

    Returns
    -------
    numpy.ndarray, shape (nq,)
    """
    if model.nq == model.nv:
        return q
    pin = _pinocchio()
    return pin.integrate(model, pin.neutral(model), q)


@dataclass(frozen=True)
class _Block:
    """One reduced block: kept columns, the dependents' combination, names."""

    keep: np.ndarray  # indices of the kept columns
    drop: np.ndarray  # indices of the dependent columns
    combination: np.ndarray  # (len(keep), len(drop)): column[drop] = column[keep] @ combination


def _reduce(w: np.ndarray, floor: float) -> _Block:
    """Numerical rank of ``w`` (singular values above ``floor``) and a pivoted-QR column choice."""
    cols = w.shape[1]
    if cols == 0:
        return _Block(np.zeros(0, int), np.zeros(0, int), np.zeros((0, 0)))
    sv = np.linalg.svd(w, compute_uv=False)
    rank = int(np.count_nonzero(sv > floor))
    if rank == 0:
        return _Block(np.zeros(0, int), np.arange(cols), np.zeros((0, cols)))
    from scipy.linalg import qr  # only where a model is reduced: keeps `import bmc.basis` light

    _, _, piv = qr(w, mode="economic", pivoting=True)
    keep = np.sort(piv[:rank])
    drop = np.setdiff1d(np.arange(cols), keep)
    combination = np.linalg.lstsq(w[:, keep], w[:, drop], rcond=None)[0]
    residual = np.linalg.norm(w[:, drop] - w[:, keep] @ combination, 2) if drop.size else 0.0
    if residual > _DEPENDENCY_RTOL * sv[0]:  # pragma: no cover - a numerical failure
        raise BmcError(
            f"structure kind 'model': the rank reduction is inconsistent (residual "
            f"{residual:.3g} for singular values {sv[0]:.3g} … {sv[rank - 1]:.3g})"
        )
    return _Block(keep, drop, combination)


@dataclass(frozen=True, eq=False)
class ModelStructure(Structure):
    """The structure of any arm from its kinematic model, inertial parameters unknown (eq. 19).

    See the module documentation for the derivation and the reduction to base parameters.
    Entries of ``p(t)``, in order: the inertia block (``… *eta_ddot``), the Coriolis block
    (``… *eta_dot^2``), the gravity block (``… *gravity``, constant in primitive time), then
    ``d[joint]*eta_dot`` and ``rho[joint]*sgn(eta_dot)`` per joint when switched on. Rotor
    inertias ``Ir[joint]`` are part of the inertia block.

    Parameters
    ----------
    model : pinocchio.Model
        The arm's kinematic model; every joint has one degree of freedom (revolute, prismatic,
        or unbounded revolute). Its inertias and armature are not used by the structure, only
        by :meth:`constants`.
    rotor_inertia : bool, optional
        Add a reflected rotor inertia per joint (``I_r,j q̈_j``). Default on.
    viscous : bool, optional
        Add viscous friction per joint (``d_j q̇_j``). Default on.
    coulomb : bool, optional
        Add Coulomb friction per joint (``rho_j sgn q̇_j``). Default on.
    gravity : bool, optional
        Use the model's gravity (``model.gravity``; Pinocchio's default is ``−9.81 m/s²`` along
        ``z``). Off: the arm is taken to move without gravity. A horizontal arm keeps no gravity
        entries either way.
    source : str, optional
        The file the model was read from, for :func:`bmc.files.basis.save_basis`.
    friction : FrictionDictionary, optional
        Friction columns beyond the viscous and Coulomb entries (:mod:`bmc.structure.friction`).
    reduction : dict of str to numpy.ndarray, optional
        The reduction to base parameters, as :meth:`reduction_arrays` gives it for the same
        model and switches: used instead of sampling the blocks again (a saved p-table keeps the
        reduction it was solved with, and reading it back skips ~0.1-2 s of factorisations).
        Computed when absent.

    Notes
    -----
    The structure keeps Pinocchio work data for :meth:`torque_regressor`: it must not run from
    several threads at once. :meth:`stacked_regressors` and :meth:`regressors` make their own
    (a basis' motions are evaluated on threads, :func:`bmc.basis.basis_system`).
    """

    model: object
    rotor_inertia: bool = True
    viscous: bool = True
    coulomb: bool = True
    gravity: bool = True
    source: str | None = None
    friction: FrictionDictionary | None = None
    reduction: dict | None = field(default=None, repr=False)
    kind = "model"

    def __post_init__(self) -> None:
        check_friction("ModelStructure", self.friction)
        pin = _pinocchio()
        if not isinstance(self.model, pin.Model):
            raise BmcError(
                f"ModelStructure.model: expected a pinocchio.Model, got {type(self.model).__name__}"
            )
        for name in ("rotor_inertia", "viscous", "coulomb", "gravity"):
            if not isinstance(getattr(self, name), bool):
                raise BmcError(
                    f"ModelStructure.{name}: expected true or false, got {getattr(self, name)!r}"
                )
        model = self.model
        if model.nv < 1:
            raise BmcError("ModelStructure.model: expected at least one joint, got none")
        for k in range(1, model.njoints):
            if model.joints[k].nv != 1:
                raise BmcError(
                    f"ModelStructure.model: joint {model.names[k]!r} has {model.joints[k].nv} "
                    "degrees of freedom; expected 1 (revolute or prismatic)"
                )
        # Inertia and Coriolis without gravity, gravity alone: copies, so the caller's model
        # stays as it is and Y(q, 0, s) carries no gravity term to subtract.
        free = pin.Model(model)
        free.gravity = pin.Motion.Zero()
        heavy = None
        if self.gravity and np.linalg.norm(model.gravity.linear) > 0.0:
            heavy = pin.Model(model)
        set_fields(self, _pin=pin)
        set_fields(self, _free=(free, free.createData()))
        set_fields(self, _heavy=None if heavy is None else (heavy, heavy.createData()))
        set_fields(self, _chain=self._kinematic_chain())
        self._derive()

    def _kinematic_chain(self) -> Chain | None:
        """The model's kinematics for :func:`~bmc.structure.chain.contracted_torque`, or
        ``None`` when a joint is neither a rotation about nor a translation along one axis
        (a helical joint, say): :meth:`fused_eq27` then declines and eq. (27) uses the
        regressor."""
        pin, model = self._pin, self.model
        data = model.createData()
        q = np.full(model.nv, _CHECK_ANGLE)
        pin.forwardKinematics(model, data, self._configuration(q))
        parent, rotation, translation, axis, revolute = [], [], [], [], []
        for k in range(1, model.njoints):
            if model.joints[k].idx_v != k - 1:  # pragma: no cover - Pinocchio orders them so
                return None
            subspace = np.asarray(data.joints[k].S, dtype=float).reshape(6)
            lin, ang = subspace[:3], subspace[3:]
            turns = bool(np.linalg.norm(ang) > 0.0)
            u = ang if turns else lin
            if (turns and np.linalg.norm(lin) > 0.0) or abs(np.linalg.norm(u) - 1.0) > 1e-12:
                return None
            placement = model.jointPlacements[k]
            parent.append(model.parents[k] - 1)
            rotation.append(np.array(placement.rotation))
            translation.append(np.array(placement.translation))
            axis.append(u.copy())
            revolute.append(turns)
        chain = Chain(
            np.array(parent),
            np.array(rotation),
            np.array(translation),
            np.array(axis),
            np.array(revolute),
            np.array(model.gravity.linear, dtype=float),
        )
        # The chain's joint transforms must be Pinocchio's (liMi) at the check configuration.
        for k in range(1, model.njoints):
            rot, origin = joint_transform(chain, k - 1, np.array([_CHECK_ANGLE]))
            actual = data.liMi[k]
            if not (
                np.allclose(actual.rotation, rot[0], rtol=0.0, atol=1e-12)
                and np.allclose(actual.translation, origin[0], rtol=0.0, atol=1e-12)
            ):
                return None
        return chain

    # -- derivation ---------------------------------------------------------------------------

    def _configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's configuration of joint angles ``q`` (:func:`configuration`)."""
        return configuration(self.model, q)

    def _sample(self, q: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Full ``Y_M[s]`` (with rotor columns), ``Y_C[s, s]`` and ``Y_g`` at postures ``q``.

        ``s`` is one scale vector, shape (n,), or one per posture, shape (N, n).
        """
        pin = self._pin
        # Data of its own: the regressors of several motions may be evaluated on threads.
        free = self._free[0]
        fdata = free.createData()
        n = self.model.nv
        size = q.shape[0]
        scales = np.broadcast_to(s, q.shape)
        cols = 10 * (self.model.njoints - 1)
        rotor = n if self.rotor_inertia else 0
        ym = np.zeros((size, n, cols + rotor))
        yc = np.empty((size, n, cols))
        yg = np.zeros((size, n, cols if self._heavy is not None else 0))
        zero = np.zeros(n)
        regressor = pin.computeJointTorqueRegressor
        # The loop runs ~10^6 times in a design search: what does not change is looked up once.
        angles = self.model.nq == self.model.nv  # configuration(q) is q itself
        one_scale = np.ndim(s) == 1
        si = np.ascontiguousarray(scales[0]) if one_scale and size else None
        heavy = self._heavy[0] if self._heavy is not None else None
        hdata = heavy.createData() if heavy is not None else None
        ym_free = ym[:, :, :cols]
        for i in range(size):
            qi = q[i] if angles else self._configuration(q[i])
            if not one_scale:
                si = np.ascontiguousarray(scales[i])
            ym_free[i] = regressor(free, fdata, qi, zero, si)
            yc[i] = regressor(free, fdata, qi, si, zero)
            if heavy is not None:
                yg[i] = regressor(heavy, hdata, qi, zero, zero)
        if rotor:
            # I_r,j q̈_j: joint j's row, rotor column j, coefficient s_j.
            idx = np.arange(n)
            ym[:, idx, cols + idx] = scales
        return ym, yc, yg

    def _derive(self) -> None:
        n = self.model.nv
        rng = np.random.default_rng(0)  # seeded: the same model gives the same structure
        q = rng.uniform(-np.pi, np.pi, (RANK_SAMPLES, n))
        s = rng.uniform(0.5, 1.5, (RANK_SAMPLES, n)) * rng.choice((-1.0, 1.0), (RANK_SAMPLES, n))
        if self.reduction is not None:
            reduced = self._given_reduction()
        else:
            blocks = self._sample(q, s)
            stacked = [b.reshape(b.shape[0] * n, b.shape[2]) for b in blocks]
            top = max((np.linalg.norm(w, 2) for w in stacked if w.size), default=0.0)
            floor = RANK_RTOL * top
            reduced = tuple(_reduce(w, floor) for w in stacked)
        set_fields(self, _blocks=reduced)
        joints = [self.model.names[k] for k in range(1, self.model.njoints)]
        theta = [f"{p}[{j}]" for j in joints for p in _PARAMETERS]
        names_m = theta + ([f"Ir[{j}]" for j in joints] if self.rotor_inertia else [])
        unknowns = [f"{names_m[i]}*eta_ddot" for i in reduced[0].keep]
        unknowns += [f"{theta[i]}*eta_dot^2" for i in reduced[1].keep]
        unknowns += [f"{theta[i]}*gravity" for i in reduced[2].keep]
        if self.viscous:
            unknowns += [f"d[{j}]*eta_dot" for j in joints]
        if self.coulomb:
            unknowns += [f"rho[{j}]*sgn(eta_dot)" for j in joints]
        set_fields(self, _unknowns=tuple(unknowns))
        if self.reduction is not None:
            set_fields(self, _n_base=int(self.reduction["n_base"]))
            return
        # The physical regressor's own rank (for identification), at random states likewise.
        x = rng.uniform(-np.pi, np.pi, (3, RANK_SAMPLES, n))
        y = self.torque_regressor(*x).reshape(RANK_SAMPLES * n, -1)
        sv = np.linalg.svd(y / np.maximum(np.linalg.norm(y, axis=0), 1e-300), compute_uv=False)
        set_fields(self, _n_base=int(np.count_nonzero(sv > RANK_RTOL * sv[0])))

    def reduction_arrays(self) -> dict[str, np.ndarray]:
        """The reduction to base parameters, as arrays a file can hold (``reduction``).

        Returns
        -------
        dict of str to numpy.ndarray
            Per block ``b`` of ``inertia``, ``coriolis``, ``gravity``: ``b_keep``, ``b_drop``
            (column indices) and ``b_combination``; and ``n_base``.
        """
        out: dict[str, np.ndarray] = {"n_base": np.array(self._n_base)}
        for name, block in zip(_BLOCKS, self._blocks, strict=True):
            out[f"{name}_keep"] = block.keep
            out[f"{name}_drop"] = block.drop
            out[f"{name}_combination"] = block.combination
        return out

    def _given_reduction(self) -> tuple[_Block, ...]:
        """The ``reduction`` given, checked against the model's columns."""
        given = self.reduction
        cols = 10 * (self.model.njoints - 1)
        widths = (cols + (self.model.nv if self.rotor_inertia else 0), cols, cols)
        blocks = []
        try:
            int(given["n_base"])
            for name, width in zip(_BLOCKS, widths, strict=True):
                keep = np.asarray(given[f"{name}_keep"], dtype=int)
                drop = np.asarray(given[f"{name}_drop"], dtype=int)
                combination = np.asarray(given[f"{name}_combination"], dtype=float)
                together = np.sort(np.concatenate((keep, drop)))
                if (
                    not np.array_equal(together, np.arange(width))
                    or combination.shape != (keep.size, drop.size)
                    or not np.all(np.isfinite(combination))
                ):
                    raise ValueError(name)
                blocks.append(_Block(keep, drop, combination))
        except (KeyError, TypeError, ValueError) as exc:
            raise BmcError(
                f"ModelStructure.reduction: not a reduction of this model and its switches ({exc})"
            ) from None
        return tuple(blocks)

    # -- the Structure interface -----------------------------------------------------------------

    @property
    def n_joints(self) -> int:
        """Number of joints (the model's ``nv``).

        Returns
        -------
        int
        """
        return int(self.model.nv)

    @property
    def unknowns(self) -> tuple[str, ...]:
        """Names of the entries of ``p(t)``: base parameters times their profile.

        Returns
        -------
        tuple of str
            E.g. ``"Izz[joint1]*eta_ddot"``, ``"mx[joint2]*eta_dot^2"``, ``"mx[joint1]*gravity"``,
            ``"d[joint1]*eta_dot"``, ``"rho[joint1]*sgn(eta_dot)"``.
        """
        return self._unknowns

    @property
    def block_sizes(self) -> dict[str, int]:
        """How many entries of ``p`` each block has.

        Returns
        -------
        dict of str to int
            Keys ``"inertia"`` (with rotor inertias), ``"coriolis"``, ``"gravity"``,
            ``"viscous"``, ``"coulomb"``.
        """
        m, c, g = (b.keep.size for b in self._blocks)
        n = self.n_joints
        return {
            "inertia": m,
            "coriolis": c,
            "gravity": g,
            "viscous": n if self.viscous else 0,
            "coulomb": n if self.coulomb else 0,
        }

    def stacked_regressors(self, motion: Motion, t: np.ndarray) -> np.ndarray:
        """Return ``[N_x1(t) | N_x2(t)]`` of eq. (19) at primitive times ``t``.

        Pinocchio's regressor is evaluated three times per sample (inertia, Coriolis, gravity;
        about 3 µs each for six joints); a 2001-sample grid takes about 50 ms for six joints.

        Parameters
        ----------
        motion : Motion
            A motion with the structure's number of joints.
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        numpy.ndarray, shape (N, n_joints, 2 n_unknowns)
        """
        self.check_motion(motion, "motion")
        t = np.asarray(t, dtype=float)
        eta = motion.primitive.derivatives(t)[0]
        alpha, beta = motion.time_scale.alpha_beta(t)
        s = motion.scales
        q = np.outer(eta, s) + motion.start
        ym, yc, yg = self._sample(q, s)
        bm, bc, bg = self._blocks
        n, nu = self.n_joints, self.n_unknowns
        out = np.zeros((t.size, n, 2 * nu))
        a2 = (alpha**2)[:, None, None]
        rm, rc, rg = bm.keep.size, bc.keep.size, bg.keep.size
        inertia = ym[:, :, bm.keep]
        out[:, :, :rm] = a2 * inertia
        out[:, :, rm : rm + rc] = a2 * yc[:, :, bc.keep]
        out[:, :, rm + rc : rm + rc + rg] = yg[:, :, bg.keep]
        idx = np.arange(n)
        for col, values in self._joint_friction_columns(alpha, s):
            out[:, idx, col + idx] = values
        # Eq. (21)'s analogue: −alpha³ beta Y_M[s] against ∫ theta eta_ddot = theta eta_dot.
        out[:, :, nu : nu + rm] = (-(alpha**3) * beta)[:, None, None] * inertia
        return out

    def fused_eq27(
        self, motion: Motion, real: np.ndarray, *, grid_t: np.ndarray, series, condition
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Eq. (27) without the regressor: one inverse-dynamics pass applies it to the series.

        Eq. (27)'s ``[N_x1 | N_x2] [p; ∫p]`` is, by the module note's blocks,
        ``Y_M[s] x_M + Y_C[s, s] x_C + Y_g x_g`` plus the rotor and friction columns, with the
        parameter vectors ``x_M = alpha² p_M − alpha³ beta ∫p_M``, ``x_C = alpha² p_C`` and
        ``x_g = p_g`` (the kept entries in their columns, zeros for the dependent ones).
        :func:`~bmc.structure.chain.contracted_torque` computes the three products in one
        Newton–Euler pass over all samples; the ``(M, n_joints, 2 n_unknowns)`` array of
        :meth:`stacked_regressors` is never made. See :meth:`Structure.fused_eq27`.

        Parameters
        ----------
        motion : Motion
            The target, checked to be of the class.
        real : numpy.ndarray, shape (M,)
            Its real-time grid, s, increasing, on ``[0, r(T)]``.
        grid_t : numpy.ndarray, shape (K,)
            The p-table's uniform primitive-time grid, s.
        series : numpy.ndarray, shape (K, 2 n_unknowns)
            ``[p, ∫p]`` on the grid.
        condition : numpy.ndarray, shape (K,)
            ``cond B`` on the grid.

        Returns
        -------
        (primitive_time, tau, condition) or None
            Shapes (M,), (M, n_joints), (M,); ``None`` for a model with a joint the pass does
            not cover (:meth:`_kinematic_chain`).
        """
        if self._chain is None:
            return None
        prim = motion.primitive_time(real)
        # ∫p acts through the inertia block alone (N_x2's other columns are 0): the series'
        # first n_unknowns + (inertia entries) columns are all eq. (27) reads.
        used = self.n_unknowns + self._blocks[0].keep.size
        tau = np.empty((prim.size, self.n_joints))
        cond = np.empty(prim.size)
        for k in range(0, prim.size, _FUSED_CHUNK):
            part = slice(k, k + _FUSED_CHUNK)
            at = stencil(grid_t, prim[part])
            tau[part] = self._eq27_rows(motion, prim[part], at(series[:, :used]))
            cond[part] = at(condition)
        return prim, tau, cond

    def _eq27_rows(self, motion: Motion, t: np.ndarray, row: np.ndarray) -> np.ndarray:
        """Eq. (27) at primitive times ``t`` (N,) for the series ``row`` interpolated there
        (N, n_unknowns + inertia entries: ``p``, then ``∫p`` of the inertia block): the columns of
        :meth:`stacked_regressors`, applied."""
        eta = motion.primitive.derivatives(t)[0]
        alpha, beta = motion.time_scale.alpha_beta(t)
        s = motion.scales
        q = np.outer(eta, s) + motion.start
        bm, bc, bg = self._blocks
        n, nu, size = self.n_joints, self.n_unknowns, t.size
        bodies = self.model.njoints - 1
        cols = 10 * bodies
        rm, rc, rg = bm.keep.size, bc.keep.size, bg.keep.size
        p, integral = row[:, :nu], row[:, nu:]
        # The parameter vectors, samples last (contracted_torque's layout).
        a2 = alpha**2
        x_m = np.zeros((cols + (n if self.rotor_inertia else 0), size))
        x_m[bm.keep] = a2 * p[:, :rm].T - ((alpha**3) * beta) * integral[:, :rm].T
        x_c = np.zeros((cols, size))
        x_c[bc.keep] = a2 * p[:, rm : rm + rc].T
        x_g = None
        if self._heavy is not None:
            x_g = np.zeros((cols, size))
            x_g[bg.keep] = p[:, rm + rc : rm + rc + rg].T
            x_g = x_g.reshape(bodies, 10, size)
        shape = (bodies, 10, size)
        tau = contracted_torque(
            self._chain,
            q,
            scales=s,
            inertia=x_m[:cols].reshape(shape),
            coriolis=x_c.reshape(shape),
            gravity=x_g,
        )
        if self.rotor_inertia:
            tau += s * x_m[cols:].T
        for col, values in self._joint_friction_columns(alpha, s):
            tau += values * p[:, col : col + n]
        return tau

    def _joint_friction_columns(self, alpha: np.ndarray, s: np.ndarray) -> list:
        """Where the viscous and Coulomb entries sit after the three blocks, and their columns:
        ``(first column, values)`` per term switched on, ``values`` (N, n_joints) holding joint
        ``j``'s column (``s_j alpha`` and ``sgn(s_j alpha)``, eq. 20's friction entries)."""
        col, n, out = sum(b.keep.size for b in self._blocks), self.n_joints, []
        speed = np.outer(alpha, s)
        if self.viscous:
            out.append((col, speed))
            col += n
        if self.coulomb:
            out.append((col, np.sign(speed)))
        return out

    def shapes(self, primitive, t: np.ndarray) -> np.ndarray:
        """Each entry's profile: eta_ddot, eta_dot², 1 (gravity), eta_dot, sgn eta_dot (eq. 22).

        Parameters
        ----------
        primitive : Primitive
            The shared primitive.
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        numpy.ndarray, shape (N, n_unknowns)
            ``p(t) = constants * shapes(t)`` for the arm's base parameters (:meth:`constants`).
        """
        _, d, dd = primitive.derivatives(np.asarray(t, dtype=float))
        sizes = self.block_sizes
        profiles = (dd, d * d, np.ones_like(d), d, np.sign(d))
        counts = [sizes[k] for k in ("inertia", "coriolis", "gravity", "viscous", "coulomb")]
        return np.column_stack(
            [np.repeat(f[:, None], c, axis=1) for f, c in zip(profiles, counts, strict=True)]
        )

    def check_motion(self, motion: Motion, role: str) -> None:
        """Motions with the model's number of joints are in the class; others are not.

        Parameters
        ----------
        motion : Motion
            A basis motion or a target.
        role : str
            For the message.
        """
        if motion.n_joints != self.n_joints:
            raise OutsideClassError(
                f"{role}: the model structure has {self.n_joints} joints, the motion has "
                f"{motion.n_joints}"
            )

    # -- the rigid-body regressor in real time (for identification) -------------------------------

    @property
    def n_base_parameters(self) -> int:
        """How many combinations of the physical parameters act: :meth:`torque_regressor`'s rank.

        Sampled at :data:`RANK_SAMPLES` random states with the tolerance :data:`RANK_RTOL`, as the
        blocks of ``p`` are (a full regressor can have fewer than the blocks' sum: one physical
        parameter feeds several blocks).

        Returns
        -------
        int
        """
        return self._n_base

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the physical parameters of :meth:`torque_regressor`'s columns.

        Returns
        -------
        tuple of str
            Ten per body in Pinocchio's order (``"m[joint1]"``, ``"mx[joint1]"``, …), then
            ``"Ir[…]"``, ``"d[…]"``, ``"rho[…]"`` per joint as the switches add them.
        """
        joints = [self.model.names[k] for k in range(1, self.model.njoints)]
        names = [f"{p}[{j}]" for j in joints for p in _PARAMETERS]
        for on, stem in ((self.rotor_inertia, "Ir"), (self.viscous, "d"), (self.coulomb, "rho")):
            names += [f"{stem}[{j}]" for j in joints] if on else []
        return tuple(names)

    def torque_regressor(self, q, qd, qdd) -> np.ndarray:
        """``Y(q, q̇, q̈)`` with ``tau = Y theta`` for the physical parameters (no reduction).

        The joint-torque regressor of the rigid bodies (gravity as switched), then the rotor,
        viscous and Coulomb columns (``q̈_j``, ``q̇_j``, ``sgn q̇_j`` on row ``j``). Its columns
        are dependent (only base parameters are identifiable): estimate with a rank-revealing
        least-squares solve (:func:`bmc.identify.estimate_model`).

        Parameters
        ----------
        q, qd, qdd : numpy.ndarray, shape (N, n_joints)
            Joint angles (rad), velocities (rad/s) and accelerations (rad/s²).

        Returns
        -------
        numpy.ndarray, shape (N, n_joints, len(parameter_names))
        """
        q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
        n, size = self.n_joints, q.shape[0]
        if any(x.ndim != 2 or x.shape != (size, n) for x in (q, qd, qdd)):
            raise BmcError(
                f"ModelStructure.torque_regressor: expected q, qd, qdd of shape (N, {n}), "
                f"got {q.shape}, {qd.shape}, {qdd.shape}"
            )
        model, data = self._free if self._heavy is None else self._heavy
        cols = 10 * (self.model.njoints - 1)
        extra = [x for on, x in ((self.rotor_inertia, qdd), (self.viscous, qd),
                                 (self.coulomb, np.sign(qd))) if on]  # fmt: skip
        out = np.zeros((size, n, cols + n * len(extra)))
        regressor = self._pin.computeJointTorqueRegressor
        for i in range(size):
            out[i, :, :cols] = regressor(
                model, data, self._configuration(q[i]), np.ascontiguousarray(qd[i]),
                np.ascontiguousarray(qdd[i]),
            )  # fmt: skip
        idx = np.arange(n)
        for k, x in enumerate(extra):
            out[:, idx, cols + k * n + idx] = x
        return out

    # -- the arm's own constants -------------------------------------------------------------------

    def constants(self, theta=None, *, rotor=None, viscous=None, coulomb=None) -> np.ndarray:
        """The base parameters of an arm: the constant factor of each entry of ``p`` (eq. 22).

        ``p(t) = constants * shapes(t)``, so with exact data eq. (26) recovers it.

        Parameters
        ----------
        theta : array_like, shape (10 n_bodies,), optional
            Inertial parameters in Pinocchio's order per body (``m, m c, I`` about the joint
            frame; ``Inertia.toDynamicParameters``). Default: the model's own inertias.
        rotor : array_like, shape (n_joints,), optional
            Reflected rotor inertias, kg·m². Default: the model's ``armature``.
        viscous : array_like, shape (n_joints,), optional
            Viscous friction, N·m·s/rad. Default 0.
        coulomb : array_like, shape (n_joints,), optional
            Coulomb friction, N·m. Default 0.

        Returns
        -------
        numpy.ndarray, shape (n_unknowns,)
        """
        n = self.n_joints
        bodies = self.model.njoints - 1
        if theta is None:
            theta = np.concatenate(
                [self.model.inertias[k].toDynamicParameters() for k in range(1, bodies + 1)]
            )
        arrays = {}
        for name, value, size, default in (
            ("theta", theta, 10 * bodies, None),
            ("rotor", rotor, n, np.asarray(self.model.armature, dtype=float)),
            ("viscous", viscous, n, np.zeros(n)),
            ("coulomb", coulomb, n, np.zeros(n)),
        ):
            arr = default if value is None else np.asarray(value, dtype=float)
            if arr.shape != (size,) or not np.all(np.isfinite(arr)):
                raise BmcError(
                    f"ModelStructure.constants: {name}: expected {size} finite values, "
                    f"got shape {np.shape(arr)}"
                )
            arrays[name] = arr
        theta = arrays["theta"]
        full_m = np.concatenate((theta, arrays["rotor"])) if self.rotor_inertia else theta
        out = []
        for block, full in zip(self._blocks, (full_m, theta, theta), strict=True):
            out.append(full[block.keep] + block.combination @ full[block.drop])
        if self.viscous:
            out.append(arrays["viscous"])
        if self.coulomb:
            out.append(arrays["coulomb"])
        return np.concatenate(out)

    # -- files -----------------------------------------------------------------------------------

    @classmethod
    def from_file(
        cls,
        path: str | os.PathLike,
        *,
        rotor_inertia: bool = True,
        viscous: bool = True,
        coulomb: bool = True,
        gravity: bool = True,
        friction: FrictionDictionary | None = None,
        reduction: dict | None = None,
    ) -> ModelStructure:
        """The structure of the arm in a URDF (``.urdf``) or MJCF (``.xml``) file.

        Parameters
        ----------
        path : path-like
            The model file (see :func:`load_model`).
        rotor_inertia, viscous, coulomb, gravity : bool, optional
            The switches of :class:`ModelStructure`.
        friction : FrictionDictionary, optional
            Its friction columns.
        reduction : dict, optional
            A reduction :meth:`reduction_arrays` gave for the same file and switches.

        Returns
        -------
        ModelStructure
            With ``source`` the file's path.
        """
        return cls(
            load_model(path),
            rotor_inertia,
            viscous,
            coulomb,
            gravity,
            source=str(Path(path).resolve()),
            friction=friction,
            reduction=reduction,
        )
