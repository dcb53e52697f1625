"""Reference trajectories of the co-simulation FMUs, stored to the bit.

A refactoring of the time stepping or of the springs must leave these
trajectories unchanged: ``tests/test_trajectories.py`` replays every case
and compares with ``tests/data/trajectories.json``, written by this script
from the code as it was before the refactoring:

    .venv/bin/python tests/trajectory_cases.py --write

A deliberate change of the numerics rewrites the file in the same commit,
with the size of the change and the reason in the commit message.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for p in (str(ROOT / "fmu_src"), str(ROOT)):
    if p not in sys.path:
        sys.path.insert(0, p)

DATA = Path(__file__).resolve().parent / "data" / "trajectories.json"
OUTPUTS = ("x1", "v", "phi", "F_el")


def _step_2kV(t):
    return (2000.0 if t >= 0.05 else 0.0), 0.0


def _sine_large(t):
    return 6000.0 + 5000.0 * math.sin(2 * math.pi * 0.5 * t), 0.0


def _taps(t):
    u = 2000.0 + 500.0 * math.sin(2 * math.pi * 3.0 * t)
    return u, (0.02 if 0.1 <= t < 0.11 or 0.3 <= t < 0.31 else 0.0)


def _steps(n, h):
    return [h] * n


def _variable_steps():
    # a fixed, irregular sequence of communication steps (1e-5 s ... 0.03 s)
    out, k = [], 1
    while sum(out) < 0.6:
        k = (k * 7919) % 1013
        out.append(1e-5 * (1 + k * 3))
    return out


# name -> (fmu, parameters, drive(t) -> (u, F_ext), communication steps)
CASES = {
    "cylinder_step_fmi2": ("fmi2", {"shape_model": "cylinder"}, _step_2kV, _steps(600, 1e-3)),
    "cylinder_step_fmi3": ("fmi3", {"shape_model": "cylinder"}, _step_2kV, _steps(600, 1e-3)),
    "cylinder_taps_variable_steps": ("fmi2", {"shape_model": "cylinder"}, _taps, _variable_steps()),
    "uniaxial_sine_large": ("fmi2", {"shape_model": "uniaxial"}, _sine_large, _steps(1000, 1e-3)),
    "surrogate_sine_large": ("fmi2", {"shape_model": "surrogate"}, _sine_large, _steps(1000, 1e-3)),
    "surrogate_taps_fmi3": ("fmi3", {"shape_model": "surrogate"}, _taps, _steps(400, 1e-3)),
    "cylinder_ideal_constant": ("fmi2", {"shape_model": "cylinder", "electrical_model": "ideal",
                                         "init_equilibrium": False, "x1_0": 0.0815},
                                lambda t: (3000.0, 0.0), _steps(300, 1e-3)),
    "cylinder_ideal_sine": ("fmi2", {"shape_model": "cylinder", "electrical_model": "ideal"}, _taps,
                            _steps(300, 1e-3)),
    "exact_step": ("fmi2", {"shape_model": "exact"}, _step_2kV, _steps(150, 1e-3)),
    "no_damping_long_steps": ("fmi2", {"shape_model": "cylinder", "c": 0.0}, _step_2kV, _steps(40, 0.02)),
}


def run_case(name, fmus):
    """Outputs after every communication step of one case: {output: [floats]}, plus 'status'."""
    from harness.runner import CoSimFMU, StepDiscarded

    kind, params, drive, steps = CASES[name]
    u0, F0 = drive(0.0)
    out = {o: [] for o in OUTPUTS}
    status = "ok"
    with CoSimFMU(fmus[kind], params, {"u": u0, "F_ext": F0}) as f:
        for o, val in zip(OUTPUTS, f.get(*OUTPUTS)):
            out[o].append(val)
        for h in steps:
            u, F = drive(f.time)
            f.set(u=u, F_ext=F)
            try:
                f.step(h)
            except StepDiscarded as exc:
                status = f"discarded at {exc.time!r}"
                break
            for o, val in zip(OUTPUTS, f.get(*OUTPUTS)):
                out[o].append(val)
    out["status"] = status
    return out


def encode(values):
    return [float(v).hex() for v in values]


def decode(values):
    return [float.fromhex(v) for v in values]


def write(fmus, path=DATA):
    data = {}
    for name in CASES:
        res = run_case(name, fmus)
        data[name] = {o: encode(res[o]) for o in OUTPUTS}
        data[name]["status"] = res["status"]
        print(f"{name}: {len(res['x1'])} points, {res['status']}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=0) + "\n")


if __name__ == "__main__":
    from harness.common import FMU_PATHS, ensure_fmus

    if sys.argv[1:] != ["--write"]:
        raise SystemExit(__doc__)
    ensure_fmus()
    write(FMU_PATHS)
