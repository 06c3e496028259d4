"""Friction the structure does not know: a dictionary of velocity functions with constant weights.

Eq. (5) models each joint's friction as ``d q̇ + rho sgn(q̇)``; the paper's structure (eq. 22)
and the model structure carry exactly these two terms. A real joint adds a static (Stribeck)
rise at low speed and a smooth passage through zero, which no constant of eq. (5) expresses.
Whatever its law, joint ``j``'s friction is a fixed function of its own velocity; here its part
beyond viscous and Coulomb is written as

``f_j(q̇_j) = Σ_k θ_jk g_k(q̇_j)``

with known functions ``g_k`` and unknown constants ``θ_jk``. Along a motion of the class the
velocity is known, ``q̇_j(t) = s_j alpha(t) eta_dot(t)``, so each ``g_k(q̇_j(t))`` is a known
column and ``θ`` enters the torque of every motion like the model structure's gravity constants:
eq. (19) becomes ``tau_x = N_x1 p + N_x2 ∫p + F_x θ``. The constants are the same for every
motion and instant, so they are fitted once from the redundancy of a basis set
(:func:`bmc.basis.fit_friction`), not instant by instant.

The dictionary: per characteristic speed ``v_k``, a Gaussian ``sgn(v) exp(-(v/v_k)²)`` (the
Stribeck law with exponent 2) and an exponential ``sgn(v) exp(-|v|/v_k)`` (exponent 1, and the
tail of a smoothed Coulomb step such as ``rho tanh(v/eps)``, which departs from ``rho sgn(v)``
by about ``2 rho exp(-2|v|/eps)``). Every function is odd, bounded and vanishes at high speed, so
the viscous and Coulomb terms stay the structure's. On speeds a factor 2 apart from 1 mrad/s to
0.5 rad/s (:data:`DEFAULT_SPEEDS_RAD_S`), the dictionary represents a Stribeck law of any
characteristic speed in that range to about 2 % of its static excess, and in combination with the
exponentials far better (the tests measure it); closer speeds fit better but make the fit of
``θ`` ill conditioned (measured on Table I plus one to four motions: condition 7e7-1e11 at a
factor of √2 against 9e2-1e3 at 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmc.errors import BmcError
from bmc.motion.motion import Motion
from bmc.validation import finite_array, set_fields

__all__ = ["DEFAULT_SPEEDS_RAD_S", "FrictionDictionary", "check_friction"]

#: Characteristic speeds of the default dictionary, rad/s: 1 mrad/s to 0.512 rad/s, a factor 2
#: apart. Below 1 mrad/s an encoder of 2^17 counts at 1 kHz resolves no speed at all; above
#: 0.5 rad/s a Stribeck rise is no longer "static" friction.
DEFAULT_SPEEDS_RAD_S = tuple(float(v) for v in 1e-3 * 2.0 ** np.arange(10))


@dataclass(frozen=True)
class FrictionDictionary:
    """Known friction functions of each joint's velocity, weighted by unknown constants.

    Parameters
    ----------
    speeds_rad_s : sequence of float
        Characteristic speeds ``v_k``, rad/s, > 0, strictly increasing. Each gives two functions,
        ``sgn(v) exp(-(v/v_k)²)`` and ``sgn(v) exp(-|v|/v_k)``.
    """

    speeds_rad_s: tuple[float, ...] = DEFAULT_SPEEDS_RAD_S

    def __post_init__(self) -> None:
        speeds = finite_array("friction_speeds_rad_s", self.speeds_rad_s, (None,))
        if speeds.size == 0 or np.any(speeds <= 0) or np.any(np.diff(speeds) <= 0):
            raise BmcError(
                "friction_speeds_rad_s: expected one or more speeds > 0 rad/s, strictly "
                f"increasing, got {speeds.tolist()}"
            )
        set_fields(self, speeds_rad_s=tuple(float(v) for v in speeds))

    @property
    def n_functions(self) -> int:
        """Functions per joint, ``2 len(speeds_rad_s)``.

        Returns
        -------
        int
        """
        return 2 * len(self.speeds_rad_s)

    def functions(self, qd: np.ndarray) -> np.ndarray:
        """Every function of the dictionary at joint velocities ``qd``.

        Parameters
        ----------
        qd : numpy.ndarray, shape (N, n_joints)
            Joint velocities, rad/s.

        Returns
        -------
        numpy.ndarray, shape (N, n_joints, n_functions)
            The Gaussians first, then the exponentials, each in the order of ``speeds_rad_s``.
            Zero at ``qd = 0`` (``sgn 0 = 0``, as the Coulomb column of eq. 20).
        """
        qd = np.asarray(qd, dtype=float)
        ratio = np.abs(qd)[..., None] / np.asarray(self.speeds_rad_s)
        both = np.concatenate((np.exp(-(ratio**2)), np.exp(-ratio)), axis=-1)
        return both * np.sign(qd)[..., None]

    def columns(self, motion: Motion, t: np.ndarray) -> np.ndarray:
        """``F_x(t)``: the columns that multiply ``θ`` in the torque of ``motion``.

        Parameters
        ----------
        motion : Motion
            Any motion of the class.
        t : numpy.ndarray, shape (N,)
            Primitive times, s.

        Returns
        -------
        numpy.ndarray, shape (N, n_joints, n_joints n_functions)
            Block diagonal: joint ``j``'s row holds its functions in columns
            ``j n_functions … (j + 1) n_functions − 1``; ``θ`` is ordered alike.
        """
        values = self.functions(motion.at_primitive_time(np.asarray(t, dtype=float)).qd)
        size, nj, k = values.shape
        out = np.zeros((size, nj, nj * k))
        for j in range(nj):
            out[:, j, j * k : (j + 1) * k] = values[:, j]
        return out

    def torque(self, coefficients: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The friction beyond viscous and Coulomb, ``Σ_k θ_jk g_k(q̇_j)``, N·m.

        Parameters
        ----------
        coefficients : numpy.ndarray, shape (n_joints, n_functions)
            ``θ``, N·m.
        qd : numpy.ndarray, shape (N, n_joints)
            Joint velocities, rad/s.

        Returns
        -------
        numpy.ndarray, shape (N, n_joints)
        """
        return np.einsum("njk,jk->nj", self.functions(qd), coefficients)

    def names(self, n_joints: int) -> tuple[str, ...]:
        """Names of the entries of ``θ``, in order (``"joint1 gauss(0.001 rad/s)"``…).

        Parameters
        ----------
        n_joints : int
            Number of joints.

        Returns
        -------
        tuple of str
        """
        kinds = [f"gauss({v:.3g} rad/s)" for v in self.speeds_rad_s]
        kinds += [f"exp({v:.3g} rad/s)" for v in self.speeds_rad_s]
        return tuple(f"joint{j + 1} {k}" for j in range(n_joints) for k in kinds)


def check_friction(owner: str, friction) -> None:
    """Raise :class:`~bmc.errors.BmcError` unless ``friction`` is a dictionary or ``None``.

    Parameters
    ----------
    owner : str
        The structure, for the message (``"PaperTwoLink"``).
    friction : object
        The value of its ``friction`` field.
    """
    if friction is not None and not isinstance(friction, FrictionDictionary):
        raise BmcError(
            f"{owner}.friction: expected a FrictionDictionary or None, "
            f"got {type(friction).__name__}"
        )
