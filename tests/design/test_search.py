"""Basis design: the objective, the designed basis for the shipped envelope, the spec, bad input."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad_vec

from bmc.cli.design import add_design_parser, main_design
from bmc.compose import compose, p_table
from bmc.design.envelope import paper_basis
from bmc.design.objective import (
    _population_worst,
    amplification,
    population_regressors,
    start_dependence,
)
from bmc.design.search import _objective_data, design_basis
from bmc.errors import BmcError
from bmc.experiments.exact import exact_basis, exact_torque
from bmc.files.envelope import load_envelope
from bmc.files.spec import default_spec_path, load_spec
from bmc.motion.motion import Motion
from bmc.motion.paper import PRIMITIVE, table_i, table_ii
from bmc.motion.time_scale import Linear, Polynomial
from bmc.plants.two_link import TwoLinkArm
from bmc.structure import PaperTwoLink
from helpers import PACKAGE_DATA, SHIPPED_ENVELOPE, edited_envelope, relative_error

SHIPPED = SHIPPED_ENVELOPE


def _b(motions, t):
    return np.concatenate([PaperTwoLink().regressors(m, np.atleast_1d(t))[0][0] for m in motions])


def _direct(basis, target, t):
    """g_x(t) from its definition: pseudo-inverses at single instants, the integral by quadrature."""
    s = PaperTwoLink()
    n1, n2 = (a[0] for a in s.regressors(target, np.array([t])))
    instant = np.linalg.norm(n1 @ np.linalg.pinv(_b(basis, t)), 2)
    integral, _ = quad_vec(lambda u: np.linalg.pinv(_b(basis, u)), 0.0, t, epsabs=1e-12)
    return instant, np.linalg.norm(n2 @ integral, 2)


@pytest.mark.parametrize("five", [False, True], ids=["table_i", "table_i_plus_one"])
def test_objective_matches_direct_computation(five):
    basis = table_i()
    if five:  # more motions than the minimum: the least-squares pseudo-inverse
        basis.append(Motion.from_degrees(PRIMITIVE, (-0.7, 0.5), (20.0, -40.0), Linear(1.7), "e"))
    amp = amplification(basis, table_ii())
    for k, target in enumerate(table_ii()):
        for i in (0, 26, 65, 100):  # t = 0, 0.52, 1.3, 2 s on the 101-sample grid
            instant, integral = _direct(basis, target, amp.t[i])
            # Both are SVD pseudo-inverses of the same matrix (cond <= 4.3e3): rounding only.
            assert amp.instant[k, i] == pytest.approx(instant, rel=1e-9, abs=1e-9)
            # The trapezoidal rule on the 20 ms grid against adaptive quadrature: h^2 / 12 times
            # B^+'s curvature, measured <= 1e-4 of the integral.
            assert amp.integral[k, i] == pytest.approx(integral, rel=1e-3, abs=1e-9)
    assert amp.worst == pytest.approx(np.max(amp.instant + amp.integral))
    if not five:  # the paper's basis: cond B(t) of 1,092-4,249 (DESIGN.md section 1)
        assert 4200 < amp.max_condition < 4300 and 1000 < amp.condition.min() < 1100
    else:  # one more motion that differs in every respect: measured 251
        assert amp.max_condition < 500


def _params(basis):
    """The optimiser's parameters of basis motions: one candidate, (1, M, 2 n + 1)."""
    return np.array([[(*m.scales, *m.start, m.time_scale.rate) for m in basis]])


def test_optimiser_kernel_agrees_with_amplification():
    env = load_envelope(SHIPPED)
    data = _objective_data(env)
    rng = np.random.default_rng(1)
    for basis in (table_i(), [_random_basis_motion(rng, i) for i in range(4)]):
        b = population_regressors(env.structure, env.primitive, _params(basis), data.t)
        kernel = _population_worst(b, data.n1, data.n2, data.sigma, data.dt)[0]
        # Cholesky of B^T B loses cond(B)^2 eps (~4e-9 for Table I) against the SVD.
        assert kernel == pytest.approx(amplification(basis, env.targets).worst, rel=1e-7)


