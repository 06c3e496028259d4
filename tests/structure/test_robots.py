"""Arms nobody here modelled (issue 15): the UR5 and the Panda of example-robot-data.

Exact basis torques (Pinocchio's RNEA under gravity, plus viscous and Coulomb friction) compose
a random 3 s target with a polynomial time scale through the files and the CLI, from the basis
and from a table saved by ``bmc table``; the saved table refuses a basis or model that changed;
MuJoCo's inverse dynamics of each compiled arm-only URDF equal Pinocchio's RNEA.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from bmc.cli import main
from bmc.experiments.exact import exact_basis, exact_torque
from bmc.files.basis import save_basis
from bmc.files.columns import joint_columns, read_csv
from bmc.files.ptable_cache import cache_path
from bmc.files.target import save_target
from bmc.motion.motion import Motion
from bmc.motion.paper import PRIMITIVE
from bmc.motion.time_scale import Linear, Polynomial
from bmc.structure import ModelStructure
from helpers import SRC, relative_error, skip_without_robots

pin = pytest.importorskip("pinocchio")
skip_without_robots()

from bmc.files.robots import write_arm_urdf  # noqa: E402

# Composition from exact basis torques, through files (17 digits) and the CLI: 1 kHz records
# interpolated by cubics and Simpson's rule on the 1 ms p-table grid, times cond B (~1.5e4 on
# the UR5's seeded basis): measured 1.8e-12 of peak on the UR5. The issue asks for 1e-8.
EXACT = 1e-8

# MuJoCo's and Pinocchio's inverse dynamics are both exact recursions in double precision on
# the same inertials: they differ by rounding (measured 2-3e-14 N·m for the torques, 4-5e-15 for the
# mass matrices, on both arms). The issue asks for 1e-9 N·m: rounding's margin is 30,000x, and a
# wrong inertial or frame would be off by far more.
INVERSE = 1e-9


class RneaArm:
    """Pinocchio's RNEA of a model under its gravity, plus viscous and Coulomb friction."""

    def __init__(self, model, viscous, coulomb):
        self.model, self.data = model, model.createData()
        self.viscous, self.coulomb = np.asarray(viscous), np.asarray(coulomb)

    def inverse_dynamics(self, q, qd, qdd):
        tau = np.array([pin.rnea(self.model, self.data, *x) for x in zip(q, qd, qdd, strict=True)])
        return tau + self.viscous * qd + self.coulomb * np.sign(qd)


@pytest.fixture(scope="module", params=["ur5", "panda"])
def robot_files(request, tmp_path_factory):
    """An exact basis (the minimum bmc check names plus three linear motions) and a 3 s target
    with a polynomial time scale, written beside the arm-only URDF."""
    name = request.param
    root = tmp_path_factory.mktemp(name)
    s = ModelStructure.from_file(write_arm_urdf(name, root / f"{name}.urdf"))
    n = s.n_joints
    rng = np.random.default_rng(5)
    arm = RneaArm(s.model, rng.uniform(0.5, 3.0, n), rng.uniform(0.5, 3.0, n))
    motions = []
    for i in range(s.required_motions() + 3):
        scales = rng.uniform(0.5, 1.3, n) * rng.choice((-1.0, 1.0), n)
        start = np.deg2rad(rng.uniform(-60.0, 60.0, n))
        rate = round(float(rng.uniform(0.6, 1.6)), 1)  # r(T) a whole number of 1 kHz periods
        motions.append(Motion(PRIMITIVE, scales, start, Linear(rate), f"b{i}"))
    save_basis(root / "basis.toml", exact_basis(arm, motions, structure=s))
    # r(t) = 1.5 t - 0.6 t² + 0.3 t³: r(2 s) = 3 s, its rate between 1.1 and 3.9.
    target = Motion(
        PRIMITIVE,
        rng.uniform(0.5, 1.0, n) * rng.choice((-1.0, 1.0), n),
        np.deg2rad(rng.uniform(-40.0, 40.0, n)),
        Polynomial((0.0, 1.5, -0.6, 0.3)),
        "t3",
    )
    save_target(root / "target.toml", target)
    return root, n, exact_torque(arm, target)[1]


def _torque(path, n):
    cols = read_csv(path, ["t_s", *joint_columns("tau", "Nm", n)])
    return np.column_stack([cols[f"tau{j}_Nm"] for j in range(1, n + 1)])


