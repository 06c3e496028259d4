"""MkDocs hook: the results page's tables, generated at build time from ``results/metrics.json``.

The page holds markers, each replaced by tables made from the committed ``metrics.json`` that
``bmc demo`` wrote (its schema is the demo's):

- ``<!-- metrics:run -->``: which seed (one), trial budget, evaluation trial, run time, exact
  composition error;
- ``<!-- metrics:summary -->``: per condition, each method's velocity error relative to ILC's;
- ``<!-- metrics:conditions -->``: per condition, every method's errors case by case, the
  conditioning, the robust weight, the band's coverage and CTM's identified constants;
- ``<!-- sweep:summary -->``: the shipped 20-seed sweep's table
  (:func:`bmc.report.overview.sweep_table` of :data:`bmc.files.sweep.SHIPPED_SUMMARY`), the
  table the README quotes.

A marker the page lacks is not an error; a metrics file that lacks a key the tables need is: the
build stops with the key's name, so the page cannot silently show stale or partial tables.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from mkdocs.exceptions import PluginError

__all__ = ["on_page_markdown"]

METRICS = Path("results") / "metrics.json"
PAGE = "results.md"
# Errors are shown to three significant digits: the spread between seeds is larger than that.
DIGITS = 3
# The errors tabled case by case: the paper reports angular-velocity errors (Figs. 5-8).
ERRORS = (("vel_rms", "RMS velocity error, rad/s"), ("vel_max", "max velocity error, rad/s"))
# Units of CTM's identified constants of eq. (5).
UNITS = {"a11": "kg·m²", "a": "kg·m²", "a22": "kg·m²", "d1": "N·m·s/rad", "d2": "N·m·s/rad",
         "rho1": "N·m", "rho2": "N·m"}  # fmt: skip


def on_page_markdown(markdown: str, page, config, files) -> str:
    """Replace the results page's markers by tables (MkDocs ``on_page_markdown`` event)."""
    if page.file.src_uri != PAGE:
        return markdown
    path = Path(config["docs_dir"]) / METRICS
    try:
        metrics = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise PluginError(f"{path}: cannot read the demo's metrics ({exc})") from None
    try:
        for marker, render in (("run", _run), ("summary", _summary), ("conditions", _conditions)):
            tag = f"<!-- metrics:{marker} -->"
            if tag in markdown:
                markdown = markdown.replace(tag, render(metrics))
    except (KeyError, TypeError, ValueError) as exc:
        raise PluginError(f"{path}: not the demo's metrics schema ({exc!r})") from None
    tag = "<!-- sweep:summary -->"
    if tag in markdown:
        from bmc.files.sweep import load_summary
        from bmc.report.overview import sweep_table

        markdown = markdown.replace(tag, sweep_table(load_summary()))
    return markdown


def _number(value: float | None) -> str:
    if value is None or not math.isfinite(value):
        return "–"
    return f"{value:.{DIGITS}g}"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _methods(condition: dict) -> list[str]:
    """The methods of a condition in the order the demo wrote them (case by case, first seen)."""
    seen: dict[str, None] = {}
    for case in condition["cases"].values():
        seen.update(dict.fromkeys(case))
    return list(seen)


def _run(metrics: dict) -> str:
    rows = [
        ["seed", str(metrics["seed"])],
        ["trial budget of every learning run", str(metrics["trials"])],
        ["index of the evaluation trial (its noise and drift)", str(metrics["evaluation_trial"])],
        ["conditions", ", ".join(f"`{name}`" for name in metrics["conditions"])],
        ["exact composition error (relative to peak torque)",
         _number(metrics["exact_composition_error"])],
        ["run time of `bmc demo`, s", f"{metrics['timing']['total_s']:.1f}"],
    ]  # fmt: skip
    timing = metrics["timing"]
    if timing.get("total_over_c_trial") is not None:
        rows.append([
            "the same, in trials of the arm in compiled C timed in the same run "
            f"({timing['c_trial_ms']:.2f} ms each)",
            f"{timing['total_over_c_trial']:,.0f}",
        ])  # fmt: skip
    lead = (
        f"These are the figures of **one seed** (seed {metrics['seed']}): one draw of the noise "
        "and drift. A difference between methods smaller than the spread between seeds is not "
        "established by them.\n\n"
    )
    return lead + _table(["", "this run"], rows)


def _summary(metrics: dict) -> str:
    """Each method's RMS velocity error over ILC's on the same target: min–max over the cases."""
    conditions = metrics["conditions"]
    methods = [m for m in _methods(next(iter(conditions.values()))) if m != "ILC"]
    rows = []
    for name, condition in conditions.items():
        row = [f"`{name}`"]
        for method in methods:
            ratios = [
                case[method]["vel_rms"] / case["ILC"]["vel_rms"]
                for case in condition["cases"].values()
                if method in case and case["ILC"]["vel_rms"] > 0
            ]
            row.append(f"{_number(min(ratios))}–{_number(max(ratios))}" if ratios else "–")
        rows.append(row)
    return _table(["condition", *(f"`{m}`" for m in methods)], rows)


def _conditions(metrics: dict) -> str:
    parts = []
    for name, condition in metrics["conditions"].items():
        model = f", model `{condition['model']}`" if condition.get("model") else ""
        parts.append(f"### `{name}`\n\nPlant: {condition['plant']}{model}.\n")
        cases = condition["cases"]
        methods = _methods(condition)
        for key, heading in ERRORS:
            rows = [
                [case, *(_number(cases[case].get(m, {}).get(key)) for m in methods)]
                for case in cases
            ]
            parts.append(f"**{heading}**, by case\n\n" + _table(["case", *methods], rows))
        coverage = condition.get("band_coverage", {})
        facts = [
            ["max cond B(t)", _number(condition["max_condition_B"])],
            ["robust weight, N·m (cross-validated)", _number(condition.get("robust_weight"))],
            ["90 % band coverage, cases " + ", ".join(coverage),
             ", ".join(f"{v:.2f}" for v in coverage.values()) or "–"],
        ]  # fmt: skip
        ident = condition.get("identification") or {}
        facts += [[f"CTM's identified `{k}`, {UNITS.get(k, '')}".rstrip(", "), _number(v)]
                  for k, v in ident.items()]  # fmt: skip
        parts.append(_table(["", "value"], facts))
    return "\n".join(parts)
