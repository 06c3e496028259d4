"""Basis design (bmc.design.search, `bmc design`): the designed basis for the shipped envelope,
the spec it writes, determinism."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bmc.cli.design import main_design
from bmc.compose import compose, p_table
from bmc.design.envelope import paper_basis
from bmc.design.objective import worst_case_gain
from bmc.design.search import design_basis
from bmc.experiments.exact import exact_basis, exact_torque
from bmc.files.envelope import load_envelope
from bmc.files.spec import default_spec_path, load_spec
from bmc.motion.paper import PRIMITIVE, table_i, table_ii
from bmc.motion.time_scale import Linear
from bmc.plants.two_link import TwoLinkArm
from helpers import PACKAGE_DATA, relative_error
from helpers import SHIPPED_ENVELOPE as SHIPPED


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    """`bmc design` on the shipped envelope, once: the search is deterministic for its seed, so
    every test of its output reads this one run."""
    out = tmp_path_factory.mktemp("design") / "designed_basis.toml"
    lines: list[str] = []
    assert main_design(SHIPPED, out, log_line=lines.append) == 0
    return load_envelope(SHIPPED), out, lines


def test_design_beats_table_i_for_table_ii(designed):
    _, out, _ = designed
    spec = load_spec(out)
    design = worst_case_gain(spec.motions, table_ii())
    paper = worst_case_gain(table_i(), table_ii())
    # Measured: design 3.2, Table I 467 (148x); max cond B 31 against 4,249. "Several times"
    # with a wide margin for another optimum of the same search: 20x and cond below 200.
    assert design.worst * 20 < paper.worst
    assert design.max_condition < 200 < 1000 < paper.max_condition


def test_design_respects_every_bound(designed):
    env, out, _ = designed
    spec = load_spec(out)
    assert len(spec.motions) == env.n_motions == 4
    for m in spec.motions:
        assert env.violations(m) == ""
        # And independently of Envelope.violations, on the motion's 1 kHz control grid:
        assert isinstance(m.time_scale, Linear)
        assert env.slope_min <= m.time_scale.slope <= env.slope_max
        assert np.all((env.scale_min <= m.scales) & (m.scales <= env.scale_max))
        assert np.all(np.abs(m.scales) >= env.scale_abs_min)
        assert np.all((env.start_min <= m.start) & (m.start <= env.start_max))
        traj = m.sample(1000.0)
        assert np.all(traj.q >= env.joint_min) and np.all(traj.q <= env.joint_max)
        assert np.all(np.abs(traj.qd).max(axis=0) <= env.speed_limit)
        # A whole number of control periods: the record covers [0, r(T)] on the control grid.
        assert traj.t[-1] == pytest.approx(m.duration, abs=1e-9)


def test_spec_loads_and_composes_table_ii_exactly(designed):
    _, out, _ = designed
    spec = load_spec(out)
    default = load_spec(default_spec_path())
    # The learning settings come from the shipped spec (the envelope has none).
    assert spec.primitive == PRIMITIVE
    assert np.array_equal(spec.controller.kv, default.controller.kv)
    assert repr(spec.learner.settings) == repr(default.learner.settings)
    arm = TwoLinkArm()
    table = p_table(exact_basis(arm, spec.motions))
    for target in table_ii():
        # Exact basis torques: interpolation and Simpson rounding only (measured ~2e-10).
        assert relative_error(compose(table, target).tau, exact_torque(arm, target)[1]) < 1e-8


def test_summary_names_both_objectives(designed):
    env, out, lines = designed
    text = "\n".join(lines)
    design = worst_case_gain(load_spec(out).motions, env.targets)
    paper = worst_case_gain(paper_basis(env.primitive), env.targets)
    assert f"design: worst-case noise amplification {design.worst:.4g}" in text
    assert f"paper's Table I basis: worst-case noise amplification {paper.worst:.4g}" in text
    assert f"max cond B(t) {paper.max_condition:.4g}" in text
    assert out.read_text().startswith("# Basis motions designed by `bmc design`")


def _small(env, **changes):
    # A short search (5 generations, 200 simplex evaluations): for behaviour, not for quality.
    return dataclasses.replace(
        env, max_iterations=5, population=5, polish_evaluations=200, **changes
    )


def test_design_is_deterministic_and_least_squares_works():
    env = _small(load_envelope(SHIPPED), n_motions=5)
    first, second = design_basis(env), design_basis(env)
    assert [m == n for m, n in zip(first.motions, second.motions, strict=True)] == [True] * 5
    assert first.worst_case_gain.worst == second.worst_case_gain.worst
    other = design_basis(dataclasses.replace(env, seed=1))
    assert not all(m == n for m, n in zip(first.motions, other.motions, strict=True))


def test_learning_tables_are_copied(tmp_path):
    text = SHIPPED.read_text().replace("max_iterations = 100", "max_iterations = 3")
    text = text.replace("population = 10 ", "population = 5  ")
    # A short search and a short polish, as in _small: the test is about the tables copied into
    # the spec, not about the design's quality.
    text = text.replace("samples = 101 ", "polish_evaluations = 200\nsamples = 101 ")
    text += (
        "\n[controller]\nkv = [2.0, 0.5]\nkp = [30.0, 4.0]\nrate_Hz = 500.0\n"
        "\n[learning]\nmax_trials = 7\n"
    )
    env_path = tmp_path / "env.toml"
    env_path.write_text(text)
    out = tmp_path / "spec.toml"
    main_design(env_path, out, log_line=lambda line: None)
    spec = load_spec(out)
    assert spec.controller.kv.tolist() == [2.0, 0.5] and spec.rate_hz == 500.0
    assert spec.learner.settings.max_trials == 7
    assert spec.learner.law.q_filter == load_spec(default_spec_path()).learner.law.q_filter
    for m in spec.motions:  # whole periods at 500 Hz
        assert m.sample(500.0).t[-1] == pytest.approx(m.duration, abs=1e-9)


def test_shipped_designed_spec_is_what_the_command_writes(designed):
    """The demo's BMC_designed learns src/bmc/data/designed_basis.toml: it must be exactly the
    output of `bmc design` on the shipped envelope (the design is deterministic given its seed)."""
    _, out, _ = designed
    assert out.read_text() == (PACKAGE_DATA / "designed_basis.toml").read_text()
