"""The demo's hooks for sweeps: several evaluation trials, their metrics the mean of each trial's
(each its own noise draw), the logs those of the first."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.errors import BmcError
from bmc.experiments import demo
from bmc.plants.perturbation import Perturbation


def test_evaluation_trials_are_averaged():
    # The noise condition: each evaluation trial has its own noise and drift. 15 learning trials
    # learn the Table I basis within its path tolerance (a smoke budget).
    p = Perturbation(mass=(1.1, 0.9))
    result = demo.run(
        None, conditions=["noise"], seed=1, trials=15, log_line=lambda line: None, workers=1,
        perturbation=p, evaluation_trials=2,
    )  # fmt: skip
    condition = result.conditions["noise"]
    plant = demo.condition_plant("noise", 1, perturbation=p)
    spec = result.spec
    for case, run in list(condition.cases.items())[:2]:
        for method in ("BMC", "CTM", "oracle"):
            log = run.logs[method]
            assert log.trial == demo.EVALUATION_TRIAL
            each = [
                demo.tracking_metrics(
                    plant.run_trial(run.reference, log.feedforward, spec.controller, trial=t),
                    run.reference,
                )
                for t in (demo.EVALUATION_TRIAL, demo.EVALUATION_TRIAL + 1)
            ]
            assert each[0]["vel_rms"] != each[1]["vel_rms"]  # two noise draws
            for key, value in run.metrics[method].items():
                assert value == pytest.approx(np.mean([m[key] for m in each]), rel=1e-12), (
                    case,
                    method,
                    key,
                )
    assert result.metrics["conditions"]["noise"]["cases"][case] == run.metrics


def test_evaluation_trials_are_checked():
    with pytest.raises(BmcError, match="demo evaluation_trials: expected an integer >= 1"):
        demo.run(None, conditions=["paper"], evaluation_trials=0)
