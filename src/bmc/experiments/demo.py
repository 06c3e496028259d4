"""The product's main job: the paper's experiment (Section IV) in simulation, with baselines.

For each plant condition, the four Table I basis motions are learned by ILC on the simulated arm;
the five Table II targets are then run with these feedforwards, each evaluated on the same trial
(the same noise and friction drift):

``BMC_plain``
    composed from the learned basis torques by eq. (27) with the plain solve of eq. (26);
``BMC``
    the same basis, robust composition (:mod:`bmc.robust`);
``BMC_designed``
    robust composition from a basis designed for low noise amplification
    (``src/bmc/data/designed_basis.toml``, written by ``bmc design`` from the shipped envelope),
    learned on the same plant with the same learner;
``BMC_designed_rotor``
    robust composition under the structure derived from the arm's MJCF kinematics with
    rotor-inertia columns (:class:`~bmc.structure.ModelStructure`, 11 unknowns), from seven
    basis motions designed for it (``src/bmc/data/designed_rotor_basis.toml``, written by
    ``bmc design`` from ``design_envelope_rotor.toml``): the columns that mend the ``rotor`` and
    ``realistic`` conditions;
``BMC_friction``
    the same seven learned torques under the same structure with friction columns as well
    (:mod:`bmc.structure.friction`: Stribeck-type functions of each joint's velocity, 40
    constants fitted once from the basis' three spare equations per instant): the columns that
    mend the ``stribeck``, ``friction`` and ``mujoco`` conditions' friction;
``CTM``
    the computed-torque method, eq. (5) with constants identified by least squares from the
    basis-motion trial logs — the very trials whose torques BMC composes, so both see the same data;
``GP``
    a learned inverse-dynamics model with no structure (:mod:`bmc.identify.learned`:
    Gaussian-process regression from ``(q, q̇, q̈)`` to torque), fitted to the Table I basis
    motions' references and learned torques — BMC's own data;
``ILC``
    learned directly on the target with the same learner (what learning reaches on it);
``PD``
    no feedforward;
``oracle``
    the simulated plant's own inverse dynamics along the reference where each held torque acts,
    at mid-period (simulation only: the reference a good feedforward comes close to);
``oracle_instants``
    the same inverse dynamics at the control instants, the oracle before the hold was accounted
    for (kept for comparison: its error is the hold's half-period lag).

The basis sets are learned under the controller's hold at the spec's rate: each is a basis set
with ``hold_rate_hz`` (and its manifest ``hold_rate_Hz``), so that composition gives torques to
hold (:func:`bmc.compose.compose`).

Errors are measured on the true (not the measured) joint states, over the whole motion, both
joints together: ``vel_rms = sqrt(mean_k |Δq̇_k|²)``, ``vel_max = max_k |Δq̇_k|`` with ``|·|`` the
Euclidean norm over joints, and likewise for angles.

The conditions are the analytic arm's five (:data:`CONDITIONS`) and ``mujoco``
(:data:`MUJOCO_CONDITION`): the same pipeline on MuJoCo with the shipped MJCF (or a user's),
frictionloss and armature on, no noise, dynamics bmc did not write. A MuJoCo trial costs ~50 times
an analytic one, so ``mujoco`` is not among the defaults; ``bmc demo --plant mujoco`` adds it.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from bmc.basis import PATH_TOLERANCE_RAD, BasisMotion, BasisSet
from bmc.compose import PTable, compose, p_table
from bmc.errors import BmcError
from bmc.experiments.exact import exact_composition_error
from bmc.experiments.learn import check_joints, make_plant, model_file
from bmc.files.basis import save_basis
from bmc.files.spec import default_spec_path, load_spec
from bmc.identify.ctm import ctm_torque
from bmc.identify.learned import LearnedDynamics, fit_learned_dynamics, learned_torque
from bmc.identify.paper import THETA_NAMES, Identification, estimate
from bmc.ilc.laws import torque_error
from bmc.ilc.learner import Learner, LearningResult
from bmc.ilc.loop import learn
from bmc.ilc.spec import IlcSpec
from bmc.motion.paper import table_ii
from bmc.parallel import TaskPool, usable_cores
from bmc.plants.conditions import ALL_CONDITIONS, DEMO_TRIALS, MUJOCO_CONDITION
from bmc.plants.conditions import DEMO_CONDITIONS as CONDITIONS
from bmc.plants.perturbation import Perturbation
from bmc.plants.two_link import TwoLinkArm
from bmc.robust import RobustTable, robust_p_table
from bmc.structure import FrictionDictionary, ModelStructure, PaperTwoLink
from bmc.trial import Plant, Reference, TrialLog
from bmc.uncertainty import band

__all__ = [
    "ALL_CONDITIONS",
    "BAND_Z",
    "CONDITIONS",
    "DEMO_TRIALS",
    "EVALUATION_TRIAL",
    "METHODS",
    "MUJOCO_CONDITION",
    "CaseRun",
    "ConditionResult",
    "DemoResult",
    "condition_plant",
    "designed_rotor_spec_path",
    "designed_spec_path",
    "evaluate_target",
    "learn_basis",
    "learned_run",
    "run",
    "run_targets",
    "tracking_metrics",
]

# Each demo condition as the (plant, plant condition) of bmc.experiments.learn.make_plant, which
# `bmc learn --plant ... --plant-condition ...` uses too.
_CONDITION_PLANTS = {name: ("analytic", name) for name in CONDITIONS} | {
    MUJOCO_CONDITION: ("mujoco", "paper")
}

#: Feedforwards compared on every target.
METHODS = (
    "BMC_plain", "BMC", "BMC_designed", "BMC_designed_rotor", "BMC_friction", "CTM", "GP", "ILC",
    "PD", "oracle", "oracle_instants",
)  # fmt: skip

#: Half-width of the predicted band in standard deviations: 90 % two-sided (Gaussian).
BAND_Z = 1.6448536269514722

#: The trial index every method is evaluated on: no learning run reaches it, and the plant keys
#: noise and drift by trial, so every method meets the same disturbance. With several evaluation
#: trials (``evaluation_trials=K``) they are ``EVALUATION_TRIAL + i``, ``i < K``, each its own draw.
EVALUATION_TRIAL = 1_000_000


def designed_rotor_spec_path() -> Path:
    """The shipped basis designed by ``bmc design`` for the MJCF's structure with rotor columns.

    Written from ``data/design_envelope_rotor.toml``; the spec's ``[structure]`` names it.

    Returns
    -------
    pathlib.Path
    """
    return default_spec_path().with_name("designed_rotor_basis.toml")


def designed_spec_path() -> Path:
    """The shipped basis designed by ``bmc design`` from ``data/design_envelope.toml``.

    Returns
    -------
    pathlib.Path
    """
    return default_spec_path().with_name("designed_basis.toml")


def tracking_metrics(log: TrialLog, reference: Reference) -> dict[str, float]:
    """Tracking errors of one trial on the true joint states, both joints together.

    Parameters
    ----------
    log : TrialLog
        The trial.
    reference : Reference
        Its reference.

    Returns
    -------
    dict
        ``vel_rms``, ``vel_max`` (rad/s), ``pos_rms``, ``pos_max`` (rad).
    """
    dv = np.linalg.norm(log.qd_true - reference.qd, axis=1)
    dq = np.linalg.norm(log.q_true - reference.q, axis=1)
    return {
        "vel_rms": float(np.sqrt(np.mean(dv**2))),
        "vel_max": float(dv.max()),
        "pos_rms": float(np.sqrt(np.mean(dq**2))),
        "pos_max": float(dq.max()),
    }


@dataclass(frozen=True, eq=False)
class CaseRun:
    """One target under one condition: its reference, and a trial per method.

    Parameters
    ----------
    reference : Reference
        The target's reference at the control rate.
    logs : dict of str to TrialLog
        Method name to its evaluation trial.
    metrics : dict of str to dict
        Method name to :func:`tracking_metrics`.
    band : numpy.ndarray, shape (N, n_joints)
        Predicted 90 % half-width of the difference between the robust composed torque and the
        torque ILC learned on the target, N·m (:func:`bmc.uncertainty.band` and ILC's own
        estimated error, :func:`bmc.ilc.torque_error`).
    """

    reference: Reference
    logs: dict[str, TrialLog]
    metrics: dict[str, dict[str, float]]
    band: np.ndarray

    @property
    def band_coverage(self) -> float:
        """Fraction of samples where ``|tau_BMC − tau_ILC|`` lies within :attr:`band`.

        Returns
        -------
        float
        """
        diff = np.abs(self.logs["BMC"].feedforward - self.logs["ILC"].feedforward)
        return float(np.mean(diff <= self.band))


@dataclass(frozen=True, eq=False)
class ConditionResult:
    """Everything one plant condition produced.

    Parameters
    ----------
    name : str
        The condition.
    table : PTable
        The plain p-table (eq. 26) of the learned basis set.
    robust : RobustTable
        Its robust p-table (:func:`bmc.robust.robust_p_table`).
    designed : RobustTable
        The robust p-table of the designed basis (``bmc design``'s shipped spec).
    designed_rotor : RobustTable
        The robust p-table of the basis designed for the structure with rotor columns.
    friction : RobustTable
        The same basis under the same structure with friction columns.
    basis_learning : dict of str to LearningResult
        ILC on each basis motion.
    designed_learning : dict of str to LearningResult
        ILC on each designed basis motion.
    designed_rotor_learning : dict of str to LearningResult
        ILC on each motion designed for the structure with rotor columns.
    target_learning : dict of str to LearningResult
        ILC on each target.
    identification : Identification
        CTM's parameter estimate from the basis-motion trials.
    cases : dict of str to CaseRun
        Table II case name to its runs.
    learn_s : float
        Wall time spent on the condition, s: its tasks' (which may run in parallel) and its
        evaluation.
    """

    name: str
    table: PTable
    robust: RobustTable
    designed: RobustTable
    designed_rotor: RobustTable
    friction: RobustTable
    basis_learning: dict[str, LearningResult]
    designed_learning: dict[str, LearningResult]
    designed_rotor_learning: dict[str, LearningResult]
    target_learning: dict[str, LearningResult]
    identification: Identification
    cases: dict[str, CaseRun]
    learn_s: float


@dataclass(frozen=True, eq=False)
class DemoResult:
    """What the demo produced.

    Parameters
    ----------
    spec : IlcSpec
        The learning spec (basis motions, controller, learner).
    conditions : dict of str to ConditionResult
        Per plant condition.
    exact_error : float
        Largest error, relative to peak, of the five targets composed from *exact* basis torques
        of the paper-structure arm: what composition itself contributes.
    metrics : dict
        The ``metrics.json`` document without its ``timing``.
    """

    spec: IlcSpec
    conditions: dict[str, ConditionResult]
    exact_error: float
    metrics: dict


def condition_plant(
    name: str,
    seed: int = 0,
    model: str | os.PathLike | None = None,
    *,
    perturbation: Perturbation | None = None,
) -> Plant:
    """The plant of a demo condition, perturbed if asked.

    Parameters
    ----------
    name : str
        One of :data:`ALL_CONDITIONS`.
    seed : int
        Seed of the noise and drift, >= 0.
    model : path-like, optional
        The MJCF of the ``mujoco`` condition (two hinge joints); ``None`` for the shipped one.
        Ignored by the analytic conditions.
    perturbation : Perturbation, optional
        Scale the analytic arm's constants (:meth:`Perturbation.apply`); ``None`` or the
        identity leave the condition's arm as it is.

    Returns
    -------
    Plant
        :func:`bmc.experiments.learn.make_plant` of the condition's plant and plant condition,
        its arm perturbed.

    Raises
    ------
    BmcError
        If ``name`` is not a condition, the MJCF is refused, or a perturbation other than the
        identity is asked of the ``mujoco`` condition (its dynamics are the MJCF's).
    """
    if name not in _CONDITION_PLANTS:
        raise BmcError(f"demo condition: expected one of {', '.join(ALL_CONDITIONS)}, got {name!r}")
    if perturbation is not None and not isinstance(perturbation, Perturbation):
        raise BmcError(
            f"demo perturbation: expected a Perturbation, got {type(perturbation).__name__}"
        )
    plant, condition = _CONDITION_PLANTS[name]
    model = model if plant == "mujoco" else None
    made = make_plant(plant, condition=condition, seed=seed, model=model)
    if perturbation is None or perturbation.is_identity:
        return made
    if plant != "analytic":
        raise BmcError(
            f"demo perturbation: expected none for the {name!r} condition (a MuJoCo model's "
            f"dynamics are its MJCF's), got {perturbation}"
        )
    return replace(made, arm=perturbation.apply(made.arm))


def learn_basis(name, motions, plant, spec, learner, log_line, *, label="basis", structure=None):
    """Learn every motion by ILC: the basis set, each motion's learning result and its log.

    Parameters
    ----------
    name : str
        The condition or arm, for messages.
    motions : sequence of Motion
        The basis motions.
    plant : Plant
        Where they are learned.
    spec : IlcSpec
        Controller and rate.
    learner : Learner
        Law and settings (the trial budget).
    log_line : callable
        Receives one line per motion.
    label : str, optional
        What the motions are, for messages.
    structure : Structure, optional
        The basis set's structure; the paper's by default.

    Returns
    -------
    basis : BasisSet
        Learned torques with their measured paths and estimated errors (``tau_error``), held at
        the spec's rate (``hold_rate_hz``).
    results : dict of str to LearningResult
    logs : list of TrialLog
        The trial that tested each learned torque, replayed.
    """
    results, records, logs = {}, [], []
    for motion in motions:
        ref, result, log = learned_run(name, motion, plant, spec, learner)
        results[motion.name] = result
        error = torque_error(spec.learner.law, ref, log.q, log.qd)
        deviation = float(np.max(np.abs(log.q - ref.q)))
        if deviation > PATH_TOLERANCE_RAD:
            raise BmcError(
                f"demo [{name}]: {label} motion {motion.name!r} is not learned in "
                f"{result.trials} trials (angle error {deviation:.3g} rad > "
                f"{PATH_TOLERANCE_RAD} rad); give more --trials"
            )
        records.append(BasisMotion(motion, ref.t, result.tau, log.q, error))
        logs.append(log)
        log_line(
            f"  [{name}] {label} {motion.name}: {result.trials} trials, "
            f"{result.fold:.3g}-fold velocity-error reduction"
        )
    # ILC learns the torque that works when held over each control period.
    basis = BasisSet(
        tuple(records),
        structure or PaperTwoLink(),
        spec.rate_hz,
        spec.controller.torque_limit,
        spec.joint_limits,
    )
    return basis, results, logs


def learned_run(name, motion, plant, spec, learner) -> tuple[Reference, LearningResult, TrialLog]:
    """Learn one motion by ILC; its reference, the result and the best trial replayed.

    Parameters
    ----------
    name : str
        The condition or arm, for messages.
    motion : Motion
        The motion.
    plant : Plant
        Where it is learned.
    spec : IlcSpec
        Controller and rate.
    learner : Learner
        Law and settings.

    Returns
    -------
    reference : Reference
    result : LearningResult
    log : TrialLog
        The trial that tested the best torque, replayed at its own trial index.
    """
    ref = spec.reference(motion)
    result = learn(plant, ref, learner, spec.controller)
    if not result.success:
        raise BmcError(f"demo [{name}]: learning {motion.name!r} failed: {result.message}")
    # The trial that tested the best torque, replayed: the log a user would keep.
    return ref, result, plant.run_trial(ref, result.tau, spec.controller, trial=result.best_trial)


def run_targets(
    name, targets, plant, spec, learner, tables, identification, log_line, *, evaluation_trials=1
):
    """Learn each target by ILC, compose it, and run every method on :data:`EVALUATION_TRIAL`.

    Parameters
    ----------
    name : str
        The condition or arm, for messages.
    targets : sequence of Motion
        The targets.
    plant : Plant
        The plant.
    spec : IlcSpec
        Controller, rate and learning law.
    learner : Learner
        Law and settings (the trial budget).
    tables : dict of str to PTable or RobustTable
        Method name to the p-table it composes from; ``"BMC_plain"`` (plain) and ``"BMC"``
        (robust: its band is the case's) among them.
    identification : Identification or ModelIdentification
        CTM's estimate.
    log_line : callable
        Receives one line per target.
    evaluation_trials : int, optional
        Evaluation trials per method, >= 1 (:func:`evaluate_target`).

    Returns
    -------
    target_learning : dict of str to LearningResult
        ILC on each target.
    cases : dict of str to CaseRun
        Target name to its runs: the composed methods, ``CTM``, ``ILC``, ``PD``, the oracles.
    """
    target_learning, cases = {}, {}
    for target in targets:
        learned = learned_run(name, target, plant, spec, learner)
        target_learning[target.name] = learned[1]
        cases[target.name] = evaluate_target(
            name,
            target,
            learned,
            plant,
            spec,
            tables,
            identification,
            log_line,
            evaluation_trials=evaluation_trials,
        )
    return target_learning, cases


def evaluate_target(
    name,
    target,
    learned,
    plant,
    spec,
    tables,
    identification,
    log_line,
    *,
    dynamics=None,
    evaluation_trials=1,
):
    """Compose one target and run every method on :data:`EVALUATION_TRIAL` (and the next ones).

    Parameters
    ----------
    name : str
        The condition or arm, for messages.
    target : Motion
        The target.
    learned : tuple
        :func:`learned_run` of the target: its reference, ILC's result and ILC's best trial.
    plant : Plant
        The plant.
    spec : IlcSpec
        Controller, rate and learning law.
    tables : dict of str to PTable or RobustTable
        As for :func:`run_targets`.
    identification : Identification or ModelIdentification
        CTM's estimate.
    log_line : callable
        Receives one line.
    dynamics : LearnedDynamics, optional
        The learned inverse-dynamics model of method ``GP``; none: no ``GP``.
    evaluation_trials : int, optional
        Trials per method, >= 1: ``EVALUATION_TRIAL + i`` for ``i < evaluation_trials``, each with
        its own noise and drift draw; the metrics are their mean. 1 (default) is the demo's one
        trial, its figures bit for bit.

    Returns
    -------
    CaseRun
        The composed methods, ``CTM``, ``GP`` (with ``dynamics``), ``ILC``, ``PD``, ``oracle``
        and ``oracle_instants``; the logs are those of :data:`EVALUATION_TRIAL`.

    Raises
    ------
    BmcError
        If ``evaluation_trials`` is not an integer >= 1.
    """
    trials = [EVALUATION_TRIAL + i for i in range(_evaluation_trials(evaluation_trials))]
    ref, ilc, ilc_log = learned
    comps = {
        method: compose(getattr(table, "table", table), target, spec.rate_hz)
        for method, table in tables.items()
    }
    feedforwards = {method: comp.tau for method, comp in comps.items()}
    feedforwards |= {
        "CTM": ctm_torque(identification, ref, spec.rate_hz),
        "ILC": ilc.tau,
        "PD": np.zeros_like(ref.q),
        "oracle": plant.oracle(ref),
        "oracle_instants": plant.oracle_at_instants(ref),
    }
    if dynamics is not None:
        feedforwards["GP"] = learned_torque(dynamics, ref)
    # In METHODS' order, the order of metrics.json and of a sweep's records.
    feedforwards = {m: feedforwards[m] for m in METHODS if m in feedforwards}
    runs = {
        method: plant.run_trial(ref, tau, spec.controller, trial=EVALUATION_TRIAL)
        for method, tau in feedforwards.items()
    }
    metrics = {method: tracking_metrics(log, ref) for method, log in runs.items()}
    if len(trials) > 1:
        for method, tau in feedforwards.items():
            more = [
                tracking_metrics(plant.run_trial(ref, tau, spec.controller, trial=trial), ref)
                for trial in trials[1:]
            ]
            each = [metrics[method], *more]
            metrics[method] = {key: float(np.mean([m[key] for m in each])) for key in each[0]}
    # The band of the difference to ILC's torque: composition's band and ILC's own error.
    ilc_error = torque_error(spec.learner.law, ref, ilc_log.q, ilc_log.qd)
    half = np.sqrt(band(tables["BMC"].table, comps["BMC"]) ** 2 + (BAND_Z * ilc_error) ** 2)
    log_line(
        f"  [{name}] target {target.name}: velocity RMS error BMC "
        f"{metrics['BMC']['vel_rms']:.2e} (plain {metrics['BMC_plain']['vel_rms']:.2e}), "
        f"CTM {metrics['CTM']['vel_rms']:.2e}, ILC {metrics['ILC']['vel_rms']:.2e} rad/s"
    )
    return CaseRun(ref, runs, metrics, half)


@dataclass(frozen=True, eq=False)
class _Context:
    """What every task of :func:`run` needs; the workers inherit it (:mod:`.parallel`)."""

    spec: IlcSpec
    plants: dict[str, Plant]
    motions: dict[str, Sequence]
    structures: dict[str, object]
    friction_structures: dict[str, object]
    trials: int
    out: Path | None
    evaluation_trials: int

    def learner(self) -> Learner:
        settings = replace(self.spec.learner.settings, max_trials=self.trials)
        return Learner(self.spec.learner.law, settings)


# The learning tasks of a condition: each basis set with its tables, and ILC on the targets. The
# rotor-column basis (seven motions and the slowest tables) is submitted first so that the
# workers finish together.
_BASES = {"basis": "basis", "designed": "designed", "designed_rotor": "designed_rotor"}
_TASKS = ("designed_rotor", "basis", "designed", "targets")


def _task(context: _Context, name: str, part: str) -> tuple[dict, list[str], float]:
    """One learning task of condition ``name``: its outputs, its log_line lines, its wall time."""
    start = time.perf_counter()
    plant, spec, lines = context.plants[name], context.spec, []
    motions = context.motions[part]
    if part == "targets":
        runs = [learned_run(name, m, plant, spec, context.learner()) for m in motions]
        return {"runs": runs}, lines, time.perf_counter() - start
    structure = context.structures[name] if part == "designed_rotor" else None
    label = _BASES[part]
    basis, learning, logs = learn_basis(
        name,
        motions,
        plant,
        spec,
        context.learner(),
        lines.append,
        label=label,
        structure=structure,
    )
    if context.out is not None:
        folder = name if part == "basis" else f"{name}_{part}"
        save_basis(context.out / "basis" / folder / "basis.toml", basis)
    done = {"learning": learning, "robust": robust_p_table(basis)}
    if part == "designed_rotor":
        with_friction = context.friction_structures[name]
        done["friction"] = robust_p_table(replace(basis, structure=with_friction))
    if part == "basis":
        done |= {
            "table": p_table(basis),
            "identification": estimate(logs),
            "dynamics": _learned_dynamics(basis, spec),
        }
    return done, lines, time.perf_counter() - start


def _condition(
    name: str, parts: dict, context: _Context, targets: Sequence, log_line: Callable
) -> ConditionResult:
    """Compose, identify and evaluate one condition from its learning tasks' outputs."""
    start = time.perf_counter()
    basis, designed, rotor = parts["basis"], parts["designed"], parts["designed_rotor"]
    tables = {
        "BMC_plain": basis["table"],
        "BMC": basis["robust"],
        "BMC_designed": designed["robust"],
        "BMC_designed_rotor": rotor["robust"],
        "BMC_friction": rotor["friction"],
    }
    plant, spec = context.plants[name], context.spec
    learned = dict(zip((t.name for t in targets), parts["targets"]["runs"], strict=True))
    cases = {
        target.name: evaluate_target(
            name,
            target,
            learned[target.name],
            plant,
            spec,
            tables,
            basis["identification"],
            log_line,
            dynamics=basis["dynamics"],
            evaluation_trials=context.evaluation_trials,
        )
        for target in targets
    }
    return ConditionResult(
        name,
        basis["table"],
        basis["robust"],
        designed["robust"],
        rotor["robust"],
        rotor["friction"],
        basis["learning"],
        designed["learning"],
        rotor["learning"],
        {case: run[1] for case, run in learned.items()},
        basis["identification"],
        cases,
        time.perf_counter() - start,
    )


def _learned_dynamics(basis: BasisSet, spec: IlcSpec) -> LearnedDynamics:
    """Method ``GP``'s model, fitted to the basis motions' references and learned torques."""
    references = [spec.reference(record.motion) for record in basis.motions]
    return fit_learned_dynamics(references, [record.tau for record in basis.motions])


def _shared(context: _Context, targets: Sequence) -> list:
    """The context's objects a task's result may refer to: structures, motions, primitives."""
    motions = [*targets, *(m for group in context.motions.values() for m in group)]
    return [
        context.spec.structure,
        *context.structures.values(),
        *context.friction_structures.values(),
        *motions,
        *(m.primitive for m in motions),
    ]


def run(
    out: Path | None = None,
    spec: IlcSpec | None = None,
    conditions: Sequence[str] = CONDITIONS,
    seed: int = 0,
    trials: int = DEMO_TRIALS,
    log_line: Callable[[str], None] = print,
    model: str | os.PathLike | None = None,
    *,
    workers: int | None = None,
    perturbation: Perturbation | None = None,
    evaluation_trials: int = 1,
) -> DemoResult:
    """Run the paper's experiment on the default arm for every condition.

    The learning runs of the conditions are independent: they run in ``workers`` forked
    processes (:mod:`bmc.parallel`), with the numbers of a serial run, bit for bit.

    Parameters
    ----------
    out : pathlib.Path, optional
        When given, the learned basis sets are written to ``out/basis/<condition>/``.
    spec : IlcSpec, optional
        Basis motions, controller and learner; the shipped Table I spec by default.
    conditions : sequence of str, optional
        Plant conditions, from :data:`ALL_CONDITIONS`; the analytic ones by default.
    seed : int, optional
        Seed of the plants' noise and drift.
    trials : int, optional
        Trial budget of every learning run (:data:`DEMO_TRIALS`).
    log_line : callable, optional
        Receives one line per stage.
    model : path-like, optional
        The MJCF of the ``mujoco`` condition; ``None`` for the shipped one.
    workers : int, optional
        Worker processes, >= 1; by default one per usable core (at most one per task); 1 runs
        everything in this process.
    perturbation : Perturbation, optional
        Every analytic condition's arm with its constants scaled (:func:`condition_plant`);
        ``None``: the default arm.
    evaluation_trials : int, optional
        Evaluation trials per method and target, >= 1, their metrics averaged
        (:func:`evaluate_target`); 1 by default.

    Returns
    -------
    DemoResult

    Raises
    ------
    BmcError
        On an unknown or empty list of conditions, an MJCF without the ``mujoco`` condition or
        one that is refused, a perturbation of the ``mujoco`` condition, a bad number of
        evaluation trials, or a learning run that fails.
    """
    evaluation_trials = _evaluation_trials(evaluation_trials)
    spec = spec if spec is not None else load_spec(default_spec_path())
    unknown = [c for c in conditions if c not in ALL_CONDITIONS]
    if unknown or not conditions:
        raise BmcError(
            f"demo conditions: expected some of {', '.join(ALL_CONDITIONS)}, got {unknown}"
        )
    if model is not None and MUJOCO_CONDITION not in conditions:
        raise BmcError(
            f"demo model: expected the {MUJOCO_CONDITION!r} condition among the conditions to "
            f"run the MJCF on, got {', '.join(conditions)}"
        )
    # Every plant first, so that a refused MJCF fails before minutes of learning.
    plants = {
        name: condition_plant(name, seed, model, perturbation=perturbation) for name in conditions
    }
    for plant in plants.values():
        check_joints(spec, plant, "demo")
    targets = table_ii()
    designed = load_spec(designed_spec_path()).motions
    rotor = load_spec(designed_rotor_spec_path())
    exact = exact_composition_error(TwoLinkArm(), spec.motions, targets, rate_hz=spec.rate_hz)
    log_line(f"[1/2] exact basis torques compose every Table II target to {exact:.1e} of peak")
    # The rotor-column structure is the arm's own: a user's MJCF brings its kinematics.
    structures = {
        name: ModelStructure.from_file(model_file(plant))
        if getattr(plant, "model_path", None) is not None
        else rotor.structure
        for name, plant in plants.items()
    }
    motions = {
        "basis": spec.motions,
        "designed": designed,
        "designed_rotor": rotor.motions,
        "targets": targets,
    }
    # The same structures with friction columns; built here, so the workers share them.
    friction_structures = {
        name: replace(s, friction=FrictionDictionary()) for name, s in structures.items()
    }
    context = _Context(
        spec, plants, motions, structures, friction_structures, trials, out, evaluation_trials
    )
    keys = [(name, part) for name in conditions for part in _TASKS]
    workers = min(usable_cores(), len(keys)) if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise BmcError(f"demo workers: expected an integer >= 1, got {workers!r}")
    results = {}
    with TaskPool(_task, context, _shared(context, targets), workers) as pool:
        futures = {key: pool.submit(*key) for key in keys}
        for i, name in enumerate(conditions, start=1):
            log_line(
                f"[2/2] condition {name} ({i}/{len(conditions)}): learn, compose, identify, run"
            )
            parts, task_s = {}, 0.0
            # The lines in the order of a serial run: the basis sets, then the targets.
            for part in (*_BASES, "targets"):
                parts[part], lines, seconds = futures[name, part].result()
                task_s += seconds
                for line in lines:
                    log_line(line)
            result = _condition(name, parts, context, targets, log_line)
            results[name] = replace(result, learn_s=result.learn_s + task_s)
    metrics = {
        "conditions": {
            name: {
                "plant": _CONDITION_PLANTS[name][0],
                "model": model_file(plants[name]),
                "cases": {case: run.metrics for case, run in res.cases.items()},
                "identification": dict(
                    zip(THETA_NAMES, map(float, res.identification.theta), strict=True)
                ),
                "max_condition_B": float(res.table.condition.max()),
                "robust_weight": res.robust.weight,
                "band_coverage": {case: run.band_coverage for case, run in res.cases.items()},
            }
            for name, res in results.items()
        },
        "exact_composition_error": exact,
        "seed": seed,
        "trials": trials,
        "evaluation_trial": EVALUATION_TRIAL,
    }
    return DemoResult(spec, results, exact, metrics)


def _evaluation_trials(value) -> int:
    """The number of evaluation trials, checked: an integer >= 1."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise BmcError(f"demo evaluation_trials: expected an integer >= 1, got {value!r}")
    return int(value)
