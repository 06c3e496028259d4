"""The constants of eq. (5): the two-link arm's inertia, viscous and Coulomb friction constants."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmc.errors import BmcError

__all__ = ["PaperParameters"]


@dataclass(frozen=True)
class PaperParameters:
    """The unknown constants of eq. (5): inertia ``a11, a22, a``, friction ``d1, d2, rho1, rho2``.

    Parameters
    ----------
    a11, a22, a : float
        Inertia constants of eq. (4), kg·m².
    d1, d2 : float
        Viscous friction, N·m·s/rad.
    rho1, rho2 : float
        Coulomb friction, N·m.
    """

    a11: float
    a22: float
    a: float
    d1: float
    d2: float
    rho1: float
    rho2: float

    def __post_init__(self) -> None:
        for name in ("a11", "a22", "a", "d1", "d2", "rho1", "rho2"):
            value = getattr(self, name)
            if not np.isfinite(value):
                raise BmcError(f"PaperParameters.{name}: expected a finite number, got {value!r}")

    def as_array(self) -> np.ndarray:
        """Return ``[a11, a, a22, a, d1, d2, rho1, rho2]``-ordered constants of eq. (22).

        Returns
        -------
        numpy.ndarray
            Shape ``(8,)``: the constant factor of each entry of ``p(t)`` in eq. (22).
        """
        return np.array(
            [self.a11, self.a, self.a22, self.a, self.d1, self.d2, self.rho1, self.rho2]
        )
