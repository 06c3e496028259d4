"""Iterative learning control of the basis torques (DESIGN.md §6): laws, learner, checkpoints.

A trial ``k`` runs the feedforward ``τ_k`` under the hybrid controller of eq. (2) and measures the
errors ``Δq_k = q_k - q_r`` (eq. 2's sign). A *law* turns them into the next feedforward::

    naive            τ_{k+1} = τ_k + γ u_fb,k                      (u_fb = -K_v Δq̇ - K_p Δq, eq. 2)
    Arimoto PD-type  τ_{k+1} = Q[τ_k - γ (Φ Δq̇_k + Ψ Δq_k)]
    inverse model    τ_{k+1} = Q[τ_k - γ (Ĥ(q_r) Δq̈_k + K_v Δq̇_k + K_p Δq_k)]

``γ`` is the learning gain the learner backs off, ``Q`` a zero-phase low-pass filter and
``Ĥ = guess_scale · H(guess)`` the inertia matrix of eq. (4) from the user's rough guess of its
constants, scaled down on purpose: under-estimating the inertia converges, over-estimating it
diverges (DESIGN.md §6). The corrections *subtract*: a joint that lags (``Δq̇ < 0``) gets more
torque.

:class:`Learner` is a pure state machine, one :class:`LearnerState` per finished trial, so the
simulated learner (:func:`learn`) and the file-based loop for a real robot (:func:`init_session`,
:func:`step_session`) run the very same logic. It records the errors of every trial, stops on
convergence or on its trial budget, backs off its gain when the error grows or the next torque
would exceed the torque limit, and always hands back the best torque it has *tested*.

A state is saved as plain files (never pickle): ``state.json`` and one CSV per feedforward,
``feedforward_KKK.csv`` (``t_s, tau1_Nm, tau2_Nm``). ``state.json`` is written last, atomically, and
names its CSVs, so a run killed at any instant leaves the last finished trial's state intact.
CSVs hold every digit of a double, so a run resumed from its files continues exactly as an
uninterrupted one.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import TextIO

import numba
import numpy as np

from bmc._checks import per_joint
from bmc.control import HybridController
from bmc.errors import BmcError, FileFormatError
from bmc.filtering import zero_phase_lowpass
from bmc.io import (
    _load_toml,
    _motion,
    _primitive,
    _structure,
    _Table,
    atomic_write,
    joint_array,
    joint_columns,
    joint_table,
    read_csv,
    write_csv,
)
from bmc.motion import Motion
from bmc.plants.base import Plant, Reference
from bmc.primitives import Primitive
from bmc.structure import PaperTwoLink, Structure

__all__ = [
    "STATUSES",
    "ArimotoLaw",
    "IlcSpec",
    "InertiaGuess",
    "InverseModelLaw",
    "Learner",
    "LearnerSettings",
    "LearnerState",
    "LearningResult",
    "ModelInertiaGuess",
    "NaiveLaw",
    "QFilter",
    "StepReport",
    "TrialErrors",
    "default_spec_path",
    "evaluate",
    "init_session",
    "learn",
    "load_spec",
    "load_state",
    "measured_velocity",
    "save_state",
    "step_session",
    "torque_error",
]

STATUSES = ("running", "converged", "budget", "diverged")
"""Learner states: still learning; stopped on convergence, on the trial budget, or diverged."""

_STATE_FORMAT = "bmc-ilc-state"
_STATE_VERSION = 1


def _number(owner: str, name: str, value, low: float, high: float = math.inf, *, open_low=False):
    ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)
    ok = ok and math.isfinite(value) and (value > low if open_low else value >= low)
    if not ok or value > high:
        bracket = "(" if open_low else "["
        raise BmcError(
            f"{owner}.{name}: expected a number in {bracket}{low:g}, {high:g}], got {value!r}"
        )
    return float(value)


def _integer(owner: str, name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise BmcError(f"{owner}.{name}: expected an integer >= {low}, got {value!r}")
    return int(value)


# ---------------------------------------------------------------------------------------------
# Signals and filters


@dataclass(frozen=True)
class QFilter:
    """The zero-phase low-pass ``Q`` of the learning laws: Butterworth, run forward and backward.

    Forward-backward filtering (``scipy.signal.sosfiltfilt``) has no phase lag, so ``Q`` does not
    shift the learned torque in time; its magnitude response is the Butterworth's squared
    (``-6 dB`` at the cutoff, ``2 · order`` poles in effect).

    Parameters
    ----------
    cutoff_hz : float or None
        Cutoff frequency, Hz, > 0 and below the Nyquist frequency of the control rate; ``None``
        for no filter (``Q = I``). Default 20 Hz: above the content of the paper's motions (the
        quintic's torque is band-limited to a few Hz) and far below 500 Hz, where differentiated
        velocity noise lives.
    order : int
        Butterworth order, >= 1.

    Raises
    ------
    BmcError
        If a field is out of range.
    """

    cutoff_hz: float | None = 20.0
    order: int = 4

    def __post_init__(self) -> None:
        if self.cutoff_hz is not None:
            object.__setattr__(
                self,
                "cutoff_hz",
                _number("QFilter", "cutoff_hz", self.cutoff_hz, 0.0, open_low=True),
            )
        object.__setattr__(self, "order", _integer("QFilter", "order", self.order, 1))

    def apply(self, x, dt: float) -> np.ndarray:
        """Filter the time series ``x`` along time, without phase lag.

        Parameters
        ----------
        x : array_like, shape (N, n_joints)
            Samples at the control instants ``k dt``.
        dt : float
            Control period, s.

        Returns
        -------
        numpy.ndarray, shape (N, n_joints)
            ``Q[x]``; ``x`` itself (as an array) when ``cutoff_hz`` is ``None``.

        Raises
        ------
        BmcError
            If the cutoff is not below the Nyquist frequency ``1 / (2 dt)``.
        """
        x = np.asarray(x, dtype=float)
        if self.cutoff_hz is None:
            return x
        return zero_phase_lowpass(x, dt, self.cutoff_hz, self.order, "QFilter.cutoff_hz")


def measured_velocity(q, dt: float) -> np.ndarray:
    """Velocity from measured angles, for logs without a velocity column.

    Second-order central differences (one-sided at the ends). They amplify encoder noise; the laws'
    ``Q`` filter removes it.

    Parameters
    ----------
    q : array_like, shape (N, n_joints)
        Angles at the control instants, rad.
    dt : float
        Control period, s.

    Returns
    -------
    numpy.ndarray, shape (N, n_joints)
        rad/s.
    """
    return np.gradient(np.asarray(q, dtype=float), dt, axis=0, edge_order=2)


@dataclass(frozen=True)
class InertiaGuess:
    """A rough guess of the inertia constants of eq. (4) (from CAD, a datasheet, a short test).

    Parameters
    ----------
    a11, a22, a : float
        ``H = [[a11 + 2a c2, a22 + a c2], [a22 + a c2, a22]]`` (eq. 4), kg·m²; ``a11, a22 > 0``,
        ``a >= 0``.

    Raises
    ------
    BmcError
        If a constant is out of range or ``H`` is not positive definite at every posture.
    """

    a11: float
    a22: float
    a: float

    def __post_init__(self) -> None:
        for name, low, open_low in (("a11", 0.0, True), ("a22", 0.0, True), ("a", 0.0, False)):
            value = _number("InertiaGuess", name, getattr(self, name), low, open_low=open_low)
            object.__setattr__(self, name, value)
        # det H = a11 a22 - a22² - a² c2² is smallest at c2 = ±1.
        if self.a11 * self.a22 - self.a22**2 - self.a**2 <= 0:
            raise BmcError(
                "InertiaGuess: expected a11·a22 > a22² + a² (H of eq. 4 positive definite), "
                f"got a11 = {self.a11:g}, a22 = {self.a22:g}, a = {self.a:g}"
            )

    def mass_matrix(self, q) -> np.ndarray:
        """``H(q)`` of eq. (4) with the guessed constants.

        Parameters
        ----------
        q : array_like, shape (N, 2)
            Joint angles, rad.

        Returns
        -------
        numpy.ndarray, shape (N, 2, 2)
            kg·m².
        """
        c2 = np.cos(np.asarray(q, dtype=float)[:, 1])
        h = np.empty((c2.size, 2, 2))
        h[:, 0, 0] = self.a11 + 2.0 * self.a * c2
        h[:, 0, 1] = h[:, 1, 0] = self.a22 + self.a * c2
        h[:, 1, 1] = self.a22
        return h

    @property
    def n_joints(self) -> int:
        """Two: eq. (4) is the two-joint arm's."""
        return 2


