"""The ``bmc`` command's argument parser: every subcommand, flag and help text.

It imports nothing numerical (no numpy, no bmc math): ``bmc --help`` and a mistyped flag answer
in about the time the interpreter takes to start. The names it offers come from
:mod:`bmc.plants.conditions`; each subcommand's work is in its own module, ``bmc.cli.<command>``,
imported only when that command runs.
"""

from __future__ import annotations

import argparse
import math
import sys
from enum import StrEnum
from pathlib import Path

from bmc.errors import BmcError
from bmc.plants.conditions import (
    DEMO_CONDITIONS,
    DEMO_TRIALS,
    MUJOCO_CONDITION,
    PLANTS,
    ROBOT_NAMES,
)

__all__ = ["COMMANDS", "Solver", "add_design_parser", "build_parser", "check_model"]


class Solver(StrEnum):
    """``--solver``: robust composition (:mod:`bmc.robust`), eq. (26)'s plain solve, or the
    robust one where the structure has a fitted form of ``p`` to regularise toward."""

    AUTO = "auto"
    ROBUST = "robust"
    PLAIN = "plain"


#: The subcommands; ``bmc.cli.<name>.run(args)`` runs each.
COMMANDS = (
    "compose", "check", "retime", "table", "design", "bench", "demo", "sweep", "learn", "ilc",
)  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """Build the ``bmc`` parser with every subcommand.

    Returns
    -------
    argparse.ArgumentParser
        Its ``parse_args`` sets ``command`` (one of :data:`COMMANDS`) and the command's options;
        bad arguments print one line ``bmc: error: …`` and exit with status 2.
    """
    parser = _Parser(
        prog="bmc", description="Feedforward torques by basis-motion torque composition."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    _add_compose(sub)
    _add_check(sub)
    _add_retime(sub)
    _add_table(sub)
    add_design_parser(sub)
    _add_bench(sub)
    _add_demo(sub)
    _add_sweep(sub)
    _add_learn(sub)
    _add_ilc(sub)
    return parser


def add_design_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``design`` command to the ``bmc`` parser's subparsers.

    The parsed arguments are ``envelope`` and ``out`` (both :class:`pathlib.Path`); the handler is
    ``bmc.cli.design.main_design(args.envelope, args.out)``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``parser.add_subparsers()``.

    Returns
    -------
    argparse.ArgumentParser
        The ``design`` subparser.
    """
    p = subparsers.add_parser(
        "design",
        help="choose basis motions that keep noise amplification low; write a learning spec",
        description="Choose basis motions within ENVELOPE's bounds that minimise the worst-case "
        "noise amplification of composition for its targets, and write a learning spec that "
        "`bmc learn` runs. Compares with the paper's Table I basis.",
    )
    p.add_argument("envelope", type=Path, help="design envelope (TOML); see bmc.design")
    p.add_argument("--out", required=True, type=Path, help="learning spec to write (TOML)")
    return p


def check_model(args: argparse.Namespace) -> None:
    """Refuse ``--model`` without ``--plant mujoco`` (``bmc demo`` and ``bmc learn``).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments with ``model`` and ``plant``.

    Raises
    ------
    BmcError
        If an MJCF is given for the analytic plant.
    """
    # One line before any work: an MJCF on the analytic plant is a mistake, not a no-op.
    if args.model is not None and args.plant != "mujoco":
        raise BmcError(f"--model: expected --plant mujoco with an MJCF, got --plant {args.plant}")


class _Parser(argparse.ArgumentParser):
    """argparse with the package's one-line errors (exit status 2) for bad arguments too."""

    def error(self, message: str):
        print(f"bmc: error: {self.prog}: {message}", file=sys.stderr)
        raise SystemExit(2)


def _add_compose(sub) -> None:
    p = sub.add_parser("compose", help="compose a target's feedforward torque from a basis set")
    p.add_argument("--basis", type=Path, help="basis manifest (TOML); or --table")
    p.add_argument(
        "--table", type=Path,
        help="p-table saved by bmc table (.npz), instead of solving the basis (with --basis: "
        "checked to be that basis')",
    )  # fmt: skip
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--target", type=Path, help="target motion (TOML)")
    what.add_argument("--program", type=Path, help="program of point-to-point moves (TOML)")
    p.add_argument("--out", required=True, type=Path, help="output torque CSV")
    p.add_argument("--rate", type=_positive_rate, default=1000.0, help="output rate, Hz (1000)")
    _solver_argument(p)
    p.add_argument(
        "--band",
        action="store_true",
        help="add the predicted 90 %% error band as columns band1_Nm, band2_Nm, ... (half-width)",
    )


def _add_check(sub) -> None:
    p = sub.add_parser("check", help="conditioning of B(t) and whether a target is composable")
    p.add_argument("--basis", required=True, type=Path, help="basis manifest (TOML)")
    what = p.add_mutually_exclusive_group()
    what.add_argument("--target", type=Path, help="target motion (TOML)")
    what.add_argument("--program", type=Path, help="program of point-to-point moves (TOML)")
    p.add_argument(
        "--torque-limit",
        type=_positive_list,
        metavar="NM,NM,...",
        help="drive torque limits per joint, N·m (default: the manifest's torque_limit_Nm)",
    )
    p.add_argument(
        "--strict",
        action="store_true",
        help="exit 1 when the target's scales or joint speeds go at all beyond the basis' "
        "(without it: beyond twice them)",
    )
    _solver_argument(p)


def _add_retime(sub) -> None:
    p = sub.add_parser(
        "retime",
        help="fastest time scale of every move of a program within the torque limits",
        description="Find, per move of PROGRAM, the shortest linear duration and the best "
        "polynomial time scale of degree <= 3 (conditions 9) whose composed torque, plus its "
        "band or over a margin factor, stays within the torque limits at every control sample; "
        "write the program with the faster of the two per move (dwells kept).",
    )
    p.add_argument("--basis", required=True, type=Path, help="basis manifest (TOML)")
    p.add_argument("--program", required=True, type=Path, help="program to retime (TOML)")
    p.add_argument("--out", required=True, type=Path, help="retimed program to write (TOML)")
    p.add_argument(
        "--margin", type=_margin, default="band",
        help="band: composed torque plus its 90 %% band within the limit (default); a factor in "
        "(0, 1]: composed torque within that fraction of the limit",
    )  # fmt: skip
    p.add_argument(
        "--torque-limit",
        type=_positive_list,
        metavar="NM,NM,...",
        help="drive torque limits per joint, N·m (default: the manifest's torque_limit_Nm)",
    )
    p.add_argument("--rate", type=_positive_rate, default=1000.0, help="control rate, Hz (1000)")
    p.add_argument(
        "--linear", action="store_true", help="linear time scales only (no polynomial search)"
    )
    _solver_argument(p)


def _add_bench(sub) -> None:
    p = sub.add_parser("bench", help="benchmarks (medians on this machine)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quick", action="store_true", help="few repeats: a smoke test, not figures")


def _add_demo(sub) -> None:
    p = sub.add_parser("demo", help="the paper's experiment on the embedded default arm")
    p.add_argument("--out", type=Path, default=Path("results/demo"), help="output folder")
    p.add_argument(
        "--conditions",
        help=f"comma-separated plant conditions (default: all of {','.join(DEMO_CONDITIONS)}, "
        f"and {MUJOCO_CONDITION} with --plant mujoco)",
    )
    p.add_argument("--seed", type=_non_negative, default=0, help="seed of noise and drift (0)")
    p.add_argument(
        "--trials", type=_positive_int, default=DEMO_TRIALS,
        help=f"trial budget of every learning run ({DEMO_TRIALS}); fewer is a smoke test",
    )  # fmt: skip
    _plant_arguments(
        p,
        f"run the {MUJOCO_CONDITION} condition and the three-joint arm under gravity too "
        "(~30-50 ms a trial)",
    )
    p.add_argument(
        "--robot", type=_robots, metavar="NAME[,NAME]",
        help="also run the arm pipeline on real arms of example-robot-data "
        f"({', '.join(ROBOT_NAMES)}; the robots extra), on MuJoCo from their URDFs (minutes each)",
    )  # fmt: skip


def _add_sweep(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="the demo's experiment over seeds and perturbed arms, on a Dask cluster",
        description="Run one task per (condition, seed, perturbed arm) of SWEEP (TOML; "
        "docs/formats.md) on Dask distributed: a local cluster of one worker process per core, "
        "or an existing scheduler. Each task's records are written to DIR/records/ as it ends; "
        "rerun the same command to resume. Writes DIR/summary.json, summary.md, summary.html.",
    )
    p.add_argument("sweep", type=Path, metavar="SWEEP.toml", help="sweep file (TOML)")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler", metavar="ADDRESS",
        help="an existing Dask scheduler, tcp://host:port (default: a local cluster)",
    )  # fmt: skip
    where.add_argument(
        "--workers", type=_positive_int, metavar="N",
        help="worker processes of the local cluster (default: one per core)",
    )  # fmt: skip


