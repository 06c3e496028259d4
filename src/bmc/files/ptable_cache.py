"""A p-table cache beside a basis manifest: robust composition's cross-validation done once.

Robust composition (:func:`bmc.robust.robust_p_table`) cross-validates its weight over
leave-one-motion-out fits: most of a ``bmc compose`` run, and the same for every target of a
basis. The cache keeps the finished table in one ``.npz`` file beside the manifest
(``basis.toml`` → ``basis.robust.npz``, ``basis.plain.npz``), so that composing the next target
reads it instead.

Design:

- **Key.** A SHA-256 over the package version, the source of the modules that compute a table
  (an edit of the numerics makes every cache stale), the solver and its settings (their
  ``repr``), the structure, the records' hold rate and the primitive (``repr``) and, per basis
  motion, its parameters and the bytes of its loaded arrays (``t``, ``tau``, ``q``,
  ``tau_error``). The key is of the *loaded* basis, not of the files' text, so that a manifest
  edited to the same values still hits, and any change of the data, the solver settings or the
  code misses. The file stores its key; a file whose key differs is stale.
- **Reading.** ``numpy.load`` with ``allow_pickle=False``: the file holds numeric arrays and one
  string array only. A file that cannot be read, lacks a field or has a field of the wrong shape
  is treated as absent (the table is recomputed and the file rewritten), never as an error: a
  cache must not stop a composition.
- **Writing.** Whole or not at all: a temporary file in the same folder, then a rename. A folder
  that cannot be written (a read-only basis) leaves the composition uncached.
- **Error model.** A robust table's error model (what a band is computed from, ~400 MB for a
  seven-joint arm) is computed, written and read only where a band is asked for: a file without
  one serves compositions, and is a miss (recomputed and replaced by a full one) for a band.
- **Scope.** Bases whose reprs are exact: the quintic primitive, linear and polynomial time
  scales, the ``paper_two_link`` and ``time_scale_only`` structures, and the ``model`` structure
  read from a file (keyed by the SHA-256 of the model file's bytes, its switches and friction
  columns: the structure is a function of them). Others (user callables, models built in code)
  are computed every time.
- **Saved tables.** :func:`save_table` writes the same fields to a file of the user's choice
  (``bmc table``), with what composing needs without the basis: the primitive, the structure
  (its model file named by absolute path and digest), the basis motions' parameters (for the
  warnings of a target beyond them), the manifest's path and the SHA-256 of the basis' files.
  :func:`load_table` checks them (``bmc compose --table``).

The cached table is the computed one, array for array: composing from it gives the same torque.
"""

from __future__ import annotations

import functools
import hashlib
import os
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bmc import __version__
from bmc import basis as basis_module
from bmc import compose as compose_module
from bmc import robust as robust_module
from bmc.basis import BasisSet, ErrorModel
from bmc.compose import PTable, p_table
from bmc.errors import BmcError
from bmc.files.atomic import atomic_write
from bmc.files.limits import joint_limit_keys, read_joint_limits
from bmc.files.target import _motion_table, _primitive_table
from bmc.files.toml import _load_toml, _toml_text
from bmc.motion import primitive, time_scale
from bmc.motion.limits import JointLimits
from bmc.motion.primitive import Quintic
from bmc.motion.time_scale import Linear, Polynomial
from bmc.numerics import blas, interp, poly
from bmc.robust import RobustSettings, RobustTable, robust_p_table
from bmc.structure import ModelStructure, PaperTwoLink, TimeScaleOnly, friction, two_link
from bmc.structure import base as structure_base
from bmc.structure import model as structure_model

__all__ = [
    "SavedTable",
    "basis_digest",
    "cache_path",
    "cached_p_table",
    "cached_robust_p_table",
    "load_table",
    "save_table",
    "table_key",
]

# Bumped when the file's fields change, so that older files read as stale.
_FORMAT = "bmc-ptable-1"

_ERROR_FIELDS = (
    "sensitivity",
    "row_error",
    "prior_sensitivity",
    "coefficient_covariance",
    "model_t",
    "model_error",
    "form_misfit",
)
_ROBUST_FIELDS = ("weights", "cv_error", "motion_cv_error", "coefficients", "scale")


