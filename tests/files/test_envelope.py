"""Reading design envelopes (bmc.files.envelope): every refusal is one line naming the field
and the file."""

from __future__ import annotations

import pytest

from bmc.errors import BmcError
from bmc.files.envelope import load_envelope
from helpers import SHIPPED_ENVELOPE as SHIPPED
from helpers import assert_one_line_refusal, edited_envelope


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("rate_max = 2.0\n", "\n", "rate_max"),
        ("rate_max = 2.0\n", "rate_max = 2.0\nrate_mid = 1.0\n", "rate_mid"),
        ("n_motions = 4 ", "n_motions = 3 ", "n_motions"),
        ("n_motions = 4 ", "n_motions = 4.5 ", "n_motions"),
        ("scale_min = [-1.5, -1.5]", "scale_min = [-1.5, 1.6]", "scale_min"),
        ("rate_min = 0.6 ", "rate_min = 2.5 ", "rate_min"),
        ("joint_min_deg = [-55.0, -110.0]", "joint_min_deg = [-55.0, 130.0]", "joint_min_deg"),
        ("start_deg_max = [40.0, 120.0]", "start_deg_max = [40.0, -120.0]", "start_deg_min"),
        ("speed_limit_rad_s = [2.0, 2.5]", "speed_limit_rad_s = [2.0, 0.0]", "speed_limit_rad_s"),
        ("speed_limit_rad_s = [2.0, 2.5]", "speed_limit_rad_s = [2.0]", "speed_limit_rad_s"),
        ("scale_abs_min = [0.25, 0.25]", "scale_abs_min = [0.25, 1.6]", "scale_abs_min"),
        ("start_deg = [-30.0, 10.0]", "start_deg = [-30.0, 30.0]", "target[0]"),
        ("scale_min = [-1.0, -1.2]\nscale_max = [1.0,", "scale_min = [1.2, -1.2]\nscale_max = [1.3,", "target_range"),
        ("samples = 5\n", "samples = 0\n", "samples"),
        ("[primitive]", "[controller]\nkv = [1.0]\nkp = [1.0, 2.0]\n\n[primitive]", "controller"),
        ("[primitive]", "[law]\nkind = \"magic\"\n\n[primitive]", "law"),
        ("basis_error_Nm = [1.0, 1.0]", "basis_error_Nm = [1.0, -1.0]", "basis_error_Nm"),
    ],
    ids=[
        "missing", "unknown", "too_few_motions", "fractional_motions", "inverted_scale",
        "inverted_rate", "inverted_joint", "inverted_start", "zero_speed", "short_list",
        "abs_min_too_big", "target_outside", "range_outside", "range_samples", "bad_controller",
        "bad_law", "negative_error",
    ],
)  # fmt: skip
def test_bad_envelopes_give_one_line_errors(tmp_path, old, new, field):
    with pytest.raises(BmcError) as info:
        load_envelope(edited_envelope(tmp_path, old, new))
    assert_one_line_refusal(info, field, tmp_path / "env.toml")


def test_targets_are_required(tmp_path):
    text = SHIPPED.read_text()
    text = text[: text.index("# The paper's Table II targets.")]
    path = tmp_path / "env.toml"
    path.write_text(text)
    with pytest.raises(BmcError, match=r"target: expected one or more"):
        load_envelope(path)


def test_unsatisfiable_bounds(tmp_path):
    # Joint 2 may only start at 100-120 deg but must stay below 110 deg with |n| >= 0.25 (20 deg).
    path = edited_envelope(
        tmp_path, "start_deg_min = [-55.0, -110.0]", "start_deg_min = [-55.0, 100.0]"
    )
    with pytest.raises(BmcError, match=r"bounds: no start .* joint 2"):
        load_envelope(path)
