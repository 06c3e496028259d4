"""Basis design under a model structure: the shipped rotor design, n joints, the [structure] table."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from bmc.basis import basis_coverage
from bmc.cli.design import main_design
from bmc.compose import compose, p_table
from bmc.design.envelope import Envelope
from bmc.design.objective import (
    _population_worst,
    population_regressors,
    start_dependence,
    worst_case_gain,
)
from bmc.design.search import _objective_data, design_basis
from bmc.errors import BmcError
from bmc.experiments.exact import exact_basis, exact_torque
from bmc.files.envelope import load_envelope
from bmc.files.spec import load_spec
from bmc.motion.motion import Motion
from bmc.motion.paper import PRIMITIVE, table_ii
from bmc.motion.time_scale import Linear
from bmc.plants.mujoco import default_model_path
from bmc.plants.two_link import TwoLinkArm
from bmc.structure import ModelStructure, PaperTwoLink
from helpers import (
    PACKAGE_DATA,
    TEST_DATA,
    assert_one_line_refusal,
    edited_envelope,
    relative_error,
)

DATA = PACKAGE_DATA
ROTOR_ENVELOPE = DATA / "design_envelope_rotor.toml"
PLANAR3 = TEST_DATA / "planar3.urdf"

# Composition from exact basis torques under the model structure: interpolation of the 1 kHz
# records and Simpson on the p-table grid, times cond B <= ~50 (measured ~1e-10 of peak); 1e-8
# as for the model structure's own exactness tests.
EXACT = 1e-8


@pytest.fixture(scope="module")
def rotor(tmp_path_factory):
    """`bmc design` on the shipped rotor envelope (the one expensive step of this module), in a
    copy of the data folder: the spec names the MJCF relative to its own folder, as shipped."""
    folder = tmp_path_factory.mktemp("rotor")
    for name in (ROTOR_ENVELOPE.name, Path(default_model_path()).name):
        shutil.copy(DATA / name, folder / name)
    out = folder / "designed_rotor_basis.toml"
    lines: list[str] = []
    assert main_design(folder / ROTOR_ENVELOPE.name, out, log_line=lines.append) == 0
    return load_envelope(ROTOR_ENVELOPE), out, lines


def test_shipped_rotor_design_is_what_the_command_writes(rotor):
    """src/bmc/data/designed_rotor_basis.toml is exactly `bmc design`'s output on the shipped
    rotor envelope (deterministic for its seed)."""
    _, out, _ = rotor
    assert out.read_text() == (DATA / "designed_rotor_basis.toml").read_text()


def test_rotor_design_beats_the_basis_bmc_rotor_used(rotor):
    env, out, lines = rotor
    motions = load_spec(out).motions
    assert len(motions) == env.n_motions == 7 and env.least_motions == 6
    kw = {"samples": 101, "structure": env.structure}
    design = worst_case_gain(motions, env.targets, **kw)
    before = worst_case_gain(env.reference, env.targets, **kw)
    # Measured on the 101-sample grid: 2.58 against 15.7 (6.1x); max cond B 47 against 284.
    # 3x and cond below 100 leave room for another optimum of the same short search.
    assert design.worst * 3 < before.worst
    assert design.max_condition < 100 < before.max_condition
    assert basis_coverage(env.structure, motions).suffices
    text = "\n".join(lines)
    assert f"reference basis: worst-case noise amplification {before.worst:.4g}" in text
    assert "less than the reference basis" in text
    assert "Designed for the structure model pa10_two_link.xml" in out.read_text()


def test_rotor_spec_carries_the_structure(rotor):
    """`bmc learn` runs the spec and composes under its [structure]: the MJCF with rotor columns."""
    env, out, _ = rotor
    structure = load_spec(out).structure
    assert isinstance(structure, ModelStructure) and structure.rotor_inertia
    assert structure.unknowns == env.structure.unknowns
    assert Path(structure.source) == (out.parent / "pa10_two_link.xml").resolve()
    assert 'model = "pa10_two_link.xml"' in out.read_text()


def test_rotor_design_respects_every_bound(rotor):
    env, out, _ = rotor
    for m in load_spec(out).motions:
        assert env.violations(m) == ""
        traj = m.sample(1000.0)  # whole control periods, as for the paper design
        assert traj.t[-1] == pytest.approx(m.duration, abs=1e-9)


def test_rotor_design_composes_the_rotor_arm_exactly(rotor):
    """Under the model structure with rotor columns, exact basis torques of the arm with joint 2's
    rotor compose every Table II target exactly; eq. (20) from the same motions does not."""
    _, out, _ = rotor
    spec = load_spec(out)
    motions = spec.motions
    arm = TwoLinkArm(joint2_rotor=True)
    model = p_table(exact_basis(arm, motions, structure=spec.structure))
    paper = p_table(exact_basis(arm, motions))
    for target in table_ii():
        exact = exact_torque(arm, target)[1]
        assert relative_error(compose(model, target).tau, exact) < EXACT
        # Measured 0.1-1 % of peak: joint 2's rotor breaks eq. (4).
        assert relative_error(compose(paper, target).tau, exact) > 1e-4


def test_model_kernel_agrees_with_worst_case_gain():
    env = load_envelope(ROTOR_ENVELOPE)
    data = _objective_data(env)
    rng = np.random.default_rng(3)
    bases = [list(env.reference)]
    for _ in range(2):
        _, violation = env.decode(x := rng.random(env.n_variables))
        while violation[0] > 0:
            _, violation = env.decode(x := rng.random(env.n_variables))
        bases.append(list(_decoded(env, x)))
    for basis in bases:
        params = np.array([[(*m.scales, *m.start, m.time_scale.slope) for m in basis]])
        b = population_regressors(env.structure, env.primitive, params, data.t)
        sigma = np.tile(env.basis_error, len(basis))  # the reference has six motions
        kernel = _population_worst(b, data.n1, data.n2, sigma, data.dt)[0]
        expected = worst_case_gain(basis, env.targets, samples=env.samples, structure=env.structure)
        # Cholesky of B^T B against the SVD: cond(B)^2 eps, below 1e-10 for cond B < 300
        # (measured 5e-14).
        assert kernel == pytest.approx(expected.worst, rel=1e-7)


def _decoded(env, x):
    params, _ = env.decode(x)
    n = env.n_joints
    for i, row in enumerate(params[0]):
        yield Motion(env.primitive, row[:n], row[n : 2 * n], Linear(row[2 * n]), f"m{i}")


def test_start_dependence_follows_the_structure():
    # The shipped MJCF: a horizontal arm, joint 1's angle never enters (as in eq. 20).
    rotor = ModelStructure.from_file(default_model_path())
    assert start_dependence(rotor, PRIMITIVE).tolist() == [False, True]
    assert start_dependence(PaperTwoLink(), PRIMITIVE).tolist() == [False, True]
    # A vertical three-joint arm: with gravity every angle enters, without it the first does not.
    heavy = ModelStructure.from_file(PLANAR3, rotor_inertia=False)
    light = ModelStructure.from_file(PLANAR3, rotor_inertia=False, gravity=False)
    assert start_dependence(heavy, PRIMITIVE).tolist() == [True, True, True]
    assert start_dependence(light, PRIMITIVE).tolist() == [False, True, True]


def _planar3_envelope(tmp_path, gravity: bool, n_motions: int) -> Path:
    text = f"""