def cache_path(manifest: str | os.PathLike, solver: str) -> Path:
    """The cache file of a manifest for a solver: beside it, ``<stem>.<solver>.npz``.

    Parameters
    ----------
    manifest : path-like
        The basis manifest (``basis.toml``).
    solver : str
        ``"plain"`` or ``"robust"``.

    Returns
    -------
    pathlib.Path
    """
    manifest = Path(manifest)
    return manifest.with_name(f"{manifest.stem}.{solver}.npz")


def table_key(basis: BasisSet, solver: str, settings: object = None) -> str | None:
    """The cache key of a basis under a solver, or ``None`` when the basis cannot be keyed.

    Parameters
    ----------
    basis : BasisSet
        The loaded basis.
    solver : str
        ``"plain"`` or ``"robust"``.
    settings : object, optional
        The solver's settings; their ``repr`` enters the key.

    Returns
    -------
    str or None
        Hex SHA-256; ``None`` for a basis outside the cache's scope (see the module note).
    """
    if not _keyable(basis):
        return None
    digest = hashlib.sha256()
    for part in (_FORMAT, __version__, _code_digest(), solver, repr(settings)):
        digest.update(part.encode() + b"\0")
    for part in (_structure_key(basis.structure), repr(basis.hold_rate_hz)):
        digest.update(part.encode() + b"\0")
    digest.update(repr(basis.primitive).encode() + b"\0")
    for b in basis.motions:
        m = b.motion
        digest.update(f"{m.name!r} {m.time_scale!r}".encode() + b"\0")
        for array in (m.scales, m.start, b.t, b.tau, b.q, b.tau_error):
            digest.update(b"-" if array is None else _bytes(array))
    return digest.hexdigest()


def cached_p_table(basis: BasisSet, manifest: str | os.PathLike) -> PTable:
    """:func:`bmc.compose.p_table` of ``basis``, read from its cache when fresh, else computed.

    Parameters
    ----------
    basis : BasisSet
        The basis loaded from ``manifest``.
    manifest : path-like
        Its manifest; the cache lives beside it (:func:`cache_path`).

    Returns
    -------
    PTable
    """
    key = table_key(basis, "plain")
    found = _read(cache_path(manifest, "plain"), key, basis)
    if found is not None:
        return found[0]
    table = p_table(basis)
    _write(cache_path(manifest, "plain"), key, table, {})
    return table


def cached_robust_p_table(
    basis: BasisSet,
    manifest: str | os.PathLike,
    settings: RobustSettings | None = None,
    *,
    errors: bool = True,
) -> RobustTable:
    """:func:`bmc.robust.robust_p_table` of ``basis``, read from its cache when fresh.

    Parameters
    ----------
    basis : BasisSet
        The basis loaded from ``manifest``.
    manifest : path-like
        Its manifest; the cache lives beside it (:func:`cache_path`).
    settings : RobustSettings, optional
        The solver's settings (defaults as :func:`~bmc.robust.robust_p_table`'s).
    errors : bool, optional
        Whether the table needs its error model (a band). Without it the error model is
        neither read from the cache nor computed (the table has ``errors = None``); a cache
        written without one is a miss when it is asked for, and is replaced by one with it.

    Returns
    -------
    RobustTable
    """
    settings = settings or RobustSettings()
    key = table_key(basis, "robust", settings)
    path = cache_path(manifest, "robust")
    found = _read(path, key, basis, robust=True, errors=errors)
    if found is not None:
        table, extra = found
        fields = {f: extra[f] for f in _ROBUST_FIELDS}
        return RobustTable(table=table, weight=float(extra["weight"]), **fields)
    robust = robust_p_table(basis, settings, errors=errors)
    extra = {f: getattr(robust, f) for f in _ROBUST_FIELDS}
    _write(path, key, robust.table, {"weight": np.array(robust.weight), **extra})
    return robust


def _keyable(basis: BasisSet) -> bool:
    exact_time_scales = all(
        isinstance(b.motion.time_scale, (Linear, Polynomial)) for b in basis.motions
    )
    structure = basis.structure
    from_file = isinstance(structure, ModelStructure) and structure.source is not None
    return (
        isinstance(basis.primitive, Quintic)
        and (isinstance(structure, (PaperTwoLink, TimeScaleOnly)) or from_file)
        and exact_time_scales
    )


