"""The one validator of the value types: scalars, integers, per-joint values, finite arrays.

Every message names the field and the value expected: ``Owner.field: expected …, got …``. A number
is an ``int`` or a ``float`` (NumPy's too), never a bool. An integer is a number with no fractional
part: ``3`` and ``3.0`` (as a TOML file may write it) are both 3; ``3.5`` and ``True`` are refused.
"""

from __future__ import annotations

import math
import reprlib
from collections.abc import Callable

import numpy as np

from bmc.errors import BmcError

__all__ = [
    "check_derivatives",
    "finite_array",
    "integer",
    "number",
    "ordered_bounds",
    "per_joint",
    "set_fields",
    "time_series",
]

_REAL = (int, float, np.integer, np.floating)


def set_fields(value: object, **fields) -> None:
    """Set checked fields on a frozen dataclass from its ``__post_init__``.

    Parameters
    ----------
    value : object
        The frozen dataclass instance being constructed.
    **fields
        Field names and their checked (normalised) values.
    """
    for name, checked in fields.items():
        object.__setattr__(value, name, checked)


def number(
    name: str,
    value,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    unit: str = "",
) -> float:
    """Return ``value`` as a finite float in ``[low, high]`` (``(low, high]`` with ``low_open``).

    Parameters
    ----------
    name : str
        The field's name, for the message (``"LearnerSettings.growth"``).
    value : float
        The value to check.
    low, high : float, optional
        Bounds; open at ``low`` with ``low_open``.
    low_open : bool, optional
        Exclude ``low`` itself.
    unit : str, optional
        The unit, for the message (``"s"``).

    Returns
    -------
    float
    """
    ok = isinstance(value, _REAL) and not isinstance(value, bool | np.bool_) and _finite(value)
    ok = ok and (value > low if low_open else value >= low)
    if not (ok and value <= high):
        raise BmcError(f"{name}: expected {_span('a number', low, high, low_open, unit)}, "
                       f"got {reprlib.repr(value)}")  # fmt: skip
    return float(value)


def integer(name: str, value, *, low: int = 0, high: int | None = None) -> int:
    """Return ``value`` as an int in ``[low, high]``.

    Parameters
    ----------
    name : str
        The field's name, for the message.
    value : int
        The value to check: a number with no fractional part (``3`` or ``3.0``), not a bool.
    low : int, optional
        Smallest value allowed.
    high : int, optional
        Largest value allowed; none by default.

    Returns
    -------
    int
    """
    ok = isinstance(value, _REAL) and not isinstance(value, bool | np.bool_) and _finite(value)
    ok = ok and value == int(value)
    if not (ok and value >= low and (high is None or value <= high)):
        span = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise BmcError(f"{name}: expected an integer {span}, got {reprlib.repr(value)}")
    return int(value)


def _finite(value) -> bool:
    """A finite number, and an int that a double can hold (``10**400`` is not)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _span(what: str, low: float, high: float, low_open: bool, unit: str) -> str:
    unit = f" {unit}" if unit else ""
    if high == math.inf:
        return f"{what} {'>' if low_open else '>='} {low:g}{unit}" if low > -math.inf else what
    return f"{what} in {'(' if low_open else '['}{low:g}, {high:g}]{unit}"


def finite_array(name: str, value, shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a float array, checking that it is finite and of ``shape``.

    Parameters
    ----------
    name : str
        The field's name, for the message.
    value : array_like
        The value to check.
    shape : tuple of int or None, optional
        Expected shape; ``None`` entries match any length.

    Returns
    -------
    numpy.ndarray
        A read-only float copy of ``value``.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise BmcError(f"{name}: expected numbers, got {value!r}") from None
    if shape is not None and (
        arr.ndim != len(shape)
        or any(s is not None and s != a for s, a in zip(shape, arr.shape, strict=True))
    ):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise BmcError(f"{name}: expected shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])  # (0, 1), not np.int64
        raise BmcError(f"{name}: expected finite values, found {arr[bad]} at index {bad}")
    arr.setflags(write=False)
    return arr


def per_joint(name: str, value, n: int | None = None, *, allow_zero: bool = False) -> np.ndarray:
    """Return one finite value > 0 (>= 0 with ``allow_zero``) per joint, or raise naming ``name``.

    Parameters
    ----------
    name : str
        The field's name, for the message (``"HybridController.kv"``).
    value : float or array_like
        The values; a single number is every joint's when ``n`` is given.
    n : int, optional
        The number of joints; any number >= 1 when ``None``.
    allow_zero : bool, optional
        Accept zeros.

    Returns
    -------
    numpy.ndarray, shape (n,)
        A read-only float copy.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.full(1, np.nan)  # not numbers: reported below like any other bad value
    if arr.shape == () and n is not None:
        arr = np.full(n, float(arr))
    ok = arr.ndim == 1 and arr.size >= 1 and n in (None, arr.size)
    ok = ok and bool(np.all(np.isfinite(arr)) and np.all(arr >= 0 if allow_zero else arr > 0))
    if not ok:
        sign = ">= 0" if allow_zero else "> 0"
        count = "one per joint" if n is None else f"{n} (one per joint)"
        raise BmcError(f"{name}: expected finite values {sign}, {count}, got {value!r}")
    arr.setflags(write=False)
    return arr


