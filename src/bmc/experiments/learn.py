"""The ``bmc learn`` pipeline: learn every basis motion of a spec on the simulated arm.

For each motion of the spec (:func:`bmc.files.spec.load_spec`) the learner runs on the simulated
plant (:func:`make_plant`: the analytic arm under one of its conditions, or a MuJoCo model),
checkpointing after every trial under ``OUT/checkpoints/<name>/``;
started again on the same ``OUT`` it resumes each motion from its last finished trial. Then the
learned torque and the plant's ``oracle`` are each run on the same fresh trials (same seed, trial
keys ``EVALUATION_TRIALS``) to compare the learned torque with the floor the plant's own inverse
dynamics leave. Outputs:

- ``OUT/basis.toml`` and ``OUT/<name>.csv``: the plain-text basis set (docs/formats.md)
  (``t_s, q1_rad, q2_rad, tau1_Nm, tau2_Nm``; ``q`` the reference), which ``bmc compose`` reads;
- ``OUT/learning.json``: per motion, the status, the per-trial error record and the evaluation;
- the learning-curve figure (``bmc.report.plot_learning_curves``), written by the command line.

When learning diverges for any motion the run has failed: none of the basis set's files nor
``learning.json`` is written (a failed run leaves nothing that looks usable); the checkpoints
stay, so the motions that learned are not learned again.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TextIO

import numpy as np

from bmc.basis import BasisMotion, BasisSet
from bmc.errors import BmcError
from bmc.files.atomic import atomic_write
from bmc.files.basis import save_basis
from bmc.files.checkpoint import StateFolder
from bmc.files.names import file_stem
from bmc.files.session import session_learner
from bmc.files.spec import _reference, default_spec_path, load_spec
from bmc.files.warm import StartSource, first_feedforwards
from bmc.ilc.laws import ModelInertiaGuess, torque_error
from bmc.ilc.learner import Learner, LearningResult
from bmc.ilc.loop import evaluate, learn
from bmc.ilc.spec import IlcSpec
from bmc.plants.analytic import PlantConditions, demo_plant
from bmc.plants.conditions import DEMO_CONDITIONS, PLANTS
from bmc.plants.mujoco import MujocoPlant, default_model_path
from bmc.trial import Plant

__all__ = [
    "EVALUATION_TRIALS",
    "MUJOCO_CONDITIONS",
    "PLANTS",
    "LearnRun",
    "make_plant",
    "model_file",
    "run",
]

#: The plant conditions a MuJoCo model runs under, and the measurement model of each (the analytic
#: plant's own, :mod:`bmc.plants.measure`). Only the measurement applies: a MuJoCo model's dynamics
#: are its MJCF's, so there is no Stribeck friction (``stribeck``, ``realistic``), and rotor inertia
#: is the MJCF's armature, not a switch (``rotor``).
MUJOCO_CONDITIONS = {"paper": PlantConditions.paper, "noise": PlantConditions.noise}

#: Trial keys of the evaluation runs: far beyond any learning budget, so their noise and drift are
#: fresh draws, the same for the learned torque and the oracle.
EVALUATION_TRIALS = tuple(range(100_000, 100_005))


@dataclass(frozen=True, eq=False)
class LearnRun:
    """What ``bmc learn`` produced.

    Parameters
    ----------
    results : dict of str to LearningResult
        Per motion name, in the spec's order.
    metrics : dict
        The content of ``learning.json``.
    basis_path : pathlib.Path or None
        The basis manifest written; ``None`` when learning diverged for a motion (:attr:`failed`)
        and no basis set nor ``learning.json`` was written.
    warnings : tuple of str
        Where a motion leaves what the warm start's basis set samples (composed all the same).
    """

    results: dict[str, LearningResult]
    metrics: dict
    basis_path: Path | None
    warnings: tuple[str, ...] = ()

    @property
    def failed(self) -> list[str]:
        """The motions whose learning diverged, in the spec's order.

        Returns
        -------
        list of str
        """
        return [name for name, r in self.results.items() if not r.success]


def _mean(records, name: str) -> list[float] | None:
    values = [getattr(r, name) for r in records]
    if any(v is None for v in values):
        return None
    return [float(v) for v in np.mean(values, axis=0)]


def make_plant(
    plant: str = "analytic",
    *,
    condition: str = "paper",
    seed: int = 0,
    model: str | os.PathLike | None = None,
) -> Plant:
    """The simulated plant of ``bmc learn`` and ``bmc demo``: one place maps names to plants.

    Parameters
    ----------
    plant : str
        One of :data:`PLANTS`: ``analytic`` (:func:`bmc.plants.analytic.demo_plant`) or
        ``mujoco`` (:class:`bmc.plants.mujoco.MujocoPlant` with frictionloss and armature on).
    condition : str
        For ``analytic``, one of :data:`bmc.plants.analytic.DEMO_CONDITIONS`; for ``mujoco``, one
        of :data:`MUJOCO_CONDITIONS`: ``paper`` (no noise) or ``noise`` (encoder quantisation,
        velocity noise, friction drift).
    seed : int
        Seed of the noise and drift, >= 0.
    model : path-like, optional
        An MJCF file of hinge joints for ``mujoco``; ``None`` for the shipped two-joint one.

    Returns
    -------
    Plant

    Raises
    ------
    BmcError
        On an unknown plant or condition, a condition MuJoCo cannot run, a model given for the
        analytic plant, or an MJCF that :class:`~bmc.plants.mujoco.MujocoPlant` refuses.
    """
    if plant == "analytic":
        if model is not None:
            raise BmcError(
                f"plant model: expected none with the analytic plant (an MJCF needs --plant "
                f"mujoco), got {os.fspath(model)!r}"
            )
        if condition not in DEMO_CONDITIONS:
            raise BmcError(
                f"plant condition: expected one of {', '.join(DEMO_CONDITIONS)}, got {condition!r}"
            )
        return demo_plant(condition, seed)
    if plant == "mujoco":
        if condition not in MUJOCO_CONDITIONS:
            raise BmcError(
                f"plant condition: expected {' or '.join(MUJOCO_CONDITIONS)} with the MuJoCo "
                f"plant (it has no Stribeck friction; its rotor inertia is the MJCF's armature), "
                f"got {condition!r}"
            )
        return MujocoPlant(model, MUJOCO_CONDITIONS[condition](seed))
    raise BmcError(f"plant: expected one of {', '.join(PLANTS)}, got {plant!r}")


def model_file(plant: Plant) -> str | None:
    """The MJCF file a plant runs, as recorded in ``learning.json`` and ``metrics.json``.

    Parameters
    ----------
    plant : Plant
        A plant of :func:`make_plant`.

    Returns
    -------
    str or None
        The MuJoCo plant's MJCF path (the shipped one's when it was made without one); ``None``
        for any other plant.
    """
    if not isinstance(plant, MujocoPlant):
        return None
    return os.fspath(plant.model_path) if plant.model_path is not None else default_model_path()


def _model_files(spec: IlcSpec) -> list[str]:
    """The model files a spec names: its inertia guess's and its structure's."""
    guess = getattr(spec.learner.law, "guess", None)
    files = [os.fspath(guess.path)] if isinstance(guess, ModelInertiaGuess) else []
    source = getattr(spec.structure, "source", None)
    return files + ([source] if source else [])


def check_joints(spec: IlcSpec, plant: Plant, where) -> None:
    """Refuse a spec whose motions have another number of joints than the plant, saying what to do.

    Parameters
    ----------
    spec : IlcSpec
        The learning spec.
    plant : Plant
        The simulated plant (``n_joints``).
    where : path-like
        The spec's file, for the message.

    Raises
    ------
    BmcError
        If the counts differ.
    """
    n, m = spec.controller.n_joints, plant.n_joints
    if n != m:
        model = model_file(plant)
        on = f"the MJCF {model}" if model else "the analytic arm"
        raise BmcError(
            f"{where}: the spec's motions and gains have {n} joints, {on} has {m}; expected "
            f"a plant of {n} joints (--plant mujoco --model FILE.xml with {n} hinge joints)"
        )


def run(
    out: str | os.PathLike,
    spec_path: str | os.PathLike | None = None,
    *,
    condition: str = "paper",
    seed: int = 0,
    trials: int | None = None,
    progress: TextIO | None = None,
    plant: str = "analytic",
    model: str | os.PathLike | None = None,
    warm_start: StartSource = None,
) -> LearnRun:
    """Learn every motion of a spec on the simulated plant and write the basis set.

    Parameters
    ----------
    out : path-like
        Output folder (see the module notes); holds the checkpoints a rerun resumes from.
    spec_path : path-like, optional
        The learning spec; the shipped Table I spec (:func:`bmc.files.spec.default_spec_path`) when
        ``None``.
    condition : str
        Plant condition (see :func:`make_plant`).
    seed : int
        Seed of the plant's noise and drift, >= 0.
    trials : int, optional
        Trial budget per motion, overriding the spec's ``max_trials``.
    progress : text stream or None
        Where the progress bars go (the command line passes ``sys.stderr``); none by default.
    plant : str
        ``analytic`` or ``mujoco`` (see :func:`make_plant`).
    model : path-like, optional
        The MuJoCo plant's MJCF; ``None`` for the shipped one.
    warm_start : path-like, ``"guess"`` or None
        Each motion's first feedforward (:func:`bmc.files.warm.first_feedforwards`): zero by
        default; its composition from this basis manifest; or ``"guess"``, eq. (5) with the
        law's guess. A warm start learns with ``min_fold`` 1 (:func:`bmc.ilc.warm.warm_learner`);
        ``learning.json`` and the checkpoints record it (``start``): a checkpoint made from
        another start is not resumed.

    Returns
    -------
    LearnRun
        Its ``basis_path`` is ``None`` when learning diverged for a motion: nothing but the
        checkpoints was written.

    Raises
    ------
    BmcError
        On a bad spec or argument, or a checkpoint in ``out`` made with other settings.
    """
    out = Path(out)
    spec_path = Path(spec_path) if spec_path is not None else default_spec_path()
    spec: IlcSpec = load_spec(spec_path)
    references = [_reference(spec, motion, spec_path) for motion in spec.motions]
    # Every first feedforward before anything is written: a basis that cannot compose one of the
    # motions fails leaving nothing.
    starts = first_feedforwards(spec, list(spec.motions), references, warm_start, where=spec_path)
    start = starts[0].record
    notes = tuple(line for s in starts for line in s.warnings)
    learner = session_learner(spec, start)
    if trials is not None:
        learner = Learner(learner.law, replace(learner.settings, max_trials=trials))
    simulated = make_plant(plant, condition=condition, seed=seed, model=model)
    mjcf = model_file(simulated)
    check_joints(spec, simulated, spec_path)
    # One trial and one update before any checkpoint is written: a plant that cannot run the
    # spec (its control rate, say) or a law that cannot learn on it must fail leaving nothing.
    first = references[0]
    log = simulated.run_trial(first, np.zeros_like(first.q), spec.controller, trial=0)
    learner.law.update(np.zeros_like(first.q), first, log.q, log.qd)
    # The models' content, not their paths, keys the checkpoints: an edited MJCF, inertia guess
    # or structure model must not resume learning made with another.
    model_sha = hashlib.sha256(Path(mjcf).read_bytes()).hexdigest() if mjcf else None
    spec_models = {
        str(path): hashlib.sha256(Path(path).read_bytes()).hexdigest()
        for path in _model_files(spec)
    }
    spec_hash = hashlib.sha256(spec.source.encode()).hexdigest()
    results: dict[str, LearningResult] = {}
    motions_json: dict[str, dict] = {}
    records = []
    for motion, reference, first_ff in zip(spec.motions, references, starts, strict=True):
        meta = {
            "spec_sha256": spec_hash,
            "motion": motion.name,
            "plant": plant,
            "model_sha256": model_sha,
            "spec_models_sha256": spec_models,
            "condition": condition,
            "seed": seed,
            "max_trials": learner.settings.max_trials,
        }
        if start["kind"] != "zero":  # zero-start checkpoints of earlier versions resume as before
            meta["start"] = start
        result = learn(
            simulated,
            reference,
            learner,
            spec.controller,
            checkpoint=StateFolder(
                out / "checkpoints" / file_stem(motion.name), reference.t, reference.n_joints, meta
            ),
            progress=progress,
            label=f"motion {motion.name}",
            tau0=first_ff.tau,
        )
        results[motion.name] = result
        learned = evaluate(simulated, reference, result.tau, spec.controller, EVALUATION_TRIALS)
        oracle = evaluate(
            simulated, reference, simulated.oracle(reference), spec.controller, EVALUATION_TRIALS
        )
        first, best = result.record[0], result.record[result.best_trial]
        motions_json[motion.name] = {
            "success": result.success,
            "status": result.status,
            "message": result.message,
            "trials": result.trials,
            "best_trial": result.best_trial,
            "gain": result.gain,
            "backoffs": result.backoffs,
            "first_qd_rms_rad_s": list(first.qd_rms),
            "best_qd_rms_rad_s": list(best.qd_rms),
            "fold": result.fold,
            "evaluation": {
                "trials": list(EVALUATION_TRIALS),
                "learned_qd_rms_rad_s": _mean(learned, "qd_rms"),
                "oracle_qd_rms_rad_s": _mean(oracle, "qd_rms"),
                "learned_qd_true_rms_rad_s": _mean(learned, "qd_true_rms"),
                "oracle_qd_true_rms_rad_s": _mean(oracle, "qd_true_rms"),
            },
            "record": [r.to_dict() for r in result.record],
        }
        # The best trial, replayed, sizes the learned torque's error for weights and bands.
        log = simulated.run_trial(reference, result.tau, spec.controller, trial=result.best_trial)
        error = torque_error(spec.learner.law, reference, log.q, log.qd)
        motions_json[motion.name]["tau_error_Nm"] = error.tolist()
        records.append(BasisMotion(motion, reference.t, result.tau, reference.q, error))
    metrics = {
        "spec": str(spec_path),
        "spec_sha256": spec_hash,
        "plant": plant,
        "model": mjcf,
        "model_sha256": model_sha,
        "condition": condition,
        "seed": seed,
        "max_trials": learner.settings.max_trials,
        "law": spec.learner.law.kind,
        "start": start,
        "motions": motions_json,
    }
    if any(not r.success for r in results.values()):
        return LearnRun(results, metrics, None, notes)
    basis_path = out / "basis.toml"
    # Learned under the controller's hold: the manifest says so (hold_rate_Hz).
    # The drives' limits and the joint range travel with the basis, for the programs.
    limit = spec.controller.torque_limit
    basis = BasisSet(tuple(records), spec.structure, spec.rate_hz, limit, spec.joint_limits)
    save_basis(basis_path, basis)
    atomic_write(out / "learning.json", json.dumps(metrics, indent=1) + "\n")
    return LearnRun(results, metrics, basis_path, notes)
