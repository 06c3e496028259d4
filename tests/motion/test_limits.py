"""Joint limits (issue 14): specs and manifests give them; motions and programs beyond are refused."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bmc.cli import main
from bmc.errors import BmcError, FileFormatError
from bmc.files.basis import load_basis, save_basis
from bmc.files.spec import default_spec_path, load_spec
from bmc.files.target import save_target
from bmc.motion.limits import JointLimits, joint_range
from bmc.motion.motion import Motion
from bmc.motion.paper import PRIMITIVE, table_ii
from bmc.motion.program import move
from bmc.motion.time_scale import Linear
from helpers import PICK3, reduced_spec

#: PICK3's joint 2 goes down to -20 deg in its segment 2.

# Table I's motions stay within them (joint 1 from -50 to 30 deg, joint 2 from 5 to 117 deg).
LIMITS = JointLimits.from_degrees([-90.0, -15.0], [90.0, 120.0], source="test")


def test_a_quintic_moves_between_its_postures_at_rest():
    m = move(PRIMITIVE, np.deg2rad([-40.0, 10.0]), np.deg2rad([20.0, -30.0]), Linear(0.8))
    lowest, highest = joint_range(m)
    np.testing.assert_allclose(np.rad2deg(lowest), [-40.0, -30.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.rad2deg(highest), [20.0, 10.0], rtol=0, atol=1e-12)


def test_a_motion_within_the_limits_passes_and_one_beyond_is_named():
    inside = move(PRIMITIVE, np.deg2rad([-40.0, 10.0]), np.deg2rad([20.0, -15.0]), Linear(0.8))
    LIMITS.check(inside, "move")  # reaches -15 deg, the limit itself: within
    beyond = move(PRIMITIVE, np.deg2rad([-40.0, 10.0]), np.deg2rad([20.0, -15.5]), Linear(0.8))
    with pytest.raises(BmcError) as info:
        LIMITS.check(beyond, "move")
    assert str(info.value) == (
        "move: joint 2 reaches -15.5 deg, below its lowest angle -15 deg (test)"
    )
    up = move(PRIMITIVE, np.deg2rad([0.0, 0.0]), np.deg2rad([95.0, 0.0]), Linear(0.8))
    with pytest.raises(
        BmcError, match=r"^move: joint 1 reaches 95 deg, above its highest angle 90"
    ):
        LIMITS.check(up, "move")
    with pytest.raises(BmcError, match="has 3 joints, the joint limits 2"):
        LIMITS.check(Motion(PRIMITIVE, [1.0, 1.0, 1.0], [0.0, 0.0, 0.0], Linear(1.0)), "m")


@pytest.mark.parametrize(
    "low, high, message",
    [
        ([0.0, 10.0], [5.0, 10.0], r"^joint limits\.low: expected values below joint limits\.high"),
        ([0.0, 10.0], [5.0], "high"),
        ([], [], "one pair per joint"),
        ([0.0, np.nan], [5.0, 10.0], "low"),
    ],
)
def test_bad_limits_are_refused(low, high, message):
    with pytest.raises(BmcError, match=message):
        JointLimits.from_degrees(low, high)


def _spec_with(tmp_path, keys: str):
    """The shipped spec with ``keys`` added to its ``[controller]`` table."""
    lines = default_spec_path().read_text().splitlines(keepends=True)
    at = next(i for i, line in enumerate(lines) if line.startswith("[controller]"))
    path = tmp_path / "spec.toml"
    path.write_text("".join([*lines[: at + 1], keys, *lines[at + 1 :]]))
    return path


def test_a_spec_gives_the_limits_and_refuses_its_motions_beyond(tmp_path):
    keys = "joint_min_deg = [-170, -150]\njoint_max_deg = [170, 150]\n"
    spec = load_spec(_spec_with(tmp_path, keys))
    np.testing.assert_allclose(np.rad2deg(spec.joint_limits.high), [170.0, 150.0])
    # Table I's motions start joint 1 at -50 deg: a lowest angle of -40 deg refuses them.
    path = _spec_with(tmp_path, "joint_min_deg = [-40, -150]\njoint_max_deg = [170, 150]\n")
    with pytest.raises(FileFormatError) as info:
        load_spec(path)
    message = str(info.value)
    assert message.startswith(f"{path}: motion 'a': joint 1 reaches -50 deg, below its lowest")
    assert f"({path}.controller.joint_min_deg/joint_max_deg)" in message and "\n" not in message


@pytest.mark.parametrize(
    "keys, message",
    [
        ("joint_min_deg = [-170, -150]\n", "joint_min_deg without joint_max_deg; expected both"),
        ("joint_max_deg = [170, 150]\n", "joint_max_deg without joint_min_deg; expected both"),
        (
            "joint_min_deg = [-170]\njoint_max_deg = [170, 150]\n",
            ".controller.joint_min_deg: expected 2 values",
        ),
        (
            "joint_min_deg = [10, -150]\njoint_max_deg = [0, 150]\n",
            ".controller.joint_min_deg: expected values below",
        ),
        (
            "joint_min_deg = ['a', 0]\njoint_max_deg = [1, 150]\n",
            ".controller.joint_min_deg: expected a list of finite numbers",
        ),
    ],
)
def test_bad_limit_keys_of_a_spec_are_one_line(tmp_path, keys, message):
    with pytest.raises(FileFormatError) as info:
        load_spec(_spec_with(tmp_path, keys))
    assert message in str(info.value) and "\n" not in str(info.value)


def test_the_manifest_keeps_the_limits(tmp_path, paper_basis):
    limits = JointLimits.from_degrees([-170.75, -150.5], [170.0, 150.25])
    save_basis(tmp_path / "basis.toml", replace(paper_basis, joint_limits=limits))
    text = (tmp_path / "basis.toml").read_text()
    # Written to the files' digits: the degrees given, not their radians' rounding.
    assert "joint_min_deg = [\n    -170.75,\n    -150.5,\n]" in text
    assert "joint_max_deg = [\n    170.0,\n    150.25,\n]" in text
    read = load_basis(tmp_path / "basis.toml").joint_limits
    np.testing.assert_allclose(read.low, limits.low, rtol=1e-15)
    np.testing.assert_allclose(read.high, limits.high, rtol=1e-15)
    save_basis(tmp_path / "none" / "basis.toml", paper_basis)
    assert load_basis(tmp_path / "none" / "basis.toml").joint_limits is None
    # Three limits for the two joints of the structure: named by the key.
    three = text.replace("    -150.5,\n]", "    -150.5,\n    0.0,\n]", 1)
    (tmp_path / "basis.toml").write_text(
        three.replace("    150.25,\n]", "    150.25,\n    1.0,\n]", 1)
    )
    with pytest.raises(FileFormatError) as info:
        load_basis(tmp_path / "basis.toml")
    assert str(info.value) == (
        f"{tmp_path / 'basis.toml'}.joint_min_deg: expected 2 values (degrees, one per joint), "
        "got [-170.75, -150.5, 0.0]"
    )


def test_three_joints():
    limits = JointLimits.from_degrees([-90.0, -90.0, -10.0], [90.0, 90.0, 10.0])
    inside = Motion.from_degrees(PRIMITIVE, (0.5, -0.5, 0.1), (0.0, 0.0, 0.0), Linear(1.0))
    limits.check(inside, "m")  # joint 3 reaches 8 deg
    beyond = Motion.from_degrees(PRIMITIVE, (0.5, -0.5, -0.2), (0.0, 0.0, 0.0), Linear(1.0))
    with pytest.raises(BmcError, match=r"^m: joint 3 reaches -16 deg, below its lowest angle -10"):
        limits.check(beyond, "m")


@pytest.fixture()
def limited(tmp_path, paper_basis):
    manifest = tmp_path / "basis" / "basis.toml"
    save_basis(manifest, replace(paper_basis, joint_limits=LIMITS))
    (tmp_path / "pick.toml").write_text(PICK3)
    return manifest, tmp_path / "pick.toml"


def _refused(capsys, argv, *parts):
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    for part in parts:
        assert part in err, err


def test_compose_check_and_retime_refuse_a_program_beyond_the_manifests_limits(
    tmp_path, limited, capsys
):
    manifest, program = limited
    out = tmp_path / "out.csv"
    named = (
        f"{program}: program segment 2 ('2'): joint 2 reaches -20 deg, below its lowest angle "
        f"-15 deg ({manifest}.joint_min_deg/joint_max_deg)"
    )
    _refused(capsys, ["compose", "--basis", manifest, "--program", program, "--out", out], named)
    _refused(capsys, ["check", "--basis", manifest, "--program", program], named)
    fast = tmp_path / "fast.toml"
    _refused(
        capsys,
        [
            "retime",
            "--basis",
            manifest,
            "--program",
            program,
            "--out",
            fast,
            "--torque-limit",
            "60,20",
        ],
        named,
    )
    assert not out.exists() and not fast.exists()
    # Within the limits the same program composes and checks.
    (tmp_path / "inside.toml").write_text(PICK3.replace("-20.0", "-15.0"))
    inside = tmp_path / "inside.toml"
    assert main(["check", "--basis", str(manifest), "--program", str(inside)]) == 0
    assert (
        main(["compose", "--basis", str(manifest), "--program", str(inside), "--out", str(out)])
        == 0
    )


def test_compose_and_check_refuse_a_target_beyond_the_limits_from_a_manifest_or_saved_table(
    tmp_path, limited, capsys
):
    manifest, _ = limited
    # Table II case 1 moves joint 2 from its start down past -15 deg.
    target = next(m for m in table_ii() if joint_range(m)[0][1] < np.deg2rad(-15.0))
    save_target(tmp_path / "t.toml", target)
    out = tmp_path / "tau.csv"
    part = f"{tmp_path / 't.toml'}: target {target.name!r}: joint 2 reaches"
    _refused(capsys, ["compose", "--basis", manifest, "--target", tmp_path / "t.toml", "--out", out],
             part)  # fmt: skip
    _refused(capsys, ["check", "--basis", manifest, "--target", tmp_path / "t.toml"], part)
    assert main(["table", "--basis", str(manifest), "--out", str(tmp_path / "table.npz")]) == 0
    table = ["compose", "--table", tmp_path / "table.npz", "--target", tmp_path / "t.toml"]
    _refused(capsys, [*table, "--out", out], part)
    # The table carries the limits: refused still where its manifest has gone.
    manifest.rename(manifest.with_name("moved.toml"))
    _refused(capsys, [*table, "--out", out], part)
    assert not out.exists()


def test_a_warm_start_refuses_a_motion_beyond_the_basis_limits(tmp_path, limited, capsys):
    manifest, _ = limited
    # A spec of its own (no limits) with a motion that starts joint 1 at -95 deg.
    spec = reduced_spec(tmp_path / "spec.toml", ())
    spec.write_text(
        spec.read_text()
        + '[[motion]]\nname = "far"\nscales = [1.0, 1.0]\nstart_deg = [-95.0, 5.0]\n'
        + 'time_scale = { kind = "linear", rate = 1.0 }\n'
    )
    state = tmp_path / "s"
    argv = ["ilc", "init", spec, "--state", state, "--from-basis", manifest]
    _refused(capsys, argv, f"{manifest}: motion 'far' of ", "joint 1 reaches -95 deg, below its")
    assert not state.exists()


def test_a_manifest_whose_own_motions_leave_its_range_is_refused(tmp_path, paper_basis):
    with pytest.raises(BmcError, match=r"basis motion 'a': joint 2 reaches 117 deg, above its"):
        replace(paper_basis, joint_limits=JointLimits.from_degrees([-90, -90], [90, 90]))


def test_bmc_learn_writes_the_specs_limits_into_the_manifest(tmp_path, capsys):
    spec = _spec_with(tmp_path, "joint_min_deg = [-170, -150]\njoint_max_deg = [170, 150]\n")
    out = tmp_path / "out"
    assert main(["learn", str(spec), "--out", str(out), "--trials", "3"]) == 0
    capsys.readouterr()
    limits = load_basis(out / "basis.toml").joint_limits
    # Degrees to radians and back, through the file's digits: the given degrees to rounding.
    np.testing.assert_allclose(np.rad2deg(limits.low), [-170.0, -150.0], rtol=1e-15)
    np.testing.assert_allclose(np.rad2deg(limits.high), [170.0, 150.0], rtol=1e-15)