@dataclass(frozen=True, eq=False)
class ModelInertiaGuess:
    """A rough inertia guess for any serial arm: ``H(q)`` of a kinematic model's nominal inertias.

    The mass matrix of the URDF or MJCF file's own link inertias (Pinocchio's CRBA, with the
    file's rotor inertia where Pinocchio reads it), as from CAD. The learning law needs only a
    rough one: :class:`InverseModelLaw` halves it by default. Composition never uses it.

    Parameters
    ----------
    path : str or os.PathLike
        The model file (see :func:`bmc.structure.model.load_model`).

    Raises
    ------
    BmcError
        If the file cannot be read as a model.
    """

    path: str | os.PathLike
    model: object = field(init=False, repr=False)
    _memo: dict = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        from bmc.structure.model import load_model  # Pinocchio only where a model is used

        object.__setattr__(self, "model", load_model(self.path, "law.guess_model"))

    @property
    def n_joints(self) -> int:
        """Number of joints (velocity dimension) of the model."""
        return int(self.model.nv)

    def mass_matrix(self, q) -> np.ndarray:
        """``H(q)`` of the model's nominal inertias.

        Parameters
        ----------
        q : array_like, shape (N, n_joints)
            Joint angles, rad.

        Returns
        -------
        numpy.ndarray, shape (N, n_joints, n_joints)
            kg·m².
        """
        import pinocchio

        from bmc.structure.model import configuration

        q = np.array(q, dtype=float)
        # Every trial of a motion asks for the same reference: compute it once (read-only).
        last = self._memo.get("q")
        if last is not None and last.shape == q.shape and np.array_equal(last, q):
            return self._memo["h"]
        if q.ndim != 2 or q.shape[1] != self.n_joints:
            raise BmcError(
                f"ModelInertiaGuess.mass_matrix: expected q of shape (N, {self.n_joints}), "
                f"got {q.shape}"
            )
        data = self.model.createData()
        h = np.empty((q.shape[0], self.n_joints, self.n_joints))
        for i, qi in enumerate(q):
            m = pinocchio.crba(self.model, data, configuration(self.model, qi))
            h[i] = np.triu(m) + np.triu(m, 1).T  # CRBA fills the upper triangle
        h.setflags(write=False)
        q.setflags(write=False)
        self._memo.update(q=q, h=h)
        return h


