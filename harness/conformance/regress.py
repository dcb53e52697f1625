"""Stored trajectories of the co-simulation FMUs: the regression check of the time stepping and the springs.

Every case (:data:`CASES`) drives one FMU through a fixed input and a fixed
sequence of communication steps and records x1, v, phi and F_el after every
step, and how the run ended. Two uses:

* **Across machines** (``make test``, ``tests/test_trajectories.py``):
  each case is replayed and compared with ``tests/data/trajectories.json``
  at the precision its path has on any machine of the project's kind
  (:func:`bound`), so a real change fails there and a CPU's BLAS kernel
  does not.
* **On one machine, to the bit** (``python -m harness regress --bitwise``):
  the first call, or ``--write``, records every case under
  ``out/regress/``; later calls compare with that file bit for bit. Run it
  before and after a refactoring that must not move a single bit.

``python -m harness regress`` (no flag) prints each case's largest
difference from the stored file against its bound;
``--write-reference`` rewrites ``tests/data/trajectories.json`` after a
deliberate change of the numerics (commit it with the size of the change
and an independent check in the message).

Which paths are exact across machines
-------------------------------------
The cylinder and uniaxial springs and the RC circuit are closed forms
evaluated in scalar floating point (IEEE 754 double, glibc's libm) with no
BLAS and no threads: the same bits on every x86-64 machine of this kind.
They are compared to the bit (measured: 0 difference between the machine
that wrote the file and machines on the SkylakeX, Haswell and Sandybridge
kernels of OpenBLAS, one BLAS thread and two).

The exact shape (``exact``) solves the collocation equations through
LAPACK's LU, and the surrogate's table is built at build time by
continuation through the same LU: both move in their last bits with the
BLAS kernel, the thread count and the library's version. Their bound is
:data:`RTOL_BLAS` of each output's largest magnitude over the case (below).
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from ..common import OUT
from ..fmus.catalog import FMU_PATHS, ROOT, ensure_fmus
from ..fmus.runner import CoSimFMU, StepDiscarded

REFERENCE = ROOT / "tests" / "data" / "trajectories.json"
LOCAL = OUT / "regress" / "trajectories.json"
OUTPUTS = ("x1", "v", "phi", "F_el")

#: Shape models whose force comes through LAPACK (the collocation LU, or a table built with it).
BLAS_SHAPES = ("exact", "surrogate")

#: Relative bound of a path through BLAS, of each output's largest magnitude over the case.
#: Why 1e-10: the shape solves stop when the (chord) Newton correction is below
#: collocation.NEWTON_TOL = 1e-12 of the dimensionless fields; when the last bits of the LU
#: move, an iteration can stop one step earlier or later, so two machines' forces can differ by
#: up to about 10 NEWTON_TOL force_scale (the F_TOL of tests/test_exact_fast.py: 2.1e-11 N for
#: Table 3), 1e-10 of the membrane force (0.2 N). x1 and v are held to the same relative bound
#: of their own magnitude. Measured across kernels (docs/physics.md, "The same verdict on every
#: machine"): at most 5e-16 of x1,
#: 8.7e-12 of v and 2.3e-13 of F_el. A real change is far above it: 1e-10 of x1 is 8e-12 m, so a
#: shift of 1e-9 m fails, and so does a changed sub-step sequence (the integrator's error,
#: cs_tolerance 1e-8, is 100 times the bound), a changed Discard (the status) or a changed number
#: of steps.
RTOL_BLAS = 1e-10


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


#: name -> (FMU kind, parameters, drive(t) -> (u, F_ext), communication steps)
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


def run_case(name, fmus, **changes):
    """Outputs after every communication step of one case: {output: [floats]}, plus 'status'.

    ``fmus`` maps "fmi2" and "fmi3" to the Python FMUs; ``changes`` overrides parameters.
    """
    kind, params, drive, steps = CASES[name]
    u0, F0 = drive(0.0)
    out = {o: [] for o in OUTPUTS}
    status = "ok"
    with CoSimFMU(fmus[kind], {**params, **changes}, {"u": u0, "F_ext": F0}) as f:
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


def bound(name, output, stored):
    """The largest difference allowed between a replay of case ``name`` and its stored ``output``.

    0 (to the bit) where the path has no BLAS in it; :data:`RTOL_BLAS` of the
    output's largest magnitude over the case where it has.
    """
    if CASES[name][1]["shape_model"] not in BLAS_SHAPES or output == "phi":  # the RC circuit: closed form
        return 0.0
    return RTOL_BLAS * max(abs(v) for v in stored)


def compare(name, res, ref, bitwise=False):
    """Each way a replay ``res`` of case ``name`` departs from ``ref``: a list of messages (empty: agrees).

    A message names the output, the largest difference, the step where it
    happened (and its time), and the bound.
    """
    problems = []
    if res["status"] != ref["status"]:
        problems.append(f"{name}: ended {res['status']!r}, stored {ref['status']!r}")
    for o in OUTPUTS:
        a, b = res[o], ref[o]
        if len(a) != len(b):
            problems.append(f"{name}: {o} has {len(a)} points, stored {len(b)}")
            continue
        tol = 0.0 if bitwise else bound(name, o, b)
        d = [_diff(x, y, bitwise) for x, y in zip(a, b)]
        k = max(range(len(d)), key=d.__getitem__)
        if d[k] > tol:
            problems.append(f"{name}: {o} differs by {d[k]:.3e} at point {k} (t = {_time(name, k):.6g} s): "
                            f"{a[k]!r} against stored {b[k]!r}; bound {tol:.3e}")
    return problems


def _diff(x, y, bitwise):
    """|x - y|; a NaN on either side is infinitely far (to the bit: unless both are), and so are
    0.0 and -0.0 to the bit."""
    if x != x or y != y:
        return 0.0 if bitwise and x != x and y != y else math.inf
    d = abs(x - y)
    return math.inf if bitwise and d == 0.0 and math.copysign(1, x) != math.copysign(1, y) else d


def _time(name, k):
    return math.fsum(CASES[name][3][:k])


def largest_difference(name, res, ref):
    """{output: (largest difference, bound)} of a replay against the stored case (for the report)."""
    return {o: (max((abs(x - y) for x, y in zip(res[o], ref[o])), default=0.0), bound(name, o, ref[o]))
            for o in OUTPUTS if len(res[o]) == len(ref[o])}


def encode(values):
    return [float(v).hex() for v in values]


def decode(values):
    return [float.fromhex(v) for v in values]


def load(path=REFERENCE):
    """The stored cases: {name: {output: [floats], 'status': str}}."""
    data = json.loads(Path(path).read_text())
    return {name: {**{o: decode(c[o]) for o in OUTPUTS}, "status": c["status"]} for name, c in data.items()}


def record(fmus, path):
    """Run every case and write it (floats in hex, to the bit) to ``path``."""
    data = {}
    for name in CASES:
        res = run_case(name, fmus)
        data[name] = {o: encode(res[o]) for o in OUTPUTS}
        data[name]["status"] = res["status"]
        print(f"{name}: {len(res['x1'])} points, {res['status']}", flush=True)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=0) + "\n")
    return path


def run(bitwise=False, write=False, write_reference=False):
    """The ``python -m harness regress`` command; returns its exit status (1: a case departs)."""
    source = LOCAL if bitwise else REFERENCE
    if not (write_reference or bitwise) and not source.exists():  # installed: the stored file is the tree's
        print(f"regress: {source} is not there: the stored trajectories are the source tree's "
              "(tests/data/); elsewhere use --bitwise, which records this machine's own", file=sys.stderr)
        return 2
    ensure_fmus(quiet=True)
    fmus = {"fmi2": FMU_PATHS["fmi2"], "fmi3": FMU_PATHS["fmi3"]}
    if write_reference:
        print(f"wrote {record(fmus, REFERENCE)}")
        return 0
    if bitwise and (write or not LOCAL.exists()):
        print(f"recorded every case to the bit in {record(fmus, LOCAL)}; run again after your change to compare")
        return 0
    stored = load(source)
    failed = 0
    for name in CASES:
        res = run_case(name, fmus)
        problems = compare(name, res, stored[name], bitwise=bitwise)
        failed += bool(problems)
        if bitwise:
            print(f"{name:<30} {'to the bit' if not problems else 'DIFFERS'}")
        else:
            worst = largest_difference(name, res, stored[name])
            print(f"{name:<30} " + "  ".join(f"{o} {d:.1e}/{b:.1e}" for o, (d, b) in worst.items()))
        for p in problems:
            print("   ", p)
    what = f"to the bit against {LOCAL}" if bitwise else f"within the bounds against {REFERENCE}"
    print(f"{len(CASES) - failed} of {len(CASES)} cases agree {what}")
    return 1 if failed else 0
