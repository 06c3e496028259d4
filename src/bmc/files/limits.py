"""The joint-limit keys of specs and basis manifests: ``joint_min_deg`` and ``joint_max_deg``."""

from __future__ import annotations

import numpy as np

from bmc.errors import BmcError, FileFormatError
from bmc.files.toml import _FILE_DIGITS, _Table
from bmc.motion.limits import JointLimits
from bmc.numerics.rounding import significant
from bmc.validation import ordered_bounds

__all__ = ["joint_limit_keys", "read_joint_limits"]


def read_joint_limits(
    table: _Table, n_joints: int | None, *, source: str | None = None
) -> JointLimits | None:
    """The joint limits of a TOML table: both keys, or neither.

    Parameters
    ----------
    table : _Table
        The table holding the keys (a spec's ``[controller]``, a manifest's top level).
    n_joints : int or None
        Joints expected, one number per joint in each key; any when ``None``.
    source : str, optional
        The file the keys were written in, when not the table's own (a saved table's
        manifest), for the limits' messages.

    Returns
    -------
    JointLimits or None
        ``None`` when neither key is given.

    Raises
    ------
    FileFormatError
        One key without the other, a wrong length, or a lowest angle not below the highest.
    """
    where, what = table.where, "degrees, one per joint"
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
        ordered_bounds(where, "joint_min_deg", "joint_max_deg", low, high, strict=True)
        return JointLimits.from_degrees(
            low, high, source=f"{source or where}.joint_min_deg/joint_max_deg"
        )
    except BmcError as exc:
        raise FileFormatError(str(exc)) from None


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
    # To the files' digits: -170.75 deg read and written again is -170.75, not -170.75000000000003.
    return {
        "joint_min_deg": significant(np.rad2deg(limits.low), _FILE_DIGITS),
        "joint_max_deg": significant(np.rad2deg(limits.high), _FILE_DIGITS),
    }
