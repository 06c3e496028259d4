"""Robust composition: exact where the data are exact, and far less noise where they are not."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.basis import BasisMotion, BasisSet
from bmc.compose import compose, p_table
from bmc.errors import BmcError
from bmc.experiments.exact import exact_basis, exact_torque
from bmc.motion.motion import Motion
from bmc.motion.paper import PRIMITIVE, table_i, table_ii
from bmc.motion.time_scale import Linear
from bmc.plants.two_link import TwoLinkArm
from bmc.robust import (
    RobustSettings,
    _fit,
    _fit_factors,
    _normal,
    _normal_without,
    _ridge,
    _ridge_path,
    _unexplained,
    robust_p_table,
)
from bmc.structure import TimeScaleOnly
from helpers import noisy_basis, relative_error


@pytest.mark.parametrize("case", range(5))
def test_exact_data_stay_exact(arm, paper_basis, case):
    # Exact torques fit eq. (22)'s form exactly, so the prior and the data agree: the same 1e-8 of
    # peak as the plain solve (interpolation and Simpson rounding, measured ~1e-10).
    table = robust_p_table(paper_basis).table
    target = table_ii()[case]
    assert relative_error(compose(table, target).tau, exact_torque(arm, target)[1]) < 1e-8


def test_form_misfit(paper_basis):
    """``p - Φc`` is zero where eq. (22) holds, and shows a structure the arm does not have."""
    exact = robust_p_table(paper_basis).table
    assert exact.errors.form_misfit is not None
    # Exact torques fit eq. (22)'s form exactly: rounding only (measured 9e-16 of p's peak).
    assert np.abs(exact.errors.form_misfit).max() < 1e-10 * np.abs(exact.p).max()
    rotor = robust_p_table(exact_basis(TwoLinkArm(joint2_rotor=True), table_i())).table
    # Joint 2's rotor inertia (0.21 kg m², a quarter of H22) is no constant of eq. (22).
    assert np.abs(rotor.errors.form_misfit).max() > 1e-2 * np.abs(rotor.p).max()


def test_row_errors_explain_at_most_their_share():
    """The model term keeps what the row errors (known by their RMS σ only) leave unexplained
    either as white noise (σ² at every instant) or shaped like the residual."""
    k, sigma = 400, np.full(4, 0.1)  # two motions, two joints
    t = np.linspace(0.0, 1.0, k)
    # A residual exactly the size of the row errors at every instant: nothing is left.
    assert np.abs(_unexplained(np.full((k, 4), 0.1), sigma, 2)).max() < 1e-12  # rounding
    # The same RMS at the ends only (where learned torques err): nothing left in the middle
    # (the smoothing blurs the edges); at the ends, what white noise would leave (0.05 - 0.01).
    ends = np.where((t < 0.1) | (t > 0.9), 0.1 * np.sqrt(5.0), 0.0)[:, None] * np.ones(4)
    left = _unexplained(ends, sigma, 2)
    assert np.abs(left[60:-60]).max() < 1e-12
    np.testing.assert_allclose(left[:30], 0.2, rtol=1e-12)
    # A residual beyond the row errors mid-motion is kept there, less σ².
    middle = np.where(np.abs(t - 0.5) < 0.1, 0.3, 0.1)[:, None] * np.ones(4)
    assert _unexplained(middle, sigma, 2)[k // 2, 0] == pytest.approx(np.sqrt(0.3**2 - 0.1**2))


def test_noise_is_not_amplified(arm, paper_basis):
    # 0.01 N·m of smooth noise (the size of a learned torque's interior error) on every basis torque.
    noisy = noisy_basis(paper_basis, 0.01, seed=3, smooth_hz=5.0, known=False)
    plain, robust = p_table(noisy), robust_p_table(noisy)
    worst_plain = worst_robust = 0.0
    for target in table_ii():
        exact = exact_torque(arm, target)[1]
        worst_plain = max(worst_plain, relative_error(compose(plain, target).tau, exact))
        worst_robust = max(worst_robust, relative_error(compose(robust.table, target).tau, exact))
    # Plain composition amplifies the noise by cond B (~1e3); the robust one keeps it near its own
    # size (0.01 N·m against ~24 N·m peaks, 4e-4). Measured: plain 0.11, robust 3.8e-4.
    assert worst_robust < worst_plain / 100
    # The noise itself is 0.01 / 24 = 4e-4 of the peak: robust composition adds little to it.
    assert worst_robust < 1e-3
    # The weight is chosen from the candidates' interior, not pinned at an end.
    assert robust.weights[0] < robust.weight <= robust.weights[-1]


def test_weights_follow_the_torque_error(arm):
    """Weighted least squares: a fifth, much noisier motion hurts less once its error is given."""
    motions = [
        *table_i(),
        Motion.from_degrees(PRIMITIVE, (0.7, 1.3), (-20.0, 15.0), Linear(1.3), name="e"),
    ]
    exact = exact_basis(arm, motions)
    noisy = noisy_basis(exact, 0.002, seed=5, smooth_hz=5.0, known=False)
    rng = np.random.default_rng(6)
    recs = list(noisy.motions)
    bad = recs[4]
    recs[4] = BasisMotion(
        bad.motion, bad.t, bad.tau + rng.normal(scale=0.5, size=bad.tau.shape), bad.q
    )
    unweighted = BasisSet(tuple(recs))
    weighted = BasisSet(
        tuple(
            BasisMotion(
                r.motion, r.t, r.tau, r.q, tau_error=(0.5, 0.5) if i == 4 else (0.002, 0.002)
            )
            for i, r in enumerate(recs)
        )
    )
    target = table_ii()[0]
    truth = exact_torque(arm, target)[1]
    err_u = relative_error(compose(robust_p_table(unweighted).table, target).tau, truth)
    settings = RobustSettings(weigh_rows=True)
    err_w = relative_error(compose(robust_p_table(weighted, settings).table, target).tau, truth)
    assert err_w < err_u / 2  # measured 3.4e-4 unweighted, 5.8e-5 weighted (6x)


def test_prefilter_and_its_errors(arm, paper_basis):
    # White noise of 0.05 N·m at 1 kHz: a 30 Hz zero-phase prefilter removes most of it.
    noisy = noisy_basis(paper_basis, 0.05, seed=2, known=False)
    target = table_ii()[1]
    exact = exact_torque(arm, target)[1]
    raw = relative_error(compose(robust_p_table(noisy).table, target).tau, exact)
    table = robust_p_table(noisy, RobustSettings(prefilter_hz=30.0))
    filtered = relative_error(compose(table.table, target).tau, exact)
    assert filtered < raw
    with pytest.raises(BmcError, match="prefilter_hz"):
        robust_p_table(paper_basis, RobustSettings(prefilter_hz=900.0))


def test_needs_a_structure_with_a_form(arm):
    motions = [Motion(PRIMITIVE, (1.0, 1.0), (0.0, 0.0), Linear(r), f"m{r}") for r in (1.0, 1.2)]
    basis = exact_basis(arm, motions, structure=TimeScaleOnly(motions[0]))
    with pytest.raises(BmcError, match=r"no eq\. \(22\) form"):
        robust_p_table(basis)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"weights": (0.0, 1.0)}, "weights"),
        ({"rest_speed": 1.0}, "rest_speed"),
        ({"samples": 5}, "samples"),
    ],
)
def test_bad_settings(kwargs, field):
    with pytest.raises(BmcError, match=f"RobustSettings.{field}"):
        RobustSettings(**kwargs)


def test_edge_says_when_cross_validation_chose_an_end_of_the_grid(paper_basis):
    from dataclasses import replace

    rt = robust_p_table(noisy_basis(paper_basis, 0.05, seed=2, known=False))
    # White noise on torques the structure holds exactly: eq. (22)'s fitted form is best.
    assert rt.edge == "top" and rt.weight == rt.weights.max()
    assert replace(rt, weight=float(rt.weights[3])).edge == ""
    assert replace(rt, weight=float(rt.weights.min())).edge == "bottom"


def test_cross_validation_shortcuts_equal_the_direct_solves():
    """The folds' least squares from each motion's QR factor equal lstsq on the rows themselves,
    the normal equations less a motion equal those of the others, and the eigendecomposed ridge
    path equals one LU solve per weight (a random, noisy system: all are rounding apart)."""
    rng = np.random.default_rng(3)
    n, motions, nj, k = 60, 5, 2, 7
    b = rng.standard_normal((n, motions * nj, k))
    y = rng.standard_normal((n, motions * nj))
    shapes, w = rng.uniform(0.5, 2.0, (n, k)), rng.uniform(0.1, 1.0, n)
    factors, rows = _fit_factors(b, y, shapes, w, nj)
    keep = np.arange(motions) != 2
    kept = np.flatnonzero(np.repeat(keep, nj))
    a = (b[:, kept] * shapes[:, None, :]) * w[:, None, None]
    direct = np.linalg.lstsq(a.reshape(-1, k), (y[:, kept] * w[:, None]).ravel(), rcond=None)[0]
    # Orthogonal reductions of a 480 x 7 problem of condition ~3: ~1e-15 apart.
    np.testing.assert_allclose(_fit(factors, keep, k, rows)[0], direct, rtol=1e-12, atol=1e-14)
    whole = _normal(b, y, w, np.arange(motions * nj))
    fold = _normal_without(whole, b, y, w, np.arange(4, 6))
    for x, ref in zip(fold[:2], _normal(b, y, w, kept)[:2], strict=True):
        np.testing.assert_allclose(x, ref, rtol=1e-12, atol=1e-12)
    c, scale, weights = direct, rng.uniform(0.5, 2.0, k), (1e-3, 1.0, 1e3)
    # A Gram matrix of condition ~10: LU and the eigendecomposition agree to ~1e-14; a wrong
    # scaling or sign would be off by O(1).
    for weight, p in zip(weights, _ridge_path(fold, shapes, c, scale, weights), strict=True):
        np.testing.assert_allclose(p, _ridge(fold, shapes, w, c, scale, weight), rtol=1e-10)


def test_threads_and_qr_chunks_give_the_serial_table(paper_basis, monkeypatch):
    """The large-table path (threads, chunked QR) on a small basis, forced: the same table."""
    import bmc.robust as robust

    serial = robust_p_table(paper_basis)
    monkeypatch.setattr(robust, "_THREADED_BYTES", 0)
    threaded = robust_p_table(paper_basis, workers=2)
    # Threads run the serial arithmetic on each item and instant: equal to the bit.
    np.testing.assert_array_equal(threaded.table.series, serial.table.series)
    np.testing.assert_array_equal(threaded.cv_error, serial.cv_error)
    for name in ("sensitivity", "prior_sensitivity", "coefficient_covariance", "model_error"):
        np.testing.assert_array_equal(
            getattr(threaded.table.errors, name), getattr(serial.table.errors, name)
        )
    # Chunks of 50 instants (100 rows of 9 columns), each reduced to its R, and a last one of
    # one instant (2 rows, fewer than the columns) kept as it is: 41 factors, reduced again.
    monkeypatch.setattr(robust, "_QR_CHUNK_BYTES", 8 * 9 * 2 * 50)
    chunked = robust_p_table(paper_basis, workers=2)
    assert chunked.weight == serial.weight
    # The same least-squares problem factored in another order: rounding of the fitted
    # constants times the factors' condition (~1e3), measured ~1e-15 of the series' peak.
    scale = np.abs(serial.table.series).max()
    assert np.abs(chunked.table.series - serial.table.series).max() < 1e-12 * scale


def test_no_error_model_when_not_asked(paper_basis):
    full, lean = robust_p_table(paper_basis), robust_p_table(paper_basis, errors=False)
    assert lean.table.errors is None and full.table.errors is not None
    np.testing.assert_array_equal(lean.table.series, full.table.series)
