"""Rounding to significant digits: what a writer keeps of a float, and a design's grid values."""

from __future__ import annotations

from collections.abc import Iterable

__all__ = ["significant"]


def significant(values: Iterable[float], digits: int) -> list[float]:
    """``values`` rounded to ``digits`` significant digits, as plain floats.

    Parameters
    ----------
    values : iterable of float
        The numbers.
    digits : int
        Significant digits kept.

    Returns
    -------
    list of float
    """
    return [float(f"{float(v):.{digits}g}") for v in values]
