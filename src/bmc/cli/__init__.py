"""The ``bmc`` command: compose, check, bench, demo, learn, ilc init / ilc step.

Every failure prints one line ``bmc: error: …`` to stderr and exits with status 2; ``bmc check``
exits with 1 when the basis or the target is not composable.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from bmc.basis import MAX_CONDITION
from bmc.cli.design import add_design_parser, main_design
from bmc.compose import compose, p_table
from bmc.errors import BmcError
from bmc.files.basis import load_basis
from bmc.files.columns import write_torque
from bmc.files.target import load_target

__all__ = ["main"]


def _positive_rate(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of Hz, got {text!r}") from None
    if not (np.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number of Hz, got {text!r}")
    return value


class _Parser(argparse.ArgumentParser):
    """argparse with the package's one-line errors (exit status 2) for bad arguments too."""

    def error(self, message: str):
        print(f"bmc: error: {self.prog}: {message}", file=sys.stderr)
        raise SystemExit(2)


def _parser() -> argparse.ArgumentParser:
    from bmc.experiments.demo import CONDITIONS as demo_conditions
    from bmc.experiments.demo import DEMO_TRIALS, MUJOCO_CONDITION
    from bmc.plants.analytic import DEMO_CONDITIONS

    parser = _Parser(
        prog="bmc", description="Feedforward torques by basis-motion torque composition."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("compose", help="compose a target's feedforward torque from a basis set")
    p.add_argument("--basis", required=True, type=Path, help="basis manifest (TOML)")
    p.add_argument("--target", required=True, type=Path, help="target motion (TOML)")
    p.add_argument("--out", required=True, type=Path, help="output torque CSV")
    p.add_argument("--rate", type=_positive_rate, default=1000.0, help="output rate, Hz (1000)")
    _solver_argument(p)
    p.add_argument(
        "--band",
        action="store_true",
        help="add the predicted 90 %% error band as columns band1_Nm, band2_Nm, ... (half-width)",
    )

    p = sub.add_parser("check", help="conditioning of B(t) and whether a target is composable")
    p.add_argument("--basis", required=True, type=Path, help="basis manifest (TOML)")
    p.add_argument("--target", type=Path, help="target motion (TOML)")
    _solver_argument(p)

    add_design_parser(sub)

    p = sub.add_parser("bench", help="benchmarks (medians on this machine)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quick", action="store_true", help="few repeats: a smoke test, not figures")

    p = sub.add_parser("demo", help="the paper's experiment on the embedded default arm")
    p.add_argument("--out", type=Path, default=Path("results/demo"), help="output folder")
    p.add_argument(
        "--conditions",
        help=f"comma-separated plant conditions (default: all of {','.join(demo_conditions)}, "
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
    _plant_arguments(p, "learn on MuJoCo")

    p = sub.add_parser("ilc", help="learn on a real robot, one trial at a time, through files")
    ilc = p.add_subparsers(dest="ilc_command", required=True)
    q = ilc.add_parser("init", help="write the reference and the first feedforward")
    q.add_argument("spec", type=Path, help="learning spec (TOML) with the motion")
    q.add_argument("--state", required=True, type=Path, help="session folder")
    q.add_argument("--motion", help="which motion of the spec (when it has several)")
    q = ilc.add_parser("step", help="read a trial's log, write the next feedforward")
    q.add_argument("--state", required=True, type=Path, help="session folder")
    q.add_argument("--log", required=True, type=Path, help="measured log CSV of the trial")
    return parser


def _plant_arguments(p: argparse.ArgumentParser, mujoco: str) -> None:
    from bmc.experiments.learn import PLANTS

    p.add_argument(
        "--plant", choices=PLANTS, default="analytic",
        help=f"simulated plant (analytic); mujoco: {mujoco}",
    )  # fmt: skip
    p.add_argument(
        "--model", type=Path, metavar="FILE.xml",
        help="with --plant mujoco, a user MJCF of hinge joints, as many as the spec's (demo: "
        "two) (default: the shipped two-joint arm)",
    )  # fmt: skip


def _check_model(args) -> None:
    # One line before any work: an MJCF on the analytic plant is a mistake, not a no-op.
    if args.model is not None and args.plant != "mujoco":
        raise BmcError(f"--model: expected --plant mujoco with an MJCF, got --plant {args.plant}")


def _non_negative(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    value = _non_negative(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


def _solver_argument(p) -> None:
    p.add_argument(
        "--solver",
        choices=("auto", "robust", "plain"),
        default="auto",
        help="robust composition (bmc.robust) or the plain solve of eq. (26); auto: robust where "
        "the structure allows it (default)",
    )


def _table(basis, solver: str):
    """The p-table the solver asks for, and the robust table when robust composition made it."""
    from bmc.robust import robust_p_table

    has_form = basis.structure.shapes(basis.primitive, np.zeros(1)) is not None
    if solver == "robust" or (solver == "auto" and has_form and len(basis.motions) > 1):
        robust = robust_p_table(basis)
        return robust.table, robust
    return p_table(basis), None


def _compose(args) -> int:
    from bmc.uncertainty import band

    if args.out.is_dir():
        raise BmcError(f"--out: expected a CSV file path, got the folder {args.out}")

    basis = load_basis(args.basis)
    target = load_target(args.target, basis.primitive)
    table, robust = _table(basis, args.solver)
    comp = compose(table, target, args.rate)
    extra = {}
    if args.band:
        half = band(table, comp)
        extra = {f"band{j + 1}_Nm": half[:, j] for j in range(half.shape[1])}
    write_torque(args.out, comp, extra)
    solver = "plain eq. (26)" if robust is None else f"robust (weight {robust.weight:.3g} N·m)"
    print(
        f"{args.out}: {comp.t.size} samples over {comp.t[-1]:.6g} s at {args.rate:g} Hz; "
        f"{solver}; max cond B {comp.condition.max():.3g}"
    )
    return 0


def _check(args) -> int:
    from bmc.uncertainty import amplification, band, scaled_condition

    basis = load_basis(args.basis)
    table = p_table(basis, max_condition=np.inf)
    cond = table.condition
    worst = int(np.argmax(cond))
    s = basis.structure
    need = -(-s.n_unknowns // s.n_joints)
    print(
        f"basis: {len(basis.motions)} motions, {s.kind} structure ({s.n_unknowns} unknowns, "
        f"{s.n_joints} joints: needs at least {need} motions), "
        f"primitive T = {basis.primitive.duration:g} s"
    )
    print(
        f"cond B(t) over [0, {table.t[-1]:g}] s: min {cond.min():.4g}, "
        f"median {np.median(cond):.4g}, "
        f"max {cond[worst]:.4g} at t = {table.t[worst]:.4g} s (limit {MAX_CONDITION:.3g})"
    )
    ok = bool(cond[worst] <= MAX_CONDITION)
    if not ok:
        print(
            f"basis: degenerate (cond {cond[worst]:.3g} > {MAX_CONDITION:.3g}); "
            "nothing is composable"
        )
    solved, robust = None, None
    if ok:
        solved, robust = _table(basis, args.solver)
        if robust is not None:
            scaled = scaled_condition(basis, table.t, robust.scale)
            print(
                f"cond B(t) with columns at their physical size: min {scaled.min():.4g}, "
                f"median {np.median(scaled):.4g}, max {scaled.max():.4g}"
            )
            edge = {
                "top": "; the largest candidate: p is eq. (22)'s fitted form, a parametric fit",
                "bottom": "; the smallest candidate: nearly the plain eq. (26)",
            }.get(robust.edge, "")
            print(
                f"robust composition: weight {robust.weight:.3g} N·m by leave-one-motion-out "
                f"cross-validation (error {robust.cv_error.min():.3g} N·m){edge}"
            )
    if args.target is not None:
        target = load_target(args.target, basis.primitive)
        if not ok:
            print(f"target {target.name!r}: not composable: the basis is degenerate")
            return 1
        try:
            plain = compose(table, target)
        except BmcError as exc:
            print(f"target {target.name!r}: not composable: {exc}")
            return 1
        print(
            f"target {target.name!r}: composable; duration {target.duration:.6g} s, "
            f"max cond B along it {plain.condition.max():.4g}"
        )
        tables = [("plain eq. (26)", table)]
        if robust is not None:
            tables.append(("robust", solved))
        for label, tab in tables:
            comp = compose(tab, target)
            gain = amplification(tab, comp)
            k = int(np.argmax(gain.max(axis=1)))
            line = (
                f"  {label}: noise amplification max {gain.max():.3g} at t = {comp.t[k]:.4g} s, "
                f"median {np.median(gain):.3g}"
            )
            known = np.any(tab.errors.row_error > 0) or tab.errors.model_error is not None
            if known:
                half = band(tab, comp)
                line += f"; 90 % band median {np.median(half):.3g} N·m, max {half.max():.3g} N·m"
            print(line)
    return 0 if ok else 1


def _bench(args) -> int:
    from bmc import bench

    figures = bench.run(quick=args.quick)
    if args.json:
        print(json.dumps(figures))
    else:
        for key, value in figures.items():
            print(f"{key}: {value:.4g}")
    return 0


def _demo(args) -> int:
    from bmc.experiments import demo
    from bmc.files.atomic import atomic_write
    from bmc.report import demo as report

    start = time.perf_counter()
    _check_model(args)
    mujoco = args.plant == "mujoco"
    if args.conditions is None:
        conditions = list(demo.ALL_CONDITIONS if mujoco else demo.CONDITIONS)
    else:
        conditions = [c.strip() for c in args.conditions.split(",") if c.strip()]
    if demo.MUJOCO_CONDITION in conditions and not mujoco:
        raise BmcError(
            f"--conditions: expected {demo.MUJOCO_CONDITION!r} only with --plant mujoco "
            "(MuJoCo trials cost ~50 times an analytic trial)"
        )
    result = demo.run(
        args.out, conditions=conditions, seed=args.seed, trials=args.trials, model=args.model
    )
    arm = None
    if mujoco:
        from bmc.experiments.arm import run_arm

        print("[arm] three joints under gravity on MuJoCo: learn, compose, identify, run")
        arm = run_arm(seed=args.seed, trials=args.trials, out=args.out)
    print("[report] figures and report")
    files = report.write_demo_report(result, args.out, arm)
    metrics = dict(result.metrics, timing={"total_s": time.perf_counter() - start})
    if arm is not None:
        metrics["arm3"] = arm.metrics
    atomic_write(args.out / "metrics.json", json.dumps(metrics, indent=1) + "\n")
    print(f"report: {args.out / 'report.html'} ({len(files)} files)")
    print(f"done in {metrics['timing']['total_s']:.1f} s; outputs in {args.out}")
    return 0


def _learn(args) -> int:
    from bmc.experiments import learn
    from bmc.report import figures as report

    start = time.perf_counter()
    _check_model(args)
    result = learn.run(
        args.out,
        args.spec,
        args.plant_condition,
        args.seed,
        args.trials,
        progress=sys.stderr,
        plant=args.plant,
        model=args.model,
    )
    doc = result.metrics
    print(
        f"plant: {doc['plant']}" + (f" ({doc['model']})" if doc["model"] else "")
        + f", condition {doc['condition']}, seed {doc['seed']}"
    )  # fmt: skip
    motions = doc["motions"]
    floors = {
        name: m["evaluation"]["oracle_qd_true_rms_rad_s"] or m["evaluation"]["oracle_qd_rms_rad_s"]
        for name, m in motions.items()
    }
    files = report.plot_learning_curves(
        {name: r.record for name, r in result.results.items()}, args.out / "learning_curves", floors
    )
    norm = np.linalg.norm  # over the joints, as the learner's score
    for name, m in motions.items():
        ev = m["evaluation"]
        learned = ev["learned_qd_true_rms_rad_s"] or ev["learned_qd_rms_rad_s"]
        print(
            f"motion {name}: {m['status']} after {m['trials']} trials; RMS velocity error "
            f"{norm(m['first_qd_rms_rad_s']):.3g} -> {norm(m['best_qd_rms_rad_s']):.3g} "
            f"rad/s ({m['fold']:.3g}-fold); fresh trials: learned {norm(learned):.3g}, "
            f"oracle {norm(floors[name]):.3g} rad/s"
        )
    print(f"basis: {result.basis_path}; record: {args.out / 'learning.json'}")
    print(f"figure: {', '.join(str(f) for f in files)}")
    print(f"done in {time.perf_counter() - start:.1f} s")
    failed = [n for n, r in result.results.items() if not r.success]
    if failed:
        print(f"bmc: error: learning diverged for motion(s) {', '.join(failed)}", file=sys.stderr)
        return 2
    return 0


def _ilc(args) -> int:
    from bmc.files import session as ilc

    if args.ilc_command == "init":
        first = ilc.init_session(args.spec, args.state, args.motion)
        print(f"{args.state / 'reference.csv'}: reference; run trial 0 with {first}")
        return 0
    report = ilc.step_session(args.state, args.log)
    e = report.errors

    def per_joint(values) -> str:
        return ", ".join(f"{v:.3g}" for v in values)

    print(
        f"trial {report.trial}: RMS velocity error {per_joint(e.qd_rms)} rad/s; "
        f"RMS angle error {per_joint(e.q_rms)} rad" + (f"; {e.event}" if e.event else "")
    )
    if report.status == "running":
        print(f"next: run trial {report.trial + 1} with {report.next_feedforward}")
    else:
        print(f"{report.message}; learned feedforward: {report.next_feedforward}")
    return 0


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
    args = _parser().parse_args(argv)
    handler = {
        "compose": _compose,
        "check": _check,
        "bench": _bench,
        "demo": _demo,
        "design": lambda a: main_design(a.envelope, a.out),
        "learn": _learn,
        "ilc": _ilc,
    }[args.command]
    try:
        return handler(args)
    except BmcError as exc:
        print(f"bmc: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"bmc: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
