"""The file layer (bmc.files): every writer read back by its reader, names that need escaping, and
every refusal of the readers as one line naming the file and the field."""

from __future__ import annotations

import dataclasses
import json
import os
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from bmc.errors import BmcError, FileFormatError
from bmc.files.basis import load_basis, save_basis
from bmc.files.checkpoint import load_state, save_state
from bmc.files.columns import read_csv, write_csv
from bmc.files.envelope import load_envelope, spec_text
from bmc.files.names import file_stem
from bmc.files.session import init_session, step_session
from bmc.files.spec import default_spec_path, load_spec
from bmc.files.target import load_target, save_target
from bmc.motion.motion import Motion
from bmc.motion.primitive import Quintic
from bmc.motion.time_scale import Linear, Polynomial

# A name each TOML writer must escape (quotes, a backslash) with a non-ASCII letter.
NAME = 'case "1" \\ Ä'
PRIMITIVE = Quintic(np.deg2rad(80.0), 2.0)
DATA = Path(__file__).resolve().parents[2] / "src" / "bmc" / "data"


def _named(motion: Motion, name: str) -> Motion:
    return dataclasses.replace(motion, name=name)


def _refused(read, *fields: str) -> str:
    """``read()`` raises one line that names each of ``fields``; the line is returned."""
    with pytest.raises(FileFormatError) as info:
        read()
    message = str(info.value)
    assert "\n" not in message, message
    for field in fields:
        assert field in message, message
    return message


def _spec_doc(name: str = NAME) -> dict:
    """The shipped spec's tables with its first motion only, renamed."""
    doc = tomllib.loads(default_spec_path().read_text())
    doc["motion"] = [{**doc["motion"][0], "name": name}]
    return doc


# Round trips


@pytest.mark.parametrize(
    "time_scale", [Linear(1.2345678901234567), Polynomial((0.0, 0.9, 0.05))], ids=str
)
def test_target_round_trip(tmp_path, time_scale):
    motion = Motion.from_degrees(PRIMITIVE, [0.8, -1.2], [-30.0, 12.5], time_scale, name=NAME)
    save_target(tmp_path / "t.toml", motion)
    back = load_target(tmp_path / "t.toml", PRIMITIVE)
    assert back == motion  # every number exact: start_deg keeps 15 digits of a whole degree


def test_basis_round_trip_with_escaped_names(tmp_path, paper_basis):
    names = [NAME, "a/b", "..", "A"]
    motions = tuple(
        dataclasses.replace(b, motion=_named(b.motion, n), tau_error=np.array([0.1, 0.2]))
        for b, n in zip(paper_basis.motions, names, strict=True)
    )
    basis = dataclasses.replace(paper_basis, motions=motions)
    save_basis(tmp_path / "basis" / "basis.toml", basis)
    # Each motion's data file sits in the manifest's folder under a name safe on any disk.
    written = sorted(p.name for p in (tmp_path / "basis").iterdir())
    assert written == sorted(["basis.toml", *(f"{file_stem(n)}.csv" for n in names)])
    assert all(c.isascii() and c not in '/\\"' for name in written for c in name)
    back = load_basis(tmp_path / "basis" / "basis.toml")
    for a, b in zip(back.motions, basis.motions, strict=True):
        assert a.motion == b.motion
        np.testing.assert_array_equal(a.tau, b.tau)  # CSVs hold 17 significant digits: exact
        np.testing.assert_array_equal(a.tau_error, b.tau_error)


def test_basis_refuses_names_whose_files_collide_on_a_case_blind_disk(tmp_path, paper_basis):
    motions = tuple(
        dataclasses.replace(b, motion=_named(b.motion, n))
        for b, n in zip(paper_basis.motions, ["a", "A", "c", "d"], strict=True)
    )
    with pytest.raises(BmcError, match="'a' and 'A' differ only in case"):
        save_basis(tmp_path / "basis.toml", dataclasses.replace(paper_basis, motions=motions))
    assert not list(tmp_path.iterdir())  # refused before anything is written


def test_file_stems_are_distinct_and_stay_in_their_folder():
    names = [NAME, 'case "1" / Ä', "a b", "a_b", "a%20b", ".", "..", ".hidden", "", "x" * 400]
    stems = [file_stem(n) for n in names]
    assert len(set(stems)) == len(names)
    for stem in stems:
        assert stem and not stem.startswith(".") and "/" not in stem and "\\" not in stem
        assert stem.isascii() and len(stem) <= 120
    assert file_stem("a1") == "a1"  # plain names are kept: today's files keep their names


