"""Parameters and the material law (eqs 17-20, 24)."""

import numpy as np
import pytest

from tubular_dea import TABLE1, TABLE3, preset
from tubular_dea.errors import NoPositiveRootError
from tubular_dea.material import NEO_HOOKEAN, neo_hookean_eqs_18_20, positive_quartic_root, potential, stresses


@pytest.mark.parametrize("name", ["R", "H", "L", "mu", "eps", "m", "tau"])
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_parameter_is_refused_by_name(name, bad):
    with pytest.raises(ValueError, match=name) as err:
        TABLE3.with_(**{name: bad})
    assert repr(bad) in str(err.value) or str(bad) in str(err.value)


@pytest.mark.parametrize("name", ["c", "g"])
def test_damping_and_gravity_may_be_zero_not_negative(name):
    assert getattr(TABLE3.with_(**{name: 0.0}), name) == 0.0
    with pytest.raises(ValueError, match=name):
        TABLE3.with_(**{name: -1.0})


def test_presets_are_the_papers_setups():
    # Table 3 and section 3.3.
    assert (TABLE3.R, TABLE3.H, TABLE3.L) == (8.2e-3, 0.52e-3, 80e-3)
    assert TABLE3.mu == 76500.0 and TABLE3.eps == 5.6234e-11 and TABLE3.m == pytest.approx(20.04e-3)
    # Table 1.
    assert (TABLE1.R, TABLE1.H, TABLE1.L) == (20.66e-3, 1e-3, 78e-3)
    assert preset("Table3") is TABLE3
    with pytest.raises(ValueError, match="table1"):
        preset("nope")


def test_voltage_scale_is_where_A_vanishes():
    # A = 1 - (Phi*)^2 = 0 at r = R: about 19.2 kV for Table 3, 36.9 kV for Table 1
    # geometry at mu = 76500 Pa (notes).
    assert TABLE3.voltage_scale == pytest.approx(19.18e3, rel=1e-3)
    assert TABLE1.with_(mu=76500.0).voltage_scale == pytest.approx(36.9e3, rel=2e-3)
    assert TABLE3.e(TABLE3.voltage_scale) == pytest.approx(1.0)


def test_stresses_equal_eqs_18_to_20_with_D_from_eq_20():
    rng = np.random.default_rng(1)
    l1 = rng.uniform(0.8, 2.0, 50)
    l2 = rng.uniform(0.7, 1.3, 50)
    E = rng.uniform(0, 2e7, 50)  # V/m
    mu, eps = 76500.0, 5.6234e-11
    D = eps * l1 ** 2 * l2 ** 2 * E  # eq 20 solved for D
    s1p, s2p, Ep = neo_hookean_eqs_18_20(l1, l2, D, mu, eps)
    s1, s2, *_ = stresses(NEO_HOOKEAN, l1, l2, eps * E ** 2 / mu)
    np.testing.assert_allclose(Ep, E, rtol=1e-12)
    np.testing.assert_allclose(s1 * mu, s1p, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(s2 * mu, s2p, rtol=1e-10, atol=1e-9)


def test_stresses_are_derivatives_of_the_potential_and_consistent():
    l1, l2, e, h = 1.13, 0.94, 0.3, 1e-6
    s1, s2, s11, s12, s21, s22 = stresses(NEO_HOOKEAN, l1, l2, e)
    W = lambda a, b: potential(NEO_HOOKEAN, a, b, e)  # noqa: E731
    assert s1 == pytest.approx((W(l1 + h, l2) - W(l1 - h, l2)) / (2 * h), rel=1e-8)
    assert s2 == pytest.approx((W(l1, l2 + h) - W(l1, l2 - h)) / (2 * h), rel=1e-8)
    S = lambda a, b: stresses(NEO_HOOKEAN, a, b, e)  # noqa: E731
    assert s11 == pytest.approx((S(l1 + h, l2)[0] - S(l1 - h, l2)[0]) / (2 * h), rel=1e-7)
    assert s12 == pytest.approx((S(l1, l2 + h)[0] - S(l1, l2 - h)[0]) / (2 * h), rel=1e-7)
    assert s22 == pytest.approx((S(l1, l2 + h)[1] - S(l1, l2 - h)[1]) / (2 * h), rel=1e-7)
    assert s12 == s21


def test_quartic_root_matches_companion_matrix_roots():
    rng = np.random.default_rng(2)
    for _ in range(200):
        A, B, C = rng.uniform(1e-3, 1), rng.uniform(0, 3), rng.uniform(0.3, 3)
        roots = np.roots([A, -B, 0.0, 0.0, -C])
        real_pos = [r.real for r in roots if abs(r.imag) < 1e-9 and r.real > 0]
        # Routh-Hurwitz (eq 25): exactly one positive root while A > 0.
        assert len(real_pos) == 1
        assert positive_quartic_root(A, B, C) == pytest.approx(real_pos[0], rel=1e-10)


def test_quartic_without_positive_root_raises():
    with pytest.raises(NoPositiveRootError, match="no positive root"):
        positive_quartic_root(0.0, 0.1, 1.0)
