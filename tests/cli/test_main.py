"""The ``bmc`` command's parser and dispatch: light to import, one-line errors, one module a command.

The commands' work and output are tested beside what they run (test_files_cli, test_ilc_cli,
test_learn, test_demo, test_design); here is what every command shares.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import json
import os
import subprocess
import sys
import tomllib
import types
from pathlib import Path

import pytest

import bmc
from bmc import cli
from bmc.cli.parser import COMMANDS, build_parser
from bmc.errors import BmcError
from bmc.plants import conditions

SRC = Path(bmc.__file__).resolve().parents[1]
ROOT = SRC.parent

# Modules that a parser must not need: numpy and everything numerical of bmc (they cost seconds
# on a loaded machine, where the interpreter starts in a fraction of one).
HEAVY = ("numpy", "scipy", "numba", "matplotlib", "mujoco", "dask", "distributed")

# Every path through the parser that prints a help text.
HELP_PATHS = [[], *([c] for c in COMMANDS), ["ilc", "init"], ["ilc", "step"]]


def _python(code: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter that imports this checkout's bmc."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=False
    )


def test_every_help_builds_without_numerical_imports():
    code = f"""
import json, sys
from bmc.cli.parser import build_parser
codes = {{}}
for path in {HELP_PATHS!r}:
    try:
        build_parser().parse_args([*path, "--help"])
    except SystemExit as exc:
        codes[" ".join(path)] = exc.code