def test_population_regressors_are_eq_20():
    """The compiled population path gives PaperTwoLink's own eq. (20), to the bit."""
    rng = np.random.default_rng(2)
    basis = [_random_basis_motion(rng, i) for i in range(5)]
    t = np.linspace(0.0, PRIMITIVE.duration, 41)
    b = population_regressors(PaperTwoLink(), PRIMITIVE, _params(basis), t)[0]
    expected = np.concatenate([PaperTwoLink().regressors(m, t)[0] for m in basis], axis=1)
    assert np.array_equal(b, expected)


def test_only_joint_2_start_is_designed_under_eq_20():
    # Eq. (20) depends on joint 2's angle only: q01 is no design variable.
    assert start_dependence(PaperTwoLink(), PRIMITIVE).tolist() == [False, True]
    env = load_envelope(SHIPPED)
    assert env.variables_per_motion == 4 and env.n_variables == 16


def _random_basis_motion(rng, i):
    scales = rng.uniform(0.3, 1.0, 2) * rng.choice([-1.0, 1.0], 2)
    start = rng.uniform(-20.0, 20.0, 2)
    return Motion.from_degrees(PRIMITIVE, scales, start, Linear(rng.uniform(0.6, 2.0)), f"r{i}")


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    """`bmc design` on the shipped envelope, once: the search is deterministic for its seed, so
    every test of its output reads this one run."""
    out = tmp_path_factory.mktemp("design") / "designed_basis.toml"
    lines: list[str] = []
    assert main_design(SHIPPED, out, progress=lines.append) == 0
    return load_envelope(SHIPPED), out, lines


def test_design_beats_table_i_for_table_ii(designed):
    _, out, _ = designed
    spec = load_spec(out)
    design = amplification(spec.motions, table_ii())
    paper = amplification(table_i(), table_ii())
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
        assert env.rate_min <= m.time_scale.rate <= env.rate_max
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
    design = amplification(load_spec(out).motions, env.targets)
    paper = amplification(paper_basis(env.primitive), env.targets)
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
    assert first.amplification.worst == second.amplification.worst
    other = design_basis(dataclasses.replace(env, seed=1))
    assert not all(m == n for m, n in zip(first.motions, other.motions, strict=True))


