"""The sweep file, read strictly: the shipped example, seeds as a count or a list, and every bad
input refused in one line naming the file and the field."""

from __future__ import annotations

import json
import re

import pytest

from bmc.errors import BmcError, FileFormatError
from bmc.files.sweep import (
    SHIPPED_SWEEP,
    SweepSpec,
    claim_folder,
    load_summary,
    load_sweep,
    parse_records,
    read_records,
    records_text,
)
from bmc.plants.perturbation import PerturbationRanges
from helpers import PACKAGE_DATA, assert_one_line_refusal

GOOD = """\
conditions = ["paper", "stribeck"]
seeds = 3
evaluation_trials = 2
trials = 40

[perturbations]
draws = 2
mass = 0.1
inertia = 0.2
friction = 0.3
rotor = "either"
"""


def _load(tmp_path, text):
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    return load_sweep(path), path


def test_a_full_file(tmp_path):
    spec, _ = _load(tmp_path, GOOD)
    assert spec.conditions == ("paper", "stribeck") and spec.seeds == (0, 1, 2)
    assert (spec.evaluation_trials, spec.trials, spec.draws) == (2, 40, 2)
    assert spec.ranges == PerturbationRanges(mass=0.1, inertia=0.2, friction=0.3, rotor="either")


def test_defaults_and_a_list_of_seeds(tmp_path):
    spec, _ = _load(tmp_path, 'conditions = ["noise"]\nseeds = [4, 2.0, 9]\n')
    assert spec.seeds == (4, 2, 9)
    assert (spec.evaluation_trials, spec.trials, spec.draws) == (1, 100, 0)
    assert [p.is_identity for _, p in spec.perturbations(4)] == [True]


def test_the_shipped_example():
    spec = load_sweep(PACKAGE_DATA / "sweep_example.toml")
    assert len(spec.seeds) == 20 and spec.draws == 1 and spec.evaluation_trials == 3
    assert len(spec.conditions) == 6


def test_mujoco_is_swept_on_its_own_model_only(tmp_path):
    path = tmp_path / "mujoco.toml"
    path.write_text('conditions = ["paper", "mujoco"]\nseeds = 2\n')
    spec = load_sweep(path)
    assert spec.conditions == ("paper", "mujoco") and spec.draws == 0


BAD = [
    ("not TOML", "conditions = [", "not valid TOML"),
    ("no conditions", "seeds = 2\n", "missing key 'conditions'"),
    ("no seeds", 'conditions = ["paper"]\n', "missing key 'seeds'"),
    ("unknown key", 'conditions = ["paper"]\nseeds = 2\nseed = 3\n', "unknown key 'seed'"),
    ("conditions not a list", 'conditions = "paper"\nseeds = 2\n', "conditions"),
    ("no condition", "conditions = []\nseeds = 2\n", "conditions"),
    ("unknown condition", 'conditions = ["papr"]\nseeds = 2\n', "conditions"),
    (
        "a perturbed mujoco",
        'conditions = ["mujoco"]\nseeds = 2\n[perturbations]\ndraws = 1\n',
        "draws",
    ),
    ("a repeated condition", 'conditions = ["paper", "paper"]\nseeds = 2\n', "conditions"),
    ("zero seeds", 'conditions = ["paper"]\nseeds = 0\n', "seeds"),
    ("a fractional count", 'conditions = ["paper"]\nseeds = 2.5\n', "seeds"),
    ("a string count", 'conditions = ["paper"]\nseeds = "2"\n', "seeds"),
    ("a boolean count", 'conditions = ["paper"]\nseeds = true\n', "seeds"),
    ("a negative seed", 'conditions = ["paper"]\nseeds = [1, -1]\n', "seeds"),
    ("a repeated seed", 'conditions = ["paper"]\nseeds = [1, 1]\n', "seeds"),
    ("an empty list", 'conditions = ["paper"]\nseeds = []\n', "seeds"),
    (
        "no evaluation trial",
        'conditions = ["paper"]\nseeds = 1\nevaluation_trials = 0\n',
        "evaluation_trials",
    ),
    ("no learning trial", 'conditions = ["paper"]\nseeds = 1\ntrials = 0\n', "trials"),
    ("nan trials", 'conditions = ["paper"]\nseeds = 1\ntrials = nan\n', "trials"),
    (
        "no draws",
        'conditions = ["paper"]\nseeds = 1\n[perturbations]\nmass = 0.1\n',
        "missing key 'draws'",
    ),
    ("negative draws", 'conditions = ["paper"]\nseeds = 1\n[perturbations]\ndraws = -1\n', "draws"),
    (
        "a range too wide",
        'conditions = ["paper"]\nseeds = 1\n[perturbations]\ndraws = 1\nmass = 1.5\n',
        "perturbations.mass",
    ),
    (
        "a negative range",
        'conditions = ["paper"]\nseeds = 1\n[perturbations]\ndraws = 1\nfriction = -0.1\n',
        "perturbations.friction",
    ),
    (
        "an infinite range",
        'conditions = ["paper"]\nseeds = 1\n[perturbations]\ndraws = 1\ninertia = inf\n',
        "perturbations.inertia",
    ),
    (
        "a rotor choice",
        'conditions = ["paper"]\nseeds = 1\n[perturbations]\ndraws = 1\nrotor = "maybe"\n',
        "perturbations.rotor",
    ),
    (
        "a rotor boolean",
        'conditions = ["paper"]\nseeds = 1\n[perturbations]\ndraws = 1\nrotor = true\n',
        "perturbations.rotor",
    ),
    (
        "unknown perturbation key",
        'conditions = ["paper"]\nseeds = 1\n[perturbations]\ndraws = 1\nmasses = 0.1\n',
        "unknown key 'masses'",
    ),
    (
        "perturbations not a table",
        'conditions = ["paper"]\nseeds = 1\nperturbations = 2\n',
        "perturbations",
    ),
]


