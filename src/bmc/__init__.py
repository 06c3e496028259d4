"""bmc: feedforward joint torques by basis-motion torque composition (Sekimoto, Kawamura et al.).

Arrays are time-major, ``(N, n_joints)``; stacks of motions are ``(n_motions, N, n_joints)``.
Units are SI inside (rad, rad/s, N·m, s); degrees appear only at the edges, in names that say so.
"""

from bmc.errors import BmcError, DegenerateBasisError, FileFormatError, OutsideClassError

__version__ = "0.1.0"

__all__ = [
    "BmcError",
    "DegenerateBasisError",
    "FileFormatError",
    "OutsideClassError",
    "__version__",
]
