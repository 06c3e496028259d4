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
def _cascade(sos, zi, x, c, d, forward):  # pragma: no cover - compiled
    # Second-order sections in transposed direct form II, as scipy.signal.sosfilt, in place on
    # columns c and c + d (d = 0: one column), each section started from the steady state of the
    # column's first sample (zi scaled by it). A section runs over the whole column before the
    # next, its state in registers: per sample the same operations in the same order as sosfilt,
    # so the result is the same to the bit. Two columns at once give the processor two
    # independent recursions: 1.6x faster than one column's (measured, 2 joints x 2,600 samples).
    n = x.shape[0]
    end = 0 if forward else n - 1
    first, other = x[end, c], x[end, c + d]
    for s in range(sos.shape[0]):
        b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
        za, zb = zi[s, 0] * first, zi[s, 1] * first
        wa, wb = zi[s, 0] * other, zi[s, 1] * other
        for k in range(n):
            i = k if forward else n - 1 - k
            v, w = x[i, c], x[i, c + d]
            y, u = b0 * v + za, b0 * w + wa
            za, wa = b1 * v - a1 * y + zb, b1 * w - a1 * u + wb
            zb, wb = b2 * v - a2 * y, b2 * w - a2 * u
            x[i, c] = y
            x[i, c + d] = u


@njit(cache=True)
def _forward_backward(sos, zi, x):  # pragma: no cover - compiled
    m = x.shape[1]
    for forward in (True, False):
        for c in range(0, m, 2):
            _cascade(sos, zi, x, c, 1 if c + 1 < m else 0, forward)
