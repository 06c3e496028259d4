"""The architecture the README promises: the math core imports no plotting and no plant."""

from __future__ import annotations

import subprocess
import sys

CORE = (
    "bmc.primitives",
    "bmc.timescale",
    "bmc.motion",
    "bmc.structure",
    "bmc.compose",
    "bmc.robust",
    "bmc.uncertainty",
    "bmc.filtering",
    "bmc.io",
)


def test_math_core_imports_no_plotting_and_no_plant():
    code = (
        "import sys\n"
        + "".join(f"import {m}\n" for m in CORE)
        + "bad = [m for m in sys.modules if m.startswith(('matplotlib', 'mujoco', 'bmc.plants', "
        "'bmc.report', 'bmc.experiments', 'bmc.ilc'))]\n"
        "print(','.join(bad))\n"
    )
    # A fresh interpreter: this test process has imported everything already.
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", out.stdout
