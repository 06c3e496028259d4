"""File formats (DESIGN.md §4) and the ``bmc`` command: exactness through files, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bmc.cli import main
from bmc.experiments.exact import exact_torque
from bmc.files.basis import load_basis, save_basis
from bmc.files.columns import read_csv
from bmc.files.target import save_target
from bmc.motion.paper import table_ii
from helpers import relative_error

MANIFEST_HEAD = """[primitive]
kind = "quintic"
amplitude_deg = 80.0
duration_s = 2.0
"""


@pytest.fixture()
def files(tmp_path, paper_basis):
    save_basis(tmp_path / "basis" / "basis.toml", paper_basis)
    for target in table_ii():
        save_target(tmp_path / f"case{target.name}.toml", target)
    return tmp_path


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _fails(capsys, out_file: Path, *argv, match: str):
    code, _, err = _run(capsys, *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bmc: error: "), err
    assert match in lines[0], lines[0]
    assert not out_file.exists()
    assert not list(out_file.parent.glob(f".{out_file.name}*"))  # no temporary left behind


def _compose_fails(capsys, basis, target, out: Path, match: str):
    _fails(capsys, out, "compose", "--basis", basis, "--target", target, "--out", out, match=match)


@pytest.mark.parametrize("case", range(5))
def test_compose_through_files(files, capsys, arm, case):
    target = table_ii()[case]
    out = files / "tau.csv"
    code, stdout, _ = _run(
        capsys, "compose", "--basis", files / "basis" / "basis.toml",
        "--target", files / f"case{target.name}.toml", "--out", out,
    )  # fmt: skip
    assert code == 0 and "samples" in stdout
    cols = read_csv(out, ["t_s", "tau1_Nm", "tau2_Nm"])
    traj, exact = exact_torque(arm, target)
    np.testing.assert_allclose(cols["t_s"], traj.t, atol=1e-12)
    tau = np.column_stack([cols["tau1_Nm"], cols["tau2_Nm"]])
    # The bound through files at 1 kHz is 1e-3 of peak; CSVs keep every digit, so the
    # measured error is ~1e-10 and 1e-7 still has a thousandfold margin.
    assert relative_error(tau, exact) < 1e-7


def test_compose_rate(files, capsys):
    out = files / "tau.csv"
    code, _, _ = _run(
        capsys, "compose", "--basis", files / "basis" / "basis.toml",
        "--target", files / "case4.toml", "--out", out, "--rate", "500",
    )  # fmt: skip
    assert code == 0 and read_csv(out, ["t_s"])["t_s"].size == 851  # 1.7 s at 500 Hz


def test_round_trip(files, paper_basis):
    back = load_basis(files / "basis" / "basis.toml")
    for a, b in zip(back.motions, paper_basis.motions, strict=True):
        assert a.motion == b.motion  # the manifest keeps every number exactly
        np.testing.assert_array_equal(a.tau, b.tau)  # CSVs hold 17 significant digits: exact


def test_check(files, capsys):
    code, out, _ = _run(
        capsys, "check", "--basis", files / "basis" / "basis.toml", "--target", files / "case1.toml"
    )
    assert code == 0
    assert "min 1092" in out and "max 4249" in out and "composable" in out


def _basis_with(tmp_path, files, edit_manifest=None, edit_csv=None, name="a"):
    src = files / "basis"
    dst = tmp_path / "edited"
    dst.mkdir()
    for f in src.iterdir():
        if f.suffix == ".npz":  # a p-table cache an earlier compose left: the copy makes its own
            continue
        text = f.read_text()
        if f.name == "basis.toml" and edit_manifest:
            text, before = edit_manifest(text), text
            assert text != before, "the edit must change the manifest"
        if f.name == f"{name}.csv" and edit_csv:
            text = edit_csv(text)
        (dst / f.name).write_text(text)
    return dst / "basis.toml"


def _replace_row(text, row, col, value):
    lines = text.splitlines()
    fields = lines[row].split(",")
    fields[col] = value
    lines[row] = ",".join(fields)
    return "\n".join(lines) + "\n"


# Motion a's scales and time scale as the manifest writer (tomli-w) lays them out.
_SCALES = "scales = [\n    1.0,\n    1.4,\n]\n"
_LINEAR = 'kind = "linear"\nrate = 1.0\n'

BAD_BASIS = {
    "missing column": (None, lambda t: t.replace("tau2_Nm", "tau_2"), "missing column 'tau2_Nm'"),
    "nan": (
        None,
        lambda t: _replace_row(t, 10, 3, "nan"),
        "line 11, column tau1_Nm: expected a finite number",
    ),
    "inf": (None, lambda t: _replace_row(t, 10, 4, "inf"), "expected a finite number"),
    "text": (None, lambda t: _replace_row(t, 7, 0, "abc"), "line 8, column t_s: expected a number"),
    "time not increasing": (
        None,
        lambda t: _replace_row(t, 50, 0, "0.0001"),
        "t_s must increase strictly",
    ),
    "time short": (
        None,
        lambda t: "\n".join(t.splitlines()[:-100]) + "\n",
        "t_s must cover [0, 2] s",
    ),
    "degrees": (
        None,
        lambda t: _replace_row(t, 500, 1, "-40.0"),
        "do the manifest and the data match",
    ),
    "joint count": (
        lambda m: m.replace(_SCALES, _SCALES.replace("1.4,\n", "1.4,\n    1.0,\n")),
        None,
        "start_deg: expected 3 values",
    ),
    "non-monotone": (
        lambda m: m.replace(_LINEAR, 'kind = "polynomial"\ncoefficients = [0.0, 1.0, -0.5]\n', 1),
        None,
        "(9)(iii) dr/dt > 0 fails at t = 2 s",
    ),
    "r(0)": (
        lambda m: m.replace(_LINEAR, 'kind = "polynomial"\ncoefficients = [0.1, 1.0]\n', 1),
        None,
        "(9)(i) r(0) = 0 fails",
    ),
    "unknown kind": (
        lambda m: m.replace('kind = "linear"', 'kind = "spline"', 1),
        None,
        'expected "linear" or "polynomial"',
    ),
    "unknown key": (
        lambda m: m.replace('name = "a"', 'name = "a"\nweight = 2.0'),
        None,
        "unknown key 'weight'",
    ),
    "missing key": (
        lambda m: m.replace("duration_s = 2.0\n", ""),
        None,
        "missing key 'duration_s'",
    ),
    "degenerate": (
        lambda m: (
            m.replace(_SCALES, _SCALES.replace("1.4", "1.0"))
            .replace("rate = 1.2", "rate = 1.0")
            .replace("rate = 1.5", "rate = 1.0")
        ),
        None,
        "degenerates at primitive time",
    ),
    "not toml": (lambda m: m + "\n[[[", None, "not valid TOML"),
}


@pytest.mark.parametrize("kind", sorted(BAD_BASIS))
def test_bad_basis(tmp_path, files, capsys, kind):
    edit_manifest, edit_csv, match = BAD_BASIS[kind]
    if kind == "degenerate":
        # The CSVs must follow the edited motions, so regenerate them from a consistent set.
        edit_csv = None
    manifest = _basis_with(tmp_path, files, edit_manifest, edit_csv)
    if kind == "degenerate":
        _regenerate(manifest)
    out = tmp_path / "out" / "tau.csv"
    out.parent.mkdir()
    _compose_fails(capsys, manifest, files / "case1.toml", out, match)


def _regenerate(manifest: Path):
    import tomllib

    from bmc.experiments.exact import exact_basis
    from bmc.files.target import _motion, _primitive
    from bmc.files.toml import _Table
    from bmc.plants.two_link import TwoLinkArm

    doc = tomllib.loads(manifest.read_text())
    prim = _primitive(_Table(doc["primitive"], "p"))
    motions = [_motion(_Table(m, "m"), prim, "m", m["name"]) for m in doc["motion"]]
    basis = exact_basis(TwoLinkArm(), motions)
    for rec in basis.motions:
        (manifest.parent / f"{rec.motion.name}.csv").unlink()
    save_basis(manifest, basis)


BAD_TARGET = {
    "three joints": (
        'scales = [0.8, 1.2, 1.0]\nstart_deg = [0.0, 0.0, 0.0]\ntime_scale = { kind = "linear", rate = 1.0 }\n',
        "3 joints",
    ),
    "non-monotone": (
        'scales = [0.8, 1.2]\nstart_deg = [0.0, 0.0]\ntime_scale = { kind = "polynomial", coefficients = [0.0, 1.0, -0.6] }\n',
        "(9)(iii)",
    ),
    "nan": (
        'scales = [0.8, nan]\nstart_deg = [0.0, 0.0]\ntime_scale = { kind = "linear", rate = 1.0 }\n',
        "finite numbers",
    ),
    "missing": (
        'scales = [0.8, 1.2]\ntime_scale = { kind = "linear", rate = 1.0 }\n',
        "missing key 'start_deg'",
    ),
}


@pytest.mark.parametrize("kind", sorted(BAD_TARGET))
def test_bad_target(tmp_path, files, capsys, kind):
    text, match = BAD_TARGET[kind]
    target = tmp_path / "t.toml"
    target.write_text(text)
    out = tmp_path / "tau.csv"
    _compose_fails(capsys, files / "basis" / "basis.toml", target, out, match)


def test_target_off_the_tst_path(tmp_path, files, capsys):
    manifest = _basis_with(
        tmp_path,
        files,
        lambda m: m.replace("[[motion]]", '[structure]\nkind = "time_scale_only"\n\n[[motion]]', 1),
    )
    out = tmp_path / "tau.csv"
    # The Table I motions are not on one path: the structure rejects the basis itself.
    _compose_fails(capsys, manifest, files / "case1.toml", out, "one path only")


def test_missing_file(tmp_path, capsys):
    out = tmp_path / "tau.csv"
    _compose_fails(capsys, tmp_path / "nope.toml", tmp_path / "t.toml", out, "file not found")


def test_bench_command_prints_the_figures_as_json_or_lines(monkeypatch, capsys):
    """``bmc bench`` prints what :func:`bmc.bench.run` returns (the figures themselves are
    tests/test_bench.py's, which runs the quick bench once; the console script is
    tests/cli/test_main.py's)."""
    from bmc import bench

    figures = {"compose_ms": 0.0757, "compose_per_s": 9225.9}
    asked = []
    monkeypatch.setattr(bench, "run", lambda quick=False: asked.append(quick) or figures)
    assert main(["bench", "--json", "--quick"]) == 0
    assert json.loads(capsys.readouterr().out) == figures
    assert main(["bench"]) == 0
    assert capsys.readouterr().out.splitlines() == ["compose_ms: 0.0757", "compose_per_s: 9226"]
    assert asked == [True, False]


def test_compose_band_and_solvers(files, capsys, arm):
    out = files / "tau.csv"
    base = ["compose", "--basis", files / "basis" / "basis.toml", "--target", files / "case1.toml"]
    code, stdout, _ = _run(capsys, *base, "--out", out, "--band")
    assert code == 0 and "robust" in stdout
    cols = read_csv(out, ["t_s", "tau1_Nm", "tau2_Nm", "band1_Nm", "band2_Nm"])
    # Exact basis torques without tau_error: no row error, and leave-one-out residuals of exact
    # data are rounding, so the band is nearly zero (below 1e-3 N·m against a 24 N·m peak).
    assert np.all(cols["band1_Nm"] >= 0) and cols["band1_Nm"].max() < 1e-3
    code, stdout, _ = _run(capsys, *base, "--out", out, "--solver", "plain")
    assert code == 0 and "plain eq. (26)" in stdout


def test_check_reports_diagnostics(files, capsys):
    code, out, _ = _run(
        capsys, "check", "--basis", files / "basis" / "basis.toml", "--target", files / "case1.toml"
    )
    assert code == 0
    assert "physical size" in out and "cross-validation" in out
    assert "plain eq. (26): noise amplification max" in out and "robust: noise amplification" in out


def test_check_plain_solver_and_not_composable(tmp_path, files, capsys):
    base = ["check", "--basis", files / "basis" / "basis.toml", "--target", files / "case1.toml"]
    code, out, _ = _run(capsys, *base, "--solver", "plain")
    assert code == 0 and "plain eq. (26): noise amplification" in out and "robust:" not in out
    manifest = _basis_with(tmp_path, files, BAD_BASIS["degenerate"][0])
    _regenerate(manifest)
    code, out, _ = _run(capsys, "check", "--basis", manifest, "--target", files / "case1.toml")
    assert code == 1 and "degenerate" in out and "not composable" in out


def test_band_columns_for_every_joint(files, capsys):
    out = files / "tau.csv"
    base = ["compose", "--basis", files / "basis" / "basis.toml", "--target", files / "case2.toml"]
    assert _run(capsys, *base, "--out", out, "--band")[0] == 0
    cols = read_csv(out, ["band1_Nm", "band2_Nm"])
    assert cols["band2_Nm"].size == 2501 and np.all(cols["band2_Nm"] >= 0)


def test_binary_target_is_a_format_error(tmp_path, files, capsys):
    target = tmp_path / "t.toml"
    target.write_bytes(b"\xff\xfe\x00 scales")
    out = tmp_path / "tau.csv"
    _compose_fails(capsys, files / "basis" / "basis.toml", target, out, "not a UTF-8 TOML file")


def test_check_reports_friction_columns_and_flags_a_faster_target(tmp_path, capsys):
    import dataclasses

    from bmc.experiments.exact import exact_basis
    from bmc.motion.paper import table_i
    from bmc.plants.analytic import AnalyticPlant, PlantConditions
    from bmc.structure import FrictionDictionary, PaperTwoLink
    from helpers import EXTRA_MOTIONS

    plant = AnalyticPlant(conditions=PlantConditions(stribeck=True))
    structure = PaperTwoLink(FrictionDictionary())
    basis = exact_basis(plant, [*table_i(), *EXTRA_MOTIONS], structure=structure)
    manifest = tmp_path / "basis" / "basis.toml"
    save_basis(manifest, basis)
    slow = table_ii()[1]
    for name, factor in (("fast", 3.0), ("faster", 1.3)):
        scaled = dataclasses.replace(slow, scales=tuple(factor * x for x in slow.scales), name=name)
        save_target(tmp_path / f"{name}.toml", scaled)
    save_target(tmp_path / "slow.toml", slow)
    check = ("check", "--basis", manifest, "--solver", "plain", "--target")
    code, out, _ = _run(capsys, *check, tmp_path / "slow.toml")
    assert code == 0
    assert "friction columns: 40 constants (20 per joint)" in out
    assert "within what the basis samples" in out
    # Three times the scales: joint 2's 3.6 is 2.57x the basis' largest 1.4, past check's 2x.
    code, out, _ = _run(capsys, *check, tmp_path / "fast.toml")
    assert code == 1 and "warning: target 'fast': joint 2 |scale| 3.6 is 2.57x" in out
    # 1.3 times: joint 2's 1.56 is 1.11x: a warning, exit 1 only under --strict.
    code, out, _ = _run(capsys, *check, tmp_path / "faster.toml")
    assert code == 0 and "warning: target 'faster': joint 2 |scale| 1.56 is 1.11x" in out
    code, out, _ = _run(capsys, *check, tmp_path / "faster.toml", "--strict")
    assert code == 1
