"""A sweep's files: the sweep file (TOML) read strictly, its records (JSON lines), its folder.

The sweep file (``bmc sweep SWEEP.toml``, docs/formats.md)::

    conditions = ["paper", "stribeck"]   # analytic plant conditions
    seeds = 20                           # seeds 0..19; or a list: [0, 3, 7]
    evaluation_trials = 3                # evaluation trials per run, metrics their mean
    trials = 100                         # learning budget of every ILC run

    [perturbations]                      # optional: without it, the default arm only
    draws = 1                            # perturbed arms per seed (0: the default arm)
    mass = 0.2                           # factors uniform in [1 - 0.2, 1 + 0.2]
    inertia = 0.2
    friction = 0.2
    rotor = "condition"                  # condition, on, off or either

A task's records are JSON lines, one object per line, in ``DIR/records/<task-id>.jsonl``;
``DIR/sweep.json`` says which sweep made ``DIR``. Nothing is pickled.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from bmc.errors import BmcError, FileFormatError
from bmc.files.atomic import atomic_write
from bmc.files.text import read_text
from bmc.files.toml import _integer, _load_toml, _shown, _Table
from bmc.plants.conditions import ALL_CONDITIONS, DEMO_TRIALS, MUJOCO_CONDITION
from bmc.plants.perturbation import ROTOR_CHOICES, Perturbation, PerturbationRanges
from bmc.validation import integer, set_fields

__all__ = [
    "SHIPPED_SUMMARY",
    "SHIPPED_SWEEP",
    "SWEEP_FORMAT",
    "SweepSpec",
    "claim_folder",
    "load_summary",
    "load_sweep",
    "parse_records",
    "read_records",
    "records_text",
]

#: The shipped sweep behind the README's and the report's figures: the demo on the default arm,
#: every analytic condition, 20 seeds, one evaluation trial (seed N is ``bmc demo --seed N``).
SHIPPED_SWEEP = Path(str(resources.files("bmc") / "data" / "sweep_default_arm.toml"))

#: Its ``summary.json``, as ``bmc sweep`` wrote it.
SHIPPED_SUMMARY = Path(str(resources.files("bmc") / "data" / "sweep_default_arm_summary.json"))

#: The format tag of ``DIR/sweep.json`` and of every task definition a sweep digests.
SWEEP_FORMAT = "bmc sweep 1"

# A seed count or list beyond this is a typo, not a sweep (each task is seconds to a minute).
_MAX_SEEDS = 100_000


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs: conditions × seeds × perturbation draws, each a run of the demo.

    Parameters
    ----------
    conditions : tuple of str
        Plant conditions (:data:`bmc.plants.conditions.ALL_CONDITIONS`), no repeats; ``mujoco``
        (the shipped MJCF on MuJoCo) only without perturbation draws.
    seeds : tuple of int
        Seeds of the plants' noise and drift and of the perturbations, >= 0, no repeats.
    evaluation_trials : int
        Evaluation trials per method and target, >= 1; the metrics are their mean.
    trials : int
        Trial budget of every learning run, >= 1.
    draws : int
        Perturbed arms per seed, >= 0; 0 runs the default arm only.
    ranges : PerturbationRanges
        How the perturbations are drawn.

    Raises
    ------
    BmcError
        If a field is of the wrong kind or outside its range.
    """

    conditions: tuple[str, ...]
    seeds: tuple[int, ...]
    evaluation_trials: int = 1
    trials: int = DEMO_TRIALS
    draws: int = 0
    ranges: PerturbationRanges = field(default_factory=PerturbationRanges)

    def __post_init__(self) -> None:
        conditions = tuple(self.conditions)
        bad = [c for c in conditions if c not in ALL_CONDITIONS]
        if not conditions or bad or len(set(conditions)) != len(conditions):
            raise BmcError(
                f"SweepSpec.conditions: expected distinct ones of {', '.join(ALL_CONDITIONS)}, "
                f"got {list(conditions)!r}"
            )
        seeds = tuple(integer("SweepSpec.seeds", s, low=0) for s in self.seeds)
        if not seeds or len(set(seeds)) != len(seeds) or len(seeds) > _MAX_SEEDS:
            raise BmcError(
                f"SweepSpec.seeds: expected 1 to {_MAX_SEEDS} distinct seeds, got {_shown(seeds)}"
            )
        if not isinstance(self.ranges, PerturbationRanges):
            raise BmcError(
                f"SweepSpec.ranges: expected PerturbationRanges, got {type(self.ranges).__name__}"
            )
        set_fields(self, conditions=conditions, seeds=seeds)
        for name, low in (("evaluation_trials", 1), ("trials", 1), ("draws", 0)):
            set_fields(self, **{name: integer(f"SweepSpec.{name}", getattr(self, name), low=low)})
        if MUJOCO_CONDITION in conditions and self.draws:
            raise BmcError(
                f"SweepSpec.draws: expected 0 with the {MUJOCO_CONDITION!r} condition (a MuJoCo "
                f"model's dynamics are its MJCF's, not perturbed), got {self.draws}"
            )

    def perturbations(self, seed: int) -> list[tuple[int | None, Perturbation]]:
        """The perturbations of one seed, each with its draw index.

        Draw ``i`` of seed ``s`` comes from ``numpy.random.default_rng([s, i])``: the same for
        every condition (the conditions are compared on the same arms) and whatever the other
        seeds and draws are.

        Parameters
        ----------
        seed : int
            One of :attr:`seeds`.

        Returns
        -------
        list of (int or None, Perturbation)
            ``[(None, identity)]`` when :attr:`draws` is 0; otherwise ``(i, draw i)``.
        """
        if self.draws == 0:
            return [(None, Perturbation())]
        return [(i, self.ranges.draw(np.random.default_rng([seed, i]))) for i in range(self.draws)]

    def as_dict(self) -> dict:
        """The sweep as plain values: what ``DIR/sweep.json`` records and compares.

        Returns
        -------
        dict
        """
        r = self.ranges
        return {
            "conditions": list(self.conditions),
            "seeds": list(self.seeds),
            "evaluation_trials": self.evaluation_trials,
            "trials": self.trials,
            "perturbations": {
                "draws": self.draws,
                "mass": r.mass,
                "inertia": r.inertia,
                "friction": r.friction,
                "rotor": r.rotor,
            },
        }


