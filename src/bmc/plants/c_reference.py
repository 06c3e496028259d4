"""The analytic plant's trial loop in plain C, compiled at run time: a benchmark reference.

``data/bench/two_link_trial.c`` is :func:`bmc.plants.analytic._trial_loop` written in C with the
same operations in the same order (eq. 1 with the inertia of eq. 4, the controller of eq. 2, the
sensor model, RK4 with the torque held over each period). :func:`compile_trial_loop` builds it
with the system C compiler (``cc -O2``) in a temporary folder and loads it with :mod:`ctypes`;
:class:`CReferencePlant` is the analytic plant running that loop. It is what a trial of the arm
costs without an interpreter: ``bmc bench`` times it (``c_trial_ms``) and the demo's time is
reported as a multiple of it. Nothing else runs it.
"""

from __future__ import annotations

import ctypes
import functools
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from bmc.errors import BmcError
from bmc.plants.analytic import AnalyticPlant

__all__ = ["CReferencePlant", "CTrialLoop", "c_compiler", "compile_trial_loop"]

# Kept as written: contracting a·b + c into one fused multiply-add (the default where the target
# has one) would round differently from the numba loop, which does not contract.
_FLAGS = ("-O2", "-ffp-contract=off", "-shared", "-fPIC")
_SOURCE = "two_link_trial.c"
# Positions of the array arguments in AnalyticPlant.loop_arguments; the rest are scalars.
_LONGS = (10,)
_DOUBLES = (11, 12, 13)


def c_compiler() -> str | None:
    """The system C compiler: ``$CC`` if set, else ``cc`` on the ``PATH``; ``None`` if absent.

    Returns
    -------
    str or None
        The compiler's path.
    """
    name = os.environ.get("CC") or "cc"
    return shutil.which(name)


@dataclass(frozen=True, eq=False)
class CTrialLoop:
    """The compiled C trial loop: called with :meth:`AnalyticPlant.loop_arguments`.

    Parameters
    ----------
    function : ctypes function
        ``bmc_two_link_trial`` of the loaded library.
    """

    function: Callable

    def __call__(self, *args) -> int:
        """Run one trial in place on the loop's arguments; the first non-finite sample or -1.

        Parameters
        ----------
        *args
            :meth:`AnalyticPlant.loop_arguments`: float64 arrays, C-contiguous, ``(N, 2)`` series.

        Returns
        -------
        int
        """
        return self.bind(*args)()

    def bind(self, *args) -> Callable[[], int]:
        """The loop with its arguments converted once: a call without conversions, for timing.

        Parameters
        ----------
        *args
            As for :meth:`__call__`; the arrays must outlive the returned callable.

        Returns
        -------
        callable
            Runs the trial in place, returns the first non-finite sample or -1.
        """
        n = args[3].shape[0]
        converted = [ctypes.c_long(n)]
        for i, value in enumerate(args):
            if i in _LONGS:
                converted.append(ctypes.c_long(int(value)))
            elif i in _DOUBLES:
                converted.append(ctypes.c_double(float(value)))
            else:
                converted.append(ctypes.c_void_p(_array(value, i).ctypes.data))
        return functools.partial(self.function, *converted)


@functools.cache
def compile_trial_loop() -> CTrialLoop | None:
    """Compile and load the C trial loop, once per process.

    Returns
    -------
    CTrialLoop or None
        ``None`` when there is no C compiler (:func:`c_compiler`).

    Raises
    ------
    BmcError
        If the compiler is present but fails (its first line of output in the message).
    """
    compiler = c_compiler()
    if compiler is None:
        return None
    source = resources.files("bmc").joinpath("data", "bench", _SOURCE)
    # The loaded library stays mapped after its file is gone, so the folder is removed at once.
    with tempfile.TemporaryDirectory(prefix="bmc-c-") as folder, resources.as_file(source) as src:
        library = Path(folder) / "two_link_trial.so"
        done = subprocess.run(
            [compiler, *_FLAGS, "-o", str(library), str(src), "-lm"],
            capture_output=True,
            text=True,
            check=False,
        )
        if done.returncode != 0:
            first = (done.stderr or done.stdout).strip().splitlines()[:1] or ["no output"]
            raise BmcError(f"C reference: {compiler} failed on {_SOURCE}: {first[0]}")
        function = ctypes.CDLL(str(library)).bmc_two_link_trial
    function.restype = ctypes.c_long
    function.argtypes = [ctypes.c_long] + [
        ctypes.c_long if i in _LONGS else ctypes.c_double if i in _DOUBLES else ctypes.c_void_p
        for i in range(21)
    ]
    return CTrialLoop(function)


@dataclass(frozen=True, eq=False)
class CReferencePlant(AnalyticPlant):
    """:class:`~bmc.plants.analytic.AnalyticPlant` whose trial loop is the plain C one.

    It checks the C loop against the numba one (the same trials, to rounding); ``bmc bench``
    times its loop as ``c_trial_ms``.

    Parameters
    ----------
    arm : TwoLinkArm
        As for the analytic plant.
    conditions : PlantConditions
        As for the analytic plant.
    substeps : int
        As for the analytic plant.

    Raises
    ------
    BmcError
        If there is no C compiler, or it fails.
    """

    loop: CTrialLoop = field(init=False, repr=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        loop = compile_trial_loop()
        if loop is None:
            raise BmcError("CReferencePlant: expected a C compiler (cc or $CC), found none")
        object.__setattr__(self, "loop", loop)

    def _run_loop(self, args: tuple) -> int:
        return self.loop(*args)


def _array(value, position: int) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype != np.float64 or not arr.flags.c_contiguous:
        raise BmcError(
            f"C reference: argument {position}: expected a C-contiguous float64 array, "
            f"got {arr.dtype} {'C' if arr.flags.c_contiguous else 'strided'}"
        )
    return arr
