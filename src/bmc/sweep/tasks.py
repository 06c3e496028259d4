"""A sweep's tasks: one (condition, seed, perturbation) run of the demo's pipeline each.

A task is defined by plain values (:meth:`Task.definition`) and named by their digest
(:attr:`Task.task_id`), so a record file names the very run that made it. A worker receives the
definition as JSON text and returns the records as JSON lines (:func:`run_task`): nothing of
bmc's is pickled on its way to or from a worker, and a worker holds no state between tasks but
numba's compiled code. Each task builds its own plant, whose generators are keyed by its seed and
trial index, and runs with one BLAS thread, so its numbers are the same on any worker, in any
order, bit for bit.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass

from threadpoolctl import threadpool_limits

from bmc.errors import BmcError
from bmc.experiments import demo
from bmc.files.sweep import SWEEP_FORMAT, SweepSpec, records_text
from bmc.motion.paper import table_ii
from bmc.plants.perturbation import Perturbation
from bmc.validation import integer

__all__ = ["METRICS", "Task", "expected_cases", "run_task", "sweep_tasks"]

#: The metrics of every record (:func:`bmc.experiments.demo.tracking_metrics`): rad/s and rad.
METRICS = ("vel_rms", "vel_max", "pos_rms", "pos_max")


@dataclass(frozen=True)
class Task:
    """One run of the demo's pipeline: one condition, one seed, one perturbed arm.

    Parameters
    ----------
    condition : str
        The plant condition.
    seed : int
        Seed of the plant's noise and drift, >= 0.
    draw : int or None
        Index of the perturbation among the seed's draws; ``None`` for the default arm.
    perturbation : Perturbation
        The arm's perturbation.
    evaluation_trials : int
        Evaluation trials per method, >= 1.
    trials : int
        Learning budget of every ILC run, >= 1.

    Raises
    ------
    BmcError
        If a field is of the wrong kind or outside its range.
    """

    condition: str
    seed: int
    draw: int | None
    perturbation: Perturbation
    evaluation_trials: int
    trials: int

    def __post_init__(self) -> None:
        if not isinstance(self.condition, str):
            raise BmcError(f"Task.condition: expected a string, got {self.condition!r}")
        if not isinstance(self.perturbation, Perturbation):
            kind = type(self.perturbation).__name__
            raise BmcError(f"Task.perturbation: expected a Perturbation, got {kind}")
        integer("Task.seed", self.seed)
        if self.draw is not None:
            integer("Task.draw", self.draw)
        integer("Task.evaluation_trials", self.evaluation_trials, low=1)
        integer("Task.trials", self.trials, low=1)

    def definition(self) -> dict:
        """The task as plain values: everything its run depends on.

        Returns
        -------
        dict
            ``format``, ``condition``, ``seed``, ``draw``, ``perturbation`` (its
            :meth:`~bmc.plants.perturbation.Perturbation.as_dict`), ``evaluation_trials`` and
            ``trials``.
        """
        return {
            "format": SWEEP_FORMAT,
            "condition": self.condition,
            "seed": self.seed,
            "draw": self.draw,
            "perturbation": self.perturbation.as_dict(),
            "evaluation_trials": self.evaluation_trials,
            "trials": self.trials,
        }

    def text(self) -> str:
        """The definition as canonical JSON: keys sorted, floats exact (``repr``).

        Returns
        -------
        str
        """
        return json.dumps(self.definition(), sort_keys=True, separators=(",", ":"))

    @property
    def task_id(self) -> str:
        """The task's name: the first 20 hex digits of the SHA-256 of :meth:`text`.

        Returns
        -------
        str
        """
        return hashlib.sha256(self.text().encode()).hexdigest()[:20]

    @classmethod
    def from_text(cls, text: str) -> Task:
        """The task of :meth:`text`.

        Parameters
        ----------
        text : str
            A task's JSON definition.

        Returns
        -------
        Task

        Raises
        ------
        BmcError
            If the text is not a task's definition of this format.
        """
        try:
            values = json.loads(text)
        except ValueError as exc:
            raise BmcError(f"sweep task: expected its JSON definition ({exc})") from None
        keys = {"format", *(name for name in cls.__dataclass_fields__)}
        if not isinstance(values, dict) or set(values) != keys:
            raise BmcError(f"sweep task: expected the keys {', '.join(sorted(keys))}")
        if values.pop("format") != SWEEP_FORMAT:
            raise BmcError(f"sweep task: expected the format {SWEEP_FORMAT!r}")
        values["perturbation"] = Perturbation.from_dict(values["perturbation"])
        return cls(**values)

    def records(self, metrics: dict) -> list[dict]:
        """The task's records from its run's metrics: one per case and method.

        Parameters
        ----------
        metrics : dict
            :attr:`bmc.experiments.demo.DemoResult.metrics` of the task's run.

        Returns
        -------
        list of dict
            Each with ``task`` (:attr:`task_id`), ``condition``, ``seed``, ``draw``,
            ``perturbation``, ``case``, ``method`` and the :data:`METRICS`; ordered by case,
            then method, as the run gave them.
        """
        head = self._head()
        cases = metrics["conditions"][self.condition]["cases"]
        return [
            head | {"case": case, "method": method} | {k: values[k] for k in METRICS}
            for case, methods in cases.items()
            for method, values in methods.items()
        ]

    def matches(self, records: list[dict], expected: set[tuple[str, str]]) -> bool:
        """Whether ``records`` are this task's, whole: one per expected (case, method).

        Parameters
        ----------
        records : list of dict
            A record file's content.
        expected : set of (str, str)
            Every (case, method) a task records.

        Returns
        -------
        bool
        """
        head = self._head()
        keys = {*head, "case", "method", *METRICS}
        seen = set()
        for r in records:
            if set(r) != keys or any(r[k] != v for k, v in head.items()):
                return False
            if not all(_finite(r[k]) for k in METRICS):
                return False
            seen.add((r["case"], r["method"]))
        return len(records) == len(expected) and seen == expected

    def _head(self) -> dict:
        """The fields every record of this task starts with."""
        return {
            "task": self.task_id,
            "condition": self.condition,
            "seed": self.seed,
            "draw": self.draw,
            "perturbation": self.perturbation.as_dict(),
        }


def sweep_tasks(spec: SweepSpec) -> list[Task]:
    """Every task of a sweep: seeds, then draws, then conditions.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.

    Returns
    -------
    list of Task
        Distinct tasks; the same conditions see the same perturbed arms at a seed.
    """
    return [
        Task(condition, seed, draw, perturbation, spec.evaluation_trials, spec.trials)
        for seed in spec.seeds
        for draw, perturbation in spec.perturbations(seed)
        for condition in spec.conditions
    ]


def expected_cases() -> set[tuple[str, str]]:
    """Every (case, method) a task records: Table II's cases times the demo's methods.

    Returns
    -------
    set of (str, str)
    """
    return {(m.name, method) for m in table_ii() for method in demo.METHODS}


def run_task(text: str) -> str:
    """Run one task: the function a worker runs, JSON in, JSON lines out.

    Parameters
    ----------
    text : str
        The task's :meth:`Task.text`.

    Returns
    -------
    str
        Its records (:meth:`Task.records`) as JSON lines
        (:func:`bmc.files.sweep.records_text`).

    Raises
    ------
    BmcError
        If the definition is refused or the run fails (a learning run that does not converge
        within the budget).
    """
    task = Task.from_text(text)
    # One BLAS thread: the worker processes are the parallelism, and the numbers do not depend
    # on the machine's thread count.
    with threadpool_limits(limits=1, user_api="blas"):
        result = demo.run(
            None,
            conditions=[task.condition],
            seed=task.seed,
            trials=task.trials,
            log_line=_quiet,
            workers=1,
            perturbation=task.perturbation,
            evaluation_trials=task.evaluation_trials,
        )
    return records_text(task.records(result.metrics))


def _quiet(line: str) -> None:
    """A task's progress lines: dropped (the sweep's bar counts tasks)."""


def _finite(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
