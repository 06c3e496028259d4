"""What every plant shares beyond its dynamics: a trial's random draws and the sensor model.

One key ``(seed, trial)`` fixes a trial's randomness on every plant: its
:class:`numpy.random.SeedSequence` spawns two children, the first for the friction drift
(:func:`drift_factors`), the second for the velocity noise (:func:`velocity_noise`). So the same
plant seed and trial index give the same drift and the same noise on the analytic and the MuJoCo
plant, and a trial's noise does not depend on whether drift is on.

:func:`measure` is the sensor model of one joint at one control instant: the angle is rounded to
the encoder count ``δ = 2π / counts``; the velocity gets its noise and is rounded to ``δ / dt``,
the resolution of a velocity counted by the same encoder over one control period. It is compiled,
so the analytic plant's compiled trial loop and the MuJoCo plant's compiled control step call it
inline.
"""

from __future__ import annotations

import numpy as np

from bmc.numerics.compiled import njit

__all__ = ["drift_factors", "measure", "velocity_noise"]


def _streams(seed: int, trial: int) -> list[np.random.SeedSequence]:
    """The two child seed sequences of ``(seed, trial)``: drift first, velocity noise second."""
    return np.random.SeedSequence([seed, trial]).spawn(2)


def drift_factors(seed: int, trial: int, std: float, n_joints: int) -> np.ndarray:
    """Draw the friction drift factors ``exp(σ z)``, ``z ~ N(0, 1)``, of one trial.

    Parameters
    ----------
    seed : int
        Plant seed, >= 0.
    trial : int
        Trial index, >= 0 (see :func:`bmc.trial.check_trial`).
    std : float
        ``σ``, >= 0; 0 when drift is off.
    n_joints : int
        Number of joints, >= 1.

    Returns
    -------
    numpy.ndarray, shape (2, n_joints)
        Row 0 scales the viscous friction of each joint, row 1 its Coulomb (and static)
        friction; all ones when ``std`` is 0.
    """
    if std == 0.0:
        return np.ones((2, n_joints))
    rng = np.random.default_rng(_streams(seed, trial)[0])
    return np.exp(std * rng.standard_normal((2, n_joints)))


def velocity_noise(seed: int, trial: int, n: int, std: float, n_joints: int) -> np.ndarray:
    """Draw the white Gaussian velocity noise of one trial, for :func:`measure`.

    Parameters
    ----------
    seed : int
        Plant seed, >= 0.
    trial : int
        Trial index, >= 0 (see :func:`bmc.trial.check_trial`).
    n : int
        Number of control instants.
    std : float
        Standard deviation, rad/s, >= 0; 0 when velocity noise is off.
    n_joints : int
        Number of joints, >= 1.

    Returns
    -------
    numpy.ndarray, shape (n, n_joints)
        Noise added to the measured velocity of each joint at each control instant, rad/s;
        all zeros when ``std`` is 0.
    """
    if std == 0.0:
        return np.zeros((n, n_joints))
    rng = np.random.default_rng(_streams(seed, trial)[1])
    return std * rng.standard_normal((n, n_joints))


@njit(cache=True)
def measure(q, qd, noise, q_step, v_step):
    """Measure one joint at one control instant: encoder rounding and velocity noise.

    Parameters
    ----------
    q : float
        True joint angle, rad.
    qd : float
        True joint velocity, rad/s.
    noise : float
        Velocity noise of this sample (from :func:`velocity_noise`), rad/s. A zero is not added,
        so a measured velocity is the true one, sign of zero included, when there is no noise.
    q_step : float
        Encoder count ``2π / counts``, rad; 0 for no quantisation.
    v_step : float
        Velocity resolution ``q_step / dt``, rad/s; used only when ``q_step > 0``.

    Returns
    -------
    q_m : float
        Measured angle, rad: ``q`` rounded to the nearest multiple of ``q_step``.
    qd_m : float
        Measured velocity, rad/s: ``qd + noise`` rounded to the nearest multiple of ``v_step``.
    """
    if noise != 0.0:
        qd = qd + noise
    if q_step > 0.0:
        q = np.floor(q / q_step + 0.5) * q_step
        qd = np.floor(qd / v_step + 0.5) * v_step
    return q, qd
