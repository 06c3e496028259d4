"""Compiled kernels: numba's ``njit``, or the plain Python functions where compiling does not pay.

Every loop kernel of bmc is decorated with :func:`njit` from here. numba spends ~0.2 s importing
and ~0.4 s loading cached machine code on the first call in a process: more than a one-target
``bmc compose`` computes. Under numba's own switch ``NUMBA_DISABLE_JIT=1`` the kernels run as the
Python functions they are, and numba is not even imported.
"""

from __future__ import annotations

import os

__all__ = ["INTERPRETED", "frozen", "njit", "prange"]

#: Whether kernels run as plain Python (``NUMBA_DISABLE_JIT=1`` in the environment at import).
INTERPRETED = os.environ.get("NUMBA_DISABLE_JIT", "0") == "1"

if INTERPRETED:
    prange = range
else:
    from numba import prange


def njit(*args, **options):
    """``numba.njit``, or the undecorated function when kernels run interpreted.

    Parameters
    ----------
    *args : callable, optional
        The function, when used as ``@njit`` without options.
    **options
        numba's options (``cache``, ``parallel``, ``error_model``, ...).

    Returns
    -------
    callable
        The compiled dispatcher, the function itself, or a decorator making one.
    """
    if INTERPRETED:
        return args[0] if args else (lambda function: function)
    import numba

    return numba.njit(*args, **options)


def frozen(array):
    """A read-only view of ``array`` (the array itself if it is read-only already).

    numba compiles a kernel once per argument type, and a read-only array is another type than a
    writable one: a kernel that receives both (arrays held by frozen dataclasses, and fresh ones)
    is compiled twice, ~0.5 s of CPU each on a clean cache. Callers that see both pass this.

    Parameters
    ----------
    array : numpy.ndarray

    Returns
    -------
    numpy.ndarray
        The same data, not writable.
    """
    if not array.flags.writeable:
        return array
    view = array.view()
    view.flags.writeable = False
    return view