@pytest.mark.parametrize(
    ("text", "field"), [case[1:] for case in BAD], ids=[case[0] for case in BAD]
)
def test_bad_input_is_refused_in_one_line(tmp_path, text, field):
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    with pytest.raises(FileFormatError) as info:
        load_sweep(path)
    assert_one_line_refusal(info, field, path)


def test_a_spec_in_code_is_held_to_the_same_rules():
    with pytest.raises(BmcError, match=r"SweepSpec\.seeds"):
        SweepSpec(conditions=("paper",), seeds=(True,))
    with pytest.raises(BmcError, match=r"SweepSpec\.ranges"):
        SweepSpec(conditions=("paper",), seeds=(0,), ranges={"mass": 0.1})


def test_a_folder_is_claimed_once_and_refused_to_another_sweep(tmp_path):
    spec, _ = _load(tmp_path, GOOD)
    out = tmp_path / "out"
    assert claim_folder(out, spec) is False
    assert json.loads((out / "sweep.json").read_text())["sweep"] == spec.as_dict()
    assert claim_folder(out, spec) is True
    other = SweepSpec(conditions=spec.conditions, seeds=(0, 1, 2, 3))
    with pytest.raises(BmcError, match=r"different sweep file \(differs in seeds, evaluation"):
        claim_folder(out, other)
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "report.html").write_text("")
    with pytest.raises(BmcError, match="expected a new or empty folder"):
        claim_folder(tmp_path / "busy", spec)
    (tmp_path / "busy" / "sweep.json").write_text("{not json")
    with pytest.raises(BmcError, match="is not a bmc sweep's"):
        claim_folder(tmp_path / "busy", spec)


def test_records_round_trip_and_corruption_is_refused(tmp_path):
    records = [{"task": "a", "vel_rms": 0.1 + 0.2, "draw": None}, {"task": "a", "vel_rms": 1e-300}]
    text = records_text(records)
    assert parse_records(text, "x") == records  # floats exactly
    path = tmp_path / "r.jsonl"
    path.write_text(text)
    assert read_records(path) == records
    for bad in (text[:-1], text[:-5] + "\n", "[1, 2]\n", '{"vel_rms": NaN}\n', "\xff\n"):
        path.write_text(bad, encoding="latin-1")
        with pytest.raises(FileFormatError, match=str(path)):
            read_records(path)
    with pytest.raises(BmcError, match="finite"):
        records_text([{"vel_rms": float("nan")}])


def test_the_shipped_summary_is_the_shipped_sweeps():
    """The summary the README and the demo's report quote is of the shipped sweep file, with
    every condition of it and the demo's budget (so `bmc demo` can place its seed in it)."""
    summary = load_summary()
    spec = load_sweep(SHIPPED_SWEEP)
    assert summary["sweep"] == spec.as_dict()
    assert list(summary["conditions"]) == list(spec.conditions)
    assert len(summary["sweep"]["seeds"]) >= 20 and summary["sweep"]["evaluation_trials"] == 1
    for condition in summary["conditions"].values():
        d = condition["methods"]["BMC"]["ratio_to_ilc"]
        assert d["p10"] <= d["median"] <= d["p90"] and d["n"] == 5 * len(spec.seeds)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{", "not JSON"),
        ("[]", "sweep.seeds: expected the sweep's list of seeds"),
        ('{"sweep": {"seeds": [0], "trials": 1.5, "evaluation_trials": 1}}', "sweep.trials"),
        ('{"sweep": {"seeds": [0], "trials": 1, "evaluation_trials": 1}}', "conditions: expected"),
        (
            '{"sweep": {"seeds": [0], "trials": 1, "evaluation_trials": 1}, "conditions": '
            '{"paper": {"methods": {"BMC": {"ratio_to_ilc": {"median": NaN, "p10": 0, "p90": 1}}}}}}',
            "not JSON",
        ),
        (
            '{"sweep": {"seeds": [0], "trials": 1, "evaluation_trials": 1}, "conditions": '
            '{"paper": {"methods": {"BMC": {"ratio_to_ilc": {"median": 1, "p10": 0}}}}}}',
            "conditions.paper.methods.BMC.ratio_to_ilc: expected median, p10 and p90 > 0, finite",
        ),
        (
            '{"sweep": {"seeds": [0], "trials": 1, "evaluation_trials": 1}, "conditions": '
            '{"paper": {"methods": {"BMC": {"ratio_to_ilc": {"median": true, "p10": 1, "p90": 2}}}}}}',
            "ratio_to_ilc: expected median, p10 and p90 > 0, finite",
        ),
    ],
)
def test_a_malformed_summary_is_refused(tmp_path, text, message):
    path = tmp_path / "summary.json"
    path.write_text(text)
    with pytest.raises(BmcError, match=re.escape(message)):
        load_summary(path)
