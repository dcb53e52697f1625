"""
The membrane's capacitance against its stretch
==============================================

A dielectric elastomer actuator is a stretchable capacitor. The capacitance of the deformed wall,
C_mem = (2 pi eps/(H R)) * integral of r^2 lambda1^2 dX (:mod:`tubular_dea.capacitance`), is an output of
every FMU for every shape model. For eq 34's uniform cylinder it grows as the stretch squared; the full
shape necks between its disks as it stretches, so at 0 V its capacitance rises about half as fast, and
under voltage it bulges and C_mem depends on phi too. Both tubes (Table 3: L/R = 9.76, Table 1: 3.78), at
0 V and at half the voltage scale H sqrt(mu/eps), as ``python -m harness capacitance`` draws them
(:mod:`harness.studies.capacitance_study`: the physics core's shape models); the exact shape solver, the costly
one, at a few stretches only. The crosses are the native FMU's own ``C_mem`` output at the Table 3 tube's
rest points under its 20.04 g load (0, 2 and 4 kV).
"""
import matplotlib.pyplot as plt
import numpy as np
from tubular_dea.errors import ConvergenceError, DomainError

from harness.fmus.catalog import FMU_PATHS
from harness.fmus.core import core_model
from harness.fmus.runner import CoSimFMU
from harness.studies.capacitance_study import TUBES, VOLTAGE_FRACTION


def c_over_c0(model, p, stretches, phi):
    """(stretch, C/C0) where the membrane is taut at phi, as harness.studies.capacitance_study.curves."""
    spring, c0 = core_model(model, p).spring, p.capacitance_scale  # 2 pi eps R L / H
    out = []
    for lam in stretches:
        try:
            if spring.force(lam * p.L, phi) > 0.0:
                out.append((lam, spring.capacitance(lam * p.L, phi)[0] / c0))
        except (DomainError, ConvergenceError):  # past the limit point
            pass
    return np.array(out).reshape(-1, 2)


# the native FMU's output at its equilibria (the surrogate shape, the default)
p = TUBES["Table 3"]
c0 = p.capacitance_scale  # 2 pi eps R L / H
fmu_points = []
for u in (0.0, 2000.0, 4000.0):
    with CoSimFMU(FMU_PATHS["native"], {"shape_model": "surrogate"}, {"u": u}) as f:
        x1, C = f.get("x1", "C_mem")
    fmu_points.append((x1 / p.L, C / c0))
    print(f"Table 3 at {u / 1e3:g} kV: stretch {x1 / p.L:.4f}, C_mem = {C * 1e12:.2f} pF (C0 = {c0 * 1e12:.1f} pF)")

# %%
# The curves: the physics core's shape models (dense), the exact shape solver (circles; open: under
# voltage), the FMU's rest points (crosses).
styles = {"cylinder": "k--", "uniaxial": "C1-.", "surrogate": "C0-", "exact": "C3o"}
fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True)
for ax, (tube, p) in zip(axes, TUBES.items()):
    for phi, lw in ((0.0, 1.6), (VOLTAGE_FRACTION * p.voltage_scale, 0.9)):
        for model, style in styles.items():
            grid = np.linspace(1.01, 1.6, 7 if model == "exact" else 60)
            pts = c_over_c0(model, p, grid, phi)
            ax.plot(pts[:, 0], pts[:, 1], style, lw=lw, ms=4, mfc="none" if phi else None,
                    label=f"{model}, {phi / 1e3:.1f} kV")
    ax.set_title(f"{tube} tube (L/R = {p.L / p.R:.2f})")
    ax.set_xlabel("stretch x1/L")
    ax.grid(alpha=0.3)
axes[0].set_ylabel("C_mem / C0")
axes[0].plot(*np.transpose(fmu_points), "kx", ms=8, mew=1.5, label="native FMU, rest points")
axes[0].legend(fontsize=6.5, ncol=2)
fig.tight_layout()

