"""The table of the bad-input suite (cli/test_bad_input.py): every file a command reads, edited.

A case is ``(id, command, edits, code, message)``:

- ``command`` is the argument list with the workspace's names (``basis/basis.toml``,
  ``case1.toml``, ``spec.toml``, ``envelope.toml``, ``out.csv``, ``outdir``);
- ``edits`` maps a workspace file to a function of its text (or to ``bytes``, or to one of
  the special values below) applied before the run;
- ``code`` is the expected exit status and ``message`` a piece of the first line on stderr
  (errors) or stdout (exit 0 and 1), checked as a substring.
"""

from __future__ import annotations

import re
import tomllib

import tomli_w

__all__ = ["CASES", "DELETE", "FIFO", "FOLDER", "LINK_TO_CASE1"]

#: Special edits: remove the file, make it a FIFO, a folder, or a link to case1.toml.
DELETE, FIFO, FOLDER, LINK_TO_CASE1 = "<delete>", "<fifo>", "<folder>", "<link>"

COMPOSE = ["compose", "--basis", "basis/basis.toml", "--target", "case1.toml", "--out", "out.csv"]
CHECK = ["check", "--basis", "basis/basis.toml", "--target", "case1.toml"]
INIT = ["ilc", "init", "spec.toml", "--state", "outdir", "--motion", "a"]
LEARN = ["learn", "spec.toml", "--out", "outdir", "--trials", "1"]
DESIGN = ["design", "envelope.toml", "--out", "out.toml"]


def sub(pattern: str, replacement: str, count: int = 1):
    """An edit: the first ``count`` matches of ``pattern`` replaced (the edit must match)."""

    def edit(text: str) -> str:
        new, n = re.subn(pattern, replacement, text, count=count, flags=re.M)
        if n == 0:
            raise AssertionError(f"edit {pattern!r} matches nothing")
        return new

    return edit


def doc(change):
    """An edit of a TOML file through its parsed document: ``change(doc)`` edits it in place."""

    def edit(text: str) -> str:
        parsed = tomllib.loads(text)
        change(parsed)
        return tomli_w.dumps(parsed)

    return edit


def setting(*keys_value):
    """A :func:`doc` edit setting ``doc[k1][k2]... = value`` (a ``None`` value deletes the key).

    An integer key indexes a list (``"motion", 0, "scales"``).
    """
    *keys, value = keys_value

    def change(parsed):
        node = parsed
        for key in keys[:-1]:
            node = node[key]
        if value is None:
            del node[keys[-1]]
        else:
            node[keys[-1]] = value

    return doc(change)


def append(extra: str):
    """An edit: ``extra`` added at the end."""
    return lambda text: text + extra


def csv_cell(row: int, column: int, value: str):
    """An edit of a CSV: the field at ``row`` (0 = header) and ``column`` set to ``value``."""

    def edit(text: str) -> str:
        lines = text.split("\n")
        fields = lines[row].split(",")
        fields[column] = value
        lines[row] = ",".join(fields)
        return "\n".join(lines)

    return edit


def every_nth_row(n: int):
    """An edit of a CSV: keep the header and every ``n``-th data row (a slower record)."""

    def edit(text: str) -> str:
        lines = [x for x in text.split("\n") if x]
        return "\n".join([lines[0], *lines[1::n]]) + "\n"

    return edit


DEEP = "x = " + "[" * 5000 + "]" * 5000 + "\n"
GARBAGE = bytes(range(256)) * 4
BOM = b"\xef\xbb\xbf"


# Edits of a target TOML, for compose and check alike: (id, edit, message).
def _three_joints(parsed):
    parsed["scales"] = [*parsed["scales"], 0.5]
    parsed["start_deg"] = [*parsed["start_deg"], 10.0]


