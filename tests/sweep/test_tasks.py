"""A sweep's tasks: named by their definitions, the perturbations drawn per seed, and a record
file accepted only when it is its task's, whole."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bmc.errors import BmcError
from bmc.experiments.demo import METHODS
from bmc.files.sweep import SweepSpec
from bmc.plants.perturbation import Perturbation, PerturbationRanges
from bmc.sweep.tasks import METRICS, Task, expected_cases, sweep_tasks


def _spec(**changes) -> SweepSpec:
    values = {"conditions": ("paper", "noise"), "seeds": (0, 1, 2), "draws": 2} | changes
    return SweepSpec(**values)


def test_tasks_and_their_ids():
    tasks = sweep_tasks(_spec())
    assert len(tasks) == 3 * 2 * 2
    assert len({t.task_id for t in tasks}) == len(tasks)
    for task in tasks:
        again = Task.from_text(task.text())
        assert again == task and again.task_id == task.task_id
    # Another learning budget, or another evaluation count, is another task.
    assert {t.task_id for t in sweep_tasks(_spec(trials=99))}.isdisjoint(t.task_id for t in tasks)
    assert {t.task_id for t in sweep_tasks(_spec(evaluation_trials=2))}.isdisjoint(
        t.task_id for t in tasks
    )


def test_perturbations_are_per_seed_and_draw():
    spec = _spec()
    tasks = sweep_tasks(spec)
    # Both conditions of a seed and draw run on the same arm; the draws differ.
    arms = {(t.seed, t.draw): t.perturbation for t in tasks if t.condition == "paper"}
    assert all(t.perturbation == arms[t.seed, t.draw] for t in tasks)
    assert len(set(arms.values())) == len(arms)
    # A seed's draws do not depend on the other seeds, nor on the conditions.
    alone = sweep_tasks(_spec(seeds=(2,), conditions=("stribeck",)))
    assert [t.perturbation for t in alone] == [arms[2, 0], arms[2, 1]]
    # Factors within ±20 % by default, the rotor kept.
    for p in arms.values():
        for name in ("mass", "inertia", "friction"):
            assert np.all(np.abs(getattr(p, name) - 1.0) <= 0.2)
        assert p.rotor is None
    # A narrower mass range leaves the other factors as they were.
    narrow = _spec(ranges=PerturbationRanges(mass=0.0))
    for t, n in zip(tasks, sweep_tasks(narrow), strict=True):
        np.testing.assert_array_equal(n.perturbation.mass, [1.0, 1.0])
        np.testing.assert_array_equal(n.perturbation.friction, t.perturbation.friction)


def test_no_draws_is_the_default_arm():
    tasks = sweep_tasks(_spec(draws=0))
    assert len(tasks) == 6 and all(t.draw is None and t.perturbation.is_identity for t in tasks)


def _records(task: Task) -> list[dict]:
    metrics = {"conditions": {task.condition: {"cases": {}}}}
    cases = metrics["conditions"][task.condition]["cases"]
    for case, method in sorted(expected_cases()):
        cases.setdefault(case, {})[method] = dict.fromkeys(METRICS, 0.5)
    return task.records(metrics)


def test_a_record_file_must_be_its_tasks_whole():
    task, other = sweep_tasks(_spec())[:2]
    expected = expected_cases()
    records = _records(task)
    assert len(records) == 5 * len(METHODS) and task.matches(records, expected)
    assert not task.matches(_records(other), expected)
    assert not task.matches(records[:-1], expected)
    assert not task.matches([*records, records[0]], expected)
    changed = json.loads(json.dumps(records))
    changed[3]["vel_rms"] = "0.5"
    assert not task.matches(changed, expected)
    changed = json.loads(json.dumps(records))
    changed[3]["perturbation"]["mass"][0] += 1e-12
    assert not task.matches(changed, expected)


def test_a_task_definition_is_checked():
    with pytest.raises(BmcError, match=r"Task\.trials"):
        Task("paper", 0, None, Perturbation(), 1, 0)
    with pytest.raises(BmcError, match="sweep task"):
        Task.from_text('{"format": "bmc sweep 0"}')
    text = json.loads(sweep_tasks(_spec())[0].text())
    text["format"] = "bmc sweep 0"
    with pytest.raises(BmcError, match="format"):
        Task.from_text(json.dumps(text))
