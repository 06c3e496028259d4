"""Warm starts from files: a first feedforward from a basis set on disk, or from the spec's guess.

The torques come from :mod:`bmc.ilc.warm`; this module reads the basis set, chooses its solver as
``bmc compose --solver auto`` does, digests its files and writes down what the start was: the
``start`` record that ``state.json`` (``meta.start``) and ``learning.json`` keep (docs/formats.md).
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bmc.basis import beyond_basis
from bmc.errors import BmcError
from bmc.files.basis import basis_files, load_basis
from bmc.files.ptable_cache import cached_p_table, cached_robust_p_table
from bmc.ilc.laws import InertiaGuess, ModelInertiaGuess
from bmc.ilc.spec import IlcSpec
from bmc.ilc.warm import composed_feedforward, guess_feedforward
from bmc.motion.motion import Motion
from bmc.trial import Reference

__all__ = ["GUESS", "FirstFeedforward", "StartSource", "basis_digest", "first_feedforwards"]

#: The word that asks for the guess start where a basis path is expected (``bmc learn
#: --warm-start guess``); a basis manifest named so is given as ``./guess``.
GUESS = "guess"

#: What a start is made from: ``None`` (zero), :data:`GUESS`, or a basis manifest's path.
StartSource = str | os.PathLike | None


@dataclass(frozen=True, eq=False)
class FirstFeedforward:
    """The first feedforward of one motion and what it was made from.

    Parameters
    ----------
    tau : numpy.ndarray or None, shape (N, n_joints)
        N·m; ``None`` for the zero start.
    record : dict
        The ``start`` record (docs/formats.md): ``kind`` (``zero``, ``basis`` or ``guess``) and,
        for ``basis``, ``basis`` (the manifest's absolute path), ``basis_sha256`` and ``solver``;
        for ``guess``, ``law`` and ``guess`` (the constants, or ``guess_model`` and its digest).
    warnings : tuple of str
        Where the motion leaves what the basis motions sample (composed all the same).
    """

    tau: np.ndarray | None
    record: dict
    warnings: tuple[str, ...] = ()


def basis_digest(path: str | os.PathLike) -> str:
    """SHA-256 over a basis set's files (the manifest, then each motion's CSV, as it names them).

    Parameters
    ----------
    path : path-like
        The manifest.

    Returns
    -------
    str
        Hex digest; any edited byte of any file of the set changes it.
    """
    digest = hashlib.sha256()
    for file in basis_files(path):
        digest.update(file.name.encode() + b"\0" + file.read_bytes() + b"\0")
    return digest.hexdigest()


def _guess_record(spec: IlcSpec) -> dict:
    law = spec.learner.law
    guess = getattr(law, "guess", None)
    if isinstance(guess, InertiaGuess):
        constants = {"a11": guess.a11, "a22": guess.a22, "a": guess.a}
        return {"kind": "guess", "law": law.kind, "guess": constants}
    if isinstance(guess, ModelInertiaGuess):
        path = Path(guess.path).resolve()
        sha = hashlib.sha256(path.read_bytes()).hexdigest()
        return {"kind": "guess", "law": law.kind, "guess_model": str(path), "guess_sha256": sha}
    return {"kind": "guess", "law": law.kind}


def first_feedforwards(
    spec: IlcSpec,
    motions: list[Motion],
    references: list[Reference],
    source: StartSource,
    *,
    where: str | os.PathLike,
) -> list[FirstFeedforward]:
    """The first feedforward of each motion: zero, the spec's guess, or a basis set's composition.

    All are made before anything is written: a basis set that cannot compose a motion, a motion
    beyond the joint range the basis set carries, or a first feedforward beyond ``[controller]
    torque_limit_Nm``, fails leaving nothing.

    Parameters
    ----------
    spec : IlcSpec
        The learning spec (its law's guess, its torque limit).
    motions : list of Motion
        The motions to start, of the spec.
    references : list of Reference
        Their references at the control rate.
    source : path-like, ``"guess"`` or None
        A basis manifest (composed robustly where its structure has eq. 22's form and it has more
        than one motion, by eq. 26 otherwise, as ``bmc compose --solver auto``), :data:`GUESS`
        (:func:`bmc.ilc.warm.guess_feedforward`), or ``None`` for zero.
    where : path-like
        The spec's file, for messages.

    Returns
    -------
    list of FirstFeedforward
        One per motion.

    Raises
    ------
    BmcError
        On a basis set that cannot be read or cannot compose a motion, a law without a guess, or
        a first feedforward beyond the torque limit; one line naming the file and the motion.
    """
    if source is None:
        return [FirstFeedforward(None, {"kind": "zero"}) for _ in motions]
    where = os.fspath(where)
    if isinstance(source, str) and source == GUESS:
        record = _guess_record(spec)
        out = []
        for motion, ref in zip(motions, references, strict=True):
            try:
                tau = guess_feedforward(spec.learner.law, ref)
            except BmcError as exc:
                raise BmcError(f"{where}: {exc}") from None
            _check_limit(spec, tau, ref, f"{where} motion {motion.name!r}: the guess start")
            out.append(FirstFeedforward(tau, record))
        return out
    path = Path(source)
    basis = load_basis(path)
    if basis.joint_limits is not None:  # the arm's range as the basis set knows it, before a solve
        for motion in motions:
            try:
                basis.joint_limits.check(motion, f"motion {motion.name!r} of {where}")
            except BmcError as exc:
                raise BmcError(f"{path}: {exc}") from None
    has_form = basis.structure.shapes(basis.primitive, np.zeros(1)) is not None
    if has_form and len(basis.motions) > 1:
        robust = cached_robust_p_table(basis, path, errors=False)  # a feedforward, no band
        table, solver = robust.table, "robust"
    else:
        table, solver = cached_p_table(basis, path), "plain"
    record = {
        "kind": "basis",
        "basis": str(path.resolve()),
        "basis_sha256": basis_digest(path),
        "solver": solver,
    }
    out = []
    for motion, ref in zip(motions, references, strict=True):
        try:
            tau = composed_feedforward(table, motion, ref)
        except BmcError as exc:
            raise BmcError(
                f"{path}: cannot compose motion {motion.name!r} of {where}: {exc}"
            ) from None
        _check_limit(spec, tau, ref, f"{path}: the composition of motion {motion.name!r}")
        beyond = beyond_basis(basis, motion)
        notes = tuple(f"motion {motion.name!r}: {line}: extrapolated" for line, _ in beyond)
        out.append(FirstFeedforward(tau, record, notes))
    return out


def _check_limit(spec: IlcSpec, tau: np.ndarray, ref: Reference, what: str) -> None:
    limit = spec.learner.settings.torque_limit
    if limit is None:
        return
    excess = np.abs(tau) - limit
    if np.max(excess) > 0:
        row, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
        raise BmcError(
            f"{what}: |tau{j + 1}| = {abs(tau[row, j]):.4g} N·m at t = {ref.t[row]:.6g} s; "
            f"expected within [controller] torque_limit_Nm = {limit[j]:g} N·m (a first "
            "feedforward beyond the limit is not run)"
        )