[primitive]
kind = "quintic"
amplitude_deg = 80.0
duration_s = 2.0

[structure]
kind = "model"
model = {json.dumps(str(PLANAR3))}
rotor_inertia = false
gravity = {str(gravity).lower()}

[bounds]
start_deg_min = [-60.0, -60.0, -60.0]
start_deg_max = [60.0, 60.0, 60.0]
scale_min = [-1.2, -1.2, -1.2]
scale_max = [1.2, 1.2, 1.2]
scale_abs_min = [0.25, 0.25, 0.25]
joint_min_deg = [-90.0, -90.0, -90.0]
joint_max_deg = [90.0, 90.0, 90.0]
speed_limit_rad_s = [3.0, 3.0, 3.0]
rate_min = 0.6
rate_max = 2.0

[design]
n_motions = {n_motions}
max_iterations = 2
population = 5
polish_evaluations = 50
samples = 21

[[target]]
scales = [0.8, -0.6, 0.7]
start_deg = [-10.0, 20.0, -15.0]
time_scale = {{ kind = "polynomial", coefficients = [0.0, 1.1, -0.475, 0.275] }}

[controller]
kv = [3.0, 1.2, 0.4]
kp = [60.0, 25.0, 8.0]

[law]
kind = "inverse_model"
cutoff_Hz = 20.0
guess_model = {json.dumps(str(PLANAR3))}
"""
    path = tmp_path / "planar3_envelope.toml"
    path.write_text(text)
    return path


def test_three_joint_design(tmp_path):
    """Design for n joints: three scales, the two starts that enter, one rate per motion."""
    env = load_envelope(_planar3_envelope(tmp_path, gravity=False, n_motions=6))
    assert env.structure.n_unknowns == 17 and env.least_motions == 6
    assert env.variables_per_motion == 3 + 2 + 1 and env.n_variables == 36
    assert env.comparison() is None  # no reference listed, and Table I has two joints
    design = design_basis(env)  # a short search: for behaviour, not for quality
    assert design.reference is None
    assert np.isfinite(design.worst_case_gain.worst)
    for m in design.motions:
        assert m.n_joints == 3 and env.violations(m) == ""
    # The start that does not enter N_x1 is the middle of its feasible interval.
    starts = np.array([m.start[0] for m in design.motions])
    lo, hi = env.start_min[0], env.start_max[0]
    eta_min, eta_max, _ = env._extent
    for m, q0 in zip(design.motions, starts, strict=True):
        s = m.scales[0]
        a = max(lo, env.joint_min[0] - min(s * eta_min, s * eta_max))
        b = min(hi, env.joint_max[0] - max(s * eta_min, s * eta_max))
        assert q0 == pytest.approx(0.5 * (a + b), abs=1e-3)  # rounded to 1e-3 deg inward


def test_three_joint_spec(tmp_path):
    """`bmc design` for a three-joint arm under gravity: every start enters, and the spec it
    writes carries the arm's controller, law and structure."""
    path = _planar3_envelope(tmp_path, gravity=True, n_motions=8)
    env = load_envelope(path)  # 23 unknowns: eight motions of 3 + 3 + 1 variables
    assert env.least_motions == 8 and env.n_variables == 8 * (3 + 3 + 1)
    out = tmp_path / "spec.toml"
    assert main_design(path, out, log_line=lambda line: None) == 0
    spec = load_spec(out)
    assert len(spec.motions) == 8 and all(m.n_joints == 3 for m in spec.motions)
    assert spec.controller.kv.tolist() == [3.0, 1.2, 0.4]
    assert isinstance(spec.structure, ModelStructure) and spec.structure.n_unknowns == 23
    # The model lies outside the spec's folder: named by its absolute path.
    assert json.dumps(str(PLANAR3.resolve())) in out.read_text()


