"""Predicted bands and noise amplification: checked against noise of known size."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.compose import BasisMotion, BasisSet, compose, p_table
from bmc.errors import BmcError
from bmc.experiments.exact import exact_torque
from bmc.experiments.paper import table_ii
from bmc.io import load_basis, save_basis
from bmc.robust import robust_p_table
from bmc.uncertainty import amplification, band, scaled_condition


def _noisy(basis, sigma, seed):
    rng = np.random.default_rng(seed)
    return BasisSet(
        tuple(
            BasisMotion(
                b.motion, b.t, b.tau + rng.normal(scale=sigma, size=b.tau.shape), b.q, (sigma,) * 2
            )
            for b in basis.motions
        )
    )


@pytest.mark.parametrize("solver", ["plain", "robust"])
def test_band_covers_as_often_as_it_claims(arm, paper_basis, solver):
    """White noise of known size on exact basis torques: the 90 % band holds 90 % of the time."""
    coverage = []
    for seed in range(4):
        noisy = _noisy(paper_basis, 0.05, seed)
        table = p_table(noisy) if solver == "plain" else robust_p_table(noisy).table
        for target in table_ii():
            comp = compose(table, target)
            err = np.abs(comp.tau - exact_torque(arm, target)[1])
            coverage.append(np.mean(err <= band(table, comp, 0.9)))
    # Each case's errors are correlated in time, so one case's coverage scatters (measured
    # 0.87-0.99); over 20 draws the mean must reach the claim, and not overshoot it by much
    # (measured 0.95 plain, 0.96 robust: the interpolated grid averages a little noise away).
    assert min(coverage) > 0.8
    assert 0.9 <= np.mean(coverage) < 0.99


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
    noisy = _noisy(paper_basis, 0.05, 0)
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
    from bmc.compose import basis_system

    b = basis_system(paper_basis, t)[0]
    direct = [np.linalg.cond(b[k] @ np.diag(robust.scale)) for k in range(t.size)]
    np.testing.assert_allclose(scaled, direct, rtol=1e-10)  # SVD both ways: rounding only


def test_tau_error_round_trips_through_files(tmp_path, paper_basis):
    noisy = _noisy(paper_basis, 0.05, 1)
    save_basis(tmp_path / "b.toml", noisy)
    assert "tau_error_Nm = [0.05, 0.05]" in (tmp_path / "b.toml").read_text()
    back = load_basis(tmp_path / "b.toml")
    np.testing.assert_array_equal(back.motions[0].tau_error, [0.05, 0.05])


def test_bad_coverage(paper_table):
    comp = compose(paper_table, table_ii()[0])
    with pytest.raises(BmcError, match="coverage"):
        band(paper_table, comp, 1.5)
