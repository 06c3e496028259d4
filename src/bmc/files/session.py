"""Learning on a real robot through files: a session folder, one log per trial."""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bmc.errors import BmcError, FileFormatError
from bmc.files.atomic import atomic_write
from bmc.files.checkpoint import _ff_name, _load_json, _write_torque, load_state, save_state
from bmc.files.columns import (
    joint_array,
    joint_columns,
    joint_table,
    read_csv,
    read_header,
    write_csv,
)
from bmc.files.spec import _reference, load_spec
from bmc.files.warm import StartSource, first_feedforwards
from bmc.ilc.learner import LearnerState, LearnerStatus
from bmc.ilc.record import TrialErrors
from bmc.ilc.spec import IlcSpec
from bmc.ilc.warm import warm_learner
from bmc.trial import Reference
from bmc.validation import number

__all__ = ["InitReport", "StepReport", "init_session", "session_learner", "step_session"]


# A real robot, trial by trial, through files

_SESSION_SPEC = "spec.toml"
_REFERENCE = "reference.csv"
_ERRORS = "errors.csv"
_LEARNED = "learned.csv"
# Log times are printed to the microsecond; a time base off by more is another time base.
_LOG_TIME_TOLERANCE_S = 1e-6
# One count of a 12-bit encoder (2π/4096 rad, 0.09°), the coarsest in use on arms: a log whose
# every angle stays within it while the reference moves is an arm at rest, not a trial.
_ENCODER_COUNT_RAD = 2 * np.pi / 4096


@dataclass(frozen=True)
class StepReport:
    """What one ``bmc ilc step`` did.

    Parameters
    ----------
    trial : int
        The trial whose log was read.
    errors : TrialErrors
        Its errors.
    status : str
        The learner's status after it (a :class:`bmc.ilc.learner.LearnerStatus`).
    message : str
        Why learning stopped, if it did.
    next_feedforward : pathlib.Path or None
        The feedforward to run next (the learned torque once learning stopped; ``None`` when it
        diverged: there is none to run).
    """

    trial: int
    errors: TrialErrors
    status: str
    message: str
    next_feedforward: Path | None


def _session_meta(spec_hash: str, motion: str, folder: str, start: dict) -> dict:
    # The spec's folder: model files it names are read from there by every step.
    return {
        "kind": "ilc-session",
        "spec_sha256": spec_hash,
        "motion": motion,
        "folder": folder,
        "start": start,
    }


def session_learner(spec: IlcSpec, start: dict):
    """The learner of a session or a run: the spec's, or :func:`bmc.ilc.warm.warm_learner` of it
    after a warm start.

    Parameters
    ----------
    spec : IlcSpec
        The learning spec.
    start : dict
        The ``start`` record (:class:`bmc.files.warm.FirstFeedforward`).

    Returns
    -------
    Learner
    """
    return spec.learner if start.get("kind", "zero") == "zero" else warm_learner(spec.learner)


@dataclass(frozen=True)
class InitReport:
    """What ``bmc ilc init`` wrote.

    Parameters
    ----------
    first_feedforward : pathlib.Path
        The feedforward of trial 0.
    start : dict
        The ``start`` record kept in ``state.json`` (``meta.start``).
    warnings : tuple of str
        Where the motion leaves what the basis set samples (composed all the same).
    """

    first_feedforward: Path
    start: dict
    warnings: tuple[str, ...] = ()


