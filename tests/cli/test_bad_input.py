"""Bad input, every command: one line, the right exit, nothing changed, nothing half written.

Each case of :data:`bad_inputs.CASES` edits a file of a fresh workspace (a basis set learned
exactly, a Table II target, the shipped spec and envelope), runs ``bmc`` in-process under a
timeout, and checks the exit status, the first line of the message, that no input changed and
that nothing but the command's documented output (and the p-table cache beside a manifest)
appeared. Hypothesis then feeds the readers random bytes, random TOML and random values.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import stat
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bad_inputs import CASES, DELETE, FIFO, FOLDER, LINK_TO_CASE1
from bmc.cli import main
from bmc.errors import BmcError
from bmc.files.atomic import atomic_write
from bmc.files.basis import load_basis, save_basis
from bmc.files.columns import read_csv
from bmc.files.envelope import load_envelope
from bmc.files.spec import default_spec_path, load_spec
from bmc.files.target import load_target, save_target
from bmc.motion.paper import PRIMITIVE, table_ii
from helpers import SHIPPED_ENVELOPE

# A case that takes longer has hung: the slowest (a design envelope read) takes ~1 s.
TIMEOUT_S = 60

# Files a command may leave besides its output: the p-table cache beside a manifest.
_SIDE_OUTPUTS = ("basis/basis.plain.npz", "basis/basis.robust.npz")


@pytest.fixture(scope="module")
def template(tmp_path_factory, paper_basis):
    root = tmp_path_factory.mktemp("workspace")
    save_basis(root / "basis" / "basis.toml", paper_basis)
    save_target(root / "case1.toml", table_ii()[0])
    shutil.copy(default_spec_path(), root / "spec.toml")
    shutil.copy(SHIPPED_ENVELOPE, root / "envelope.toml")
    return root


@pytest.fixture()
def workspace(template, tmp_path, monkeypatch):
    root = tmp_path / "w"
    shutil.copytree(template, root)
    monkeypatch.chdir(root)
    return root


@pytest.fixture(autouse=True)
def _timeout():
    def hung(signum, frame):
        raise TimeoutError(f"the case took more than {TIMEOUT_S} s: a hang")

    previous = signal.signal(signal.SIGALRM, hung)
    signal.alarm(TIMEOUT_S)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def _apply(root: Path, name: str, edit) -> None:
    path = root / name
    if edit == DELETE:
        path.unlink()
    elif edit == FIFO:
        path.unlink()
        os.mkfifo(path)
    elif edit == FOLDER:
        path.unlink()
        path.mkdir()
    elif edit == LINK_TO_CASE1:
        path.rename(root / "real_case1.toml")
        path.symlink_to("real_case1.toml")
    elif isinstance(edit, bytes):
        path.write_bytes(edit)
    else:
        new = edit(path.read_text())
        path.write_bytes(new) if isinstance(new, bytes) else path.write_text(new)


def _snapshot(root: Path) -> dict[str, str]:
    """Every entry under ``root``: a regular file's SHA-256, or its kind."""
    out = {}
    for path in sorted(root.rglob("*")):
        mode = path.lstat().st_mode
        rel = path.relative_to(root).as_posix()
        if stat.S_ISREG(mode):
            out[rel] = hashlib.sha256(path.read_bytes()).hexdigest()
        else:
            out[rel] = "link" if stat.S_ISLNK(mode) else "dir" if stat.S_ISDIR(mode) else "other"
    return out


def _run(capsys, argv):
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse's own exit, for --help and its errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input(case, workspace, capsys):
    _, command, edits, code, message = case
    for file, edit in edits.items():
        _apply(workspace, file, edit)
    before = _snapshot(workspace)
    got, out, err = _run(capsys, command)
    after = _snapshot(workspace)
    assert got == code, f"exit {got}, expected {code}\nstdout: {out}\nstderr: {err}"
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1, err  # one line, no traceback, no warning before it
        assert lines[0].startswith("bmc: error: "), lines[0]
        if message is not None:
            assert message in lines[0], lines[0]
    elif message is not None:
        assert message in out, out
    # No input changed; nothing appeared but the output of a success and the p-table cache.
    changed = {k for k in before if after.get(k) != before[k]}
    assert not changed, f"inputs changed: {sorted(changed)}"
    new = set(after) - set(before) - set(_SIDE_OUTPUTS)
    expected = {"out.csv"} if code == 0 and command[0] == "compose" else set()
    assert new == expected, f"written: {sorted(new)}"