_TARGET = [
    ("missing scales", setting("scales", None), "missing key 'scales'"),
    ("of three joints", doc(_three_joints), "case1.toml: target: has 3 joints, the basis set 2"),
    ("scales too short", setting("scales", [0.8]), "scales"),
    ("scales as strings", setting("scales", ["a", "b"]), "scales"),
    ("scale nan", setting("scales", [float("nan"), 1.2]), "scales"),
    ("scale inf", setting("scales", [float("inf"), 1.2]), "scales"),
    ("scale 1e300", setting("scales", [1e300, 1.2]), "not finite"),
    ("missing start", setting("start_deg", None), "missing key 'start_deg'"),
    ("start too long", setting("start_deg", [1.0, 2.0, 3.0]), "start_deg"),
    ("start nan", setting("start_deg", [float("nan"), 10.0]), "start_deg"),
    ("missing time scale", setting("time_scale", None), "missing key 'time_scale'"),
    ("time scale unknown kind", setting("time_scale", "kind", "cubic"), "kind"),
    ("coefficients empty", setting("time_scale", "coefficients", []), "coefficients"),
    (
        "time scale not increasing",
        setting("time_scale", "coefficients", [0.0, 1.0, -2.0]),
        "time_scale",
    ),
    ("time scale offset", setting("time_scale", "coefficients", [0.5, 1.0]), "time_scale"),
    ("linear rate zero", setting("time_scale", {"kind": "linear", "rate": 0.0}), "rate"),
    ("linear rate negative", setting("time_scale", {"kind": "linear", "rate": -1.0}), "rate"),
    ("linear rate 1e-4", setting("time_scale", {"kind": "linear", "rate": 1e-4}), "samples"),
    ("unknown key", append("colour = 3\n"), "colour"),
    ("name not a string", setting("name", 3), "name"),
    ("duplicate key", append("name = 'again'\n"), "case1.toml"),
    ("invalid syntax", append("scales = [0.8, \n"), "case1.toml"),
    ("deep nesting", append(DEEP), "case1.toml"),
    ("empty file", lambda text: "", "missing key"),
    ("binary garbage", GARBAGE, "case1.toml"),
    ("missing", DELETE, "case1.toml"),
    ("a folder", FOLDER, "case1.toml"),
    ("a fifo", FIFO, "case1.toml"),
    ("degrees typed as scales", setting("scales", [36.8, 55.2]), None),
]

# Edits of the basis manifest.
_MANIFEST = [
    ("missing primitive", setting("primitive", None), "primitive"),
    ("primitive unknown kind", setting("primitive", "kind", "cubic"), "kind"),
    ("amplitude zero", setting("primitive", "amplitude_deg", 0.0), "amplitude"),
    ("amplitude nan", setting("primitive", "amplitude_deg", float("nan")), "amplitude_deg"),
    ("duration negative", setting("primitive", "duration_s", -2.0), "duration"),
    ("duration string", setting("primitive", "duration_s", "2"), "duration_s"),
    ("no motions", setting("motion", None), "motion"),
    ("data missing key", setting("motion", 0, "data", None), "data"),
    ("data nonexistent", setting("motion", 0, "data", "nowhere.csv"), "nowhere.csv"),
    ("data empty string", setting("motion", 0, "data", ""), "expected a CSV file"),
    ("data a folder", setting("motion", 0, "data", "."), "expected a CSV file"),
    ("data outside content", setting("motion", 0, "data", "/etc/passwd"), "/etc/passwd"),
    ("names repeat", setting("motion", 1, "name", "a"), "unique"),
    ("motion scales short", setting("motion", 0, "scales", [1.0]), "scales"),
    ("motion rate zero", setting("motion", 0, "time_scale", "rate", 0.0), "rate"),
    ("structure unknown", setting("structure", {"kind": "magic"}), "structure.kind"),
    (
        "friction columns on a minimal basis",
        setting("structure", {"kind": "paper_two_link", "friction_columns": True}),
        "add basis motions",
    ),
    ("tau_error negative", setting("motion", 0, "tau_error_Nm", [-1.0, 1.0]), "tau_error"),
    ("hold rate zero", setting("hold_rate_Hz", 0.0), "hold_rate_Hz"),
    ("unknown top key", setting("colour", 1), "colour"),
    ("deep nesting", append(DEEP), "basis.toml"),
    ("binary garbage", GARBAGE, "basis.toml"),
    ("missing", DELETE, "basis.toml"),
    ("a fifo", FIFO, "basis.toml"),
]

