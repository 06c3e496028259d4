"""Learning laws (bmc.ilc.laws): signs, the Q filter, and the values they refuse."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.ilc.laws import ArimotoLaw, InertiaGuess, InverseModelLaw, NaiveLaw, QFilter
from bmc.ilc.learner import Learner, LearnerSettings
from bmc.ilc.record import TrialErrors
from bmc.motion.paper import KP, KV
from bmc.trial import Reference


def _ramp_reference(n=2001, dt=1e-3):
    t = dt * np.arange(n)
    q = np.column_stack((0.1 * t, -0.2 * t))
    qd = np.tile([0.1, -0.2], (n, 1))
    return Reference(t, q, qd, dt, np.zeros((n, 2)))


# ---------------------------------------------------------------------------------------------
# Laws: signs, filter


def test_corrections_add_torque_where_the_joint_lags():
    # Δq = q - q_r (eq. 2): a joint behind its reference has Δq < 0, Δq̇ < 0 and needs more torque.
    ref = _ramp_reference()
    lag = 0.01 * np.ones((ref.n_samples, 2))
    q, qd = ref.q - lag, ref.qd - lag
    tau = np.zeros((ref.n_samples, 2))
    ctl = HybridController(KV, KP)
    naive = NaiveLaw(ctl).update(tau, ref, q, qd)
    np.testing.assert_allclose(naive, 0.01 * (np.array(KV) + np.array(KP)) * np.ones_like(tau))
    # u_fb of eq. (2) from the controller itself: the naive law adds exactly the feedback.
    np.testing.assert_allclose(naive, ctl.feedback(q, qd, ref.q, ref.qd))
    ari = ArimotoLaw((2.0, 1.0), (3.0, 0.5), QFilter(None)).update(tau, ref, q, qd, gain=0.5)
    np.testing.assert_allclose(ari, 0.5 * 0.01 * np.array([5.0, 1.5]) * np.ones_like(tau))
    # A lagging acceleration (Δq̇ falling) also adds torque through Ĥ Δq̈; constant Δq̇ adds none.
    guess = InertiaGuess(4.0, 0.8, 0.9)
    law = InverseModelLaw(guess, 0.5, ctl, QFilter(None))
    inv = law.update(tau, ref, q, qd)
    np.testing.assert_allclose(inv, naive, atol=1e-12)  # Δq̈ = 0 exactly: only rounding
    t = ref.t[:, None]
    slow = law.update(tau, ref, ref.q - 0.5 * t**2 * [1, 1], ref.qd - t * [1, 1])
    h = guess.mass_matrix(ref.q)
    expected = 0.5 * h.sum(axis=2) + ctl.feedback(ref.q - 0.5 * t**2, ref.qd - t, ref.q, ref.qd)
    # np.gradient of a linear ramp is exact; 1e-9 covers rounding of t² over 2 s.
    np.testing.assert_allclose(slow[5:-5], expected[5:-5], atol=1e-9)


def test_q_filter_is_zero_phase_and_low_pass():
    dt = 1e-3
    t = dt * np.arange(3001)
    slow = np.sin(2 * np.pi * 1.0 * t)
    fast = 0.1 * np.sin(2 * np.pi * 200.0 * t)
    out = QFilter(20.0).apply(np.column_stack((slow + fast, slow)), dt)
    # Butterworth order 4 forward-backward: |H(1 Hz)|² = 1 - 1e-10; no lag at all. The 0.1 at
    # 200 Hz is cut by (20/200)^8 = 1e-8. The ends are padded, so compare the inside.
    inner = slice(300, -300)
    np.testing.assert_allclose(out[inner, 0], slow[inner], atol=1e-6)
    np.testing.assert_allclose(out[inner, 1], slow[inner], atol=1e-6)
    np.testing.assert_array_equal(QFilter(None).apply(slow[:, None], dt), slow[:, None])
    with pytest.raises(BmcError, match="Nyquist"):
        QFilter(600.0).apply(slow[:, None], dt)


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: QFilter(-1.0), "QFilter.cutoff_hz"),
        (lambda: InertiaGuess(1.0, 0.8, 0.9), "InertiaGuess"),  # H not positive definite
        (lambda: InverseModelLaw(InertiaGuess(4, 0.8, 0.9), 1.5), "guess_scale"),
        (lambda: ArimotoLaw((1.0, -1.0)), "ArimotoLaw.phi"),
        (lambda: ArimotoLaw((1.0,), (0.0, 0.0)), r"ArimotoLaw.psi: .*1 \(one per joint\)"),
        (
            lambda: InverseModelLaw(
                InertiaGuess(4, 0.8, 0.9), 0.5, HybridController((1.0,), (1.0,))
            ),
            "InverseModelLaw.guess: expected an inertia guess for the controller's 1 joints",
        ),
        (
            lambda: Learner(ArimotoLaw(), LearnerSettings(torque_limit=(1.0, 2.0, 3.0))),
            "Learner.settings.torque_limit: expected 2 values",
        ),
        (lambda: LearnerSettings(growth=1.0), "LearnerSettings.growth"),
        (lambda: LearnerSettings(backoff=1.0), "LearnerSettings.backoff"),
        (lambda: LearnerSettings(torque_limit=(1.0, 0.0)), "LearnerSettings.torque_limit"),
        (lambda: TrialErrors(0, 1.0, (np.nan,), (0.0,), (0.0,), (0.0,)), "TrialErrors.q_rms"),
    ],
)
def test_values_validate_and_name_the_field(make, field):
    with pytest.raises(BmcError, match=field):
        make()
