"""Design envelope files (TOML) and the learning spec written for a designed basis."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bmc.design.envelope import (
    DEFAULT_SCALE_ABS_MIN,
    LEARNING_TABLES,
    POLISH_EVALUATIONS,
    Envelope,
    TargetRange,
)
from bmc.design.objective import (
    DEFAULT_SAMPLES,
)
from bmc.design.search import DESIGN_DIGITS
from bmc.errors import BmcError, FileFormatError
from bmc.files.basis import _structure, _structure_table, file_reference
from bmc.files.target import _motion, _motion_table, _primitive, _primitive_table, _time_scale
from bmc.files.toml import _load_toml, _Table, _toml_text
from bmc.motion.motion import Motion
from bmc.motion.primitive import Primitive
from bmc.motion.time_scale import Linear
from bmc.numerics.rounding import significant
from bmc.structure import Structure
from bmc.validation import ordered_bounds

__all__ = [
    "load_envelope",
    "load_spec_text",
    "spec_text",
]


def _numbers(table: _Table, key: str, what: str, n: int, required=True, default=None):
    return table.get(key, "numbers", what, default=default, required=required, length=n)


def _envelope_structure(table: _Table | None, path: Path) -> Structure:
    """The ``[structure]`` table, parsed as a manifest's (:func:`bmc.files.basis.load_basis`)."""
    if table is not None and table.data.get("kind") == "time_scale_only":
        raise FileFormatError(
            f'{path} structure.kind: expected "paper_two_link" or "model", got '
            "'time_scale_only' (its path is fixed, which leaves nothing to design)"
        )
    return _structure(table, [], path)


def _motions(tables, primitive: Primitive, default: str) -> list[Motion]:
    out = []
    for i, t in enumerate(tables or []):
        name = t.get("name", "string", default=f"{default}{i + 1}", required=False)
        out.append(_motion(t, primitive, f"{t.where}", name))
        t.done()
    return out


def load_envelope(path: str | os.PathLike) -> Envelope:
    """Read an envelope TOML strictly (the format is in the module docstring).

    Parameters
    ----------
    path : path-like
        The envelope. A model file of ``[structure]`` is relative to its folder.

    Returns
    -------
    Envelope
        Its ``controller``, ``law`` and ``learning`` tables are checked by loading a spec with
        them and the structure (:func:`bmc.files.spec.load_spec`, model files relative to the
        envelope's folder).

    Raises
    ------
    FileFormatError
        On a missing or unknown key or a bad value: one line naming the file and the field.
    """
    path = Path(path)
    doc = _Table(_load_toml(path), str(path))
    try:
        primitive = _primitive(doc.get("primitive", "table", "[primitive] as in a manifest"))
        structure_table = doc.get("structure", "table", required=False)
        bounds = doc.get("bounds", "table", "[bounds] of the basis motions")
        design = doc.get("design", "table", "[design] with n_motions")
        target_tables = doc.get("target", "tables", required=False)
        reference_tables = doc.get("reference", "tables", required=False)
        range_table = doc.get("target_range", "table", required=False)
        learning = {}
        for name in LEARNING_TABLES:
            table = doc.get(name, "table", required=False)
            if table is not None:
                learning[name] = dict(table.data)
        # A law's model file is the envelope's, relative to it: hold it absolute, so that the
        # spec names it from wherever it is written.
        law = learning.get("law", {})
        if isinstance(law.get("guess_model"), str):
            law["guess_model"] = str((path.parent / law["guess_model"]).resolve())
        doc.done()
        structure = _envelope_structure(structure_table, path)
        n = structure.n_joints
        rad = np.deg2rad
        per_joint = "one per joint"
        degrees = "degrees, one per joint"
        b = {
            "start_min": rad(_numbers(bounds, "start_deg_min", degrees, n)),
            "start_max": rad(_numbers(bounds, "start_deg_max", degrees, n)),
            "scale_min": _numbers(bounds, "scale_min", per_joint, n),
            "scale_max": _numbers(bounds, "scale_max", per_joint, n),
            "scale_abs_min": _numbers(
                bounds, "scale_abs_min", per_joint, n, required=False,
                default=[DEFAULT_SCALE_ABS_MIN] * n,
            ),
            "joint_min": rad(_numbers(bounds, "joint_min_deg", degrees, n)),
            "joint_max": rad(_numbers(bounds, "joint_max_deg", degrees, n)),
            "speed_limit": _numbers(bounds, "speed_limit_rad_s", "rad/s, one per joint", n),
            "slope_min": bounds.get("rate_min", "number", "linear time-scale rate"),
            "slope_max": bounds.get("rate_max", "number", "linear time-scale rate"),
        }  # fmt: skip
        bounds.done()
        opts = {
            "n_motions": design.get("n_motions", "integer", "basis motions"),
            "seed": design.get("seed", "integer", default=0, required=False),
            "max_iterations": design.get("max_iterations", "integer", default=100, required=False),
            "population": design.get("population", "integer", default=10, required=False),
            "polish_evaluations": design.get(
                "polish_evaluations", "integer", default=POLISH_EVALUATIONS, required=False
            ),
            "samples": design.get("samples", "integer", default=DEFAULT_SAMPLES, required=False),
            "basis_error": _numbers(
                design, "basis_error_Nm", "N·m, one per joint", n, required=False,
                default=[1.0] * n,
            ),
        }  # fmt: skip
        design.done()
        targets = _motions(target_tables, primitive, "target")
        reference = _motions(reference_tables, primitive, "reference")
        if range_table is not None:
            # The draws need a sound joint range; the Envelope checks the rest below.
            low, high = np.rad2deg(b["joint_min"]), np.rad2deg(b["joint_max"])
            ordered_bounds("bounds", "joint_min_deg", "joint_max_deg", low, high, strict=True)
            r = range_table
            spec = TargetRange(
                _numbers(r, "scale_min", per_joint, n),
                _numbers(r, "scale_max", per_joint, n),
                rad(_numbers(r, "start_deg_min", degrees, n)),
                rad(_numbers(r, "start_deg_max", degrees, n)),
                tuple(_time_scale(x) for x in r.get("time_scales", "tables", "time scales")),
                r.get("samples", "integer", "how many targets"),
                r.get("seed", "integer", default=0, required=False),
            )
            r.done()
            targets += spec.motions(primitive, b["joint_min"], b["joint_max"])
        envelope = Envelope(
            primitive, **b, **opts, targets=tuple(targets), learning=learning,
            structure=structure, reference=tuple(reference),
        )  # fmt: skip
    except FileFormatError:
        raise
    except BmcError as exc:
        raise FileFormatError(f"{path}: {exc}") from None
    try:
        _validate_learning(envelope, path)
    except BmcError as exc:
        raise FileFormatError(f"{path}: [controller]/[law]/[learning]: {exc}") from None
    return envelope