# ---------------------------------------------------------------------------------------------
# Learning laws


class _Law:
    """Shared form of the laws: ``τ_{k+1} = Q[τ_k - γ correction(Δq, Δq̇)]``."""

    q_filter: QFilter
    kind: str

    def correction(self, reference: Reference, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        raise NotImplementedError  # pragma: no cover

    @property
    def n_joints(self) -> int:
        """Number of joints the law learns for (its gains' length)."""
        return self.controller.n_joints

    def update(self, tau, reference: Reference, q, qd, gain: float = 1.0) -> np.ndarray:
        """The next feedforward from this trial's feedforward and measurements.

        Parameters
        ----------
        tau : array_like, shape (N, n_joints)
            Feedforward of this trial, N·m.
        reference : Reference
            The reference ``q_r, q̇_r`` at the control instants.
        q, qd : array_like, shape (N, n_joints)
            Measured angles (rad) and velocities (rad/s) of this trial.
        gain : float
            Learning gain ``γ`` > 0 that scales the correction.

        Returns
        -------
        numpy.ndarray, shape (N, n_joints)
            Feedforward of the next trial, N·m.
        """
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        step = gain * self.correction(reference, q, qd)
        return self.q_filter.apply(np.asarray(tau, dtype=float) - step, reference.dt)


@dataclass(frozen=True)
class NaiveLaw(_Law):
    """``τ_{k+1} = τ_k + γ u_fb,k``: add the feedback torque of eq. (2) to the feedforward.

    With the paper's low gains the closed loop is lightly damped and this law diverges
    (DESIGN.md §6); it is here to show that, and that the learner stops it.

    Parameters
    ----------
    controller : HybridController
        The gains of eq. (2) whose feedback ``u_fb = -K_v Δq̇ - K_p Δq`` is added.
    q_filter : QFilter
        ``Q``; none by default (the law as written).
    """

    controller: HybridController = field(default_factory=HybridController)
    q_filter: QFilter = field(default_factory=lambda: QFilter(None))
    kind = "naive"

    def __post_init__(self) -> None:
        _check_type("NaiveLaw", "controller", self.controller, HybridController)
        _check_type("NaiveLaw", "q_filter", self.q_filter, QFilter)

    def correction(self, reference: Reference, q, qd) -> np.ndarray:
        """``-u_fb = K_v Δq̇ + K_p Δq`` from the controller's own eq. (2).

        Parameters
        ----------
        reference : Reference
            The reference.
        q, qd : numpy.ndarray, shape (N, n_joints)
            Measured angles (rad) and velocities (rad/s).

        Returns
        -------
        numpy.ndarray, shape (N, n_joints)
            N·m.
        """
        return -self.controller.feedback(q, qd, reference.q, reference.qd)


@dataclass(frozen=True)
class ArimotoLaw(_Law):
    """Arimoto's PD-type law ``τ_{k+1} = Q[τ_k - γ (Φ Δq̇_k + Ψ Δq_k)]`` with diagonal gains.

    Converges for ``Φ < 2 K_v`` on the paper's arm, slowly (DESIGN.md §6).

    Parameters
    ----------
    phi : array_like, shape (n_joints,)
        Diagonal of ``Φ``, N·m·s/rad, >= 0; its length is the number of joints.
    psi : array_like, shape (n_joints,) or float
        Diagonal of ``Ψ``, N·m/rad, >= 0 (one value for every joint).
    q_filter : QFilter
        ``Q``.
    """

    phi: np.ndarray = (1.4, 0.4)
    psi: np.ndarray = 0.0
    q_filter: QFilter = field(default_factory=QFilter)
    kind = "arimoto"

    def __post_init__(self) -> None:
        phi = per_joint("ArimotoLaw.phi", self.phi, allow_zero=True)
        object.__setattr__(self, "phi", phi)
        psi = per_joint("ArimotoLaw.psi", self.psi, phi.size, allow_zero=True)
        object.__setattr__(self, "psi", psi)
        _check_type("ArimotoLaw", "q_filter", self.q_filter, QFilter)

    @property
    def n_joints(self) -> int:
        """Number of joints, the length of ``phi``."""
        return int(self.phi.size)

    def correction(self, reference: Reference, q, qd) -> np.ndarray:
        """``Φ Δq̇ + Ψ Δq``.

        Parameters
        ----------
        reference : Reference
            The reference.
        q, qd : numpy.ndarray, shape (N, n_joints)
            Measured angles (rad) and velocities (rad/s).

        Returns
        -------
        numpy.ndarray, shape (N, n_joints)
            N·m.
        """
        return self.phi * (qd - reference.qd) + self.psi * (q - reference.q)


@dataclass(frozen=True)
class InverseModelLaw(_Law):
    """``τ_{k+1} = Q[τ_k - γ (Ĥ(q_r) Δq̈_k + K_v Δq̇_k + K_p Δq_k)]`` on a rough inverse of the arm.

    ``Ĥ = guess_scale · H(guess)`` has the structure of eq. (4). ``Δq̈`` is the central difference
    of ``Q[Δq̇]``: differentiating the raw velocity error would turn its noise into accelerations of
    order ``σ / dt``.

    Parameters
    ----------
    guess : InertiaGuess or ModelInertiaGuess
        The user's rough guess of eq. (4)'s constants, or of any arm's ``H`` from its model
        file; as many joints as the controller.
    guess_scale : float
        Factor on the guess, in (0, 1]. Default 0.5: an under-estimated inertia converges, an
        over-estimated one diverges, so halving a guess that may be 50 % too high is safe; on the
        default arm this cut the velocity error 1,600–3,400-fold in 40 trials (DESIGN.md §6).
    controller : HybridController
        Supplies ``K_v, K_p`` through eq. (2): ``K_v Δq̇ + K_p Δq = -u_fb``.
    q_filter : QFilter
        ``Q``, also used to smooth ``Δq̇`` before differentiating it.
    """

    guess: InertiaGuess | ModelInertiaGuess
    guess_scale: float = 0.5
    controller: HybridController = field(default_factory=HybridController)
    q_filter: QFilter = field(default_factory=QFilter)
    kind = "inverse_model"

    def __post_init__(self) -> None:
        _check_type("InverseModelLaw", "guess", self.guess, InertiaGuess | ModelInertiaGuess)
        scale = _number("InverseModelLaw", "guess_scale", self.guess_scale, 0.0, 1.0, open_low=True)
        object.__setattr__(self, "guess_scale", scale)
        _check_type("InverseModelLaw", "controller", self.controller, HybridController)
        if self.guess.n_joints != self.controller.n_joints:
            raise BmcError(
                f"InverseModelLaw.guess: expected an inertia guess for the controller's "
                f"{self.controller.n_joints} joints, got one for {self.guess.n_joints}"
            )
        _check_type("InverseModelLaw", "q_filter", self.q_filter, QFilter)

    def correction(self, reference: Reference, q, qd) -> np.ndarray:
        """``Ĥ(q_r) Δq̈ + K_v Δq̇ + K_p Δq``.

        Parameters
        ----------
        reference : Reference
            The reference; ``Ĥ`` is evaluated along ``q_r``.
        q, qd : numpy.ndarray, shape (N, n_joints)
            Measured angles (rad) and velocities (rad/s).

        Returns
        -------
        numpy.ndarray, shape (N, n_joints)
            N·m.
        """
        dqdd = np.gradient(
            self.q_filter.apply(qd - reference.qd, reference.dt), reference.dt, axis=0
        )
        h = self.guess.mass_matrix(reference.q)
        inertial = self.guess_scale * np.einsum("nij,nj->ni", h, dqdd)
        return inertial - self.controller.feedback(q, qd, reference.q, reference.qd)


def torque_error(law: _Law, reference: Reference, q, qd) -> np.ndarray:
    """Estimated RMS error of the feedforward a trial ran with: what the law would still correct.

    The law's correction at gain 1 (for the inverse-model law with the full guess, not the
    deliberately halved one) is its estimate of the torque the trial lacked; its RMS over the
    trial sizes the error of a learned torque (``BasisMotion.tau_error``).

    Parameters
    ----------
    law : NaiveLaw, ArimotoLaw or InverseModelLaw
        The learning law.
    reference : Reference
        The trial's reference.
    q, qd : numpy.ndarray, shape (N, n_joints)
        Measured angles (rad) and velocities (rad/s) of the trial.

    Returns
    -------
    numpy.ndarray, shape (n_joints,)
        N·m per joint.
    """
    if isinstance(law, InverseModelLaw):
        law = replace(law, guess_scale=1.0)
    correction = law.correction(reference, np.asarray(q, dtype=float), np.asarray(qd, dtype=float))
    return np.sqrt(np.mean(correction**2, axis=0))


def _check_type(owner: str, name: str, value, kind) -> None:
    if not isinstance(value, kind):
        raise BmcError(f"{owner}.{name}: expected a {kind.__name__}, got {type(value).__name__}")


# ---------------------------------------------------------------------------------------------
# Error record


@numba.njit(cache=True)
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
        object.__setattr__(self, "trial", _integer("TrialErrors", "trial", self.trial, 0))
        object.__setattr__(
            self, "gain", _number("TrialErrors", "gain", self.gain, 0.0, open_low=True)
        )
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

    @classmethod
    def measure(
        cls, trial: int, gain: float, reference: Reference, q, qd, q_true=None, qd_true=None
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

    @property
    def score(self) -> float:
        """The learner's figure of merit: ``‖qd_rms‖₂``, the RMS velocity error over both joints.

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


# ---------------------------------------------------------------------------------------------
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
        object.__setattr__(self, "max_trials", _integer(s, "max_trials", self.max_trials, 1))
        object.__setattr__(self, "gain", _number(s, "gain", self.gain, 0.0, open_low=True))
        object.__setattr__(self, "rel_tol", _number(s, "rel_tol", self.rel_tol, 0.0))
        object.__setattr__(self, "patience", _integer(s, "patience", self.patience, 1))
        object.__setattr__(self, "growth", _number(s, "growth", self.growth, 1.0, open_low=True))
        object.__setattr__(
            self, "backoff", _number(s, "backoff", self.backoff, 0.0, 1.0, open_low=True)
        )
        if self.backoff == 1.0:
            raise BmcError(f"{s}.backoff: expected a number in (0, 1), got 1.0")
        object.__setattr__(self, "max_backoffs", _integer(s, "max_backoffs", self.max_backoffs, 0))
        object.__setattr__(self, "min_fold", _number(s, "min_fold", self.min_fold, 1.0))
        if self.torque_limit is not None:
            limit = per_joint(f"{s}.torque_limit", self.torque_limit)
            object.__setattr__(self, "torque_limit", limit)
        object.__setattr__(
            self,
            "max_error_rad",
            _number(s, "max_error_rad", self.max_error_rad, 0.0, open_low=True),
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
        One of :data:`STATUSES`.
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
    status: str = "running"
    message: str = ""
    best_trial: int | None = None
    best_tau: np.ndarray | None = None
    record: tuple[TrialErrors, ...] = ()

    def __post_init__(self) -> None:
        s = "LearnerState"
        object.__setattr__(self, "trial", _integer(s, "trial", self.trial, 0))
        tau = np.array(self.tau, dtype=float)
        if tau.ndim != 2 or tau.shape[1] < 1 or not np.all(np.isfinite(tau)):
            raise BmcError(
                f"{s}.tau: expected finite values of shape (N, n_joints), got {tau.shape}"
            )
        tau.setflags(write=False)
        object.__setattr__(self, "tau", tau)
        object.__setattr__(self, "gain", _number(s, "gain", self.gain, 0.0, open_low=True))
        object.__setattr__(self, "backoffs", _integer(s, "backoffs", self.backoffs, 0))
        if self.status not in STATUSES:
            raise BmcError(
                f"{s}.status: expected one of {', '.join(STATUSES)}, got {self.status!r}"
            )
        if (self.best_trial is None) != (self.best_tau is None):
            raise BmcError(f"{s}.best_tau: expected it exactly when best_trial is given")
        if self.best_tau is not None:
            object.__setattr__(self, "best_trial", _integer(s, "best_trial", self.best_trial, 0))
            best = np.array(self.best_tau, dtype=float)
            if best.shape != tau.shape or not np.all(np.isfinite(best)):
                raise BmcError(f"{s}.best_tau: expected finite values of shape {tau.shape}")
            best.setflags(write=False)
            object.__setattr__(self, "best_tau", best)
        record = tuple(self.record)
        if any(not isinstance(r, TrialErrors) for r in record) or len(record) != self.trial:
            raise BmcError(f"{s}.record: expected {self.trial} TrialErrors, one per trial run")
        object.__setattr__(self, "record", record)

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
        One of :data:`STATUSES` other than ``"running"``.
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
        if state.status == "running" or state.best_tau is None:
            raise BmcError("LearningResult: expected a stopped learner state, got a running one")
        return cls(
            success=state.status != "diverged",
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

    law: _Law
    settings: LearnerSettings = field(default_factory=LearnerSettings)

    def __post_init__(self) -> None:
        _check_type("Learner", "law", self.law, _Law)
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
        n = _integer("Learner.start", "n_samples", n_samples, 2)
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
        self, state: LearnerState, reference: Reference, q, qd=None, q_true=None, qd_true=None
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
        if state.status != "running":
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
        errors = TrialErrors.measure(state.trial, state.gain, reference, q, qd, q_true, qd_true)
        record = (*state.record, errors)
        best_trial, best_tau = state.best_trial, state.best_tau
        if errors.score < state.best_score:
            best_trial, best_tau = state.trial, state.tau
        best_score = record[best_trial].score
        trial, gain, backoffs = state.trial + 1, state.gain, state.backoffs
        status, message, event = "running", "", ""
        tau_next = best_tau
        if errors.score > s.growth * best_score:
            event = f"error grew to {errors.score / best_score:.3g}x the best (trial {best_trial})"
        else:
            tau_next = self.law.update(state.tau, reference, q, qd, gain)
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
                    status = "diverged"
                    message = (
                        f"diverged: {event} after {s.max_backoffs} back-offs; the best trial "
                        f"({best_trial}) is only {fold:.3g}x better than the first"
                    )
                else:
                    status = "converged"
                    message = (
                        f"converged at the noise floor: {event} after {s.max_backoffs} "
                        f"back-offs; best RMS velocity error {best_score:.3g} rad/s (trial "
                        f"{best_trial}, {fold:.3g}-fold)"
                    )
                event = f"stop: {event}"
            else:
                gain *= s.backoff
                event = f"back off: {event}; gain {gain:.4g}, restart from trial {best_trial}"
        elif trial > s.patience:
            bests = np.minimum.accumulate([r.score for r in record])
            old = bests[-1 - s.patience]
            if old - bests[-1] < s.rel_tol * old:
                fold = record[0].score / best_score
                if fold < s.min_fold:
                    # Stalled without ever learning: a law that makes things worse, slowly.
                    status = "diverged"
                    message = (
                        f"diverged: after {trial} trials no trial is {s.min_fold:g}x better than "
                        f"the first (best {fold:.3g}x, trial {best_trial}); the last is "
                        f"{errors.score / best_score:.3g}x worse than the best"
                    )
                    event = "stop: diverged"
                else:
                    status = "converged"
                    message = (
                        f"converged: the best RMS velocity error {bests[-1]:.3g} rad/s improved "
                        f"by less than {s.rel_tol:g} of itself over {s.patience} trials"
                    )
                    event = "stop: converged"
        if status == "running" and trial >= s.max_trials:
            status = "budget"
            message = (
                f"trial budget of {s.max_trials} reached; "
                f"best RMS velocity error {best_score:.3g} rad/s"
            )
            event = (event + "; " if event else "") + "stop: budget"
        if status != "running":
            tau_next = best_tau
        record = (*state.record, replace(errors, event=event))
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


# ---------------------------------------------------------------------------------------------
# Checkpoints: plain files


def _ff_name(trial: int) -> str:
    return f"feedforward_{trial:03d}.csv"


def _write_torque(path: Path, t: np.ndarray, tau: np.ndarray) -> None:
    write_csv(path, {"t_s": t, **joint_table("tau", "Nm", tau)})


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
    meta: dict | None = None,
    prune: bool = True,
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
    """
    folder = Path(folder)
    t = np.asarray(t, dtype=float)
    current = _ff_name(state.trial)
    _write_torque(folder / current, t, state.tau)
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
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise FileFormatError(f"{path}: file not found (no learner state in {folder})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"{path}: not valid JSON ({exc})") from None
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


# ---------------------------------------------------------------------------------------------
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


# ---------------------------------------------------------------------------------------------
# The learning spec (TOML)


@dataclass(frozen=True, eq=False)
class IlcSpec:
    """A learning spec: the motions to learn and how (the format of ``bmc learn`` and ``bmc ilc``).

    Parameters
    ----------
    primitive : Primitive
        The shared primitive.
    motions : tuple of Motion
        The motions to learn; names unique.
    controller : HybridController
        Gains and torque limit of eq. (2).
    rate : float
        Control rate, Hz.
    learner : Learner
        Law and settings.
    source : str
        The spec's text (kept with checkpoints and sessions).
    structure : Structure, optional
        The structure the learned basis set is composed under (the spec's ``[structure]``
        table, as in a basis manifest); the paper's by default.
    """

    primitive: Primitive
    motions: tuple[Motion, ...]
    controller: HybridController
    rate: float
    learner: Learner
    source: str = ""
    structure: Structure = field(default_factory=PaperTwoLink)

    def __post_init__(self) -> None:
        names = [m.name for m in self.motions]
        if not names or len(set(names)) != len(names) or not all(names):
            raise BmcError(
                f"IlcSpec.motions: expected one or more motions with unique names, got {names}"
            )
        nj = self.controller.n_joints
        for m in self.motions:
            if m.n_joints != nj:
                raise BmcError(
                    f"IlcSpec.motions: motion {m.name!r} has {m.n_joints} joints; expected "
                    f"{nj}, the controller's"
                )
        if self.learner.n_joints != nj:
            raise BmcError(
                f"IlcSpec.learner: its law learns {self.learner.n_joints} joints; expected {nj}, "
                "the controller's"
            )
        _number("IlcSpec", "rate", self.rate, 0.0, open_low=True)
        _check_type("IlcSpec", "structure", self.structure, Structure)
        for m in self.motions:
            self.structure.check_motion(m, f"IlcSpec motion {m.name!r}")

    def reference(self, motion: Motion) -> Reference:
        """The reference of a motion at the control rate (``Motion.sample``).

        Parameters
        ----------
        motion : Motion
            One of the spec's motions.

        Returns
        -------
        Reference
        """
        traj = motion.sample(self.rate)
        return Reference(traj.t, traj.q, traj.qd, dt=1.0 / self.rate, qdd=traj.qdd)

    def motion(self, name: str | None) -> Motion:
        """The motion named ``name``; the only one when ``name`` is ``None``.

        Parameters
        ----------
        name : str or None
            Motion name.

        Returns
        -------
        Motion
        """
        if name is None:
            if len(self.motions) != 1:
                raise BmcError(
                    f"spec has {len(self.motions)} motions "
                    f"({', '.join(m.name for m in self.motions)}); name one with --motion"
                )
            return self.motions[0]
        for m in self.motions:
            if m.name == name:
                return m
        raise BmcError(
            f"motion {name!r} not in the spec ({', '.join(m.name for m in self.motions)})"
        )


def default_spec_path() -> Path:
    """The shipped default spec: the paper's Table I with the paper's gains.

    Returns
    -------
    pathlib.Path
    """
    return Path(str(resources.files("bmc") / "data" / "table_i.toml"))


def load_spec(path: str | os.PathLike, folder: str | os.PathLike | None = None) -> IlcSpec:
    """Read a learning spec strictly (the format is in ``bmc/data/table_i.toml``).

    Parameters
    ----------
    path : path-like
        The spec TOML.
    folder : path-like, optional
        Model files the spec names (``guess_model``, ``[structure] model``) are relative to it;
        the spec's own folder by default (a session's copy of a spec reads them from the
        original's folder).

    Returns
    -------
    IlcSpec

    Raises
    ------
    FileFormatError
        On an unknown or missing key or a bad value, naming the file and the key.
    """
    path = Path(path)
    folder = path.parent if folder is None else Path(folder)
    data = _load_toml(path)
    doc = _Table(data, str(path))
    primitive = _primitive(doc.get("primitive", "table"))
    ctl = doc.get("controller", "table")
    law_t = doc.get("law", "table")
    lrn = doc.get("learning", "table", required=False)
    structure_table = doc.get("structure", "table", required=False)
    tables = doc.get("motion", "tables")
    doc.done()
    try:
        limit = ctl.get("torque_limit_Nm", "numbers", "N·m, one per joint", required=False)
        controller = HybridController(
            ctl.get("kv", "numbers", "K_v, N·m·s/rad"),
            ctl.get("kp", "numbers", "K_p, N·m/rad"),
            limit,
        )
        rate = ctl.get("rate_Hz", "number", "Hz", default=1000.0, required=False)
        ctl.done()
        law = _law(law_t, controller, folder)
        settings = {}
        if lrn is not None:
            for key, kind in _SETTINGS_KEYS:
                value = lrn.get(key, "number", required=False)
                if value is not None:
                    if kind is int and value != int(value):
                        raise FileFormatError(
                            f"{lrn.where}.{key}: expected an integer, got {value!r}"
                        )
                    settings[key] = kind(value)
            lrn.done()
        learner = Learner(law, LearnerSettings(torque_limit=limit, **settings))
        motions = []
        for i, t in enumerate(tables):
            name = t.get("name", "string", "a motion name")
            motions.append(_motion(t, primitive, f"{path} motion[{i}] {name!r}", name))
            t.done()
        structure = _structure(structure_table, motions, path, folder)
        return IlcSpec(
            primitive, tuple(motions), controller, rate, learner, path.read_text(), structure
        )
    except FileFormatError:
        raise
    except BmcError as exc:
        raise FileFormatError(f"{path}: {exc}") from None


_SETTINGS_KEYS = (
    ("max_trials", int),
    ("gain", float),
    ("rel_tol", float),
    ("patience", int),
    ("growth", float),
    ("backoff", float),
    ("max_backoffs", int),
    ("min_fold", float),
    ("max_error_rad", float),
)


def _law(table: _Table, controller: HybridController, folder: Path) -> _Law:
    kind = table.get("kind", "string", '"inverse_model", "arimoto" or "naive"')
    cutoff = table.get("cutoff_Hz", "number", "Hz", required=False)
    order = table.get("filter_order", "number", "Butterworth order", default=4, required=False)
    q_filter = QFilter(cutoff, int(order))
    if kind == "inverse_model":
        g = table.get("guess", "table", "{ a11, a22, a } of eq. (4), kg·m²", required=False)
        model = table.get("guess_model", "string", "a URDF or MJCF file", required=False)
        if (g is None) == (model is None):
            raise FileFormatError(
                f"{table.where}: expected one of guess (eq. 4's constants, two joints) or "
                "guess_model (a model file relative to the spec, any arm)"
            )
        if g is not None:
            guess = InertiaGuess(
                g.get("a11", "number"), g.get("a22", "number"), g.get("a", "number")
            )
            g.done()
        else:
            guess = ModelInertiaGuess(folder / model)
        scale = table.get("guess_scale", "number", default=0.5, required=False)
        law: _Law = InverseModelLaw(guess, scale, controller, q_filter)
    elif kind == "arimoto":
        law = ArimotoLaw(
            table.get("phi", "numbers", "Φ, N·m·s/rad"),
            table.get("psi", "numbers", "Ψ, N·m/rad", default=0.0, required=False),
            q_filter,
        )
    elif kind == "naive":
        law = NaiveLaw(controller, q_filter)
    else:
        raise FileFormatError(
            f'{table.where}.kind: expected "inverse_model", "arimoto" or "naive", got {kind!r}'
        )
    table.done()
    return law


# ---------------------------------------------------------------------------------------------
# A real robot, trial by trial, through files

_SESSION_SPEC = "spec.toml"
_REFERENCE = "reference.csv"
_ERRORS = "errors.csv"
_LEARNED = "learned.csv"
# Log times are printed to the microsecond; a time base off by more is another time base.
_LOG_TIME_TOLERANCE_S = 1e-6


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
        The learner's status after it (:data:`STATUSES`).
    message : str
        Why learning stopped, if it did.
    next_feedforward : pathlib.Path
        The feedforward to run next (the learned torque once learning stopped).
    """

    trial: int
    errors: TrialErrors
    status: str
    message: str
    next_feedforward: Path


def _session_meta(spec_hash: str, motion: str, folder: str) -> dict:
    # The spec's folder: model files it names are read from there by every step.
    return {"kind": "ilc-session", "spec_sha256": spec_hash, "motion": motion, "folder": folder}


def init_session(
    spec_path: str | os.PathLike, state_dir: str | os.PathLike, motion: str | None = None
) -> Path:
    """Start learning one motion on a real robot: write the reference and the first feedforward.

    Writes into ``state_dir``: ``spec.toml`` (a copy of the spec), ``reference.csv``
    (``t_s, q1_rad, q2_rad, …, qd1_rad_s, qd2_rad_s, …``, one column per joint),
    ``feedforward_000.csv`` (``t_s, tau1_Nm, tau2_Nm, …``, zero) and ``state.json``.

    Parameters
    ----------
    spec_path : path-like
        The learning spec (:func:`load_spec`).
    state_dir : path-like
        The session folder; must not hold a session already.
    motion : str, optional
        Which motion of the spec; needed when it has more than one.

    Returns
    -------
    pathlib.Path
        The first feedforward file.
    """
    spec = load_spec(spec_path)
    m = spec.motion(motion)
    state_dir = Path(state_dir)
    if (state_dir / "state.json").exists():
        raise BmcError(
            f"{state_dir}: already holds an ILC session (state.json); use another --state"
        )
    ref = spec.reference(m)
    cols = {"t_s": ref.t, **joint_table("q", "rad", ref.q), **joint_table("qd", "rad_s", ref.qd)}
    write_csv(state_dir / _REFERENCE, cols)
    atomic_write(state_dir / _SESSION_SPEC, spec.source)
    state = spec.learner.start(ref.n_samples)
    folder = str(Path(spec_path).resolve().parent)
    meta = _session_meta(hashlib.sha256(spec.source.encode()).hexdigest(), m.name, folder)
    save_state(state_dir, state, ref.t, meta, prune=False)
    return state_dir / _ff_name(0)


def _read_log(path: Path, ref: Reference, max_error: float) -> tuple[np.ndarray, np.ndarray | None]:
    """Read a measured log strictly against the reference; raise one clear line on any fault."""
    import csv

    try:
        with path.open(newline="") as fh:
            header = [h.strip() for h in next(csv.reader(fh), [])]
    except FileNotFoundError:
        raise FileFormatError(f"{path}: file not found") from None
    except UnicodeDecodeError:
        raise FileFormatError(f"{path}: not a text CSV file") from None
    nj = ref.n_joints
    angles, speeds = joint_columns("q", "rad", nj), joint_columns("qd", "rad_s", nj)
    in_rad = ", ".join(angles)
    vel = [c for c in speeds if c in header]
    if 0 < len(vel) < nj:
        missing = ", ".join(c for c in speeds if c not in vel)
        raise FileFormatError(
            f"{path}: has {vel[0]} but not {missing}; give every joint's velocity or none"
        )
    if any(c in header for c in joint_columns("q", "deg", nj)):
        raise FileFormatError(f"{path}: angles in degrees (q1_deg); expected {in_rad} in radians")
    cols = read_csv(path, ["t_s", *angles, *vel])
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
    err = np.abs(q - ref.q)
    if np.max(np.abs(q)) > 2 * np.pi or (
        np.max(err) > max_error and np.max(np.abs(np.deg2rad(q) - ref.q)) < np.max(err) / 10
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
            "is this log from this motion?"
        )
    qd = joint_array(cols, "qd", "rad_s", nj) if vel else None
    return q, qd


def _errors_csv(path: Path, record: Sequence[TrialErrors]) -> None:
    cols = {"trial": np.array([r.trial for r in record], dtype=float),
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


def step_session(state_dir: str | os.PathLike, log_path: str | os.PathLike) -> StepReport:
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
    if {**meta, "folder": folder} != _session_meta(spec_hash, m.name, folder):
        raise BmcError(f"{state_dir}: {_SESSION_SPEC} does not match the session's state")
    if state.status != "running":
        raise BmcError(
            f"{state_dir}: learning has stopped ({state.message}); the learned feedforward is "
            f"{state_dir / _LEARNED}"
        )
    q, qd = _read_log(Path(log_path), ref, spec.learner.settings.max_error_rad)
    new = spec.learner.advance(state, ref, q, qd)
    save_state(state_dir, new, ref.t, meta, prune=False)
    _errors_csv(state_dir / _ERRORS, new.record)
    nxt = state_dir / _ff_name(new.trial)
    if new.status != "running":
        _write_torque(state_dir / _LEARNED, ref.t, new.best_tau)
        nxt = state_dir / _LEARNED
    return StepReport(state.trial, new.record[-1], new.status, new.message, nxt)


def _saved_meta(folder: Path) -> dict:
    """The ``meta`` of a saved state, read before the state itself (which needs the time base)."""
    path = folder / "state.json"
    try:
        meta = json.loads(path.read_text()).get("meta")
    except FileNotFoundError:
        raise FileFormatError(f"{path}: file not found (no learner state in {folder})") from None
    except (json.JSONDecodeError, UnicodeDecodeError, AttributeError) as exc:
        raise FileFormatError(f"{path}: not a bmc learner state ({exc})") from None
    return meta if isinstance(meta, dict) else {}
