"""The structure derived from a kinematic model (bmc.structure.model): counts, eq. (19) against
Pinocchio's inverse dynamics, agreement with the paper's two-link structure, the rotor condition,
exactness on 3- and 6-joint arms with and without gravity, coverage, and the manifest."""

from __future__ import annotations

import shutil
import sys

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson

from bmc.basis import basis_coverage
from bmc.cli import main
from bmc.compose import compose, p_table
from bmc.errors import BmcError, FileFormatError, OutsideClassError
from bmc.experiments.exact import exact_basis, exact_torque, random_targets
from bmc.files.basis import load_basis, save_basis
from bmc.files.columns import read_csv
from bmc.files.target import save_target
from bmc.motion.motion import Motion
from bmc.motion.paper import PRIMITIVE, table_i, table_ii
from bmc.motion.time_scale import Linear, Polynomial
from bmc.plants.two_link import TwoLinkArm
from bmc.structure import ModelStructure, PaperTwoLink
from helpers import PACKAGE_DATA, TEST_DATA, pinocchio_two_link, relative_error

pin = pytest.importorskip("pinocchio")

DATA = TEST_DATA
PLANAR3 = DATA / "planar3.urdf"
PA10_MJCF = PACKAGE_DATA / "pa10_two_link.xml"

# Eq. (19) with the arm's own constants against RNEA: both are closed forms in double precision,
# and Simpson's rule on a 0.5 ms grid integrates the N_x2 term to ~1e-13 of peak (measured
# 2e-15–1e-14). 1e-9 leaves margin and catches any wrong column (the smallest, a Coulomb or
# rotor term, is ~1e-2 of peak).
EQ19 = 1e-9

# Composition from exact basis torques: 1 kHz records interpolated by cubics (~1e-13 relative),
# multiplied by cond B ≤ ~3e3, plus Simpson on the p-table grid: measured 1e-11–3e-10 of peak.
# The issue asks for 1e-6; 1e-8 keeps a margin of 30x over the worst measured value.
EXACT = 1e-8

# Two exact compositions of the same targets agree to the sum of their errors (each < 1e-10
# measured); the issue asks for 1e-7 of peak.
AGREE = 1e-7


class PinocchioArm:
    """Exact inverse dynamics of a Pinocchio model (RNEA with its armature) plus friction."""

    def __init__(self, model, viscous, coulomb):
        self.model = model
        self.data = model.createData()
        self.viscous = np.asarray(viscous, dtype=float)
        self.coulomb = np.asarray(coulomb, dtype=float)

    def inverse_dynamics(self, q, qd, qdd):
        tau = np.array([pin.rnea(self.model, self.data, *x) for x in zip(q, qd, qdd, strict=True)])
        return tau + self.viscous * qd + self.coulomb * np.sign(qd)


def randomised(model, seed: int):
    """The model with random inertias (off-centre, full tensors) and rotor inertias."""
    model = pin.Model(model)
    rng = np.random.default_rng(seed)
    for k in range(1, model.njoints):
        a = rng.normal(size=(3, 3))
        inertia = 0.01 * (a @ a.T + np.eye(3))
        model.inertias[k] = pin.Inertia(rng.uniform(0.5, 3.0), rng.uniform(-0.1, 0.1, 3), inertia)
    model.armature = rng.uniform(0.05, 0.5, model.nv)
    return model