# The spec (TOML) that `bmc learn` runs


def _learning_tables(envelope: Envelope) -> dict:
    """The envelope's ``controller``, ``law``, ``learning`` tables, the shipped spec's if absent."""
    from bmc.files.spec import default_spec_path

    default = _load_toml(default_spec_path())
    return {name: envelope.learning.get(name, default.get(name)) for name in LEARNING_TABLES}


def spec_text(
    envelope: Envelope,
    motions: Sequence[Motion],
    *,
    header: Sequence[str] = (),
    path: str | os.PathLike = "spec.toml",
) -> str:
    """A learning spec in the shipped spec's format, with the envelope's learning settings.

    Parameters
    ----------
    envelope : Envelope
        Gives the primitive, the ``controller``, ``law`` and ``learning`` tables (the shipped
        default spec's where the envelope has none; a ``guess_model``, relative to the envelope,
        is named from ``path`` like the structure's model) and the structure, written as the
        spec's ``[structure]`` table (none for the paper's), which ``bmc learn`` writes into the
        basis manifest.
    motions : sequence of Motion
        The basis motions, linear time scales; their numbers are written to the designer's 12
        significant digits.
    header : sequence of str, optional
        Comment lines for the top of the file (without ``#``).
    path : path-like, optional
        Where the spec is to be written: the structure's model file is named relative to its
        folder when it lies inside it, absolute otherwise (as
        :func:`bmc.files.basis.save_basis` names it in a manifest). ``spec.toml`` in the current
        folder by default.

    Returns
    -------
    str
        TOML that :func:`bmc.files.spec.load_spec` reads.
    """
    doc: dict = {"primitive": _primitive_table(envelope.primitive, DESIGN_DIGITS)}
    for name, table in _learning_tables(envelope).items():
        if table is None:
            continue
        table = dict(table)
        if isinstance(table.get("guess_model"), str):
            table["guess_model"] = file_reference(table["guess_model"], path)
        doc[name] = table
    structure = _structure_table(envelope.structure, Path(path))
    if structure is not None:
        doc["structure"] = structure
    doc["motion"] = []
    for m in motions:
        if not isinstance(m.time_scale, Linear):
            raise BmcError(f"motion {m.name!r}: expected a linear time scale (eq. 23)")
        table = _motion_table(m, DESIGN_DIGITS)
        [table["time_scale"]["rate"]] = significant([m.time_scale.slope], DESIGN_DIGITS)
        doc["motion"].append(table)
    return _toml_text(doc, header)


def load_spec_text(text: str, folder: str | os.PathLike):
    """Load a learning spec's text as the spec file in ``folder`` would load.

    ``bmc design`` checks the spec it is about to write this way, before writing it.

    Parameters
    ----------
    text : str
        The spec's TOML text.
    folder : path-like
        The folder the spec would be written to: its model files are named relative to it.

    Returns
    -------
    IlcSpec
        The spec, as :func:`bmc.files.spec.load_spec` reads it.

    Raises
    ------
    BmcError
        If the text is not a valid spec (the message names the field, not a scratch file).
    """
    from bmc.files.spec import load_spec

    with tempfile.TemporaryDirectory(prefix="bmc-design-") as scratch:
        path = Path(scratch) / "spec.toml"
        path.write_text(text, encoding="utf-8")
        try:
            return load_spec(path, folder)
        except BmcError as exc:
            raise BmcError(str(exc).replace(f"{path}: ", "").replace(str(path), "spec")) from None


def _validate_learning(envelope: Envelope, path: Path) -> None:
    """Load a spec with the envelope's learning settings and structure, as if written at ``path``.

    Its one motion is the first target on a linear time scale: the tables are checked against
    the structure's joint count (an arm other than two joints needs its own ``[controller]`` and
    ``[law]``; the shipped spec's are the paper's arm's).
    """
    x = envelope.targets[0]
    probe = Motion(envelope.primitive, x.scales, x.start, Linear(1.0), "probe")
    load_spec_text(spec_text(envelope, [probe], path=path), path.parent)
