"""``bmc demo``: the paper's experiment on the simulated arm, its report and ``metrics.json``."""

from __future__ import annotations

import argparse
import json
import time

from bmc.cli.parser import check_model
from bmc.errors import BmcError
from bmc.experiments import demo
from bmc.files.atomic import atomic_write
from bmc.files.sweep import load_summary
from bmc.parallel import usable_cores
from bmc.plants.conditions import ALL_CONDITIONS, DEMO_CONDITIONS, MUJOCO_CONDITION
from bmc.report import demo as report

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``bmc demo``: learn, compose and compare under each condition; write the report.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``out``, ``conditions`` (comma-separated or None), ``seed``, ``trials``,
        ``plant``, ``model`` and ``robot`` (names of real arms, or None).

    Returns
    -------
    int
        0; the report and ``metrics.json`` are in ``args.out`` (errors raise
        :class:`~bmc.errors.BmcError`).
    """
    start = time.perf_counter()
    check_model(args)
    mujoco = args.plant == "mujoco"
    if args.conditions is None:
        conditions = list(ALL_CONDITIONS if mujoco else DEMO_CONDITIONS)
    else:
        conditions = [c.strip() for c in args.conditions.split(",") if c.strip()]
    if MUJOCO_CONDITION in conditions and not mujoco:
        raise BmcError(
            f"--conditions: expected {MUJOCO_CONDITION!r} only with --plant mujoco "
            "(MuJoCo trials cost ~50 times an analytic trial)"
        )
    result = demo.run(
        args.out, conditions=conditions, seed=args.seed, trials=args.trials, model=args.model
    )
    arm = None
    if mujoco:
        from bmc.experiments.arm import run_arm  # MuJoCo's three-joint arm: only with --plant

        print("[arm] three joints under gravity on MuJoCo: learn, compose, identify, run")
        arm = run_arm(seed=args.seed, trials=args.trials, out=args.out)
    robots = []
    for name in args.robot or ():
        from bmc.experiments.arm import run_arm

        print(f"[{name}] the arm of example-robot-data on MuJoCo: learn, compose, identify, run")
        robots.append(run_arm(seed=args.seed, trials=args.trials, out=args.out, robot=name))
    print("[report] figures and report")
    files = report.write_demo_report(
        result, args.out, arm, workers=usable_cores(), robots=robots, sweep=_sweep(args)
    )
    total_s = time.perf_counter() - start
    # The compiled-C trial of the same arm, timed after the demo's clock stops: the yardstick the
    # demo's time is given against (timing.total_over_c_trial).
    from bmc.bench import demo_timing

    metrics = dict(result.metrics, timing=demo_timing(total_s))
    if arm is not None:
        metrics["arm3"] = arm.metrics
    for robot in robots:
        metrics[robot.name] = robot.metrics
    atomic_write(args.out / "metrics.json", json.dumps(metrics, indent=1) + "\n")
    print(f"report: {args.out / 'report.html'} ({len(files)} files)")
    timing = metrics["timing"]
    yardstick = (
        f" ({timing['total_over_c_trial']:.3g} compiled-C trials of the arm)"
        if timing.get("total_over_c_trial") is not None
        else ""
    )
    print(f"done in {timing['total_s']:.1f} s{yardstick}; outputs in {args.out}")
    return 0


def _sweep(args: argparse.Namespace) -> dict | None:
    """The shipped sweep's summary when this run is one of its tasks' kind: the same learning
    budget, one evaluation trial, the default arm (not a perturbed one, nor a user's MJCF);
    otherwise none."""
    summary = load_summary()
    sweep = summary["sweep"]
    same = (
        args.model is None
        and args.trials == sweep["trials"]
        and sweep["evaluation_trials"] == 1
        and not sweep.get("perturbations", {}).get("draws")
    )
    return summary if same else None
