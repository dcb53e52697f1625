"""
The paper's PID closed around the FMU
=====================================

Section 5's step experiment with the paper's PID of eq 40, closed through the harness's loop
(:func:`harness.loops.closed_loop.run`): at every 1 ms sample the laser reads x1 with 2 um RMS noise, the
controller maps the error in mm to volts added to the 2 kV bias (amplifier limits 0-10 kV, anti-windup),
and the native FMU steps with the command held. The experiment is the scene file
``harness/scenes/paper_step_taps.toml`` (a 0.1 mm step at 0.5 s, a 0.02 N tap on the disk at 3 s),
shortened here from 5 s to 4 s; the plant is eq 34's cylinder, the shape model of the paper's design, as in
``make demo``'s first table.
"""
import warnings

import matplotlib.pyplot as plt
from scipy.signal import BadCoefficients

# python-control's deprecation note (connect(), inside its H-infinity augmentation) and scipy's note on the
# conditioning of the controllers' transfer functions: the library's, not this example's
warnings.filterwarnings("ignore", category=FutureWarning, module=r"control\.")
warnings.filterwarnings("ignore", category=BadCoefficients)

from harness.common import U_BIAS
from harness.control.demo_controllers import design
from harness.fmus.catalog import FMU_PATHS
from harness.fmus.runner import CoSimFMU
from harness.loops.closed_loop import run
from harness.scenes import SCENES_DIR, load

fmu = FMU_PATHS["native"]
params = {"shape_model": "cylinder"}
scene = load(SCENES_DIR / "paper_step_taps.toml").with_changes(duration=4.0)
exp = scene.experiment()

# the demo's controllers, designed on this FMU's own linearization at the 2 kV operating point
make, info = design("cylinder", fmu=fmu)
pid = make(scene["control.speed"])["PID eq40"]

with CoSimFMU(fmu, params, {"u": U_BIAS}) as plant:
    res = run(plant, pid, exp, info["x_op_m"], U_BIAS)

m = res.metrics()
print(f"operating point x1 = {info['x_op_m'] * 1e3:.4f} mm at {U_BIAS:g} V")
print(f"{res.controller}, {exp.name}, {exp.t_end:g} s: status {res.status}, RMS error "
      f"{m['rms_error_m'] * 1e6:.1f} um, RMS effort u - u0 {m['rms_effort_V']:.0f} V")

# %%
# The reference and x1 relative to the operating point, and the amplifier command.
x_op = info["x_op_m"]
fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 4.8))
ax1.plot(res.t, (res.r - x_op) * 1e3, "k--", lw=1, label="reference")
ax1.plot(res.t, (res.y - x_op) * 1e3, lw=1, label="x1 (true)")
ax1.axvline(exp.taps[0], color="0.7", lw=0.8, zorder=0)
ax1.annotate("tap", (exp.taps[0], 0.02), xytext=(4, 0), textcoords="offset points", fontsize=8)
ax1.set_ylabel("x1 - x_op (mm)")
ax1.set_title("PID eq 40 on the native FMU (cylinder), 0.1 mm step + tap")
ax1.legend(fontsize=8, loc="lower right")
ax2.plot(res.t, res.u / 1e3, color="C1", lw=0.8)
ax2.set_ylabel("u (kV)")
ax2.set_xlabel("time (s)")
fig.tight_layout()
