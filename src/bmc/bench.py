"""Benchmarks behind ``bmc bench``: medians of wall time on this machine, never timed in tests."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from bmc.compose import compose, compose_many, p_table
from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.experiments.arm import ARM_MODEL, arm_spec_path, arm_targets
from bmc.experiments.exact import exact_basis, random_targets
from bmc.files.spec import load_spec
from bmc.motion.paper import PRIMITIVE, table_i, table_ii
from bmc.plants.analytic import AnalyticPlant
from bmc.plants.mujoco import MujocoPlant, default_model_path
from bmc.plants.two_link import TwoLinkArm
from bmc.trial import quintic_reference

__all__ = ["median_seconds", "run"]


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
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise BmcError(f"median_seconds: repeats: expected an integer >= 1, got {repeats!r}")
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def _model_regressors_s(repeats: int) -> float:
    import pinocchio

    from bmc.structure import ModelStructure

    structure = ModelStructure(pinocchio.buildSampleModelManipulator())
    motion = random_targets(np.random.default_rng(0), PRIMITIVE, 1, 6)[0]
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
        ``model_regressors_ms``: ``[N_x1 | N_x2]`` of a six-joint motion (Pinocchio's sample
        manipulator, :class:`~bmc.structure.ModelStructure`) on the 2001-sample grid, median.
        ``trial_ms``: one 2.5 s trial (Table II Case 2, oracle feedforward) of the analytic plant
        at 1 kHz under the hybrid controller, median. ``mujoco_trial_ms``: the same trial on the
        MuJoCo plant (shipped MJCF, 1 ms physics step), median. ``mujoco_trial3_ms``: a 2.5 s
        trial of the shipped three-joint arm under gravity on MuJoCo (its example's first target
        and gains, :mod:`bmc.experiments.arm`), median. Each trial time covers the whole
        ``run_trial`` call with the plant's oracle feedforward, after three warm-up trials.
    """
    table = p_table(exact_basis(TwoLinkArm(), table_i()))
    case2, paper = quintic_reference(), HybridController()  # Table II Case 2, the paper's gains
    target = table_ii()[0]
    batch = random_targets(np.random.default_rng(0), PRIMITIVE, 200)
    compose_s = median_seconds(lambda: compose(table, target), 20 if quick else 300)
    batch_s = median_seconds(lambda: compose_many(table, batch), 1 if quick else 7, warmup=1)
    return {
        "compose_ms": compose_s * 1e3,
        "compose_per_s": len(batch) / batch_s,
        "compose_samples_per_target": int(np.mean([round(m.duration * 1000) + 1 for m in batch])),
        "model_regressors_ms": _model_regressors_s(3 if quick else 20) * 1e3,
        "trial_ms": _trial_s(AnalyticPlant(), case2, paper, 10 if quick else 200) * 1e3,
        "mujoco_trial_ms": _trial_s(MujocoPlant(), case2, paper, 2 if quick else 20) * 1e3,
        "mujoco_trial3_ms": _arm_trial_s(2 if quick else 20) * 1e3,
    }