# The regressions of issue 13 that need more than an edited file.


def test_output_on_a_device_is_written_in_place(tmp_path):
    """``--out /dev/stdout`` as root replaced the link by a regular file; now it writes in place."""
    link = tmp_path / "stdout"
    link.symlink_to("/dev/null")
    atomic_write(link, "t_s\n0\n")
    assert link.is_symlink() and os.readlink(link) == "/dev/null"


def test_output_through_a_link_replaces_its_file_and_keeps_the_link(tmp_path):
    (tmp_path / "real.csv").write_text("old\n")
    (tmp_path / "link.csv").symlink_to("real.csv")
    atomic_write(tmp_path / "link.csv", "new\n")
    assert (tmp_path / "link.csv").is_symlink()
    assert (tmp_path / "real.csv").read_text() == "new\n"


def test_new_files_take_the_umask_and_old_ones_keep_their_mode(tmp_path):
    old = os.umask(0o027)
    try:
        atomic_write(tmp_path / "new.csv", "x\n")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "new.csv").stat().st_mode) == 0o640
    (tmp_path / "kept.csv").write_text("x\n")
    os.chmod(tmp_path / "kept.csv", 0o604)
    atomic_write(tmp_path / "kept.csv", "y\n")
    assert stat.S_IMODE((tmp_path / "kept.csv").stat().st_mode) == 0o604


def test_a_refused_write_names_the_file_not_the_temporary(tmp_path, monkeypatch):
    """A full disk (ENOSPC, no file name) or a read-only one must name the destination."""
    import errno

    def full(fd, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fdopen", full)
    with pytest.raises(OSError) as info:
        atomic_write(tmp_path / "out.csv", "x\n")
    assert info.value.filename == str(tmp_path / "out.csv")
    assert not list(tmp_path.iterdir())  # the temporary file is gone


def test_a_foreign_file_is_named_not_echoed(workspace, capsys):
    secret = workspace / "secret.csv"
    secret.write_text("the first line of someone's file\n1\n")
    text = (workspace / "basis" / "basis.toml").read_text()
    (workspace / "basis" / "basis.toml").write_text(
        text.replace('data = "a.csv"', f'data = "{secret}"', 1)
    )
    code, _, err = _run(capsys, ["check", "--basis", "basis/basis.toml"])
    assert code == 2 and str(secret) in err and "someone" not in err


def test_an_inconsistent_basis_is_named(workspace, capsys):
    """One motion's torque x10: compose warns, check exits 1 and names the motion."""
    path = workspace / "basis" / "c.csv"
    cols = read_csv(path, ["t_s", "q1_rad", "q2_rad", "tau1_Nm", "tau2_Nm"])
    lines = ["t_s,q1_rad,q2_rad,tau1_Nm,tau2_Nm"]
    lines += [
        ",".join(repr(float(v)) for v in row)
        for row in zip(
            cols["t_s"],
            cols["q1_rad"],
            cols["q2_rad"],
            10 * cols["tau1_Nm"],
            10 * cols["tau2_Nm"],
            strict=True,
        )
    ]
    path.write_text("\n".join(lines) + "\n")
    code, out, _ = _run(capsys, ["check", "--basis", "basis/basis.toml"])
    assert code == 1 and "inconsistent" in out and "without motion 'c'" in out
    code, _, err = _run(
        capsys,
        ["compose", "--basis", "basis/basis.toml", "--target", "case1.toml", "--out", "out.csv"],
    )
    assert code == 0 and "do not explain one another" in err


def test_degrees_typed_as_scales_are_flagged_with_their_factor(workspace, capsys):
    target = tomllib.loads((workspace / "case1.toml").read_text())
    target["scales"] = [36.8, 55.2]
    (workspace / "case1.toml").write_text(tomli_w.dumps(target))
    code, out, _ = _run(capsys, ["check", "--basis", "basis/basis.toml", "--target", "case1.toml"])
    assert code == 1 and "is 36.8x the largest the basis samples" in out
    code, _, err = _run(
        capsys,
        ["compose", "--basis", "basis/basis.toml", "--target", "case1.toml", "--out", "out.csv"],
    )
    assert code == 0 and "bmc: warning:" in err and "36.8x" in err


# Fuzzing: the readers raise BmcError on anything, never another exception.

_SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))

