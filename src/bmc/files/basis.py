"""Basis manifests (TOML) with one torque CSV per basis motion, and the structure they name."""

from __future__ import annotations

import json
import math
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
from bmc.files.target import (
    _motion,
    _primitive,
    time_scale_to_toml,
)
from bmc.files.toml import _floats, _load_toml, _Table
from bmc.motion.motion import Motion
from bmc.motion.primitive import Quintic
from bmc.structure import ModelStructure, PaperTwoLink, Structure, TimeScaleOnly

__all__ = ["file_reference", "load_basis", "save_basis"]


def save_basis(path: str | os.PathLike, basis: BasisSet) -> None:
    """Write a basis set as a TOML manifest with one CSV per motion beside it.

    Parameters
    ----------
    path : path-like
        The manifest; CSVs are written to the same folder as ``<name>.csv``.
    basis : BasisSet
        A basis set with a quintic primitive and linear or polynomial time scales. Its structure
        is written as the ``[structure]`` table (none for the default ``paper_two_link``); a
        :class:`~bmc.structure.ModelStructure` must come from a file (``from_file``), which the
        manifest names relative to its own folder when the file lies inside it (absolute
        otherwise), with the structure's switches.
    """
    path = Path(path)
    prim = basis.primitive
    if not isinstance(prim, Quintic):
        raise BmcError(f"primitive: only the quintic has a file form, got {prim!r}")
    parts = [
        "[primitive]",
        'kind = "quintic"',
        f"amplitude_deg = {math.degrees(prim.amplitude)!r}",
        f"duration_s = {prim.duration!r}",
        "",
    ]
    parts += _structure_toml(basis.structure, path)
    for b in basis.motions:
        m = b.motion
        q = (
            b.q
            if b.q is not None
            else m.at_primitive_time(m.primitive_time(np.minimum(b.t, m.duration))).q
        )
        cols = {"t_s": b.t}
        cols.update(joint_table("q", "rad", q))
        cols.update(joint_table("tau", "Nm", b.tau))
        write_csv(path.parent / f"{m.name}.csv", cols)
        parts += [
            "[[motion]]",
            f'name = "{m.name}"',
            f"scales = {_floats(m.scales)}",
            f"start_deg = {_floats(np.rad2deg(m.start))}",
            f"time_scale = {time_scale_to_toml(m.time_scale)}",
            f'data = "{m.name}.csv"',
        ]
        if b.tau_error is not None:
            parts.append(f"tau_error_Nm = {_floats(b.tau_error)}")
        parts.append("")
    atomic_write(path, "\n".join(parts))


# The switches of the model structure, in the order a manifest lists them.
_MODEL_SWITCHES = ("rotor_inertia", "viscous", "coulomb", "gravity")


def file_reference(source: str | os.PathLike, written_at: str | os.PathLike) -> str:
    """How a file written at ``written_at`` names ``source``, as a TOML string.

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
        A TOML basic string, quotes included.
    """
    source = Path(source).resolve()
    folder = Path(written_at).parent.resolve()
    name = source.relative_to(folder) if source.is_relative_to(folder) else source
    # A JSON string is a valid TOML basic string (quotes, backslashes and non-ASCII escaped).
    return json.dumps(name.as_posix())


def _structure_toml(structure: Structure, manifest: Path) -> list[str]:
    """The manifest's ``[structure]`` table (none for the default paper structure)."""
    if isinstance(structure, PaperTwoLink):
        return []
    lines = ["[structure]", f'kind = "{structure.kind}"']
    if isinstance(structure, ModelStructure):
        if structure.source is None:
            raise BmcError(
                "structure.model: a model built in code has no file form; build the structure "
                "with ModelStructure.from_file to save the basis set"
            )
        lines.append(f"model = {file_reference(structure.source, manifest)}")
        lines += [f"{k} = {str(getattr(structure, k)).lower()}" for k in _MODEL_SWITCHES]
    return [*lines, ""]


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
        false, each true when absent).

    Returns
    -------
    BasisSet
    """
    path = Path(path)
    doc = _Table(_load_toml(path), str(path))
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
    return BasisSet(tuple(basis), structure)


def _switch(table: _Table, key: str) -> bool:
    """An optional boolean of the ``[structure]`` table, true when absent."""
    table.used.add(key)
    value = table.data.get(key, True)
    if not isinstance(value, bool):
        raise FileFormatError(f"{table.where}.{key}: expected true or false, got {value!r}")
    return value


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
        model = table.get("model", "string", "a .urdf or .xml (MJCF) file relative to the manifest")
        switches = {k: _switch(table, k) for k in _MODEL_SWITCHES}
        table.done()
        try:
            return ModelStructure.from_file((folder or path.parent) / model, **switches)
        except BmcError as exc:
            raise FileFormatError(f"{path}: {exc}") from None
    table.done()
    if kind == "paper_two_link":
        return PaperTwoLink()
    return TimeScaleOnly(motions[0])
