"""TOML for every file of bmc: strict reading (:class:`_Table`) and writing with ``tomli-w``.

Reading is strict in one place: every key of a table must be used, and each value is checked for
its kind, the error naming the file and the field in one line:

- ``number``: an integer or a float, finite (``inf``, ``nan`` and integers too large for a
  double are refused); returned as a float.
- ``integer`` (counts, seeds, orders): a number with no fractional part, ``3`` or ``3.0`` (not
  ``3.5``, ``true`` or ``"3"``); returned as an int. Both are the rules of the one validator
  (:mod:`bmc.validation`), so a file and a value built in code are held to the same; the reader
  checks the kind, the value's owner its range.
- ``string``, ``boolean`` (``true``/``false``, not ``1``), ``numbers`` (a list of numbers as
  above, of a given length if asked), ``table`` and ``tables`` (``[[key]]``).

Writing builds a plain dict and hands it to ``tomli_w``, which quotes and escapes every key and
string; comment lines for the top of a file are written before it.
"""

from __future__ import annotations

import difflib
import math
import reprlib
import tomllib
from collections.abc import Sequence
from pathlib import Path

import tomli_w

from bmc.errors import BmcError, FileFormatError
from bmc.files.text import read_text
from bmc.validation import integer, number

__all__ = []


# Significant digits of the numbers a writer rounds (the rest are written exactly, by ``repr``).
# Motions in targets and manifests: 15 digits drop the noise of a degree-radian round trip
# (-29.999999999999996 -> -30.0) and keep every digit a person or the p-table needs.
_FILE_DIGITS = 15


# Writing


def _comments(header: Sequence[str]) -> str:
    """TOML comment lines: ``# line`` each, ``#`` for an empty one.

    A comment ends at a newline and may hold no other control character but a tab: a line
    break inside an entry starts a new comment line, and other control characters are written
    as their ``\\uXXXX`` escape (a comment is read, never parsed).
    """
    lines = []
    for entry in header:
        for line in entry.splitlines() or [""]:
            text = "".join(
                c if c == "\t" or (c >= " " and c != "\x7f") else f"\\u{ord(c):04x}" for c in line
            )
            lines.append(f"# {text}" if text else "#")
    return "".join(f"{line}\n" for line in lines)


def _toml_text(doc: dict, header: Sequence[str] = ()) -> str:
    """The TOML text of ``doc`` (plain dicts, lists, strings, numbers, booleans), comments first.

    Raises
    ------
    TypeError
        If a value has no TOML form (a programming error: writers build plain values).
    """
    return _comments(header) + tomli_w.dumps(doc)


# Reading


def _load_toml(path: Path) -> dict:
    """Parse a TOML file: one line naming the file for anything that is not one."""
    return _parse_toml(read_text(path, "TOML"), path)


def _parse_toml(text: str, path: Path) -> dict:
    """Parse the TOML text of the file at ``path`` (named in errors)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(f"{path}: not valid TOML ({exc})") from None
    except RecursionError:
        # tomllib parses nested arrays and inline tables recursively.
        raise FileFormatError(
            f"{path}: not a bmc file: arrays or tables nested too deeply to read"
        ) from None


# Values in messages: short and on one line, however long or deep the value is.
_SHOWN = reprlib.Repr()
_SHOWN.maxlevel, _SHOWN.maxlist, _SHOWN.maxdict, _SHOWN.maxstring, _SHOWN.maxother = 2, 6, 4, 60, 60


def _shown(value) -> str:
    return _SHOWN.repr(value)


def _number(place: str, value) -> float:
    """``value`` as a finite float, by the one validator's rule (bmc.validation.number)."""
    try:
        return number(place, value)
    except (BmcError, OverflowError):  # OverflowError: an integer beyond a double's range
        raise FileFormatError(f"{place}: expected a finite number, got {_shown(value)}") from None


def _integer(place: str, value) -> int:
    """``value`` as an int, by the one validator's rule (bmc.validation.integer), any sign."""
    try:
        return integer(place, value, low=-math.inf)
    except (BmcError, OverflowError):
        raise FileFormatError(
            f"{place}: expected an integer (a number with no fractional part), got {_shown(value)}"
        ) from None


class _Table:
    """A TOML table read strictly: every key must be used, and each read names its place."""

    def __init__(self, data, where: str) -> None:
        if not isinstance(data, dict):
            raise FileFormatError(f"{where}: expected a table, got {_shown(data)}")
        self.data = data
        self.where = where
        self.used: set[str] = set()

    def get(
        self,
        key: str,
        kind: str,
        what: str = "",
        default=None,
        required: bool = True,
        length: int | None = None,
    ):
        self.used.add(key)
        if key not in self.data:
            if required:
                # A key of the file close to the missing one is most likely it, misspelt.
                near = difflib.get_close_matches(key, [str(k) for k in self.data], n=1)
                hint = f"; the file has {near[0]!r}: misspelt?" if near else ""
                raise FileFormatError(f"{self.where}: missing key '{key}' ({what or kind}){hint}")
            return default
        value = self.data[key]
        place = f"{self.where}.{key}"
        if kind == "number":
            return _number(place, value)
        if kind == "integer":
            return _integer(place, value)
        if kind == "string":
            if not isinstance(value, str):
                raise FileFormatError(f"{place}: expected a string, got {_shown(value)}")
            return value
        if kind == "boolean":
            if not isinstance(value, bool):
                raise FileFormatError(f"{place}: expected true or false, got {_shown(value)}")
            return value
        if kind == "numbers":
            if not isinstance(value, list):
                raise FileFormatError(
                    f"{place}: expected a list of finite numbers, got {_shown(value)}"
                )
            try:
                numbers = [_number(place, v) for v in value]
            except FileFormatError:
                raise FileFormatError(
                    f"{place}: expected a list of finite numbers, got {_shown(value)}"
                ) from None
            if length is not None and len(value) != length:
                raise FileFormatError(
                    f"{place}: expected {length} values ({what or kind}), got {_shown(value)}"
                )
            return numbers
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
            known = ", ".join(sorted(self.used))
            raise FileFormatError(
                f"{self.where}: unknown key {_shown(extra[0])} (expected {known})"
            )
