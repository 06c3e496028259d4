"""The learner: a pure state machine from one finished trial to the next feedforward."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import StrEnum

import numpy as np

from bmc.errors import BmcError
from bmc.ilc.laws import (
    LearningLaw,
    _check_type,
    measured_velocity,
)
from bmc.ilc.record import BACKOFF, TrialErrors
from bmc.trial import Reference
from bmc.validation import integer, number, per_joint, set_fields

__all__ = ["Learner", "LearnerSettings", "LearnerState", "LearnerStatus", "LearningResult"]


class LearnerStatus(StrEnum):
    """What the learner is doing: still learning, or why it stopped (its value is the file's)."""

    RUNNING = "running"
    CONVERGED = "converged"
    BUDGET = "budget"
    DIVERGED = "diverged"


# The learner


@dataclass(frozen=True)
class LearnerSettings:
    """How the learner runs, stops and backs off.

    Parameters
    ----------
    max_trials : int
        Trial budget, >= 1 (re-tests after a back-off count).
    gain : float
        Initial learning gain ``γ``, > 0.
    rel_tol : float
        Convergence: learning stops when the best score (:attr:`TrialErrors.score`) improved by
        less than this fraction over the last ``patience`` trials. >= 0.
    patience : int
        Trials over which the improvement is measured, >= 1.
    growth : float
        Divergence: a trial whose score exceeds ``growth`` times the best so far counts as error
        growth and backs off, > 1. Default 2: a diverging law grows by factors within a few trials;
        with noise and drift the score bounces by up to this much at gain 1 and less once backed
        off.
    backoff : float
        Factor on ``γ`` at each back-off, in (0, 1).
    max_backoffs : int
        Back-offs allowed, >= 0. One more stops learning: as diverged when the best trial is less
        than ``min_fold`` times better than the first, otherwise as converged at its noise floor
        (with noise, a high gain makes the error bounce; each back-off halves that).
    min_fold : float
        See ``max_backoffs``, >= 1. Learning that stalls (see ``rel_tol``) before its best trial is
        ``min_fold`` times better than the first has diverged too.
    torque_limit : array_like, shape (n_joints,) or None
        Largest ``|τ|`` per joint, N·m; a next feedforward above it is refused (not used, not
        written) and counts as error growth. ``None`` for none.
    max_error_rad : float
        A real robot's log whose angle error exceeds this anywhere is refused, rad, > 0. Default
        1.5 rad: the first trial with zero feedforward under the paper's gains lags by about 1 rad.
    """

    max_trials: int = 40
    gain: float = 1.0
    rel_tol: float = 0.01
    patience: int = 10
    growth: float = 2.0
    backoff: float = 0.5
    max_backoffs: int = 3
    min_fold: float = 2.0
    torque_limit: np.ndarray | None = None
    max_error_rad: float = 1.5

    def __post_init__(self) -> None:
        s = "LearnerSettings"
        set_fields(self, max_trials=integer(f"{s}.max_trials", self.max_trials, low=1))
        set_fields(self, gain=number(f"{s}.gain", self.gain, low=0.0, low_open=True))
        set_fields(self, rel_tol=number(f"{s}.rel_tol", self.rel_tol, low=0.0))
        set_fields(self, patience=integer(f"{s}.patience", self.patience, low=1))
        set_fields(self, growth=number(f"{s}.growth", self.growth, low=1.0, low_open=True))
        set_fields(
            self, backoff=number(f"{s}.backoff", self.backoff, low=0.0, high=1.0, low_open=True)
        )
        if self.backoff == 1.0:
            raise BmcError(f"{s}.backoff: expected a number in (0, 1), got 1.0")
        set_fields(self, max_backoffs=integer(f"{s}.max_backoffs", self.max_backoffs, low=0))
        set_fields(self, min_fold=number(f"{s}.min_fold", self.min_fold, low=1.0))
        if self.torque_limit is not None:
            limit = per_joint(f"{s}.torque_limit", self.torque_limit)
            set_fields(self, torque_limit=limit)
        set_fields(
            self,
            max_error_rad=number(f"{s}.max_error_rad", self.max_error_rad, low=0.0, low_open=True),
        )


@dataclass(frozen=True, eq=False)
class LearnerState:
    """The learner between two trials: what to run next and what it has learned so far.

    Parameters
    ----------
    trial : int
        Index of the next trial (= trials run so far), >= 0.
    tau : numpy.ndarray, shape (N, n_joints)
        Feedforward of the next trial, N·m (the best torque once learning has stopped).
    gain : float
        Learning gain ``γ`` in force.
    backoffs : int
        Back-offs so far.
    status : str
        A :class:`LearnerStatus` (or its value).
    message : str
        Why learning stopped (empty while running).
    best_trial : int or None
        Trial with the lowest score so far.
    best_tau : numpy.ndarray, shape (N, n_joints), or None
        Its feedforward, N·m.
    record : tuple of TrialErrors
        The errors of every trial run, in order.
    """

    trial: int
    tau: np.ndarray
    gain: float
    backoffs: int = 0
    status: LearnerStatus = LearnerStatus.RUNNING
    message: str = ""
    best_trial: int | None = None
    best_tau: np.ndarray | None = None
    record: tuple[TrialErrors, ...] = ()

    def __post_init__(self) -> None:
        s = "LearnerState"
        set_fields(self, trial=integer(f"{s}.trial", self.trial, low=0))
        tau = np.array(self.tau, dtype=float)
        if tau.ndim != 2 or tau.shape[1] < 1 or not np.all(np.isfinite(tau)):
            raise BmcError(
                f"{s}.tau: expected finite values of shape (N, n_joints), got {tau.shape}"
            )
        tau.setflags(write=False)
        set_fields(self, tau=tau)
        set_fields(self, gain=number(f"{s}.gain", self.gain, low=0.0, low_open=True))
        set_fields(self, backoffs=integer(f"{s}.backoffs", self.backoffs, low=0))
        try:
            set_fields(self, status=LearnerStatus(self.status))
        except ValueError:
            names = ", ".join(LearnerStatus)
            raise BmcError(f"{s}.status: expected one of {names}, got {self.status!r}") from None
        if (self.best_trial is None) != (self.best_tau is None):
            raise BmcError(f"{s}.best_tau: expected it exactly when best_trial is given")
        if self.best_tau is not None:
            set_fields(self, best_trial=integer(f"{s}.best_trial", self.best_trial, low=0))
            best = np.array(self.best_tau, dtype=float)
            if best.shape != tau.shape or not np.all(np.isfinite(best)):
                raise BmcError(f"{s}.best_tau: expected finite values of shape {tau.shape}")
            best.setflags(write=False)
            set_fields(self, best_tau=best)
        record = tuple(self.record)
        if any(not isinstance(r, TrialErrors) for r in record) or len(record) != self.trial:
            raise BmcError(f"{s}.record: expected {self.trial} TrialErrors, one per trial run")
        set_fields(self, record=record)

    @property
    def best_score(self) -> float:
        """Score of the best trial so far (``inf`` before the first), rad/s.

        Returns
        -------
        float
        """
        if self.best_trial is None:
            return math.inf
        return self.record[self.best_trial].score


@dataclass(frozen=True, eq=False)
class LearningResult:
    """What learning one motion produced, in the style of ``scipy.integrate.solve_ivp``'s result.

    Parameters
    ----------
    success : bool
        ``True`` unless learning diverged (stopped on convergence or on the trial budget).
    status : str
        Why learning stopped (not :attr:`LearnerStatus.RUNNING`).
    message : str
        Why learning stopped.
    tau : numpy.ndarray, shape (N, n_joints)
        The best feedforward tested (never one from a diverged trial), N·m.
    best_trial : int
        The trial that tested ``tau``.
    trials : int
        Trials run.
    record : tuple of TrialErrors
        Errors of every trial.
    gain : float
        Learning gain at the end.
    backoffs : int
        Back-offs made.
    """

    success: bool
    status: str
    message: str
    tau: np.ndarray
    best_trial: int
    trials: int
    record: tuple[TrialErrors, ...]
    gain: float
    backoffs: int

    @classmethod
    def from_state(cls, state: LearnerState) -> LearningResult:
        """The result of a stopped learner.

        Parameters
        ----------
        state : LearnerState
            A state whose status is not ``"running"``.

        Returns
        -------
        LearningResult
        """
        if state.status is LearnerStatus.RUNNING or state.best_tau is None:
            raise BmcError("LearningResult: expected a stopped learner state, got a running one")
        return cls(
            success=state.status is not LearnerStatus.DIVERGED,
            status=state.status,
            message=state.message,
            tau=state.best_tau,
            best_trial=int(state.best_trial),
            trials=state.trial,
            record=state.record,
            gain=state.gain,
            backoffs=state.backoffs,
        )

    @property
    def fold(self) -> float:
        """First trial's score over the best trial's: the error reduction learning achieved.

        Returns
        -------
        float
        """
        return self.record[0].score / self.record[self.best_trial].score


@dataclass(frozen=True, eq=False)
class Learner:
    """The learning state machine: one law, one set of settings, no I/O.

    Parameters
    ----------
    law : NaiveLaw, ArimotoLaw or InverseModelLaw
        The update law.
    settings : LearnerSettings
        Budget, convergence, divergence and torque limit.
    """

    law: LearningLaw
    settings: LearnerSettings = field(default_factory=LearnerSettings)

    def __post_init__(self) -> None:
        _check_type("Learner", "law", self.law, LearningLaw)
        _check_type("Learner", "settings", self.settings, LearnerSettings)
        limit = self.settings.torque_limit
        if limit is not None and limit.size != self.law.n_joints:
            raise BmcError(
                f"Learner.settings.torque_limit: expected {self.law.n_joints} values (the law's "
                f"joints), got {limit.size}"
            )

    @property
    def n_joints(self) -> int:
        """Number of joints learned for, the law's."""
        return self.law.n_joints

    def start(self, n_samples: int, tau0=None) -> LearnerState:
        """The state before the first trial.

        Parameters
        ----------
        n_samples : int
            Control instants ``N`` of the reference.
        tau0 : array_like, shape (N, n_joints), optional
            First feedforward, N·m; zero by default.

        Returns
        -------
        LearnerState
        """
        n = integer("Learner.start.n_samples", n_samples, low=2)
        nj = self.n_joints
        tau = np.zeros((n, nj)) if tau0 is None else np.array(tau0, dtype=float)
        if tau.shape != (n, nj):
            raise BmcError(f"Learner.start: tau0: expected shape ({n}, {nj}), got {tau.shape}")
        self._check_limit(tau, "tau0")
        return LearnerState(trial=0, tau=tau, gain=self.settings.gain)

    def _check_limit(self, tau: np.ndarray, what: str) -> str:
        limit = self.settings.torque_limit
        if limit is None:
            return ""
        excess = np.abs(tau) - limit
        if np.max(excess) > 0:
            row, joint = np.unravel_index(int(np.argmax(excess)), excess.shape)
            text = (
                f"{what} |tau{joint + 1}| = {abs(tau[row, joint]):.4g} N·m at sample {row} exceeds "
                f"the limit {limit[joint]:g} N·m"
            )
            if what == "tau0":
                raise BmcError(f"Learner.start: {text}")
            return text
        return ""

    def advance(
        self, state: LearnerState, reference: Reference, q, qd=None, *, q_true=None, qd_true=None
    ) -> LearnerState:
        """Take one finished trial's measurements; decide the next feedforward or stop.

        Parameters
        ----------
        state : LearnerState
            The state whose ``tau`` the trial ran.
        reference : Reference
            The reference.
        q : array_like, shape (N, n_joints)
            Measured angles, rad.
        qd : array_like, shape (N, n_joints), optional
            Measured velocities, rad/s; differentiated from ``q`` when absent.
        q_true, qd_true : array_like, shape (N, n_joints), optional
            True state of a simulated plant, for the record only.

        Returns
        -------
        LearnerState
            The next state: the next feedforward, or ``status`` other than ``"running"`` and
            ``tau`` the best torque tested.

        Raises
        ------
        BmcError
            If learning has already stopped or a shape does not match the reference.
        """
        if state.status is not LearnerStatus.RUNNING:
            raise BmcError(
                f"Learner.advance: learning has stopped ({state.status}: {state.message})"
            )
        n = reference.n_samples
        if state.tau.shape[0] != n:
            raise BmcError(
                f"Learner.advance: the state's torque has {state.tau.shape[0]} samples, "
                f"the reference {n}"
            )
        q = np.asarray(q, dtype=float)
        qd = measured_velocity(q, reference.dt) if qd is None else np.asarray(qd, dtype=float)
        nj = self.n_joints
        if q.shape != (n, nj) or qd.shape != (n, nj):
            raise BmcError(
                f"Learner.advance: expected q, qd of shape ({n}, {nj}), got {q.shape}, {qd.shape}"
            )
        s = self.settings
        errors = TrialErrors.measure(
            state.trial, state.gain, reference, q, qd, q_true=q_true, qd_true=qd_true
        )
        record = (*state.record, errors)
        best_trial, best_tau = state.best_trial, state.best_tau
        if errors.score < state.best_score:
            best_trial, best_tau = state.trial, state.tau
        best_score = record[best_trial].score
        trial, gain, backoffs = state.trial + 1, state.gain, state.backoffs
        status, message, event = LearnerStatus.RUNNING, "", ""
        tau_next = best_tau
        if errors.score > s.growth * best_score:
            event = f"error grew to {errors.score / best_score:.3g}x the best (trial {best_trial})"
        else:
            tau_next = self.law.update(state.tau, reference, q, qd, gain=gain)
            if not np.all(np.isfinite(tau_next)):
                event = "the next feedforward is not finite"
            else:
                event = self._check_limit(tau_next, "the next feedforward")
                if event:
                    event += "; refused"
        if event:
            backoffs += 1
            tau_next = best_tau
            if backoffs > s.max_backoffs:
                # Spent back-offs mean divergence only if learning never got well below where it
                # started; otherwise the error is bouncing on its noise floor and the best stands.
                fold = record[0].score / best_score
                if fold < s.min_fold:
                    status = LearnerStatus.DIVERGED
                    message = (
                        f"diverged: {event} after {s.max_backoffs} back-offs; the best trial "
                        f"({best_trial}) is only {fold:.3g}x better than the first"
                    )
                else:
                    status = LearnerStatus.CONVERGED
                    message = (
                        f"converged at the noise floor: {event} after {s.max_backoffs} "
                        f"back-offs; best RMS velocity error {best_score:.3g} rad/s (trial "
                        f"{best_trial}, {fold:.3g}-fold)"
                    )
                event = f"stop: {event}"
            else:
                gain *= s.backoff
                event = f"{BACKOFF}: {event}; gain {gain:.4g}, restart from trial {best_trial}"
        elif trial > s.patience:
            bests = np.minimum.accumulate([r.score for r in record])
            old = bests[-1 - s.patience]
            if old - bests[-1] < s.rel_tol * old:
                fold = record[0].score / best_score
                if fold < s.min_fold:
                    # Stalled without ever learning: a law that makes things worse, slowly.
                    status = LearnerStatus.DIVERGED
                    message = (
                        f"diverged: after {trial} trials no trial is {s.min_fold:g}x better than "
                        f"the first (best {fold:.3g}x, trial {best_trial}); the last is "
                        f"{errors.score / best_score:.3g}x worse than the best"
                    )
                    event = "stop: diverged"
                else:
                    status = LearnerStatus.CONVERGED
                    message = (
                        f"converged: the best RMS velocity error {bests[-1]:.3g} rad/s improved "
                        f"by less than {s.rel_tol:g} of itself over {s.patience} trials"
                    )
                    event = "stop: converged"
        if status is LearnerStatus.RUNNING and trial >= s.max_trials:
            status = LearnerStatus.BUDGET
            message = (
                f"trial budget of {s.max_trials} reached; "
                f"best RMS velocity error {best_score:.3g} rad/s"
            )
            event = (event + "; " if event else "") + "stop: budget"
        if status is not LearnerStatus.RUNNING:
            tau_next = best_tau
        # Most trials have no event: their record stands as measured (no second validation).
        record = (*state.record, replace(errors, event=event) if event else errors)
        return LearnerState(
            trial=trial,
            tau=tau_next,
            gain=gain,
            backoffs=backoffs,
            status=status,
            message=message,
            best_trial=best_trial,
            best_tau=best_tau,
            record=record,
        )
