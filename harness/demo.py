"""The main job (``make demo``): build the FMUs, run the experiments, print the summary, write plots."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(quick=False):
    subprocess.run([sys.executable, str(ROOT / "build_fmu.py")], check=True, cwd=ROOT)
    from . import curves

    curves.run("table3", quick=True)
