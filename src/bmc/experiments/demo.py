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
``CTM``
    the computed-torque method, eq. (5) with constants identified by least squares from the
    basis-motion trial logs — the very trials whose torques BMC composes, so both see the same data;
``ILC``
    learned directly on the target with the same learner (what learning reaches on it);
``PD``
    no feedforward;
``oracle``
    the simulated plant's own inverse dynamics along the reference at the control instants
    (simulation only: the reference a good feedforward comes close to).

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
from bmc.identify.paper import THETA_NAMES, Identification, estimate
from bmc.ilc.laws import torque_error
from bmc.ilc.learner import Learner, LearningResult
from bmc.ilc.loop import learn
from bmc.ilc.spec import IlcSpec
from bmc.motion.paper import table_ii
from bmc.plants.conditions import ALL_CONDITIONS, DEMO_TRIALS, MUJOCO_CONDITION
from bmc.plants.conditions import DEMO_CONDITIONS as CONDITIONS
from bmc.plants.two_link import TwoLinkArm
from bmc.robust import RobustTable, robust_p_table
from bmc.structure import ModelStructure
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
    "BMC_plain", "BMC", "BMC_designed", "BMC_designed_rotor", "CTM", "ILC", "PD", "oracle"
)  # fmt: skip

#: Half-width of the predicted band in standard deviations: 90 % two-sided (Gaussian).
BAND_Z = 1.6448536269514722

#: The trial index every method is evaluated on: no learning run reaches it, and the plant keys
#: noise and drift by trial, so every method meets the same disturbance.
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
        Wall time of the condition, s.
    """

    name: str
    table: PTable
    robust: RobustTable
    designed: RobustTable
    designed_rotor: RobustTable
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


def condition_plant(name: str, seed: int = 0, model: str | os.PathLike | None = None) -> Plant:
    """The plant of a demo condition.

    Parameters
    ----------
    name : str
        One of :data:`ALL_CONDITIONS`.
    seed : int
        Seed of the noise and drift, >= 0.
    model : path-like, optional
        The MJCF of the ``mujoco`` condition (two hinge joints); ``None`` for the shipped one.
        Ignored by the analytic conditions.

    Returns
    -------
    Plant
        :func:`bmc.experiments.learn.make_plant` of the condition's plant and plant condition.

    Raises
    ------
    BmcError
        If ``name`` is not a condition, or the MJCF is refused.
    """
    if name not in _CONDITION_PLANTS:
        raise BmcError(f"demo condition: expected one of {', '.join(ALL_CONDITIONS)}, got {name!r}")
    plant, condition = _CONDITION_PLANTS[name]
    return make_plant(plant, condition, seed, model if plant == "mujoco" else None)


def learn_basis(name, motions, plant, spec, learner, progress, label="basis", structure=None):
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
    progress : callable
        Receives one line per motion.
    label : str, optional
        What the motions are, for messages.
    structure : Structure, optional
        The basis set's structure; the paper's by default.

    Returns
    -------
    basis : BasisSet
        Learned torques with their measured paths and estimated errors (``tau_error``).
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
        progress(
            f"  [{name}] {label} {motion.name}: {result.trials} trials, "
            f"{result.fold:.3g}-fold velocity-error reduction"
        )
    basis = BasisSet(tuple(records)) if structure is None else BasisSet(tuple(records), structure)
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


def run_targets(name, targets, plant, spec, learner, tables, identification, progress):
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
    progress : callable
        Receives one line per target.

    Returns
    -------
    target_learning : dict of str to LearningResult
        ILC on each target.
    cases : dict of str to CaseRun
        Target name to its runs: the composed methods, ``CTM``, ``ILC``, ``PD``, ``oracle``.
    """
    target_learning, cases = {}, {}
    for target in targets:
        ref, ilc, ilc_log = learned_run(name, target, plant, spec, learner)
        target_learning[target.name] = ilc
        comps = {
            method: compose(getattr(table, "table", table), target, spec.rate)
            for method, table in tables.items()
        }
        feedforwards = {method: comp.tau for method, comp in comps.items()}
        feedforwards |= {
            "CTM": ctm_torque(identification, ref, spec.rate),
            "ILC": ilc.tau,
            "PD": np.zeros_like(ref.q),
            "oracle": plant.oracle(ref),
        }
        runs = {
            method: plant.run_trial(ref, tau, spec.controller, trial=EVALUATION_TRIAL)
            for method, tau in feedforwards.items()
        }
        metrics = {method: tracking_metrics(log, ref) for method, log in runs.items()}
        # The band of the difference to ILC's torque: composition's band and ILC's own error.
        ilc_error = torque_error(spec.learner.law, ref, ilc_log.q, ilc_log.qd)
        half = np.sqrt(band(tables["BMC"].table, comps["BMC"]) ** 2 + (BAND_Z * ilc_error) ** 2)
        cases[target.name] = CaseRun(ref, runs, metrics, half)
        progress(
            f"  [{name}] target {target.name}: velocity RMS error BMC "
            f"{metrics['BMC']['vel_rms']:.2e} (plain {metrics['BMC_plain']['vel_rms']:.2e}), "
            f"CTM {metrics['CTM']['vel_rms']:.2e}, ILC {metrics['ILC']['vel_rms']:.2e} rad/s"
        )
    return target_learning, cases


