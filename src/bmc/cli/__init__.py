"""The ``bmc`` command: compose, check, retime, design, bench, demo, learn, ilc init / ilc step.

:mod:`bmc.cli.parser` holds the arguments and imports nothing numerical; each command runs in its
own module, ``bmc.cli.<command>``, imported only when that command is chosen. Every failure prints
one line ``bmc: error: …`` to stderr and exits with status 2; ``bmc check`` exits with 1 when the
basis or the target is not composable.
"""

from __future__ import annotations

import importlib
import os
import sys

from bmc.cli.parser import build_parser
from bmc.errors import BmcError

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """Run the ``bmc`` command.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; defaults to ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: 0 success, 1 not composable (``check``), 2 error.
    """
    args = build_parser().parse_args(argv)
    # numba's parallel loops (the design's search) leave their OpenMP threads spinning between
    # calls: a quarter of `bmc design`'s CPU time for the same result and wall time (measured).
    # Read once, when the first parallel loop starts; a user's own setting wins.
    os.environ.setdefault("OMP_WAIT_POLICY", "passive")
    try:
        # Inside the try: a command module that reads a file as it loads fails as one line too.
        command = importlib.import_module(f"bmc.cli.{args.command}")
        return command.run(args)
    except BmcError as exc:
        print(f"bmc: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"bmc: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
