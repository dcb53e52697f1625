"""
A 2 kV step through the native FMU with fmpy
============================================

The native FMI 2.0 FMU needs nothing installed; fmpy simulates it with the amplifier command ``u`` as an
input. The tube hangs at rest at 0 V under the Table 3 load (20.04 g) and elongates when the voltage is
applied, with the lag of eq 31's RC circuit and the damped oscillation of eq 30.
"""
import matplotlib.pyplot as plt
import numpy as np
from fmpy import simulate_fmu

from harness.fmus.catalog import FMU_PATHS

# the inputs: u (V) and the external force F_ext (N, none here), one row per breakpoint
u = np.array([(0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (0.1, 2000.0, 0.0), (2.0, 2000.0, 0.0)],
             dtype=[("time", float), ("u", float), ("F_ext", float)])
r = simulate_fmu(str(FMU_PATHS["native"]), input=u, stop_time=2.0, output=["x1", "phi"])

fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(6, 4))
ax1.plot(r["time"], r["x1"] * 1e3)
ax1.set_ylabel("x1 (mm)")
ax2.plot(r["time"], r["phi"], color="C1")
ax2.set_ylabel("phi (V)")
ax2.set_xlabel("time (s)")
fig.tight_layout()
