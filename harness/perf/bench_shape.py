"""Benchmark of the shape solver: median wall time of one solve (printed, never asserted).

Cold: a new solver per solve (continuation from the undeformed tube).
Warm: the solver keeps its last solution; each solve moves the end position
(or the load) by a small step, as a dynamic simulation does between calls.
All at rtol = 1e-8 on the Table 3 preset, 20.04 gf, 2 kV.
"""
from __future__ import annotations

import json
import statistics
import time

from tubular_dea import TABLE3, ShapeSolver

from ..common import GF, U_BIAS


def _median(fn, repeat):
    times = []
    for i in range(repeat):
        t0 = time.perf_counter()
        fn(i)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def run(repeat=50, as_json=False, rtol=1e-8):
    p, F, phi = TABLE3, 20.04 * GF, U_BIAS
    x1 = ShapeSolver(p, rtol=rtol).solve_force(F, phi).x1
    res = {}
    res["force_cold_ms"] = 1e3 * _median(lambda i: ShapeSolver(p, rtol=rtol).solve_force(F, phi), max(5, repeat // 5))
    res["displacement_cold_ms"] = 1e3 * _median(
        lambda i: ShapeSolver(p, rtol=rtol).solve_displacement(x1, phi), max(5, repeat // 5))
    s = ShapeSolver(p, rtol=rtol)
    s.solve_force(F, phi)
    res["force_warm_ms"] = 1e3 * _median(lambda i: s.solve_force(F * (1 + 1e-3 * (i % 2)), phi), repeat)
    s = ShapeSolver(p, rtol=rtol)
    s.force(x1, phi)
    # a 1 ms step of a 10 mm/s motion: dx1 = 1e-5 m
    res["displacement_warm_ms"] = 1e3 * _median(lambda i: s.force(x1 + 1e-5 * (i % 2), phi), repeat)
    res["rtol"] = rtol
    if as_json is None:
        return res
    if as_json:
        print(json.dumps(res))
    else:
        print(f"shape solver, Table 3, 20.04 gf, 2 kV, rtol {rtol:g} (median of {repeat}):")
        for k in ("force_cold_ms", "force_warm_ms", "displacement_cold_ms", "displacement_warm_ms"):
            print(f"  {k:24s} {res[k]:8.3f} ms")
    return res
