"""Shape solver (eqs 21-26) against independent references."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from conftest import GF
from tubular_dea import TABLE1, TABLE3, CylinderSpring, ShapeSolver
from tubular_dea.errors import NoPositiveRootError, PullInError, SlackMembraneError
from tubular_dea.material import NEO_HOOKEAN, positive_quartic_root, potential, stresses
from tubular_dea.chebyshev import cheb_coefficients
from tubular_dea.closed_form import uniaxial_pull_in_e
from tubular_dea.shape import track_lambda1_eq26


@pytest.fixture(scope="module")
def solver3():
    return ShapeSolver(TABLE3)


def _bvp_paper_odes(p, F, phi, sol):
    """Second method: scipy's collocation (solve_bvp) on the whole tube, no symmetry assumed.

    States r*, z*, theta, lambda1 with lambda1 tracked by eq 26 (the
    paper's four ODEs, eqs 21, 22, 26); boundary conditions r(0) = r(L) = R,
    z(0) = 0, and eq 24 at X = 0.
    """
    t = F / p.force_scale
    e = p.e(phi)
    Lr = p.L / p.R

    def f(x, y):
        r, z, th, lam = y
        s1, s2, *_ = stresses(NEO_HOOKEAN, lam, r, e)
        sn, cs = np.sin(th), np.cos(th)
        dr = -lam * cs
        dth = s2 / s1 * sn
        num = -t * cs * lam ** 3 / sn ** 2 * dth - 2.0 * (1.0 / r ** 3 - r * e * lam ** 4) * dr
        den = (4.0 * (1.0 - e * r * r) * lam - 3.0 * t / sn) * lam ** 2
        return np.vstack((dr, lam * sn, dth, num / den))

    def bc(ya, yb):
        r0, _, th0, l0 = ya
        quartic = (1 - e * r0 ** 2) * l0 ** 4 - t / math.sin(th0) * l0 ** 3 - 1 / r0 ** 2
        return np.array([r0 - 1.0, yb[0] - 1.0, ya[1], quartic])

    x = np.linspace(0.0, Lr, 400)
    guess = np.vstack((
        np.interp(x * p.R, sol.X, sol.r) / p.R, np.interp(x * p.R, sol.X, sol.z) / p.R,
        np.interp(x * p.R, sol.X, sol.theta), np.interp(x * p.R, sol.X, sol.lambda1),
    ))
    out = solve_bvp(f, bc, x, guess, tol=1e-9, max_nodes=200000)
    assert out.success, out.message
    return out


@pytest.mark.parametrize("p, F_gf, phi", [(TABLE3, 20.04, 0.0), (TABLE3, 20.04, 8000.0),
                                          (TABLE3, 100.0, 4000.0), (TABLE1, 20.04, 5000.0)])
def test_agrees_with_scipy_collocation_of_the_papers_odes(p, F_gf, phi):
    sol = ShapeSolver(p).solve_force(F_gf * GF, phi)
    ref = _bvp_paper_odes(p, F_gf * GF, phi, sol)
    Lr = p.L / p.R
    assert sol.x1 == pytest.approx(ref.sol(Lr)[1] * p.R, rel=1e-7)
    y = ref.sol(sol.X / p.R)
    np.testing.assert_allclose(sol.r, y[0] * p.R, rtol=0, atol=1e-7 * p.R)
    np.testing.assert_allclose(sol.theta, y[2], rtol=0, atol=1e-6)
    np.testing.assert_allclose(sol.lambda1, y[3], rtol=1e-7)
    # Symmetry was not imposed on the reference: theta(L) = pi - theta(0).
    assert ref.sol(Lr)[2] == pytest.approx(math.pi - ref.sol(0.0)[2], abs=1e-6)


def test_eq26_tracking_agrees_with_the_direct_quartic_root(solver3):
    p = TABLE3
    for phi in (0.0, 6000.0, 11000.0):
        sol = solver3.solve_force(20.04 * GF, phi)
        X, lam26 = track_lambda1_eq26(sol, p)
        # direct root of eq 24 at the same X, with r and theta of the converged shape
        tt = 1.0 - 2.0 * X / (0.5 * p.L)
        r = np.polynomial.chebyshev.chebval(tt, cheb_coefficients(sol.state.rho))
        th = np.polynomial.chebyshev.chebval(tt, cheb_coefficients(sol.state.theta))
        lam_direct = positive_quartic_root(1 - sol.state.e * r ** 2, sol.state.t / np.sin(th), 1 / r ** 2)
        np.testing.assert_allclose(lam26, lam_direct, rtol=1e-8)


def test_first_integral_is_conserved_along_X(solver3):
    # X does not appear in eqs 21-22: s1 lambda1 - W_Phi is constant (not imposed by the solver).
    for F_gf, phi in ((20.04, 0.0), (60.0, 9000.0), (5.0, 3000.0)):
        sol = solver3.solve_force(F_gf * GF, phi)
        st = sol.state
        tt = np.linspace(-1, 1, 999)
        lam = np.polynomial.chebyshev.chebval(tt, cheb_coefficients(st.lam))
        rho = np.polynomial.chebyshev.chebval(tt, cheb_coefficients(st.rho))
        s1 = stresses(NEO_HOOKEAN, lam, rho, st.e)[0]
        I = s1 * lam - potential(NEO_HOOKEAN, lam, rho, st.e)
        assert np.ptp(I) < 1e-9 * max(1.0, abs(I).max())


def test_short_tube_tends_to_the_uniform_cylinder():
    # The disks hold r = R; as L/R -> 0 the tube cannot neck: F -> eq 34's force,
    # with an error of order (L/R)^2.
    diffs = []
    for L_over_R in (0.5, 0.25, 0.125):
        p = TABLE3.with_(L=L_over_R * TABLE3.R)
        x1 = 1.05 * p.L
        F = ShapeSolver(p).force(x1, 3000.0)
        F_cyl = CylinderSpring(p).force(x1, 3000.0)
        diffs.append(abs(F / F_cyl - 1.0))
    assert diffs[0] / diffs[1] > 3.0 and diffs[1] / diffs[2] > 3.0
    assert diffs[2] < 0.005


def test_long_tube_middle_is_the_free_uniaxial_state():
    # Far from the disks the hoop stress vanishes: lambda2 = [lambda1^2 (1 - e lambda1^2)]^(-1/4).
    p = TABLE3.with_(L=30 * TABLE3.R)
    sol = ShapeSolver(p).solve_force(20.04 * GF, 7000.0)
    st = sol.state
    lam_mid, rho_mid = st.lam[-1], st.rho[-1]
    assert rho_mid == pytest.approx((lam_mid ** 2 * (1 - st.e * lam_mid ** 2)) ** -0.25, rel=1e-9)
    assert stresses(NEO_HOOKEAN, lam_mid, rho_mid, st.e)[1] == pytest.approx(0.0, abs=1e-9)


def test_papers_table3_numbers_at_zero_volt(solver3):
    # Notes, recomputed independently: stretch 1.0326 and r_min/R ~ 0.984 at 20.04 gf.
    sol = solver3.solve_force(20.04 * GF, 0.0)
    assert sol.stretch == pytest.approx(1.0326, abs=1e-4)
    assert sol.r_min / TABLE3.R == pytest.approx(0.984, abs=1e-3)


def test_force_and_displacement_control_are_inverse(solver3):
    for F_gf, phi in ((1.0, 0.0), (20.04, 10000.0), (200.0, 5000.0)):
        sol = solver3.solve_force(F_gf * GF, phi)
        assert solver3.force(sol.x1, phi, warm=False) == pytest.approx(F_gf * GF, rel=1e-9)


def test_implicit_gradient_matches_finite_differences(solver3):
    x1, phi = 1.1 * TABLE3.L, 7000.0
    F, dx, dp = solver3.force_and_gradient(x1, phi)
    h = 1e-6 * x1
    fd_x = (solver3.force(x1 + h, phi) - solver3.force(x1 - h, phi)) / (2 * h)
    fd_p = (solver3.force(x1, phi + 0.5) - solver3.force(x1, phi - 0.5)) / 1.0
    assert dx == pytest.approx(fd_x, rel=1e-6)
    assert dp == pytest.approx(fd_p, rel=1e-6)


@pytest.mark.parametrize("p", [TABLE3, TABLE1], ids=["table3", "table1"])
def test_converges_over_the_required_range(p):
    s = ShapeSolver(p)
    for F_gf in (1.0, 20.04, 200.0):
        if p is TABLE1 and F_gf == 1.0:
            # where the points go, not what is checked: Table 1's pull-in at 1 gf is 10 518.8 V
            # (ShapeSolver.pull_in_voltage; its continuation from the slack end takes 30 s, so it is
            # not recomputed in the unit layer; the pull-in itself is checked at 20 gf against the notes)
            phi_pull = 10518.78
        else:
            phi_pull, _ = s.pull_in_voltage(F_gf * GF) if p is TABLE1 or F_gf >= 20 else (None, None)
        phis = [0.0, 3000.0] + ([0.9 * phi_pull, 0.99 * phi_pull] if phi_pull else [])
        for phi in phis:
            sol = s.solve_force(F_gf * GF, phi)
            assert np.all(np.isfinite(sol.r)) and sol.F == pytest.approx(F_gf * GF, rel=1e-9)
    for stretch, phi in ((1.0005, 0.0), (1.02, 2000.0), (1.2, 0.0), (1.6, 2000.0), (2.0, 0.0), (2.0, 2000.0)):
        sol = s.solve_displacement(stretch * p.L, phi)
        assert sol.F > 0 and sol.error_estimate < 1e-9


def test_pull_in_voltage_for_20gf_matches_the_notes(solver3):
    phi, x1 = solver3.pull_in_voltage(20.04 * GF)
    # Notes (two other solvers): between 12 849.8 and 12 849.9 V, stretch 1.2749.
    assert phi == pytest.approx(12849.85, abs=0.5)
    assert x1 / TABLE3.L == pytest.approx(1.2749, abs=1e-3)
    # The free uniaxial estimate gives the same 12.85 kV.
    e_u = uniaxial_pull_in_e(20.04 * GF / TABLE3.force_scale)
    assert TABLE3.voltage_scale * math.sqrt(e_u) == pytest.approx(phi, rel=1e-3)
    # Far below the 19.2 kV where A = 0.
    assert phi < 0.7 * TABLE3.voltage_scale


def test_approach_pull_in_within_a_tenth_of_a_percent(solver3):
    F = 20.04 * GF
    phi, _ = solver3.pull_in_voltage(F)
    stretches = []
    for frac in (0.9, 0.99, 0.999):
        stretches.append(solver3.solve_force(F, frac * phi).stretch)
    assert stretches[0] < stretches[1] < stretches[2] < 1.28
    with pytest.raises(PullInError, match="exceeds the largest axial force"):
        solver3.solve_force(F, 1.001 * phi)


def test_pull_in_falls_with_the_load():
    s = ShapeSolver(TABLE1)
    trace = s.trace_pull_in([f * GF for f in (20.04, 50.0, 100.0)])
    phis = [phi for _, phi, _ in trace]
    assert phis[0] > phis[1] > phis[2]


def test_domain_errors_name_the_limit(solver3):
    with pytest.raises(NoPositiveRootError, match="no positive root"):
        solver3.solve_force(20 * GF, 19.5e3)
    with pytest.raises(SlackMembraneError, match="slack"):
        solver3.solve_displacement(0.99 * TABLE3.L, 0.0)
    # Notes: at x1/L = 1.01 the membrane goes slack near 4.9 kV.
    assert solver3.force(1.01 * TABLE3.L, 4500.0) > 0
    with pytest.raises(SlackMembraneError):
        solver3.solve_displacement(1.01 * TABLE3.L, 5300.0)
    with pytest.raises(ValueError, match="finite"):
        solver3.solve_displacement(float("nan"), 0.0)
