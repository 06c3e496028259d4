"""The names of the simulated plants and their conditions, without importing a plant.

The command line offers these names as choices and in its help before it runs anything, so they
live here, apart from the numerical code: :mod:`bmc.plants.analytic`, :mod:`bmc.experiments.learn`
and :mod:`bmc.experiments.demo` import them from this module, and ``bmc --help`` imports only it.
"""

from __future__ import annotations

__all__ = [
    "ALL_CONDITIONS",
    "DEMO_CONDITIONS",
    "DEMO_TRIALS",
    "MUJOCO_CONDITION",
    "PLANTS",
    "ROBOT_NAMES",
]

#: The simulated plants: bmc's analytic arm, or a MuJoCo model (``--plant``).
PLANTS = ("analytic", "mujoco")

#: The real arms of ``bmc demo --robot`` (:data:`bmc.files.robots.ROBOTS`' keys, in its order).
ROBOT_NAMES = ("ur5", "panda")

#: The named conditions of the analytic arm (:func:`bmc.plants.analytic.demo_plant`): the
#: robustness matrix of the default ``bmc demo``.
DEMO_CONDITIONS = ("paper", "noise", "stribeck", "friction", "rotor", "realistic")

#: The demo's MuJoCo condition: the MJCF with frictionloss and armature on, no noise
#: (``--plant mujoco``).
MUJOCO_CONDITION = "mujoco"

#: Every condition :func:`bmc.experiments.demo.run` accepts.
ALL_CONDITIONS = (*DEMO_CONDITIONS, MUJOCO_CONDITION)

#: Trial budget of every learning run in the demo (basis motions and targets alike). The shipped
#: spec's 40 leave the slow ending of Case 1 (dr/dt = 2.5 at t = T) at ~6x the oracle's velocity
#: error; at 100 every run reaches its floor or stops on convergence first.
DEMO_TRIALS = 100
