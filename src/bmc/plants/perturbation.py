"""Plant perturbations: the default arm with its links' masses, inertias and friction scaled.

A sweep (``bmc sweep``) runs the demo's pipeline on many arms near the default one, not only on
the one arm bmc ships: each task's plant is the condition's arm with each link's mass and inertia
(about its centre of mass) and each joint's friction (viscous and Coulomb alike) multiplied by a
factor, and joint 2's rotor inertia switched on or off. :class:`PerturbationRanges` draws such
factors from a seeded generator, uniform in ``[1 - r, 1 + r]`` (``r = 0.2`` by default: ±20 %).

The identity perturbation (every factor 1, rotor as the condition has it) leaves the arm's
constants bit for bit as they are: ``x · 1.0 == x`` in floating point.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from bmc.errors import BmcError
from bmc.plants.two_link import TwoLinkArm
from bmc.validation import number, per_joint, set_fields

__all__ = ["ROTOR_CHOICES", "Perturbation", "PerturbationRanges"]

#: What a perturbation does to joint 2's rotor inertia: keep the condition's, on, off, or draw
#: on or off with equal odds.
ROTOR_CHOICES = ("condition", "on", "off", "either")

# The factors a perturbation scales, in the order they are drawn (never reorder: the draws of a
# seed would change).
_FACTORS = ("mass", "inertia", "friction")


@dataclass(frozen=True)
class Perturbation:
    """Factors on the default arm's constants, one per link or joint, and the rotor switch.

    Parameters
    ----------
    mass : array_like, shape (2,)
        Factors on the links' masses, > 0 (dimensionless).
    inertia : array_like, shape (2,)
        Factors on the links' inertias about their centres of mass, > 0.
    friction : array_like, shape (2,)
        Factors on each joint's viscous and Coulomb (and so static) friction, > 0.
    rotor : bool or None
        Joint 2's rotor inertia on (``True``) or off (``False``); ``None`` keeps the condition's.

    Raises
    ------
    BmcError
        If a factor is not finite and > 0, or ``rotor`` is not a bool or None.
    """

    mass: np.ndarray = (1.0, 1.0)
    inertia: np.ndarray = (1.0, 1.0)
    friction: np.ndarray = (1.0, 1.0)
    rotor: bool | None = None

    def __post_init__(self) -> None:
        for name in _FACTORS:
            set_fields(self, **{name: per_joint(f"Perturbation.{name}", getattr(self, name), 2)})
        if self.rotor is not None and not isinstance(self.rotor, bool):
            raise BmcError(f"Perturbation.rotor: expected True, False or None, got {self.rotor!r}")

    def __eq__(self, other) -> bool:
        if not isinstance(other, Perturbation):
            return NotImplemented
        return self.rotor == other.rotor and all(
            np.array_equal(getattr(self, n), getattr(other, n)) for n in _FACTORS
        )

    def __hash__(self) -> int:
        return hash((self.rotor, *(tuple(getattr(self, n)) for n in _FACTORS)))

    @property
    def is_identity(self) -> bool:
        """Whether the perturbation leaves every arm as it is.

        Returns
        -------
        bool
        """
        return self.rotor is None and all(np.all(getattr(self, n) == 1.0) for n in _FACTORS)

    def apply(self, arm: TwoLinkArm) -> TwoLinkArm:
        """The arm with its constants scaled.

        Parameters
        ----------
        arm : TwoLinkArm
            The condition's arm.

        Returns
        -------
        TwoLinkArm
            Masses, link inertias, viscous and Coulomb friction times their factors; joint 2's
            rotor as :attr:`rotor` says (the arm's own when ``None``).
        """
        rotor = arm.joint2_rotor if self.rotor is None else self.rotor
        return replace(
            arm,
            mass=arm.mass * self.mass,
            inertia=arm.inertia * self.inertia,
            viscous=arm.viscous * self.friction,
            coulomb=arm.coulomb * self.friction,
            joint2_rotor=rotor,
        )

    def as_dict(self) -> dict:
        """The perturbation as plain values (a sweep's records and task definitions).

        Returns
        -------
        dict
            ``mass``, ``inertia``, ``friction`` (lists of two floats) and ``rotor`` (bool or
            None); :meth:`from_dict` reads it back exactly.
        """
        return {n: [float(v) for v in getattr(self, n)] for n in _FACTORS} | {"rotor": self.rotor}

    @classmethod
    def from_dict(cls, values: dict) -> Perturbation:
        """The perturbation of :meth:`as_dict`'s values.

        Parameters
        ----------
        values : dict
            ``mass``, ``inertia``, ``friction`` and ``rotor``.

        Returns
        -------
        Perturbation

        Raises
        ------
        BmcError
            If a key is missing or extra, or a value is refused.
        """
        keys = {*_FACTORS, "rotor"}
        if not isinstance(values, dict) or set(values) != keys:
            raise BmcError(
                f"Perturbation: expected the keys {', '.join(sorted(keys))}, got {values!r}"
            )
        return cls(**values)


@dataclass(frozen=True)
class PerturbationRanges:
    """How a sweep draws its perturbations: uniform factors around 1, the rotor switch.

    Parameters
    ----------
    mass, inertia, friction : float
        Half-widths ``r`` of the factors' ranges ``[1 - r, 1 + r]``, in [0, 0.9]
        (dimensionless); 0 leaves that constant as it is. Default 0.2 (±20 %).
    rotor : str
        One of :data:`ROTOR_CHOICES`: keep the condition's rotor (``condition``, default),
        ``on``, ``off``, or ``either`` (on or off with equal odds per draw).

    Raises
    ------
    BmcError
        If a half-width lies outside [0, 0.9] or ``rotor`` is not one of the choices.
    """

    mass: float = 0.2
    inertia: float = 0.2
    friction: float = 0.2
    rotor: str = "condition"

    def __post_init__(self) -> None:
        for name in _FACTORS:
            value = number(f"PerturbationRanges.{name}", getattr(self, name), low=0.0, high=0.9)
            set_fields(self, **{name: value})
        if self.rotor not in ROTOR_CHOICES:
            raise BmcError(
                f"PerturbationRanges.rotor: expected one of {', '.join(ROTOR_CHOICES)}, "
                f"got {self.rotor!r}"
            )

    def draw(self, rng: np.random.Generator) -> Perturbation:
        """One perturbation drawn from ``rng``.

        Every factor is drawn whatever its half-width (a half-width of 0 makes it 1), and the
        rotor's coin is always tossed, so that changing one range leaves the other draws as
        they were.

        Parameters
        ----------
        rng : numpy.random.Generator
            The generator (a sweep seeds one per seed and draw).

        Returns
        -------
        Perturbation
        """
        factors = {}
        for name in _FACTORS:
            half = getattr(self, name)
            factors[name] = 1.0 + half * (2.0 * rng.random(2) - 1.0)
        coin = bool(rng.random() < 0.5)
        rotor = {"condition": None, "on": True, "off": False, "either": coin}[self.rotor]
        return Perturbation(**factors, rotor=rotor)
