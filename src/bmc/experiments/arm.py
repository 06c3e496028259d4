"""Beyond the paper's arm: the whole pipeline on a three-joint arm in MuJoCo, under gravity.

The arm is the shipped ``bmc/data/planar3.xml`` (:data:`bmc.plants.mujoco.SHIPPED_MODELS`): three
hinges in a vertical plane, so gravity acts on every joint, with joint damping, MuJoCo's
dry-friction ``frictionloss`` and rotor ``armature``. Its structure comes from the MJCF's
kinematics alone (:class:`~bmc.structure.ModelStructure` with rotor-inertia, viscous and Coulomb
columns and gravity: 25 unknowns, nine motions at least); the inertial parameters are never given
to composition. The ten basis motions, the structure, the controller and the learner are in
``bmc/data/planar3_basis.toml`` (:func:`arm_spec_path`), the three targets (Table II's
nonlinear time scales on three joints) in :func:`arm_targets`.

On the plant (the ``noise`` sensor conditions: encoder quantisation, velocity noise, friction
drift), each basis motion is learned by ILC; the targets are then run, each on the same
evaluation trial, with the feedforwards of :mod:`bmc.experiments.demo` that apply to any arm:
``BMC_plain`` (eq. 26), ``BMC`` (robust composition), ``CTM`` (the model's physical parameters
estimated by least squares from the basis-motion logs, :func:`bmc.identify.estimate_model`),
``ILC`` on the target, ``PD`` and the ``oracle`` (MuJoCo's inverse dynamics).

Beside them, the composition's own error: exact basis torques (MuJoCo's inverse dynamics with
``frictionloss`` off, which the structure holds exactly) compose the targets' exact torques to
:attr:`ArmResult.exact_error` of peak.

Real arms (``run_arm(robot="ur5")``, ``"panda"``; ``bmc demo --robot``): the same pipeline on an
arm of ``example-robot-data`` (the ``robots`` extra, :mod:`bmc.files.robots`), compiled by MuJoCo
from its arm-only URDF (:func:`bmc.plants.mujoco.compile_urdf`: motors on every joint, the
URDF's damping). :func:`robot_files` writes beside each other what the run reads: the arm-only
URDF (the structure's kinematics and the plant), the learning law's inertia guess (the same URDF
with every mass times :data:`CAD_MASS_SCALE` and every inertia about its centre of mass times
:data:`CAD_INERTIA_SCALE`, as a CAD model's would be off), the shipped design envelope
``bmc/data/<robot>_envelope.toml`` (bounds inside the URDF's joint and speed limits, the
controller, and the three targets, :func:`arm_targets`) and the learning spec ``bmc design``
wrote from it, ``bmc/data/<robot>_basis.toml`` (the designed basis motions: its header gives the
design's figures and time).
"""

from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

from bmc.compose import PTable, p_table
from bmc.errors import BmcError
from bmc.experiments.demo import DEMO_TRIALS, CaseRun, learn_basis, run_targets
from bmc.experiments.exact import exact_composition_error
from bmc.files.basis import save_basis
from bmc.files.envelope import load_envelope
from bmc.files.robots import ROBOTS, write_arm_urdf
from bmc.files.spec import load_spec
from bmc.identify.model import ModelIdentification, estimate_model
from bmc.ilc.learner import Learner, LearningResult
from bmc.ilc.spec import IlcSpec
from bmc.motion.motion import Motion
from bmc.motion.paper import PRIMITIVE
from bmc.motion.time_scale import Polynomial
from bmc.plants.analytic import PlantConditions
from bmc.plants.mujoco import MujocoPlant, default_model_path
from bmc.robust import RobustTable, robust_p_table
from bmc.structure import ModelStructure

__all__ = [
    "ARM_MODEL",
    "CAD_INERTIA_SCALE",
    "CAD_MASS_SCALE",
    "ArmResult",
    "arm_spec_path",
    "arm_targets",
    "robot_files",
    "run_arm",
]

#: The shipped MJCF of the example.
ARM_MODEL = "planar3.xml"

#: The learning law's inertia guess of a real arm: its URDF with every link's mass times this
#: (a CAD model that counts cables, bolts and covers heavier than the arm is) ...
CAD_MASS_SCALE = 1.2
#: ... and every inertia tensor about the link's centre of mass times this (a CAD model's solids
#: hold the mass nearer the axes than the hollow castings do).
CAD_INERTIA_SCALE = 0.8


def _data(name: str) -> Path:
    return Path(str(resources.files("bmc") / "data" / name))


