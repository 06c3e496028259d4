"""The embedded default job: compose the five Table II targets from an exact Table I basis set.

Until the simulated arm and learning exist, the basis torques are the default arm's exact inverse
dynamics (DESIGN.md §5, paper-structure condition). The pipeline goes through the files a user
would hand to ``bmc compose``: it writes the basis set, reads it back, composes every target and
compares each composed torque with the arm's exact torque.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bmc.compose import Composition, PTable, compose, p_table
from bmc.experiments.exact import exact_basis, exact_torque
from bmc.experiments.paper import table_i, table_ii
from bmc.io import atomic_write, load_basis, load_target, save_basis, save_target, write_torque
from bmc.plants.two_link import TwoLinkArm

__all__ = ["DemoResult", "run"]


@dataclass(frozen=True, eq=False)
class DemoResult:
    """What the demo produced.

    Parameters
    ----------
    table : PTable
        The p-table of the basis set read back from its files.
    compositions : list of Composition
        One per Table II case, in order.
    exact : list of numpy.ndarray, each shape (M, 2)
        The arm's exact torque of each case, N·m.
    metrics : dict
        Per case: peak torque, largest error relative to the peak (all samples, and away from the
        first and last sample), and the worst condition number along the target.
    """

    table: PTable
    compositions: list[Composition]
    exact: list[np.ndarray]
    metrics: dict


def run(out: Path, rate: float = 1000.0, progress: Callable[[str], None] = print) -> DemoResult:
    """Run the demo and write its files under ``out``.

    Parameters
    ----------
    out : pathlib.Path
        Output folder: ``basis/`` (manifest + CSVs), ``targets/`` (TOML), ``case<k>_tau.csv``,
        ``metrics.json``.
    rate : float, optional
        Sample rate of basis records and outputs, Hz.
    progress : callable, optional
        Receives one line per stage.

    Returns
    -------
    DemoResult
    """
    out = Path(out)
    arm = TwoLinkArm()
    progress("[1/3] exact basis torques of Table I on the default arm -> basis/basis.toml")
    save_basis(out / "basis" / "basis.toml", exact_basis(arm, table_i(), rate))
    basis = load_basis(out / "basis" / "basis.toml")
    table = p_table(basis)
    progress(
        f"[2/3] p-table: cond B(t) min {table.condition.min():.0f}, "
        f"median {np.median(table.condition):.0f}, max {table.condition.max():.0f}"
    )
    comps, exacts, cases = [], [], {}
    for target in table_ii():
        path = out / "targets" / f"case{target.name}.toml"
        save_target(path, target)
        target = load_target(path, basis.primitive)
        comp = compose(table, target, rate)
        write_torque(out / f"case{target.name}_tau.csv", comp)
        _, tau = exact_torque(arm, target, rate)
        err = np.abs(comp.tau - tau).max(axis=1)
        peak = float(np.abs(tau).max())
        cases[target.name] = {
            "duration_s": target.duration,
            "peak_Nm": peak,
            "max_error_rel": float(err.max() / peak),
            "max_error_rel_inner": float(err[1:-1].max() / peak),
            "max_condition": float(comp.condition.max()),
        }
        comps.append(comp)
        exacts.append(tau)
        progress(
            f"[3/3] case {target.name}: composed {comp.t.size} samples, "
            f"max error {cases[target.name]['max_error_rel']:.2e} of peak {peak:.2f} N·m"
        )
    metrics = {"cases": cases, "rate_Hz": rate}
    atomic_write(out / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    return DemoResult(table, comps, exacts, metrics)