def random_basis(n_joints: int, count: int, seed: int) -> list[Motion]:
    """Seeded basis motions: scales ±[0.5, 1.3], starts ±60°, linear rates 0.6–1.6 (0.1 steps,
    so that r(T) is a whole number of 1 kHz periods)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        scales = rng.uniform(0.5, 1.3, n_joints) * rng.choice((-1.0, 1.0), n_joints)
        start = np.deg2rad(rng.uniform(-60.0, 60.0, n_joints))
        rate = round(float(rng.uniform(0.6, 1.6)), 1)
        out.append(Motion(PRIMITIVE, scales, start, Linear(rate), f"b{i}"))
    return out


# A well-conditioned two-joint basis of six motions (name, scales, start_deg, rate): the best of
# 300 seeded random draws by max cond B(t) under the derived structure with rotor columns
# (61 over [0, T]; 45 under the paper's structure, against 1,100–4,250 for Table I). Six motions
# are what the 11 unknowns with rotor inertias need.
TWO_LINK_BASIS = (
    ("a", (-1.16, 1.16), (-1.0, 4.0), 1.3),
    ("b", (-0.58, 1.37), (-32.0, 38.0), 0.8),
    ("c", (0.62, 0.92), (12.0, -10.0), 0.8),
    ("d", (-1.0, -1.1), (-59.0, -55.0), 1.5),
    ("e", (0.79, 0.93), (-54.0, 57.0), 1.2),
    ("f", (0.58, -0.55), (17.0, -17.0), 1.4),
)


def two_link_basis() -> list[Motion]:
    return [
        Motion.from_degrees(PRIMITIVE, scales, start, Linear(rate), name=name)
        for name, scales, start, rate in TWO_LINK_BASIS
    ]


def _six_joint(gravity: bool):
    model = randomised(pin.buildSampleModelManipulator(), seed=1)
    if not gravity:
        model.gravity = pin.Motion.Zero()
    return model


def _three_joint(gravity: bool):
    model = randomised(pin.buildModelFromUrdf(str(PLANAR3)), seed=2)
    if not gravity:
        model.gravity = pin.Motion.Zero()
    return model


# -- counts --------------------------------------------------------------------------------------

# Identifiable entries of p (inertia with rotors, Coriolis, gravity, viscous, Coulomb) and the
# basis motions they need, ceil(n_unknowns / n_joints). Two joints without rotor columns: the
# paper's a11, a22 plus the centre of mass of link 2 along x and y (the paper assumes y = 0),
# a and its y twin in the Coriolis block; joint 1's rotor merges with Izz[joint1] (a11), joint
# 2's does not.
COUNTS = [
    # model, rotor, gravity, (inertia, coriolis, gravity, viscous, coulomb), unknowns, motions
    ("two_link", False, True, (4, 2, 0, 2, 2), 10, 5),
    ("two_link", True, True, (5, 2, 0, 2, 2), 11, 6),
    ("planar3", False, False, (7, 4, 0, 3, 3), 17, 6),
    ("planar3", True, False, (9, 4, 0, 3, 3), 19, 7),
    ("planar3", False, True, (7, 4, 6, 3, 3), 23, 8),
    ("planar3", True, True, (9, 4, 6, 3, 3), 25, 9),
    ("six", False, False, (32, 30, 0, 6, 6), 74, 13),
    ("six", True, False, (36, 30, 0, 6, 6), 78, 13),
    ("six", False, True, (32, 30, 12, 6, 6), 86, 15),
    ("six", True, True, (36, 30, 12, 6, 6), 90, 15),
]

MODELS = {
    "two_link": lambda: pinocchio_two_link(TwoLinkArm(), gravity=True),
    "planar3": lambda: pin.buildModelFromUrdf(str(PLANAR3)),
    "six": pin.buildSampleModelManipulator,
}


@pytest.mark.parametrize(("name", "rotor", "gravity", "blocks", "unknowns", "motions"), COUNTS)
def test_identifiable_counts(name, rotor, gravity, blocks, unknowns, motions):
    s = ModelStructure(MODELS[name](), rotor_inertia=rotor, gravity=gravity)
    assert tuple(s.block_sizes.values()) == blocks
    assert s.n_unknowns == len(s.unknowns) == unknowns
    assert s.required_motions() == motions
    assert len(set(s.unknowns)) == unknowns


def test_two_link_names():
    s = ModelStructure(pinocchio_two_link(TwoLinkArm(), gravity=True))
    assert s.unknowns == (
        "Izz[joint1]*eta_ddot",
        "mx[joint2]*eta_ddot",
        "my[joint2]*eta_ddot",
        "Izz[joint2]*eta_ddot",
        "Ir[joint2]*eta_ddot",
        "mx[joint2]*eta_dot^2",
        "my[joint2]*eta_dot^2",
        "d[joint1]*eta_dot",
        "d[joint2]*eta_dot",
        "rho[joint1]*sgn(eta_dot)",
        "rho[joint2]*sgn(eta_dot)",
    )
    # The base parameters are the paper's constants: Izz[joint2] is a22, and Izz[joint1] (with
    # joint 1's rotor) is a11 - a22, since Izz[joint2] acts on joint 1 through q̈1 + q̈2;
    # mx[joint2] times l1 is a; my[joint2] and joint 2's rotor are 0 for this arm.
    arm = TwoLinkArm()
    c = s.constants(viscous=arm.viscous, coulomb=arm.coulomb)
    pp = arm.paper_parameters
    l1 = arm.link_length[0]
    np.testing.assert_allclose(c[[0, 3]], [pp.a11 - pp.a22, pp.a22], rtol=1e-12)
    np.testing.assert_allclose(c[[1, 5]] * l1, [pp.a, pp.a], rtol=1e-12)
    np.testing.assert_allclose(c[[2, 4, 6]], 0.0, atol=1e-12)
    np.testing.assert_allclose(c[7:], [pp.d1, pp.d2, pp.rho1, pp.rho2], rtol=1e-12)


def test_switches_drop_columns():
    model = pin.buildModelFromUrdf(str(PLANAR3))
    s = ModelStructure(model, viscous=False, coulomb=False)
    assert s.block_sizes["viscous"] == s.block_sizes["coulomb"] == 0
    assert not any(u.startswith(("d[", "rho[")) for u in s.unknowns)
    # The caller's model is not modified (the structure works on copies).
    assert np.linalg.norm(model.gravity.linear) == pytest.approx(9.81)


# -- eq. (19) against RNEA -----------------------------------------------------------------------


@pytest.mark.parametrize("n_joints", [3, 6])
@pytest.mark.parametrize("gravity", [True, False])
def test_eq19_reproduces_rnea(n_joints, gravity):
    """N_x1 p + N_x2 ∫p with p = constants * shapes is the arm's inverse dynamics along a target
    with a nonlinear time scale (the N_x2 term acts)."""
    model = (_three_joint if n_joints == 3 else _six_joint)(gravity)
    rng = np.random.default_rng(9)
    viscous, coulomb = rng.uniform(0.5, 3.0, (2, n_joints))
    arm = PinocchioArm(model, viscous, coulomb)
    s = ModelStructure(model)
    t = np.linspace(0.0, PRIMITIVE.duration, 4001)
    for target in random_targets(np.random.default_rng(10), PRIMITIVE, 2, n_joints=n_joints):
        n1, n2 = s.regressors(target, t)
        assert np.any(n2 != 0.0)
        p = s.constants(viscous=viscous, coulomb=coulomb) * s.shapes(PRIMITIVE, t)
        integral = cumulative_simpson(p, x=t, axis=0, initial=0.0)
        tau = np.einsum("nij,nj->ni", n1, p) + np.einsum("nij,nj->ni", n2, integral)
        traj = target.at_primitive_time(t)
        assert relative_error(tau, arm.inverse_dynamics(traj.q, traj.qd, traj.qdd)) < EQ19


def test_gravity_entries_are_constant_in_primitive_time():
    """The p-table's gravity entries come out constant: the model's base parameters, at every t."""
    model = _three_joint(gravity=True)
    arm = PinocchioArm(model, (2.0, 1.0, 0.5), (1.5, 1.0, 0.4))
    s = ModelStructure(model)
    table = p_table(exact_basis(arm, random_basis(3, s.required_motions() + 2, 3), structure=s))
    expected = s.constants(viscous=arm.viscous, coulomb=arm.coulomb) * s.shapes(PRIMITIVE, table.t)
    g = [i for i, u in enumerate(s.unknowns) if u.endswith("*gravity")]
    assert len(g) == 6 and np.all(s.shapes(PRIMITIVE, table.t)[:, g] == 1.0)
    scale = np.abs(expected).max(axis=0)
    # Solved instant by instant from 1 kHz cubic interpolants: ~1e-11 of each entry's size.
    np.testing.assert_allclose(table.p[1:-1] / scale, expected[1:-1] / scale, atol=1e-8)
    assert np.ptp(table.p[:, g], axis=0).max() < 1e-8 * scale[g].min()


# -- the two-joint arm: agreement with the paper's structure, and the rotor condition ------------


def test_two_link_agrees_with_paper_structure(arm):
    basis_motions = two_link_basis()
    derived = ModelStructure(pinocchio_two_link(arm, gravity=True), rotor_inertia=False)
    assert basis_coverage(derived, basis_motions).suffices
    paper = p_table(exact_basis(arm, basis_motions))  # PaperTwoLink, least squares on 12 rows
    ours = p_table(exact_basis(arm, basis_motions, structure=derived))
    assert ours.condition.max() < 100  # measured 51 without rotor columns
    for target in table_ii():
        a, b = compose(paper, target), compose(ours, target)
        exact = exact_torque(arm, target)[1]
        assert relative_error(b.tau, a.tau, trim=0) < AGREE
        assert relative_error(b.tau, exact) < EXACT


def test_rotor_condition_exact_only_with_rotor_columns():
    """Joint 2's rotor inertia breaks eq. (4): the paper's structure errs, the derived one with
    rotor columns stays exact, and without them errs like the paper's."""
    arm = TwoLinkArm(joint2_rotor=True)
    basis_motions = two_link_basis()
    derived = ModelStructure(pinocchio_two_link(arm, gravity=True))
    no_rotor = ModelStructure(pinocchio_two_link(arm, gravity=True), rotor_inertia=False)
    tables = {
        "paper": p_table(exact_basis(arm, basis_motions)),
        "derived": p_table(exact_basis(arm, basis_motions, structure=derived)),
        "no_rotor": p_table(exact_basis(arm, basis_motions, structure=no_rotor)),
    }
    assert tables["derived"].condition.max() < 100  # measured 61
    for target in table_ii():
        exact = exact_torque(arm, target)[1]
        err = {k: relative_error(compose(t, target).tau, exact) for k, t in tables.items()}
        assert err["derived"] < EXACT
        # Measured 0.24–1.8 % of peak for the paper's structure, 0.96–2.1 % without rotor columns.
        assert err["paper"] > 1e-3 and err["no_rotor"] > 1e-3


