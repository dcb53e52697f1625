"""The 0-V shape factor k_s(lambda) = t_s(lambda, 0)/(lambda - lambda^-3) of every spring (tubular_dea.shape_factor).

Against references that do not share its path: the uniaxial closed form against the spring's own force and
its series at lambda -> 1; the exact spring's (Lobatto nodes in sqrt(lambda - 1), a cubic) against cold
exact solves of another solver through the SI API, and near 1 against the solver's small-strain slope
(the derivative of k_s (lambda - lambda^-3) is the stiffness at 0 V); k_s (lambda - lambda^-3) 2 pi R H mu
against each spring's own force at 0 V (the unstrained branch is the shape at 0 V); the surrogate's
(its table) against exact solves, and the native C (dea_surrogate.c compiled here with the generated
headers, called through ctypes) against the Python one.
"""
from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from tubular_dea import TABLE1, TABLE3, CylinderSpring, ExactSpring, UniaxialSpring
from tubular_dea.closed_form import SHAPE_FACTOR_AT_REST
from tubular_dea.shape import ShapeSolver
from tubular_dea.shape_factor import LAM_K
from tubular_dea.surrogate_table import K_LAM_MAX, SurrogateTable

P1 = TABLE1  # L/R = 3.78
P3 = TABLE3  # L/R = 9.76


def _ratio(lam):
    return lam - lam ** -3


def _exact_k(params, lam, rtol=1e-12, n_max=1000):
    """k_s by one cold exact solve, through the SI API (F in N), on a solver of its own."""
    F = ShapeSolver(params, rtol=rtol, n_max=n_max).solve_displacement(lam * params.L, 0.0, warm=False).F
    return F / (params.force_scale * _ratio(lam))


# -- closed forms ---------------------------------------------------------------------------------

def test_cylinder_is_eq_34_at_zero_volts():
    sp = CylinderSpring(P3)
    for lam in (0.7, 1.0, 1.01, 1.5, 4.0):
        assert sp.shape_factor(lam) == 1.0
    for lam in (1.01, 1.5, 4.0):
        assert sp.shape_factor(lam) * _ratio(lam) * P3.force_scale == pytest.approx(sp.force(lam * P3.L, 0.0),
                                                                                     rel=1e-14)


@pytest.mark.parametrize("lam", [1.05, 1.2, 1.5, 2.0, 3.0, 6.0])
def test_uniaxial_closed_form_is_the_springs_force_over_the_cylinders(lam):
    sp = UniaxialSpring(P3)
    ref = sp.force(lam * P3.L, 0.0) / (P3.force_scale * _ratio(lam))  # lambda - 1 >= 0.05: 1e-14 of rounding
    assert sp.shape_factor(lam) == pytest.approx(ref, rel=1e-13)


@pytest.mark.parametrize("d", [1e-12, 1e-8, 1e-5, 1e-3, 1e-2, 2e-2])
def test_uniaxial_closed_form_near_1_is_its_series(d):
    # k_u = 3/4 + 3 d/8 - 5 d^2/16 + O(d^3), d = lambda - 1 (sympy; the division would lose -log10(d) digits)
    series = 0.75 + 3.0 * d / 8.0 - 5.0 * d * d / 16.0
    assert UniaxialSpring(P3).shape_factor(1.0 + d) == pytest.approx(series, abs=d ** 3 + 1e-16)


def test_below_1_every_closed_form_continues_with_k_at_1():
    assert UniaxialSpring(P3).shape_factor(1.0) == SHAPE_FACTOR_AT_REST == 0.75
    for lam in (0.999999, 0.9, 0.5):
        assert UniaxialSpring(P3).shape_factor(lam) == 0.75
        assert CylinderSpring(P3).shape_factor(lam) == 1.0


# -- the exact spring -----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def exact1():
    sp = ExactSpring(P1)
    sp.shape_factor(1.5)  # built once for the module (about 0.3 s)
    return sp


@pytest.mark.parametrize("params", [P1, P3, TABLE3.with_(L=2.0 * TABLE3.R)], ids=["table1", "table3", "LR2"])
def test_exact_against_cold_exact_solves(params):
    # measured over 40 random stretches in [1.002, 3]: 8e-12 (L/R = 3.78), 4e-12 (9.76), 6e-12 (2)
    sp = ExactSpring(params)
    rng = np.random.default_rng(5)
    for lam in [1.002, 1.02, *rng.uniform(1.002, LAM_K, 5), LAM_K]:
        assert sp.shape_factor(lam) == pytest.approx(_exact_k(params, lam), rel=1e-9), lam
    for lam in (3.4, 5.0):  # above LAM_K: one exact solve per call
        assert sp.shape_factor(lam) == pytest.approx(_exact_k(params, lam), rel=1e-10), lam


