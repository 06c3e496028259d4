"""Learning on a simulated plant, trial by trial, and evaluating a fixed feedforward."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TextIO

from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.files.checkpoint import (
    load_state,
    save_state,
)
from bmc.ilc.learner import Learner, LearnerState, LearningResult
from bmc.ilc.record import TrialErrors
from bmc.trial import Plant, Reference

__all__ = ["evaluate", "learn"]


# Simulated learning


class _ProgressBar:
    """A one-line textual progress bar on a stream (stderr): trials done of the budget."""

    def __init__(self, label: str, total: int, stream: TextIO | None, width: int = 30) -> None:
        self.label, self.total, self.stream, self.width = label, total, stream, width

    def show(self, done: int, score: float, note: str = "") -> None:
        if self.stream is None:
            return
        tty = getattr(self.stream, "isatty", lambda: False)()
        # A log file gets a line every tenth of the budget instead of a redrawn bar.
        if not tty and done % max(1, self.total // 10) and not note:
            return
        filled = round(self.width * min(done, self.total) / self.total)
        bar = "#" * filled + "." * (self.width - filled)
        line = f"{self.label} [{bar}] trial {done}/{self.total} vel err {score:.2e} rad/s {note}"
        self.stream.write(f"\r{line}" if tty else f"{line}\n")
        self.stream.flush()

    def close(self, text: str) -> None:
        if self.stream is not None:
            tty = getattr(self.stream, "isatty", lambda: False)()
            self.stream.write(f"{chr(13) if tty else ''}{self.label}: {text}\n")
            self.stream.flush()


def learn(
    plant: Plant,
    reference: Reference,
    learner: Learner,
    controller: HybridController,
    checkpoint: str | os.PathLike | None = None,
    meta: dict | None = None,
    progress: TextIO | None = None,
    label: str = "ilc",
    on_checkpoint: Callable[[LearnerState], None] | None = None,
) -> LearningResult:
    """Learn the feedforward of one reference on a simulated plant, trial by trial.

    Each trial runs :meth:`Plant.run_trial` with the trial index as the noise key, then
    :meth:`Learner.advance` on the *measured* angles and velocities (the true ones go to the record
    only). With ``checkpoint`` the state is saved after every trial, and a run started on a folder
    that holds a state resumes from its last finished trial; since the plant's noise is keyed by
    (seed, trial) and the saved torques are exact, the result equals an uninterrupted run's.

    Parameters
    ----------
    plant : Plant
        The simulated plant.
    reference : Reference
        The reference ``q_r, q̇_r`` at the control instants.
    learner : Learner
        Law and settings.
    controller : HybridController
        The controller of eq. (2) the trials run.
    checkpoint : path-like, optional
        State folder; resumed from when it holds a state.
    meta : dict, optional
        What the run was made from (plant, seed, spec); a checkpoint made from other ``meta`` is
        refused.
    progress : text stream, optional
        Where the progress bar goes (``sys.stderr`` from the command line); none by default.
    label : str
        Progress bar label.
    on_checkpoint : callable, optional
        Called with each state after it is saved (a hook for tests and schedulers).

    Returns
    -------
    LearningResult

    Raises
    ------
    BmcError
        If a checkpoint's ``meta`` differs from ``meta``, or a trial fails.
    """
    meta = dict(meta or {})
    state = None
    if checkpoint is not None and (Path(checkpoint) / "state.json").exists():
        state, saved = load_state(checkpoint, reference.t, reference.n_joints)
        if saved != json.loads(json.dumps(meta)):
            raise BmcError(
                f"{checkpoint}: the checkpoint was made with other settings "
                f"({_diff(saved, meta)}); remove it or use another output folder"
            )
    if state is None:
        state = learner.start(reference.n_samples)
        if checkpoint is not None:
            save_state(checkpoint, state, reference.t, meta)
    bar = _ProgressBar(label, learner.settings.max_trials, progress)
    while state.status == "running":
        log = plant.run_trial(reference, state.tau, controller, trial=state.trial)
        state = learner.advance(state, reference, log.q, log.qd, log.q_true, log.qd_true)
        if checkpoint is not None:
            save_state(checkpoint, state, reference.t, meta)
            if on_checkpoint is not None:
                on_checkpoint(state)
        bar.show(
            state.trial,
            state.record[-1].score,
            "(back-off)" if "back off" in state.record[-1].event else "",
        )
    result = LearningResult.from_state(state)
    bar.close(f"{result.message} ({result.trials} trials, {result.fold:.3g}-fold)")
    return result


def _diff(saved: dict, meta: dict) -> str:
    keys = sorted(set(saved) | set(meta))
    for k in keys:
        if saved.get(k) != meta.get(k):
            return f"{k}: saved {saved.get(k)!r:.60}, now {meta.get(k)!r:.60}"
    return "none"  # pragma: no cover


def evaluate(
    plant: Plant,
    reference: Reference,
    tau,
    controller: HybridController,
    trials: Sequence[int],
) -> list[TrialErrors]:
    """Run a fixed feedforward for some trials and record their errors (no learning).

    Parameters
    ----------
    plant : Plant
        The plant.
    reference : Reference
        The reference.
    tau : array_like, shape (N, n_joints)
        The feedforward, N·m (a learned one, or the plant's ``oracle``).
    controller : HybridController
        The controller of eq. (2).
    trials : sequence of int
        Trial indices (noise and drift keys).

    Returns
    -------
    list of TrialErrors
        One per trial, with ``gain`` 1.
    """
    out = []
    for k in trials:
        log = plant.run_trial(reference, tau, controller, trial=int(k))
        out.append(
            TrialErrors.measure(int(k), 1.0, reference, log.q, log.qd, log.q_true, log.qd_true)
        )
    return out