# -- exactness on n joints -----------------------------------------------------------------------


@pytest.mark.parametrize(("n_joints", "gravity"), [(3, True), (3, False), (6, True), (6, False)])
def test_exact_on_n_joint_arms(n_joints, gravity):
    model = (_three_joint if n_joints == 3 else _six_joint)(gravity)
    rng = np.random.default_rng(4)
    arm = PinocchioArm(model, rng.uniform(0.5, 3.0, n_joints), rng.uniform(0.5, 3.0, n_joints))
    s = ModelStructure(model)
    # Two motions beyond the minimum: random bases of exactly the minimum are often near-singular
    # somewhere on [0, T]; two more keep cond B below ~3e3 (seeded).
    motions = random_basis(n_joints, s.required_motions() + 2, seed=11)
    coverage = basis_coverage(s, motions)
    assert coverage.suffices, coverage.message
    # A 2 ms p-table grid (1001 samples) keeps the 6-joint SVDs fast; its cubic interpolation
    # and Simpson's rule stay near 1e-11 of peak.
    table = p_table(exact_basis(arm, motions, structure=s), samples=1001)
    assert np.all(np.isfinite(table.condition)) and table.condition.max() < 1e4
    for target in random_targets(np.random.default_rng(7), PRIMITIVE, 3, n_joints=n_joints):
        assert relative_error(compose(table, target).tau, exact_torque(arm, target)[1]) < EXACT


