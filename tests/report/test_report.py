"""The report: Markdown tables and names, its HTML rendering, each section, and the whole demo
report written from a small synthetic result (real trial logs, made-up numbers)."""

from __future__ import annotations

import base64
import re
from html.parser import HTMLParser
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from bmc.errors import BmcError
from bmc.experiments.demo import METHODS, CaseRun, ConditionResult, DemoResult, tracking_metrics
from bmc.ilc.record import TrialErrors
from bmc.report import figures, overview
from bmc.report.arm import ARM_FIGURES, arm_section
from bmc.report.demo import (
    DEMO_FIGURES,
    figures_section,
    plot_demo_figures,
    report_methods,
    write_demo_report,
)
from bmc.report.document import (
    markdown_figure,
    markdown_table,
    markdown_text,
    render_html,
    write_document,
)
from bmc.report.figures import MIN_TEXT_PX, REPORT_WIDTH_IN, save_figure, smallest_text_px
from bmc.report.overview import (
    OVERVIEW_FIGURE,
    beats,
    overview_section,
    relative_errors,
    sweep_ranges,
)
from bmc.report.summary import (
    comparison_sentence,
    designed_basis_section,
    introduction,
    summary_section,
)
from bmc.report.tables import (
    band_coverage_section,
    conditioning_section,
    error_tables_section,
    identification_section,
    method_table,
)
from bmc.trial import Reference, TrialLog

# A name with every character HTML or Markdown would read as markup.
AWKWARD = 'a<b>&amp; "q" *x* _y_ `z` [w] | \\'


class _Elements(HTMLParser):
    """The text of every element of an HTML page, by tag, entities decoded."""

    def __init__(self):
        super().__init__()
        self.open: list[str] = []
        self.text: dict[str, list[str]] = {}
        self.attrs: dict[str, list[dict]] = {}

    def handle_starttag(self, tag, attrs):
        self.attrs.setdefault(tag, []).append(dict(attrs))
        if tag not in ("img", "meta", "br", "hr"):
            self.open.append(tag)
            self.text.setdefault(tag, []).append("")

    def handle_endtag(self, tag):
        if self.open and self.open[-1] == tag:
            self.open.pop()

    def handle_data(self, data):
        for tag in self.open:
            self.text[tag][-1] += data


def _elements(page: str) -> _Elements:
    parser = _Elements()
    parser.feed(page)
    return parser


def _cases(values: dict[str, dict[str, float]]) -> dict:
    """``metrics.json``-like cases, every method's metrics scaled from one value per method."""
    return {
        case: {m: {"vel_rms": v, "pos_rms": v / 10, "vel_max": 3 * v, "pos_max": v / 3}
               for m, v in row.items()}
        for case, row in values.items()
    }  # fmt: skip


def _row(**scale: float) -> dict[str, float]:
    # Every method at 1.0 unless given: ratios between methods are then the given values.
    return {m: scale.get(m, 1.0) for m in METHODS}


def _condition_metrics(cases: dict, plant: str = "analytic", model=None) -> dict:
    return {
        "plant": plant,
        "model": model,
        "cases": cases,
        "identification": {"a11": 1.23456, "a": 0.5, "rho1": 2.0},
        "max_condition_B": 4249.0,
        "robust_weight": 0.0123,
        "band_coverage": {case: 0.95 for case in cases},
    }


# Markdown


def test_markdown_table_aligns_columns():
    header = ["case", "λ [N·m]", "x"]
    rows = [["1", "0.5", "**1.00e-03**"], ["long case name", "12", ""]]
    lines = markdown_table(header, rows).splitlines()
    assert len(lines) == 2 + len(rows)
    bars = {tuple(i for i, ch in enumerate(line) if ch == "|") for line in lines}
    assert len(bars) == 1  # every line's borders in the same columns
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in lines]
    assert cells[0] == header and cells[1] == ["---"] * 3 and cells[2:] == rows


def test_markdown_table_refuses_a_short_row():
    with pytest.raises(BmcError, match=r"rows\[1\]: expected 2 cells, got 1"):
        markdown_table(["a", "b"], [["1", "2"], ["3"]])


def test_markdown_text_renders_as_itself(tmp_path):
    name = markdown_text(AWKWARD)
    table = markdown_table(["name", "value"], [[name, "1"]])
    page = _elements(render_html(f"### {name}\n\n{name} in text\n\n{table}\n", AWKWARD, tmp_path))
    assert page.text["h3"] == [AWKWARD]
    assert page.text["p"] == [f"{AWKWARD} in text"]
    assert page.text["td"] == [AWKWARD, "1"]
    assert page.text["title"] == [AWKWARD]