def load_sweep(path: str | os.PathLike) -> SweepSpec:
    """Read a sweep file strictly (the format is in the module docstring).

    Parameters
    ----------
    path : path-like
        The sweep file.

    Returns
    -------
    SweepSpec

    Raises
    ------
    FileFormatError
        Naming the file and the field: not TOML, a missing or unknown key, a value of the
        wrong kind or outside its range.
    """
    path = Path(path)
    top = _Table(_load_toml(path), str(path))
    for key, what in (("conditions", "a list of plant conditions"), ("seeds", "a count or a list")):
        if key not in top.data:
            raise FileFormatError(f"{path}: missing key '{key}' ({what})")
        top.used.add(key)
    conditions, seeds = top.data["conditions"], top.data["seeds"]
    if not isinstance(conditions, list) or not all(isinstance(c, str) for c in conditions):
        raise FileFormatError(
            f"{path}.conditions: expected a list of condition names, got {_shown(conditions)}"
        )
    if isinstance(seeds, list):
        seeds = [_integer(f"{path}.seeds[{i}]", s) for i, s in enumerate(seeds)]
    else:
        count = _integer(f"{path}.seeds", seeds)
        if not 1 <= count <= _MAX_SEEDS:
            raise FileFormatError(
                f"{path}.seeds: expected a count in [1, {_MAX_SEEDS}] or a list, got {count}"
            )
        seeds = list(range(count))
    evaluation = top.get("evaluation_trials", "integer", default=1, required=False)
    trials = top.get("trials", "integer", default=DEMO_TRIALS, required=False)
    table = top.get("perturbations", "table", required=False)
    draws, ranges = 0, {}
    if table is not None:
        draws = table.get("draws", "integer", "perturbed arms per seed")
        for name in ("mass", "inertia", "friction"):
            value = table.get(name, "number", default=None, required=False)
            if value is not None:
                ranges[name] = value
        rotor = table.get("rotor", "string", default="condition", required=False)
        if rotor not in ROTOR_CHOICES:
            raise FileFormatError(
                f"{table.where}.rotor: expected one of {', '.join(ROTOR_CHOICES)}, "
                f"got {_shown(rotor)}"
            )
        ranges["rotor"] = rotor
        table.done()
    top.done()
    try:
        return SweepSpec(
            conditions=tuple(conditions),
            seeds=tuple(seeds),
            evaluation_trials=evaluation,
            trials=trials,
            draws=draws,
            ranges=PerturbationRanges(**ranges),
        )
    except BmcError as exc:
        # The dataclass's message names its field; the file's reader names the file too.
        raise FileFormatError(f"{path}: {_file_field(str(exc))}") from None