def _structure_key(structure) -> str:
    """The structure's part of the key: its repr, or for a model its file's digest and options
    (a model's repr would print the Pinocchio object, not what the structure derives from)."""
    if not isinstance(structure, ModelStructure):
        return repr(structure)
    options = [getattr(structure, k) for k in ("rotor_inertia", "viscous", "coulomb", "gravity")]
    return f"model {_file_digest(structure.source)} {options} {structure.friction!r}"


def _file_digest(path) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as exc:
        raise BmcError(f"{path}: cannot read it ({exc.strerror or exc})") from None


def _bytes(array) -> bytes:
    a = np.ascontiguousarray(array, dtype=float)
    return repr(a.shape).encode() + a.tobytes()


def _read(
    path: Path, key: str | None, basis: BasisSet, robust: bool = False, errors: bool = True
) -> tuple[PTable, dict] | None:
    """The cached table and its extra fields, or ``None`` when absent, stale or unreadable, or
    without the error model that ``errors`` asks for (which is not read when not asked for)."""
    if key is None or not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["key"]) != key or (errors and "sensitivity" not in data.files):
                return None
            names = [n for n in data.files if n != "key" and (errors or n not in _ERROR_FIELDS)]
            fields = {name: data[name] for name in names}
        model = None
        if "sensitivity" in fields:
            model = ErrorModel(**{f: fields.pop(f, None) for f in _ERROR_FIELDS})
            if model.sensitivity.shape[:2] != (fields["t"].size, basis.structure.n_unknowns):
                return None
        table = PTable(
            basis.structure,
            basis.primitive,
            fields.pop("t"),
            fields.pop("series"),
            fields.pop("condition"),
            model,
            fields.pop("friction_coefficients", None),
            basis.hold_rate_hz,
        )
        if robust and not all(f in fields for f in ("weight", *_ROBUST_FIELDS)):
            return None
        return table, fields
    # A damaged or foreign file is a cache miss: recompute, and the write below replaces it.
    except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile, BmcError):
        return None


def _write(path: Path, key: str | None, table: PTable, extra: dict, quiet: bool = True) -> None:
    if key is None:
        return
    arrays = {"key": np.array(key), "t": table.t, "series": table.series}
    arrays["condition"] = table.condition
    if table.friction_coefficients is not None:
        arrays["friction_coefficients"] = table.friction_coefficients
    if table.errors is not None:
        for f in _ERROR_FIELDS:
            value = getattr(table.errors, f)
            if value is not None:
                arrays[f] = value
    arrays.update(extra)
    try:
        # Streamed into the temporary file: a robust table of seven joints is ~400 MB, and
        # building it in memory first cost two more copies of it.
        atomic_write(path, lambda fh: np.savez(fh, **arrays))
    except OSError:
        if not quiet:
            raise
        # A folder that cannot be written leaves the composition uncached, nothing else.


@functools.cache
def _code_digest() -> str:
    """SHA-256 of the source of the code that computes a table: any edit of it makes caches stale.

    The package version alone would not do: a checkout between releases changes the numerics
    (the solve of eq. 26, the integral, the cross-validation, a default grid) under one version.
    """
    digest = hashlib.sha256()
    modules = (
        basis_module,
        compose_module,
        robust_module,
        structure_base,
        two_link,
        friction,
        structure_model,
    )
    for module in (*modules, time_scale, primitive, interp, poly, blas):
        digest.update(Path(module.__file__).read_bytes())
    return digest.hexdigest()


# -- saved tables (bmc table, bmc compose --table) -------------------------------------------------

_SAVED_FORMAT = "bmc-table-1"
# Digits of the motions' parameters in a saved table: a double's round trip.
_EXACT_DIGITS = 17