def test_compose_exact_from_basis_and_saved_table(robot_files, capsys):
    root, n, exact = robot_files
    basis, target = str(root / "basis.toml"), str(root / "target.toml")
    assert main(["compose", "--basis", basis, "--target", target, "--out",
                 str(root / "cold.csv"), "--solver", "plain"]) == 0  # fmt: skip
    # Model structures from a file are cached beside the manifest now.
    assert cache_path(root / "basis.toml", "plain").is_file()
    assert main(["table", "--basis", basis, "--out", str(root / "T.npz"), "--solver", "plain"]) == 0
    assert main(["compose", "--table", str(root / "T.npz"), "--target", target, "--out",
                 str(root / "saved.csv")]) == 0  # fmt: skip
    # With --basis too, the table is checked to be that basis'.
    assert main(["compose", "--table", str(root / "T.npz"), "--basis", basis, "--target", target,
                 "--out", str(root / "checked.csv")]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "3001 samples over 3 s" in out and "from " in out
    cold, saved = _torque(root / "cold.csv", n), _torque(root / "saved.csv", n)
    assert relative_error(cold, exact) < EXACT
    # The saved table is the computed one, array for array: the same torque to the last digit.
    np.testing.assert_array_equal(saved, cold)
    np.testing.assert_array_equal(_torque(root / "checked.csv", n), cold)


def test_compose_from_table_interpreted_equals_compiled(robot_files):
    """bmc compose at 1 kHz runs its kernels interpreted (no numba) in a process of its own:
    the torque from the saved table is the compiled run's (the Newton-Euler pass is numpy in
    both; the time scale's inverse and the stencil differ in form only)."""
    root, n, exact = robot_files
    table = root / "T.npz"
    if not table.is_file():
        assert main(["table", "--basis", str(root / "basis.toml"), "--out", str(table),
                     "--solver", "plain"]) == 0  # fmt: skip
    code = (
        "import sys\nfrom bmc.cli import main\nstatus = main(sys.argv[1:])\n"
        "print('numba loaded:', 'numba' in sys.modules)\nsys.exit(status)\n"
    )
    runs = {}
    for mode, env in (("interpreted", {}), ("compiled", {"NUMBA_DISABLE_JIT": "0"})):
        out = root / f"{mode}.csv"
        argv = ["compose", "--table", str(table), "--target", str(root / "target.toml"),
                "--out", str(out)]  # fmt: skip
        done = subprocess.run(
            [sys.executable, "-c", code, *argv],
            capture_output=True,
            text=True,
            # Whatever the calling environment says, the interpreted run has no NUMBA switch.
            env={
                **{k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_JIT"},
                **env,
                "PYTHONPATH": str(SRC),
            },
            check=True,
        )
        runs[mode] = (done.stdout, _torque(out, n))
    assert "numba loaded: False" in runs["interpreted"][0]
    assert "numba loaded: True" in runs["compiled"][0]
    interpreted, compiled = runs["interpreted"][1], runs["compiled"][1]
    # Primitive times agree to Newton's tolerance (~1e-14 s) and eq. (27) is summed in another
    # order: rounding times cond B (~1e4), measured below 1e-13 of peak; a wrong column is ~1e-2.
    assert np.abs(interpreted - compiled).max() <= 1e-11 * np.abs(compiled).max()
    assert relative_error(interpreted, exact) < EXACT


def test_saved_table_refuses_what_changed(robot_files, tmp_path, capsys):
    root, _, _ = robot_files
    for f in root.iterdir():
        if f.suffix in (".toml", ".csv", ".urdf"):
            shutil.copy(f, tmp_path / f.name)
    basis, target = str(tmp_path / "basis.toml"), str(tmp_path / "target.toml")
    table = str(tmp_path / "T.npz")
    assert main(["table", "--basis", basis, "--out", table, "--solver", "plain"]) == 0
    capsys.readouterr()

    def refused(*extra):
        code = main(["compose", "--table", table, *extra, "--target", target, "--out",
                     str(tmp_path / "x.csv")])  # fmt: skip
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and not (tmp_path / "x.csv").exists()
        return err

    # The same basis copied elsewhere is the same basis: its files' bytes are.
    assert main(["compose", "--table", table, "--basis", str(root / "basis.toml"), "--target",
                 target, "--out", str(tmp_path / "copy.csv")]) == 0  # fmt: skip
    capsys.readouterr()
    # A basis record edited since the table was saved: named with --basis, and found again
    # through the table's own manifest without it.
    csv = tmp_path / "b0.csv"
    csv.write_text(csv.read_text() + "\n")  # any byte: the digest is of the files' bytes
    assert "made from another basis than" in refused("--basis", basis)
    assert "its files changed since: rerun bmc table" in refused()
    # The model edited: the structure the table was solved for is gone.
    (tmp_path / "basis.toml").unlink()  # no manifest to check: the model still is
    urdf = next(tmp_path.glob("*.urdf"))
    urdf.write_text(urdf.read_text().replace("<robot", "<!-- edited -->\n<robot", 1))
    assert "is missing or changed: rerun bmc table" in refused()
    # Not a table at all.
    (tmp_path / "T.npz").write_bytes(b"not a zip")
    assert "not a table bmc table wrote" in refused()


def test_table_needs_basis_or_table(robot_files, capsys):
    root, _, _ = robot_files
    code = main(["compose", "--target", str(root / "target.toml"), "--out", str(root / "y.csv")])
    assert code == 2 and "--basis or --table: expected one" in capsys.readouterr().err


# -- MuJoCo's inverse dynamics of the compiled URDF ------------------------------------------------


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_mujoco_inverse_dynamics_equal_rnea(name, tmp_path):
    """The URDF as the plant compiles it (motors added, RK4 at 1 ms): its inverse dynamics are
    Pinocchio's RNEA plus the URDF's <dynamics damping> (UR5 0, Panda 0.003 N·m·s/rad)."""
    mujoco = pytest.importorskip("mujoco")
    from bmc.plants.mujoco import URDF_TIMESTEP, MujocoPlant

    urdf = write_arm_urdf(name, tmp_path / f"{name}.urdf")
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    plant = MujocoPlant(urdf)
    mj = plant.model
    assert plant.n_joints == model.nv and mj.nu == model.nv  # a motor on every arm joint
    assert mj.opt.timestep == URDF_TIMESTEP and mj.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    damping = {"ur5": 0.0, "panda": 0.003}[name]  # the package's URDFs say so
    np.testing.assert_array_equal(mj.dof_damping, damping)
    np.testing.assert_array_equal(mj.dof_frictionloss, 0.0)
    md = mujoco.MjData(mj)

    def inverse(q, qd, qdd):
        md.qpos[:], md.qvel[:], md.qacc[:] = q, qd, qdd
        mujoco.mj_inverse(mj, md)
        return md.qfrc_inverse.copy()

    rng = np.random.default_rng(0)
    worst_tau = worst_mass = 0.0
    zero, eye = np.zeros(model.nv), np.eye(model.nv)
    low, high = model.lowerPositionLimit, model.upperPositionLimit
    # Postures inside the joint limits: outside, MuJoCo's limit constraints act (the Panda's
    # joint 4 lies in [-3.07, -0.07] rad: at 0 its limit pushes with ~480 N·m).
    q = low + (high - low) * rng.uniform(0.05, 0.95, (20, model.nv))
    qd, qdd = rng.uniform(-2.0, 2.0, (2, 20, model.nv))
    rnea = np.array([pin.rnea(model, data, *x) for x in zip(q, qd, qdd, strict=True)])
    worst_tau = np.abs(plant.inverse_dynamics(q, qd, qdd) - (rnea + damping * qd)).max()
    for qi in q:
        # MuJoCo's mass matrix column by column: inverse dynamics at rest, less gravity.
        rest = inverse(qi, zero, zero)
        mass = np.column_stack([inverse(qi, zero, e) - rest for e in eye])
        upper = pin.crba(model, data, qi)  # Pinocchio fills the upper triangle
        crba = np.triu(upper) + np.triu(upper, 1).T
        worst_mass = max(worst_mass, np.abs(mass - crba).max())
    assert worst_tau <= INVERSE and worst_mass <= INVERSE


def test_urdf_dynamics_become_damping_and_frictionloss(tmp_path):
    """<dynamics damping friction> become MuJoCo's damping and frictionloss; a joint without
    <dynamics> keeps the URDF standard's default, no friction."""
    pytest.importorskip("mujoco")
    from bmc.plants.mujoco import URDF_DEFAULT_DAMPING, URDF_DEFAULT_FRICTION, MujocoPlant

    text = write_arm_urdf("ur5", tmp_path / "ur5.urdf").read_text()
    dynamics = '<dynamics damping="0.0" friction="0.0" />'
    assert text.count(dynamics) == 6
    # Joints 1-5 given damping and friction, joint 6 none at all.
    edited = text.replace(dynamics, '<dynamics damping="0.4" friction="0.7" />', 5)
    edited = edited.replace(dynamics, "")
    (tmp_path / "edited.urdf").write_text(edited)
    plant = MujocoPlant(tmp_path / "edited.urdf")
    np.testing.assert_array_equal(plant.model.dof_damping, [0.4] * 5 + [URDF_DEFAULT_DAMPING])
    np.testing.assert_array_equal(plant.model.dof_frictionloss, [0.7] * 5 + [URDF_DEFAULT_FRICTION])


def test_package_urdf_with_meshes_is_one_line(tmp_path):
    """The package's own URDF names meshes MuJoCo cannot open: one line, no traceback."""
    pytest.importorskip("mujoco")
    from bmc.errors import BmcError
    from bmc.files.robots import robot_urdf
    from bmc.plants.mujoco import MujocoPlant

    with pytest.raises(BmcError, match=r"MujocoPlant\.model_path: could not load") as info:
        MujocoPlant(robot_urdf("panda"))
    assert "\n" not in str(info.value)