# HTML


def test_html_renders_tables_and_escapes_names(tmp_path):
    text = "\n\n".join(
        [
            "## Results",
            '**bold** and `a<b & "c"`, then raw <script>alert(1)</script> &amp; R&D',
            markdown_table(["condition", "BMC_plain"], [['x<y & "z"', "**1.0**"]]),
        ]
    )
    page = render_html(text, "t", tmp_path)
    assert "<script>" not in page and "&lt;script&gt;" in page
    assert re.search(r"<table>\s*<thead>\s*<tr>\s*<th>condition</th>", page)
    parsed = _elements(page)
    assert parsed.text["th"] == ["condition", "BMC_plain"]
    assert parsed.text["td"] == ['x<y & "z"', "1.0"]
    assert parsed.text["strong"] == ["bold", "1.0"]
    assert parsed.text["code"] == ['a<b & "c"']
    assert parsed.text["p"] == ['bold and a<b & "c", then raw <script>alert(1)</script> &amp; R&D']


def test_html_embeds_figures(tmp_path):
    png = b"\x89PNG\r\n\x1a\n not really an image"
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "f.png").write_bytes(png)
    caption = 'Fig. 1: "quoted" & <angled>'
    page = render_html(markdown_figure("figures/f.png", caption), "t", tmp_path)
    (img,) = _elements(page).attrs["img"]
    assert img["src"] == "data:image/png;base64," + base64.b64encode(png).decode("ascii")
    assert img["alt"] == caption
    assert _elements(page).text["em"] == [caption]


def test_document_with_a_missing_figure_writes_nothing(tmp_path):
    (tmp_path / "report.md").write_text("the old report\n")
    with pytest.raises(BmcError, match=r"figures/missing\.png"):
        write_document(tmp_path, "report", "t", [markdown_figure("figures/missing.png", "c")])
    assert (tmp_path / "report.md").read_text() == "the old report\n"
    assert not (tmp_path / "report.html").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.md"]


def test_document_is_its_sections_under_the_title(tmp_path):
    files = write_document(tmp_path, "doc", "Title", ["first", "", "second\n\nthird"])
    assert files == [tmp_path / "doc.md", tmp_path / "doc.html"]
    assert (tmp_path / "doc.md").read_text() == "# Title\n\nfirst\n\nsecond\n\nthird\n"
    parsed = _elements((tmp_path / "doc.html").read_text())
    assert parsed.text["h1"] == ["Title"] and parsed.text["p"] == ["first", "second", "third"]


# Sections


def test_comparison_sentence_counts_wins_and_ratios():
    cases = _cases({"1": _row(BMC=0.5, CTM=1.0), "2": _row(BMC=3.0, CTM=2.0)})
    assert comparison_sentence(cases, "BMC", "CTM") == (
        "BMC beats CTM in 1 of 2 cases (BMC's vel_rms against CTM's — "
        "case 1: 2.00x lower; case 2: 1.50x higher)."
    )


def test_introduction_describes_only_mujoco_conditions():
    analytic = {"paper": _condition_metrics(_cases({"1": _row()}))}
    text = introduction(analytic, 4.7e-11)
    assert "to 4.7e-11 of its peak" in text and "MuJoCo" not in text
    mixed = dict(analytic, mujoco=_condition_metrics({}, "mujoco", "/some/where/two_link.xml"))
    paragraphs = introduction(mixed, 1e-3).split("\n\n")
    assert len(paragraphs) == 3
    assert paragraphs[2].startswith("**mujoco** runs the same pipeline on MuJoCo with the MJCF ")
    assert "`two_link.xml`" in paragraphs[2] and "/some/where" not in paragraphs[2]