def test_designed_spec_round_trip(tmp_path):
    envelope = load_envelope(DATA / "design_envelope.toml")
    rate = 1.3385000000000002  # the optimiser's grid product: noise past the 12th digit
    motions = [
        Motion.from_degrees(
            PRIMITIVE, [-0.2557, -1.3565], [2.727, 69.196], Linear(rate), name=NAME
        ),
        Motion.from_degrees(PRIMITIVE, [0.9167, 0.6845], [-44.166, 65.24], Linear(0.618), name="b"),
    ]
    header = ["first line", "", "a header with\na line break, \x07 a bell and a target 'x\"'"]
    path = tmp_path / "spec.toml"
    path.write_text(spec_text(envelope, motions, header=header, path=path), encoding="utf-8")
    text = path.read_text(encoding="utf-8")
    assert text.startswith("# first line\n#\n# a header with\n# a line break, \\u0007 a bell")
    spec = load_spec(path)
    assert [m.name for m in spec.motions] == [NAME, "b"]
    assert spec.motions[0].time_scale.slope == 1.3385  # written to the designer's 12 digits
    # Degrees to radians and back is exact to a few units in the last place (1 ulp ~ 1.1e-16).
    np.testing.assert_allclose(np.rad2deg(spec.motions[0].start), [2.727, 69.196], rtol=1e-15)


def test_csv_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(0)
    columns = {"t_s": np.linspace(0.0, 1.0, 7), "tau1_Nm": rng.normal(size=7) * 1e-300}
    write_csv(tmp_path / "c.csv", columns)
    back = read_csv(tmp_path / "c.csv", columns)
    for name, values in columns.items():
        np.testing.assert_array_equal(back[name], values)


def test_learner_state_round_trip(tmp_path):
    spec = load_spec(default_spec_path())
    reference = spec.reference(spec.motions[0])
    state = dataclasses.replace(
        spec.learner.start(reference.n_samples, np.full_like(reference.q, 0.25)),
        message=f"stopped at {NAME}",
    )
    meta = {"motion": NAME, "seed": 3}
    save_state(tmp_path, state, reference.t, meta=meta)
    back, back_meta = load_state(tmp_path, reference.t, reference.n_joints)
    assert back_meta == meta and back.message == state.message
    np.testing.assert_array_equal(back.tau, state.tau)


def test_session_round_trip_of_a_named_motion(tmp_path):
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(tomli_w.dumps(_spec_doc()), encoding="utf-8")
    state = tmp_path / "state"
    first = init_session(spec_path, state, motion=NAME)
    assert json.loads((state / "state.json").read_text())["meta"]["motion"] == NAME
    ref = read_csv(state / "reference.csv", ["t_s", "q1_rad", "q2_rad"])
    # A robot that tracks the reference exactly, echoing the feedforward's trial number.
    write_csv(tmp_path / "log.csv", {**ref, "trial": np.zeros(ref["t_s"].size, dtype=int)})
    report = step_session(state, tmp_path / "log.csv")
    assert report.trial == 0 and first.first_feedforward.exists()
    assert report.next_feedforward.exists()


def test_learning_run_round_trip_of_a_named_motion(tmp_path):
    from bmc.experiments.learn import run

    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(tomli_w.dumps(_spec_doc()), encoding="utf-8")
    result = run(tmp_path / "out", spec_path, trials=2)
    assert [b.motion.name for b in load_basis(result.basis_path).motions] == [NAME]
    learning = json.loads((tmp_path / "out" / "learning.json").read_text(encoding="utf-8"))
    assert list(learning["motions"]) == [NAME]


# Refusals: one line naming the file and the field

TARGET = (
    'scales = [0.8, 1.2]\nstart_deg = [0.0, 0.0]\ntime_scale = { kind = "linear", rate = 1.0 }\n'
)


@pytest.mark.parametrize(
    ("edit", "fields"),
    [
        (("scales", "weight = 2.0\nscales"), ("unknown key 'weight'", "expected name, scales")),
        (("[0.8, 1.2]", '"0.8, 1.2"'), (".scales: expected a list of finite numbers",)),
        (("rate = 1.0", "rate = true"), (".time_scale.rate: expected a finite number",)),
        (("rate = 1.0", 'rate = "1"'), (".time_scale.rate: expected a finite number", "'1'")),
        (('"linear"', "1"), (".time_scale.kind: expected a string",)),
        (("[0.8, 1.2]", "[0.8, nan]"), (".scales: expected a list of finite numbers", "nan")),
        (("rate = 1.0", "rate = inf"), (".time_scale.rate: expected a finite number", "inf")),
        (("rate = 1.0", "rate = 1" + "0" * 400), (".time_scale.rate: expected a finite number",)),
        (("start_deg = [0.0, 0.0]", "start_deg = [0.0]"), (".start_deg: expected 2 values",)),
        (("start_deg = [0.0, 0.0]\n", ""), ("missing key 'start_deg'",)),
        (
            ("start_deg =", "start_degs ="),
            ("missing key 'start_deg'", "has 'start_degs': misspelt"),
        ),
        (("time_scale = {", "time_scale = 1.0\nx = {"), (".time_scale: expected a table",)),
    ],
    ids=[
        "unknown key",
        "string for numbers",
        "boolean for a number",
        "string for a number",
        "number for a string",
        "nan",
        "inf",
        "beyond a double",
        "length",
        "missing key",
        "misspelt key",
        "number for a table",
    ],
)
def test_target_refusals(tmp_path, edit, fields):
    path = tmp_path / "t.toml"
    path.write_text(TARGET.replace(*edit))
    _refused(lambda: load_target(path, PRIMITIVE), str(path), *fields)