def init_session(
    spec_path: str | os.PathLike,
    state_dir: str | os.PathLike,
    motion: str | None = None,
    *,
    start: StartSource = None,
) -> InitReport:
    """Start learning one motion on a real robot: write the reference and the first feedforward.

    Writes into ``state_dir``: ``spec.toml`` (a copy of the spec), ``reference.csv``
    (``t_s, q1_rad, q2_rad, …, qd1_rad_s, qd2_rad_s, …``, one column per joint),
    ``feedforward_000.csv`` (``t_s, tau1_Nm, tau2_Nm, …, trial``: the first feedforward,
    ``trial`` 0 on every row, which the trial's log echoes) and ``state.json``, whose
    ``meta.start`` records the start.

    Parameters
    ----------
    spec_path : path-like
        The learning spec (:func:`load_spec`).
    state_dir : path-like
        The session folder; must not hold a session already.
    motion : str, optional
        Which motion of the spec; needed when it has more than one.
    start : path-like, ``"guess"`` or None
        The first feedforward (:func:`bmc.files.warm.first_feedforwards`): zero (``None``, the
        default), the composition of the motion from this basis manifest (any motion of the
        basis set's class), or ``"guess"``: eq. (5) with the law's rough constants. A warm start
        learns with ``min_fold`` 1 (:func:`bmc.ilc.warm.warm_learner`).

    Returns
    -------
    InitReport
    """
    spec = load_spec(spec_path)
    m = spec.motion(motion)
    state_dir = Path(state_dir)
    if (state_dir / "state.json").exists():
        raise BmcError(
            f"{state_dir}: already holds an ILC session (state.json); use another --state"
        )
    ref = _reference(spec, m, spec_path)
    (first,) = first_feedforwards(spec, [m], [ref], start, where=spec_path)
    cols = {"t_s": ref.t, **joint_table("q", "rad", ref.q), **joint_table("qd", "rad_s", ref.qd)}
    write_csv(state_dir / _REFERENCE, cols)
    atomic_write(state_dir / _SESSION_SPEC, spec.source)
    state = session_learner(spec, first.record).start(ref.n_samples, first.tau)
    folder = str(Path(spec_path).resolve().parent)
    spec_hash = hashlib.sha256(spec.source.encode()).hexdigest()
    meta = _session_meta(spec_hash, m.name, folder, first.record)
    save_state(state_dir, state, ref.t, meta=meta, prune=False, trial_column=True)
    return InitReport(state_dir / _ff_name(0), first.record, first.warnings)


def _read_log(
    path: Path, ref: Reference, max_error: float, trial: int
) -> tuple[np.ndarray, np.ndarray | None]:
    """Read a measured log strictly against the reference; raise one clear line on any fault."""
    header = read_header(path)
    nj = ref.n_joints
    angles, speeds = joint_columns("q", "rad", nj), joint_columns("qd", "rad_s", nj)
    in_rad = ", ".join(angles)
    ran = f"{_ff_name(trial)}'s trial column"
    if "trial" not in header:
        raise FileFormatError(
            f"{path}: missing column 'trial'; expected trial = {trial} on every row, echoed "
            f"from {ran} (the log of the feedforward it ran)"
        )
    vel = [c for c in speeds if c in header]
    if 0 < len(vel) < nj:
        missing = ", ".join(c for c in speeds if c not in vel)
        raise FileFormatError(
            f"{path}: has {vel[0]} but not {missing}; give every joint's velocity or none"
        )
    if any(c in header for c in joint_columns("q", "deg", nj)):
        raise FileFormatError(f"{path}: angles in degrees (q1_deg); expected {in_rad} in radians")
    cols = read_csv(path, ["t_s", "trial", *angles, *vel])
    logged = cols["trial"]
    if np.any(logged != logged[0]):
        i = int(np.argmax(logged != logged[0]))
        raise FileFormatError(
            f"{path}: trial: expected one trial number on every row ({trial}, from {ran}), got "
            f"{logged[0]:g} and {logged[i]:g} at data row {i + 1}"
        )
    if logged[0] != trial:
        done = logged[0] < trial and logged[0] == int(logged[0]) and logged[0] >= 0
        raise FileFormatError(
            f"{path}: trial: the log of trial {logged[0]:g}, "
            + ("which the session has already taken (a replay); " if done else "")
            + f"expected trial = {trial}, the log of {_ff_name(trial)}"
        )
    t = cols["t_s"]
    n, dt = ref.n_samples, ref.dt
    steps = np.diff(t)
    if t.size >= 2 and np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise FileFormatError(
            f"{path}: t_s must increase strictly; it does not at data row {i + 1} "
            f"(t = {t[i]:.6g} s)"
        )
    if t.size >= 2 and np.any(steps > 1.5 * dt) and abs(np.median(steps) - dt) < 0.01 * dt:
        i = int(np.argmax(steps > 1.5 * dt))
        missing = round(steps[i] / dt) - 1
        raise FileFormatError(
            f"{path}: missing samples: {missing} control period(s) absent after t = {t[i]:.6g} s "
            f"(expected one row every {dt:g} s)"
        )
    if t.size != n:
        raise FileFormatError(
            f"{path}: wrong length: {t.size} rows, expected {n} (t_s = 0 … {ref.duration:.6g} s "
            f"every {dt:g} s, as reference.csv)"
        )
    off = np.abs(t - ref.t)
    if np.max(off) > _LOG_TIME_TOLERANCE_S:
        i = int(np.argmax(off))
        raise FileFormatError(
            f"{path}: time base does not match the reference: t_s = {t[i]:.9g} s at data row "
            f"{i + 1}, reference {ref.t[i]:.9g} s (expected t_s = k·{dt:g} s from 0)"
        )
    q = joint_array(cols, "q", "rad", nj)
    span, ref_span = np.ptp(q, axis=0), np.ptp(ref.q, axis=0)
    # (A count read back from a CSV may be a rounding above one count.)
    still = np.all(span <= _ENCODER_COUNT_RAD * (1 + 1e-9))
    if still and np.max(ref_span) > 10 * _ENCODER_COUNT_RAD:
        seen = ", ".join(f"{a} spans {s:.3g} rad" for a, s in zip(angles, span, strict=True))
        raise FileFormatError(
            f"{path}: the arm did not move: {seen} (within one encoder count, "
            f"{_ENCODER_COUNT_RAD:.3g} rad), the reference {_per_joint(ref_span)} rad; expected "
            f"the log of a trial that ran {_ff_name(trial)}"
        )
    err = np.abs(q - ref.q)
    # Degrees: most angles beyond a turn, or the log far off but near the reference once read
    # as degrees (medians: one wild sample is not a unit).
    if np.max(err) > max_error and (
        np.median(np.abs(q)) > 2 * np.pi
        or np.median(np.abs(np.deg2rad(q) - ref.q)) < np.median(err) / 10
    ):
        raise FileFormatError(
            f"{path}: angles look like degrees (|q| up to {np.max(np.abs(q)):.4g}, reference "
            f"within {np.max(np.abs(ref.q)):.4g} rad); expected {in_rad} in radians"
        )
    if np.max(err) > max_error:
        row, j = np.unravel_index(int(np.argmax(err)), err.shape)
        raise FileFormatError(
            f"{path}: q{j + 1}_rad is {err[row, j]:.3g} rad from the reference at "
            f"t = {t[row]:.6g} s (limit max_error_rad = {max_error:g}); "
            f"is this log from this motion? If it is, --max-error-rad {_accepting(err[row, j]):g} "
            "accepts it (or [learning] max_error_rad in the spec of a new session)"
        )
    qd = joint_array(cols, "qd", "rad_s", nj) if vel else None
    # One turn per control period: an encoder-counted velocity beyond it is not a measurement.
    top = 2 * np.pi / ref.dt
    if qd is not None and np.max(np.abs(qd)) > top:
        row, j = np.unravel_index(int(np.argmax(np.abs(qd))), qd.shape)
        raise FileFormatError(
            f"{path}: {speeds[j]} = {qd[row, j]:.4g} at data row {row + 1} (t = {t[row]:.6g} s); "
            f"expected a measured velocity within one turn per control period, {top:.4g} rad/s"
        )
    return q, qd