def _run_condition(
    name: str,
    plant: Plant,
    spec: IlcSpec,
    designed: Sequence,
    rotor: IlcSpec,
    targets: Sequence,
    trials: int,
    out: Path | None,
    progress: Callable[[str], None],
) -> ConditionResult:
    start = time.perf_counter()
    learner = Learner(spec.learner.law, replace(spec.learner.settings, max_trials=trials))
    basis, basis_learning, logs = learn_basis(name, spec.motions, plant, spec, learner, progress)
    designed_basis, designed_learning, _ = learn_basis(
        name, designed, plant, spec, learner, progress, "designed"
    )
    # The rotor-column structure is the arm's own: a user's MJCF brings its kinematics.
    user_model = model_file(plant) if getattr(plant, "model_path", None) is not None else None
    structure = ModelStructure.from_file(user_model) if user_model else rotor.structure
    rotor_basis, rotor_learning, _ = learn_basis(
        name, rotor.motions, plant, spec, learner, progress, "designed_rotor", structure
    )
    if out is not None:
        save_basis(out / "basis" / name / "basis.toml", basis)
        save_basis(out / "basis" / f"{name}_designed" / "basis.toml", designed_basis)
        save_basis(out / "basis" / f"{name}_designed_rotor" / "basis.toml", rotor_basis)
    table = p_table(basis)
    robust = robust_p_table(basis)
    designed_robust = robust_p_table(designed_basis)
    rotor_robust = robust_p_table(rotor_basis)
    identification = estimate(logs)

    tables = {
        "BMC_plain": table,
        "BMC": robust,
        "BMC_designed": designed_robust,
        "BMC_designed_rotor": rotor_robust,
    }
    target_learning, cases = run_targets(
        name, targets, plant, spec, learner, tables, identification, progress
    )
    return ConditionResult(
        name,
        table,
        robust,
        designed_robust,
        rotor_robust,
        basis_learning,
        designed_learning,
        rotor_learning,
        target_learning,
        identification,
        cases,
        time.perf_counter() - start,
    )


def run(
    out: Path | None = None,
    spec: IlcSpec | None = None,
    conditions: Sequence[str] = CONDITIONS,
    seed: int = 0,
    trials: int = DEMO_TRIALS,
    progress: Callable[[str], None] = print,
    model: str | os.PathLike | None = None,
) -> DemoResult:
    """Run the paper's experiment on the default arm for every condition.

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
    progress : callable, optional
        Receives one line per stage.
    model : path-like, optional
        The MJCF of the ``mujoco`` condition; ``None`` for the shipped one.

    Returns
    -------
    DemoResult

    Raises
    ------
    BmcError
        On an unknown or empty list of conditions, an MJCF without the ``mujoco`` condition or
        one that is refused, or a learning run that fails.
    """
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
    plants = {name: condition_plant(name, seed, model) for name in conditions}
    for plant in plants.values():
        check_joints(spec, plant, "demo")
    targets = table_ii()
    designed = load_spec(designed_spec_path()).motions
    rotor = load_spec(designed_rotor_spec_path())
    exact = exact_composition_error(TwoLinkArm(), spec.motions, targets, spec.rate)
    progress(f"[1/2] exact basis torques compose every Table II target to {exact:.1e} of peak")
    results = {}
    for i, name in enumerate(conditions, start=1):
        progress(f"[2/2] condition {name} ({i}/{len(conditions)}): learn, compose, identify, run")
        results[name] = _run_condition(
            name, plants[name], spec, designed, rotor, targets, trials, out, progress
        )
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
