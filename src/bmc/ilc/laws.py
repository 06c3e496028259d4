"""Learning laws of iterative learning control: naive, Arimoto PD-type, inverse model; the Q-filter
and the inertia guess.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace

import numpy as np

from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.numerics.filtering import zero_phase_lowpass
from bmc.trial import Reference
from bmc.validation import integer, number, per_joint, set_fields

__all__ = [
    "ArimotoLaw",
    "InertiaGuess",
    "InverseModelLaw",
    "LearningLaw",
    "ModelInertiaGuess",
    "NaiveLaw",
    "QFilter",
    "measured_velocity",
    "torque_error",
]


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
            set_fields(
                self, cutoff_hz=number("QFilter.cutoff_hz", self.cutoff_hz, low=0.0, low_open=True)
            )
        set_fields(self, order=integer("QFilter.order", self.order, low=1))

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
        return zero_phase_lowpass(x, dt, self.cutoff_hz, order=self.order, what="QFilter.cutoff_hz")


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
            value = number(f"InertiaGuess.{name}", getattr(self, name), low=low, low_open=open_low)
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
        h11, h12 = self._entries(q)
        h = np.empty((h11.size, 2, 2))
        h[:, 0, 0] = h11
        h[:, 0, 1] = h[:, 1, 0] = h12
        h[:, 1, 1] = self.a22
        return h

    def _entries(self, q) -> tuple[np.ndarray, np.ndarray]:
        """``H``'s posture-dependent entries of eq. (4), ``h11`` and ``h12 = h21`` (``h22`` is
        ``a22``), kg·m², shape (N,) each."""
        c2 = np.cos(np.asarray(q, dtype=float)[:, 1])
        return self.a11 + 2.0 * self.a * c2, self.a22 + self.a * c2

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """Eq. (5) with the guessed inertia constants and no friction (the guess has none).

        Parameters
        ----------
        q, qd, qdd : array_like, shape (N, 2)
            Joint angles (rad), velocities (rad/s) and accelerations (rad/s²).

        Returns
        -------
        numpy.ndarray, shape (N, 2)
            ``H(q) q̈ + C(q, q̇) q̇`` with the guess, N·m.
        """
        q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
        s2 = np.sin(q[:, 1])
        v1, v2 = qd[:, 0], qd[:, 1]
        gyro = np.column_stack((-self.a * s2 * (2.0 * v1 * v2 + v2**2), self.a * s2 * v1**2))
        return self.mass_product(q, qdd) + gyro

    def mass_product(self, q, x) -> np.ndarray:
        """``H(q) x`` at each sample, without forming ``H`` (the learning law's every trial).

        Parameters
        ----------
        q : array_like, shape (N, 2)
            Joint angles, rad.
        x : array_like, shape (N, 2)
            What ``H`` multiplies (an acceleration, rad/s²).

        Returns
        -------
        numpy.ndarray, shape (N, 2)
            N·m for an acceleration.
        """
        h11, h12 = self._entries(q)
        x = np.asarray(x, dtype=float)
        # Each row's two products summed left to right, as einsum sums them for mass_matrix.
        return np.column_stack((h11 * x[:, 0] + h12 * x[:, 1], h12 * x[:, 0] + self.a22 * x[:, 1]))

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
        from bmc.structure.model import load_model

        set_fields(self, model=load_model(self.path, "law.guess_model"))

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

    def mass_product(self, q, x) -> np.ndarray:
        """``H(q) x`` at each sample, ``H`` from :meth:`mass_matrix` (kept for the reference).

        Parameters
        ----------
        q : array_like, shape (N, n_joints)
            Joint angles, rad.
        x : array_like, shape (N, n_joints)
            What ``H`` multiplies (an acceleration, rad/s²).

        Returns
        -------
        numpy.ndarray, shape (N, n_joints)
            N·m for an acceleration.
        """
        return np.einsum("nij,nj->ni", self.mass_matrix(q), np.asarray(x, dtype=float))

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """The model's rigid-body inverse dynamics with its nominal inertias (Pinocchio's RNEA).

        Inertial, Coriolis and gravity torque of the file's links; no friction (a model file's
        friction is not read).

        Parameters
        ----------
        q, qd, qdd : array_like, shape (N, n_joints)
            Joint angles (rad), velocities (rad/s) and accelerations (rad/s²).

        Returns
        -------
        numpy.ndarray, shape (N, n_joints)
            N·m.
        """
        import pinocchio

        from bmc.structure.model import configuration

        q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
        if q.ndim != 2 or q.shape[1] != self.n_joints:
            raise BmcError(
                f"ModelInertiaGuess.inverse_dynamics: expected q of shape (N, {self.n_joints}), "
                f"got {q.shape}"
            )
        data = self.model.createData()
        return np.array(
            [
                pinocchio.rnea(self.model, data, configuration(self.model, qi), vi, ai)
                for qi, vi, ai in zip(q, qd, qdd, strict=True)
            ]
        )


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

    def update(self, tau, reference: Reference, q, qd, *, gain: float = 1.0) -> np.ndarray:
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
    ; it is here to show that, and that the learner stops it.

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

    Converges for ``Φ < 2 K_v`` on the paper's arm, slowly.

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
        set_fields(self, phi=phi)
        psi = per_joint("ArimotoLaw.psi", self.psi, phi.size, allow_zero=True)
        set_fields(self, psi=psi)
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
        default arm this cut the velocity error 1,600–3,400-fold in 40 trials.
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
        scale = number(
            "InverseModelLaw.guess_scale", self.guess_scale, low=0.0, high=1.0, low_open=True
        )
        set_fields(self, guess_scale=scale)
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
        inertial = self.guess_scale * self.guess.mass_product(reference.q, dqdd)
        return inertial - self.controller.feedback(q, qd, reference.q, reference.qd)


#: A learning law: one of the three (what a :class:`~bmc.ilc.learner.Learner` runs).
LearningLaw = NaiveLaw | ArimotoLaw | InverseModelLaw


def torque_error(law: LearningLaw, reference: Reference, q, qd) -> np.ndarray:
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
