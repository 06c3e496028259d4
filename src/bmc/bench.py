"""Benchmarks behind ``bmc bench``: medians of wall time on this machine, never timed in tests."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import bmc
from bmc.basis import DEFAULT_GRID_SAMPLES
from bmc.compose import compose, compose_many, p_table
from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.experiments.arm import ARM_MODEL, arm_spec_path, arm_targets, robot_files
from bmc.experiments.exact import exact_basis, exact_torque, random_targets
from bmc.files.basis import save_basis
from bmc.files.columns import joint_columns, read_csv
from bmc.files.ptable_cache import save_table
from bmc.files.spec import load_spec
from bmc.files.target import save_target
from bmc.ilc.spec import IlcSpec
from bmc.motion.motion import Motion
from bmc.motion.paper import PRIMITIVE, table_i, table_ii
from bmc.motion.program import move
from bmc.motion.time_scale import Linear, Polynomial
from bmc.numerics.blas import solving
from bmc.parallel import TaskPool
from bmc.plants.analytic import AnalyticPlant
from bmc.plants.c_reference import compile_trial_loop
from bmc.plants.conditions import ROBOT_NAMES
from bmc.plants.mujoco import MujocoPlant, default_model_path
from bmc.plants.perturbation import Perturbation
from bmc.plants.two_link import TwoLinkArm
from bmc.retime import retime_segment
from bmc.sweep.engine import local_cluster
from bmc.sweep.tasks import Task, run_task
from bmc.trial import quintic_reference
from bmc.validation import integer

__all__ = ["c_trial_ms", "demo_timing", "einsum_eq27_operands", "median_seconds", "run"]

# Targets per timed batch of the composition benchmark and of its einsum reference.
_BATCH = 200

# The sweep benchmark: tasks per timed sweep and their learning budgets (full, quick). 12
# trials learn the Table I basis of the paper condition within its path tolerance (8 do not):
# the quick budget; 30 cost about 1.6 s a task on the 2-core machine (measured).
_SWEEP_TASKS = (4, 2)
_SWEEP_TRIALS = (30, 12)
# Iterations of the pure-Python loop that measures how many cores are free (about 0.5 s).
_CORE_LOOP = 10_000_000

# The real arms' composition from a saved table: the target's time scale, r(2 s) = 3 s (rates
# 1.1 to 3.9), and the p-table's grid samples with ``quick`` (a smoke test: the composition's
# cost does not depend on the grid; solving the default 2001-sample table takes ~6 s an arm).
_TABLE_TIME_SCALE = Polynomial((0.0, 1.5, -0.6, 0.3))
_QUICK_TABLE_SAMPLES = 201
_TABLE_KEYS = ("compose_ms", "process_s", "error")

# Times `bmc compose` in a process of its own, as a user runs it (its kernels interpreted at
# 1 kHz): the first call, then warm ones; prints their wall times, s, as JSON.
_COMPOSE_TIMER = """
import contextlib, io, json, os, sys, time
from bmc.cli import main
argv, repeats = json.loads(sys.argv[1]), int(sys.argv[2])
out = argv[argv.index("--out") + 1]
times = []
for _ in range(repeats + 1):
    if os.path.exists(out):
        os.remove(out)
    start = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        status = main(argv)
    times.append(time.perf_counter() - start)
    if status != 0:
        sys.exit(status)
