"""The membrane's capacitance C(x1, phi) for every shape model (groundwork of issue 28; no FMU output yet).

A DE actuator is a stretchable capacitor. For the membrane (undeformed radius R, length L, thickness H;
meridional stretch lambda1(X), hoop stretch lambda2 = r/R, thickness stretch lambda3 = 1/(lambda1
lambda2) by incompressibility) the parallel-plate capacitance of the deformed wall (eq 16's field Phi/H
across it, appendix A) is the area element 2 pi r lambda1 dX over the thickness H lambda3:

    dC = eps 2 pi r lambda1 dX / (H / (lambda1 r/R)) = (2 pi eps / (H R)) r^2 lambda1^2 dX,
    C  = (2 pi eps / (H R)) * integral from 0 to L of r(X)^2 lambda1(X)^2 dX.

* Uniform cylinder (r = R, lambda1 = x1/L): C = 2 pi eps R L lambda^2 / H (Table 3 at rest: 446 pF,
  the issue's figure; ``../shared/model-extensions.md``).
* Free uniaxial state (lambda2^2 = rho2, uniform along the tube): C = 2 pi eps R L lambda^2 rho2 / H.
* Full shape (eqs 21-24): the integral over the solved meridian, by the solver's own Clenshaw-Curtis
  weights on the half tube (symmetric about X = L/2): C = (4 pi eps R^2 / H) sum_j w_j rho_j^2 lambda1_j^2,
  rho = r/R, the weights on xi = X/R in [0, L/(2R)].

If the force at fixed voltage derives from the free energy W - C Phi^2 / 2 minimized over the shape,
the envelope theorem gives dF_el/dPhi = -Phi dC/dx1 (the total derivative along the equilibrium
shapes); ``tests/test_capacitance.py`` checks it for each shape model, an independent test of eqs 18-24's
electrostatics against this capacitance.
"""
from __future__ import annotations

import math

from .chebyshev import grid
from .params import Parameters
from .shape import ShapeSolver


def cylinder(params: Parameters, x1: float) -> float:
    """C of the uniform cylinder, F: 2 pi eps R L lambda^2 / H, lambda = x1/L."""
    lam = x1 / params.L
    return 2.0 * math.pi * params.eps * params.R * params.L * lam * lam / params.H


def uniaxial(params: Parameters, x1: float, phi: float) -> float:
    """C of the free uniaxial state, F: 2 pi eps R L lambda^2 rho2 / H, rho2 = [lambda^2 (1 - e lambda^2)]^-1/2
    (:class:`tubular_dea.springs.UniaxialSpring`); ValueError where that state does not exist."""
    lam = x1 / params.L
    a = 1.0 - params.e(phi) * lam * lam
    if a <= 0.0:
        raise ValueError(f"x1/L = {lam:.6g} at phi = {phi:.6g} V: no free uniaxial state (1 - e lambda^2 <= 0)")
    rho2 = 1.0 / math.sqrt(lam * lam * a)
    return 2.0 * math.pi * params.eps * params.R * params.L * lam * lam * rho2 / params.H


def exact(params: Parameters, x1: float, phi: float, solver: ShapeSolver | None = None) -> float:
    """C of the full shape at (x1, phi), F: the solved meridian's integral (module docstring)."""
    solver = solver or ShapeSolver(params)
    sol = solver.solve_displacement(x1, phi)
    n = sol.n
    _, _, w = grid(n, 0.5 * params.L / params.R)
    rho = sol.r[: n + 1] / params.R
    lam = sol.lambda1[: n + 1]
    return 4.0 * math.pi * params.eps * params.R ** 2 / params.H * float((w * rho * rho * lam * lam).sum())