@dataclass(frozen=True, eq=False)
class SavedTable:
    """A p-table read back by :func:`load_table`, with what composing from it needs.

    Parameters
    ----------
    table : PTable
        The table (its error model only when asked for).
    motions : tuple of Motion
        The basis motions' parameters (no torques): what :func:`bmc.basis.beyond_motions`
        compares a target with.
    solver : str
        ``"plain"`` or ``"robust"``.
    weight : float or None
        The robust composition's weight, N·m (``None`` for the plain solve).
    manifest : str
        The basis manifest the table was made from, as :func:`save_table` was given it
        (resolved).
    joint_limits : JointLimits or None
        The manifest's joint range (``joint_min_deg``, ``joint_max_deg``), when it gives one.
    """

    table: PTable
    motions: tuple
    solver: str
    weight: float | None
    manifest: str
    joint_limits: JointLimits | None = None


def basis_digest(manifest: str | os.PathLike) -> str:
    """SHA-256 of the bytes of a basis' files: the manifest, each motion's CSV and its model.

    Parameters
    ----------
    manifest : path-like
        The basis manifest.

    Returns
    -------
    str
        Hex digest; any edit of any of the files changes it.

    Raises
    ------
    BmcError
        If a file cannot be read.
    """
    from bmc.files.basis import listed_files

    digest = hashlib.sha256()
    doc = _load_toml(Path(manifest))  # once: the motions' files and the model's
    files = list(listed_files(Path(manifest), doc))
    structure = doc.get("structure", {})
    if isinstance(structure, dict) and isinstance(structure.get("model"), str):
        files.append(Path(manifest).parent / structure["model"])
    for part in _file_digests(files):
        digest.update(part.encode() + b"\0")
    return digest.hexdigest()


def _file_digests(paths: list[Path]) -> list[str]:
    """:func:`_file_digest` of each file, in order, on two threads: hashlib and file reads
    release the GIL, so that a basis' records (~10 MB for six joints, ~8 ms of SHA-256) hash in
    ~60 % of the time when a second core is free. A file that cannot be read raises as the
    first such file in order would (``map`` re-raises the first failure in order, of any type).
    """
    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(_file_digest, paths))


def save_table(
    path: str | os.PathLike,
    basis: BasisSet,
    manifest: str | os.PathLike,
    table: PTable,
    robust: RobustTable | None = None,
) -> None:
    """Write a p-table to ``path`` (``.npz``) with what composing from it needs (module note).

    Parameters
    ----------
    path : path-like
        The file to write, whole or not at all.
    basis : BasisSet
        The basis the table was computed from (loaded from ``manifest``).
    manifest : path-like
        Its manifest: its path and :func:`basis_digest` are stored.
    table : PTable
        The table (plain or ``robust.table``).
    robust : RobustTable, optional
        The robust composition that made ``table``.

    Raises
    ------
    BmcError
        If the basis cannot be keyed (a structure built in code, a primitive or time scale
        without an exact form), or the file cannot be written.
    """
    from bmc.files.basis import _structure_table

    solver = "plain" if robust is None else "robust"
    settings = None if robust is None else RobustSettings()
    key = table_key(basis, solver, settings)
    if key is None:
        raise BmcError(
            "bmc table: this basis has no exact file form (a quintic primitive, linear or "
            "polynomial time scales and a structure from a file are needed)"
        )
    path = Path(path)
    doc: dict = {"primitive": _primitive_table(basis.primitive)}
    structure = _structure_table(basis.structure, path)
    if structure is not None:
        if "model" in structure:  # wherever the table goes, the model stays where it is
            structure["model"] = Path(basis.structure.source).resolve().as_posix()
        doc["structure"] = structure
    doc |= joint_limit_keys(basis.joint_limits)
    doc["motion"] = [_motion_table(b.motion, _EXACT_DIGITS) for b in basis.motions]
    extra = {
        "format": np.array(_SAVED_FORMAT),
        "solver": np.array(solver),
        "manifest": np.array(str(Path(manifest).resolve())),
        "basis_digest": np.array(basis_digest(manifest)),
        "description": np.array(_toml_text(doc)),
    }
    if isinstance(basis.structure, ModelStructure):
        extra["model_digest"] = np.array(_file_digest(basis.structure.source))
        # The reduction the table was solved with: reading it back skips deriving it again.
        reduction = basis.structure.reduction_arrays().items()
        extra.update({f"reduction_{k}": v for k, v in reduction})
    if basis.hold_rate_hz is not None:
        extra["hold_rate_hz"] = np.array(basis.hold_rate_hz)
    if robust is not None:
        extra["weight"] = np.array(robust.weight)
    try:
        _write(path, key, table, extra, quiet=False)
    except OSError as exc:
        raise BmcError(f"{path}: cannot write the table ({exc.strerror or exc})") from None