def test_summary_section_says_what_the_structure_buys():
    cases = _cases({"1": _row(BMC_plain=8.0, BMC=2.0, ILC=0.5, oracle=0.25, GP=30.0, PD=20.0),
                    "2": _row(BMC_plain=4.0, BMC=1.0, ILC=1.0, oracle=1.0, GP=5.0, PD=20.0)})  # fmt: skip
    # Neither GP nor a broken structure: nothing to say.
    assert summary_section({"paper": _condition_metrics(cases)}, ["BMC_plain", "BMC", "CTM"]) == ""
    paper = summary_section({"paper": _condition_metrics(cases)}, ["BMC", "GP", "PD"])
    blocks = paper.split("\n\n")
    assert blocks[0] == "## What the structure buys" and len(blocks) == 2
    # GP 30 and 5 against BMC 2 and 1: 5-15x BMC's error, worse than PD (20) in case 1 only.
    assert "at 5–30 rad/s against BMC's 1–2 rad/s over every condition and case: 5–15x" in blocks[1]
    assert "worse than PD alone in 1 of 2 cases" in blocks[1] and "our reading" in blocks[1]
    # Where GP beats BMC somewhere, the paragraph says so instead of the reading.
    better = _cases({"1": _row(BMC=2.0, GP=1.0, PD=20.0), "2": _row(BMC=1.0, GP=5.0, PD=20.0)})
    text = summary_section({"paper": _condition_metrics(better)}, ["BMC", "GP", "PD"])
    assert "it beats BMC in 1 of 2 cases" in text and "our reading" not in text
    both = summary_section(
        {"paper": _condition_metrics(cases), "rotor": _condition_metrics(cases)}, list(METHODS)
    ).split("\n\n")
    assert len(both) == 3 and both[2].startswith("Where the paper's structure is wrong")
    # BMC against the oracle: 2 / 0.25 = 8 in case 1, against ILC 4; BMC_designed_rotor (1.0
    # in both cases) against ILC: 1 / 0.5 = 2.
    assert "rotor: BMC's worst case is 8x the oracle's error, at most 4.00x ILC's" in both[2]
    assert "(BMC_designed_rotor) at most 2.00x ILC's" in both[2]


def test_overview_ratios_table_and_wins():
    cases = _cases({"1": _row(BMC=2.0, CTM=3.0, ILC=0.5), "2": _row(BMC=4.0, CTM=2.0, ILC=1.0),
                    "3": _row(BMC=1.0, CTM=1.5, ILC=1.0)})  # fmt: skip
    conditions = {"paper": _condition_metrics(cases)}
    ratios = relative_errors(conditions, ["BMC", "CTM"])
    np.testing.assert_array_equal(ratios["paper"]["BMC"], [4.0, 4.0, 1.0])
    np.testing.assert_array_equal(ratios["paper"]["CTM"], [6.0, 2.0, 1.5])
    assert beats(cases, "BMC", "CTM") == 2 and beats(cases, "CTM", "BMC") == 1
    blocks = overview_section(conditions, ["BMC", "CTM", "ILC"], "figs").split("\n\n")
    assert blocks[0] == "## The answer"
    assert blocks[1].startswith(f"![{OVERVIEW_FIGURE[1]}](figs/{OVERVIEW_FIGURE[0]}.png)")
    header, _, row = blocks[-1].splitlines()
    assert [c.strip() for c in header.strip("|").split("|")] == ["condition", "BMC", "CTM",
                                                                 "BMC beats CTM"]  # fmt: skip
    # Median (worst): BMC 4 (4), CTM 2 (6); two wins of three.
    assert [c.strip() for c in row.strip("|").split("|")][1:] == ["4.0 (4.0)", "2.0 (6.0)", "2/3"]


def test_overview_places_this_runs_cases_in_a_sweep():
    # BMC/ILC of this run's three cases: 4, 1 and 3 (the last on the range's upper edge).
    cases = _cases({"1": _row(BMC=2.0, ILC=0.5), "2": _row(BMC=1.0, ILC=1.0),
                    "3": _row(BMC=3.0, ILC=1.0)})  # fmt: skip
    sweep = {"sweep": {"seeds": list(range(20)), "trials": 100, "evaluation_trials": 1},
             "conditions": {"paper": {"methods": {"BMC": {"ratio_to_ilc": {
                 "median": 2.0, "p10": 1.5, "p90": 3.0, "worst": 9.0, "n": 100}}}}}}  # fmt: skip
    d = sweep["conditions"]["paper"]["methods"]["BMC"]["ratio_to_ilc"]
    for (p10, p90), where in (((1.5, 3.0), "1 of 3 cases inside, 1 below, 1 above"),
                              ((1.0, 5.0), "3 of 3 cases inside"),
                              ((4.5, 5.0), "0 of 3 cases inside, 3 below")):  # fmt: skip
        d["p10"], d["p90"] = p10, p90
        text = overview_section({"paper": _condition_metrics(cases)}, ["BMC", "CTM"], "f",
                                sweep=sweep)  # fmt: skip
        header, _, row = text.split("\n\n")[-1].splitlines()
        assert header.rstrip(" |").endswith("BMC in the 20-seed sweep")
        assert row.rstrip(" |").endswith(f"; {where}"), row
    assert sweep_ranges(sweep) == {"paper": {"BMC": (4.5, 5.0)}}
    spread = overview_section({"paper": _condition_metrics(cases)}, ["BMC", "CTM"], "", spread=True)
    assert "](overview.png)" in spread and "the 10-90 % range in brackets" in spread


