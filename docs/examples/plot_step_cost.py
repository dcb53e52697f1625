"""
What a step costs: the native and the Python FMUs
=================================================

The cost of one 1 ms co-simulation step (set u, doStep, get x1) through fmpy, measured here when these pages
are built, for the native FMI 2.0 FMU and the Python FMI 2.0 FMU at three shape models' cheapest and the
default, with eq 31's RC circuit and with the charge circuit. The full benchmark, with an empty FMU as the
floor and the figures the README quotes, is ``python -m harness bench``; this is its small cousin, so its
numbers move with the machine's load.
"""
import time

import matplotlib.pyplot as plt
import numpy as np

from harness.fmus.catalog import FMU_PATHS
from harness.fmus.runner import CoSimFMU

N = 400
cases = [("cylinder", "rc"), ("surrogate", "rc"), ("cylinder", "charge"), ("surrogate", "charge")]
cost = {}
for kind in ("native", "fmi2"):
    for shape, circuit in cases:
        with CoSimFMU(FMU_PATHS[kind], {"shape_model": shape, "electrical_model": circuit}, {"u": 2000.0}) as f:
            for k in range(50):  # settle
                f.advance(1e-3, 2000.0, 0.0)
            t0 = time.perf_counter()
            for k in range(N):
                f.advance(1e-3, 2000.0 + 10.0 * (k & 1), 0.0)
            cost[kind, shape, circuit] = (time.perf_counter() - t0) / N * 1e6
        print(f"{kind:6} {shape:9} {circuit:6}: {cost[kind, shape, circuit]:7.1f} us a step")

fig, ax = plt.subplots(figsize=(6.4, 3.6))
x = np.arange(len(cases))
for i, (kind, label) in enumerate((("native", "native FMI 2.0"), ("fmi2", "Python FMI 2.0"))):
    ax.bar(x + 0.4 * i - 0.2, [cost[kind, s, c] for s, c in cases], 0.4, label=label)
ax.set_xticks(x, [f"{s}\n{c}" for s, c in cases])
ax.set_yscale("log")
ax.set_ylabel("us per 1 ms step (fmpy)")
ax.set_title("Cost of a co-simulation step, measured at this build")
ax.legend(fontsize=8)
fig.tight_layout()
