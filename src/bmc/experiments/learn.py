"""The ``bmc learn`` pipeline: learn every basis motion of a spec on the simulated arm.

For each motion of the spec (:func:`bmc.ilc.load_spec`) the learner runs on the analytic plant
under the chosen condition, checkpointing after every trial under ``OUT/checkpoints/<name>/``;
started again on the same ``OUT`` it resumes each motion from its last finished trial. Then the
learned torque and the plant's ``oracle`` are each run on the same fresh trials (same seed, trial
keys ``EVALUATION_TRIALS``) to compare the learned torque with the floor the plant's own inverse
dynamics leave (DESIGN.md §6). Outputs:

- ``OUT/basis.toml`` and ``OUT/<name>.csv``: the plain-text basis set of DESIGN.md §4
  (``t_s, q1_rad, q2_rad, tau1_Nm, tau2_Nm``; ``q`` the reference), which ``bmc compose`` reads;
- ``OUT/learning.json``: per motion, the status, the per-trial error record and the evaluation;
- the learning-curve figure (``bmc.report.plot_learning_curves``), written by the command line.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TextIO

import numpy as np

from bmc.compose import BasisMotion, BasisSet
from bmc.errors import BmcError
from bmc.ilc import IlcSpec, Learner, LearningResult, default_spec_path, evaluate, learn, load_spec
from bmc.io import atomic_write, save_basis
from bmc.plants.analytic import DEMO_CONDITIONS, demo_plant

__all__ = ["EVALUATION_TRIALS", "LearnRun", "run"]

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
    basis_path : pathlib.Path
        The basis manifest written.
    """

    results: dict[str, LearningResult]
    metrics: dict
    basis_path: Path


def _mean(records, name: str) -> list[float] | None:
    values = [getattr(r, name) for r in records]
    if any(v is None for v in values):
        return None
    return [float(v) for v in np.mean(values, axis=0)]


def run(
    out: str | os.PathLike,
    spec_path: str | os.PathLike | None = None,
    condition: str = "paper",
    seed: int = 0,
    trials: int | None = None,
    progress: TextIO | None = None,
) -> LearnRun:
    """Learn every motion of a spec on the simulated plant and write the basis set.

    Parameters
    ----------
    out : path-like
        Output folder (see the module notes); holds the checkpoints a rerun resumes from.
    spec_path : path-like, optional
        The learning spec; the shipped Table I spec (:func:`bmc.ilc.default_spec_path`) when
        ``None``.
    condition : str
        Plant condition, one of :data:`bmc.plants.analytic.DEMO_CONDITIONS`.
    seed : int
        Seed of the plant's noise and drift, >= 0.
    trials : int, optional
        Trial budget per motion, overriding the spec's ``max_trials``.
    progress : text stream or None
        Where the progress bars go (the command line passes ``sys.stderr``); none by default.

    Returns
    -------
    LearnRun

    Raises
    ------
    BmcError
        On a bad spec or argument, or a checkpoint in ``out`` made with other settings.
    """
    out = Path(out)
    spec_path = Path(spec_path) if spec_path is not None else default_spec_path()
    spec: IlcSpec = load_spec(spec_path)
    if condition not in DEMO_CONDITIONS:
        raise BmcError(
            f"plant condition: expected one of {', '.join(DEMO_CONDITIONS)}, got {condition!r}"
        )
    learner = spec.learner
    if trials is not None:
        learner = Learner(learner.law, replace(learner.settings, max_trials=trials))
    plant = demo_plant(condition, seed)
    spec_hash = hashlib.sha256(spec.source.encode()).hexdigest()
    results: dict[str, LearningResult] = {}
    motions_json: dict[str, dict] = {}
    records = []
    for motion in spec.motions:
        reference = spec.reference(motion)
        meta = {
            "spec_sha256": spec_hash,
            "motion": motion.name,
            "condition": condition,
            "seed": seed,
            "max_trials": learner.settings.max_trials,
        }
        result = learn(
            plant,
            reference,
            learner,
            spec.controller,
            checkpoint=out / "checkpoints" / motion.name,
            meta=meta,
            progress=progress,
            label=f"motion {motion.name}",
        )
        results[motion.name] = result
        learned = evaluate(plant, reference, result.tau, spec.controller, EVALUATION_TRIALS)
        oracle = evaluate(
            plant, reference, plant.oracle(reference), spec.controller, EVALUATION_TRIALS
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
        records.append(BasisMotion(motion, reference.t, result.tau, reference.q))
    basis_path = out / "basis.toml"
    save_basis(basis_path, BasisSet(tuple(records)))
    metrics = {
        "spec": str(spec_path),
        "spec_sha256": spec_hash,
        "condition": condition,
        "seed": seed,
        "max_trials": learner.settings.max_trials,
        "law": spec.learner.law.kind,
        "motions": motions_json,
    }
    atomic_write(out / "learning.json", json.dumps(metrics, indent=1) + "\n")
    return LearnRun(results, metrics, basis_path)
