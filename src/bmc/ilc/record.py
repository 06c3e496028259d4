"""One trial's errors: RMS and peak of angle and velocity errors, the score the learner uses."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from bmc.errors import BmcError, FileFormatError
from bmc.numerics.compiled import njit
from bmc.trial import Reference
from bmc.validation import integer, number, set_fields

__all__ = ["BACKOFF", "TrialErrors"]

#: How a back-off's event begins (the learner writes it; plots and progress bars read it).
BACKOFF = "back off"


# Error record


@njit(cache=True)
def _rms_and_peak(signals, refs):  # pragma: no cover - compiled
    """RMS and largest absolute value over time of ``signals - refs``, shape (K, N, n)."""
    k, n, m = signals.shape
    rms = np.zeros((k, m))
    peak = np.zeros((k, m))
    for a in range(k):
        for j in range(m):
            acc = 0.0
            top = 0.0
            for i in range(n):
                e = signals[a, i, j] - refs[a, i, j]
                acc += e * e
                top = max(top, abs(e))
            rms[a, j] = np.sqrt(acc / n)
            peak[a, j] = top
    return rms, peak


@dataclass(frozen=True)
class TrialErrors:
    """The tracking errors of one trial, per joint: RMS and maximum of ``Δq`` and ``Δq̇``.

    Parameters
    ----------
    trial : int
        Trial index, >= 0.
    gain : float
        Learning gain ``γ`` in force when the trial's feedforward was made.
    q_rms, q_max : tuple of float, length n_joints
        RMS and largest ``|Δq|`` of the *measured* angles, rad.
    qd_rms, qd_max : tuple of float, length n_joints
        RMS and largest ``|Δq̇|`` of the measured velocities, rad/s.
    q_true_rms, q_true_max, qd_true_rms, qd_true_max : tuple of float or None
        The same for the true state, where a simulated plant provides it.
    event : str
        What the learner did after this trial when it was not a plain update (a back-off, a stop).
        A back-off's event begins with :data:`BACKOFF`.
    """

    trial: int
    gain: float
    q_rms: tuple[float, ...]
    q_max: tuple[float, ...]
    qd_rms: tuple[float, ...]
    qd_max: tuple[float, ...]
    q_true_rms: tuple[float, ...] | None = None
    q_true_max: tuple[float, ...] | None = None
    qd_true_rms: tuple[float, ...] | None = None
    qd_true_max: tuple[float, ...] | None = None
    event: str = ""

    _ARRAYS = ("q_rms", "q_max", "qd_rms", "qd_max")
    _TRUE = ("q_true_rms", "q_true_max", "qd_true_rms", "qd_true_max")

    def __post_init__(self) -> None:
        set_fields(self, trial=integer("TrialErrors.trial", self.trial, low=0))
        set_fields(self, gain=number("TrialErrors.gain", self.gain, low=0.0, low_open=True))
        for name in self._ARRAYS + self._TRUE:
            value = getattr(self, name)
            if value is None and name in self._TRUE:
                continue
            # Plain floats, not arrays: a record is made (and checked) every trial.
            try:
                values = tuple(float(v) for v in value)
            except (TypeError, ValueError):
                values = ()
            if not values or not all(math.isfinite(v) and v >= 0 for v in values):
                raise BmcError(
                    f"TrialErrors.{name}: expected finite values >= 0, one per joint, got {value!r}"
                )
            object.__setattr__(self, name, values)
        if not isinstance(self.event, str):
            raise BmcError(f"TrialErrors.event: expected a string, got {self.event!r}")

    @property
    def backed_off(self) -> bool:
        """Whether the learner backed off its gain after this trial.

        Returns
        -------
        bool
        """
        return self.event.startswith(BACKOFF)

    @classmethod
    def measure(
        cls, trial: int, gain: float, reference: Reference, q, qd, *, q_true=None, qd_true=None
    ) -> TrialErrors:
        """The errors of one trial against the reference.

        Parameters
        ----------
        trial : int
            Trial index.
        gain : float
            Learning gain in force.
        reference : Reference
            The reference ``q_r, q̇_r``.
        q, qd : array_like, shape (N, n_joints)
            Measured angles (rad) and velocities (rad/s).
        q_true, qd_true : array_like, shape (N, n_joints), optional
            True angles and velocities of a simulated plant.

        Returns
        -------
        TrialErrors
        """
        signals = [q, qd] + (
            [q_true, qd_true] if q_true is not None and qd_true is not None else []
        )
        refs = (reference.q, reference.qd) * 2
        # Compiled: the record is made every trial.
        rms, peak = _rms_and_peak(
            np.stack([np.asarray(x, dtype=float) for x in signals]),
            np.stack(refs[: len(signals)]),
        )
        true = {}
        if len(signals) == 4:
            true = {
                "q_true_rms": rms[2],
                "q_true_max": peak[2],
                "qd_true_rms": rms[3],
                "qd_true_max": peak[3],
            }
        return cls(trial, gain, rms[0], peak[0], rms[1], peak[1], **true)

    @functools.cached_property
    def score(self) -> float:
        """The learner's figure of merit: ``‖qd_rms‖₂``, the RMS velocity error over both joints.

        Computed once: the learner reads every trial's score after each trial.

        Returns
        -------
        float
            rad/s.
        """
        return float(np.hypot.reduce(self.qd_rms))

    def to_dict(self) -> dict:
        """A JSON-ready dictionary (floats written exactly: ``json`` uses ``repr``).

        Returns
        -------
        dict
        """
        out = {"trial": self.trial, "gain": self.gain}
        for name in self._ARRAYS + self._TRUE:
            value = getattr(self, name)
            if value is not None:
                out[name] = list(value)
        out["event"] = self.event
        return out

    @classmethod
    def from_dict(cls, data: dict, where: str = "record") -> TrialErrors:
        """Rebuild from :meth:`to_dict`'s output.

        Parameters
        ----------
        data : dict
            As written by :meth:`to_dict`.
        where : str
            Where the data came from, for the message.

        Returns
        -------
        TrialErrors

        Raises
        ------
        FileFormatError
            If a key is missing, unknown or holds a bad value.
        """
        names = {"trial", "gain", "event", *cls._ARRAYS, *cls._TRUE}
        if not isinstance(data, dict) or set(data) - names:
            extra = sorted(set(data) - names) if isinstance(data, dict) else ["(not a table)"]
            raise FileFormatError(f"{where}: unknown key '{extra[0]}'")
        try:
            return cls(**data)
        except (TypeError, BmcError) as exc:
            raise FileFormatError(f"{where}: {exc}") from None
