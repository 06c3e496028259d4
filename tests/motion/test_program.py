"""Programs: point-to-point moves with dwells, composed over the whole program (eq. 27 per move)."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.cli import main
from bmc.compose import compose, compose_program, p_table
from bmc.errors import BmcError, FileFormatError
from bmc.experiments.exact import exact_basis
from bmc.files.basis import save_basis
from bmc.files.program import load_program, save_program
from bmc.motion.paper import PRIMITIVE, table_i
from bmc.motion.program import Program, Segment, move
from bmc.motion.time_scale import Linear, Polynomial
from bmc.plants.analytic import AnalyticPlant
from bmc.plants.two_link import TwoLinkArm
from bmc.trial import Reference

#: Five segments: dwells, a polynomial time scale, a joint that does not move (segment 4's 2).
PICK = """name = "pick"
start_deg = [-40.0, 10.0]

[[segment]]
to_deg = [20.0, 45.0]
duration_s = 1.6
dwell_s = 0.3

[[segment]]
to_deg = [-10.0, -20.0]
time_scale = { kind = "polynomial", coefficients = [0.0, 1.1, -0.475, 0.275] }

[[segment]]
to_deg = [-10.0, 60.0]
duration_s = 2.2
dwell_s = 0.25

[[segment]]
to_deg = [30.0, 60.0]
duration_s = 1.9

[[segment]]
to_deg = [-40.0, 10.0]
duration_s = 2.6
dwell_s = 0.1
"""

# From exact basis torques a move composes to ~1e-11 of peak (tests/structure/test_model.py):
# the issue asks for 1e-8 over the whole program, moves and dwells.
EXACT = 1e-8


@pytest.fixture()
def pick(tmp_path):
    (tmp_path / "pick.toml").write_text(PICK)
    return load_program(tmp_path / "pick.toml", PRIMITIVE)


def _exact_program_torque(arm, program, t):
    """The arm's inverse dynamics along the program: in the moves, and at rest in the dwells."""
    traj = program.sample(1000.0)
    np.testing.assert_array_equal(traj.t, t)
    return arm.inverse_dynamics(traj.q, traj.qd, traj.qdd)


def _relative_rms(composed, exact):
    return (
        np.sqrt(np.mean((composed - exact) ** 2, axis=0)).max()
        / np.sqrt(np.mean(exact**2, axis=0)).max()
    )


def test_a_move_is_a_motion_of_the_class():
    m = move(PRIMITIVE, np.deg2rad([-40.0, 10.0]), np.deg2rad([20.0, 10.0]), Linear(0.8))
    np.testing.assert_allclose(m.scales, [60.0 / 80.0, 0.0], rtol=1e-15)
    end = m.at_primitive_time(np.array([PRIMITIVE.duration])).q[0]
    np.testing.assert_allclose(np.rad2deg(end), [20.0, 10.0], rtol=0, atol=1e-12)


def test_program_file_reads_and_round_trips(pick, tmp_path):
    assert [s.dwell_s for s in pick.segments] == [0.3, 0.0, 0.25, 0.0, 0.1]
    assert isinstance(pick.segments[1].motion.time_scale, Polynomial)
    # duration_s = 1.6 is a linear time scale of slope 1.6 / T.
    assert pick.segments[0].motion.duration == pytest.approx(1.6, abs=1e-15)
    assert pick.duration == pytest.approx(1.9 + 2.5 + 2.45 + 1.9 + 2.7, abs=1e-12)
    save_program(tmp_path / "again.toml", pick)
    again = load_program(tmp_path / "again.toml", PRIMITIVE)
    for a, b in zip(pick.segments, again.segments, strict=True):
        np.testing.assert_allclose(a.motion.scales, b.motion.scales, rtol=1e-12)
        assert a.dwell_s == b.dwell_s


def test_exact_basis_composes_the_whole_program_on_the_paper_structure(pick):
    arm = TwoLinkArm()
    comp = compose_program(p_table(exact_basis(arm, table_i())), pick)
    exact = _exact_program_torque(arm, pick, comp.t)
    assert _relative_rms(comp.tau, exact) <= EXACT
    # Continuous at the boundaries up to the Coulomb step at rest: across a boundary the torque
    # jumps by at most rho (sgn 0 = 0 at rest) plus what the rigid-body torque changes in 1 ms
    # near rest (below 0.05 N·m on these moves).
    for i, start in enumerate(pick.starts[1:], start=1):
        k = round(start * 1000)
        assert comp.segment[k] == i and comp.segment[k - 1] == i - 1
        assert np.all(np.abs(comp.tau[k] - comp.tau[k - 1]) <= arm.coulomb + 0.05)