def test_learning_tables_are_copied(tmp_path):
    text = SHIPPED.read_text().replace("max_iterations = 100", "max_iterations = 3")
    text = text.replace("population = 10 ", "population = 5  ")
    text += (
        "\n[controller]\nkv = [2.0, 0.5]\nkp = [30.0, 4.0]\nrate_Hz = 500.0\n"
        "\n[learning]\nmax_trials = 7\n"
    )
    env_path = tmp_path / "env.toml"
    env_path.write_text(text)
    out = tmp_path / "spec.toml"
    main_design(env_path, out, progress=lambda line: None)
    spec = load_spec(out)
    assert spec.controller.kv.tolist() == [2.0, 0.5] and spec.rate == 500.0
    assert spec.learner.settings.max_trials == 7
    assert spec.learner.law.q_filter == load_spec(default_spec_path()).learner.law.q_filter
    for m in spec.motions:  # whole periods at 500 Hz
        assert m.sample(500.0).t[-1] == pytest.approx(m.duration, abs=1e-9)


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("rate_max = 2.0\n", "\n", "rate_max"),
        ("rate_max = 2.0\n", "rate_max = 2.0\nrate_mid = 1.0\n", "rate_mid"),
        ("n_motions = 4 ", "n_motions = 3 ", "n_motions"),
        ("n_motions = 4 ", "n_motions = 4.5 ", "n_motions"),
        ("scale_min = [-1.5, -1.5]", "scale_min = [-1.5, 1.6]", "scale_min"),
        ("rate_min = 0.6 ", "rate_min = 2.5 ", "rate_min"),
        ("joint_min_deg = [-55.0, -110.0]", "joint_min_deg = [-55.0, 130.0]", "joint_min_deg"),
        ("start_deg_max = [40.0, 120.0]", "start_deg_max = [40.0, -120.0]", "start_deg_min"),
        ("speed_limit_rad_s = [2.0, 2.5]", "speed_limit_rad_s = [2.0, 0.0]", "speed_limit_rad_s"),
        ("speed_limit_rad_s = [2.0, 2.5]", "speed_limit_rad_s = [2.0]", "speed_limit_rad_s"),
        ("scale_abs_min = [0.25, 0.25]", "scale_abs_min = [0.25, 1.6]", "scale_abs_min"),
        ("start_deg = [-30.0, 10.0]", "start_deg = [-30.0, 30.0]", "target[0]"),
        ("scale_min = [-1.0, -1.2]\nscale_max = [1.0,", "scale_min = [1.2, -1.2]\nscale_max = [1.3,", "target_range"),
        ("samples = 5\n", "samples = 0\n", "samples"),
        ("[primitive]", "[controller]\nkv = [1.0]\nkp = [1.0, 2.0]\n\n[primitive]", "controller"),
        ("[primitive]", "[law]\nkind = \"magic\"\n\n[primitive]", "law"),
        ("basis_error_Nm = [1.0, 1.0]", "basis_error_Nm = [1.0, -1.0]", "basis_error_Nm"),
    ],
    ids=[
        "missing", "unknown", "too_few_motions", "fractional_motions", "inverted_scale",
        "inverted_rate", "inverted_joint", "inverted_start", "zero_speed", "short_list",
        "abs_min_too_big", "target_outside", "range_outside", "range_samples", "bad_controller",
        "bad_law", "negative_error",
    ],
)  # fmt: skip
def test_bad_envelopes_give_one_line_errors(tmp_path, old, new, field):
    with pytest.raises(BmcError) as info:
        load_envelope(edited_envelope(tmp_path, old, new))
    message = str(info.value)
    assert "\n" not in message and field in message
    assert str(tmp_path / "env.toml") in message


def test_targets_are_required(tmp_path):
    text = SHIPPED.read_text()
    text = text[: text.index("# The paper's Table II targets.")]
    path = tmp_path / "env.toml"
    path.write_text(text)
    with pytest.raises(BmcError, match=r"target: expected one or more"):
        load_envelope(path)


def test_unsatisfiable_bounds(tmp_path):
    # Joint 2 may only start at 100-120 deg but must stay below 110 deg with |n| >= 0.25 (20 deg).
    path = edited_envelope(
        tmp_path, "start_deg_min = [-55.0, -110.0]", "start_deg_min = [-55.0, 100.0]"
    )
    with pytest.raises(BmcError, match=r"bounds: no start .* joint 2"):
        load_envelope(path)


def test_amplification_refuses_bad_bases():
    with pytest.raises(BmcError, match="at least 4 motions"):
        amplification(table_i()[:3], table_ii())
    curved = Motion.from_degrees(
        PRIMITIVE, (1.0, 1.0), (0.0, 0.0), Polynomial((0.0, 1.0, 0.1)), "curved"
    )
    with pytest.raises(BmcError, match="beta = 0"):
        amplification([*table_i()[:3], curved], table_ii())


def test_parser():
    parser = argparse.ArgumentParser(prog="bmc")
    add_design_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["design", "env.toml", "--out", "spec.toml"])
    assert (args.envelope, args.out) == (Path("env.toml"), Path("spec.toml"))
    assert args.command == "design"
    with pytest.raises(SystemExit):
        parser.parse_args(["design", "env.toml"])  # --out is required


def test_shipped_designed_spec_is_what_the_command_writes(designed):
    """The demo's BMC_designed learns src/bmc/data/designed_basis.toml: it must be exactly the
    output of `bmc design` on the shipped envelope (the design is deterministic given its seed)."""
    _, out, _ = designed
    assert out.read_text() == (PACKAGE_DATA / "designed_basis.toml").read_text()