@pytest.mark.parametrize("d", [1e-3, 1e-2, 2e-2])
def test_exact_near_1_has_the_solvers_small_strain_slope(exact1, d):
    # t = k (lambda - lambda^-3), so dt/dlambda = k' (lambda - lambda^-3) + k (1 + 3 lambda^-4): the solver's
    # stiffness at 0 V (its own sensitivity, not a difference of forces) against k and its derivative
    # (central, step 1e-3 d: truncation 1e-7 of k', rounding 1e-9 of t')
    p, lam, h = P1, 1.0 + d, 1e-3 * d
    dk = (exact1.shape_factor(lam + h) - exact1.shape_factor(lam - h)) / (2.0 * h)
    slope = dk * _ratio(lam) + exact1.shape_factor(lam) * (1.0 + 3.0 * lam ** -4)
    _, dF_dx1, _ = ShapeSolver(p, rtol=1e-12, n_max=1000).force_and_gradient(lam * p.L, 0.0, warm=False)
    assert slope == pytest.approx(dF_dx1 * p.L / p.force_scale, rel=1e-7)


def test_exact_at_1_is_3_4_with_a_square_root_approach(exact1):
    # k_s = 3/4 + c sqrt(d) + b d + ... and so t'/4 = 3/4 + 3/2 c sqrt(d) + O(d): the solver's slope (no k_s
    # in it) and k_s each give c, at d = 1e-6 and 4e-6 extrapolated to d = 0 (their O(d) terms differ; the
    # extrapolations agree to 1e-5 of c); c is about 0.47 R/L
    p = P1

    def c_of(d):
        _, dF_dx1, _ = ShapeSolver(p, rtol=1e-12, n_max=1000).force_and_gradient((1.0 + d) * p.L, 0.0, warm=False)
        return ((dF_dx1 * p.L / p.force_scale / 4.0 - 0.75) / (1.5 * math.sqrt(d)),
                (exact1.shape_factor(1.0 + d) - 0.75) / math.sqrt(d))

    (s1, k1), (s4, k4) = c_of(1e-6), c_of(4e-6)
    c_slope, c_k = 2.0 * s1 - s4, 2.0 * k1 - k4
    assert c_k == pytest.approx(c_slope, rel=1e-4)
    assert c_k == pytest.approx(0.47 * p.R / p.L, rel=0.05)
    assert exact1.shape_factor(1.0 + 1e-14) == pytest.approx(0.75, abs=1e-6)
    assert exact1.shape_factor(1.0) == exact1.shape_factor(0.9) == 0.75
    with pytest.raises(ValueError):
        exact1.shape_factor(float("nan"))


@pytest.mark.parametrize("lam", [1.01, 1.02, 1.3, 2.0, 2.9, 4.0])
def test_exact_unstrained_branch_is_the_springs_force_at_zero_volts(exact1, lam):
    p = P1
    F = exact1.force(lam * p.L, 0.0)  # the spring's own solver at its rtol 1e-10
    assert exact1.shape_factor(lam) * _ratio(lam) * p.force_scale == pytest.approx(F, rel=1e-9)


def test_exact_leaves_the_springs_warm_start_and_depends_on_lambda_alone():
    sp = ExactSpring(P3)
    sp.force(1.3 * P3.L, 500.0)
    warm, n = sp.warm_start(), sp.n_solves
    first = [sp.shape_factor(lam) for lam in (1.4, 3.5, 5.0)]
    assert sp.warm_start() is warm and sp.n_solves == n
    sp.shape_factor(2.2)
    sp.shape_factor(4.4)
    assert [sp.shape_factor(lam) for lam in (1.4, 3.5, 5.0)] == first  # bit for bit
    assert sp.shape_factor_solves > 0


def test_an_old_layout_table_is_refused(tmp_path):
    # a table saved before the shape factor (no format, no k): ValueError naming the rebuild, not a KeyError
    old = tmp_path / "old.npz"
    z = np.zeros(1)
    np.savez(old, a=z, e_star=z, e_max=0.5, lam_lo=z, lam_hi=z, dt_lo=z, t=z)
    with pytest.raises(ValueError, match="layout 1.*rebuild"):
        SurrogateTable.load(old)


# -- the surrogate: Python and C (the table is a build product) --------------------------------------

def _surrogate(table, aspect_ratio):
    from tubular_dea.surrogate import SurrogateSpring

    return SurrogateSpring(TABLE3.with_(L=aspect_ratio * TABLE3.R), table)


SURROGATE_RATIOS = [2.0, P1.L / P1.R, P3.L / P3.R, 14.3, 20.0]