def test_exact_basis_composes_a_program_under_gravity_with_three_joints():
    """A model structure with gravity: the torque in a dwell is the gravity holding torque."""
    pin = pytest.importorskip("pinocchio")
    from bmc.structure import ModelStructure
    from helpers import TEST_DATA
    from structure.test_model import PinocchioArm, random_basis

    model = pin.buildModelFromUrdf(str(TEST_DATA / "planar3.urdf"))
    arm = PinocchioArm(model, viscous=[1.0, 0.8, 0.5], coulomb=[0.6, 0.4, 0.3])
    structure = ModelStructure(model)
    basis = exact_basis(
        arm, random_basis(3, structure.required_motions() + 2, 11), structure=structure
    )
    here = np.deg2rad([10.0, -20.0, 30.0])
    segments = []
    for to, seconds, dwell in (([40.0, 0.0, 10.0], 1.8, 0.4), ([0.0, 30.0, -20.0], 2.4, 0.0),
                               ([10.0, -20.0, 30.0], 2.0, 0.2)):  # fmt: skip
        to = np.deg2rad(to)
        segments.append(Segment(move(PRIMITIVE, here, to, Linear(seconds / 2.0)), dwell))
        here = to
    program = Program(tuple(segments))
    comp = compose_program(p_table(basis), program)
    exact = _exact_program_torque(arm, program, comp.t)
    assert _relative_rms(comp.tau, exact) <= EXACT
    dwell = ~comp.moving
    assert np.abs(comp.tau[dwell]).max() > 1.0  # gravity holds the arm: not a zero torque


def test_a_program_tracks_as_its_segments_do_alone(pick):
    """On the paper plant, the program's composed feedforward tracks within 2x of the worst of
    its segments run alone (the same basis, held torques)."""
    arm = TwoLinkArm()
    plant = AnalyticPlant(arm)
    table = p_table(exact_basis(plant, table_i(), held=True))
    from bmc.control import HybridController

    controller = HybridController()
    comp = compose_program(table, pick)
    traj = pick.sample(1000.0)
    ref = Reference.from_samples(traj.q, traj.qd, qdd=traj.qdd)
    log = plant.run_trial(ref, comp.tau, controller)
    whole = np.sqrt(np.mean(np.sum((log.qd_true - ref.qd) ** 2, axis=1)))
    alone = []
    for seg in pick.segments:
        seg_traj = seg.motion.sample(1000.0)
        seg_ref = Reference.from_samples(seg_traj.q, seg_traj.qd, qdd=seg_traj.qdd)
        seg_log = plant.run_trial(seg_ref, compose(table, seg.motion).tau, controller)
        alone.append(np.sqrt(np.mean(np.sum((seg_log.qd_true - seg_ref.qd) ** 2, axis=1))))
    assert whole <= 2.0 * max(alone)


@pytest.mark.parametrize(
    "edit, message",
    [
        (("duration_s = 1.6\n", ""), "expected one of duration_s"),
        (
            (
                "duration_s = 1.6\n",
                "duration_s = 1.6\ntime_scale = { kind = 'linear', rate = 1.0 }\n",
            ),
            "both",
        ),
        (("to_deg = [20.0, 45.0]", "to_deg = [-40.0, 10.0]"), "moves no joint"),
        (("to_deg = [20.0, 45.0]", "to_deg = [20.0]"), "to_deg"),
        (("duration_s = 1.6", "duration_s = -1.6"), "duration_s"),
        (("dwell_s = 0.3", "dwell_s = -0.3"), "dwell_s"),
        (
            ("coefficients = [0.0, 1.1, -0.475, 0.275]", "coefficients = [0.0, 1.0, -2.0]"),
            "segment 2",
        ),
        (
            (
                "[[segment]]\nto_deg = [20.0, 45.0]",
                "[[segment]]\ncolour = 1\nto_deg = [20.0, 45.0]",
            ),
            "colour",
        ),
    ],
)
def test_bad_programs_are_refused_in_one_line(tmp_path, edit, message):
    old, new = edit
    assert old in PICK
    (tmp_path / "p.toml").write_text(PICK.replace(old, new, 1))
    with pytest.raises(FileFormatError) as info:
        load_program(tmp_path / "p.toml", PRIMITIVE)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_a_program_must_continue_where_it_stopped():
    a = Segment(move(PRIMITIVE, [0.0, 0.0], [0.5, 0.5], Linear(1.0)))
    b = Segment(move(PRIMITIVE, [0.1, 0.5], [0.0, 0.0], Linear(1.0)))
    with pytest.raises(BmcError, match="expected the previous end"):
        Program((a, b))


def test_compose_and_check_a_program_through_files(tmp_path, paper_basis, capsys):
    save_basis(tmp_path / "basis" / "basis.toml", paper_basis)
    (tmp_path / "pick.toml").write_text(PICK)
    out = tmp_path / "tau.csv"
    args = ["--basis", tmp_path / "basis" / "basis.toml", "--program", tmp_path / "pick.toml"]
    assert main(["compose", *map(str, args), "--out", str(out), "--band"]) == 0
    header, *rows = out.read_text().splitlines()
    assert header == "t_s,tau1_Nm,tau2_Nm,band1_Nm,band2_Nm"
    assert len(rows) == 11451  # 11.45 s at 1 kHz, both ends
    capsys.readouterr()
    assert main(["check", *map(str, args), "--torque-limit", "60,20"]) == 0
    assert "torque margin" in capsys.readouterr().out
    # Limits below what the program needs: exit 1, naming the segment, the joint and the time.
    assert main(["check", *map(str, args), "--torque-limit", "20,5"]) == 1
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith("program: segment 1, joint 2 at t = ") and "beyond the limit 5" in last
