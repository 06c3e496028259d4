"""Zero-phase low-pass filtering shared by learning (the Q-filter) and robust composition."""

from __future__ import annotations

import functools

import numpy as np
from scipy.signal import butter, sosfilt, sosfilt_zi

from bmc.errors import BmcError

__all__ = ["zero_phase_lowpass"]


@functools.lru_cache(maxsize=16)
def _butter(order: int, cutoff_hz: float, fs: float) -> tuple[np.ndarray, np.ndarray, int]:
    # The same filter serves many calls (every ILC trial): design it, its state and padding once.
    sos = butter(order, cutoff_hz, fs=fs, output="sos")
    pad = 3 * (2 * len(sos) + 1 - min(int(np.sum(sos[:, 2] == 0)), int(np.sum(sos[:, 5] == 0))))
    return sos, sosfilt_zi(sos), pad


def zero_phase_lowpass(
    x, dt: float, cutoff_hz: float, order: int = 4, what: str = "cutoff_hz"
) -> np.ndarray:
    """Butterworth low-pass run forward and backward: no phase lag, magnitude squared.

    The same result as ``scipy.signal.sosfiltfilt(sos, x, axis=0)`` with its default odd padding,
    with the filter's design and initial state cached.

    Parameters
    ----------
    x : array_like, shape (N,) or (N, n)
        Samples at a uniform spacing ``dt``, time-major.
    dt : float
        Sample period, s.
    cutoff_hz : float
        Cutoff frequency, Hz, below the Nyquist frequency ``1 / (2 dt)``.
    order : int, optional
        Butterworth order.
    what : str, optional
        Name of the cutoff's field, for the message.

    Returns
    -------
    numpy.ndarray
        Same shape as ``x``.
    """
    x = np.asarray(x, dtype=float)
    nyquist = 0.5 / dt
    if not (0.0 < cutoff_hz < nyquist):
        raise BmcError(
            f"{what}: expected a cutoff in (0, {nyquist:g}) Hz, below the Nyquist frequency, "
            f"got {cutoff_hz!r}"
        )
    sos, zi, pad = _butter(int(order), float(cutoff_hz), 1.0 / dt)
    if x.shape[0] <= pad:
        raise BmcError(f"zero-phase filter: expected more than {pad} samples, got {x.shape[0]}")
    flat = x.reshape(x.shape[0], -1)
    # Odd extension at both ends, as sosfiltfilt's default padding.
    ext = np.concatenate(
        (2 * flat[0] - flat[pad:0:-1], flat, 2 * flat[-1] - flat[-2 : -pad - 2 : -1])
    )
    y = sosfilt(sos, ext, axis=0, zi=zi[:, :, None] * ext[0])[0]
    y = sosfilt(sos, y[::-1], axis=0, zi=zi[:, :, None] * y[-1])[0]
    return y[::-1][pad:-pad].reshape(x.shape)