def test_long_values_are_shown_short(tmp_path):
    path = tmp_path / "t.toml"
    path.write_text(TARGET.replace("[0.8, 1.2]", "[" + ", ".join(['"x"'] * 1000) + "]"))
    assert len(_refused(lambda: load_target(path, PRIMITIVE), "scales")) < 200


def _spec_with(tmp_path, old: str, new: str) -> Path:
    path = tmp_path / "spec.toml"
    text = tomli_w.dumps(_spec_doc())
    assert old in text
    path.write_text(text.replace(old, new), encoding="utf-8")
    return path


@pytest.mark.parametrize("value", ["3.5", "true", '"3"', "inf"])
def test_integers_have_no_fractional_part(tmp_path, value):
    path = _spec_with(tmp_path, "max_trials = 40", f"max_trials = {value}")
    _refused(lambda: load_spec(path), str(path), "learning.max_trials: expected an integer")


def test_an_integer_may_be_written_with_a_point(tmp_path):
    # The one validator's rule (bmc.validation.integer): 3.0 is the integer 3.
    path = _spec_with(tmp_path, "max_trials = 40", "max_trials = 3.0")
    assert load_spec(path).learner.settings.max_trials == 3


def test_a_number_takes_an_integer(tmp_path):
    path = tmp_path / "t.toml"
    path.write_text(TARGET.replace("rate = 1.0", "rate = 2"))
    assert load_target(path, PRIMITIVE).time_scale.slope == 2.0


def test_boolean_switches_are_booleans(tmp_path):
    doc = {**_spec_doc(), "structure": {"kind": "model", "model": "arm.urdf", "gravity": 1}}
    path = tmp_path / "spec.toml"
    path.write_text(tomli_w.dumps(doc), encoding="utf-8")
    _refused(lambda: load_spec(path), "structure.gravity: expected true or false, got 1")


def test_missing_column(tmp_path):
    write_csv(tmp_path / "c.csv", {"t_s": np.zeros(2), "tau_1": np.zeros(2)})
    _refused(
        lambda: read_csv(tmp_path / "c.csv", ["t_s", "tau1_Nm"]),
        "c.csv",
        "missing column 'tau1_Nm'",
        "found t_s, tau_1",
    )


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e999", "x"])
def test_csv_non_finite_or_not_a_number(tmp_path, value):
    (tmp_path / "c.csv").write_text(f"t_s,tau1_Nm\n0.0,1.0\n0.001,{value}\n")
    _refused(
        lambda: read_csv(tmp_path / "c.csv", ["t_s", "tau1_Nm"]), "line 3, column tau1_Nm", value
    )


def _readers(folder: Path) -> dict:
    """Each reader of the file layer, reading ``folder / name``."""
    t = np.linspace(0.0, 2.0, 2001)
    return {
        "target": lambda name: load_target(folder / name, PRIMITIVE),
        "basis": lambda name: load_basis(folder / name),
        "spec": lambda name: load_spec(folder / name),
        "envelope": lambda name: load_envelope(folder / name),
        "csv": lambda name: read_csv(folder / name, ["t_s"]),
        "state": lambda name: load_state(folder / name, t, 2),
    }


def _place(folder: Path, reader: str, make) -> str:
    """Make the thing the reader reads (``state`` reads a folder's ``state.json``)."""
    if reader == "state":
        (folder / "s").mkdir()
        make(folder / "s" / "state.json")
        return "s"
    make(folder / "x")
    return "x"


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
@pytest.mark.parametrize("reader", sorted(_readers(Path())))
def test_fifo_is_refused_without_blocking(tmp_path, reader):
    name = _place(tmp_path, reader, os.mkfifo)
    _refused(lambda: _readers(tmp_path)[reader](name), "expected a", "got a FIFO")


