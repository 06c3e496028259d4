"""A learner's state as plain files: ``state.json`` and one torque CSV per feedforward."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bmc.errors import BmcError, FileFormatError
from bmc.files.atomic import atomic_write
from bmc.files.columns import joint_array, joint_columns, joint_table, read_csv, write_csv
from bmc.files.text import read_text
from bmc.ilc.learner import LearnerState
from bmc.ilc.record import TrialErrors

__all__ = ["StateFolder", "load_state", "save_state"]


_STATE_FORMAT = "bmc-ilc-state"
_STATE_VERSION = 1


# Checkpoints: plain files


def _ff_name(trial: int) -> str:
    return f"feedforward_{trial:03d}.csv"


def _write_torque(path: Path, t: np.ndarray, tau: np.ndarray, trial: int | None = None) -> None:
    # A session's feedforward carries its trial number last, for the robot's log to echo.
    cols = {"t_s": t, **joint_table("tau", "Nm", tau)}
    if trial is not None:
        cols["trial"] = np.full(t.size, trial)
    write_csv(path, cols)


def _read_torque(path: Path, t: np.ndarray, n_joints: int) -> np.ndarray:
    names = joint_columns("tau", "Nm", n_joints)
    cols = read_csv(path, ["t_s", *names])
    if cols["t_s"].size != t.size or np.max(np.abs(cols["t_s"] - t)) > 1e-9:
        raise FileFormatError(
            f"{path}: t_s does not match the reference's {t.size} control instants"
        )
    return joint_array(cols, "tau", "Nm", n_joints)


def save_state(
    folder: str | os.PathLike,
    state: LearnerState,
    t,
    *,
    meta: dict | None = None,
    prune: bool = True,
    trial_column: bool = False,
) -> None:
    """Write a learner state as plain files: ``feedforward_KKK.csv`` and ``state.json``.

    The feedforward of the next trial is written first, under a new name; ``state.json``, written
    atomically afterwards, names it and the best trial's file, so a write killed halfway leaves the
    previous state whole. Torques are exact on reading back (they are kept at the CSV's 12
    significant digits).

    Parameters
    ----------
    folder : path-like
        The state folder (created if missing).
    state : LearnerState
        The state.
    t : array_like, shape (N,)
        Control instants, s (the CSVs' ``t_s`` column).
    meta : dict, optional
        JSON-ready data to keep with the state (what it was made from).
    prune : bool
        Delete feedforward files the state no longer names (a simulated run's checkpoint); a real
        robot's session keeps them all as its history.
    trial_column : bool
        Add a ``trial`` column (the next trial's number, on every row) to the feedforward file:
        a real robot's log echoes it, which ties the log to the feedforward it ran.
    """
    folder = Path(folder)
    t = np.asarray(t, dtype=float)
    current = _ff_name(state.trial)
    _write_torque(folder / current, t, state.tau, state.trial if trial_column else None)
    doc = {
        "format": _STATE_FORMAT,
        "version": _STATE_VERSION,
        "trial": state.trial,
        "gain": state.gain,
        "backoffs": state.backoffs,
        "status": state.status,
        "message": state.message,
        "tau": current,
        "best_trial": state.best_trial,
        "best": None if state.best_trial is None else _ff_name(state.best_trial),
        "meta": meta or {},
        "record": [r.to_dict() for r in state.record],
    }
    atomic_write(folder / "state.json", json.dumps(doc, indent=1) + "\n")
    if prune:
        keep = {current, doc["best"]}
        for old in folder.glob("feedforward_*.csv"):
            if old.name not in keep:
                old.unlink(missing_ok=True)


def load_state(folder: str | os.PathLike, t, n_joints: int) -> tuple[LearnerState, dict]:
    """Read a state written by :func:`save_state`.

    Parameters
    ----------
    folder : path-like
        The state folder.
    t : array_like, shape (N,)
        Control instants the torques must be sampled at, s.
    n_joints : int
        Number of joints: the torque files' columns ``tau1_Nm, …``.

    Returns
    -------
    state : LearnerState
    meta : dict
        The ``meta`` saved with it.

    Raises
    ------
    FileFormatError
        If ``state.json`` is missing or malformed, or a torque file does not match.
    """
    folder = Path(folder)
    path = folder / "state.json"
    doc = _load_json(path)
    keys = {"format", "version", "trial", "gain", "backoffs", "status", "message", "tau",
            "best_trial", "best", "meta", "record"}  # fmt: skip
    if not isinstance(doc, dict) or doc.get("format") != _STATE_FORMAT or set(doc) != keys:
        raise FileFormatError(
            f"{path}: not a bmc learner state (format {_STATE_FORMAT!r}, keys {sorted(keys)})"
        )
    if doc["version"] != _STATE_VERSION:
        raise FileFormatError(f"{path}: version: expected {_STATE_VERSION}, got {doc['version']!r}")
    t = np.asarray(t, dtype=float)
    if not isinstance(doc["record"], list):
        raise FileFormatError(f"{path}: record: expected a list")
    record = tuple(
        TrialErrors.from_dict(r, f"{path} record[{i}]") for i, r in enumerate(doc["record"])
    )
    for key in ("tau", "best"):
        if doc[key] is not None and (
            not isinstance(doc[key], str) or Path(doc[key]).name != doc[key]
        ):
            raise FileFormatError(
                f"{path}: {key}: expected a file name in {folder}, got {doc[key]!r}"
            )
    tau = _read_torque(folder / doc["tau"], t, n_joints)
    best = None if doc["best"] is None else _read_torque(folder / doc["best"], t, n_joints)
    try:
        state = LearnerState(
            trial=doc["trial"],
            tau=tau,
            gain=doc["gain"],
            backoffs=doc["backoffs"],
            status=doc["status"],
            message=doc["message"],
            best_trial=doc["best_trial"],
            best_tau=best,
            record=record,
        )
    except BmcError as exc:
        raise FileFormatError(f"{path}: {exc}") from None
    if not isinstance(doc["meta"], dict):
        raise FileFormatError(f"{path}: meta: expected a table")
    return state, doc["meta"]


@dataclass(frozen=True, eq=False)
class StateFolder:
    """A learning run's checkpoint in a folder (:class:`bmc.ilc.loop.Checkpoint`).

    Parameters
    ----------
    folder : path-like
        The state folder (created on the first save).
    t : array_like, shape (N,)
        The reference's control instants, s.
    n_joints : int
        Number of joints.
    meta : dict, optional
        What the run is made from (plant, seed, spec); a saved state made from other ``meta`` is
        refused on loading, not silently mixed in.
    """

    folder: Path
    t: np.ndarray
    n_joints: int
    meta: dict = field(default_factory=dict)

    def load(self) -> LearnerState | None:
        """The saved state, or ``None`` when the folder holds none.

        Returns
        -------
        LearnerState or None

        Raises
        ------
        BmcError
            If the saved state was made from other ``meta``, or its files are malformed.
        """
        if not (Path(self.folder) / "state.json").exists():
            return None
        state, saved = load_state(self.folder, self.t, self.n_joints)
        if saved != json.loads(json.dumps(self.meta)):
            raise BmcError(
                f"{self.folder}: the checkpoint was made with other settings "
                f"({_diff(saved, self.meta)}); remove it or use another output folder"
            )
        return state

    def save(self, state: LearnerState) -> None:
        """Write ``state`` (:func:`save_state`, keeping only the files it names).

        Parameters
        ----------
        state : LearnerState
            The state after a finished trial.
        """
        save_state(self.folder, state, self.t, meta=self.meta)


def _diff(saved: dict, meta: dict) -> str:
    for k in sorted(set(saved) | set(meta)):
        if saved.get(k) != meta.get(k):
            return f"{k}: saved {saved.get(k)!r:.60}, now {meta.get(k)!r:.60}"
    return "none"  # pragma: no cover


def _refuse_constant(name: str):
    raise ValueError(f"non-finite number {name}")


def _load_json(path: Path):
    """Parse a JSON file strictly (no ``NaN`` or ``Infinity``): one line naming it otherwise."""
    if not path.exists() and not path.is_symlink():
        raise FileFormatError(f"{path}: file not found (no learner state in {path.parent})")
    text = read_text(path, "JSON")
    try:
        return json.loads(text, parse_constant=_refuse_constant)
    except ValueError as exc:  # a JSONDecodeError, or NaN or Infinity
        raise FileFormatError(f"{path}: not valid JSON ({exc})") from None
    except RecursionError:
        raise FileFormatError(f"{path}: not a bmc file: lists nested too deeply to read") from None
