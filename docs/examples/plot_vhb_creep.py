"""
Viscoelastic creep: the VHB 4910 preset
=======================================

Up to three Maxwell branches (Wang et al. 2016) add the creep of a real acrylic membrane to every FMU.
:data:`tubular_dea.viscoelastic.VHB_4910` is Wang et al.'s VHB 4910 (G_eq = 15.36 kPa, branches of 26.06,
26.53 and 10.83 kPa relaxing in 0.61, 6.56 and 61.25 s); :func:`tubular_dea.viscoelastic.material_parameters`
turns it into the FMU's start values (``mu`` and ``visco_G1..3``, ``visco_tau1..3``). The Table 3 tube hangs
relaxed at 0 V under its 20.04 g load; at t = 1 s the amplifier steps to 2 kV. Within the first second the disk
follows the voltage (eq 31's RC lag) with the membrane nearly as stiff as its unrelaxed modulus, then creeps
towards the relaxed equilibrium, the branches' force F_visc rising with the step and decaying as they relax. 60 s simulated through the native FMU.
"""
import matplotlib.pyplot as plt
import numpy as np
from fmpy import simulate_fmu
from tubular_dea.viscoelastic import VHB_4910, material_parameters

from harness.fmus.catalog import FMU_PATHS

start = material_parameters(VHB_4910)
print({k: round(v, 4) for k, v in start.items()})
u = np.array([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 2000.0, 0.0), (60.0, 2000.0, 0.0)],
             dtype=[("time", float), ("u", float), ("F_ext", float)])
r = simulate_fmu(str(FMU_PATHS["native"]), start_values=start, input=u, stop_time=60.0, output_interval=0.01,
                 output=["x1", "F_el", "F_visc"])
for t in (0.99, 2.0, 31.0, 60.0):
    i = np.searchsorted(r["time"], t)
    print(f"t = {r['time'][i]:5.2f} s: x1 = {r['x1'][i] * 1e3:.3f} mm, F_visc = {r['F_visc'][i] * 1e3:+.3f} mN")

# %%
# The creep (top, log time after the step) and the branches' force (bottom). Relaxed, the tube rests at
# 95.79 mm; 60 s is within the slowest branch's 61 s, so the last third of a millimetre is still to come.
after = r["time"] > 1.0
fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 4.8))
ax1.semilogx(r["time"][after] - 1.0, r["x1"][after] * 1e3)
ax1.axhline(95.79, color="0.6", ls="--", lw=0.8)
ax1.annotate("relaxed equilibrium", (0.01, 95.79), xytext=(0, -10), textcoords="offset points", fontsize=8)
ax1.set_ylabel("x1 (mm)")
ax1.set_title("VHB 4910 preset, Table 3 tube, 2 kV step, native FMU")
ax2.semilogx(r["time"][after] - 1.0, r["F_visc"][after] * 1e3, color="C1")
ax2.set_ylabel("F_visc (mN)")
ax2.set_xlabel("time after the step (s)")
fig.tight_layout()
