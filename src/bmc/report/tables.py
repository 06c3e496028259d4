"""The demo report's tables: errors per method, plain against robust solve, band, constants.

Each section is built from the ``metrics.json`` document's ``conditions`` (or, for the plain
solve's failure, from the torques of one condition) and returned as Markdown.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from bmc.report.document import markdown_table, markdown_text

__all__ = [
    "band_coverage_section",
    "conditioning_section",
    "error_tables_section",
    "identification_section",
    "method_table",
]

# The per-condition error tables: metric key and its label with units.
_ERROR_TABLES = (
    ("vel_rms", "velocity RMS error [rad/s]"),
    ("pos_rms", "angle RMS error [rad]"),
)

# The last part of a motion, where the arm comes to rest and the Coulomb step is: 10 %.
_TAIL_FRACTION = 0.9


def method_table(cases: Mapping, methods: Sequence[str], key: str = "vel_rms") -> str:
    """A per-case error table, a column per method, the best method of each case in bold.

    Parameters
    ----------
    cases : mapping
        ``{case: {method: {metric: value}}}`` as in ``metrics.json``.
    methods : sequence of str
        The columns, in order.
    key : str, optional
        Metric.

    Returns
    -------
    str
        Markdown.
    """
    rows = []
    for case, row in cases.items():
        best = min(row[k][key] for k in methods)
        cells = [f"**{row[k][key]:.2e}**" if row[k][key] == best else f"{row[k][key]:.2e}"
                 for k in methods]  # fmt: skip
        rows.append([markdown_text(case), *cells])
    return markdown_table(["case", *methods], rows)


def conditioning_section(
    shown: str, condition_number: np.ndarray, differences: Mapping[str, Mapping[str, np.ndarray]]
) -> str:
    """Where the plain solve fails: its ``cond B(t)``, and each solve's torque against ILC's.

    Parameters
    ----------
    shown : str
        The condition the numbers are of.
    condition_number : numpy.ndarray, shape (N,)
        ``cond B(t)`` of its basis (eq. 26).
    differences : mapping of str to mapping of str to numpy.ndarray
        Per case, for ``"BMC_plain"`` and ``"BMC"``, the composed torque minus the torque ILC
        learned on the target, shape (M, n_joints), N·m.

    Returns
    -------
    str
        Markdown.
    """
    rows = []
    for case, by_method in differences.items():
        row = [markdown_text(case)]
        for method in ("BMC_plain", "BMC"):
            norm = np.linalg.norm(by_method[method], axis=1)
            tail = int(_TAIL_FRACTION * norm.size)
            row += [f"{_rms(norm[:tail]):.3g}", f"{_rms(norm[tail:]):.3g}"]
        rows.append(row)
    header = [
        "case",
        "plain: RMS first 90 % [N·m]",
        "plain: RMS last 10 % [N·m]",
        "robust: RMS first 90 % [N·m]",
        "robust: RMS last 10 % [N·m]",
    ]
    text = (
        "The plain solve of eq. (26) has cond B(t) "
        f"{condition_number.min():.0f}–{condition_number.max():.0f} ({markdown_text(shown)}) at "
        "every instant, so the learned basis torques' errors (the Q-filter's rounding of the "
        "Coulomb step where the arm starts and stops, the residue of learning, noise) reach the "
        "composed torque amplified. The difference to the torque ILC learned on the same "
        "target, with both solves:"
    )
    return "\n\n".join(["## Where plain composition fails", text, markdown_table(header, rows)])


def band_coverage_section(conditions: Mapping) -> str:
    """How often the predicted 90 % band held, per condition and case.

    Parameters
    ----------
    conditions : mapping
        ``metrics.json``'s ``conditions``, each with its ``band_coverage``.

    Returns
    -------
    str
        Markdown.
    """
    cases = list(next(iter(conditions.values()))["band_coverage"])
    rows = [
        [markdown_text(name)] + [f"{m['band_coverage'][k]:.3f}" for k in cases]
        for name, m in conditions.items()
    ]
    header = ["condition", *[f"case {markdown_text(k)}" for k in cases]]
    text = (
        "Before a composed torque is run, bmc predicts a band for its error from each basis "
        "torque's estimated error (what the learning law would still correct in its last "
        "trial) and from the leave-one-motion-out residuals. Below, the fraction of samples "
        "where the difference between BMC's torque and the torque ILC learned on the target "
        "lies inside the 90 % band (widened by ILC's own estimated error, since that "
        "reference is learned too)."
    )
    return "\n\n".join(["## Predicted band", text, markdown_table(header, rows)])


def error_tables_section(conditions: Mapping, methods: Sequence[str]) -> str:
    """Velocity and angle RMS errors: a :func:`method_table` per metric and condition.

    Parameters
    ----------
    conditions : mapping
        ``metrics.json``'s ``conditions``.
    methods : sequence of str
        The columns, in order.

    Returns
    -------
    str
        Markdown.
    """
    blocks = []
    for key, label in _ERROR_TABLES:
        blocks.append(f"## {label[0].upper()}{label[1:]}, per condition")
        for name, m in conditions.items():
            blocks += [f"### {markdown_text(name)}", method_table(m["cases"], methods, key)]
    return "\n\n".join(blocks)


def identification_section(conditions: Mapping) -> str:
    """CTM's identified constants (eq. 5) and the robust weight, a row per condition.

    Parameters
    ----------
    conditions : mapping
        ``metrics.json``'s ``conditions``, each with its ``identification`` and
        ``robust_weight``.

    Returns
    -------
    str
        Markdown.
    """
    names = list(next(iter(conditions.values()))["identification"])
    rows = [
        [markdown_text(name)]
        + [f"{m['identification'][k]:.4g}" for k in names]
        + [f"{m['robust_weight']:.3g}"]
        for name, m in conditions.items()
    ]
    header = ["condition", *map(markdown_text, names), "λ [N·m]"]
    return "\n\n".join(
        ["## CTM's identified constants, and the robust weight", markdown_table(header, rows)]
    )


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2)))
