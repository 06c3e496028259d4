"""CSV files of named columns (one column per joint: ``tau1_Nm, tau2_Nm, …``), read strictly."""

from __future__ import annotations

import csv
import io
import math
import os
import re
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from bmc.compose import Composition
from bmc.errors import FileFormatError
from bmc.files.atomic import atomic_write
from bmc.files.text import read_text

__all__ = [
    "joint_array",
    "joint_columns",
    "joint_table",
    "read_csv",
    "read_header",
    "write_csv",
    "write_torque",
]

# A column name as bmc writes them (t_s, q1_rad, tau1_Nm, band1_Nm) or a user might.
_COLUMN_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,31}")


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
        double exactly (a resumed learning run continues bit for bit). Integer columns (a trial
        number) are written as integers.
    """
    names = list(columns)
    values = [np.asarray(columns[n]) for n in names]
    values = [v if v.dtype.kind in "iu" else v.astype(float) for v in values]
    lines = [",".join(names)]
    lines.extend(
        ",".join(map(repr, row)) for row in zip(*(v.tolist() for v in values), strict=True)
    )
    atomic_write(path, "\n".join(lines) + "\n")


def write_torque(
    path: str | os.PathLike, composition: Composition, extra: dict | None = None
) -> None:
    """Write a composed torque as ``t_s, tau1_Nm, tau2_Nm, …`` (docs/formats.md).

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
    rows = _rows(path)
    while rows and not any(cell.strip() for cell in rows[-1]):
        rows.pop()
    if not rows:
        raise FileFormatError(f"{path}: empty file; expected a header {','.join(required)}")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in required if c not in header]
    if missing:
        raise FileFormatError(
            f"{path}: missing column '{missing[0]}'; expected columns {', '.join(required)}, "
            f"{_found(header)}"
        )
    index = {c: header.index(c) for c in required}
    if len(rows) < 2:
        raise FileFormatError(f"{path}: no data rows")
    data = rows[1:]
    out = None
    if all(len(row) == len(header) for row in data):
        try:
            # numpy reads each field as float() does (one call per column, not per field).
            out = {c: np.array([row[i] for row in data], dtype=float) for c, i in index.items()}
        except ValueError:
            out = None
    if out is None or not all(np.isfinite(v).all() for v in out.values()):
        _refuse_fields(path, rows, header, index)
    return out


def _refuse_fields(path: Path, rows: list[list[str]], header: list[str], index: dict) -> None:
    """Raise for the first line, in file order, with a field count or a field that is wrong."""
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
    # numpy refused a field that float() reads (none known): name the file, never return.
    raise FileFormatError(f"{path}: expected finite numbers in columns {', '.join(index)}")


def read_header(path: str | os.PathLike) -> list[str]:
    """The column names of a CSV (its first line), to choose what :func:`read_csv` requires.

    Parameters
    ----------
    path : path-like
        The CSV file.

    Returns
    -------
    list of str
        The names, stripped; empty for an empty file.
    """
    rows = _rows(Path(path))
    return [h.strip() for h in rows[0]] if rows else []


def _found(header: list[str]) -> str:
    """What the first line holds, for a message: its names when it is a header, never content."""
    if len(header) <= 20 and all(_COLUMN_NAME.fullmatch(h) for h in header):
        return f"found {', '.join(header)}"
    return f"found a first line of {len(header)} fields that is not a header of column names"


def _rows(path: Path) -> list[list[str]]:
    """The rows of a CSV file, read whole (a regular UTF-8 file, or one line saying why not)."""
    try:
        return list(csv.reader(io.StringIO(read_text(path, "CSV"), newline="")))
    except csv.Error as exc:
        raise FileFormatError(f"{path}: not a CSV file ({exc})") from None