def time_series(owner: str, name: str, value, n: int | None, n_joints: int | None) -> np.ndarray:
    """Return ``value`` as a finite, read-only float array of shape ``(n, n_joints)``.

    Time-major, one row per sample, one column per joint (a trial's angles, torques, ...).

    Parameters
    ----------
    owner, name : str
        The value's owner and field, for the message (``"TrialLog"``, ``"q"``).
    value : array_like, shape (n, n_joints)
        The series.
    n : int or None
        Rows expected; any number when ``None``.
    n_joints : int or None
        Columns expected; any number >= 1 when ``None``.

    Returns
    -------
    numpy.ndarray, shape (n, n_joints)
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise BmcError(f"{owner}.{name}: expected an array of numbers, got {value!r:.60}") from None
    rows_ok = n is None or (arr.ndim == 2 and arr.shape[0] == n)
    cols_ok = arr.ndim == 2 and arr.shape[1] >= 1 and n_joints in (None, arr.shape[1])
    if arr.ndim != 2 or not rows_ok or not cols_ok:
        rows = "N" if n is None else n
        cols = "n_joints" if n_joints is None else n_joints
        raise BmcError(f"{owner}.{name}: expected shape ({rows}, {cols}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        row = int(np.argwhere(~np.isfinite(arr))[0, 0])
        raise BmcError(f"{owner}.{name}: expected finite values, got a non-finite one at row {row}")
    arr.setflags(write=False)
    return arr


def ordered_bounds(owner: str, low_name: str, high_name: str, low, high, *, strict: bool) -> None:
    """Check that lower bounds lie below (``strict``) or at most at their upper bounds.

    Parameters
    ----------
    owner : str
        The table or value the bounds belong to, for the message (``"bounds"``).
    low_name, high_name : str
        The two fields' names.
    low, high : float or array_like
        The bounds, element by element.
    strict : bool
        Require ``low < high``; else ``low <= high``.

    Raises
    ------
    BmcError
        Naming both fields and their values.
    """
    bad = np.asarray(low) >= np.asarray(high) if strict else np.asarray(low) > np.asarray(high)
    if np.any(bad):
        relation = "below" if strict else "at most"
        high_values, low_values = np.round(high, 12).tolist(), np.round(low, 12).tolist()
        raise BmcError(
            f"{owner}.{low_name}: expected values {relation} {owner}.{high_name} "
            f"{high_values}, got {low_values}"
        )


def check_derivatives(
    what: str,
    f: Callable[[np.ndarray], np.ndarray],
    df: Callable[[np.ndarray], np.ndarray],
    ddf: Callable[[np.ndarray], np.ndarray],
    duration: float,
    *,
    n: int = 4001,
) -> None:
    """Check that a user callable is C² on ``[0, duration]`` and that its derivatives agree.

    The first and second derivatives are compared with central differences of the function and of
    its first derivative; a jump in the second derivative is found by refining the grid: for a
    continuous ``f''`` the largest step between neighbours halves with the grid spacing, for a jump
    it stays.

    Parameters
    ----------
    what : str
        Name of the callable, for the message.
    f, df, ddf : callable
        The function and its first two derivatives, vectorised over a 1-D time array.
    duration : float
        End of the interval, s.
    n : int, optional
        Samples of the coarse grid.

    Raises
    ------
    BmcError
        If a value is not finite, a derivative disagrees with the differences, or ``f''`` jumps.
    """
    t = np.linspace(0.0, duration, 2 * n - 1)
    h = t[1] - t[0]
    values = {}
    for label, g in (("value", f), ("first derivative", df), ("second derivative", ddf)):
        y = np.asarray(g(t), dtype=float)
        if y.shape != t.shape:
            raise BmcError(f"{what}: {label} must map shape {t.shape} to {t.shape}, got {y.shape}")
        if not np.all(np.isfinite(y)):
            i = int(np.argmax(~np.isfinite(y)))
            raise BmcError(f"{what}: {label} is not finite at t = {t[i]:.6g} s")
        values[label] = y
    y, dy, ddy = values["value"], values["first derivative"], values["second derivative"]
    fine = np.max(np.abs(np.diff(ddy)))
    coarse = np.max(np.abs(np.diff(ddy[::2])))
    scale = max(float(np.max(np.abs(ddy))), 1e-12)
    # A continuous second derivative halves its largest neighbour step when the grid is refined;
    # a jump keeps it. 0.75 separates the two with margin; 1e-3 of the size ignores rounding.
    if fine > 0.75 * coarse and fine > 1e-3 * scale:
        i = int(np.argmax(np.abs(np.diff(ddy))))
        raise BmcError(
            f"{what}: the second derivative jumps by {fine:.3g} near t = {t[i]:.6g} s; "
            "condition (9)(ii) requires a C² function"
        )
    for label, lower, upper in (("first", y, dy), ("second", dy, ddy)):
        fd = (lower[2:] - lower[:-2]) / (2.0 * h)
        # Central differences are exact to O(h² f'''); 1e-4 of the derivative's size leaves room for
        # that and catches a wrong derivative (an error of a factor or a sign).
        scale = max(float(np.max(np.abs(upper))), 1e-12)
        err = np.abs(fd - upper[1:-1])
        if np.max(err) > 1e-4 * scale + 1e-9:
            i = int(np.argmax(err)) + 1
            raise BmcError(
                f"{what}: the {label} derivative does not match the function at t = {t[i]:.6g} s "
                f"(difference {err[i - 1]:.3g}); the time scale or primitive must be C² with "
                "consistent derivatives"
            )
