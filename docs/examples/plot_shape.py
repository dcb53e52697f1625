"""
The full shape: the meridian under voltage (eqs 21-24)
======================================================

The tube's shape is a two-point boundary value problem (eqs 21-23, r(0) = r(L) = R) with the stretch from
the positive root of eq 24's quartic at every point. :class:`tubular_dea.shape.ShapeSolver` solves it by
Chebyshev collocation; here the Table 3 tube under its 20.04 g load at 0, 6 and 10 kV (the force-controlled
problem, ``solve_force``): the radius r(X) necks between the disks at 0 V and bulges as the voltage grows,
with boundary layers at the disks; the meridional stretch lambda1(X) is largest where the tube is thinnest.
"""
import matplotlib.pyplot as plt

from tubular_dea import TABLE3
from tubular_dea.shape import ShapeSolver

p = TABLE3
solver = ShapeSolver(p)
fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 4.8))
for phi in (0.0, 6000.0, 10000.0):
    sol = solver.solve_force(p.m * p.g, phi)
    label = f"{phi / 1e3:.0f} kV: x1/L = {sol.stretch:.4f}, r_min = {sol.r_min * 1e3:.3f} mm"
    print(label)
    ax1.plot(sol.X / p.L, sol.r / p.R, label=label)
    ax2.plot(sol.X / p.L, sol.lambda1)
ax1.set_ylabel("r / R")
ax1.legend(fontsize=8)
ax1.set_title("Table 3 tube, 20.04 g, the full shape (eqs 21-24)")
ax2.set_ylabel("lambda1")
ax2.set_xlabel("X / L (undeformed position along the tube)")
fig.tight_layout()