def load_table(
    path: str | os.PathLike, *, manifest: str | os.PathLike | None = None, errors: bool = False
) -> SavedTable:
    """Read a table :func:`save_table` wrote, checking that it still belongs to its basis.

    Only the fields composing needs are read (``numpy.load``, ``allow_pickle=False``): the
    error model, the largest part, only with ``errors``; not the key or the robust solve's
    cross-validation record.

    Parameters
    ----------
    path : path-like
        The ``.npz`` file.
    manifest : path-like, optional
        The basis manifest the table must come from: its files' digest must be the stored one.
        Without it, the stored manifest is checked when it still exists (a table may travel
        without its basis).
    errors : bool, optional
        Read the error model too (for a band).

    Returns
    -------
    SavedTable

    Raises
    ------
    BmcError
        If the file is not such a table, its model file changed, or its basis' files differ
        from those it was made from.
    """
    import tomllib

    from bmc.files.basis import _model_structure, _structure
    from bmc.files.target import _motion, _primitive
    from bmc.files.toml import _Table

    path = Path(path)
    where = f"--table {path}"
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise BmcError(f"{where}: not a table bmc table wrote ({exc})") from None
    with data:
        names = set(data.files)
        needed = {"format", "key", "t", "series", "condition", "description", "basis_digest"}
        try:
            if not needed <= names or str(data["format"]) != _SAVED_FORMAT:
                raise ValueError
            # Each field read costs ~0.2 ms (a zip member and its header): the key and the
            # cross-validation's record are not needed to compose.
            unread = {"key", *_ROBUST_FIELDS, *(() if errors else _ERROR_FIELDS)}
            fields = {n: data[n] for n in names - unread}
        except (ValueError, KeyError, zipfile.BadZipFile, OSError):
            raise BmcError(
                f"{where}: not a table bmc table wrote (format {_SAVED_FORMAT})"
            ) from None
    stored = Path(str(fields["manifest"]))
    check = Path(manifest) if manifest is not None else (stored if stored.is_file() else None)
    if check is not None and basis_digest(check) != str(fields["basis_digest"]):
        raise BmcError(
            f"{where}: made from another basis than {check}, or its files changed since: "
            "rerun bmc table"
        )
    doc = _Table(tomllib.loads(str(fields["description"])), where)
    primitive = _primitive(doc.get("primitive", "table"))
    structure_table = doc.get("structure", "table", required=False)
    motions = [
        _motion(m, primitive, where, m.get("name", "string")) for m in doc.get("motion", "tables")
    ]
    if structure_table is not None and "model_digest" in fields:
        model = Path(structure_table.data.get("model", ""))
        if not model.is_file() or _file_digest(model) != str(fields["model_digest"]):
            raise BmcError(f"{where}: its model {model} is missing or changed: rerun bmc table")
    if "model_digest" in fields:
        reduction = {k[10:]: v for k, v in fields.items() if k.startswith("reduction_")}
        structure = _model_structure(structure_table, path, reduction)
    else:
        structure = _structure(structure_table, motions, path)
    hold = float(fields["hold_rate_hz"]) if "hold_rate_hz" in fields else None
    errors_model = None
    if errors and "sensitivity" in fields:
        errors_model = ErrorModel(**{f: fields.get(f) for f in _ERROR_FIELDS})
    try:
        table = PTable(
            structure,
            primitive,
            fields["t"],
            fields["series"],
            fields["condition"],
            errors_model,
            fields.get("friction_coefficients"),
            hold,
        )
    except BmcError as exc:
        raise BmcError(f"{where}: {exc}") from None
    weight = float(fields["weight"]) if "weight" in fields else None
    limits = read_joint_limits(doc, structure.n_joints, source=str(stored))  # the manifest's
    return SavedTable(table, tuple(motions), str(fields["solver"]), weight, str(stored), limits)