def _add_learn(sub) -> None:
    p = sub.add_parser(
        "learn",
        help="learn the basis torques of a spec by ILC on the simulated arm",
        description="Learn every motion of SPEC by ILC on the simulated arm; write the basis set, "
        "learning.json and the learning-curve figure to --out. Rerun on the same --out to resume.",
    )
    p.add_argument(
        "spec", nargs="?", type=Path, default=None,
        help="learning spec (TOML); the shipped Table I spec when omitted",
    )  # fmt: skip
    p.add_argument("--out", required=True, type=Path, help="output folder")
    p.add_argument(
        "--plant-condition", choices=DEMO_CONDITIONS, default="paper",
        help="simulated plant condition (paper); with --plant mujoco only paper (no noise) or "
        "noise",
    )  # fmt: skip
    p.add_argument("--seed", type=_non_negative, default=0, help="noise and drift seed (0)")
    p.add_argument("--trials", type=_positive_int, help="trial budget per motion (the spec's)")
    p.add_argument(
        "--warm-start", metavar="BASIS.toml|guess",
        help="first feedforward of every motion: its composition from this basis set, or "
        "guess: eq. (5) with the law's guess (default zero)",
    )  # fmt: skip
    _plant_arguments(p, "learn on MuJoCo")


def _add_ilc(sub) -> None:
    p = sub.add_parser("ilc", help="learn on a real robot, one trial at a time, through files")
    ilc = p.add_subparsers(dest="ilc_command", required=True)
    q = ilc.add_parser("init", help="write the reference and the first feedforward")
    q.add_argument("spec", type=Path, help="learning spec (TOML) with the motion")
    q.add_argument("--state", required=True, type=Path, help="session folder")
    q.add_argument("--motion", help="which motion of the spec (when it has several)")
    first = q.add_mutually_exclusive_group()
    first.add_argument(
        "--from-basis", type=Path, metavar="BASIS.toml",
        help="first feedforward: the motion composed from this basis set (robust where it "
        "can be); default zero",
    )  # fmt: skip
    first.add_argument(
        "--from-guess", action="store_true",
        help="first feedforward: eq. (5) with the inverse-model law's guess (no friction)",
    )  # fmt: skip
    q = ilc.add_parser("step", help="read a trial's log, write the next feedforward")
    q.add_argument("--state", required=True, type=Path, help="session folder")
    q.add_argument("--log", required=True, type=Path, help="measured log CSV of the trial")
    q.add_argument(
        "--max-error-rad", type=_positive_rad, metavar="RAD",
        help="accept this log up to this angle error (the spec's [learning] max_error_rad)",
    )  # fmt: skip


