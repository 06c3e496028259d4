"""Plain-text file formats (DESIGN.md §4): basis manifest (TOML) + one CSV per motion, target TOML,
torque CSV. Parsing is strict: unknown keys, missing columns, NaN or inf are errors naming the file,
the field and the expected value. Outputs are written to a temporary file and renamed, so a failed
write leaves no half-written file.
"""

from __future__ import annotations

import csv
import json
import math
import os
import tempfile
import tomllib
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from bmc.compose import BasisMotion, BasisSet, Composition
from bmc.errors import BmcError, FileFormatError
from bmc.motion import Motion
from bmc.primitives import Primitive, Quintic
from bmc.structure import ModelStructure, PaperTwoLink, Structure, TimeScaleOnly
from bmc.timescale import Linear, Polynomial, TimeScale

__all__ = [
    "atomic_write",
    "file_reference",
    "joint_array",
    "joint_columns",
    "joint_table",
    "load_basis",
    "load_target",
    "read_csv",
    "save_basis",
    "save_target",
    "time_scale_to_toml",
    "write_csv",
    "write_torque",
]


# ---------------------------------------------------------------------------------------------
# Writing


def atomic_write(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename.

    Parameters
    ----------
    path : path-like
        Destination; its folder is created if missing.
    text : str
        Content.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def joint_columns(stem: str, unit: str, n_joints: int) -> list[str]:
    """The per-joint column names of bmc's CSVs: ``q1_rad, q2_rad, …`` for ``("q", "rad", n)``.

    Parameters
    ----------
    stem : str
        The quantity: ``"q"``, ``"qd"``, ``"tau"``.
    unit : str
        Its unit as the names spell it: ``"rad"``, ``"rad_s"``, ``"Nm"``.
    n_joints : int
        Number of joints.

    Returns
    -------
    list of str
    """
    return [f"{stem}{j + 1}_{unit}" for j in range(n_joints)]


def joint_table(stem: str, unit: str, values) -> dict[str, np.ndarray]:
    """Per-joint columns for :func:`write_csv`: ``{"q1_rad": values[:, 0], …}``.

    Parameters
    ----------
    stem, unit : str
        As :func:`joint_columns`.
    values : numpy.ndarray, shape (N, n_joints)
        Time-major values.

    Returns
    -------
    dict of str to numpy.ndarray, each shape (N,)
    """
    values = np.asarray(values, dtype=float)
    names = joint_columns(stem, unit, values.shape[1])
    return {name: values[:, j] for j, name in enumerate(names)}


def joint_array(columns: dict[str, np.ndarray], stem: str, unit: str, n_joints: int) -> np.ndarray:
    """The inverse of :func:`joint_table`: per-joint columns of a CSV read back as one array.

    Parameters
    ----------
    columns : dict of str to numpy.ndarray, each shape (N,)
        As :func:`read_csv` returns them.
    stem, unit : str
        As :func:`joint_columns`.
    n_joints : int
        Number of joints.

    Returns
    -------
    numpy.ndarray, shape (N, n_joints)
    """
    return np.column_stack([columns[c] for c in joint_columns(stem, unit, n_joints)])


def write_csv(path: str | os.PathLike, columns: dict[str, np.ndarray]) -> None:
    """Write equal-length columns as a CSV with a header, atomically.

    Parameters
    ----------
    path : path-like
        Destination.
    columns : dict of str to numpy.ndarray, each shape (N,)
        Column name to values; written with 17 significant digits, which read back to the same
        double exactly (a resumed learning run continues bit for bit).
    """
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    lines = [",".join(names)]
    lines.extend(",".join(map(repr, row.tolist())) for row in data)
    atomic_write(path, "\n".join(lines) + "\n")


def write_torque(
    path: str | os.PathLike, composition: Composition, extra: dict | None = None
) -> None:
    """Write a composed torque as ``t_s, tau1_Nm, tau2_Nm, …`` (DESIGN.md §4).

    Parameters
    ----------
    path : path-like
        Destination CSV.
    composition : Composition
        The composed torque.
    extra : dict of str to numpy.ndarray, optional
        More columns to append.
    """
    cols = {"t_s": composition.t}
    cols.update(joint_table("tau", "Nm", composition.tau))
    cols.update(extra or {})
    write_csv(path, cols)


def time_scale_to_toml(ts: TimeScale) -> str:
    """The inline TOML table of a linear or polynomial time scale.

    Parameters
    ----------
    ts : TimeScale
        A :class:`~bmc.timescale.Linear` or :class:`~bmc.timescale.Polynomial`.

    Returns
    -------
    str
        E.g. ``{ kind = "linear", rate = 1.2 }``.
    """
    if isinstance(ts, Linear):
        return f'{{ kind = "linear", rate = {ts.rate!r} }}'
    if isinstance(ts, Polynomial):
        return f'{{ kind = "polynomial", coefficients = {list(ts.coefficients)!r} }}'
    raise BmcError(
        f"time_scale: only linear and polynomial time scales have a file form, got {ts!r}"
    )


def _floats(values: Iterable[float]) -> str:
    # 15 digits drop the rounding of a degree-radian round trip (-29.999999999999996 -> -30.0).
    return "[" + ", ".join(repr(float(f"{float(v):.15g}")) for v in values) + "]"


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


def save_target(path: str | os.PathLike, motion: Motion) -> None:
    """Write a target motion as TOML (``name``, ``scales``, ``start_deg``, ``time_scale``).

    Parameters
    ----------
    path : path-like
        Destination.
    motion : Motion
        A motion with a linear or polynomial time scale.
    """
    text = "\n".join(
        [
            f'name = "{motion.name}"',
            f"scales = {_floats(motion.scales)}",
            f"start_deg = {_floats(np.rad2deg(motion.start))}",
            f"time_scale = {time_scale_to_toml(motion.time_scale)}",
            "",
        ]
    )
    atomic_write(path, text)


# ---------------------------------------------------------------------------------------------
# Reading


def _load_toml(path: Path) -> dict:
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise FileFormatError(f"{path}: file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(f"{path}: not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise FileFormatError(f"{path}: not a UTF-8 TOML file") from None
    except IsADirectoryError:
        raise FileFormatError(f"{path}: expected a TOML file, got a folder") from None


class _Table:
    """A TOML table read strictly: every key must be used, and each read names its place."""

    def __init__(self, data, where: str) -> None:
        if not isinstance(data, dict):
            raise FileFormatError(f"{where}: expected a table, got {type(data).__name__}")
        self.data = data
        self.where = where
        self.used: set[str] = set()

    def get(self, key: str, kind: str, what: str = "", default=None, required: bool = True):
        self.used.add(key)
        if key not in self.data:
            if required:
                raise FileFormatError(f"{self.where}: missing key '{key}' ({what or kind})")
            return default
        value = self.data[key]
        place = f"{self.where}.{key}"
        if kind == "number":
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
            ):
                raise FileFormatError(f"{place}: expected a finite number, got {value!r}")
            return float(value)
        if kind == "string":
            if not isinstance(value, str):
                raise FileFormatError(f"{place}: expected a string, got {value!r}")
            return value
        if kind == "numbers":
            if not isinstance(value, list) or not all(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                for v in value
            ):
                raise FileFormatError(f"{place}: expected a list of finite numbers, got {value!r}")
            return [float(v) for v in value]
        if kind == "table":
            return _Table(value, place)
        if kind == "tables":
            if not isinstance(value, list) or not value:
                raise FileFormatError(f"{place}: expected one or more [[{key}]] tables")
            return [_Table(v, f"{place}[{i}]") for i, v in enumerate(value)]
        raise AssertionError(kind)  # pragma: no cover - programming error

    def done(self) -> None:
        extra = sorted(set(self.data) - self.used)
        if extra:
            raise FileFormatError(f"{self.where}: unknown key '{extra[0]}'")


def _time_scale(table: _Table) -> TimeScale:
    kind = table.get("kind", "string", '"linear" or "polynomial"')
    if kind == "linear":
        ts: TimeScale = Linear(table.get("rate", "number", "a positive number"))
    elif kind == "polynomial":
        ts = Polynomial(tuple(table.get("coefficients", "numbers", "numbers, lowest power first")))
    else:
        raise FileFormatError(
            f'{table.where}.kind: expected "linear" or "polynomial", got {kind!r}'
        )
    table.done()
    return ts


def _primitive(table: _Table) -> Primitive:
    kind = table.get("kind", "string", '"quintic"')
    if kind != "quintic":
        raise FileFormatError(f'{table.where}.kind: expected "quintic", got {kind!r}')
    prim = Quintic(
        math.radians(table.get("amplitude_deg", "number", "degrees")),
        table.get("duration_s", "number", "seconds"),
    )
    table.done()
    return prim


def _motion(table: _Table, primitive: Primitive, where: str, name: str = "") -> Motion:
    scales = table.get("scales", "numbers", "one per joint")
    start = table.get("start_deg", "numbers", "degrees, one per joint")
    if len(start) != len(scales):
        raise FileFormatError(
            f"{where}.start_deg: expected {len(scales)} values (one per joint, as scales), "
            f"got {len(start)}"
        )
    ts = _time_scale(table.get("time_scale", "table"))
    try:
        return Motion.from_degrees(primitive, scales, start, ts, name)
    except BmcError as exc:
        if isinstance(exc, FileFormatError):
            raise
        raise FileFormatError(f"{where}: {exc}") from None


def read_csv(path: str | os.PathLike, required: Iterable[str]) -> dict[str, np.ndarray]:
    """Read a CSV with a header strictly; return the required columns as float arrays.

    Extra columns are allowed and ignored. Every field of a required column must be a finite
    number.

    Parameters
    ----------
    path : path-like
        The CSV file.
    required : iterable of str
        Column names that must be present.

    Returns
    -------
    dict of str to numpy.ndarray, shape (N,)
    """
    path = Path(path)
    required = list(required)
    try:
        with path.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise FileFormatError(f"{path}: file not found") from None
    except UnicodeDecodeError:
        raise FileFormatError(f"{path}: not a text CSV file") from None
    while rows and not any(cell.strip() for cell in rows[-1]):
        rows.pop()
    if not rows:
        raise FileFormatError(f"{path}: empty file; expected a header {','.join(required)}")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in required if c not in header]
    if missing:
        raise FileFormatError(
            f"{path}: missing column '{missing[0]}'; expected columns {', '.join(required)}, "
            f"found {', '.join(header)}"
        )
    index = {c: header.index(c) for c in required}
    out = {c: np.empty(len(rows) - 1) for c in required}
    for r, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise FileFormatError(
                f"{path}: line {r} has {len(row)} fields, the header {len(header)}"
            )
        for c, i in index.items():
            try:
                v = float(row[i])
            except ValueError:
                raise FileFormatError(
                    f"{path}: line {r}, column {c}: expected a number, got {row[i]!r}"
                ) from None
            if not math.isfinite(v):
                raise FileFormatError(
                    f"{path}: line {r}, column {c}: expected a finite number, got {row[i]!r}"
                )
            out[c][r - 2] = v
    if len(rows) < 2:
        raise FileFormatError(f"{path}: no data rows")
    return out


def load_basis(path: str | os.PathLike) -> BasisSet:
    """Read a basis set: a TOML manifest and the CSV of each ``[[motion]]`` (DESIGN.md §4).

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


def load_target(path: str | os.PathLike, primitive: Primitive) -> Motion:
    """Read a target motion: ``scales``, ``start_deg``, ``time_scale`` (and an optional ``name``).

    Parameters
    ----------
    path : path-like
        The target TOML.
    primitive : Primitive
        The basis set's primitive, which the target shares.

    Returns
    -------
    Motion
    """
    path = Path(path)
    doc = _Table(_load_toml(path), str(path))
    name = doc.get("name", "string", default=path.stem, required=False)
    motion = _motion(doc, primitive, str(path), name)
    doc.done()
    return motion
