"""Reading a file's text for a reader: regular files only, UTF-8, one-line errors naming the file.

Every reader of the file layer (TOML, CSV, JSON) reads through :func:`read_text`, so a folder, a
FIFO or a device given where a file is expected is refused with one line instead of blocking or
failing in the parser.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from bmc.errors import FileFormatError

__all__ = ["read_text"]


# What a path is when it is not a regular file, for the message.
_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def read_text(path: str | os.PathLike, kind: str) -> str:
    """The whole text of a regular UTF-8 file.

    Parameters
    ----------
    path : path-like
        The file.
    kind : str
        What the file should be, for messages: ``"TOML"``, ``"CSV"``, ``"JSON"``.

    Returns
    -------
    str
        The text, newlines as written (``"\\r\\n"`` stays; the CSV reader needs it).

    Raises
    ------
    FileFormatError
        If the file is missing, unreadable, not a regular file or not UTF-8: one line naming it.
    """
    path = Path(path)
    try:
        # Non-blocking, so that a FIFO without a writer opens at once and is refused below
        # instead of waiting forever; the flag changes nothing for a regular file.
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except FileNotFoundError:
        raise FileFormatError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise FileFormatError(f"{path}: expected a {kind} file, got a folder") from None
    except PermissionError:
        raise FileFormatError(f"{path}: cannot read the file (permission denied)") from None
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read the file ({exc.strerror})") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        what = next((name for test, name in _KINDS if test(mode)), "not a regular file")
        raise FileFormatError(f"{path}: expected a {kind} file, got {what}")
    with os.fdopen(fd, "rb") as fh:
        data = fh.read()
    try:
        # A byte-order mark (some editors write one) is not part of the text.
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise FileFormatError(
            f"{path}: not a UTF-8 {kind} file (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None
