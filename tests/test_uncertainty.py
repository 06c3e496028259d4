"""Predicted bands and noise amplification: checked against noise of known size."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from bmc.basis import BasisMotion, BasisSet
from bmc.compose import compose, p_table
from bmc.errors import BmcError
from bmc.experiments.exact import exact_basis, exact_torque
from bmc.files.basis import load_basis, save_basis
from bmc.motion.paper import table_i, table_ii
from bmc.plants.two_link import TwoLinkArm
from bmc.robust import robust_p_table
from bmc.uncertainty import amplification, band, scaled_condition
from helpers import noisy_basis


def _coverage(table, arm, target):
    comp = compose(table, target)
    err = np.abs(comp.tau - exact_torque(arm, target)[1])
    return np.mean(err <= band(table, comp, 0.9), axis=0)


@pytest.mark.parametrize("solver", ["plain", "robust"])
def test_band_covers_as_often_as_it_claims(arm, paper_basis, solver):
    """White noise of known size on exact basis torques: the 90 % band holds 90 % of the time."""
    coverage = []
    for seed in range(4):
        noisy = noisy_basis(paper_basis, 0.05, seed)
        table = p_table(noisy) if solver == "plain" else robust_p_table(noisy).table
        coverage += [np.mean(_coverage(table, arm, target)) for target in table_ii()]
    # Each case's errors are correlated in time, so one case's coverage scatters (measured
    # 0.87-0.99); over 20 draws the mean must reach the claim, and not overshoot it by much
    # (measured 0.952 plain, 0.947 robust: the interpolated grid averages a little noise away).
    assert min(coverage) > 0.8
    assert 0.9 <= np.mean(coverage) < 0.99


def test_band_covers_smooth_noise(arm, paper_basis):
    """Noise low-passed at 5 Hz (a learned torque's error is smooth) of known size: robust
    composition leans on eq. (22)'s constants, whose covariance assumes errors independent from
    instant to instant and so comes out too small; the leave-one-motion-out residuals show what
    it misses, and the model term keeps it (the row errors are credited only with their share
    of the residual at each instant, see :func:`bmc.robust.robust_p_table`)."""
    coverage = []
    for seed in range(4):
        table = robust_p_table(noisy_basis(paper_basis, 0.05, seed, smooth_hz=5.0)).table
        coverage += [np.mean(_coverage(table, arm, target)) for target in table_ii()]
    # Measured mean 0.917, per case 0.79-1.00 (0.43 when the row errors were credited with σ²
    # at every instant); 20 draws of time-correlated errors scatter more than white ones.
    assert min(coverage) > 0.75
    assert 0.9 <= np.mean(coverage) < 0.99


def test_band_covers_a_structure_error():
    """Exact torques of an arm with joint 2's rotor inertia, which eq. (4) lacks: every error is
    a model error. Cases 1 and 3 (dr/dt from 1.1 to 2.5) carry most of it to joint 1 through
    ``N_x2 ∫p``, which no basis motion samples (their ``N_x2`` is zero); ``p``'s misfit to eq.
    (22)'s form brings it into the band."""
    arm = TwoLinkArm(joint2_rotor=True)
    table = robust_p_table(exact_basis(arm, table_i())).table
    coverage = np.array([_coverage(table, arm, target) for target in table_ii()])
    # Measured per case 0.96, 1.00, 0.87, 1.00, 0.85 (both joints; without the misfit term 0.67,
    # 1.00, 0.61, 0.96, 0.79), and joint 1 of Cases 1 and 3 at 0.999 and 0.948 (0.52, 0.57).
    # Joint 2 of Cases 3 and 5 stays near 0.7-0.8: the target's own rotor torque, of other
    # scales than any basis motion's, is extrapolated.
    assert np.all(coverage[[0, 2], 0] > 0.9)
    assert np.all(coverage.mean(axis=1) > 0.8)
    assert coverage.mean() > 0.9


def test_amplification_is_the_linear_map(arm, paper_basis):
    """Shifting one basis torque row by δ moves the plain composition by N_x1 B^+ δ: the gain is
    the root sum of squares of those moves (Case 2 has a linear time scale, so no ∫p term)."""
    table = p_table(paper_basis)
    target = table_ii()[1]
    base = compose(table, target)
    moves = []
    for row in range(8):
        motion, joint = divmod(row, 2)
        recs = list(paper_basis.motions)
        tau = recs[motion].tau.copy()
        tau[:, joint] += 1e-3
        recs[motion] = BasisMotion(recs[motion].motion, recs[motion].t, tau, recs[motion].q)
        moves.append((compose(p_table(BasisSet(tuple(recs))), target).tau - base.tau) / 1e-3)
    rss = np.sqrt(np.sum(np.square(moves), axis=0))
    # Composition is linear: the difference quotient is exact to rounding (1e-16 / 1e-3 of a
    # ~24 N·m torque, times cond B ~ 4e3: ~1e-8 relative). Away from the end samples at rest.
    np.testing.assert_allclose(rss[1:-1], amplification(table, base)[1:-1], rtol=1e-6)
    assert rss.max() > 10  # cond B ~ 1e3: errors are amplified (measured 45)


def test_robust_band_is_narrower_and_amplifies_less(arm, paper_basis):
    noisy = noisy_basis(paper_basis, 0.05, 0)
    plain, robust = p_table(noisy), robust_p_table(noisy)
    target = table_ii()[0]
    cp, cr = compose(plain, target), compose(robust.table, target)
    assert np.median(band(robust.table, cr)) < np.median(band(plain, cp)) / 3
    assert amplification(robust.table, cr).max() < amplification(plain, cp).max()


def test_scaled_condition(paper_basis):
    t = np.linspace(0, 2, 21)
    robust = robust_p_table(paper_basis)
    raw = scaled_condition(paper_basis, t, np.ones(8))
    scaled = scaled_condition(paper_basis, t, robust.scale)
    np.testing.assert_allclose(raw, p_table(paper_basis).condition[::100], rtol=1e-10)
    from bmc.basis import basis_system

    b = basis_system(paper_basis, t)[0]
    direct = [np.linalg.cond(b[k] @ np.diag(robust.scale)) for k in range(t.size)]
    np.testing.assert_allclose(scaled, direct, rtol=1e-10)  # SVD both ways: rounding only


def test_tau_error_round_trips_through_files(tmp_path, paper_basis):
    noisy = noisy_basis(paper_basis, 0.05, 1)
    save_basis(tmp_path / "b.toml", noisy)
    written = tomllib.loads((tmp_path / "b.toml").read_text())
    assert written["motion"][0]["tau_error_Nm"] == [0.05, 0.05]
    back = load_basis(tmp_path / "b.toml")
    np.testing.assert_array_equal(back.motions[0].tau_error, [0.05, 0.05])


def test_bad_coverage(paper_table):
    comp = compose(paper_table, table_ii()[0])
    with pytest.raises(BmcError, match="coverage"):
        band(paper_table, comp, 1.5)


def test_band_by_chunks_on_threads_is_the_whole_band(paper_basis, monkeypatch):
    """The band is evaluated a chunk of samples at a time on threads: the same doubles."""
    import bmc.numerics.blas as blas
    import bmc.uncertainty as uncertainty

    table = robust_p_table(noisy_basis(paper_basis, 0.05, 0)).table
    comp = compose(table, table_ii()[2])
    monkeypatch.setattr(blas, "_CHUNK_BYTES", 1 << 40)  # one chunk
    monkeypatch.setattr(uncertainty, "thread_cores", lambda: 1)
    whole = band(table, comp)
    monkeypatch.setattr(blas, "_CHUNK_BYTES", 1)  # 16 samples (and grid columns) a chunk
    monkeypatch.setattr(uncertainty, "thread_cores", lambda: 2)
    uncertainty._grid_terms.cache_clear()  # the grid terms by chunks too
    np.testing.assert_array_equal(band(table, comp), whole)