def test_every_report_figure_is_legible_at_the_report_width(monkeypatch, tmp_path):
    """Every text of every figure the demo report draws is at least MIN_TEXT_PX tall where the
    HTML shows it (the old Fig. 8 had 5 px legends), for six conditions and seven motions."""
    seen = []

    def record(fig, path):
        fig.canvas.draw()
        seen.append((Path(path).name, smallest_text_px(fig), fig.get_figwidth()))
        return save_figure(fig, path)

    for module in (figures, overview):
        monkeypatch.setattr(module, "save_figure", record)
    rng = np.random.default_rng(1)
    conditions = {name: _condition(name, rng) for name in
                  ("paper", "noise", "stribeck", "rotor", "realistic", "friction")}  # fmt: skip
    metrics = {n: _condition_metrics({k: r.metrics for k, r in c.cases.items()})
               for n, c in conditions.items()}  # fmt: skip
    plot_demo_figures(DemoResult(None, conditions, 1e-9, {"conditions": metrics}), "paper",
                      tmp_path)  # fmt: skip
    records = {f"m{k}": conditions["paper"].basis_learning["a"].record for k in range(7)}
    figures.plot_learning_curves(records, tmp_path / "seven")
    assert len(seen) == len(DEMO_FIGURES) + 2
    for name, px, width in seen:
        assert px >= MIN_TEXT_PX, (name, px)
        assert width <= REPORT_WIDTH_IN + 1e-9, name


def test_designed_basis_section_gives_both_condition_ranges():
    text = designed_basis_section(np.array([23.2, 30.6]), np.array([1092.0, 4249.4]))
    assert text.startswith("## The designed basis\n\n")
    assert "Its cond B(t) is 23–31 against Table I's 1092–4249." in text


def test_conditioning_section_splits_each_error_at_90_percent():
    # |[3, 4]| = 5 N·m over the first 90 samples, 1 N·m over the last 10.
    diff = np.vstack([np.tile([3.0, 4.0], (90, 1)), np.tile([0.0, 1.0], (10, 1))])
    text = conditioning_section("paper", np.array([1091.6, 4249.0]), {"1": {
        "BMC_plain": 2 * diff, "BMC": diff}})  # fmt: skip
    blocks = text.split("\n\n")
    assert blocks[0] == "## Where plain composition fails"
    assert "cond B(t) 1092–4249 (paper) at every instant" in blocks[1]
    rows = blocks[2].splitlines()
    assert len(rows) == 3
    assert [c.strip() for c in rows[2].strip("|").split("|")] == ["1", "10", "2", "5", "1"]


def test_band_coverage_and_identification_rows_per_condition():
    conditions = {
        "paper": _condition_metrics(_cases({"1": _row(), "2": _row()})),
        "stribeck": dict(_condition_metrics(_cases({"1": _row(), "2": _row()})),
                         band_coverage={"1": 0.9876, "2": 1.0}, robust_weight=2.5),
    }  # fmt: skip
    band = band_coverage_section(conditions).split("\n\n")
    assert band[0] == "## Predicted band"
    assert re.search(r"\| condition \| case 1 +\| case 2 +\|", band[2])
    assert re.search(r"\| stribeck +\| 0\.988 +\| 1\.000 +\|", band[2])
    ident = identification_section(conditions).split("\n\n")
    assert ident[0] == "## CTM's identified constants, and the robust weight"
    assert re.search(r"\| condition \| a11 +\| a +\| rho1 \| λ \[N·m\] \|", ident[1])
    assert re.search(r"\| paper +\| 1\.235 \| 0\.5 +\| 2 +\| 0\.0123 +\|", ident[1])
    assert re.search(r"\| stribeck +\| 1\.235 \| 0\.5 +\| 2 +\| 2\.5 +\|", ident[1])


