"""Learning spec files (TOML): the controller, the law and the learner's settings."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

import numpy as np

from bmc.control import HybridController
from bmc.errors import BmcError, FileFormatError
from bmc.files.basis import _structure
from bmc.files.limits import read_joint_limits
from bmc.files.target import _motion, _primitive
from bmc.files.text import read_text
from bmc.files.toml import _parse_toml, _Table
from bmc.ilc.laws import (
    ArimotoLaw,
    InertiaGuess,
    InverseModelLaw,
    LearningLaw,
    ModelInertiaGuess,
    NaiveLaw,
    QFilter,
)
from bmc.ilc.learner import Learner, LearnerSettings
from bmc.ilc.spec import IlcSpec
from bmc.motion.motion import Motion
from bmc.trial import Reference

__all__ = ["default_spec_path", "load_spec"]


def default_spec_path() -> Path:
    """The shipped default spec: the paper's Table I with the paper's gains.

    Returns
    -------
    pathlib.Path
    """
    return Path(str(resources.files("bmc") / "data" / "table_i.toml"))


def load_spec(path: str | os.PathLike, folder: str | os.PathLike | None = None) -> IlcSpec:
    """Read a learning spec strictly (the format is in ``bmc/data/table_i.toml``).

    Parameters
    ----------
    path : path-like
        The spec TOML.
    folder : path-like, optional
        Model files the spec names (``guess_model``, ``[structure] model``) are relative to it;
        the spec's own folder by default (a session's copy of a spec reads them from the
        original's folder).

    Returns
    -------
    IlcSpec

    Raises
    ------
    FileFormatError
        On an unknown or missing key or a bad value, naming the file and the key.
    """
    path = Path(path)
    folder = path.parent if folder is None else Path(folder)
    text = read_text(path, "TOML")
    doc = _Table(_parse_toml(text, path), str(path))
    primitive = _primitive(doc.get("primitive", "table"))
    ctl = doc.get("controller", "table")
    law_t = doc.get("law", "table")
    lrn = doc.get("learning", "table", required=False)
    structure_table = doc.get("structure", "table", required=False)
    tables = doc.get("motion", "tables")
    doc.done()
    try:
        motions = []
        for i, t in enumerate(tables):
            name = t.get("name", "string", "a motion name")
            motions.append(_motion(t, primitive, f"{path} motion[{i}] {name!r}", name))
            t.done()
        # One gain per joint of the motions: a short list is named itself, not its partner.
        n = motions[0].n_joints if motions else None
        limit = ctl.get(
            "torque_limit_Nm", "numbers", "N·m, one per joint", required=False, length=n
        )
        controller = HybridController(
            ctl.get("kv", "numbers", "K_v, N·m·s/rad, one per joint", length=n),
            ctl.get("kp", "numbers", "K_p, N·m/rad, one per joint", length=n),
            limit,
        )
        rate = ctl.get("rate_Hz", "number", "Hz", default=1000.0, required=False)
        limits = read_joint_limits(ctl, n)
        ctl.done()
        law = _law(law_t, controller, folder)
        settings = {}
        if lrn is not None:
            for key, kind in _SETTINGS_KEYS:
                value = lrn.get(key, kind, required=False)
                if value is not None:
                    settings[key] = value
            lrn.done()
        learner = Learner(law, LearnerSettings(torque_limit=limit, **settings))
        structure = _structure(structure_table, motions, path, folder)
        return IlcSpec(
            primitive, tuple(motions), controller, rate, learner, _source(text), structure, limits
        )
    except FileFormatError:
        raise
    except BmcError as exc:
        raise FileFormatError(f"{path}: {exc}") from None


def _reference(spec: IlcSpec, motion: Motion, where: str | os.PathLike) -> Reference:
    """``spec.reference(motion)``, a motion that cannot be sampled at the control rate (too short
    or long a time scale for it, a path that overflows) refused naming the file and the motion."""
    try:
        with np.errstate(all="ignore"):  # an overflow is refused below, as a non-finite path
            return spec.reference(motion)
    except FileFormatError:
        raise
    except BmcError as exc:
        raise FileFormatError(f"{os.fspath(where)} motion {motion.name!r}: {exc}") from None


# The [learning] keys and their kinds (bmc.files.toml).
_SETTINGS_KEYS = (
    ("max_trials", "integer"),
    ("gain", "number"),
    ("rel_tol", "number"),
    ("patience", "integer"),
    ("growth", "number"),
    ("backoff", "number"),
    ("max_backoffs", "integer"),
    ("min_fold", "number"),
    ("max_error_rad", "number"),
)


def _law(table: _Table, controller: HybridController, folder: Path) -> LearningLaw:
    kind = table.get("kind", "string", '"inverse_model", "arimoto" or "naive"')
    cutoff = table.get("cutoff_Hz", "number", "Hz", required=False)
    order = table.get("filter_order", "integer", "Butterworth order", default=4, required=False)
    q_filter = QFilter(cutoff, order)
    if kind == "inverse_model":
        g = table.get("guess", "table", "{ a11, a22, a } of eq. (4), kg·m²", required=False)
        model = table.get("guess_model", "string", "a URDF or MJCF file", required=False)
        if (g is None) == (model is None):
            raise FileFormatError(
                f"{table.where}: expected one of guess (eq. 4's constants, two joints) or "
                "guess_model (a model file relative to the spec, any arm)"
            )
        if g is not None:
            guess = InertiaGuess(
                g.get("a11", "number"), g.get("a22", "number"), g.get("a", "number")
            )
            g.done()
        else:
            guess = ModelInertiaGuess(folder / model)
        scale = table.get("guess_scale", "number", default=0.5, required=False)
        law: LearningLaw = InverseModelLaw(guess, scale, controller, q_filter)
    elif kind == "arimoto":
        law = ArimotoLaw(
            table.get("phi", "numbers", "Φ, N·m·s/rad"),
            table.get("psi", "numbers", "Ψ, N·m/rad", default=0.0, required=False),
            q_filter,
        )
    elif kind == "naive":
        law = NaiveLaw(controller, q_filter)
    else:
        raise FileFormatError(
            f'{table.where}.kind: expected "inverse_model", "arimoto" or "naive", got {kind!r}'
        )
    table.done()
    return law


def _source(text: str) -> str:
    """A spec's text as the spec's hash and a session's copy hold it: newlines as ``\\n``, as
    Python's text mode reads them (a spec saved with Windows line ends keeps its hash)."""
    return text.replace("\r\n", "\n").replace("\r", "\n")