def test_three_joint_envelope_needs_its_own_controller(tmp_path):
    text = _planar3_envelope(tmp_path, gravity=False, n_motions=6).read_text()
    path = tmp_path / "env.toml"
    path.write_text(text[: text.index("[controller]")])
    # The shipped spec's controller is the paper arm's: two joints, where the arm has three.
    with pytest.raises(
        BmcError, match=r"\[controller\]/\[law\]/\[learning\]: .*expected 3 values .*one per joint"
    ):
        load_envelope(path)


def _bad(tmp_path, old, new):
    (tmp_path / "pa10_two_link.xml").write_bytes(Path(default_model_path()).read_bytes())
    return edited_envelope(tmp_path, old, new, ROTOR_ENVELOPE)


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("viscous = true\n", "viscous = true\nfriction = true\n", "friction"),
        ("viscous = true\n", "viscous = 1\n", "structure.viscous"),
        ('model = "pa10_two_link.xml"', 'model = "missing.xml"', "structure.model"),
        ('kind = "model"', 'kind = "time_scale_only"', "structure.kind"),
        ('kind = "model"', 'kind = "magic"', "structure.kind"),
        ("n_motions = 7 ", "n_motions = 5 ", "n_motions"),
        ("polish_evaluations = 1000 ", "polish_evaluations = -1 ", "polish_evaluations"),
        ('rate = 1.3385 }', 'rate = 1.3385, extra = 1 }', "extra"),
        (
            'time_scale = { kind = "linear", rate = 1.3385 }',
            'time_scale = { kind = "polynomial", coefficients = [0.0, 1.1, -0.475, 0.275] }',
            "reference[0]",
        ),
    ],
    ids=[
        "unknown_key", "bad_switch", "missing_model", "time_scale_only", "bad_kind",
        "too_few_motions", "negative_polish", "bad_reference_key", "nonlinear_reference",
    ],
)  # fmt: skip
def test_bad_rotor_envelopes_give_one_line_errors(tmp_path, old, new, field):
    with pytest.raises(BmcError) as info:
        load_envelope(_bad(tmp_path, old, new))
    assert_one_line_refusal(info, field, tmp_path / "env.toml")


def test_too_few_reference_motions(tmp_path):
    text = ROTOR_ENVELOPE.read_text()
    cut = text[text.index('[[reference]]\nname = "b"') : text.index("# [controller]")]
    path = _bad(tmp_path, cut, "")
    with pytest.raises(
        BmcError, match=r"reference: 5 motions for 11 unknowns; expected at least 6"
    ):
        load_envelope(path)


def test_envelope_refuses_a_time_scale_only_structure():
    from bmc.structure import TimeScaleOnly

    env = load_envelope(ROTOR_ENVELOPE)
    with pytest.raises(BmcError, match="time_scale_only structure fixes the path"):
        Envelope(
            env.primitive, env.start_min, env.start_max, env.scale_min, env.scale_max,
            env.scale_abs_min, env.joint_min, env.joint_max, env.speed_limit, env.slope_min,
            env.slope_max, 4, env.targets, structure=TimeScaleOnly(env.targets[1]),
        )  # fmt: skip


def test_model_files_relative_to_the_envelope_are_named_from_the_spec(tmp_path):
    """An envelope naming its model beside it; the spec goes to another folder and loads."""
    (tmp_path / PLANAR3.name).write_bytes(PLANAR3.read_bytes())
    text = _planar3_envelope(tmp_path, gravity=False, n_motions=6).read_text()
    text = text.replace(json.dumps(str(PLANAR3)), f'"{PLANAR3.name}"')
    assert text.count(f'"{PLANAR3.name}"') == 2  # the structure's model and the law's guess
    path = tmp_path / "env.toml"
    path.write_text(text)
    out = tmp_path / "sub" / "spec.toml"
    out.parent.mkdir()
    assert main_design(path, out, log_line=lambda line: None) == 0
    spec = load_spec(out)  # both files found from the spec's own folder
    assert spec.learner.law.guess.n_joints == 3 and spec.structure.n_joints == 3
    assert out.read_text().count(json.dumps(str((tmp_path / PLANAR3.name).resolve()))) == 2
