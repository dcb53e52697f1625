"""The surrogate's evaluation against the interpolants it is made from (no FMU, no exact solver)."""
import math

import numpy as np
import pytest
from scipy.interpolate import CubicSpline, RectBivariateSpline

from tubular_dea import TABLE3
from tubular_dea.surrogate import SurrogateSpring, _PlainBicubic, _PlainCubic
from tubular_dea.surrogate_table import T_FLOOR, SurrogateTable, interpolation_matrix, lobatto, s_of_sigma


def test_plain_bicubic_and_cubic_reproduce_scipy_to_rounding():
    rng = np.random.default_rng(1)
    x = np.sort(np.concatenate(([0.0, 1.0], rng.uniform(0, 1, 9))))
    y = 0.5 * (1.0 - np.cos(np.pi * np.arange(12) / 11))
    z = np.sin(3 * x)[:, None] * np.cosh(y)[None, :] + rng.normal(0, 0.1, (len(x), len(y)))
    spline = RectBivariateSpline(x, y, z, kx=3, ky=3)
    plain = _PlainBicubic(spline)
    xs, ys = rng.uniform(0, 1, 500), rng.uniform(0, 1, 500)
    ref = spline.ev(xs, ys)
    got = np.array([plain(a, b) for a, b in zip(xs, ys)])
    assert np.max(np.abs(got - ref)) < 1e-12 * np.max(np.abs(z))
    cubic = CubicSpline(x, z[:, 3])
    plain1 = _PlainCubic(cubic)
    assert np.max(np.abs(np.array([plain1(a) for a in xs]) - cubic(xs))) < 1e-12 * np.max(np.abs(z))


def test_barycentric_interpolation_is_exact_for_polynomials():
    rng = np.random.default_rng(3)
    coef = rng.normal(size=9)
    x = rng.uniform(0, 1, 50)
    M = interpolation_matrix(9, np.concatenate((x, lobatto(9))))
    values = np.polynomial.polynomial.polyval(lobatto(9), coef)
    np.testing.assert_allclose(M @ values, np.polynomial.polynomial.polyval(np.concatenate((x, lobatto(9))), coef),
                               rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def table(built_fmus):
    from tubular_dea_build.fmus import surrogate_table

    return SurrogateTable.load(surrogate_table())


@pytest.mark.parametrize("aspect_ratio", [2.0, 3.78, 9.76, 20.0])
def test_force_is_the_tables_chebyshev_interpolant_at_the_springs_aspect_ratio(table, aspect_ratio):
    p = TABLE3.with_(L=aspect_ratio * TABLE3.R)
    sur = SurrogateSpring(p, table)
    e_star, patches = table.at_aspect_ratio(aspect_ratio)
    rng = np.random.default_rng(2)
    n_e, n_s = table.t.shape[2:]
    for _ in range(300):
        k = int(rng.integers(2))
        e0, e1 = table.e_range(k, e_star)
        eta, sigma = rng.uniform(), rng.uniform()
        lam_lo, lam_hi, _, t = patches[k]
        We, Ws = interpolation_matrix(n_e, eta)[0], interpolation_matrix(n_s, sigma)[0]
        lo, hi = We @ lam_lo, We @ lam_hi
        lam = lo + s_of_sigma(sigma) * (hi - lo)
        phi = p.voltage_scale * math.sqrt(e0 + eta * (e1 - e0))
        # the hot path's piecewise bicubic on the 64 x 64 Lobatto grid: within 2e-5 of the spectral
        # interpolant, relative to max(|t|, T_FLOOR) (measured: 8e-6 at L/R = 3.78, 1.5e-6 at 16)
        ref = We @ t @ Ws
        assert sur.force(lam * p.L, phi) / p.force_scale == pytest.approx(ref, abs=2e-5 * max(abs(ref), T_FLOOR))
    assert sur.n_solves == 0  # nothing inside the table calls the exact solver