def _add_table(sub) -> None:
    p = sub.add_parser("table", help="solve a basis' p-table once and save it for bmc compose")
    p.add_argument("--basis", required=True, type=Path, help="basis manifest (TOML)")
    p.add_argument("--out", required=True, type=Path, help="table to write (.npz)")
    _solver_argument(p)


def _robots(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    unknown = [n for n in names if n not in ROBOT_NAMES]
    if not names or unknown:
        raise argparse.ArgumentTypeError(
            f"expected one or more of {', '.join(ROBOT_NAMES)}, comma-separated, got {text!r}"
        )
    return names


def _plant_arguments(p: argparse.ArgumentParser, mujoco: str) -> None:
    p.add_argument(
        "--plant", choices=PLANTS, default="analytic",
        help=f"simulated plant (analytic); mujoco: {mujoco}",
    )  # fmt: skip
    p.add_argument(
        "--model", type=Path, metavar="FILE.xml|FILE.urdf",
        help="with --plant mujoco, a user MJCF of hinge joints or a URDF of revolute joints "
        "(motors added), as many as the spec's (demo: two) (default: the shipped two-joint arm)",
    )  # fmt: skip


def _solver_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--solver",
        choices=[s.value for s in Solver],
        default=Solver.AUTO.value,
        help="robust composition (bmc.robust) or the plain solve of eq. (26); auto: robust where "
        "the structure allows it (default)",
    )


def _positive_number(text: str, unit: str) -> float:
    """A finite number > 0 from the command line; the message names the unit."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of {unit} > 0, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a number of {unit} > 0, got {text!r}")
    return value


def _positive_rate(text: str) -> float:
    return _positive_number(text, "Hz")


def _positive_rad(text: str) -> float:
    return _positive_number(text, "rad")


def _positive_list(text: str) -> list[float]:
    """Numbers > 0 separated by commas (one per joint)."""
    try:
        return [_positive_number(part, "") for part in text.split(",")]
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected numbers > 0 separated by commas, got {text!r}"
        ) from None


def _margin(text: str) -> str | float:
    if text == "band":
        return text
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 < value <= 1):
        raise argparse.ArgumentTypeError(f"expected 'band' or a factor in (0, 1], got {text!r}")
    return value


def _integer_from(text: str, low: int) -> int:
    """An integer >= ``low`` from the command line."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {text!r}") from None
    if value < low:
        raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {text!r}")
    return value


def _non_negative(text: str) -> int:
    return _integer_from(text, 0)


def _positive_int(text: str) -> int:
    # A trial budget of 0 learns nothing: the bound named for -1 is the same as for 0.
    return _integer_from(text, 1)
