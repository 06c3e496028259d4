"""A reduced demo end to end (the paper condition only): its files and what physics guarantees."""

from __future__ import annotations

import json
import re

import pytest

from bmc.cli import main
from bmc.experiments.demo import METHODS


@pytest.fixture(scope="module")
def demo_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    assert main(["demo", "--out", str(out), "--conditions", "paper"]) == 0
    return out


def test_files(demo_out):
    metrics = json.loads((demo_out / "metrics.json").read_text())
    assert isinstance(metrics["timing"]["total_s"], float)
    cases = metrics["conditions"]["paper"]["cases"]
    assert sorted(cases) == ["1", "2", "3", "4", "5"]
    for row in cases.values():
        assert sorted(row) == sorted(METHODS)
        for m in row.values():
            assert sorted(m) == ["pos_max", "pos_rms", "vel_max", "vel_rms"]
    for stem in ("fig5_cases123", "fig6_case1_torque", "fig7_cases45", "fig8_case4_error"):
        for ext in ("png", "svg"):
            assert (demo_out / "figures" / f"{stem}.{ext}").stat().st_size > 1000
    # The learned basis set is a plain-text basis set that bmc compose reads.
    assert (demo_out / "basis" / "paper" / "basis.toml").exists()
    assert main(["check", "--basis", str(demo_out / "basis" / "paper" / "basis.toml")]) == 0


def test_report_embeds_every_figure(demo_out):
    html = (demo_out / "report.html").read_text()
    images = re.findall(r'<img [^>]*src="data:image/png;base64,[A-Za-z0-9+/=]{1000,}"', html)
    md = (demo_out / "report.md").read_text()
    assert len(images) == md.count("![") == 8  # the overview and DEMO_FIGURES
    # The answer first: the overview's figure and table, a row per condition.
    assert md.index("## The answer") < md.index("The paper's experiment")
    # The demo's budget is the shipped sweep's: the last column places this seed in it.
    row = (
        r"^\| paper +\| [0-9.,]+ \([0-9.,]+\) +\|.* [0-5]/5 +\| .*; [0-5] of 5 cases inside.* +\|$"
    )
    assert re.search(row, md, flags=re.M)


def test_physics_in_the_paper_condition(demo_out):
    """With the paper's structure and no noise, learning on the target itself beats the paper's
    composition (eq. 26 as written), CTM and PD, and feedback alone is worst of the methods with
    a structure or a model (GP, which has neither, may be worse). (Robust composition may beat ILC
    where ILC's 100 trials have not reached its floor: Case 1's slow ending.)"""
    paper = json.loads((demo_out / "metrics.json").read_text())["conditions"]["paper"]
    cases = paper["cases"]
    # The predicted band covers the difference to ILC's torque (measured 0.952-0.997).
    assert min(paper["band_coverage"].values()) >= 0.9
    for case, row in cases.items():
        for key in ("vel_rms", "pos_rms"):
            for other in ("BMC_plain", "CTM", "PD"):
                assert row["ILC"][key] <= row[other][key], (case, key, other)
            assert row["PD"][key] == max(row[m][key] for m in METHODS if m != "GP"), (case, key)


def test_robust_composition_in_the_stribeck_condition():
    """Issue 6's and 7's claims as relations that hold at every seed: each bound holds over the
    shipped 20-seed sweep (src/bmc/data/sweep_default_arm.toml, the ranges below) with room, and
    is checked here at seed 0 (one seed costs ~30 CPU-s; the sweep's statistics are checked
    against its records in tests/sweep)."""
    from bmc.experiments.demo import run

    conditions = ["stribeck", "rotor", "realistic"]
    metrics = run(None, conditions=conditions, log_line=lambda line: None).metrics
    # Issue 6: the predicted 90 % band covers the measured difference to ILC's torque at >= 90 %
    # of samples in every case, also where the paper's structure is wrong (seed 0 only: the
    # sweep does not record the band; measured
    # stribeck 0.962-0.995, rotor 0.964-0.998, realistic 0.918-0.999).
    for name in conditions:
        for case, coverage in metrics["conditions"][name]["band_coverage"].items():
            assert coverage >= 0.9, (name, case)
    # Issue 7: with rotor-inertia columns, composition from the basis designed for them is within
    # 6x of ILC on the target in every case of the realistic condition (20 seeds: worst case
    # 1.28-4.69x; the 3x holds at seed 0, 2.09x, not at every seed).
    for row in metrics["conditions"]["realistic"]["cases"].values():
        assert row["BMC_designed_rotor"]["vel_rms"] <= 6 * row["ILC"]["vel_rms"]
    m = metrics["conditions"]["stribeck"]
    cases = m["cases"]
    worst = {k: max(row[k]["vel_rms"] for row in cases.values()) for k in ("BMC_plain", "BMC")}
    # Robust composition cuts the worst case's error against the plain solve (20 seeds:
    # 4.61-14.4-fold), keeps BMC within 4x of ILC (worst case 0.97-3.2x) and the designed basis
    # within 5x (0.92-4.01x). The 5-fold and 3x hold at most seeds, not at every one.
    assert worst["BMC_plain"] >= 3 * worst["BMC"]
    for case, row in cases.items():
        assert row["BMC"]["vel_rms"] <= 4 * row["ILC"]["vel_rms"], case
        assert row["BMC_designed"]["vel_rms"] <= 5 * row["ILC"]["vel_rms"], case
