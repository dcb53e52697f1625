"""The membrane's capacitance (tubular_dea.capacitance, issue 28) against independent
references: the uniform cylinder's closed form at the undeformed tube, the issue's 446 pF, and the envelope
theorem dF_el/dPhi = -Phi dC/dx1 for each shape model (the electrostatics of eqs 18-24 against C)."""
import math

import pytest

from tubular_dea import TABLE1, TABLE3, DynamicModel
from tubular_dea import capacitance as C


def test_the_table3_tube_at_rest_is_the_issues_446_pF():
    # 2 pi eps R L / H at lambda = 1: 445.6 pF (the issue quotes "about 446 pF")
    assert C.cylinder(TABLE3, TABLE3.L) == pytest.approx(2 * math.pi * 5.6234e-11 * 8.2e-3 * 80e-3 / 0.52e-3)
    assert C.cylinder(TABLE3, TABLE3.L) * 1e12 == pytest.approx(446, abs=0.5)


@pytest.mark.parametrize("p", [TABLE3, TABLE1], ids=["table3", "table1"])
def test_the_full_shape_near_the_undeformed_tube_is_the_cylinder(p):
    # at a strain of 1e-4 the solved meridian is the undeformed tube to that order: C is 2 pi eps R L / H
    x1 = 1.0001 * p.L
    assert C.exact(p, x1, 0.0) == pytest.approx(C.cylinder(p, p.L), rel=3e-4)


@pytest.mark.parametrize("shape_model", ["cylinder", "uniaxial", "exact"])
@pytest.mark.parametrize("phi", [2000.0, 5000.0])
def test_the_envelope_theorem_dF_dphi_is_minus_phi_dC_dx1(shape_model, phi):
    # F_el = dPsi/dx1 with Psi = min over the shape of (W - C phi^2/2): dF/dphi = -phi dC/dx1 along the
    # equilibrium shapes, both sides by central differences here (each side a different solve)
    p = TABLE3
    spring = DynamicModel(p, shape_model).spring
    x1 = spring.equilibrium(p.m * p.g, phi) if shape_model != "cylinder" else 1.05 * p.L
    cap = {"cylinder": lambda x: C.cylinder(p, x), "uniaxial": lambda x: C.uniaxial(p, x, phi),
           "exact": lambda x: C.exact(p, x, phi)}[shape_model]
    hx, hp = 1e-6 * x1, 1e-3 * phi
    dC_dx1 = (cap(x1 + hx) - cap(x1 - hx)) / (2 * hx)
    dF_dphi = (spring.force(x1, phi + hp) - spring.force(x1, phi - hp)) / (2 * hp)
    assert dF_dphi == pytest.approx(-phi * dC_dx1, rel=1e-6)


@pytest.mark.parametrize("p, stretch, phi", [(TABLE3, 1.08, 4000.0), (TABLE1, 1.15, 2500.0)], ids=["table3", "table1"])
def test_the_full_shapes_integral_against_a_second_quadrature(p, stretch, phi):
    # the same solved meridian, integrated otherwise: its Chebyshev interpolant of r^2 lambda1^2 over the
    # half tube sampled on 4097 equal intervals, Romberg's rule (capacitance.exact: Clenshaw-Curtis weights)
    import numpy as np
    from scipy.integrate import romb

    from tubular_dea.chebyshev import grid
    from tubular_dea.shape import ShapeSolver

    sol = ShapeSolver(p).solve_displacement(stretch * p.L, phi)
    n = sol.n
    xi, _, _ = grid(n, 0.5 * p.L / p.R)
    f = (sol.r[: n + 1] / p.R) ** 2 * sol.lambda1[: n + 1] ** 2
    t = 2.0 * xi / xi[-1] - 1.0  # [0, L/(2R)] onto [-1, 1]
    coef = np.polynomial.chebyshev.chebfit(t, f, n)
    fine = np.polynomial.chebyshev.chebval(np.linspace(-1.0, 1.0, 4097), coef)
    integral = romb(fine, dx=2.0 / 4096) * 0.5 * xi[-1]  # in xi = X/R
    second = 4.0 * math.pi * p.eps * p.R ** 2 / p.H * integral
    assert C.exact(p, stretch * p.L, phi) == pytest.approx(second, rel=1e-10)


@pytest.mark.parametrize("shape_model", ["cylinder", "uniaxial", "exact"])
def test_the_capacitance_gradients_against_central_differences(shape_model):
    # (C, dC/dx1, dC/dphi) of each spring: the gradient analytic (closed forms) or from the solve's own
    # sensitivities (exact), against central differences of C itself (exact: cold solves, rtol 1e-12)
    from tubular_dea.shape import ShapeSolver

    p, x1, phi = TABLE3, 1.06 * TABLE3.L, 3500.0
    cap = {"cylinder": lambda x, f: C.cylinder(p, x), "uniaxial": lambda x, f: C.uniaxial(p, x, f),
           "exact": lambda x, f: C.exact(p, x, f, ShapeSolver(p, rtol=1e-12))}[shape_model]
    value, dx, dp = DynamicModel(p, shape_model).spring.capacitance(x1, phi)
    hx, hp = 1e-5 * x1, 1e-3 * phi
    assert value == pytest.approx(cap(x1, phi), rel=1e-11)
    assert dx == pytest.approx((cap(x1 + hx, phi) - cap(x1 - hx, phi)) / (2 * hx), rel=1e-7)
    fd = (cap(x1, phi + hp) - cap(x1, phi - hp)) / (2 * hp)
    assert dp == pytest.approx(fd, rel=1e-6, abs=1e-12 * abs(dx) * p.L / phi)
