"""
Designing a controller from the FMU at any voltage
==================================================

``python -m harness design --voltage V`` linearizes the FMU itself at the static equilibrium for u = V
(pulse responses through its co-simulation interface, with get/set FMU state), builds eq 33's plant in
mm/V, synthesizes the mixed-sensitivity H-infinity controller with the weights of eqs 41-42 and reduces it
to second order. Its Python API is :func:`harness.control.design.design`, which returns the record the
command prints and writes. Here at 2 kV (the paper's bias) and at 6 kV, on the native FMU with eq 34's
cylinder: the plant's gain f3 grows with the voltage, and the synthesis follows it.
"""
import warnings

import control as ct
import matplotlib.pyplot as plt
import numpy as np
from scipy.signal import BadCoefficients

# python-control's deprecation note (connect(), inside its H-infinity augmentation) and scipy's note on the
# conditioning of the controllers' transfer functions: the library's, not this example's
warnings.filterwarnings("ignore", category=FutureWarning, module=r"control\.")
warnings.filterwarnings("ignore", category=BadCoefficients)

from harness.control.design import design

records = {V: design(fmu="native", voltage=V, shape_model="cylinder") for V in (2000.0, 6000.0)}

for V, rec in records.items():
    lin, m = rec["linearization"], rec["margins_reduced"]
    gm = "inf" if m["gain_margin"] is None else f"{m['gain_margin']:.3g}"
    print(f"u = {V / 1e3:g} kV: x1 = {rec['x_op_m'] * 1e3:.3f} mm, f1 = {lin['f1']:.5g} 1/s^2, f2 = {lin['f2']:.5g} "
          f"1/s, f3 = {lin['f3']:.5g} m/(s^2 V), plant DC gain {rec['plant_dc_mm_per_V']:.4g} mm/V")
    print(f"   gamma_opt {rec['hinf']['gamma_opt']:.3f}; reduced controller: gain margin {gm}, phase margin "
          f"{m['phase_margin_deg']:.1f} deg at {m['gain_crossover_rad_s']:.3g} rad/s; "
          f"small gain (section 4.2) holds: {rec['small_gain']['robustly_stable']}")

# %%
# The Bode plots of the plant G (eq 33 from the FMU's linearization) and of the loop L = K_r G with the
# reduced controller; the dots mark the gain crossover, where the phase margin is read.
w = np.logspace(-2, 3, 600)
fig, (am, ap) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 5.6))
for k, (V, rec) in enumerate(records.items()):
    G = ct.tf(rec["plant_mm_per_V"]["num"], rec["plant_mm_per_V"]["den"])
    K = ct.tf(rec["hinf_reduced"]["num"], rec["hinf_reduced"]["den"])
    for sys, style, name in ((G, ":", "plant G"), (K * G, "-", "loop K_r G")):
        h = np.array([complex(sys(1j * wk)) for wk in w])
        am.loglog(w, np.abs(h), style, color=f"C{k}", label=f"{name}, {V / 1e3:g} kV")
        ap.semilogx(w, np.degrees(np.unwrap(np.angle(h))), style, color=f"C{k}")
    wc = rec["margins_reduced"]["gain_crossover_rad_s"]
    am.plot(wc, 1.0, "o", color=f"C{k}")
    ap.plot(wc, rec["margins_reduced"]["phase_margin_deg"] - 180.0, "o", color=f"C{k}")
am.axhline(1.0, color="0.6", lw=0.8)
am.set_ylabel("|.| (mm/V, loop: 1)")
am.set_title("harness design on the native FMU (cylinder)")
am.legend(fontsize=7, ncol=2)
ap.axhline(-180.0, color="0.6", lw=0.8)
ap.set_ylabel("phase (deg)")
ap.set_xlabel("frequency (rad/s)")
fig.tight_layout()
