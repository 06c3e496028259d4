"""Writing a file whole or not at all: a temporary file in the same folder, then a rename."""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from bmc.errors import BmcError

__all__ = ["atomic_write", "refuse_overwriting"]


# Writing


def atomic_write(
    path: str | os.PathLike, content: str | bytes | Callable[[BinaryIO], object]
) -> None:
    """Write ``content`` to ``path`` whole or not at all.

    A regular file (or a new one) is written through a temporary file in its folder and a
    rename, with the mode a new file gets from the user's umask (an existing file keeps its
    own). A symbolic link is followed: the file it names is replaced, the link stays. A
    character device or FIFO (``/dev/stdout``, a pipe) is written in place, never replaced.

    Parameters
    ----------
    path : path-like
        Destination; its folder is created if missing.
    content : str, bytes or callable
        Text (written as is, no newline translation), bytes, or a function that writes bytes
        to the binary file it is given (a large file streamed, not built in memory first).

    Raises
    ------
    BmcError
        If ``path`` is a folder, socket or other file that cannot take the content.
    OSError
        If the disk refuses (read-only, full): naming ``path``, not the temporary file.
    """
    path = Path(path)
    binary = not isinstance(content, str)
    mode, options = ("wb", {}) if binary else ("w", {"newline": ""})
    try:
        info = os.stat(path)
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    if info is not None and not stat.S_ISREG(info.st_mode):
        if stat.S_ISCHR(info.st_mode) or stat.S_ISFIFO(info.st_mode):
            with open(path, mode, **options) as fh:
                _put(fh, content)
            return
        raise BmcError(f"{path}: expected a file to write, got a folder or special file")
    final = path.resolve() if path.is_symlink() else path
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    try:
        with os.fdopen(fd, mode, **options) as fh:
            _put(fh, content)
        os.chmod(tmp, stat.S_IMODE(info.st_mode) if info is not None else _new_file_mode())
        os.replace(tmp, final)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def refuse_overwriting(out: str | os.PathLike, inputs, *, flag: str = "--out") -> None:
    """Raise :class:`BmcError` if the output ``out`` is one of the ``inputs`` (data would be lost).

    Parameters
    ----------
    out : path-like
        The output file.
    inputs : iterable of path-like
        Files the command reads.
    flag : str, optional
        The option that named ``out``, for the message.
    """
    out = Path(out)
    if not out.exists():
        return
    for source in inputs:
        source = Path(source)
        if source.exists() and os.path.samefile(out, source):
            raise BmcError(f"{flag}: {out} is an input ({source}); expected another file")


def _put(fh, content) -> None:
    """Write ``content`` (text, bytes, or a function that writes to ``fh``) to ``fh``."""
    if callable(content):
        content(fh)
    else:
        fh.write(content)


def _new_file_mode() -> int:
    """The mode ``open(..., "w")`` would give a new file: 0o666 less the umask."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask
