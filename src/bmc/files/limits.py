"""The joint-limit keys of specs and basis manifests: ``joint_min_deg`` and ``joint_max_deg``."""

from __future__ import annotations

import numpy as np

from bmc.errors import BmcError, FileFormatError
from bmc.files.toml import _Table
from bmc.motion.limits import JointLimits

__all__ = ["joint_limit_keys", "read_joint_limits"]


def read_joint_limits(table: _Table, n_joints: int | None, where: str) -> JointLimits | None:
    """The joint limits of a TOML table: both keys, or neither.

    Parameters
    ----------
    table : _Table
        The table holding the keys (a spec's ``[controller]``, a manifest's top level).
    n_joints : int or None
        Joints expected, one number per joint in each key; any when ``None``.
    where : str
        The table, for the messages and the limits' ``source``.

    Returns
    -------
    JointLimits or None
        ``None`` when neither key is given.

    Raises
    ------
    FileFormatError
        One key without the other, a wrong length, or a lowest angle not below the highest.
    """
    what = "degrees, one per joint"
    low = table.get("joint_min_deg", "numbers", what, required=False, length=n_joints)
    high = table.get("joint_max_deg", "numbers", what, required=False, length=n_joints)
    if low is None and high is None:
        return None
    if low is None or high is None:
        keys = ("joint_min_deg", "joint_max_deg")
        given, missing = keys if high is None else keys[::-1]
        raise FileFormatError(
            f"{where}: {given} without {missing}; expected both (the arm's joint range) or neither"
        )
    if len(low) != len(high):
        raise FileFormatError(
            f"{where}.joint_max_deg: expected {len(low)} numbers, as many as joint_min_deg, "
            f"got {len(high)}"
        )
    try:
        return JointLimits.from_degrees(low, high, source=f"{where} joint_min_deg, joint_max_deg")
    except BmcError as exc:
        raise FileFormatError(f"{where}: {exc}") from None


def joint_limit_keys(limits: JointLimits | None) -> dict:
    """The keys :func:`read_joint_limits` reads, for a document to write; none without limits.

    Parameters
    ----------
    limits : JointLimits or None

    Returns
    -------
    dict
        ``joint_min_deg`` and ``joint_max_deg``, lists of float, degrees.
    """
    if limits is None:
        return {}
    return {
        "joint_min_deg": [float(x) for x in np.rad2deg(limits.low)],
        "joint_max_deg": [float(x) for x in np.rad2deg(limits.high)],
    }
