"""
The charge circuit against eq 31's RC lag
=========================================

``electrical_model = "charge"`` drives the membrane's charge Q = C_mem phi through the amplifier's series
resistance, dQ/dt = (u - phi)/R_series - phi/R_leak, with the stretch-dependent capacitance; ``rc`` is eq 31's
fitted lag, tau dphi/dt = u - phi. The default R_series makes the two time constants equal at the 2 kV rest
point, so a 2 kV step looks alike; the charge circuit also gives the current the amplifier delivers,
``I_amp``, and with a leakage resistance the membrane settles below u (the divider R_leak/(R_leak + R_series)).
Native FMU, surrogate (the full shape), Table 3.
"""
import matplotlib.pyplot as plt
import numpy as np
from fmpy import simulate_fmu

from harness.fmus.catalog import FMU_PATHS

u = np.array([(0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (0.1, 2000.0, 0.0), (2.0, 2000.0, 0.0)],
             dtype=[("time", float), ("u", float), ("F_ext", float)])
runs = {"rc (eq 31)": {"electrical_model": "rc"}, "charge": {"electrical_model": "charge"},
        "charge, R_leak = 2 R_series": {"electrical_model": "charge", "R_leak": 2 * 6.0781e8}}
fig, axes = plt.subplots(3, 1, sharex=True, figsize=(6.4, 6.0))
for name, start in runs.items():
    r = simulate_fmu(str(FMU_PATHS["native"]), start_values=start, input=u, stop_time=2.0,
                     output=["x1", "phi", "I_amp"])
    print(f"{name}: phi(2 s) = {r['phi'][-1]:.1f} V, x1(2 s) = {r['x1'][-1] * 1e3:.4f} mm")
    axes[0].plot(r["time"], r["phi"], label=name)
    axes[1].plot(r["time"], r["I_amp"] * 1e6)
    axes[2].plot(r["time"], r["x1"] * 1e3)
axes[0].set_ylabel("phi (V)")
axes[0].legend(fontsize=8)
axes[0].set_title("A 2 kV step: eq 31 against the charge circuit (native FMU)")
axes[1].set_ylabel("I_amp (uA)")
axes[2].set_ylabel("x1 (mm)")
axes[2].set_xlabel("time (s)")
fig.tight_layout()
