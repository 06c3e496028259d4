"""File names derived from motion names: safe on every disk, one name per motion."""

from __future__ import annotations

import hashlib
from urllib.parse import quote

__all__ = ["file_stem"]


# Longer stems are cut and tagged with a hash: most file systems allow 255 bytes per name, and a
# percent-encoded letter takes up to 12 of them.
_MAX_STEM = 120


def file_stem(name: str) -> str:
    """The stem of a file named after a motion: ``name`` itself when it is plain ASCII.

    Letters, digits, ``-``, ``_``, ``.`` and ``~`` stay; every other character (a space, a quote, a
    slash or backslash, a non-ASCII letter) is percent-encoded as in a URL, so two names never
    share a stem and no stem leaves its folder. A leading ``.`` is encoded too (no hidden file, no
    ``..``), and an empty name is ``%``.

    Parameters
    ----------
    name : str
        A motion's name.

    Returns
    -------
    str
        E.g. ``case%20%221%22`` for ``case "1"``; ``a1`` for ``a1``.
    """
    if not name:
        return "%"  # no encoded name is a lone "%"
    stem = quote(name, safe="")
    if stem.startswith("."):
        stem = "%2E" + stem[1:]
    if len(stem) > _MAX_STEM:
        digest = hashlib.sha256(name.encode()).hexdigest()[:16]
        stem = f"{stem[: _MAX_STEM - 17]}-{digest}"
    return stem