# -- coverage ------------------------------------------------------------------------------------


def test_basis_coverage():
    s = ModelStructure(pinocchio_two_link(TwoLinkArm(), gravity=True))
    good = basis_coverage(s, two_link_basis())
    assert good.suffices and good.required_motions == 6 and good.n_unknowns == 11
    assert np.all(good.condition < 100)
    few = basis_coverage(s, table_i())  # the paper's four motions: 8 rows for 11 unknowns
    assert not few.suffices and "needs at least 6" in few.message
    assert np.all(np.isinf(few.condition))
    same = [Motion(PRIMITIVE, (1.0, 1.0), (0.0, 0.0), Linear(1.0), f"m{i}") for i in range(6)]
    degenerate = basis_coverage(s, same)
    assert not degenerate.suffices and "degenerates" in degenerate.message
    nonlinear = [*two_link_basis()[:5], table_ii()[0]]
    assert "nonlinear time scales" in basis_coverage(s, nonlinear).message
    # Works for any structure: the paper's on Table I.
    assert basis_coverage(PaperTwoLink(), table_i()).suffices


# -- model files and errors ----------------------------------------------------------------------


def test_mjcf_gives_the_code_model_structure():
    """The shipped MJCF of the two-link arm, read by Pinocchio, has the same structure as the
    model built in code (Pinocchio ignores MJCF's <option gravity>; the arm is horizontal)."""
    from_file = ModelStructure.from_file(PA10_MJCF)
    in_code = ModelStructure(pinocchio_two_link(TwoLinkArm(), gravity=True))
    assert from_file.unknowns == in_code.unknowns
    target = table_ii()[0]
    t = np.linspace(0.0, PRIMITIVE.duration, 101)
    np.testing.assert_allclose(
        from_file.stacked_regressors(target, t), in_code.stacked_regressors(target, t), atol=1e-12
    )
    assert from_file.source == str(PA10_MJCF.resolve())