# Edits of basis motion a's CSV.
_CSV = [
    ("missing column", sub(r"^t_s,", "time,"), "missing column 't_s'"),
    ("not a number", csv_cell(5, 3, "abc"), "expected a number"),
    ("nan", csv_cell(5, 3, "nan"), "finite"),
    ("inf", csv_cell(5, 3, "inf"), "finite"),
    ("torque 1e300", csv_cell(5, 3, "1e300"), "tau1_Nm"),
    ("times repeat", csv_cell(5, 0, "0.003"), "t_s"),
    ("times short of the end", lambda text: "\n".join(text.split("\n")[:1000]) + "\n", "t_s"),
    ("sampled at 10 Hz", every_nth_row(100), "Hz"),
    ("extra field", csv_cell(5, 4, "1.0,2.0"), "fields"),
    ("header only", lambda text: text.split("\n")[0] + "\n", "no data rows"),
    ("empty", lambda text: "", "empty file"),
    ("degrees as radians", csv_cell(500, 1, "-40.0"), "q1_rad"),
    ("binary garbage", GARBAGE, "a.csv"),
    ("a fifo", FIFO, "a.csv"),
    ("a folder", FOLDER, "a.csv"),
]

# Valid oddities: accepted by both commands.
_ACCEPTED = [
    ("csv with BOM", {"basis/a.csv": lambda text: BOM + text.encode()}),
    ("csv with CRLF", {"basis/a.csv": lambda text: text.replace("\n", "\r\n")}),
    ("csv with an extra column", {"basis/a.csv": lambda text: _extra_column(text)}),
    ("target with BOM", {"case1.toml": lambda text: BOM + text.encode()}),
    ("target with CRLF", {"case1.toml": lambda text: text.replace("\n", "\r\n")}),
    ("target as a link", {"case1.toml": LINK_TO_CASE1}),
    ("target with comments", {"case1.toml": lambda text: "# a comment\n" + text}),
    ("target that does not move", {"case1.toml": setting("scales", [0.0, 0.0])}),
    ("names that differ in case", {"basis/basis.toml": setting("motion", 1, "name", "A")}),
]


def _extra_column(text: str) -> str:
    lines = text.rstrip("\n").split("\n")
    return "\n".join([lines[0] + ",note", *(x + ",1" for x in lines[1:])]) + "\n"


# Command-line flags: (id, command, code, message).
_FLAGS = [
    ("compose rate zero", [*COMPOSE, "--rate", "0"], 2, "--rate"),
    ("compose rate negative", [*COMPOSE, "--rate", "-5"], 2, "--rate"),
    ("compose rate nan", [*COMPOSE, "--rate", "nan"], 2, "--rate"),
    ("compose rate text", [*COMPOSE, "--rate", "fast"], 2, "--rate"),
    ("compose rate 1e-9", [*COMPOSE, "--rate", "1e-9"], 2, "samples"),
    (
        "compose rate 1e7",
        [*COMPOSE, "--rate", "1e7"],
        2,
        "--rate: expected a number in (0, 100000] Hz",
    ),
    ("compose out is the target", [*COMPOSE[:-1], "case1.toml"], 2, "is an input"),
    ("compose out is the manifest", [*COMPOSE[:-1], "basis/basis.toml"], 2, "is an input"),
    ("compose out is a basis csv", [*COMPOSE[:-1], "basis/a.csv"], 2, "is an input"),
    ("compose out is a folder", [*COMPOSE[:-1], "basis"], 2, "folder"),
    ("compose unknown solver", [*COMPOSE, "--solver", "magic"], 2, "--solver"),
    ("compose no target", COMPOSE[:3] + COMPOSE[5:], 2, "--target"),
    ("compose unknown flag", [*COMPOSE, "--colour"], 2, "--colour"),
    ("check unknown solver", [*CHECK, "--solver", "magic"], 2, "--solver"),
    ("check no basis", ["check"], 2, "--basis"),
    ("demo unknown condition", ["demo", "--conditions", "hot"], 2, "hot"),
    ("demo empty conditions", ["demo", "--conditions", ""], 2, "conditions"),
    ("demo mujoco without plant", ["demo", "--conditions", "mujoco"], 2, "--plant mujoco"),
    ("demo trials zero", ["demo", "--trials", "0"], 2, "--trials"),
    ("demo trials text", ["demo", "--trials", "many"], 2, "--trials"),
    ("demo seed negative", ["demo", "--seed", "-1"], 2, "--seed"),
    ("demo model without mujoco", ["demo", "--model", "arm.xml"], 2, "--model"),
    ("learn trials negative", [*LEARN[:-1], "-1"], 2, "--trials"),
    ("learn unknown plant", [*LEARN, "--plant", "steam"], 2, "--plant"),
    ("learn unknown condition", [*LEARN, "--plant-condition", "hot"], 2, "--plant-condition"),
    ("learn spec missing", ["learn", "nowhere.toml", "--out", "outdir"], 2, "nowhere.toml"),
    ("design envelope missing", ["design", "nowhere.toml", "--out", "out.toml"], 2, "nowhere"),
    ("ilc init spec missing", ["ilc", "init", "nowhere.toml", "--state", "outdir"], 2, "nowhere"),
    ("ilc init unknown motion", [*INIT[:-1], "z"], 2, "z"),
    (
        "ilc step state missing",
        ["ilc", "step", "--state", "nostate", "--log", "x.csv"],
        2,
        "nostate",
    ),
    ("bench unknown flag", ["bench", "--colour"], 2, "--colour"),
    ("no command", [], 2, "command"),
    ("unknown command", ["fly"], 2, "fly"),
]

