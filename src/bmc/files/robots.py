"""Real arms' URDFs from the ``example-robot-data`` package (the optional extra ``robots``).

``example-robot-data`` (``pip install .[robots]``) ships the URDFs that the Pinocchio ecosystem
uses for real robots, with the manufacturers' and community inertial parameters. bmc finds them
where pip installed the package (its own file list, :mod:`importlib.metadata`): no network, no
copy of the models in this repository.

Two arms are named here (:data:`ROBOTS`): the Universal Robots UR5 (six revolute joints) and the
Franka Emika Panda (seven revolute arm joints and two prismatic fingers).
:func:`robot_urdf` gives the package's own file; :func:`write_arm_urdf` writes the arm's
dynamics alone, for a structure or a simulator: the unactuated joints (the Panda's fingers)
fixed at their zero, so their links ride on the hand as one rigid body, and the visual and
collision geometry dropped (meshes carry no dynamics; the inertials stay as they are).
"""

from __future__ import annotations

import importlib.metadata
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from bmc.errors import BmcError
from bmc.files.atomic import atomic_write
from bmc.plants.conditions import ROBOT_NAMES
from bmc.validation import number

__all__ = ["ROBOTS", "Robot", "robot_urdf", "write_arm_urdf"]

# The distribution, and where its wheel puts the robots (cmeel's prefix inside site-packages).
_DISTRIBUTION = "example-robot-data"
_ROBOTS_DIR = "cmeel.prefix/share/example-robot-data/robots"


@dataclass(frozen=True)
class Robot:
    """An arm of ``example-robot-data``.

    Parameters
    ----------
    urdf : str
        The URDF's path inside the package's ``robots`` folder.
    locked : tuple of str
        Moving joints that are not arm joints (grippers): :func:`write_arm_urdf` fixes them.
    """

    urdf: str
    locked: tuple[str, ...] = ()


#: The arms bmc names (:data:`bmc.plants.conditions.ROBOT_NAMES`, which the command line offers):
#: ``ur5`` (6 joints) and ``panda`` (7 arm joints; its two fingers locked).
ROBOTS = dict(
    zip(
        ROBOT_NAMES,
        (
            Robot("ur_description/urdf/ur5_robot.urdf"),
            Robot(
                "panda_description/urdf/panda.urdf", ("panda_finger_joint1", "panda_finger_joint2")
            ),
        ),
        strict=True,
    )
)


def robot_urdf(name: str) -> Path:
    """The URDF of a named arm, where ``example-robot-data`` is installed.

    Parameters
    ----------
    name : str
        A key of :data:`ROBOTS`.

    Returns
    -------
    pathlib.Path
        The package's own file (meshes referenced as ``package://``; Pinocchio's dynamics do not
        read them).

    Raises
    ------
    BmcError
        If the name is unknown, or the package is not installed (the message names the extra).
    """
    if name not in ROBOTS:
        raise BmcError(f"robot: expected one of {', '.join(ROBOTS)}, got {name!r}")
    try:
        dist = importlib.metadata.distribution(_DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        raise BmcError(
            f"robot {name!r}: needs the example-robot-data package: pip install .[robots]"
        ) from None
    path = Path(str(dist.locate_file(f"{_ROBOTS_DIR}/{ROBOTS[name].urdf}")))
    if not path.is_file():
        raise BmcError(
            f"robot {name!r}: example-robot-data {dist.version} has no {ROBOTS[name].urdf}; "
            "reinstall it: pip install .[robots]"
        )
    return path


def write_arm_urdf(
    name: str,
    out: str | os.PathLike,
    *,
    mass_scale: float = 1.0,
    inertia_scale: float = 1.0,
) -> Path:
    """Write a named arm's URDF with its dynamics only: grippers fixed, no geometry.

    The joints of :attr:`Robot.locked` become ``fixed`` at their zero position (their links
    join the hand's rigid body, inertials kept), their ``<mimic>`` and ``<limit>`` dropped; every
    ``<visual>`` and ``<collision>`` element is removed. Everything else is the package's file,
    unless the scales make it a *guess* of the arm (as a CAD model's inertials would be): every
    link's mass times ``mass_scale``, its inertia tensor about the centre of mass times
    ``inertia_scale``, the centres of mass where they are.

    Parameters
    ----------
    name : str
        A key of :data:`ROBOTS`.
    out : path-like
        The URDF to write (replaced whole, or left as it was).
    mass_scale, inertia_scale : float, optional
        Factors (> 0) on every ``<mass value>`` and every ``<inertia>`` entry; 1 keeps the
        package's values.

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    BmcError
        As :func:`robot_urdf`, or if the file cannot be parsed or written.
    """
    number("write_arm_urdf.mass_scale", mass_scale, low=0.0, low_open=True)
    number("write_arm_urdf.inertia_scale", inertia_scale, low=0.0, low_open=True)
    source = robot_urdf(name)
    try:
        tree = ET.parse(source)
    except ET.ParseError as exc:
        raise BmcError(f"robot {name!r}: {source}: not readable XML ({exc})") from None
    root = tree.getroot()
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    for element in root.iter("mass"):
        element.set("value", repr(float(element.get("value", "0")) * mass_scale))
    for element in root.iter("inertia"):
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            element.set(key, repr(float(element.get(key, "0")) * inertia_scale))
    locked = set(ROBOTS[name].locked)
    for joint in root.findall("joint"):  # the robot's joints, not a <transmission>'s
        if joint.get("name") in locked:
            joint.set("type", "fixed")
            for tag in ("mimic", "limit", "axis", "dynamics"):
                for element in joint.findall(tag):
                    joint.remove(element)
            locked.discard(joint.get("name"))
    if locked:
        raise BmcError(f"robot {name!r}: {source} has no joint {sorted(locked)[0]!r} to lock")
    out = Path(out)
    try:
        atomic_write(out, ET.tostring(root, encoding="unicode", xml_declaration=True))
    except OSError as exc:
        raise BmcError(f"robot {name!r}: cannot write {out}: {exc.strerror or exc}") from None
    return out