def test_error_tables_bold_the_best_method_of_each_case():
    cases = _cases({"1": _row(BMC=0.5), "2": _row(ILC=0.25)})
    table = method_table(cases, ["BMC", "ILC", "PD"]).splitlines()
    assert table[2].split("|")[2].strip() == "**5.00e-01**" and "**" not in table[2].split("|")[3]
    assert table[3].split("|")[3].strip() == "**2.50e-01**"
    conditions = {"paper": _condition_metrics(cases), "noise": _condition_metrics(cases)}
    text = error_tables_section(conditions, ["BMC", "ILC"])
    headings = re.findall(r"^#+ .*$", text, flags=re.M)
    assert headings == [
        "## Velocity RMS error [rad/s], per condition", "### paper", "### noise",
        "## Angle RMS error [rad], per condition", "### paper", "### noise",
    ]  # fmt: skip
    assert "**5.00e-02**" in text  # case 1's best pos_rms: BMC's 0.5 / 10


def test_arm_section_and_its_figures():
    cases = _cases({"1": _row(BMC_plain=6.0, BMC=2.0, ILC=1.0)})
    metrics = {
        "model": "planar3.xml", "n_unknowns": 25, "basis_motions": 12, "ctm_rank": 19,
        "exact_composition_error": 2.5e-9, "cases": cases, "max_condition_B": 812.4,
        "robust_weight": 3.5, "robust_weight_edge": "top", "band_coverage": {"1": 0.97},
    }  # fmt: skip
    text = arm_section(metrics, "figs")
    assert text.startswith("## Beyond the paper: three joints under gravity, on MuJoCo\n\n")
    assert "gravity: 25 unknowns" in text and "(rank 19)" in text and "to 2.5e-09 of" in text
    assert "at most 2.00x ILC's" in text and "3-fold against the plain solve" in text
    assert "(cond B(t) up to 812)" in text and "at 0.970 of samples" in text
    assert "Cross-validation chose the largest robust weight (3.5 N·m)" in text
    for stem, caption in ARM_FIGURES:
        assert f"![{caption}](figs/{stem}.png)" in text
    inner = arm_section(dict(metrics, robust_weight_edge=None), "figs")
    assert "Cross-validation" not in inner


def test_figures_section_shows_the_figures_written():
    written = [Path("out/figures/fig5_cases123.png"), Path("out/figures/fig5_cases123.svg"),
               Path("out/figures/band.png")]  # fmt: skip
    text = figures_section("paper", written)
    assert text.startswith("## Figures (paper condition unless stated)")
    assert re.findall(r"!\[[^]]*\]\(([^)]*)\)", text) == [
        "figures/fig5_cases123.png",
        "figures/band.png",
    ]


# The whole demo report, from a synthetic result


def _trial_log(reference: Reference, feedforward: np.ndarray, offset: float) -> TrialLog:
    q, qd = reference.q + offset, reference.qd + offset
    zeros = np.zeros_like(q)
    return TrialLog(t=reference.t, q=q, qd=qd, q_true=q, qd_true=qd, torque=feedforward,
                    feedforward=feedforward, feedback=zeros)  # fmt: skip


def _condition(name: str, rng: np.random.Generator) -> ConditionResult:
    n, nj = 60, 2
    t = 1e-3 * np.arange(n)
    reference = Reference(t=t, q=np.outer(np.sin(t), [1.0, 0.5]), qd=np.outer(np.cos(t), [1, 0.5]))
    cases, target_learning = {}, {}
    for case in ("1", "2", "3", "4", "5"):
        tau = rng.normal(size=(n, nj))
        # Each method's error a different size: PD worst, oracle best.
        logs = {m: _trial_log(reference, tau + rng.normal(scale=0.1, size=tau.shape), 1e-3 * k)
                for k, m in enumerate(METHODS[::-1], start=1)}  # fmt: skip
        metrics = {m: tracking_metrics(log, reference) for m, log in logs.items()}
        cases[case] = CaseRun(reference, logs, metrics, band=np.full((n, nj), 0.2))
        target_learning[case] = SimpleNamespace(tau=tau)
    table = SimpleNamespace(t=np.linspace(0, 2, 20), condition=np.linspace(1092, 4249, 20))
    errors = tuple(
        TrialErrors(k, 1.0, (0.1 / (k + 1),) * nj, (0.2,) * nj, (0.3 / (k + 1),) * nj, (0.5,) * nj)
        for k in range(4)
    )
    return ConditionResult(
        name=name, table=table, robust=SimpleNamespace(weight=0.1),
        designed=SimpleNamespace(table=SimpleNamespace(t=table.t, condition=table.condition / 50)),
        designed_rotor=None, friction=None, basis_learning={m: SimpleNamespace(record=errors) for m in "ab"},
        designed_learning={}, designed_rotor_learning={}, target_learning=target_learning,
        identification=None, cases=cases, learn_s=0.0,
    )  # fmt: skip


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    rng = np.random.default_rng(0)
    conditions = {name: _condition(name, rng) for name in ("paper", "realistic")}
    metrics = {
        name: dict(_condition_metrics({k: run.metrics for k, run in c.cases.items()}),
                   band_coverage={k: run.band_coverage for k, run in c.cases.items()})
        for name, c in conditions.items()
    }  # fmt: skip
    result = DemoResult(None, conditions, 4.7e-11, {"conditions": metrics})
    arm_runs = {k: conditions["paper"].cases[k] for k in ("1", "2")}
    arm = SimpleNamespace(name="planar3", cases=arm_runs, metrics={
        "model": "planar3.xml", "n_unknowns": 25, "basis_motions": 12, "ctm_rank": 19,
        "exact_composition_error": 2.5e-9, "cases": {k: r.metrics for k, r in arm_runs.items()},
        "max_condition_B": 812.4, "robust_weight": 3.5, "band_coverage": {"1": 0.97, "2": 0.9},
    })  # fmt: skip
    out = tmp_path_factory.mktemp("report")
    (out / "report.md").write_text("a stale report\n")
    files = write_demo_report(result, out, arm)
    return SimpleNamespace(out=out, files=files, metrics=metrics)