# Edits of the learning spec, for ilc init and learn.
_SPEC = [
    ("missing controller", setting("controller", None), "controller"),
    ("kv short", setting("controller", "kv", [1.4]), "kv"),
    ("kp negative", setting("controller", "kp", [-23.0, 2.9]), "kp"),
    ("rate zero", setting("controller", "rate_Hz", 0.0), "rate"),
    (
        "torque limit nan",
        setting("controller", "torque_limit_Nm", [float("nan"), 20.0]),
        "torque_limit",
    ),
    ("law unknown", setting("law", "kind", "magic"), "kind"),
    ("cutoff negative", setting("law", "cutoff_Hz", -20.0), "cutoff"),
    ("filter order fractional", setting("law", "filter_order", 4.5), "filter_order"),
    ("max trials zero", setting("learning", "max_trials", 0), "max_trials"),
    ("gain nan", setting("learning", "gain", float("nan")), "gain"),
    ("unknown key", setting("learning", "colour", 1), "colour"),
    ("motion start short", setting("motion", 0, "start_deg", [1.0]), "start_deg"),
    ("no motions", setting("motion", None), "motion"),
    ("deep nesting", append(DEEP), "spec.toml"),
    ("binary garbage", GARBAGE, "spec.toml"),
]

# Edits of the design envelope.
_ENVELOPE = [
    ("scale bounds crossed", setting("bounds", "scale_min", [2.0, 2.0]), "scale"),
    ("too few motions", setting("design", "n_motions", 2), "n_motions"),
    ("rate bounds crossed", setting("bounds", "rate_min", 3.0), "rate"),
    ("population zero", setting("design", "population", 0), "population"),
    ("no targets", doc(lambda d: (d.pop("target"), d.pop("target_range"))), "target"),
    ("unknown key", setting("design", "colour", 1), "colour"),
    ("seed negative", setting("design", "seed", -1), "seed"),
    ("binary garbage", GARBAGE, "envelope.toml"),
    ("missing", DELETE, "envelope.toml"),
    ("a fifo", FIFO, "envelope.toml"),
]


def _cases():
    cases = []
    for name, edit, message in _TARGET:
        for command in (COMPOSE, CHECK):
            code, text = 2, message
            if name == "degrees typed as scales":  # composable, far outside: check flags it
                code, text = (0, "out.csv") if command is COMPOSE else (1, None)
            elif (
                name in ("scale 1e300", "linear rate 1e-4", "of three joints") and command is CHECK
            ):
                code, text = 1, None  # check: "not composable", exit 1
            cases.append(
                (f"{command[0]}: target {name}", command, {"case1.toml": edit}, code, text)
            )
    for name, edit, message in _MANIFEST:
        for command in (COMPOSE, CHECK):
            edits = {"basis/basis.toml": edit}
            cases.append((f"{command[0]}: manifest {name}", command, edits, 2, message))
    for name, edit, message in _CSV:
        for command in (COMPOSE, CHECK):
            edits = {"basis/a.csv": edit}
            cases.append((f"{command[0]}: csv {name}", command, edits, 2, message))
    for name, edits in _ACCEPTED:
        for command in (COMPOSE, CHECK):
            code = 0
            cases.append((f"{command[0]}: accepts {name}", command, edits, code, None))
    for name, command, code, message in _FLAGS:
        cases.append((f"flag: {name}", command, {}, code, message))
    for name, edit, message in _SPEC:
        for command in (INIT, LEARN):
            edits = {"spec.toml": edit}
            cases.append((f"{command[0]}: spec {name}", command, edits, 2, message))
    for name, edit, message in _ENVELOPE:
        cases.append((f"design: envelope {name}", DESIGN, {"envelope.toml": edit}, 2, message))
    return cases


#: Every case of the suite.
CASES = _cases()