def test_errors(tmp_path, monkeypatch):
    model = pin.buildModelFromUrdf(str(PLANAR3))
    with pytest.raises(BmcError, match=r"ModelStructure\.model: expected a pinocchio\.Model"):
        ModelStructure("arm.urdf")
    with pytest.raises(BmcError, match=r"ModelStructure\.gravity: expected true or false"):
        ModelStructure(model, gravity=1)
    floating = pin.buildModelFromUrdf(str(PLANAR3), pin.JointModelFreeFlyer())
    with pytest.raises(BmcError, match="has 6 degrees of freedom; expected 1"):
        ModelStructure(floating)
    with pytest.raises(BmcError, match="file not found"):
        ModelStructure.from_file(tmp_path / "missing.urdf")
    (tmp_path / "arm.sdf").write_text("<sdf/>")
    with pytest.raises(BmcError, match=r"expected a \.urdf or \.xml"):
        ModelStructure.from_file(tmp_path / "arm.sdf")
    (tmp_path / "bad.urdf").write_text("<robot name='x'><link name='a'>")
    with pytest.raises(BmcError, match="Pinocchio cannot read it"):
        ModelStructure.from_file(tmp_path / "bad.urdf")
    s = ModelStructure(model)
    with pytest.raises(OutsideClassError, match="has 3 joints, the motion has 2"):
        s.stacked_regressors(table_ii()[0], np.zeros(1))
    with pytest.raises(BmcError, match="theta: expected 30 finite values"):
        s.constants(theta=np.zeros(3))
    # Without Pinocchio: one line naming what to install.
    monkeypatch.setitem(sys.modules, "pinocchio", None)
    with pytest.raises(BmcError, match=r"needs Pinocchio \(pip install pin\)"):
        ModelStructure.from_file(PLANAR3)


def test_unbounded_revolute_joints():
    """Continuous URDF joints (cos, sin in Pinocchio's configuration) give the same structure."""
    text = PLANAR3.read_text().replace('type="revolute"', 'type="continuous"')
    model = pin.buildModelFromXML(text)
    assert model.nq == 6 and model.nv == 3
    bounded = ModelStructure(pin.buildModelFromUrdf(str(PLANAR3)))
    unbounded = ModelStructure(model)
    assert unbounded.unknowns == bounded.unknowns
    target = random_targets(np.random.default_rng(2), PRIMITIVE, 1, n_joints=3)[0]
    t = np.linspace(0.0, PRIMITIVE.duration, 51)
    np.testing.assert_allclose(
        unbounded.stacked_regressors(target, t), bounded.stacked_regressors(target, t), atol=1e-12
    )


