"""``bmc design``: choose basis motions for an envelope and write their learning spec.

The command's flags are in :func:`bmc.cli.parser.add_design_parser` (importable from here too),
so that the parser loads none of the design code.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bmc.cli.parser import add_design_parser
from bmc.design.objective import WorstCaseGain
from bmc.design.search import design_basis
from bmc.errors import BmcError
from bmc.files.atomic import atomic_write
from bmc.files.envelope import (
    load_envelope,
    load_spec_text,
    spec_text,
)
from bmc.structure import ModelStructure, PaperTwoLink, Structure

__all__ = ["add_design_parser", "main_design", "run"]


# The command


def _summary(label: str, amp: WorstCaseGain) -> str:
    name, at = amp.worst_at
    return (
        f"{label}: worst-case noise amplification {amp.worst:.4g} (target {name!r} at "
        f"t = {at:.3g} s); max cond B(t) {amp.max_condition:.4g}"
    )


def _structure_line(structure: Structure) -> list[str]:
    """A header line naming a structure other than the paper's (none for the paper's)."""
    if isinstance(structure, PaperTwoLink):
        return []
    what = f"kind {structure.kind!r}"
    if isinstance(structure, ModelStructure):
        name = Path(structure.source).name if structure.source else "a model built in code"
        switches = ", ".join(
            f"{k} {'on' if getattr(structure, k) else 'off'}"
            for k in ("rotor_inertia", "viscous", "coulomb", "gravity")
        )
        what = f"model {name} ({switches})"
    return [
        f"Designed for the structure {what}: {structure.n_unknowns} unknowns, "
        f"{structure.n_joints} joints ([structure] below; `bmc learn` writes it into the basis "
        "manifest, so that the learned basis composes under it)."
    ]


def main_design(
    envelope_path: str | os.PathLike,
    out_path: str | os.PathLike,
    log_line: Callable[[str], object] = print,
) -> int:
    """Run ``bmc design ENVELOPE.toml --out SPEC.toml``: design, write the spec, print the figures.

    Parameters
    ----------
    envelope_path : path-like
        The envelope TOML (module docstring).
    out_path : path-like
        The learning spec to write, atomically; :func:`bmc.files.spec.load_spec` reads it and
        ``bmc learn`` runs it.
    log_line : callable, optional
        Receives each line of the summary.

    Returns
    -------
    int
        0 on success (errors raise :class:`~bmc.errors.BmcError`).
    """
    envelope = load_envelope(envelope_path)
    # The optimiser takes a minute: an --out that cannot be written is found before it starts.
    _check_writable(Path(out_path), Path(envelope_path))
    log_line(
        f"designing {envelope.n_motions} basis motions for {len(envelope.targets)} targets "
        f"(seed {envelope.seed}, {envelope.max_iterations} generations)"
    )
    design = design_basis(envelope, progress=sys.stderr)
    lines = [_summary("design", design.worst_case_gain)]
    comparison = envelope.comparison()
    if comparison is not None:
        label = comparison[0]
        lines.append(_summary(label, design.reference))
        short = "Table I" if label.endswith("Table I basis") else f"the {label}"
        ratio = design.reference.worst / design.worst_case_gain.worst
        lines.append(f"the design amplifies basis-torque errors {ratio:.3g}x less than {short}")
    header = [
        f"Basis motions designed by `bmc design` from {Path(envelope_path).name} "
        f"(seed {envelope.seed}, {len(envelope.targets)} targets, {envelope.samples} samples).",
        *_structure_line(envelope.structure),
        *lines,
        "Noise amplification: max over targets and primitive time of ||N_x1 B^+ S|| + "
        "||N_x2 (integral of B^+ S)|| (see bmc.design).",
        "",
    ]
    text = spec_text(envelope, design.motions, header=header, path=out_path)
    # The written file must load (its model files relative to its folder): fail before writing.
    spec = load_spec_text(text, Path(out_path).parent)
    if len(spec.motions) != len(design.motions):  # pragma: no cover - spec_text writes them all
        raise BmcError("design: the spec lost motions")
    atomic_write(out_path, text)
    for line in lines:
        log_line(line)
    for m in design.motions:
        log_line(
            f"motion {m.name}: scales {np.round(m.scales, 4).tolist()}, start "
            f"{np.round(np.rad2deg(m.start), 3).tolist()} deg, rate {m.time_scale.slope:g}"
        )
    log_line(
        f"{out_path}: {len(design.motions)} motions; optimiser {design.seconds:.1f} s, "
        f"{design.evaluations} evaluations; run it with `bmc learn {out_path} --out DIR`"
    )
    return 0


def _check_writable(out: Path, envelope: Path) -> None:
    """Refuse an output the spec cannot be written to, before any work: one line naming it."""
    if out.exists() and out.resolve() == envelope.resolve():
        raise BmcError(f"--out {out}: is the envelope itself; expected another file")
    if out.is_dir():
        raise BmcError(f"--out {out}: is a folder; expected a file name for the spec")
    folder = out.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent  # atomic_write makes the missing folders: probe where it would
    if not folder.is_dir():
        raise BmcError(f"--out {out}: {folder} is not a folder; expected a writable folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".probe", dir=folder)
    except OSError as exc:
        raise BmcError(
            f"--out {out}: cannot write in {folder} ({exc.strerror or exc}); expected a "
            "writable folder"
        ) from None
    os.close(fd)
    os.unlink(probe)


def run(args: argparse.Namespace) -> int:
    """Run ``bmc design ENVELOPE --out SPEC`` (:func:`main_design`).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed by :func:`bmc.cli.parser.build_parser`: ``envelope`` and ``out``.

    Returns
    -------
    int
        0 (errors raise :class:`~bmc.errors.BmcError`).
    """
    return main_design(args.envelope, args.out)
