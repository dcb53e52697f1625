"""
Model exchange under fmpy's CVode against co-simulation
=======================================================

The native FMU has both FMI interfaces. In co-simulation it integrates itself (the RC circuit exactly, the
mechanics by an adaptive Dormand-Prince 5(4) method at ``cs_tolerance``); in model exchange it only gives
the derivatives of its states and the host integrates them, here fmpy with SUNDIALS' CVode (BDF). The
same 2 kV step through both interfaces: the two curves are on top of each other, and their difference is
the two integrators' tolerances: a few nanometres, on a step of 0.16 mm.
"""
import time

import matplotlib.pyplot as plt
import numpy as np
from fmpy import simulate_fmu

from harness.fmus.catalog import FMU_PATHS

fmu = str(FMU_PATHS["native"])
# the inputs as fmpy takes them: a structured array, one row per breakpoint (no load beyond the preset's)
u = np.array([(0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (0.1, 2000.0, 0.0), (1.5, 2000.0, 0.0)],
             dtype=[("time", float), ("u", float), ("F_ext", float)])
common = {"input": u, "stop_time": 1.5, "output_interval": 1e-3, "output": ["x1"]}

t0 = time.perf_counter()
cs = simulate_fmu(fmu, fmi_type="CoSimulation", **common)
t_cs = time.perf_counter() - t0
t0 = time.perf_counter()
me = simulate_fmu(fmu, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-8, **common)
t_me = time.perf_counter() - t0

# %%
# Both results are sampled every millisecond; the model exchange run is interpolated onto the
# co-simulation's grid (CVode reports at the output points and at the input's event, t = 0.1 s, too).
x_me = np.interp(cs["time"], me["time"], me["x1"])
diff = x_me - cs["x1"]
print(f"co-simulation {t_cs:.3f} s, model exchange (CVode rtol 1e-8) {t_me:.3f} s wall")
print(f"max |x1_ME - x1_CS| = {np.max(np.abs(diff)):.3g} m")

fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 4.8))
ax1.plot(cs["time"], cs["x1"] * 1e3, lw=2.5, label="co-simulation (the FMU's own integrator)")
ax1.plot(me["time"], me["x1"] * 1e3, "--", color="C1", label="model exchange (fmpy, CVode)")
ax1.set_ylabel("x1 (mm)")
ax1.legend(fontsize=8, loc="lower right")
ax1.set_title("a 2 kV step at t = 0.1 s, native FMU (surrogate shape)")
ax2.plot(cs["time"], diff * 1e9, color="C2")
ax2.set_ylabel("x1, ME - CS (nm)")
ax2.set_xlabel("time (s)")
fig.tight_layout()