def robot_files(robot: str, folder: str | Path) -> Path:
    """Write what a real arm's run reads into one folder; return the learning spec's path.

    Parameters
    ----------
    robot : str
        A key of :data:`bmc.files.robots.ROBOTS`.
    folder : path-like
        Receives ``<robot>.urdf`` (arm only), ``<robot>_guess.urdf`` (the CAD guess),
        ``<robot>_envelope.toml`` and ``<robot>_basis.toml`` (the shipped envelope and spec,
        which name the URDFs relative to themselves), so that ``bmc design`` and
        ``bmc learn --plant mujoco --model <robot>.urdf`` run on them as they are.

    Returns
    -------
    pathlib.Path
        ``folder/<robot>_basis.toml``.

    Raises
    ------
    BmcError
        If the robot is unknown or the ``robots`` extra is not installed.
    """
    if robot not in ROBOTS:
        raise BmcError(f"robot: expected one of {', '.join(ROBOTS)}, got {robot!r}")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_arm_urdf(robot, folder / f"{robot}.urdf")
    write_arm_urdf(
        robot,
        folder / f"{robot}_guess.urdf",
        mass_scale=CAD_MASS_SCALE,
        inertia_scale=CAD_INERTIA_SCALE,
    )
    for stem in ("envelope", "basis"):
        shutil.copyfile(_data(f"{robot}_{stem}.toml"), folder / f"{robot}_{stem}.toml")
    return folder / f"{robot}_basis.toml"


def arm_spec_path() -> Path:
    """The learning spec of the three-joint example: basis motions, controller, learner.

    Returns
    -------
    pathlib.Path
    """
    return Path(default_model_path(ARM_MODEL)).with_name("planar3_basis.toml")


def arm_targets(robot: str | None = None, *, folder: str | Path | None = None) -> list[Motion]:
    """The example's targets: Table II's three nonlinear time scales, on every joint.

    Parameters
    ----------
    robot : str, optional
        A real arm (a key of :data:`bmc.files.robots.ROBOTS`): its envelope's targets, inside
        its joint limits; ``None`` for the three-joint arm's.
    folder : path-like, optional
        For a robot: a folder :func:`robot_files` wrote (a temporary one by default).

    Returns
    -------
    list of Motion
        ``"1"``: Case 1's time scale (2.5 s, slow start), ``"2"``: Case 3's (2.5 s, fast
        start, slow end), ``"3"``: Case 4's (1.7 s), each joint moving by its own scale of the
        primitive.
    """
    if robot is not None:
        if folder is None:
            with tempfile.TemporaryDirectory() as tmp:
                return arm_targets(robot, folder=tmp)
        robot_files(robot, folder)
        return list(load_envelope(Path(folder) / f"{robot}_envelope.toml").targets)
    return [
        Motion.from_degrees(PRIMITIVE, (0.8, -1.0, 1.2), (-20.0, 30.0, -10.0),
                            Polynomial((0.0, 1.1, -0.475, 0.275)), name="1"),
        Motion.from_degrees(PRIMITIVE, (0.8, -1.0, 1.2), (-20.0, 30.0, -10.0),
                            Polynomial((0.0, 2.5, -1.175, 0.275)), name="2"),
        Motion.from_degrees(PRIMITIVE, (-0.9, 1.1, -0.7), (40.0, -40.0, 20.0),
                            Polynomial((0.0, 0.9, -0.075, 0.025)), name="3"),
    ]  # fmt: skip


@dataclass(frozen=True, eq=False)
class ArmResult:
    """What the three-joint example produced.

    Parameters
    ----------
    spec : IlcSpec
        Basis motions, structure (from the MJCF's kinematics), controller and learner.
    table : PTable
        The plain p-table (eq. 26) of the learned basis.
    robust : RobustTable
        Its robust p-table.
    identification : ModelIdentification
        CTM's estimate from the basis-motion logs.
    basis_learning, target_learning : dict of str to LearningResult
        ILC on each basis motion and on each target.
    cases : dict of str to CaseRun
        Target name to its runs: ``BMC_plain``, ``BMC``, ``CTM``, ``ILC``, ``PD``, ``oracle``.
    exact_error : float
        Largest error, relative to peak, of the targets composed from exact basis torques.
    learn_s : float
        Wall time, s.
    name : str, optional
        ``"planar3"`` or the robot's name.
    model : str, optional
        The model file's name.
    """

    spec: IlcSpec
    table: PTable
    robust: RobustTable
    identification: ModelIdentification
    basis_learning: dict[str, LearningResult]
    target_learning: dict[str, LearningResult]
    cases: dict[str, CaseRun]
    exact_error: float
    learn_s: float
    name: str = "planar3"
    model: str = ARM_MODEL

    @property
    def structure(self) -> ModelStructure:
        """The structure composition used: the spec's."""
        return self.spec.structure

    @property
    def metrics(self) -> dict:
        """The ``metrics.json`` section of the example.

        Returns
        -------
        dict
        """
        return {
            "name": self.name,
            "model": self.model,
            "n_joints": self.structure.n_joints,
            "n_unknowns": self.structure.n_unknowns,
            "basis_motions": len(self.spec.motions),
            "exact_composition_error": self.exact_error,
            "cases": {name: run.metrics for name, run in self.cases.items()},
            "max_condition_B": float(self.table.condition.max()),
            "robust_weight": self.robust.weight,
            "robust_weight_edge": self.robust.edge,
            "band_coverage": {name: run.band_coverage for name, run in self.cases.items()},
            "ctm_rank": self.identification.rank,
            "ctm_residual_rms_Nm": self.identification.residual_rms.tolist(),
            "basis_trials": sum(r.trials for r in self.basis_learning.values()),
            "target_trials": sum(r.trials for r in self.target_learning.values()),
            "learn_s": self.learn_s,
        }


