"""Identification on a kinematic model's joint-torque regressor (CTM for any arm)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmc.errors import BmcError
from bmc.identify.paper import (
    MAX_REGRESSOR_CONDITION,
    _residual_rms,
    _scaled_svd,
    _stack,
)
from bmc.identify.signals import (
    DEFAULT_MIN_SPEED,
    DifferentiationFilter,
    _check_filter,
    _check_speed,
    _signals,
)

__all__ = ["ModelIdentification", "estimate_model"]


# Any serial arm: the rigid-body regressor of a kinematic model.


@dataclass(frozen=True, eq=False)
class ModelIdentification:
    """The result of batch estimation on a kinematic model's regressor (:func:`estimate_model`).

    Parameters
    ----------
    structure : ModelStructure
        The structure whose :meth:`~bmc.structure.ModelStructure.torque_regressor` was used.
    theta : numpy.ndarray, shape (P,)
        Minimum-norm estimate of the physical parameters (``structure.parameter_names``). Only
        its base-parameter combinations are determined; ``Y θ`` (the torque) is.
    residual_rms : numpy.ndarray, shape (n_joints,)
        RMS of the filtered torque minus ``Y θ`` over the rows used, per joint, N·m.
    rank : int
        Number of parameter combinations the data determine.
    condition_number : float
        Of the column-scaled regressor restricted to those combinations.
    n_samples : int
        Number of rows ``(k, j)`` used.
    success : bool
        True: the data determine every base parameter the structure has.
    message : str
        One line: what was used, or what is missing.
    """

    structure: object
    theta: np.ndarray
    residual_rms: np.ndarray
    rank: int
    condition_number: float
    n_samples: int
    success: bool
    message: str


def estimate_model(
    logs, structure, *, filter: DifferentiationFilter | None = None, min_speed=DEFAULT_MIN_SPEED
) -> ModelIdentification:
    """Estimate a model's inertial, rotor and friction parameters from trial logs (any arm).

    The CTM baseline for arms beyond eq. (5): the logs are filtered as for :func:`estimate`, the
    rows kept are stacked on ``structure.torque_regressor`` (rigid bodies with gravity as
    switched, rotor inertia, viscous and Coulomb friction) and solved by least squares through
    the SVD of the column-scaled regressor, leaving out the structural null space: singular
    values below :data:`bmc.structure.model.RANK_RTOL` of the largest (the structural
    dependencies sit at rounding level, ~1e-15, genuine ones above 1e-4), which is the
    minimum-norm solution.

    Parameters
    ----------
    logs : TrialLog or sequence of TrialLog
        Trial logs (see :func:`estimate`) of the model's arm.
    structure : ModelStructure
        The arm's structure (its switches choose the columns).
    filter : DifferentiationFilter, optional
        The zero-phase fit; the default one when ``None``.
    min_speed : float
        Speed below which rows are left out, rad/s (:data:`DEFAULT_MIN_SPEED`).

    Returns
    -------
    ModelIdentification

    Raises
    ------
    BmcError
        On a bad log, a log whose joints do not match the structure's, or a kept regressor whose
        condition number exceeds :data:`MAX_REGRESSOR_CONDITION`.
    """
    from bmc.structure import ModelStructure
    from bmc.structure.model import RANK_RTOL

    if not isinstance(structure, ModelStructure):
        raise BmcError(f"structure: expected a ModelStructure, got {type(structure).__name__}")
    signals = _signals(logs, _check_filter(filter), _check_speed(min_speed))
    nj = structure.n_joints
    for i, sig in enumerate(signals):
        if sig.q.shape[1] != nj:
            raise BmcError(
                f"logs[{i}]: expected {nj} joints (the structure's), got {sig.q.shape[1]}"
            )
    y, tau = _stack(signals, structure.torque_regressor)
    scale, u, sv, vt = _scaled_svd(y)
    rank = int(np.count_nonzero(sv > RANK_RTOL * sv[0])) if sv.size and sv[0] > 0 else 0
    cond = float(sv[0] / sv[rank - 1]) if rank else np.inf
    if not cond <= MAX_REGRESSOR_CONDITION:
        raise BmcError(
            f"logs: the model regressor is ill-conditioned (condition number {cond:.3g} > "
            f"{MAX_REGRESSOR_CONDITION:.0e}); expected logs in which every joint moves through "
            "varied postures"
        )
    theta = (vt[:rank].T @ ((u[:, :rank].T @ tau) / sv[:rank])) / scale
    rms = _residual_rms(signals, y, tau, theta)
    base = structure.n_base_parameters
    message = f"{y.shape[0]} rows from {len(signals)} log(s), rank {rank}, condition {cond:.3g}"
    if rank < base:
        message = (
            f"the logs determine {rank} of the model's {base} base parameters; the torque of "
            "motions unlike the logged ones is a guess"
        )
    return ModelIdentification(
        structure, theta, rms, rank, cond, int(y.shape[0]), rank == base, message
    )
