"""Strict reading of TOML tables: unknown keys, wrong types and non-finite numbers are errors naming
the file and the field.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable
from pathlib import Path

from bmc.errors import FileFormatError

__all__ = []


def _floats(values: Iterable[float]) -> str:
    # 15 digits drop the rounding of a degree-radian round trip (-29.999999999999996 -> -30.0).
    return "[" + ", ".join(repr(float(f"{float(v):.15g}")) for v in values) + "]"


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
