"""``bmc ilc init`` / ``bmc ilc step``: learning on a real robot, one trial at a time, via files."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from bmc.files import session
from bmc.files.warm import GUESS

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``bmc ilc init SPEC --state DIR`` or ``bmc ilc step --state DIR --log CSV``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``ilc_command`` (``init`` or ``step``); for ``init`` ``spec``, ``state``,
        ``motion``, ``from_basis`` and ``from_guess``, for ``step`` ``state``, ``log`` and
        ``max_error_rad``.

    Returns
    -------
    int
        0: the session's files are written; 1: the log was taken but learning stopped as
        diverged (one ``bmc: error:`` line says so; no learned feedforward). Errors raise
        :class:`~bmc.errors.BmcError`.
    """
    if args.ilc_command == "init":
        start = GUESS if args.from_guess else args.from_basis
        init = session.init_session(args.spec, args.state, args.motion, start=start)
        for line in init.warnings:
            print(f"bmc: warning: {args.from_basis}: {line}", file=sys.stderr)
        print(
            f"{args.state / 'reference.csv'}: reference; {_start_text(init.start, args)}; "
            f"run trial 0 with {init.first_feedforward}"
        )
        return 0
    report = session.step_session(args.state, args.log, max_error_rad=args.max_error_rad)
    e = report.errors
    print(
        f"trial {report.trial}: RMS velocity error {_per_joint(e.qd_rms)} rad/s; "
        f"RMS angle error {_per_joint(e.q_rms)} rad" + (f"; {e.event}" if e.event else "")
    )
    if report.status == "running":
        print(f"next: run trial {report.trial + 1} with {report.next_feedforward}")
    elif report.next_feedforward is None:
        # The same rule as `bmc learn`: learning that diverged is a failed run, exit 1.
        print(
            f"bmc: error: learning failed: {report.message}; no learned feedforward",
            file=sys.stderr,
        )
        return 1
    else:
        print(f"{report.message}; learned feedforward: {report.next_feedforward}")
    return 0


def _per_joint(values: Sequence[float]) -> str:
    return ", ".join(f"{v:.3g}" for v in values)


def _start_text(start: dict, args: argparse.Namespace) -> str:
    """The start record in words, for the closing line (the basis path as given)."""
    if start["kind"] == "basis":
        return f"first feedforward composed from {args.from_basis} ({start['solver']})"
    if start["kind"] == "guess":
        return "first feedforward from eq. (5) with the law's guess"
    return "first feedforward zero"
