"""The Maxwell branch law on the cylinder (tubular_dea.viscoelastic, groundwork of issue 26) against
independent references: eq 34's neo-Hookean cylinder, a second numerical method (scipy's DOP853 on the
branch's ODEs), and the standard linear solid's creep time at small strain."""
import math

import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from tubular_dea import TABLE3, DynamicModel
from tubular_dea import viscoelastic as V

P = TABLE3
G, TAU = 26.06e3, 0.6074  # VHB's first branch


@pytest.mark.parametrize("lam", [1.05, 1.3, 2.0])
def test_an_unstrained_branch_is_eq34s_neo_hookean_cylinder_with_mu_its_modulus(lam):
    spring = DynamicModel(P.with_(mu=G), "cylinder").spring  # eq 34 at 0 V (taut: lam > 1)
    assert V.force(P.R, P.H, G, lam, 1.0, 1.0) == pytest.approx(spring.force(lam * P.L, 0.0), rel=1e-13)


@pytest.mark.parametrize("lam", [0.8, 1.05, 2.0])
def test_a_relaxed_branch_carries_no_force(lam):
    assert V.force(P.R, P.H, G, lam, *V.relaxed(lam)) == pytest.approx(0.0, abs=1e-15)


def test_relaxation_at_held_stretch_follows_its_closed_form():
    lam, t = 1.3, 2.0
    sol = solve_ivp(lambda _, a: V.rates(lam, a[0], a[1], TAU), (0.0, t), [1.0, 1.0], method="DOP853",
                    rtol=1e-12, atol=1e-14)
    a1, a3 = V.relax_held(lam, 1.0, 1.0, TAU, t)
    assert (a1, a3) == pytest.approx(tuple(sol.y[:, -1]), rel=1e-10)
    F0 = V.force(P.R, P.H, G, lam, 1.0, 1.0)
    assert V.force(P.R, P.H, G, lam, a1, a3) == pytest.approx(F0 * math.exp(-t / TAU), rel=1e-12)


def test_creep_under_a_held_load_takes_the_retardation_time():
    # Quasi-static (no inertia): the equilibrium network (neo-Hookean cylinder, mu = G_eq) and one branch
    # carry a small load from the undeformed tube; the stretch creeps from the unrelaxed to the relaxed
    # equilibrium with the standard linear solid's time tau (G_eq + G)/G_eq, not tau.
    G_eq = V.VHB_4910.G_eq
    fs = 2.0 * math.pi * P.R * P.H
    W = fs * G_eq * 4.0 * 1e-3  # a strain of about 1e-3 once relaxed (dF/dlambda = 4 fs G_eq at rest)

    def stretch(a1, a3):
        return brentq(lambda lam: fs * G_eq * (lam - lam ** -3) + V.force(P.R, P.H, G, lam, a1, a3) - W,
                      0.9, 1.5, xtol=1e-15)

    lam0, lam_inf = stretch(1.0, 1.0), brentq(lambda lam: fs * G_eq * (lam - lam ** -3) - W, 0.9, 1.5,
                                              xtol=1e-15)
    t_ret = V.retardation_time(G_eq, G, TAU)
    sol = solve_ivp(lambda _, a: V.rates(stretch(*a), a[0], a[1], TAU), (0.0, t_ret), [1.0, 1.0],
                    method="DOP853", rtol=1e-11, atol=1e-13)
    frac = (stretch(*sol.y[:, -1]) - lam_inf) / (lam0 - lam_inf)
    assert lam0 < stretch(*sol.y[:, -1]) < lam_inf  # it creeps
    assert frac == pytest.approx(math.exp(-1.0), rel=5e-3)  # small strain: the linear solid's time
    assert t_ret / TAU == pytest.approx(1.0 + G / G_eq)  # 2.7 times the relaxation time for VHB's first


def test_the_vhb_preset_is_wang_et_al_s():
    # the long-term and short-time moduli the issue quotes from Wang et al. (2016): 15.36 and 78.78 kPa
    assert V.VHB_4910.G_eq == 15.36e3
    assert V.VHB_4910.short_time_modulus == pytest.approx(78.78e3, abs=0.5)
    assert [tau for _, tau in V.VHB_4910.branches] == [0.6074, 6.56, 61.25]


def test_a_scene_s_material_is_the_presets_start_values():
    # plant.material = "vhb4910" hands the FMU Wang et al.'s equilibrium modulus and branches; a wrong name is
    # a scene error naming the allowed ones
    from harness.scenes.schema import SceneError, parse

    params = parse({"name": "creep", "plant": {"material": "vhb4910"}}).fmu_parameters()
    assert params["mu"] == 15.36e3
    assert [params[f"visco_G{n}"] for n in (1, 2, 3)] == [26.06e3, 26.53e3, 10.83e3]
    assert [params[f"visco_tau{n}"] for n in (1, 2, 3)] == [0.6074, 6.56, 61.25]
    with pytest.raises(SceneError, match="vhb4910"):
        parse({"name": "x", "plant": {"material": "vhb4905"}})


def test_the_lumped_branch_factor_of_the_uniaxial_state_is_its_energy_ratio():
    # rho = W_u/w_c against a quadrature of the free uniaxial force at 0 V (an independent numerical method)
    from scipy.integrate import quad

    for lam in (1.001, 1.2, 2.5):
        W = quad(lambda l: l - l ** -2, 1.0, lam, epsabs=1e-15, epsrel=1e-13)[0]
        assert V.uniaxial_rho(lam)[0] == pytest.approx(W / (0.5 * (lam - 1.0 / lam) ** 2), rel=1e-10)
        h = 1e-6
        assert V.uniaxial_rho(lam)[1] == pytest.approx(
            (V.uniaxial_rho(lam + h)[0] - V.uniaxial_rho(lam - h)[0]) / (2 * h), rel=1e-7)


@pytest.mark.parametrize("shape_model", ["cylinder", "uniaxial", "exact"])
def test_the_analytic_linearization_against_central_differences_of_the_derivatives(shape_model):
    # eq 32 extended (DynamicModel.linearize with branches on, analytic) against central differences of the
    # core's own right-hand side at a state off the equilibrium, every column, to 1e-6 of each row's scale
    import numpy as np

    p = P.with_(mu=21e3, visco_G1=29e3, visco_tau1=0.4, visco_G2=11e3, visco_tau2=4.0, visco_G3=7e3,
                visco_tau3=30.0)
    dm = DynamicModel(p, shape_model)
    x1 = dm.equilibrium(1500.0)
    lam = x1 / P.L
    z = [a * f for a, f in zip(V.relaxed(1.02 * lam) * 3, (1.01, 0.99, 0.98, 1.02, 1.0, 1.0))]
    x = [1.003 * x1, 0.002, 1400.0, *z]
    A, B = dm.linearize(x, 1500.0)
    scale = np.abs(np.hstack([A, B])).max(axis=1) + 1e-300
    for j in range(len(x) + 1):
        h = 1e-6 * max(abs(x[j]), 1e-2) if j < len(x) else 1e-3
        xp, xm, up, um = list(x), list(x), 1500.0, 1500.0
        if j < len(x):
            xp[j] += h
            xm[j] -= h
        else:
            up, um = 1500.0 + h, 1500.0 - h
        col = (np.array(dm.derivatives(xp, up)) - np.array(dm.derivatives(xm, um))) / (2 * h)
        got = A[:, j] if j < len(x) else B[:, 0]
        assert np.all(np.abs(col - got) <= 1e-6 * scale), (j, col, got)
