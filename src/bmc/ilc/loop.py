"""Learning on a simulated plant, trial by trial, and evaluating a fixed feedforward.

The loop knows nothing of files: a run that must survive being killed passes a
:class:`Checkpoint` (:class:`bmc.files.checkpoint.StateFolder` keeps one in a folder).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, TextIO

from bmc.control import HybridController
from bmc.ilc.learner import Learner, LearnerState, LearnerStatus, LearningResult
from bmc.ilc.record import TrialErrors
from bmc.progress import progress_bar
from bmc.trial import Plant, Reference

__all__ = ["Checkpoint", "evaluate", "learn"]


class Checkpoint(Protocol):
    """Where a learning run keeps its state after every finished trial."""

    def load(self) -> LearnerState | None:
        """The saved state to resume from, or ``None`` when there is none.

        Returns
        -------
        LearnerState or None
        """

    def save(self, state: LearnerState) -> None:
        """Keep ``state`` so that a run killed after this call resumes from it.

        Parameters
        ----------
        state : LearnerState
            The state after a finished trial (or the first state).
        """


def learn(
    plant: Plant,
    reference: Reference,
    learner: Learner,
    controller: HybridController,
    *,
    checkpoint: Checkpoint | None = None,
    progress: TextIO | None = None,
    label: str = "ilc",
    tau0=None,
) -> LearningResult:
    """Learn the feedforward of one reference on a simulated plant, trial by trial.

    Each trial runs :meth:`Plant.run_trial` with the trial index as the noise key, then
    :meth:`Learner.advance` on the *measured* angles and velocities (the true ones go to the record
    only). With a ``checkpoint`` the state is saved after every trial and a run resumes from the
    saved state; since the plant's noise is keyed by (seed, trial) and the saved torques are exact,
    the result equals an uninterrupted run's.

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
    checkpoint : Checkpoint, optional
        Where the state is kept; resumed from when it holds one.
    progress : text stream, optional
        Where the progress bar (on a terminal) and the closing line go (``sys.stderr`` from the
        command line); none by default.
    label : str
        Progress bar label.
    tau0 : array_like, shape (N, n_joints), optional
        The first trial's feedforward, N·m (a warm start: a composition from a basis set, or a
        guess of eq. 5); zero by default. Ignored when resuming from a checkpoint, whose state
        already holds the torque it started from.

    Returns
    -------
    LearningResult

    Raises
    ------
    BmcError
        If the checkpoint refuses its saved state, or a trial fails.
    """
    state = checkpoint.load() if checkpoint is not None else None
    if state is None:
        state = learner.start(reference.n_samples, tau0)
        if checkpoint is not None:
            checkpoint.save(state)
    total = learner.settings.max_trials
    with progress_bar(progress, total=total, label=label, unit="trial", initial=state.trial) as bar:
        while state.status is LearnerStatus.RUNNING:
            log = plant.run_trial(reference, state.tau, controller, trial=state.trial)
            state = learner.advance(
                state, reference, log.q, log.qd, q_true=log.q_true, qd_true=log.qd_true
            )
            if checkpoint is not None:
                checkpoint.save(state)
            last = state.record[-1]
            bar.set_postfix_str(
                f"vel err {last.score:.2e} rad/s" + (" (back-off)" if last.backed_off else "")
            )
            bar.update(state.trial - bar.n)
    result = LearningResult.from_state(state)
    if progress is not None:
        progress.write(
            f"{label}: {result.message} ({result.trials} trials, {result.fold:.3g}-fold)\n"
        )
        progress.flush()
    return result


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
            TrialErrors.measure(
                int(k), 1.0, reference, log.q, log.qd, q_true=log.q_true, qd_true=log.qd_true
            )
        )
    return out
