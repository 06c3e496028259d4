"""Basis manifests (TOML) with one torque CSV per basis motion, and the structure they name."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from bmc.basis import BasisMotion, BasisSet
from bmc.errors import BmcError, FileFormatError
from bmc.files.atomic import atomic_write
from bmc.files.columns import (
    joint_array,
    joint_columns,
    joint_table,
    read_csv,
    write_csv,
)
from bmc.files.limits import joint_limit_keys, read_joint_limits
from bmc.files.names import file_stem
from bmc.files.target import _motion, _motion_table, _primitive, _primitive_table
from bmc.files.toml import _FILE_DIGITS, _load_toml, _Table, _toml_text
from bmc.motion.motion import Motion
from bmc.numerics.rounding import significant
from bmc.structure import (
    FrictionDictionary,
    ModelStructure,
    PaperTwoLink,
    Structure,
    TimeScaleOnly,
)

__all__ = ["basis_files", "file_reference", "listed_files", "load_basis", "save_basis"]


def save_basis(path: str | os.PathLike, basis: BasisSet) -> None:
    """Write a basis set as a TOML manifest with one CSV per motion beside it.

    Parameters
    ----------
    path : path-like
        The manifest; CSVs are written to the same folder as ``<stem>.csv``, the stem being the
        motion's name made safe for a file name (:func:`bmc.files.names.file_stem`); the manifest
        names each.
    basis : BasisSet
        A basis set with a quintic primitive and linear or polynomial time scales. Its structure
        is written as the ``[structure]`` table (none for the default ``paper_two_link``); a
        :class:`~bmc.structure.ModelStructure` must come from a file (``from_file``), which the
        manifest names relative to its own folder when the file lies inside it (absolute
        otherwise), with the structure's switches. Its ``hold_rate_hz``, when set, is written as
        the top-level ``hold_rate_Hz``.
    """
    path = Path(path)
    doc: dict = {}
    if basis.hold_rate_hz is not None:
        doc["hold_rate_Hz"] = basis.hold_rate_hz
    if basis.torque_limit_nm is not None:
        doc["torque_limit_Nm"] = [float(x) for x in basis.torque_limit_nm]
    doc |= joint_limit_keys(basis.joint_limits)
    doc["primitive"] = _primitive_table(basis.primitive)
    structure = _structure_table(basis.structure, path)
    if structure is not None:
        doc["structure"] = structure
    stems = _data_stems(basis)
    doc["motion"] = []
    for b, stem in zip(basis.motions, stems, strict=True):
        m = b.motion
        q = (
            b.q
            if b.q is not None
            else m.at_primitive_time(m.primitive_time(np.minimum(b.t, m.duration))).q
        )
        cols = {"t_s": b.t}
        cols.update(joint_table("q", "rad", q))
        cols.update(joint_table("tau", "Nm", b.tau))
        write_csv(path.parent / f"{stem}.csv", cols)
        table = {**_motion_table(m, _FILE_DIGITS), "data": f"{stem}.csv"}
        if b.tau_error is not None:
            table["tau_error_Nm"] = significant(b.tau_error, _FILE_DIGITS)
        doc["motion"].append(table)
    atomic_write(path, _toml_text(doc))


def _data_stems(basis: BasisSet) -> list[str]:
    """The CSV stems of a basis set's motions, refused if two would share a file on a disk that
    ignores case (macOS, Windows): motion names are unique, their files must be too."""
    stems = [file_stem(b.motion.name) for b in basis.motions]
    seen: dict[str, str] = {}
    for b, stem in zip(basis.motions, stems, strict=True):
        other = seen.setdefault(stem.casefold(), b.motion.name)
        if other != b.motion.name:
            raise BmcError(
                f"basis set: motions {other!r} and {b.motion.name!r} differ only in case; "
                "expected names whose data files differ on every disk"
            )
    return stems


# The switches of the model structure, in the order a manifest lists them.
_MODEL_SWITCHES = ("rotor_inertia", "viscous", "coulomb", "gravity")


def file_reference(source: str | os.PathLike, written_at: str | os.PathLike) -> str:
    """How a file written at ``written_at`` names ``source``.

    Relative when ``source`` sits in the written file's folder tree (the folder moves as one),
    absolute otherwise (a model kept elsewhere stays where it is).

    Parameters
    ----------
    source : path-like
        The file named (a model).
    written_at : path-like
        The file that names it (a manifest, a spec).

    Returns
    -------
    str
        The path with ``/`` separators, as the TOML string's value.
    """
    source = Path(source).resolve()
    folder = Path(written_at).parent.resolve()
    name = source.relative_to(folder) if source.is_relative_to(folder) else source
    return name.as_posix()


def _structure_table(structure: Structure, written_at: Path) -> dict | None:
    """The ``[structure]`` table of a manifest or spec (none for the default paper structure)."""
    if structure == PaperTwoLink():
        return None
    table: dict = {"kind": structure.kind}
    if isinstance(structure, ModelStructure):
        if structure.source is None:
            raise BmcError(
                "structure.model: a model built in code has no file form; build the structure "
                "with ModelStructure.from_file to save the basis set"
            )
        table["model"] = file_reference(structure.source, written_at)
        table.update({k: bool(getattr(structure, k)) for k in _MODEL_SWITCHES})
    if structure.friction is not None:
        table["friction_columns"] = True
        table["friction_speeds_rad_s"] = list(structure.friction.speeds_rad_s)
    return table


def basis_files(path: str | os.PathLike) -> tuple[Path, ...]:
    """The files a basis manifest reads: itself and each motion's CSV.

    Parameters
    ----------
    path : path-like
        A manifest that :func:`load_basis` reads.

    Returns
    -------
    tuple of pathlib.Path
    """
    path = Path(path)
    return listed_files(path, _load_toml(path))


def listed_files(path: Path, doc: dict) -> tuple[Path, ...]:
    """:func:`basis_files` of a manifest already parsed.

    Parameters
    ----------
    path : pathlib.Path
        The manifest.
    doc : dict
        Its parsed TOML.

    Returns
    -------
    tuple of pathlib.Path
    """
    motions = doc.get("motion", [])
    data = [m.get("data") for m in motions if isinstance(m, dict)]
    return (path, *(path.parent / d for d in data if isinstance(d, str)))


def load_basis(path: str | os.PathLike) -> BasisSet:
    """Read a basis set: a TOML manifest and the CSV of each ``[[motion]]`` (docs/formats.md).

    Parameters
    ----------
    path : path-like
        The manifest. ``data`` paths are relative to its folder. An optional ``[structure]``
        table names the structure: ``kind = "paper_two_link"`` (the default when absent),
        ``"time_scale_only"``, or ``"model"`` with ``model = "arm.urdf"`` (a URDF, or an MJCF
        ``.xml``, relative to the manifest; see :class:`~bmc.structure.ModelStructure`) and the
        optional switches ``rotor_inertia``, ``viscous``, ``coulomb``, ``gravity`` (true or
        false, each true when absent). ``paper_two_link`` and ``model`` take
        ``friction_columns = true`` (friction beyond viscous and Coulomb,
        :mod:`bmc.structure.friction`) with optional ``friction_speeds_rad_s``.
        false, each true when absent). An optional top-level ``hold_rate_Hz`` (a number > 0)
        says the records were held at that control rate, each sample over one period (as ILC
        learns them): :attr:`~bmc.basis.BasisSet.hold_rate_hz`; absent, the samples are
        instantaneous torques. An optional top-level ``torque_limit_Nm`` (one number > 0 per
        joint) is the drives' limit (:attr:`~bmc.basis.BasisSet.torque_limit_nm`); optional
        top-level ``joint_min_deg`` and ``joint_max_deg`` (both or neither, one number per joint)
        are the arm's joint range (:attr:`~bmc.basis.BasisSet.joint_limits`).

    Returns
    -------
    BasisSet
    """
    path = Path(path)
    doc = _Table(_load_toml(path), str(path))
    hold = doc.get("hold_rate_Hz", "number", "Hz", required=False)
    if hold is not None and not hold > 0:
        raise FileFormatError(
            f"{path}.hold_rate_Hz: expected a number of Hz > 0 (the control rate the records "
            f"were held at), got {hold:g}"
        )
    limit = doc.get("torque_limit_Nm", "numbers", "N·m, one per joint", required=False)
    limits = read_joint_limits(doc, None)
    primitive = _primitive(doc.get("primitive", "table"))
    structure_table = doc.get("structure", "table", required=False)
    tables = doc.get("motion", "tables")
    doc.done()
    motions, records = [], []
    for t in tables:
        name = t.get("name", "string")
        where = f"{path} motion {name!r}"
        motion = _motion(t, primitive, where, name)
        data = path.parent / t.get("data", "string", "CSV path relative to the manifest")
        tau_error = t.get("tau_error_Nm", "numbers", required=False)
        t.done()
        n = motion.n_joints
        cols = read_csv(
            data, ["t_s", *joint_columns("q", "rad", n), *joint_columns("tau", "Nm", n)]
        )
        motions.append(motion)
        records.append((data, cols, tau_error))
    structure = _structure(structure_table, motions, path)
    if limits is not None and limits.n_joints != structure.n_joints:
        read_joint_limits(doc, structure.n_joints)  # refused, as a spec's, naming the key
    basis = []
    for (data, cols, tau_error), motion in zip(records, motions, strict=True):
        n = motion.n_joints
        try:
            basis.append(
                BasisMotion(
                    motion,
                    cols["t_s"],
                    joint_array(cols, "tau", "Nm", n),
                    joint_array(cols, "q", "rad", n),
                    tau_error,
                )
            )
        except BmcError as exc:
            raise FileFormatError(f"{data}: {exc}") from None
    try:
        return BasisSet(tuple(basis), structure, hold, limit, limits)
    except BmcError as exc:
        raise FileFormatError(f"{path}: {exc}") from None


def _structure(
    table: _Table | None, motions: list[Motion], path: Path, folder: Path | None = None
) -> Structure:
    """The ``[structure]`` table of a file at ``path``; a model file is relative to ``folder``
    (the file's own folder by default)."""
    if table is None:
        return PaperTwoLink()
    kinds = '"paper_two_link", "time_scale_only" or "model"'
    kind = table.get("kind", "string", kinds)
    if kind not in ("paper_two_link", "time_scale_only", "model"):
        raise FileFormatError(f"{path} structure.kind: expected {kinds}, got {kind!r}")
    if kind == "model":
        return _model_structure(table, path, folder=folder)
    friction = _friction(table, path, kind)
    table.done()
    if kind == "paper_two_link":
        return PaperTwoLink(friction)
    return TimeScaleOnly(motions[0])


def _model_structure(
    table: _Table, path: Path, reduction: dict | None = None, folder: Path | None = None
) -> ModelStructure:
    """A ``kind = "model"`` ``[structure]`` table (its reduction given by a saved p-table)."""
    table.get("kind", "string")
    friction = _friction(table, path, "model")
    model = table.get("model", "string", "a .urdf or .xml (MJCF) file relative to the manifest")
    switches = {k: table.get(k, "boolean", default=True, required=False) for k in _MODEL_SWITCHES}
    table.done()
    try:
        return ModelStructure.from_file(
            (folder or path.parent) / model, **switches, friction=friction, reduction=reduction
        )
    except BmcError as exc:
        raise FileFormatError(f"{path}: {exc}") from None


def _friction(table: _Table, path: Path, kind: str) -> FrictionDictionary | None:
    """The friction columns a ``[structure]`` table asks for (``friction_columns``)."""
    on = table.get("friction_columns", "boolean", default=False, required=False)
    speeds = table.get("friction_speeds_rad_s", "numbers", required=False)
    if not on:
        if speeds is not None:
            raise FileFormatError(
                f"{path} structure.friction_speeds_rad_s: given without friction_columns = true"
            )
        return None
    if kind == "time_scale_only":
        raise FileFormatError(
            f"{path} structure.friction_columns: expected false for time_scale_only (its series "
            "C_j(t) already hold each joint's whole friction on the path)"
        )
    try:
        return FrictionDictionary() if speeds is None else FrictionDictionary(tuple(speeds))
    except BmcError as exc:
        raise FileFormatError(f"{path} structure.{exc}") from None