heavy = [m for m in {HEAVY!r} if m in sys.modules]
bmc_modules = sorted(m for m in sys.modules if m == "bmc" or m.startswith("bmc."))
print(json.dumps({{"codes": codes, "heavy": heavy, "bmc": bmc_modules}}))
"""
    result = _python(code)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.splitlines()[-1])
    assert report["codes"] == {" ".join(p): 0 for p in HELP_PATHS}
    assert report["heavy"] == []
    # The parser, the package, its errors and the names it offers: nothing of any command.
    assert report["bmc"] == [
        "bmc",
        "bmc.cli",
        "bmc.cli.parser",
        "bmc.errors",
        "bmc.plants",
        "bmc.plants.conditions",
    ]


def test_python_m_bmc_prints_help_and_exits_0():
    env = dict(os.environ, PYTHONPATH=str(SRC))
    result = subprocess.run(
        [sys.executable, "-m", "bmc", "--help"],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("usage: bmc ")
    for command in COMMANDS:
        assert command in result.stdout


def test_console_script_is_main():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    module, _, name = scripts["bmc"].partition(":")
    assert getattr(importlib.import_module(module), name) is cli.main


def test_package_import_is_light():
    result = _python(
        "import sys, bmc; print(sorted(m for m in sys.modules if m.startswith('bmc')));"
        f"print([m for m in {HEAVY!r} if m in sys.modules])"
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == ["['bmc', 'bmc.errors']", "[]"]


@pytest.mark.parametrize("command", COMMANDS)
def test_command_module_runs_parsed_arguments(command):
    run = importlib.import_module(f"bmc.cli.{command}").run
    assert list(inspect.signature(run).parameters) == ["args"]


@pytest.mark.parametrize(
    "argv",
    [
        ["compose", "--basis", "b.toml", "--target", "t.toml", "--out", "o.csv"],
        ["check", "--basis", "b.toml"],
        ["design", "env.toml", "--out", "spec.toml"],
        ["bench", "--quick"],
        ["demo", "--trials", "3"],
        ["sweep", "sweep.toml", "--out", "dir", "--workers", "2"],
        ["learn", "--out", "dir"],
        ["ilc", "init", "spec.toml", "--state", "dir"],
        ["ilc", "step", "--state", "dir", "--log", "log.csv"],
    ],
    ids=lambda argv: " ".join(argv[:2]) if argv[0] == "ilc" else argv[0],
)
def test_main_dispatches_to_the_command_module(monkeypatch, argv):
    seen = []
    fake = types.ModuleType(f"bmc.cli.{argv[0]}")
    fake.run = lambda args: seen.append(args) or 7
    monkeypatch.setitem(sys.modules, f"bmc.cli.{argv[0]}", fake)
    assert cli.main(argv) == 7
    (args,) = seen
    assert args == build_parser().parse_args(argv)
    assert args.command == argv[0]


def test_every_command_is_dispatched():
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert tuple(sub.choices) == COMMANDS


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        ([], "bmc: error: bmc: the following arguments are required: command"),
        (["frob"], "bmc: error: bmc: argument command: invalid choice: 'frob'"),
        (["compose"], "bmc: error: bmc compose: the following arguments are required: --out"),
        (
            ["compose", "--basis", "b", "--target", "t", "--out", "o", "--rate", "nan"],
            "bmc: error: bmc compose: argument --rate: expected a number of Hz > 0, got 'nan'",
        ),
        (
            ["compose", "--basis", "b", "--target", "t", "--out", "o", "--rate", "fast"],
            "bmc: error: bmc compose: argument --rate: expected a number of Hz > 0, got 'fast'",
        ),
        (["check", "--basis", "b", "--solver", "exact"], "argument --solver: invalid choice"),
        (["demo", "--seed", "-1"], "argument --seed: expected an integer >= 0, got '-1'"),
        (["demo", "--trials", "0"], "argument --trials: expected an integer >= 1, got '0'"),
        (["demo", "--trials", "2.5"], "argument --trials: expected an integer >= 1, got '2.5'"),
        (["learn", "--out", "d", "--plant", "gazebo"], "argument --plant: invalid choice"),
        (["learn", "--out", "d", "--plant-condition", "icy"], "invalid choice: 'icy'"),
        (["design", "env.toml"], "bmc design: the following arguments are required: --out"),
        (["ilc"], "bmc: error: bmc ilc: the following arguments are required: ilc_command"),
        (["ilc", "step", "--state", "d"], "bmc ilc step: the following arguments are required"),
    ],
)
def test_bad_arguments_give_one_line_and_status_2(capsys, argv, message):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert len(err.splitlines()) == 1
    assert err.startswith("bmc: error: ")
    assert message in err


@pytest.mark.parametrize(
    ("error", "line"),
    [
        (
            BmcError("basis: expected 2 joints, got 3"),
            "bmc: error: basis: expected 2 joints, got 3",
        ),
        (
            FileNotFoundError(2, "No such file or directory", "b.toml"),
            "bmc: error: b.toml: No such",
        ),
        (PermissionError(13, "Permission denied"), "bmc: error: Permission denied"),
    ],
    ids=["BmcError", "OSError with a file", "OSError without"],
)
def test_a_failing_command_gives_one_line_and_status_2(monkeypatch, capsys, error, line):
    def fail(args):
        raise error

    fake = types.ModuleType("bmc.cli.check")
    fake.run = fail
    monkeypatch.setitem(sys.modules, "bmc.cli.check", fake)
    assert cli.main(["check", "--basis", "b.toml"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert len(err.splitlines()) == 1
    assert err.startswith(line)


def test_parser_defaults_are_the_named_ones():
    parser = build_parser()
    demo = parser.parse_args(["demo"])
    assert demo.trials == conditions.DEMO_TRIALS
    assert (demo.plant, demo.model, demo.seed, demo.conditions) == ("analytic", None, 0, None)
    learn = parser.parse_args(["learn", "--out", "d"])
    assert (learn.plant_condition, learn.trials, learn.spec) == ("paper", None, None)
    compose = parser.parse_args(["compose", "--basis", "b", "--target", "t", "--out", "o"])
    assert (compose.rate, compose.solver, compose.band) == (1000.0, "auto", False)


@pytest.mark.parametrize("name", conditions.ALL_CONDITIONS)
def test_every_offered_demo_condition_builds_its_plant(name):
    # The parser offers the light module's names without importing the plants: each must name a
    # plant the experiment can build, on the simulator the condition says.
    from bmc.experiments.demo import condition_plant

    if name == conditions.MUJOCO_CONDITION:
        pytest.importorskip("mujoco")
    plant = condition_plant(name)
    expected = "MujocoPlant" if name == conditions.MUJOCO_CONDITION else "AnalyticPlant"
    assert type(plant).__name__ == expected


@pytest.mark.parametrize("kind", conditions.PLANTS)
def test_every_offered_plant_kind_builds(kind):
    from bmc.experiments.learn import make_plant

    if kind == "mujoco":
        pytest.importorskip("mujoco")
    assert type(make_plant(kind)).__name__.lower().startswith(kind)


def test_compose_at_a_controller_rate_runs_interpreted_and_equals_the_compiled_run(
    tmp_path, paper_basis
):
    from bmc.files.basis import save_basis
    from bmc.files.columns import read_csv
    from bmc.files.target import save_target
    from bmc.motion.paper import table_ii

    save_basis(tmp_path / "basis.toml", paper_basis)
    save_target(tmp_path / "case1.toml", table_ii()[0])
    code = (
        "import sys\nfrom bmc.cli import main\n"
        "status = main(sys.argv[1:])\n"
        "print('numba loaded:', 'numba' in sys.modules)\nsys.exit(status)\n"
    )
    runs = {}
    for mode, env in (("interpreted", {}), ("compiled", {"NUMBA_DISABLE_JIT": "0"})):
        out = tmp_path / f"{mode}.csv"
        argv = ["compose", "--basis", str(tmp_path / "basis.toml"), "--target",
                str(tmp_path / "case1.toml"), "--out", str(out)]  # fmt: skip
        done = subprocess.run(
            [sys.executable, "-c", code, *argv],
            capture_output=True,
            text=True,
            env={**os.environ, **env, "PYTHONPATH": str(SRC)},
            check=True,
        )
        runs[mode] = (done.stdout, read_csv(out, ["t_s", "tau1_Nm", "tau2_Nm"]))
    assert "numba loaded: False" in runs["interpreted"][0]
    assert "numba loaded: True" in runs["compiled"][0]
    a, b = runs["interpreted"][1], runs["compiled"][1]
    peak = max(abs(a["tau1_Nm"]).max(), abs(a["tau2_Nm"]).max())
    for column in ("tau1_Nm", "tau2_Nm"):
        # The same arithmetic, compiled or not; fastmath's reassociation in eq. (27)'s loop leaves
        # rounding differences only (1e-12 of the peak is ~1e4 ulps).
        assert abs(a[column] - b[column]).max() <= 1e-12 * peak
