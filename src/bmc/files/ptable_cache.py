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
- **Scope.** Bases whose reprs are exact: the quintic primitive, linear and polynomial time
  scales, the ``paper_two_link`` and ``time_scale_only`` structures. Others (user callables,
  kinematic models) are computed every time.

The cached table is the computed one, array for array: composing from it gives the same torque.
"""

from __future__ import annotations

import functools
import hashlib
import io
import os
import zipfile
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
from bmc.motion import primitive, time_scale
from bmc.motion.primitive import Quintic
from bmc.motion.time_scale import Linear, Polynomial
from bmc.numerics import interp, poly
from bmc.robust import RobustSettings, RobustTable, robust_p_table
from bmc.structure import PaperTwoLink, TimeScaleOnly, friction, two_link
from bmc.structure import base as structure_base

__all__ = ["cache_path", "cached_p_table", "cached_robust_p_table", "table_key"]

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
    for part in (repr(basis.structure), repr(basis.hold_rate_hz)):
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
    basis: BasisSet, manifest: str | os.PathLike, settings: RobustSettings | None = None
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

    Returns
    -------
    RobustTable
    """
    settings = settings or RobustSettings()
    key = table_key(basis, "robust", settings)
    path = cache_path(manifest, "robust")
    found = _read(path, key, basis, robust=True)
    if found is not None:
        table, extra = found
        fields = {f: extra[f] for f in _ROBUST_FIELDS}
        return RobustTable(table=table, weight=float(extra["weight"]), **fields)
    robust = robust_p_table(basis, settings)
    extra = {f: getattr(robust, f) for f in _ROBUST_FIELDS}
    _write(path, key, robust.table, {"weight": np.array(robust.weight), **extra})
    return robust


def _keyable(basis: BasisSet) -> bool:
    exact_time_scales = all(
        isinstance(b.motion.time_scale, (Linear, Polynomial)) for b in basis.motions
    )
    return (
        isinstance(basis.primitive, Quintic)
        and isinstance(basis.structure, (PaperTwoLink, TimeScaleOnly))
        and exact_time_scales
    )


def _bytes(array) -> bytes:
    a = np.ascontiguousarray(array, dtype=float)
    return repr(a.shape).encode() + a.tobytes()


def _read(
    path: Path, key: str | None, basis: BasisSet, robust: bool = False
) -> tuple[PTable, dict] | None:
    """The cached table and its extra fields, or ``None`` when absent, stale or unreadable."""
    if key is None or not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            fields = {name: data[name] for name in data.files}
        if str(fields.pop("key")) != key:
            return None
        errors = None
        if "sensitivity" in fields:
            errors = ErrorModel(**{f: fields.pop(f, None) for f in _ERROR_FIELDS})
            if errors.sensitivity.shape[:2] != (fields["t"].size, basis.structure.n_unknowns):
                return None
        table = PTable(
            basis.structure,
            basis.primitive,
            fields.pop("t"),
            fields.pop("series"),
            fields.pop("condition"),
            errors,
            fields.pop("friction_coefficients", None),
            basis.hold_rate_hz,
        )
        if robust and not all(f in fields for f in ("weight", *_ROBUST_FIELDS)):
            return None
        return table, fields
    # A damaged or foreign file is a cache miss: recompute, and the write below replaces it.
    except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile, BmcError):
        return None


def _write(path: Path, key: str | None, table: PTable, extra: dict) -> None:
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
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    try:
        atomic_write(path, buffer.getvalue())
    except OSError:
        pass  # a folder that cannot be written leaves the composition uncached, nothing else


@functools.cache
def _code_digest() -> str:
    """SHA-256 of the source of the code that computes a table: any edit of it makes caches stale.

    The package version alone would not do: a checkout between releases changes the numerics
    (the solve of eq. 26, the integral, the cross-validation, a default grid) under one version.
    """
    digest = hashlib.sha256()
    modules = (basis_module, compose_module, robust_module, structure_base, two_link, friction)
    for module in (*modules, time_scale, primitive, interp, poly):
        digest.update(Path(module.__file__).read_bytes())
    return digest.hexdigest()
