"""Zero-phase low-pass filtering shared by learning (the Q-filter) and robust composition."""

from __future__ import annotations

import functools

import numpy as np

from bmc.errors import BmcError
from bmc.numerics.compiled import njit

__all__ = ["zero_phase_lowpass"]


@functools.lru_cache(maxsize=16)
def _butter(order: int, cutoff_hz: float, fs: float) -> tuple[np.ndarray, np.ndarray, int]:
    # scipy.signal costs ~0.4 s to import: only a run that filters pays it.
    from scipy.signal import butter, sosfilt_zi

    # The same filter serves many calls (every ILC trial): design it, its state and padding once.
    sos = butter(order, cutoff_hz, fs=fs, output="sos")
    pad = 3 * (2 * len(sos) + 1 - min(int(np.sum(sos[:, 2] == 0)), int(np.sum(sos[:, 5] == 0))))
    return sos, sosfilt_zi(sos), pad


def zero_phase_lowpass(
    x, dt: float, cutoff_hz: float, *, order: int = 4, what: str = "cutoff_hz"
) -> np.ndarray:
    """Butterworth low-pass run forward and backward: no phase lag, magnitude squared.

    The same result as ``scipy.signal.sosfiltfilt(sos, x, axis=0)`` with its default odd padding
    (to rounding), with the filter's design and initial state cached and the sections compiled.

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
    _forward_backward(sos, zi, ext)
    return ext[pad:-pad].reshape(x.shape)


@njit(cache=True)
def _cascade(sos, zi, x, forward):  # pragma: no cover - compiled
    # Second-order sections in transposed direct form II, as scipy.signal.sosfilt, started from
    # the steady state of the first sample (zi scaled by it), in place.
    n, m = x.shape
    z = np.empty((sos.shape[0], 2))
    for c in range(m):
        first = x[0, c] if forward else x[n - 1, c]
        for s in range(sos.shape[0]):
            z[s, 0] = zi[s, 0] * first
            z[s, 1] = zi[s, 1] * first
        for k in range(n):
            i = k if forward else n - 1 - k
            v = x[i, c]
            for s in range(sos.shape[0]):
                y = sos[s, 0] * v + z[s, 0]
                z[s, 0] = sos[s, 1] * v - sos[s, 4] * y + z[s, 1]
                z[s, 1] = sos[s, 2] * v - sos[s, 5] * y
                v = y
            x[i, c] = v


@njit(cache=True)
def _forward_backward(sos, zi, x):  # pragma: no cover - compiled
    _cascade(sos, zi, x, True)
    _cascade(sos, zi, x, False)
