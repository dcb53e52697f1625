"""The membrane's capacitance C(x1, phi) for every shape model (issue 28), with dC/dx1 and dC/dphi.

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
  rho = r/R, the weights on xi = X/R in [0, L/(2R)]. Its derivatives come from the solve's own
  sensitivities d(rho, lambda1)/d(zeta, e) (the implicit function theorem on the collocation system,
  :mod:`tubular_dea.collocation`): dC/dzeta = (4 pi eps R^2/H) sum_j w_j 2 rho_j lambda1_j
  (lambda1_j drho_j + rho_j dlambda1_j), zeta = x1/(2R), and the same in e = eps phi^2/(mu H^2).

If the force at fixed voltage derives from the free energy W - C Phi^2 / 2 minimized over the shape,
the envelope theorem gives dF_el/dPhi = -Phi dC/dx1 (the total derivative along the equilibrium
shapes); ``tests/test_capacitance.py`` checks it for each shape model, an independent test of eqs 18-24's
electrostatics against this capacitance.
"""
from __future__ import annotations

import math

from .chebyshev import grid
from .generated import lumped as K
from .params import Parameters
from .shape import ShapeSolver


def cylinder(params: Parameters, x1: float) -> float:
    """C of the uniform cylinder, F: 2 pi eps R L lambda^2 / H, lambda = x1/L."""
    return cylinder_and_gradient(params, x1)[0]


def uniaxial(params: Parameters, x1: float, phi: float) -> float:
    """C of the free uniaxial state, F: 2 pi eps R L lambda^2 rho2 / H, rho2 = [lambda^2 (1 - e lambda^2)]^-1/2
    (:class:`tubular_dea.springs.UniaxialSpring`); ValueError where that state does not exist."""
    return uniaxial_and_gradient(params, x1, phi)[0]


def cylinder_and_gradient(params: Parameters, x1: float, phi: float = 0.0):
    """(C, dC/dx1, dC/dphi) of the uniform cylinder, F, F/m, F/V: C = K lambda^2, K = 2 pi eps R L/H
    (the generated kernel, :mod:`tubular_dea.generated.lumped`)."""
    return K.cylinder_capacitance(x1, phi, 1.0 / params.L, params.capacitance_scale)


def uniaxial_and_gradient(params: Parameters, x1: float, phi: float):
    """(C, dC/dx1, dC/dphi) of the free uniaxial state: C = K lambda/sqrt(1 - e lambda^2) (rho2 of
    :func:`uniaxial`), its gradient taken by sympy (the generated kernel); ValueError where the state does
    not exist."""
    p = params
    a, C, C_x1, C_phi = K.uniaxial_capacitance(x1, phi, 1.0 / p.L, p.k_e, p.capacitance_scale)
    if not a > 0.0:
        raise ValueError(f"x1/L = {x1 / p.L:.6g} at phi = {phi:.6g} V: no free uniaxial state (1 - e lambda^2 <= 0)")
    return C, C_x1, C_phi


def from_state(params: Parameters, st) -> tuple:
    """(C, dC/dx1, dC/de) from a converged half-tube collocation state with exact sensitivities
    (:class:`tubular_dea.collocation.CollocationState`: rho, lam on the Chebyshev grid, dy =
    d(rho, theta, lam, t)/d(zeta, e)), F, F/m, F (e = eps phi^2/(mu H^2), dimensionless)."""
    p = params
    n = st.n
    _, _, w = grid(n, 0.5 * p.L / p.R)
    rho, lam = st.rho, st.lam
    d_rho, d_lam = st.dy[: n + 1], st.dy[2 * n + 2: 3 * n + 3]  # rows of rho and lam; columns zeta, e
    k = 4.0 * math.pi * p.eps * p.R ** 2 / p.H
    g = w * rho * lam
    C = k * float((g * rho * lam).sum())
    dz, de = (2.0 * k * (g[:, None] * (lam[:, None] * d_rho + rho[:, None] * d_lam)).sum(axis=0))
    return C, float(dz) / (2.0 * p.R), float(de)


def exact_and_gradient(params: Parameters, x1: float, phi: float, solver: ShapeSolver | None = None) -> tuple:
    """(C, dC/dx1, dC/dphi) of the full shape at (x1, phi), F, F/m, F/V: one displacement-controlled solve
    (warm from ``solver``'s last shape) with exact sensitivities, then :func:`from_state`."""
    solver = solver or ShapeSolver(params)
    C, dx, de = from_state(params, solver.displacement_state(x1, phi))
    return C, dx, de * 2.0 * params.eps * phi / (params.mu * params.H * params.H)


def exact(params: Parameters, x1: float, phi: float, solver: ShapeSolver | None = None) -> float:
    """C of the full shape at (x1, phi), F: the solved meridian's integral (module docstring)."""
    solver = solver or ShapeSolver(params)
    sol = solver.solve_displacement(x1, phi)
    n = sol.n
    _, _, w = grid(n, 0.5 * params.L / params.R)
    rho = sol.r[: n + 1] / params.R
    lam = sol.lambda1[: n + 1]
    return 4.0 * math.pi * params.eps * params.R ** 2 / params.H * float((w * rho * rho * lam * lam).sum())
