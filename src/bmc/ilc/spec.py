"""A learning spec: the motion's primitive, the controller, the law and the learner's settings."""

from __future__ import annotations

from dataclasses import dataclass, field

from bmc.control import HybridController
from bmc.errors import BmcError
from bmc.ilc.laws import (
    _check_type,
)
from bmc.ilc.learner import Learner
from bmc.motion.limits import JointLimits
from bmc.motion.motion import Motion
from bmc.motion.primitive import Primitive
from bmc.structure import PaperTwoLink, Structure
from bmc.trial import Reference
from bmc.validation import number

__all__ = ["IlcSpec"]


# The learning spec (TOML)


@dataclass(frozen=True, eq=False)
class IlcSpec:
    """A learning spec: the motions to learn and how (the format of ``bmc learn`` and ``bmc ilc``).

    Parameters
    ----------
    primitive : Primitive
        The shared primitive.
    motions : tuple of Motion
        The motions to learn; names unique.
    controller : HybridController
        Gains and torque limit of eq. (2).
    rate_hz : float
        Control rate, Hz.
    learner : Learner
        Law and settings.
    source : str
        The spec's text (kept with checkpoints and sessions).
    structure : Structure, optional
        The structure the learned basis set is composed under (the spec's ``[structure]``
        table, as in a basis manifest); the paper's by default.
    joint_limits : JointLimits, optional
        The arm's joint range; every motion must stay within it. The learned basis set
        carries it (its manifest), for the programs composed from it. None: no limits given.
    """

    primitive: Primitive
    motions: tuple[Motion, ...]
    controller: HybridController
    rate_hz: float
    learner: Learner
    source: str = ""
    structure: Structure = field(default_factory=PaperTwoLink)
    joint_limits: JointLimits | None = None

    def __post_init__(self) -> None:
        names = [m.name for m in self.motions]
        if not names or len(set(names)) != len(names) or not all(names):
            raise BmcError(
                f"IlcSpec.motions: expected one or more motions with unique names, got {names}"
            )
        nj = self.controller.n_joints
        for m in self.motions:
            if m.n_joints != nj:
                raise BmcError(
                    f"IlcSpec.motions: motion {m.name!r} has {m.n_joints} joints; expected "
                    f"{nj}, the controller's"
                )
        if self.learner.n_joints != nj:
            raise BmcError(
                f"IlcSpec.learner: its law learns {self.learner.n_joints} joints; expected {nj}, "
                "the controller's"
            )
        number("IlcSpec.rate_hz", self.rate_hz, low=0.0, low_open=True)
        _check_type("IlcSpec", "structure", self.structure, Structure)
        for m in self.motions:
            self.structure.check_motion(m, f"IlcSpec motion {m.name!r}")
        if self.joint_limits is not None:
            _check_type("IlcSpec", "joint_limits", self.joint_limits, JointLimits)
            for m in self.motions:
                self.joint_limits.check(m, f"motion {m.name!r}")

    def reference(self, motion: Motion) -> Reference:
        """The reference of a motion at the control rate (``Motion.sample``).

        Parameters
        ----------
        motion : Motion
            One of the spec's motions.

        Returns
        -------
        Reference
        """
        traj = motion.sample(self.rate_hz)
        return Reference(traj.t, traj.q, traj.qd, dt=1.0 / self.rate_hz, qdd=traj.qdd)

    def motion(self, name: str | None) -> Motion:
        """The motion named ``name``; the only one when ``name`` is ``None``.

        Parameters
        ----------
        name : str or None
            Motion name.

        Returns
        -------
        Motion
        """
        if name is None:
            if len(self.motions) != 1:
                raise BmcError(
                    f"spec has {len(self.motions)} motions "
                    f"({', '.join(m.name for m in self.motions)}); name one with --motion"
                )
            return self.motions[0]
        for m in self.motions:
            if m.name == name:
                return m
        raise BmcError(
            f"motion {name!r} not in the spec ({', '.join(m.name for m in self.motions)})"
        )