# -- the manifest and the command line -----------------------------------------------------------


@pytest.fixture(scope="module")
def three_joint_files(tmp_path_factory):
    """A 3-joint basis set with exact torques saved beside its URDF, and two targets."""
    root = tmp_path_factory.mktemp("planar3")
    shutil.copy(PLANAR3, root / "planar3.urdf")
    s = ModelStructure.from_file(root / "planar3.urdf")
    model = pin.Model(s.model)
    model.armature = np.array([0.3, 0.2, 0.1])
    arm = PinocchioArm(model, (2.0, 1.0, 0.5), (1.5, 1.0, 0.4))
    save_basis(root / "basis.toml", exact_basis(arm, random_basis(3, 11, 3), structure=s))
    targets = random_targets(np.random.default_rng(1), PRIMITIVE, 2, n_joints=3)
    for target in targets:
        save_target(root / f"{target.name}.toml", target)
    return root, arm, targets


def test_manifest_round_trip(three_joint_files):
    root, _, _ = three_joint_files
    text = (root / "basis.toml").read_text()
    assert '[structure]\nkind = "model"\nmodel = "planar3.urdf"\nrotor_inertia = true\n' in text
    assert "q3_rad" in (root / "b0.csv").read_text().splitlines()[0]
    basis = load_basis(root / "basis.toml")
    assert isinstance(basis.structure, ModelStructure) and basis.structure.n_unknowns == 25
    assert basis.motions[0].tau.shape[1] == 3


def test_manifest_switches(three_joint_files, tmp_path):
    root, _, _ = three_joint_files
    text = (root / "basis.toml").read_text()
    for name in ("planar3.urdf", *(p.name for p in root.glob("b*.csv"))):
        shutil.copy(root / name, tmp_path / name)
    switched = text.replace("gravity = true", "gravity = false").replace(
        "coulomb = true", "coulomb = false"
    )
    (tmp_path / "basis.toml").write_text(switched)
    s = load_basis(tmp_path / "basis.toml").structure
    assert not s.gravity and not s.coulomb and s.rotor_inertia and s.n_unknowns == 16
    # Switches default to true when absent.
    minimal = text.replace("rotor_inertia = true\nviscous = true\ncoulomb = true\n", "")
    (tmp_path / "basis.toml").write_text(minimal)
    assert load_basis(tmp_path / "basis.toml").structure.n_unknowns == 25


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (('model = "planar3.urdf"', 'model = "nowhere.urdf"'), "file not found"),
        (('model = "planar3.urdf"', 'model = "arm.step"'), r"expected a \.urdf or \.xml"),
        (('model = "planar3.urdf"\n', ""), "missing key 'model'"),
        (("gravity = true", 'gravity = "yes"'), "structure.gravity: expected true or false"),
        (("gravity = true", "gravity = true\nfriction = 1"), "unknown key 'friction'"),
        (('kind = "model"', 'kind = "urdf"'), "or \"model\", got 'urdf'"),
    ],
)
def test_manifest_errors(three_joint_files, tmp_path, edit, match):
    root, _, _ = three_joint_files
    for name in ("planar3.urdf", *(p.name for p in root.glob("b*.csv"))):
        shutil.copy(root / name, tmp_path / name)
    (tmp_path / "basis.toml").write_text((root / "basis.toml").read_text().replace(*edit))
    with pytest.raises(FileFormatError, match=match) as info:
        load_basis(tmp_path / "basis.toml")
    assert "\n" not in str(info.value)


def test_model_built_in_code_cannot_be_saved(tmp_path):
    s = ModelStructure(pin.buildModelFromUrdf(str(PLANAR3)))
    arm = PinocchioArm(s.model, np.zeros(3), np.zeros(3))
    basis = exact_basis(arm, random_basis(3, 9, 3), structure=s)
    with pytest.raises(BmcError, match="a model built in code has no file form"):
        save_basis(tmp_path / "basis.toml", basis)
    assert not list(tmp_path.iterdir())