def claim_folder(out: str | os.PathLike, spec: SweepSpec, *, write: bool = True) -> bool:
    """Make ``out`` a sweep's folder, or check that it is this sweep's.

    Parameters
    ----------
    out : path-like
        The sweep's output folder.
    spec : SweepSpec
        The sweep.
    write : bool, optional
        Write ``out/sweep.json`` when it is missing; False only checks (a run checks before it
        starts its cluster, and writes once the cluster is up).

    Returns
    -------
    bool
        True when ``out`` already held this sweep (a rerun), False when it was claimed now.

    Raises
    ------
    BmcError
        If ``out`` is a file, a folder with other content than a sweep's, or a folder another
        sweep file made (its conditions, seeds, perturbations, trials differ).
    """
    out = Path(out)
    marker = out / "sweep.json"
    if out.exists() and not out.is_dir():
        raise BmcError(f"--out {out}: expected a folder, got a file")
    if marker.exists():
        try:
            made = json.loads(read_text(marker, "JSON"))
        except (ValueError, FileFormatError):
            made = None
        if not isinstance(made, dict) or made.get("format") != SWEEP_FORMAT:
            raise BmcError(f"--out {out}: {marker} is not a bmc sweep's; expected a new folder")
        if made.get("sweep") != spec.as_dict():
            what = _difference(made.get("sweep"), spec)
            raise BmcError(
                f"--out {out}: made by a different sweep file ({what}); expected the same sweep "
                "file or a new folder"
            )
        return True
    if out.is_dir() and any(out.iterdir()):
        raise BmcError(f"--out {out}: expected a new or empty folder (it holds no sweep.json)")
    if write:
        text = json.dumps({"format": SWEEP_FORMAT, "sweep": spec.as_dict()}, indent=1) + "\n"
        atomic_write(marker, text)
    return False


def records_text(records: list[dict]) -> str:
    """A task's records as JSON lines: one object per line, keys sorted, floats exact.

    Parameters
    ----------
    records : list of dict
        Plain values (strings, numbers, booleans, None, lists, dicts); finite numbers.

    Returns
    -------
    str

    Raises
    ------
    BmcError
        If a record holds a non-finite number (JSON has none).
    """
    try:
        return "".join(json.dumps(r, sort_keys=True, allow_nan=False) + "\n" for r in records)
    except ValueError as exc:
        raise BmcError(f"sweep records: expected finite numbers ({exc})") from None


