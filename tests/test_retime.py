"""Retiming: the fastest linear and cubic time scales of a move within torque limits, from
composed torque alone, against the same optimum from the plant's true inverse dynamics, the
retimed program run on the saturated plant, and TOPP-RA on the true model."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.cli import main
from bmc.compose import compose, p_table
from bmc.errors import BmcError
from bmc.experiments.demo import condition_plant, designed_rotor_spec_path, learn_basis
from bmc.experiments.exact import exact_basis
from bmc.files.basis import save_basis
from bmc.files.program import load_program
from bmc.files.spec import default_spec_path, load_spec
from bmc.motion.paper import PRIMITIVE, table_i
from bmc.motion.program import Program, Segment, move
from bmc.motion.time_scale import Linear, Polynomial
from bmc.plants.analytic import demo_plant
from bmc.plants.two_link import TwoLinkArm
from bmc.retime import composed_need, fastest, retime_program, retime_segment, with_duration
from bmc.robust import robust_p_table
from helpers import EXTRA_MOTIONS, PICK3
from retime_reference import run_on_plant, topp_ra, true_need

LIMIT = np.array([60.0, 20.0])  # the default arm's drives (the shipped spec's torque_limit_Nm)
PERIOD = 1e-3  # the 1 kHz control grid

# The bound on the composed optimum against the true model's, same family: 3 %.
WITHIN = 0.03


@pytest.fixture(scope="module")
def pick3(tmp_path_factory):
    path = tmp_path_factory.mktemp("retime") / "pick3.toml"
    path.write_text(PICK3)
    return load_program(path, PRIMITIVE)


@pytest.fixture(scope="module")
def exact_table():
    return p_table(exact_basis(TwoLinkArm(), table_i()))


def _learn(condition: str, designed: bool = False, extra: tuple = ()):
    """The demo's learned basis of one condition (the demo's seed and learner: the same torques
    `bmc demo --conditions paper,stribeck` writes to basis/<condition>[_designed_rotor]), its
    robust table, the plant and the spec; ``extra`` motions are learned after Table I's."""
    spec = load_spec(default_spec_path())
    plant = condition_plant(condition)
    motions, structure = (*table_i(), *extra), None
    if designed:
        rotor = load_spec(designed_rotor_spec_path())
        motions, structure = rotor.motions, rotor.structure
    basis, _, _ = learn_basis(
        condition, motions, plant, spec, spec.learner, lambda _: None, structure=structure
    )
    return condition, basis, robust_p_table(basis).table, plant, spec


@pytest.fixture(scope="module", params=["paper", "stribeck"])
def learned(request):
    """The learned Table I basis (the paper's structure)."""
    return _learn(request.param)


@pytest.fixture(scope="module")
def learned_designed():
    """The learned designed basis of the model structure with rotor and friction columns, under
    Stribeck friction (on ``paper`` the Table I basis is within 0.15 % already)."""
    return _learn("stribeck", designed=True)


@pytest.fixture(scope="module")
def learned_six():
    """Table I and two more motions (``e``, ``f``), learned under Stribeck friction, composed
    under the paper's structure: equations to spare for eq. (22)'s eight unknowns."""
    return _learn("stribeck", extra=EXTRA_MOTIONS)


def _move(seconds=1.6):
    return move(PRIMITIVE, np.deg2rad([-40.0, 10.0]), np.deg2rad([20.0, 45.0]), Linear(seconds / 2))


def _peak(need, motion):
    return float(np.max(need(motion) / LIMIT[None, :]))


# -- the search on exact torques -------------------------------------------------------------


def test_exact_torques_give_the_true_model_optimum(exact_table):
    """Exact basis torques compose the arm's inverse dynamics to ~1e-11: the composed optimum is
    the true one, in both families, to the search's 1e-4 and one control period of rounding."""
    motion = _move()
    composed = retime_segment(exact_table, motion, LIMIT, margin=1.0)
    true = fastest(true_need(TwoLinkArm(), held=False), motion, LIMIT, period_s=PERIOD)
    for a, b in ((composed.linear, true.linear), (composed.polynomial, true.polynomial)):
        assert abs(a.duration - b.duration) <= PERIOD + 2e-4 * b.duration
    # The path is kept: same primitive, scales and start.
    for m in (composed.linear, composed.polynomial):
        assert m.same_path(motion)