def test_model_outside_the_folder_is_absolute(tmp_path):
    s = ModelStructure.from_file(PLANAR3)
    arm = PinocchioArm(s.model, np.zeros(3), np.zeros(3))
    save_basis(tmp_path / "basis.toml", exact_basis(arm, random_basis(3, 9, 3), structure=s))
    assert f'model = "{PLANAR3.resolve().as_posix()}"' in (tmp_path / "basis.toml").read_text()
    assert load_basis(tmp_path / "basis.toml").structure.n_unknowns == 25


def test_cli_compose_and_check_three_joints(three_joint_files, capsys):
    root, arm, targets = three_joint_files
    code = main(["check", "--basis", str(root / "basis.toml"), "--solver", "plain"])
    out = capsys.readouterr().out
    assert (
        code == 0
        and "11 motions, model structure (25 unknowns, 3 joints: needs at least 9 motions)" in out
        and "cond B(t)" in out
    )
    for target, solver in zip(targets, ("plain", "auto"), strict=True):
        out_file = root / f"tau_{target.name}.csv"
        code = main(
            ["compose", "--basis", str(root / "basis.toml"), "--target",
             str(root / f"{target.name}.toml"), "--out", str(out_file), "--solver", solver]
        )  # fmt: skip
        assert code == 0
        cols = read_csv(out_file, ["t_s", "tau1_Nm", "tau2_Nm", "tau3_Nm"])
        tau = np.column_stack([cols[f"tau{j}_Nm"] for j in (1, 2, 3)])
        # Through files the numbers are exact (17 digits); the plain solve and robust
        # composition on exact data are both exact (measured ~1e-11).
        assert relative_error(tau, exact_torque(arm, target)[1]) < EXACT
    capsys.readouterr()


def test_nonlinear_basis_motion_rejected():
    s = ModelStructure(pinocchio_two_link(TwoLinkArm(), gravity=True))
    motions = [*two_link_basis()[:5], Motion(PRIMITIVE, (1.0, 1.0), (0.0, 0.0),
                                             Polynomial((0.0, 1.0, 0.1)), "nl")]  # fmt: skip
    with pytest.raises(BmcError, match="N_x2 is not zero"):
        p_table(exact_basis(TwoLinkArm(), motions, structure=s))


def test_robust_composition_on_three_joints():
    """Item 4 in part: robust composition runs on a model structure and damps noise there too."""
    from bmc.basis import BasisMotion, BasisSet
    from bmc.numerics.filtering import zero_phase_lowpass
    from bmc.robust import robust_p_table

    model = _three_joint(False)
    rng = np.random.default_rng(4)
    arm = PinocchioArm(model, rng.uniform(0.5, 3.0, 3), rng.uniform(0.5, 3.0, 3))
    s = ModelStructure(model)
    motions = random_basis(3, s.required_motions() + 2, seed=11)
    exact = exact_basis(arm, motions, structure=s)
    noise_rng = np.random.default_rng(9)
    noisy = []
    for b in exact.motions:
        # Smooth noise of 0.01 N·m RMS, like a learned torque's interior error.
        n = zero_phase_lowpass(noise_rng.normal(size=b.tau.shape), 1e-3, 5.0)
        noisy.append(BasisMotion(b.motion, b.t, b.tau + 0.01 * n / n.std(axis=0), b.q))
    basis = BasisSet(tuple(noisy), s)
    plain, robust = p_table(basis, samples=1001), robust_p_table(basis)
    worst = {"plain": 0.0, "robust": 0.0}
    for target in random_targets(np.random.default_rng(7), PRIMITIVE, 3, n_joints=3):
        truth = exact_torque(arm, target)[1]
        worst["plain"] = max(worst["plain"], relative_error(compose(plain, target).tau, truth))
        worst["robust"] = max(
            worst["robust"], relative_error(compose(robust.table, target).tau, truth)
        )
    # Measured: plain 2.6e-2-3.8e-2 of peak, robust 5.5e-4-1.1e-3 (25-68x less).
    assert worst["robust"] < worst["plain"] / 10, worst
