"""Reference trajectories of the exact shape model (issue 16), from the solver before it was made fast.

The fast exact model must stay within 1e-10 m of the trajectory the full
Newton solver gave (shape_rtol 1e-10, 1 ms communication steps) on three
scenes: the 2 kV step, the 0.5 Hz sine 6 +- 5 kV, and the 0.003 Hz closed
loop (the paper's PI to the 2 s specification, sensor noise seed 0).
``tests/data/exact_reference.json`` holds x1 after every step (the loop:
the sensor's samples), written once by

    .venv/bin/python tests/exact_cases.py --write FMU

with FMU the FMI 2.0 co-simulation FMU built from the commit before the
chord solver (the file's ``source`` field). The scenes and their runner are
:mod:`harness.studies.exact_scenes`; ``tests/test_exact_fast.py`` replays them.
"""
from __future__ import annotations

import json
import sys

from pathlib import Path

from harness.studies.exact_scenes import CASES, EXACT, H, run_case  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "exact_reference.json"


def load_reference():
    data = json.loads(DATA.read_text())
    return {k: [float.fromhex(v) for v in vals] for k, vals in data["cases"].items()}


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] != "--write":
        raise SystemExit(__doc__)
    import subprocess

    source = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
    cases = {}
    for name in CASES:
        x, wall = run_case(name, sys.argv[2])
        cases[name] = [v.hex() for v in x]
        print(f"{name}: {len(x)} points, {wall:.1f} s, {wall / len(x) * 1e6:.0f} us a step", flush=True)
    DATA.write_text(json.dumps({"source": source, "step_s": H, "params": EXACT, "cases": cases}, indent=0) + "\n")
