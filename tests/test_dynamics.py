"""Lumped dynamic model (eqs 27-37 made consistent)."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tubular_dea import TABLE3, DynamicModel, ShapeSolver, analytic_linearization
from tubular_dea.dynamics import PAPER, paper_eq37


@pytest.mark.parametrize("shape_model", ["cylinder", "uniaxial", "exact"])
def test_equilibrium_is_the_quasi_static_solution(shape_model):
    dm = DynamicModel(TABLE3, shape_model)
    for phi in (0.0, 6000.0):
        x1 = dm.equilibrium(phi)
        dx, dv, dphi = dm.rhs(x1, 0.0, phi, phi)
        assert (dx, dphi) == (0.0, 0.0)
        assert abs(dv) < 1e-9 * TABLE3.g
    # The full model: the force-controlled problem of section 2 (a separate solve).
    if shape_model == "exact":
        assert dm.equilibrium(0.0) == pytest.approx(ShapeSolver(TABLE3).solve_force(TABLE3.m * TABLE3.g, 0.0).x1, rel=1e-10)


def test_cylinder_jacobian_by_finite_differences_is_the_analytic_f1_f3():
    p = TABLE3
    dm = DynamicModel(p, "cylinder")
    for phi in (0.0, 2000.0, 9000.0):
        x1 = dm.equilibrium(phi)
        lin = analytic_linearization(p, x1 / p.L, phi)
        h = 1e-7 * x1
        f1 = (dm.rhs(x1 + h, 0, phi, phi)[1] - dm.rhs(x1 - h, 0, phi, phi)[1]) / (2 * h)
        f2 = (dm.rhs(x1, 1e-4, phi, phi)[1] - dm.rhs(x1, -1e-4, phi, phi)[1]) / 2e-4
        f3 = (dm.rhs(x1, 0, phi + 0.01, phi)[1] - dm.rhs(x1, 0, phi - 0.01, phi)[1]) / 0.02
        assert f1 == pytest.approx(lin.f1, rel=1e-7)
        assert f2 == pytest.approx(lin.f2, rel=1e-9)
        assert f3 == pytest.approx(lin.f3, rel=1e-6, abs=1e-12)
        assert -dm.rhs(x1, 0, 0.0, 1.0)[2] == pytest.approx(-lin.inv_rc)


def test_analytic_values_at_the_papers_operating_point():
    lin = analytic_linearization(TABLE3, PAPER["operating_point"]["lambda1"], 2000.0)
    # Derived from eq 34 (notes): f1 ~ -3766 1/s^2, f3 = 1.2375e-3 (m/s^2)/V.
    assert lin.f1 == pytest.approx(-3766, rel=1e-3)
    assert lin.f3 == pytest.approx(1.2375e-3, rel=1e-4)
    # Eq 37 as printed reproduces the paper's 0.3093; the two differ by 2 pi H mu.
    assert paper_eq37(TABLE3, 1.1127, 2000.0) == pytest.approx(PAPER["analytic"]["f3"], rel=1e-3)
    assert paper_eq37(TABLE3, 1.1127, 2000.0) / lin.f3 == pytest.approx(2 * math.pi * TABLE3.H * TABLE3.mu)


def test_eq33_transfer_function_from_the_fit_gives_eq38():
    from tubular_dea import Linearization

    fit = PAPER["fitted"]
    num, den = Linearization(**fit).transfer_function()
    np.testing.assert_allclose(den, PAPER["eq38"]["den"], rtol=2e-3)
    assert num[0] == pytest.approx(PAPER["eq38"]["num"][0], rel=1e-3)


def test_exact_linearization_matches_finite_differences():
    dm = DynamicModel(TABLE3, "exact")
    x1 = dm.equilibrium(4000.0)
    lin = dm.jacobian(x1, 4000.0)
    h = 1e-6 * x1
    f1 = (dm.rhs(x1 + h, 0, 4000.0, 4000.0)[1] - dm.rhs(x1 - h, 0, 4000.0, 4000.0)[1]) / (2 * h)
    assert lin.f1 == pytest.approx(f1, rel=1e-6)


def test_slack_membrane_lets_the_disk_fall_freely():
    for sm in ("cylinder", "uniaxial", "exact"):
        dm = DynamicModel(TABLE3, sm)
        dx, dv, _ = dm.rhs(0.98 * TABLE3.L, -0.1, 0.0, 0.0)
        assert dv == pytest.approx(TABLE3.g + TABLE3.c * 0.1 / TABLE3.m, rel=1e-12)


def test_rc_circuit_is_first_order_and_ideal_source_follows_u():
    p = TABLE3
    dm = DynamicModel(p, "cylinder", "rc")
    sol = solve_ivp(lambda t, y: dm.rhs(*y, 1000.0), (0, 3 * p.tau), [dm.equilibrium(0.0), 0.0, 0.0],
                    rtol=1e-10, atol=1e-12, dense_output=True)
    # phi(t) = u (1 - exp(-t/tau)): the closed form of eq 31.
    for t in (0.1, p.tau, 2 * p.tau):
        assert sol.sol(t)[2] == pytest.approx(1000.0 * (1 - math.exp(-t / p.tau)), rel=1e-8)
    ideal = DynamicModel(p, "cylinder", "ideal")
    x1 = ideal.equilibrium(1000.0)
    assert ideal.rhs(x1, 0.0, 0.0, 1000.0)[1] == pytest.approx(0.0, abs=1e-9)


def test_undamped_oscillation_conserves_energy():
    # c = 0: m v^2/2 + U(x1) - m g x1 is constant, with U the spring's potential (quadrature of F_el).
    p = TABLE3.with_(c=0.0)
    dm = DynamicModel(p, "cylinder")
    x0 = dm.equilibrium(0.0)
    sol = solve_ivp(lambda t, y: dm.rhs(*y, 0.0), (0, 0.5), [x0 * 1.01, 0.0, 0.0], rtol=1e-11, atol=1e-14,
                    dense_output=True)
    from scipy.integrate import quad

    def energy(y):
        U = quad(lambda x: dm.spring.force(x, 0.0), x0, y[0], epsabs=1e-14)[0]
        return 0.5 * p.m * y[1] ** 2 + U - p.m * p.g * (y[0] - x0)

    E0 = energy(sol.sol(0.0))
    for t in (0.1, 0.3, 0.5):
        assert energy(sol.sol(t)) == pytest.approx(E0, rel=1e-7)


def test_bad_model_names_are_refused():
    with pytest.raises(ValueError, match="shape_model"):
        DynamicModel(TABLE3, "spline")
    with pytest.raises(ValueError, match="electrical_model"):
        DynamicModel(TABLE3, "cylinder", "battery")
