"""The values of the plant protocol (bmc.trial): references and trial logs name the field they
refuse."""

from __future__ import annotations

import numpy as np
import pytest

from bmc.errors import BmcError
from bmc.trial import Reference, TrialLog


def _ref_parts(n=5, dt=1e-3):
    return {"t": dt * np.arange(n), "q": np.zeros((n, 2)), "qd": np.zeros((n, 2)), "dt": dt}


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"q": np.zeros((5, 3))}, r"Reference\.qd: expected shape \(5, 3\), got \(5, 2\)"),
        ({"q": np.zeros((5, 0)), "qd": np.zeros((5, 0))}, r"Reference\.q: expected shape"),
        ({"qd": np.zeros((4, 2))}, r"Reference\.qd: expected shape \(5, 2\)"),
        ({"qdd": np.full((5, 2), np.nan)}, r"Reference\.qdd: expected finite values"),
        ({"t": 1e-3 * np.arange(5) ** 1.1}, r"Reference\.t: expected t\[k\] = k\*dt"),
        ({"t": np.arange(5.0)}, r"Reference\.t: expected t\[k\] = k\*dt"),  # seconds vs ms
        ({"t": np.zeros((5, 1))}, r"Reference\.t: expected shape \(N,\)"),
        ({"dt": 0.0}, r"Reference\.dt:"),
        ({"dt": "1ms"}, r"Reference\.dt:"),
        ({"dt": True}, r"Reference\.dt:"),
        ({"q": [["a", "b"]] * 5}, r"Reference\.q: expected an array of numbers"),
    ],
)
def test_bad_reference_raises_naming_the_field(change, field):
    with pytest.raises(BmcError, match=field):
        Reference(**{**_ref_parts(), **change})


def test_reference_from_samples():
    ref = Reference.from_samples(np.zeros((4, 2)), np.zeros((4, 2)), dt=2e-3)
    np.testing.assert_allclose(ref.t, [0.0, 2e-3, 4e-3, 6e-3])
    assert ref.n_samples == 4 and ref.duration == pytest.approx(6e-3)


def test_bad_trial_log_raises_naming_the_field():
    n = 4
    parts = {name: np.zeros((n, 2)) for name in TrialLog.__dataclass_fields__ if name != "trial"}
    parts["t"] = np.arange(n) * 1e-3
    TrialLog(**parts)
    with pytest.raises(BmcError, match=r"TrialLog\.torque: expected finite"):
        TrialLog(**{**parts, "torque": np.full((n, 2), np.inf)})
    with pytest.raises(BmcError, match=r"TrialLog\.q_true: expected shape"):
        TrialLog(**{**parts, "q_true": np.zeros((n + 1, 2))})
    with pytest.raises(BmcError, match=r"TrialLog\.t: expected strictly increasing"):
        TrialLog(**{**parts, "t": np.zeros(n)})
    with pytest.raises(BmcError, match=r"TrialLog\.trial"):
        TrialLog(**parts, trial=-1)