def _accepting(error: float) -> float:
    """The round limit, two significant digits, that accepts an angle error (rad)."""
    step = 10.0 ** (math.floor(math.log10(error)) - 1)
    value = round(math.ceil(error / step) * step, 12)
    return value if value >= error else value + step


def _per_joint(values) -> str:
    return ", ".join(f"{v:.3g}" for v in values)


def _errors_csv(path: Path, record: Sequence[TrialErrors]) -> None:
    cols = {"trial": np.array([r.trial for r in record], dtype=int),
            "gain": np.array([r.gain for r in record])}  # fmt: skip
    for name, unit in (
        ("q_rms", "rad"),
        ("q_max", "rad"),
        ("qd_rms", "rad_s"),
        ("qd_max", "rad_s"),
    ):
        stem, kind = name.split("_")
        cols.update(joint_table(stem, f"{kind}_{unit}", [getattr(r, name) for r in record]))
    write_csv(path, cols)


def step_session(
    state_dir: str | os.PathLike,
    log_path: str | os.PathLike,
    *,
    max_error_rad: float | None = None,
) -> StepReport:
    """Take one trial's measured log; write the next feedforward and append to the error record.

    The log is a CSV with ``t_s, q1_rad, q2_rad, …`` and optionally ``qd1_rad_s, qd2_rad_s, …``
    (one column per joint), one row per control instant of ``reference.csv``. It is checked
    before anything is written: a missing sample, a wrong length, a non-finite value, a time base
    other than the reference's, angles that look like degrees or are far from the reference each
    raise one clear error and leave the state untouched. The law, the limits and the back-off are
    the simulated learner's: a next feedforward above the torque limit is refused (not written)
    and the learner backs off.

    Parameters
    ----------
    state_dir : path-like
        A folder made by :func:`init_session`.
    log_path : path-like
        The measured log of the trial that ran the current feedforward.
    max_error_rad : float, optional
        The largest angle error a log may have, rad, > 0, for this log only; the spec's
        ``[learning] max_error_rad`` by default. A log refused as too far from the reference
        names the value that would accept it.

    Returns
    -------
    StepReport
    """
    state_dir = Path(state_dir)
    spec_file = state_dir / _SESSION_SPEC
    if not spec_file.exists():
        raise BmcError(
            f"{state_dir}: not an ILC session (no {_SESSION_SPEC}); run `bmc ilc init` first"
        )
    saved = _saved_meta(state_dir)
    # Sessions begun before specs named model files have no folder: the copy's own is as good.
    folder = saved.get("folder", str(state_dir.resolve()))
    spec = load_spec(spec_file, folder if isinstance(folder, str) else None)
    # The reference is rebuilt from the session's copy of the spec exactly as init wrote it.
    m = spec.motion(saved.get("motion"))
    ref = spec.reference(m)
    state, meta = load_state(state_dir, ref.t, ref.n_joints)
    spec_hash = hashlib.sha256(spec.source.encode()).hexdigest()
    # Sessions begun before warm starts have no start record: they started from zero.
    start = meta.get("start", {"kind": "zero"})
    start = start if isinstance(start, dict) else {}
    expected = _session_meta(spec_hash, m.name, folder, start)
    if {**meta, "folder": folder, "start": start} != expected:
        raise BmcError(f"{state_dir}: {_SESSION_SPEC} does not match the session's state")
    # A step killed after state.json was written left these behind it: write them again.
    _write_outputs(state_dir, state, ref.t, only_missing=True)
    if state.status == LearnerStatus.DIVERGED:
        raise BmcError(
            f"{state_dir}: learning has stopped as diverged ({state.message}); no learned "
            "feedforward; start a new session with other settings"
        )
    if state.status != LearnerStatus.RUNNING:
        raise BmcError(
            f"{state_dir}: learning has stopped ({state.message}); the learned feedforward is "
            f"{state_dir / _LEARNED}"
        )
    learner = session_learner(spec, start)
    limit = learner.settings.max_error_rad
    if max_error_rad is not None:
        limit = number("max_error_rad", max_error_rad, low=0.0, low_open=True, unit="rad")
    q, qd = _read_log(Path(log_path), ref, limit, state.trial)
    new = learner.advance(state, ref, q, qd)
    save_state(state_dir, new, ref.t, meta=meta, prune=False, trial_column=True)
    _write_outputs(state_dir, new, ref.t)
    nxt = state_dir / _ff_name(new.trial)
    if new.status == LearnerStatus.DIVERGED:
        nxt = None
    elif new.status != LearnerStatus.RUNNING:
        nxt = state_dir / _LEARNED
    return StepReport(state.trial, new.record[-1], new.status, new.message, nxt)


def _write_outputs(
    state_dir: Path, state: LearnerState, t: np.ndarray, *, only_missing: bool = False
) -> None:
    """Write what follows from the state: ``errors.csv`` and, once learning has stopped other
    than as diverged, ``learned.csv`` (after ``state.json``: a learned file means it stopped)."""
    errors = state_dir / _ERRORS
    if state.record and not (only_missing and _rows_in(errors) == len(state.record)):
        _errors_csv(errors, state.record)
    stopped = state.status not in (LearnerStatus.RUNNING, LearnerStatus.DIVERGED)
    if stopped and not (only_missing and (state_dir / _LEARNED).exists()):
        _write_torque(state_dir / _LEARNED, t, state.best_tau)


def _rows_in(path: Path) -> int:
    """Data rows of a CSV bmc wrote (-1 when it is missing)."""
    try:
        return path.read_text(encoding="utf-8").count("\n") - 1
    except (OSError, UnicodeDecodeError):
        return -1


def _saved_meta(folder: Path) -> dict:
    """The ``meta`` of a saved state, read before the state itself (which needs the time base)."""
    doc = _load_json(folder / "state.json")
    meta = doc.get("meta") if isinstance(doc, dict) else None
    return meta if isinstance(meta, dict) else {}
