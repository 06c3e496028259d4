"""The benchmark figures of ``bmc bench``: every documented key, and relations between them that
hold on any machine (no wall-clock thresholds: times are measured in benchmarks, not tests)."""

from __future__ import annotations

import importlib.metadata
import math
import re

import numpy as np
import pytest

from bmc import bench
from bmc.errors import BmcError
from bmc.experiments.exact import random_targets
from bmc.motion.paper import PRIMITIVE
from bmc.plants.c_reference import c_compiler
from bmc.plants.conditions import ROBOT_NAMES


@pytest.fixture(scope="module")
def figures() -> dict:
    return bench.run(quick=True)


def _documented_keys() -> set[str]:
    returns = bench.run.__doc__.split("Returns")[1]
    return set(re.findall(r"``(\w+)``:", returns))


def test_every_documented_figure_is_reported(figures):
    documented = _documented_keys()
    if c_compiler() is None:  # the C reference is left out, said in one line, without a compiler
        documented -= {"c_trial_ms"}
    try:  # the real arms' trials likewise without the robots extra
        importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        documented -= {"ur5_trial_ms", "panda_trial_ms"}
        documented -= {f"{r}_table_{k}" for r in ROBOT_NAMES for k in bench._TABLE_KEYS}
    assert documented == set(figures)


def test_figures_are_positive_and_finite(figures):
    for key, value in figures.items():
        assert math.isfinite(value) and value > 0, key


def test_einsum_reference_is_beside_composition(figures):
    # The ratio is the two rates of the same run, not a third measurement.
    assert figures["compose_vs_einsum"] == pytest.approx(
        figures["compose_per_s"] / figures["einsum_eq27_per_s"], rel=1e-12
    )
    # The batch is the documented one: 200 random targets (seed 0) at 1 kHz.
    batch = random_targets(np.random.default_rng(0), PRIMITIVE, 200)
    samples = int(np.mean([round(m.duration * 1000) + 1 for m in batch]))
    assert figures["compose_samples_per_target"] == samples == 2797


def test_robot_tables_time_a_composition_of_the_exact_torque(figures):
    """The real arms' composition from a saved table: what was timed is the target's torque."""
    if not all(f"{robot}_table_error" in figures for robot in ROBOT_NAMES):
        pytest.skip("no robots extra: the robots' table keys are left out")
    for robot in ROBOT_NAMES:
        # quick: a 201-sample table (10 ms grid), cubic interpolation and Simpson's rule on it:
        # measured 2.5e-8 (UR5) and 5.4e-8 (Panda) of peak; the 2001-sample table ~1e-11. A
        # wrong column or sign is off by 1e-2 or more.
        assert figures[f"{robot}_table_error"] < 1e-6
        # Times are positive and finite (their values are the benchmark's, not a test's).
        for key in ("table_process_s", "table_compose_ms"):
            assert 0.0 < figures[f"{robot}_{key}"] < float("inf")


def test_einsum_operands_have_the_documented_shape():
    regressors, series = bench.einsum_eq27_operands(2797, 2, 16)
    assert regressors.shape == (2797, 2, 16) and series.shape == (2797, 16)
    # The reference evaluates eq. (27)'s product: one torque per sample and joint.
    assert np.einsum("kjc,kc->kj", regressors, series).shape == (2797, 2)


def test_median_seconds_refuses_no_repeats():
    with pytest.raises(BmcError, match="repeats"):
        bench.median_seconds(lambda: None, 0)
