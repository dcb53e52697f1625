"""
Pull-in: the full shape's largest force at each voltage
=======================================================

At a fixed voltage the full shape's force against the end position rises to a largest value, the limit
point, and falls beyond it: a hanging load heavier than that maximum has no equilibrium, and the tube snaps
through (pull-in). The uniform cylinder of eq 34 has no such maximum, which is why the paper's linearization
misses it. Table 3 tube, the exact shape solver (``force_and_gradient`` along the stretch,
``limit_point`` for the maximum); the FMUs answer a step past it with Discard and a message.
"""
import matplotlib.pyplot as plt
import numpy as np

from tubular_dea import TABLE3
from tubular_dea.errors import ConvergenceError, DomainError
from tubular_dea.shape import ShapeSolver
from tubular_dea.springs import CylinderSpring

p = TABLE3
solver = ShapeSolver(p)
cyl = CylinderSpring(p)
fig, ax = plt.subplots(figsize=(6.4, 4.0))
for phi, color in ((10000.0, "C0"), (11500.0, "C1"), (12500.0, "C2")):
    F_max, x_max = solver.limit_point(phi)
    lam = np.linspace(1.02, 0.999 * x_max / p.L, 25)
    F = []
    for s in lam:
        try:
            F.append(solver.force(s * p.L, phi))
        except (DomainError, ConvergenceError):  # slack at this voltage, or the shape near folding
            F.append(np.nan)
    ax.plot(lam, np.array(F) * 1e3, color=color, label=f"{phi / 1e3:.1f} kV, full shape")
    ax.plot(x_max / p.L, F_max * 1e3, "o", color=color)
    ax.plot(lam, [cyl.force(s * p.L, phi) * 1e3 for s in lam], "--", color=color, lw=0.8)
    print(f"{phi / 1e3:.1f} kV: limit point {F_max * 1e3:.2f} mN at x1/L = {x_max / p.L:.4f}")
ax.axhline(p.m * p.g * 1e3, color="0.5", lw=0.8)
ax.annotate("the 20.04 g load", (1.03, p.m * p.g * 1e3), xytext=(0, 4), textcoords="offset points", fontsize=8)
ax.set_xlabel("stretch x1/L")
ax.set_ylabel("F_el (mN)")
ax.set_title("Limit points of the full shape (dots); dashed: eq 34's cylinder")
ax.legend(fontsize=8)
fig.tight_layout()