def test_the_linear_optimum_is_feasible_and_one_period_less_is_not(exact_table):
    motion = _move()
    found = retime_segment(exact_table, motion, LIMIT, margin=1.0, polynomial=False)
    need = composed_need(exact_table, margin=1.0)
    assert found.polynomial is None and found.best is found.linear
    assert _peak(need, found.linear) <= 1.0 and found.linear_peak <= 1.0
    assert isinstance(found.linear.time_scale, Linear)
    # Whole control periods (to rounding), and the period before is beyond the limit.
    periods = found.linear.duration / PERIOD
    assert abs(periods - round(periods)) <= 1e-6
    assert _peak(need, with_duration(motion, found.linear.duration - PERIOD)) > 1.0
    # From a slower and from a faster start: the same optimum.
    for seconds in (0.5, 6.0):
        again = retime_segment(exact_table, _move(seconds), LIMIT, margin=1.0, polynomial=False)
        assert again.linear.duration == pytest.approx(found.linear.duration, abs=PERIOD)


def test_the_cubic_time_scale_meets_conditions_9_and_is_faster(exact_table):
    found = retime_segment(exact_table, _move(), LIMIT, margin=1.0)
    ts = found.polynomial.time_scale
    assert isinstance(ts, Polynomial) and len(ts.coefficients) <= 4 and ts.coefficients[0] == 0.0
    ts.validate(PRIMITIVE.duration)  # (9): r(0) = 0, C², 0 < r' < inf on [0, T]
    assert found.polynomial_peak <= 1.0
    assert _peak(composed_need(exact_table, margin=1.0), found.polynomial) <= 1.0
    # Measured: 9 % shorter than the linear optimum on this move (0.785 against 0.864 s); the
    # bound leaves room for the search's stopping point.
    assert found.polynomial.duration <= 0.95 * found.linear.duration
    assert found.best is found.polynomial
    # "A few hundred compositions at most": ~450 measured (40 shapes, ~10 each).
    assert found.evaluations <= 600


def test_a_margin_factor_keeps_the_composed_torque_below_that_fraction(exact_table):
    full = retime_segment(exact_table, _move(), LIMIT, margin=1.0, polynomial=False)
    ninety = retime_segment(exact_table, _move(), LIMIT, margin=0.9, polynomial=False)
    comp = compose(exact_table, ninety.linear)
    assert np.max(np.abs(comp.tau) / LIMIT[None, :]) <= 0.9
    assert ninety.linear.duration > full.linear.duration
    # Torque ~ 1/D²: 90 % of the torque is ~sqrt(1/0.9) = 1.054 of the duration (friction and
    # one period of rounding make it a little more or less).
    assert ninety.linear.duration / full.linear.duration == pytest.approx(0.9**-0.5, rel=0.01)


def test_topp_ra_is_the_physical_limit_of_the_path():
    """TOPP-RA (any profile, true model, torque limits) is faster than the best cubic time scale
    from the same model, which is faster than the linear one; speed limits slow it down."""
    pytest.importorskip("toppra")
    plant = demo_plant("paper")
    motion = _move()
    true = fastest(true_need(plant), motion, LIMIT, period_s=PERIOD)
    optimal, peak = topp_ra(plant, motion, LIMIT, grid=501)
    limited, _ = topp_ra(
        plant, motion, LIMIT, [2.0, 2.5], grid=501
    )  # the shipped envelope's speeds
    # TOPP-RA meets its constraints at its grid points; the friction's fixed point to 1e-6.
    assert peak <= 1.0 + 1e-6
    assert optimal < limited and optimal < true.polynomial.duration < true.linear.duration


# -- learned data: the must-show ---------------------------------------------------------------