print(json.dumps(times))
"""


def median_seconds(fn: Callable[[], object], repeats: int, warmup: int = 2) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls after ``warmup`` calls, s.

    Parameters
    ----------
    fn : callable
        The work to time.
    repeats : int
        Timed calls.
    warmup : int, optional
        Untimed calls first (compilation, caches).

    Returns
    -------
    float
    """
    repeats = integer("median_seconds: repeats", repeats, low=1)
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def einsum_eq27_operands(
    samples: int, n_joints: int, n_columns: int, *, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Random operands of eq. (27)'s product at one target's size, for the einsum reference.

    Parameters
    ----------
    samples : int
        Samples of the target's real-time grid.
    n_joints : int
        Joints.
    n_columns : int
        Columns of ``[N_x1 | N_x2]`` (twice the unknowns of ``p``).
    seed : int, optional
        Random seed.

    Returns
    -------
    regressors : numpy.ndarray, shape (samples, n_joints, n_columns)
        Stand-in for ``[N_x1 | N_x2]``.
    series : numpy.ndarray, shape (samples, n_columns)
        Stand-in for ``[p; ∫p]`` at the samples.
    """
    rng = np.random.default_rng(seed)
    return (
        rng.standard_normal((samples, n_joints, n_columns)),
        rng.standard_normal((samples, n_columns)),
    )


def _mean_samples(batch) -> int:
    """Mean samples per target of the batch on its 1 kHz real-time grid."""
    return int(np.mean([round(m.duration * 1000) + 1 for m in batch]))


def _compose_rates(table, batch, repeats: int) -> tuple[float, float]:
    """Targets per second of :func:`compose_many` and of plain numpy's eq. (27) product.

    The reference evaluates ``einsum("kjc,kc->kj")`` on precomputed operands of the batch's
    mean size, as many times as the batch has targets. The two batches alternate, so that both
    medians see the same state of a shared machine.
    """
    samples = _mean_samples(batch)
    shape = (table.structure.n_joints, table.series.shape[1])
    regressors, series = einsum_eq27_operands(samples, *shape)

    def reference():
        for _ in range(len(batch)):
            np.einsum("kjc,kc->kj", regressors, series)

    compose_many(table, batch)  # warm-up: numba's caches, first-touch of the arrays
    reference()
    compose_s, reference_s = [], []
    for _ in range(repeats):
        compose_s.append(median_seconds(lambda: compose_many(table, batch), 1, warmup=0))
        reference_s.append(median_seconds(reference, 1, warmup=0))
    return len(batch) / float(np.median(compose_s)), len(batch) / float(np.median(reference_s))


def _model_regressors_s(repeats: int) -> float:
    import pinocchio

    from bmc.structure import ModelStructure

    structure = ModelStructure(pinocchio.buildSampleModelManipulator())
    motion = random_targets(np.random.default_rng(0), PRIMITIVE, 1, n_joints=6)[0]
    t = np.linspace(0.0, PRIMITIVE.duration, 2001)
    return median_seconds(lambda: structure.stacked_regressors(motion, t), repeats)


def _trial_s(plant, reference, controller, repeats: int) -> float:
    """Median wall time of one whole ``run_trial`` with the plant's oracle feedforward, s."""
    feedforward = plant.oracle(reference)
    # Three warm-up trials: compile (or load numba's cache) and warm MuJoCo's and numpy's caches.
    return median_seconds(
        lambda: plant.run_trial(reference, feedforward, controller), repeats, warmup=3
    )


def _arm_trial_s(repeats: int) -> float:
    """A trial of the shipped three-joint arm under gravity: its first target, its spec's gains."""
    spec = load_spec(arm_spec_path())
    plant = MujocoPlant(default_model_path(ARM_MODEL))
    return _trial_s(plant, spec.reference(arm_targets()[0]), spec.controller, repeats)


def _robot_trial_figures(repeats: int) -> dict:
    """``<robot>_trial_ms`` for each real arm; none, with a line on stderr, without the extra."""
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        robots = _robot_specs(tmp, [f"{r}_trial_ms" for r in ROBOT_NAMES])
        for robot, folder, spec in robots or ():
            plant = MujocoPlant(folder / f"{robot}.urdf")
            target = arm_targets(robot, folder=folder)[0]
            seconds = _trial_s(plant, spec.reference(target), spec.controller, repeats)
            figures[f"{robot}_trial_ms"] = seconds * 1e3
    return figures


def _robot_specs(tmp: str, keys: list[str]) -> list[tuple[str, Path, IlcSpec]] | None:
    """Each real arm's name, folder (its files written into ``tmp``) and learning spec; ``None``
    without the robots extra, with a line on stderr naming the ``keys`` left out."""
    robots = []
    for robot in ROBOT_NAMES:
        folder = Path(tmp) / robot
        try:
            robots.append((robot, folder, load_spec(robot_files(robot, folder))))
        except BmcError as exc:
            print(f"bench: {exc}: {', '.join(keys)} left out", file=sys.stderr)
            return None
    return robots


def _robot_table_figures(quick: bool) -> dict:
    """``<robot>_table_compose_ms``, ``_process_s`` and ``_error`` for each real arm (see
    :func:`run`); none, with a line on stderr, without the extra."""
    repeats, processes = (3, 2) if quick else (30, 10)
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        robots = _robot_specs(tmp, [f"{r}_table_{k}" for r in ROBOT_NAMES for k in _TABLE_KEYS])
        for robot, folder, spec in robots or ():
            argv, exact = _robot_table_files(robot, folder, spec, quick)
            env = {**os.environ, "PYTHONPATH": str(Path(bmc.__file__).resolve().parents[1])}
            done = _command(
                [sys.executable, "-c", _COMPOSE_TIMER, json.dumps(argv), str(repeats)], env
            )
            warm = json.loads(done.stdout)[1:]
            whole = []
            for _ in range(processes):
                start = time.perf_counter()
                _command([sys.executable, "-m", "bmc", *argv], env)
                whole.append(time.perf_counter() - start)
            n = exact.shape[1]
            cols = read_csv(folder / "tau.csv", ["t_s", *joint_columns("tau", "Nm", n)])
            tau = np.column_stack([cols[f"tau{j}_Nm"] for j in range(1, n + 1)])
            figures[f"{robot}_table_compose_ms"] = float(np.median(warm)) * 1e3
            figures[f"{robot}_table_process_s"] = float(np.median(whole))
            figures[f"{robot}_table_error"] = float(np.abs(tau - exact).max() / np.abs(exact).max())
    return figures


def _command(argv: list[str], env: dict) -> subprocess.CompletedProcess:
    """Run a timed child process; its failure as one line with the last line of its stderr."""
    done = subprocess.run(argv, capture_output=True, text=True, env=env, check=False)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise BmcError(f"bench: {' '.join(argv[:3])} ... exited {done.returncode}: {last}")
    return done


def _robot_table_files(robot: str, folder: Path, spec, quick: bool) -> tuple[list[str], np.ndarray]:
    """Write the arm's exact basis, its saved table and a 3 s target; return the arguments of
    ``bmc compose`` from the table (see :func:`run`) and the target's exact torque."""
    rigid = MujocoPlant(folder / f"{robot}.urdf", frictionloss=False)
    basis = exact_basis(rigid, spec.motions, rate_hz=spec.rate_hz, structure=spec.structure)
    manifest = folder / "exact" / "basis.toml"
    save_basis(manifest, basis)
    with solving():  # as bmc table: one BLAS thread, no huge pages
        table = p_table(basis, _QUICK_TABLE_SAMPLES if quick else DEFAULT_GRID_SAMPLES)
    save_table(folder / "T.npz", basis, manifest, table)
    path = arm_targets(robot, folder=folder)[0]
    target = Motion(path.primitive, path.scales, path.start, _TABLE_TIME_SCALE, "3s")
    save_target(folder / "3s.toml", target)
    argv = ["compose", "--table", str(folder / "T.npz"), "--target", str(folder / "3s.toml"),
            "--out", str(folder / "tau.csv")]  # fmt: skip
    return argv, exact_torque(rigid, target, 1000.0)[1]


def c_trial_ms(repeats: int = 200) -> float | None:
    """Median wall time of one trial of the analytic arm in plain C, ms; ``None`` without ``cc``.

    The trial of ``trial_ms`` (Table II Case 2, the paper's gains, oracle feedforward, the default
    :class:`~bmc.plants.analytic.AnalyticPlant`) run by the C loop of
    :mod:`bmc.plants.c_reference` on arguments prepared once: the arm's cost without an
    interpreter, the reference the demo's time is given against.

    Parameters
    ----------
    repeats : int, optional
        Timed trials, after three warm-up trials.

    Returns
    -------
    float or None
        ms, or ``None`` when there is no C compiler.

    Raises
    ------
    BmcError
        If the compiler fails on the source.
    """
    loop = compile_trial_loop()
    if loop is None:
        return None
    plant, reference, controller = AnalyticPlant(), quintic_reference(), HybridController()
    args = plant.loop_arguments(reference, plant.oracle(reference), controller)
    return median_seconds(loop.bind(*args), repeats, warmup=3) * 1e3


def demo_timing(total_s: float) -> dict:
    """The ``timing`` table of the demo's ``metrics.json``: its wall time against a C trial's.

    Parameters
    ----------
    total_s : float
        Wall time of the whole ``bmc demo``, s.

    Returns
    -------
    dict
        ``total_s``; with a C compiler also ``c_trial_ms`` (:func:`c_trial_ms`, measured now, in
        the same run) and ``total_over_c_trial``, the demo's time in C trials.
    """
    timing = {"total_s": total_s}
    c_ms = c_trial_ms()
    if c_ms is not None:
        timing |= {"c_trial_ms": c_ms, "total_over_c_trial": total_s / (c_ms * 1e-3)}
    return timing


def run(quick: bool = False) -> dict:
    """Run every benchmark and return their figures.

    Parameters
    ----------
    quick : bool, optional
        Fewer repeats (for a smoke test of the command, not for figures).

    Returns
    -------
    dict
        ``compose_ms``: one Table II Case 1 target from a ready p-table (2001-sample primitive
        grid, 1 kHz output), median. ``compose_per_s``: targets per second, a batch of 200 random
        targets of the class composed from one p-table at 1 kHz, median over batches.
        ``compose_samples_per_target``: the batch's mean output samples per target.
        ``einsum_eq27_per_s``: the reference, eq. (27)'s product alone by plain numpy,
        ``einsum("kjc,kc->kj")`` over precomputed ``(samples, n_joints, 2 n_unknowns)`` and
        ``(samples, 2 n_unknowns)`` arrays of that mean size ((2797, 2, 16) and (2797, 16) for the
        paper's structure), evaluations per second, median over batches of 200 that alternate with
        the composition's. ``compose_vs_einsum``: ``compose_per_s / einsum_eq27_per_s``.
        ``model_regressors_ms``: ``[N_x1 | N_x2]`` of a six-joint motion (Pinocchio's sample
        manipulator, :class:`~bmc.structure.ModelStructure`) on the 2001-sample grid, median.
        ``trial_ms``: one 2.5 s trial (Table II Case 2, oracle feedforward) of the analytic plant
        at 1 kHz under the hybrid controller, median. ``mujoco_trial_ms``: the same trial on the
        MuJoCo plant (shipped MJCF, 1 ms physics step), median. ``mujoco_trial3_ms``: a 2.5 s
        trial of the shipped three-joint arm under gravity on MuJoCo (its example's first target
        and gains, :mod:`bmc.experiments.arm`), median. ``ur5_trial_ms``: a trial of
        the UR5 on MuJoCo from its URDF (its first target, 2.5 s, and its spec's gains,
        :func:`bmc.experiments.arm.robot_files`), median. ``panda_trial_ms``: the same for the
        Panda. Both left out, with a line on stderr, without the ``robots`` extra. Each trial
        time covers the whole ``run_trial`` call with the plant's oracle feedforward, after three
        warm-up trials.
        ``ur5_table_compose_ms``: ``bmc compose --table T.npz --target 3s.toml --out tau.csv``
        of a 3 s UR5 target (its first target's path, the time scale ``1.5 t - 0.6 t² + 0.3 t³``,
        3001 samples at 1 kHz), files to CSV, in a process of its own (as the command runs:
        kernels interpreted), the median of warm calls after the first; the table ``bmc table``
        writes (plain solve; 201 grid samples with ``quick``) of the arm's designed basis with
        exact torques (MuJoCo's inverse dynamics of the arm-only URDF), built once.
        ``ur5_table_process_s``: the same command as a whole process (interpreter start,
        imports), median. ``ur5_table_error``: the largest error of the torque that command
        wrote against the target's exact torque, relative to its peak (a figure of the
        composition timed, not a time). For the Panda, ``panda_table_compose_ms``: as
        ``ur5_table_compose_ms``; ``panda_table_process_s``: as ``ur5_table_process_s``;
        ``panda_table_error``: as ``ur5_table_error``. All six left out, with a line on stderr,
        without the ``robots`` extra.
        ``retime_segment_ms``: one move retimed, the shortest linear duration within the torque
        limits (60, 20) N·m with the band as margin (:func:`bmc.retime.retime_segment`,
        ``polynomial=False``): the move from (-40, 10)° to (20, 45)° given 1.6 s, 1 kHz
        control grid, from the same p-table, median.
        ``sweep_speedup``: wall time of a 4-task sweep (the ``paper`` condition, seeds 0-3, 30
        learning trials; with ``quick`` 2 tasks of 12 trials) on one worker of a two-worker
        ``LocalCluster`` over its time on both workers (:mod:`bmc.sweep.engine`), the workers
        warmed up first, medians of three rounds (one with ``quick``). ``sweep_task_s``: one
        such task run alone in this process (:func:`bmc.sweep.tasks.run_task`, the mean over
        the four; the first with ``quick``), s, median of the rounds. ``sweep_overhead``: the
        engine's overhead per task as a share of a task's time, ``(one-worker sweep / tasks −
        sweep_task_s) / sweep_task_s``; noise on a loaded machine can make it negative: it is
        floored at 1e-6. ``free_cores_speedup``: what the machine allowed meanwhile, the
        throughput of two forked processes running a pure-Python loop (~0.5 s) at once over one
        process's, measured in each round after the sweeps, median: near 2 on two free cores,
        near 1 when other work holds one, the ceiling of ``sweep_speedup``.
        ``c_trial_ms``: the trial of ``trial_ms`` in plain C (:func:`c_trial_ms`), median; left
        out, with a line on stderr, when there is no C compiler.
    """
    table = p_table(exact_basis(TwoLinkArm(), table_i()))
    case2, paper = quintic_reference(), HybridController()  # Table II Case 2, the paper's gains
    target = table_ii()[0]
    batch = random_targets(np.random.default_rng(0), PRIMITIVE, _BATCH)
    compose_s = median_seconds(lambda: compose(table, target), 20 if quick else 300)
    compose_per_s, einsum_per_s = _compose_rates(table, batch, 1 if quick else 7)
    segment = move(PRIMITIVE, np.deg2rad([-40.0, 10.0]), np.deg2rad([20.0, 45.0]), Linear(0.8))
    retime_s = median_seconds(
        lambda: retime_segment(table, segment, (60.0, 20.0), polynomial=False), 3 if quick else 30
    )
    figures = {
        "compose_ms": compose_s * 1e3,
        "compose_per_s": compose_per_s,
        "compose_samples_per_target": _mean_samples(batch),
        "einsum_eq27_per_s": einsum_per_s,
        "compose_vs_einsum": compose_per_s / einsum_per_s,
        "retime_segment_ms": retime_s * 1e3,
        "model_regressors_ms": _model_regressors_s(3 if quick else 20) * 1e3,
        "trial_ms": _trial_s(AnalyticPlant(), case2, paper, 10 if quick else 200) * 1e3,
        "mujoco_trial_ms": _trial_s(MujocoPlant(), case2, paper, 2 if quick else 20) * 1e3,
        "mujoco_trial3_ms": _arm_trial_s(2 if quick else 20) * 1e3,
    }
    figures |= _robot_trial_figures(2 if quick else 20)
    figures |= _robot_table_figures(quick)
    return figures | _sweep_figures(quick) | _c_trial_figure(10 if quick else 200)


def _sweep_figures(quick: bool) -> dict:
    """The sweep engine's speed-up on two workers over one, and its overhead per task.

    The task alone, the one-worker sweep and the two-worker sweep are timed in turn, three
    rounds (one with ``quick``), and their medians compared, so that a shared machine's load
    drifting during the benchmark weighs on all three alike.
    """
    trials, n = _SWEEP_TRIALS[quick], _SWEEP_TASKS[quick]
    texts = [Task("paper", seed, None, Perturbation(), 1, trials).text() for seed in range(n)]
    _warm_worker()
    alone_s, one_s, two_s, free = [], [], [], []
    # The loop's two processes are forked first, before the cluster's client starts threads.
    with TaskPool(_loop, None, (), 2) as pool:
        _free_cores(pool)
        with local_cluster(2) as client:
            client.run(_warm_worker)
            first = sorted(client.scheduler_info()["workers"])[0]

            def sweep(**where) -> float:
                start = time.perf_counter()
                futures = [client.submit(run_task, t, pure=False, **where) for t in texts]
                client.gather(futures)
                return time.perf_counter() - start

            for _ in range(1 if quick else 3):
                alone = texts[:1] if quick else texts
                start = time.perf_counter()
                for text in alone:
                    run_task(text)
                alone_s.append((time.perf_counter() - start) / len(alone))
                one_s.append(sweep(workers=[first], allow_other_workers=False))
                two_s.append(sweep())
                free.append(_free_cores(pool))
    task_s, one, two = (float(np.median(x)) for x in (alone_s, one_s, two_s))
    overhead = (one / len(texts) - task_s) / task_s
    return {
        "sweep_speedup": one / two,
        "sweep_task_s": task_s,
        "sweep_overhead": max(overhead, 1e-6),
        "free_cores_speedup": float(np.median(free)),
    }


def _free_cores(pool: TaskPool) -> float:
    """Two processes' throughput of a pure-Python loop over one's: how many cores are free.

    The loop runs once in this process, then in both of ``pool``'s forked processes at once.
    """
    start = time.perf_counter()
    _loop(None)
    one = time.perf_counter() - start
    start = time.perf_counter()
    for future in [pool.submit(), pool.submit()]:
        future.result()
    return 2.0 * one / (time.perf_counter() - start)


def _loop(context) -> int:
    total = 0
    for i in range(_CORE_LOOP):
        total += i
    return total


def _warm_worker() -> None:
    """Load what a sweep task runs: the demo's modules and the plant's compiled trial loop."""
    from bmc.experiments import demo

    plant = demo.condition_plant("paper")
    reference = quintic_reference()
    plant.run_trial(reference, plant.oracle(reference), HybridController())


def _c_trial_figure(repeats: int) -> dict:
    c_ms = c_trial_ms(repeats)
    if c_ms is None:
        print("bench: no C compiler (cc or $CC): c_trial_ms left out", file=sys.stderr)
        return {}
    return {"c_trial_ms": c_ms}
