"""
Self-sensing: the paper's loop closed on the capacitance
========================================================

The membrane is its own position sensor: its capacitance ``C_mem`` (an FMU output) rises as it stretches.
:mod:`harness.sensing` closes the paper's loops on it instead of the laser: a capacitance sensor (a new
estimate every 2 ms with 0.2 pF RMS noise, the order of magnitude of published self-sensing drives, and the
membrane voltage phi), and an estimator that turns it into the position the controller sees: the **static
inverse** x1(C, phi) tabulated from the FMU's equilibria, or a **Kalman filter** on the FMU's own
linearization. Here the paper's PID (eq 40) on section 5's step with a tap (the scene
``paper_step_taps.toml``, shortened to 4 s), on the cylinder through the native FMU, three times: on the
laser (2 um RMS), on the static inverse, on the Kalman filter; every run's error is the true x1's.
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
from harness.sensing import CapacitanceSensor, build

fmu = FMU_PATHS["native"]
params = {"shape_model": "cylinder"}
ts = 1e-3
scene = load(SCENES_DIR / "paper_step_taps.toml").with_changes(duration=4.0)
exp = scene.experiment()
make, info = design("cylinder", fmu=fmu)
x_op = info["x_op_m"]

sensor = CapacitanceSensor()  # 0.2 pF RMS at 500 Hz
sensors = {"laser": None,
           "static inverse": build(fmu, params, U_BIAS, ts, "static", sensor),
           "Kalman filter": build(fmu, params, U_BIAS, ts, "kalman", sensor)}
runs = {}
for name, s in sensors.items():
    pid = make(scene["control.speed"])["PID eq40"]
    with CoSimFMU(fmu, params, {"u": U_BIAS}) as plant:
        runs[name] = res = run(plant, pid, exp, x_op, U_BIAS, ts=ts, sensor=s)
    m = res.metrics()
    print(f"{name:15s} ({res.sensor}): tracking RMS error {m['rms_error_m'] * 1e6:6.2f} um, the position the "
          f"controller saw off by {m['estimate_rms_error_m'] * 1e6:6.2f} um RMS")

# %%
# Top: what the controller saw, the static inverse's estimate (one capacitance estimate is worth about
# 17 um of position) and the Kalman filter's, against the true x1 of the Kalman loop. Bottom: the true x1 of
# the loop closed on the laser and of the loop closed on the capacitance (Kalman), nearly the same.
k = runs["Kalman filter"]
st = runs["static inverse"]
la = runs["laser"]
fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 5.2))
ax1.plot(st.t, (st.y_est - x_op) * 1e3, color="0.75", lw=0.5, label="estimate: static inverse")
ax1.plot(k.t, (k.y_est - x_op) * 1e3, color="C1", lw=0.8, label="estimate: Kalman filter")
ax1.plot(k.t, (k.y - x_op) * 1e3, color="C0", lw=1.2, label="true x1 (Kalman loop)")
ax1.set_ylabel("x1 - x_op (mm)")
ax1.set_title("PID eq 40 on the capacitance, native FMU (cylinder), step + tap")
ax1.legend(fontsize=7, loc="lower right")
ax2.plot(la.t, (la.r - x_op) * 1e3, "k--", lw=1, label="reference")
ax2.plot(la.t, (la.y - x_op) * 1e3, color="C2", lw=1, label="loop on the laser")
ax2.plot(k.t, (k.y - x_op) * 1e3, color="C0", lw=1, ls=(0, (4, 2)), label="loop on the capacitance (Kalman)")
ax2.set_ylabel("x1 - x_op (mm)")
ax2.set_xlabel("time (s)")
ax2.legend(fontsize=7, loc="lower right")
fig.tight_layout()