def test_learned_composed_optimum_is_within_3_percent_of_the_true_model(learned, pick3):
    """From the learned Table I basis (robust composition), with no margin, the same family's
    optimum as the plant's own inverse dynamics gives: linear within 3 % on both conditions, the
    cubic on ``paper``. Under Stribeck friction the cubic optimum is longer, measured 1.5-4.1 %
    at seed 0 (conservative there, never shorter than the true optimum by more than a period;
    at seed 2 two moves come out 0.5-0.6 % shorter). Not for the friction the paper's structure
    lacks: from the stribeck plant's exact torques Table I's robust table is within 0.8 %. Four motions determine eq. (22)'s eight unknowns with no equation to
    spare, so each learned record's error reaches ``p`` whole, and ``∫p``, which a nonlinear
    time scale weighs by ``N_x2 ∝ α³β`` (bmc.uncertainty's note), adds it up (see
    ``test_two_more_motions_bring_both_families_within_3_percent``)."""
    name, _, table, plant, _ = learned
    need = true_need(plant)
    for seg in pick3.segments:
        composed = retime_segment(table, seg.motion, LIMIT, margin=1.0)
        true = fastest(need, seg.motion, LIMIT, period_s=PERIOD)
        ratio = composed.linear.duration / true.linear.duration
        assert abs(ratio - 1.0) <= WITHIN, (name, seg.motion.name, ratio)
        cubic = composed.polynomial.duration / true.polynomial.duration
        if name == "paper":
            assert abs(cubic - 1.0) <= WITHIN, (name, seg.motion.name, cubic)
        else:
            # 5 %: the measured 4.0 % and the search's stopping point.
            assert -PERIOD / true.polynomial.duration <= cubic - 1.0 <= 0.05


def test_two_more_motions_bring_both_families_within_3_percent(learned_six, pick3):
    """Table I + e, f under Stribeck friction, the paper's structure without friction columns:
    both families within 3 % of the true model's optimum (measured: within 0.2 %, against 4.1 %
    for Table I alone), and the retimed program runs on the saturated plant within the limits."""
    _, _, table, plant, spec = learned_six
    _assert_both_families_within_3_percent(learned_six, pick3)
    run = run_on_plant(plant, table, retime_program(table, pick3, LIMIT), LIMIT, spec.controller)
    assert run["violations"] == 0 and run["commanded_peak"] <= 1.0, run


def test_the_designed_basis_is_within_3_percent_in_both_families(learned_designed, pick3):
    """The demo's designed basis under the model structure (viscous and Coulomb columns, seven
    motions): both families within 3 % of the true model's optimum under Stribeck friction too
    (measured: the same durations to one control period)."""
    _assert_both_families_within_3_percent(learned_designed, pick3)


def _assert_both_families_within_3_percent(learned, program) -> None:
    """Every move's composed linear and cubic optimum (no margin) within 3 % of the true
    model's."""
    name, _, table, plant, _ = learned
    need = true_need(plant)
    for seg in program.segments:
        composed = retime_segment(table, seg.motion, LIMIT, margin=1.0)
        true = fastest(need, seg.motion, LIMIT, period_s=PERIOD)
        for a, b in ((composed.linear, true.linear), (composed.polynomial, true.polynomial)):
            assert abs(a.duration / b.duration - 1.0) <= WITHIN, (name, seg.motion.name)


def test_the_retimed_program_runs_on_the_plant_within_the_limits(learned, pick3):
    """With the band as margin, the retimed program's feedforward plus feedback stays within
    the torque limits on the saturated plant: zero samples beyond, on both conditions."""
    name, _, table, plant, spec = learned
    fast = retime_program(table, pick3, LIMIT)
    assert [s.dwell_s for s in fast.segments] == [s.dwell_s for s in pick3.segments]
    for a, b in zip(fast.segments, pick3.segments, strict=True):
        assert a.motion.same_path(b.motion)
    # Measured: 2.44 s (paper) and 2.53 s (stribeck) for the given 6.3 s.
    assert fast.duration <= 0.45 * pick3.duration
    run = run_on_plant(plant, table, fast, LIMIT, spec.controller)
    assert run["violations"] == 0 and run["commanded_peak"] <= 1.0, (name, run)
    # Without a margin, feedback has no room: the limits are reached (the band is the margin).
    bare = run_on_plant(
        plant,
        table,
        retime_program(table, pick3, LIMIT, margin=1.0, polynomial=False),
        LIMIT,
        spec.controller,
    )
    assert bare["commanded_peak"] > run["commanded_peak"]


