"""The exact shape model's speed scenes (issue 16): a 2 kV step, the 0.5 Hz sine 6 +- 5 kV, the 0.003 Hz loop.

All at 1 ms communication steps through a co-simulation FMU with
``shape_model = "exact"`` at shape_rtol 1e-10; the loop is the paper's
0.003 Hz sine with the PI tuned to the 2 s specification (sensor noise
seed 0). ``python -m harness bench`` times them (``exact_*`` keys) and
``tests/test_exact_fast.py`` compares their trajectories with the ones the
Newton solver gave before (``tests/exact_cases.py``).
"""
from __future__ import annotations

import math
import time

from ..common import U_BIAS
from ..control.demo_controllers import design
from ..fmus.runner import CoSimFMU
from ..loops.closed_loop import run as close_loop
from ..scenes import SCENES_DIR, load

H = 1e-3
EXACT = {"shape_model": "exact", "shape_rtol": 1e-10}


def _step(t):
    return U_BIAS if t >= 0.1 else 0.0


def _sine(t):
    return 6000.0 + 5000.0 * math.sin(2.0 * math.pi * 0.5 * t)


#: name -> (drive(t) or "loop", duration s)
CASES = {"step_2kV": (_step, 1.0), "sine_0.5Hz": (_sine, 2.0), "loop_0.003Hz": ("loop", 20.0)}


def run_case(name, fmu_path, duration=None):
    """x1 (m) after every 1 ms step of a case (for the loop: the samples the controller saw), and the wall time."""
    drive, full = CASES[name]
    duration = full if duration is None else min(duration, full)
    n = int(round(duration / H))
    if drive == "loop":
        exp = load(SCENES_DIR / "paper_sine_0.003Hz.toml").with_changes(duration=duration).experiment()
        make, info = design("cylinder")
        with CoSimFMU(fmu_path, EXACT, {"u": U_BIAS}) as f:
            t0 = time.perf_counter()
            r = close_loop(f, make("slow")["PI spec FMU"], exp, info["x_op_m"], U_BIAS)
            wall = time.perf_counter() - t0
        return [float(v) for v in r.y], wall
    out = []
    with CoSimFMU(fmu_path, EXACT, {"u": drive(0.0)}) as f:
        advance = f.advance
        t0 = time.perf_counter()
        for k in range(n):
            out.append(advance(H, drive(k * H), 0.0))
        wall = time.perf_counter() - t0
    return out, wall