def load_summary(path: str | os.PathLike = SHIPPED_SUMMARY) -> dict:
    """A sweep's ``summary.json``, checked to hold what a report reads from it.

    Parameters
    ----------
    path : path-like, optional
        The summary; the shipped sweep's by default.

    Returns
    -------
    dict
        ``sweep`` (the sweep's definition: ``seeds``, ``trials``, ``evaluation_trials``, ...)
        and ``conditions``: per condition, ``methods``: per method, ``ratio_to_ilc`` with
        ``median``, ``p10`` and ``p90``.

    Raises
    ------
    FileFormatError
        If the file is missing, not JSON, or lacks one of those fields or has a non-finite one.
    """
    path = Path(path)
    try:
        summary = json.loads(read_text(path, "JSON"), parse_constant=_refuse_constant)
    except ValueError as exc:
        raise FileFormatError(f"{path}: not JSON ({exc})") from None
    sweep = summary.get("sweep") if isinstance(summary, dict) else None
    if not isinstance(sweep, dict) or not isinstance(sweep.get("seeds"), list):
        raise FileFormatError(f"{path}: sweep.seeds: expected the sweep's list of seeds")
    for key in ("trials", "evaluation_trials"):
        if isinstance(sweep.get(key), bool) or not isinstance(sweep.get(key), int):
            raise FileFormatError(f"{path}: sweep.{key}: expected an integer")
    conditions = summary.get("conditions")
    if not isinstance(conditions, dict):
        raise FileFormatError(f"{path}: conditions: expected a table of conditions")
    for name, condition in conditions.items():
        methods = condition.get("methods") if isinstance(condition, dict) else None
        if not isinstance(methods, dict):
            raise FileFormatError(f"{path}: conditions.{name}.methods: expected a table")
        for method, stats in methods.items():
            ratio = stats.get("ratio_to_ilc") if isinstance(stats, dict) else None
            where = f"conditions.{name}.methods.{method}.ratio_to_ilc"
            if not isinstance(ratio, dict) or not all(
                isinstance(ratio.get(k), int | float)
                and not isinstance(ratio[k], bool)
                and math.isfinite(ratio[k])
                and ratio[k] > 0
                for k in ("median", "p10", "p90")
            ):
                raise FileFormatError(f"{path}: {where}: expected median, p10 and p90 > 0, finite")
    return summary


def read_records(path: str | os.PathLike) -> list[dict]:
    """A task's records file, every line a JSON object.

    Parameters
    ----------
    path : path-like
        ``DIR/records/<task-id>.jsonl``.

    Returns
    -------
    list of dict

    Raises
    ------
    FileFormatError
        If the file is missing, is not UTF-8 text, or a line is not a JSON object of finite
        numbers (a corrupt or truncated file).
    """
    path = Path(path)
    return parse_records(read_text(path, "JSON lines"), str(path))


def parse_records(text: str, where: str) -> list[dict]:
    """Records from their JSON lines text (:func:`records_text`).

    Parameters
    ----------
    text : str
        The JSON lines.
    where : str
        Where the text comes from, for messages (a file, a task).

    Returns
    -------
    list of dict

    Raises
    ------
    FileFormatError
        If the text does not end in a newline or a line is not a JSON object of finite numbers.
    """
    if not text.endswith("\n"):
        raise FileFormatError(f"{where}: expected JSON lines ending in a newline (truncated?)")
    records = []
    for number, line in enumerate(text.splitlines(), start=1):
        try:
            record = json.loads(line, parse_constant=_refuse_constant)
        except ValueError as exc:
            raise FileFormatError(f"{where}:{number}: not a JSON object ({exc})") from None
        if not isinstance(record, dict):
            raise FileFormatError(f"{where}:{number}: expected a JSON object, got {_shown(record)}")
        records.append(record)
    return records


def _refuse_constant(name: str):
    raise ValueError(f"{name} is not a finite number")


def _file_field(message: str) -> str:
    """A dataclass's message with its owner's name turned into the file's key."""
    for owner, key in (("SweepSpec.", ""), ("PerturbationRanges.", "perturbations.")):
        if message.startswith(owner):
            return key + message[len(owner) :]
    return message


def _difference(made, spec: SweepSpec) -> str:
    """Which of the sweep's keys differ from the folder's record of its sweep."""
    if not isinstance(made, dict):
        return "its sweep.json records no sweep"
    now = spec.as_dict()
    keys = [k for k in now if made.get(k) != now[k]]
    return "differs in " + ", ".join(keys) if keys else "differs"