# -- the command and refusals -------------------------------------------------------------------


def test_bmc_retime_writes_a_program_that_bmc_check_accepts(tmp_path, paper_basis, capsys):
    save_basis(tmp_path / "basis" / "basis.toml", paper_basis)
    (tmp_path / "pick3.toml").write_text(PICK3)
    basis, out = str(tmp_path / "basis" / "basis.toml"), str(tmp_path / "fast.toml")
    args = ["retime", "--basis", basis, "--program", str(tmp_path / "pick3.toml"), "--out", out]
    assert main([*args, "--margin", "0.9", "--torque-limit", "60,20", "--linear"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].startswith("  segment 1 ('1'): 1.6 s -> linear ")
    fast = load_program(out, PRIMITIVE)
    assert len(fast.segments) == 3 and fast.duration < 0.5 * 6.3
    assert main(["check", "--basis", basis, "--program", out, "--torque-limit", "60,20"]) == 0
    capsys.readouterr()
    # Below the 90 % of the limits the search allowed: bmc check refuses it.
    assert main(["check", "--basis", basis, "--program", out, "--torque-limit", "50,17"]) == 1


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--margin", "1.5"], "--margin: expected 'band' or a factor in (0, 1], got '1.5'"),
        (["--margin", "wide"], "--margin: expected 'band' or a factor in (0, 1]"),
        (["--torque-limit", "60"], "--torque-limit: expected 2 values"),
        ([], "--torque-limit: expected N·m per joint (NM,NM,...), or torque_limit_Nm in"),
        (["--torque-limit", "60,1"], "joint 2 needs"),
    ],
)
def test_bad_retime_arguments_are_refused_in_one_line(
    tmp_path, paper_basis, capsys, extra, message
):
    # The exact basis has no torque_limit_Nm: the limits must come from --torque-limit.
    save_basis(tmp_path / "basis.toml", paper_basis)
    (tmp_path / "p.toml").write_text(PICK3)
    out = tmp_path / "fast.toml"
    args = [
        "retime",
        "--basis",
        str(tmp_path / "basis.toml"),
        "--program",
        str(tmp_path / "p.toml"),
    ]
    try:
        status = main([*args, "--out", str(out), "--linear", *extra])
    except SystemExit as exc:  # the parser's refusals exit at once
        status = exc.code
    assert status == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not out.exists()


def test_refusals_of_the_python_api(exact_table):
    motion = _move()
    with pytest.raises(BmcError, match=r"margin: expected 'band' or a factor in \(0, 1\]"):
        retime_segment(exact_table, motion, LIMIT, margin="wide")
    with pytest.raises(BmcError, match="margin"):
        retime_segment(exact_table, motion, LIMIT, margin=0.0)
    with pytest.raises(
        BmcError, match=r"limit_nm: expected finite values > 0, 2 \(one per joint\)"
    ):
        retime_segment(exact_table, motion, [60.0])
    # Joint 2's Coulomb friction is 1.2 N·m: a limit of 1 N·m is beyond reach at any speed.
    with pytest.raises(BmcError, match=r"joint 2 needs .* even over .* s; expected a limit above"):
        retime_segment(exact_table, motion, [60.0, 1.0], margin=1.0, polynomial=False)
    with pytest.raises(BmcError, match="program segment 1"):
        retime_program(exact_table, Program((Segment(motion),)), [60.0, 1.0], margin=1.0)
    with pytest.raises(BmcError, match="expected a Program"):
        retime_program(exact_table, motion, LIMIT)
