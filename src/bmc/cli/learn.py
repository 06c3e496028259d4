"""``bmc learn``: learn a spec's basis torques by ILC on a simulated arm; write the basis set."""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from bmc.cli.parser import check_model
from bmc.experiments import learn
from bmc.report import figures as report

__all__ = ["run"]


def run(args: argparse.Namespace) -> int:
    """Run ``bmc learn [SPEC] --out DIR``: learn, write, print each motion's figures.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``spec`` (or None: the shipped one), ``out``, ``plant_condition``, ``seed``,
        ``trials``, ``plant``, ``model`` and ``warm_start``.

    Returns
    -------
    int
        0, or 1 when learning diverged for a motion: the run failed (one ``bmc: error:`` line
        names them) and wrote no basis set nor ``learning.json``, only its checkpoints.
    """
    start = time.perf_counter()
    check_model(args)
    result = learn.run(
        args.out,
        args.spec,
        condition=args.plant_condition,
        seed=args.seed,
        trials=args.trials,
        progress=sys.stderr,
        plant=args.plant,
        model=args.model,
        warm_start=args.warm_start,
    )
    for line in result.warnings:
        print(f"bmc: warning: {args.warm_start}: {line}", file=sys.stderr)
    doc = result.metrics
    print(
        f"plant: {doc['plant']}" + (f" ({doc['model']})" if doc["model"] else "")
        + f", condition {doc['condition']}, seed {doc['seed']}"
    )  # fmt: skip
    motions = doc["motions"]
    floors = {
        name: m["evaluation"]["oracle_qd_true_rms_rad_s"] or m["evaluation"]["oracle_qd_rms_rad_s"]
        for name, m in motions.items()
    }
    files = report.plot_learning_curves(
        {name: r.record for name, r in result.results.items()}, args.out / "learning_curves", floors
    )
    norm = np.linalg.norm  # over the joints, as the learner's score
    for name, m in motions.items():
        ev = m["evaluation"]
        learned = ev["learned_qd_true_rms_rad_s"] or ev["learned_qd_rms_rad_s"]
        print(
            f"motion {name}: {m['status']} after {m['trials']} trials; RMS velocity error "
            f"{norm(m['first_qd_rms_rad_s']):.3g} -> {norm(m['best_qd_rms_rad_s']):.3g} "
            f"rad/s ({m['fold']:.3g}-fold); fresh trials: learned {norm(learned):.3g}, "
            f"oracle {norm(floors[name]):.3g} rad/s"
        )
    if result.basis_path is not None:
        print(f"basis: {result.basis_path}; record: {args.out / 'learning.json'}")
    print(f"figure: {', '.join(str(f) for f in files)}")
    print(f"done in {time.perf_counter() - start:.1f} s")
    if result.failed:
        # The same rule as `bmc ilc step`: learning that diverged is a failed run, exit 1.
        print(
            f"bmc: error: learning failed: diverged for motion(s) {', '.join(result.failed)}; "
            f"no basis set written (checkpoints kept in {args.out / 'checkpoints'})",
            file=sys.stderr,
        )
        return 1
    return 0
