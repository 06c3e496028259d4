"""Progress bars for work that takes more than a few seconds: on a terminal, quiet elsewhere."""

from __future__ import annotations

import sys
from typing import TextIO

from tqdm import tqdm

__all__ = ["progress_bar"]


def progress_bar(
    stream: TextIO | None, *, total: int, label: str, unit: str, initial: int = 0
) -> tqdm:
    """A tqdm bar on ``stream`` when it is a terminal, a silent one otherwise.

    A log file or a pipe gets no bar: what the work prints when it ends is its record.

    Parameters
    ----------
    stream : text stream or None
        Where the bar is drawn (``sys.stderr`` from the command line); none: no bar.
    total : int
        Steps of the whole work.
    label : str
        The bar's label.
    unit : str
        What one step is (``"trial"``, ``"generation"``).
    initial : int, optional
        Steps already done (a resumed run).

    Returns
    -------
    tqdm.tqdm
        Use it as a context manager; ``update`` it per step.
    """
    tty = stream is not None and getattr(stream, "isatty", lambda: False)()
    return tqdm(
        total=total,
        initial=initial,
        desc=label,
        unit=unit,
        file=stream or sys.stderr,
        disable=not tty,
        leave=False,
    )