@pytest.mark.parametrize("reader", sorted(_readers(Path())))
def test_folder_is_refused(tmp_path, reader):
    name = _place(tmp_path, reader, Path.mkdir)
    _refused(lambda: _readers(tmp_path)[reader](name), "got a folder")


@pytest.mark.skipif(not Path("/dev/null").exists(), reason="no /dev/null")
def test_device_is_refused():
    _refused(lambda: load_target("/dev/null", PRIMITIVE), "/dev/null", "got a character device")


@pytest.mark.parametrize("reader", sorted(_readers(Path())))
def test_non_utf8_is_refused(tmp_path, reader):
    name = _place(tmp_path, reader, lambda p: p.write_bytes(b'name = "\xff"\n'))
    _refused(lambda: _readers(tmp_path)[reader](name), "not a UTF-8", "byte 0xff")


@pytest.mark.parametrize("reader", ["target", "basis", "spec", "envelope"])
def test_deep_nesting_in_toml_is_refused(tmp_path, reader):
    deep = "scales = " + "[" * 5000 + "]" * 5000 + "\n"
    name = _place(tmp_path, reader, lambda p: p.write_text(deep))
    _refused(lambda: _readers(tmp_path)[reader](name), str(tmp_path / name), "nested too deeply")


def test_deep_nesting_in_json_is_refused(tmp_path):
    (tmp_path / "state.json").write_text("[" * 100_000 + "]" * 100_000)
    _refused(lambda: load_state(tmp_path, np.zeros(3), 2), "state.json", "nested too deeply")


def test_non_finite_json_is_refused(tmp_path):
    (tmp_path / "state.json").write_text('{"gain": NaN}')
    _refused(lambda: load_state(tmp_path, np.zeros(3), 2), "state.json", "NaN")


def test_missing_file(tmp_path):
    _refused(lambda: load_target(tmp_path / "none.toml", PRIMITIVE), "none.toml: file not found")


def test_friction_columns_round_trip_through_a_manifest(tmp_path, paper_basis):
    from bmc.structure import FrictionDictionary, PaperTwoLink

    structure = PaperTwoLink(FrictionDictionary((0.003, 0.03, 0.3)))
    save_basis(tmp_path / "basis.toml", dataclasses.replace(paper_basis, structure=structure))
    text = (tmp_path / "basis.toml").read_text()
    assert "friction_columns = true" in text
    assert load_basis(tmp_path / "basis.toml").structure == structure
    # Without the columns the default structure writes no [structure] table at all, as before.
    save_basis(tmp_path / "plain" / "basis.toml", paper_basis)
    assert "[structure]" not in (tmp_path / "plain" / "basis.toml").read_text()


@pytest.mark.parametrize(
    "table, fields",
    [
        ('kind = "paper_two_link"\nfriction_speeds_rad_s = [0.1]', ["friction_speeds_rad_s"]),
        ('kind = "paper_two_link"\nfriction_columns = 1', ["friction_columns", "true or false"]),
        (
            'kind = "paper_two_link"\nfriction_columns = true\nfriction_speeds_rad_s = [0.2, 0.1]',
            ["friction_speeds_rad_s", "strictly increasing"],
        ),
        ('kind = "time_scale_only"\nfriction_columns = true', ["friction_columns", "false"]),
    ],
)
def test_friction_keys_are_refused_when_wrong(tmp_path, paper_basis, table, fields):
    save_basis(tmp_path / "basis.toml", paper_basis)
    manifest = tmp_path / "basis.toml"
    manifest.write_text(manifest.read_text() + f"\n[structure]\n{table}\n")
    _refused(lambda: load_basis(manifest), "structure", *fields)


def test_csv_with_a_short_row_is_refused_whatever_is_required(tmp_path):
    (tmp_path / "c.csv").write_text("t_s,tau1_Nm\n0.0,1.0\n0.001\n")
    for required in ([], ["t_s"]):
        _refused(lambda r=required: read_csv(tmp_path / "c.csv", r), "line 3 has 1 fields")


def test_a_streamed_write_is_whole_or_absent(tmp_path):
    from bmc.files.atomic import atomic_write

    path = tmp_path / "t.npz"
    atomic_write(path, lambda fh: np.savez(fh, a=np.arange(3.0)))
    with np.load(path) as data:
        np.testing.assert_array_equal(data["a"], np.arange(3.0))

    def fails(fh):
        fh.write(b"half")
        raise ValueError("the writer failed")

    with pytest.raises(ValueError, match="the writer failed"):
        atomic_write(path, fails)
    # The old file stands, and no temporary is left beside it.
    with np.load(path) as data:
        np.testing.assert_array_equal(data["a"], np.arange(3.0))
    assert [p.name for p in tmp_path.iterdir()] == ["t.npz"]
