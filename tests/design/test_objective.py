"""The design objective (bmc.design.objective): worst-case noise amplification against its
definition, the compiled population kernel against it, and the bases it refuses."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad_vec

from bmc.design.objective import (
    _population_worst,
    population_regressors,
    start_dependence,
    worst_case_gain,
)
from bmc.design.search import _objective_data
from bmc.errors import BmcError
from bmc.files.envelope import load_envelope
from bmc.motion.motion import Motion
from bmc.motion.paper import PRIMITIVE, table_i, table_ii
from bmc.motion.time_scale import Linear, Polynomial
from bmc.structure import PaperTwoLink
from helpers import SHIPPED_ENVELOPE as SHIPPED


def _b(motions, t):
    return np.concatenate([PaperTwoLink().regressors(m, np.atleast_1d(t))[0][0] for m in motions])


def _direct(basis, target, t):
    """g_x(t) from its definition: pseudo-inverses at single instants, the integral by quadrature."""
    s = PaperTwoLink()
    n1, n2 = (a[0] for a in s.regressors(target, np.array([t])))
    instant = np.linalg.norm(n1 @ np.linalg.pinv(_b(basis, t)), 2)
    integral, _ = quad_vec(lambda u: np.linalg.pinv(_b(basis, u)), 0.0, t, epsabs=1e-12)
    return instant, np.linalg.norm(n2 @ integral, 2)


@pytest.mark.parametrize("five", [False, True], ids=["table_i", "table_i_plus_one"])
def test_objective_matches_direct_computation(five):
    basis = table_i()
    if five:  # more motions than the minimum: the least-squares pseudo-inverse
        basis.append(
            Motion.from_degrees(PRIMITIVE, (-0.7, 0.5), (20.0, -40.0), Linear(1.7), name="e")
        )
    amp = worst_case_gain(basis, table_ii())
    for k, target in enumerate(table_ii()):
        for i in (0, 26, 65, 100):  # t = 0, 0.52, 1.3, 2 s on the 101-sample grid
            instant, integral = _direct(basis, target, amp.t[i])
            # Both are SVD pseudo-inverses of the same matrix (cond <= 4.3e3): rounding only.
            assert amp.instant[k, i] == pytest.approx(instant, rel=1e-9, abs=1e-9)
            # The trapezoidal rule on the 20 ms grid against adaptive quadrature: h^2 / 12 times
            # B^+'s curvature, measured <= 1e-4 of the integral.
            assert amp.integral[k, i] == pytest.approx(integral, rel=1e-3, abs=1e-9)
    assert amp.worst == pytest.approx(np.max(amp.instant + amp.integral))
    if not five:  # the paper's basis: cond B(t) of 1,092-4,249 (DESIGN.md section 1)
        assert 4200 < amp.max_condition < 4300 and 1000 < amp.condition.min() < 1100
    else:  # one more motion that differs in every respect: measured 251
        assert amp.max_condition < 500


def _params(basis):
    """The optimiser's parameters of basis motions: one candidate, (1, M, 2 n + 1)."""
    return np.array([[(*m.scales, *m.start, m.time_scale.slope) for m in basis]])


def test_optimiser_kernel_agrees_with_worst_case_gain():
    env = load_envelope(SHIPPED)
    data = _objective_data(env)
    rng = np.random.default_rng(1)
    for basis in (table_i(), [_random_basis_motion(rng, i) for i in range(4)]):
        b = population_regressors(env.structure, env.primitive, _params(basis), data.t)
        kernel = _population_worst(b, data.n1, data.n2, data.sigma, data.dt)[0]
        # Cholesky of B^T B loses cond(B)^2 eps (~4e-9 for Table I) against the SVD.
        assert kernel == pytest.approx(worst_case_gain(basis, env.targets).worst, rel=1e-7)


def test_population_regressors_are_eq_20():
    """The compiled population path gives PaperTwoLink's own eq. (20), to the bit."""
    rng = np.random.default_rng(2)
    basis = [_random_basis_motion(rng, i) for i in range(5)]
    t = np.linspace(0.0, PRIMITIVE.duration, 41)
    b = population_regressors(PaperTwoLink(), PRIMITIVE, _params(basis), t)[0]
    expected = np.concatenate([PaperTwoLink().regressors(m, t)[0] for m in basis], axis=1)
    assert np.array_equal(b, expected)


def test_only_joint_2_start_is_designed_under_eq_20():
    # Eq. (20) depends on joint 2's angle only: q01 is no design variable.
    assert start_dependence(PaperTwoLink(), PRIMITIVE).tolist() == [False, True]
    env = load_envelope(SHIPPED)
    assert env.variables_per_motion == 4 and env.n_variables == 16


def _random_basis_motion(rng, i):
    scales = rng.uniform(0.3, 1.0, 2) * rng.choice([-1.0, 1.0], 2)
    start = rng.uniform(-20.0, 20.0, 2)
    return Motion.from_degrees(
        PRIMITIVE, scales, start, Linear(rng.uniform(0.6, 2.0)), name=f"r{i}"
    )


def test_worst_case_gain_refuses_bad_bases():
    with pytest.raises(BmcError, match="at least 4 motions"):
        worst_case_gain(table_i()[:3], table_ii())
    curved = Motion.from_degrees(
        PRIMITIVE, (1.0, 1.0), (0.0, 0.0), Polynomial((0.0, 1.0, 0.1)), name="curved"
    )
    with pytest.raises(BmcError, match="beta = 0"):
        worst_case_gain([*table_i()[:3], curved], table_ii())
