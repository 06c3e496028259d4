"""The package's exception hierarchy.

Every error bmc raises for bad input or an impossible request is a :class:`BmcError`, so a caller
(and the command line) can catch one type. Messages are one line: they name the field or the
condition, the expected value, and where it failed.
"""

from __future__ import annotations

__all__ = ["BmcError", "DegenerateBasisError", "FileFormatError", "OutsideClassError"]


class BmcError(ValueError):
    """Base class of every error bmc raises for bad input or an impossible request."""


class FileFormatError(BmcError):
    """A basis manifest, target, CSV or other file does not follow its documented format."""


class DegenerateBasisError(BmcError):
    """The basis matrix B(t) of eq. (25) is singular or too badly conditioned to solve eq. (26)."""


class OutsideClassError(BmcError):
    """A target motion is not in the class of motions the basis set and structure can compose."""