@pytest.mark.fmu
@pytest.mark.parametrize("ratio", [P1.L / P1.R, P3.L / P3.R, 2.6, 17.0])
def test_surrogate_against_cold_exact_solves(table, ratio):
    # the interpolation in L/R on the table's 13 nodes bounds it: 6.8e-8 over 200 random points
    # (tubular_dea.surrogate.shape_factor_accuracy, which build_fmu.py reports)
    sur = _surrogate(table, ratio)
    rng = np.random.default_rng(7)
    for lam in [1.0001, 1.01, 1.02, *(1.0 + rng.uniform(0.01, 1.0, 6) ** 2), K_LAM_MAX]:
        assert sur.shape_factor(lam) == pytest.approx(_exact_k(sur.p, lam), rel=2e-7), lam
    assert sur.n_solves == 0 and sur.shape_factor_solves == 0  # nothing inside the table solves


@pytest.mark.fmu
@pytest.mark.parametrize("ratio", [P1.L / P1.R, P3.L / P3.R, 2.0, 20.0])
def test_surrogate_unstrained_branch_is_its_force_at_zero_volts(table, ratio):
    # inside the table, at the precision of the surrogate's force (measured: 9e-7 of max(|t|, T_FLOOR) at
    # L/R = 2, 7e-7 at 3.78 to 20); below its lower end (t = T_FLOOR, 0.33 % strain at 0 V) the force is
    # continued linearly to zero while k_s is the exact shape's: they differ there by up to 5.6e-3 T_FLOOR
    # (L/R = 2; the continuation leaves 2.4e-3 T_FLOOR at stretch 1 for L/R = 20)
    from tubular_dea.surrogate_table import T_FLOOR

    sur = _surrogate(table, ratio)
    fs = sur.p.force_scale
    lo, _ = sur.bounds(0.0)
    for lam in np.concatenate(([1.01, 1.02], np.linspace(lo, K_LAM_MAX, 25))):
        t = sur.force(lam * sur.p.L, 0.0) / fs
        assert sur.shape_factor(lam) * _ratio(lam) == pytest.approx(t, abs=5e-6 * max(t, T_FLOOR)), lam
    for lam in np.linspace(1.0, lo, 7):
        t = sur.force(lam * sur.p.L, 0.0) / fs
        assert sur.shape_factor(lam) * _ratio(lam) == pytest.approx(t, abs=1e-2 * T_FLOOR), lam


@pytest.mark.fmu
def test_surrogate_above_2_and_outside_the_table_is_the_exact_springs(table):
    sur = _surrogate(table, P3.L / P3.R)
    exact = ExactSpring(sur.p)
    for lam in (2.0 + 1e-9, 2.5, 3.5):
        assert sur.shape_factor(lam) == exact.shape_factor(lam)
    assert sur.shape_factor(2.0) == pytest.approx(exact.shape_factor(2.0), rel=2e-7)  # the two meet at 2
    outside = _surrogate(table, 25.0)
    assert not outside.covered
    assert outside.shape_factor(1.5) == ExactSpring(outside.p).shape_factor(1.5)
    assert outside.shape_factor(0.9) == 0.75


@pytest.mark.fmu
@pytest.mark.parametrize("ratio", SURROGATE_RATIOS)
def test_native_c_is_the_python_surrogates_to_rounding(table, native_surrogate, ratio):
    # the same numbers through the same operations (barycentric sums, the not-a-knot spline, sqrt): the
    # sums' order differs (BLAS in Python, a loop in C), measured below 1e-15
    from tubular_dea.surrogate import UPPER_SLACK

    sur = _surrogate(table, ratio)
    s = native_surrogate.dea_surrogate_new(ratio)
    assert s
    try:
        k = ctypes.c_double()
        rng = np.random.default_rng(11)
        lams = [0.5, 1.0 - 1e-12, 1.0, 1.0 + 1e-14, 1.0 + 1e-9, 1.01, 1.02, 2.0, 2.0 * UPPER_SLACK,
                *rng.uniform(0.9, 2.0, 150), *(1.0 + rng.uniform(0.0, 0.1, 50) ** 2)]
        for lam in lams:
            assert native_surrogate.dea_surrogate_k(s, lam, ctypes.byref(k)) == 0, lam
            assert k.value == pytest.approx(sur.shape_factor(lam), abs=1e-13), lam
        for lam in (2.0 * (1.0 + 1e-11), 2.5, float("nan")):  # above the table (or NaN): no answer in C
            k.value = -1.0
            assert native_surrogate.dea_surrogate_k(s, lam, ctypes.byref(k)) == 1 and k.value == -1.0
    finally:
        native_surrogate.dea_surrogate_free(s)