_READERS = {
    "target": lambda p: load_target(p, PRIMITIVE),
    "manifest": load_basis,
    "spec": load_spec,
    "envelope": load_envelope,
    "csv": lambda p: read_csv(p, ["t_s", "tau1_Nm"]),
}


def _only_bmc_errors(reader, path):
    try:
        reader(path)
    except BmcError:
        pass


@pytest.mark.parametrize("kind", sorted(_READERS))
@_SETTINGS
@given(data=st.binary(max_size=400))
def test_random_bytes(tmp_path_factory, kind, data):
    path = tmp_path_factory.mktemp("bytes") / f"file.{'csv' if kind == 'csv' else 'toml'}"
    path.write_bytes(data)
    _only_bmc_errors(_READERS[kind], path)


_SCALARS = st.one_of(
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
)
_VALUES = st.recursive(
    _SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=12,
)


@pytest.mark.parametrize("kind", ["target", "manifest", "spec", "envelope"])
@_SETTINGS
@given(doc=st.dictionaries(st.text(max_size=12), _VALUES, max_size=6))
def test_random_toml_structure(tmp_path_factory, kind, doc):
    path = tmp_path_factory.mktemp("toml") / "file.toml"
    try:
        path.write_text(tomli_w.dumps(doc))
    except (TypeError, ValueError):  # not representable in TOML (e.g. nan keys): not a file
        return
    _only_bmc_errors(_READERS[kind], path)


def _valid_target_doc() -> dict:
    return tomllib.loads(
        'name = "t"\nscales = [0.8, 1.2]\nstart_deg = [-30.0, 10.0]\n'
        'time_scale = { kind = "polynomial", coefficients = [0.0, 1.1, -0.475, 0.275] }\n'
    )


@_SETTINGS
@given(
    scales=st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=2, max_size=2),
    start=st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=2),
    coefficients=st.lists(st.floats(-10, 10), min_size=1, max_size=5),
)
def test_random_target_values_compose_or_refuse(
    tmp_path_factory, paper_table, scales, start, coefficients
):
    """Random values in a target: refused with BmcError, or composed to finite torques."""
    from bmc.compose import compose

    doc = _valid_target_doc()
    doc.update(scales=scales, start_deg=start)
    doc["time_scale"] = {"kind": "polynomial", "coefficients": coefficients}
    path = tmp_path_factory.mktemp("target") / "t.toml"
    try:
        path.write_text(tomli_w.dumps(doc))
    except (TypeError, ValueError):
        return
    try:
        result = compose(paper_table, load_target(path, PRIMITIVE))
    except BmcError:
        return
    assert np.all(np.isfinite(result.tau))


def test_a_read_only_folder_is_named_not_the_temporary(tmp_path, monkeypatch):
    """As root a chmod-ed folder is writable, so the refusal is simulated where it happens."""
    import errno
    import tempfile

    def read_only(*args, **kwargs):
        raise OSError(errno.EROFS, "Read-only file system", str(tmp_path / ".out.csv.x.tmp"))

    monkeypatch.setattr(tempfile, "mkstemp", read_only)
    with pytest.raises(OSError) as info:
        atomic_write(tmp_path / "out.csv", "x\n")
    assert info.value.filename == str(tmp_path / "out.csv")