def test_demo_report_writes_exactly_the_files_it_returns(report):
    on_disk = sorted(p for p in report.out.rglob("*") if p.is_file())
    assert sorted(report.files) == on_disk  # no temporary file left, nothing unlisted
    assert len(report.files) == len(set(report.files))
    stems = [OVERVIEW_FIGURE[0]] + [s for s, _ in DEMO_FIGURES] + [s for s, _ in ARM_FIGURES]
    assert sorted(p.name for p in report.files if p.parent.name == "figures") == sorted(
        f"{s}.{ext}" for s in stems for ext in ("png", "svg")
    )
    assert report.files[-2:] == [report.out / "report.md", report.out / "report.html"]


def test_demo_report_is_its_sections(report):
    md = (report.out / "report.md").read_text()
    assert md.startswith("# bmc demo: the paper's experiment in simulation\n\n")
    assert "a stale report" not in md
    methods = report_methods(report.metrics)
    assert methods == list(METHODS)
    assert md.startswith("# bmc demo: the paper's experiment in simulation\n\n## The answer\n\n")
    for section in (
        overview_section(report.metrics, methods, "figures"),
        introduction(report.metrics, 4.7e-11),
        summary_section(report.metrics, methods),
        band_coverage_section(report.metrics),
        error_tables_section(report.metrics, methods),
        identification_section(report.metrics),
    ):
        assert section in md
    # The realistic condition is the one Figs. 5-7 show, and it breaks the paper's structure.
    assert "## Figures (realistic condition unless stated)" in md
    assert "realistic: BMC's worst case is" in md
    assert "## Beyond the paper: three joints under gravity, on MuJoCo" in md


def test_demo_report_html_embeds_every_figure_and_table(report):
    md = (report.out / "report.md").read_text()
    parsed = _elements((report.out / "report.html").read_text())
    images = parsed.attrs["img"]
    assert len(images) == md.count("![") == 1 + len(DEMO_FIGURES) + len(ARM_FIGURES)
    assert all(img["src"].startswith("data:image/png;base64,") for img in images)
    # One <table> per Markdown table: the header rule of each.
    rules = re.findall(r"^\| --- +\|", md, flags=re.M)
    assert len(parsed.text["table"]) == len(rules) == 1 + 1 + 1 + 2 * 2 + 1 + 1
    assert parsed.text["h1"] == ["bmc demo: the paper's experiment in simulation"]


def test_log_tick_labels_are_plain_text(tmp_path):
    import matplotlib.pyplot as plt

    from bmc.report.figures import save_figure

    fig, ax = plt.subplots()
    ax.semilogy([0.0, 1.0], [2e-5, 3e-2])
    ax.set_ylim(1e-4, 3e-3)  # under two decades: minor ticks keep their labels
    drawn = []

    def keep(event):
        drawn.extend(t.get_text() for t in ax.get_yticklabels(which="both") if t.get_text())

    fig.canvas.mpl_connect("draw_event", keep)
    save_figure(fig, tmp_path / "log")
    assert "10⁻³" in drawn and any("×10⁻" in label for label in drawn)
    assert not any("$" in label for label in drawn)