def run_arm(
    *,
    seed: int = 0,
    trials: int = DEMO_TRIALS,
    out: Path | None = None,
    log_line: Callable[[str], None] = print,
    targets: list[Motion] | None = None,
    robot: str | None = None,
) -> ArmResult:
    """Learn, compose, identify and run the three-joint example or a real arm (module docstring).

    Parameters
    ----------
    seed : int, optional
        Seed of the plant's noise and drift.
    trials : int, optional
        Trial budget of every learning run.
    out : pathlib.Path, optional
        When given, the learned basis set is written to ``out/basis/<name>/``, and a robot's
        files (:func:`robot_files`) to ``out/robots/<robot>/``.
    log_line : callable, optional
        Receives one line per stage.
    targets : list of Motion, optional
        The targets; :func:`arm_targets` by default.
    robot : str, optional
        ``"ur5"`` or ``"panda"`` (the ``robots`` extra); ``None`` for the three-joint arm.

    Returns
    -------
    ArmResult
    """
    if robot is None:
        targets = arm_targets() if targets is None else targets
        model = Path(default_model_path(ARM_MODEL))
        return _run(
            ARM_MODEL, "planar3", arm_spec_path(), model, seed, trials, out, log_line, targets
        )
    if out is None:
        with tempfile.TemporaryDirectory() as tmp:
            return _robot(robot, Path(tmp), seed, trials, None, log_line, targets)
    return _robot(robot, out / "robots" / robot, seed, trials, out, log_line, targets)


def _robot(robot, folder, seed, trials, out, log_line, targets) -> ArmResult:
    """A real arm's run on the files :func:`robot_files` writes into ``folder``."""
    spec_path = robot_files(robot, folder)
    if targets is None:
        targets = list(load_envelope(folder / f"{robot}_envelope.toml").targets)
    urdf = folder / f"{robot}.urdf"
    return _run(urdf.name, robot, spec_path, urdf, seed, trials, out, log_line, targets)


def _run(model, name, spec_path, model_path, seed, trials, out, log_line, targets) -> ArmResult:
    """The pipeline on one arm: its spec, its MuJoCo model file and its targets."""
    start = time.perf_counter()
    spec = load_spec(spec_path)
    structure = spec.structure  # the spec's [structure]: the model file's kinematics
    plant = MujocoPlant(model_path, conditions=PlantConditions.noise(seed))
    # Composition's own error, on the arm without frictionloss (the structure holds exactly).
    rigid = MujocoPlant(model_path, frictionloss=False)
    exact = exact_composition_error(
        rigid, spec.motions, targets, rate_hz=spec.rate_hz, structure=structure
    )
    log_line(
        f"  [{name}] {structure.n_joints} joints, {structure.n_unknowns} unknowns, "
        f"{len(spec.motions)} basis motions; exact basis torques compose the targets to "
        f"{exact:.1e} of peak"
    )
    learner = Learner(spec.learner.law, replace(spec.learner.settings, max_trials=trials))
    basis, basis_learning, logs = learn_basis(
        name, spec.motions, plant, spec, learner, log_line, structure=structure
    )
    if out is not None:
        save_basis(out / "basis" / name / "basis.toml", basis)
    table = p_table(basis)
    robust = robust_p_table(basis)
    identification = estimate_model(logs, structure)
    tables = {"BMC_plain": table, "BMC": robust}
    target_learning, cases = run_targets(
        name, targets, plant, spec, learner, tables, identification, log_line
    )
    return ArmResult(
        spec,
        table,
        robust,
        identification,
        basis_learning,
        target_learning,
        cases,
        exact,
        time.perf_counter() - start,
        name,
        model,
    )
