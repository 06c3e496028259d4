"""`bmc sweep` on the command line: bad input as one line, exit 2, nothing written; and a start
that does not import Dask."""

from __future__ import annotations

import subprocess
import sys

import pytest

from bmc.cli import main
from bmc.files.sweep import claim_folder, load_sweep
from sweep_helpers import SWEEP_TOML, subprocess_env


def _refused(capsys, args, message):
    assert main(args) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("bmc: error: ") and message in err[0], err


def test_bad_sweep_file(tmp_path, capsys):
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP_TOML.replace("seeds = 2", "seeds = 0"))
    _refused(capsys, ["sweep", str(path), "--out", str(tmp_path / "out")], f"{path}.seeds")
    _refused(
        capsys, ["sweep", str(tmp_path / "none.toml"), "--out", str(tmp_path / "out")], "none.toml"
    )
    assert not (tmp_path / "out").exists()


def test_a_folder_of_another_sweep_is_refused(tmp_path, capsys):
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP_TOML)
    out = tmp_path / "out"
    claim_folder(out, load_sweep(path))
    before = (out / "sweep.json").read_text()
    path.write_text(SWEEP_TOML.replace("trials = 15", "trials = 16"))
    _refused(
        capsys,
        ["sweep", str(path), "--out", str(out)],
        "made by a different sweep file (differs in trials)",
    )
    assert (out / "sweep.json").read_text() == before and sorted(p.name for p in out.iterdir()) == [
        "sweep.json"
    ]


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--workers", "0"], "--workers: expected an integer >= 1"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not allowed with argument"),
    ],
)
def test_bad_flags(tmp_path, capsys, flags, message):
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP_TOML)
    with pytest.raises(SystemExit) as info:
        main(["sweep", str(path), "--out", str(tmp_path / "out"), *flags])
    assert info.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and message in err[0]


def test_an_unreachable_scheduler(tmp_path, capsys):
    # Nothing listens on port 1: one line after the connection timeout.
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP_TOML)
    _refused(
        capsys,
        ["sweep", str(path), "--out", str(tmp_path / "out"), "--scheduler", "tcp://127.0.0.1:1"],
        "--scheduler tcp://127.0.0.1:1: cannot reach a Dask scheduler there",
    )
    assert not (tmp_path / "out").exists()


def test_help_does_not_import_dask():
    code = (
        "import sys\nfrom bmc.cli import main\n"
        "for args in (['--help'], ['sweep', '--help']):\n"
        "    try:\n        main(args)\n    except SystemExit:\n        pass\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env=subprocess_env(),
        check=True,
    )
    assert done.stdout.splitlines()[-1] == "[]"
    assert "bmc sweep" in done.stdout or "sweep" in done.stdout
