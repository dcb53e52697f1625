"""The surrogate's plain-float evaluation against scipy's splines it was made from (no FMU)."""
import math

import numpy as np
import pytest
from scipy.interpolate import CubicSpline, RectBivariateSpline

from tubular_dea import TABLE3
from tubular_dea.surrogate import SurrogateSpring, _PlainBicubic, _PlainCubic, build_table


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


@pytest.fixture(scope="module")
def small_surrogate():
    return SurrogateSpring(TABLE3, build_table(TABLE3, ne=8, ns=8))


def test_force_inside_the_table_is_the_spline_of_the_stretch_mapped_between_its_ends(small_surrogate):
    sur = small_surrogate
    tab = sur.table
    lo, hi = CubicSpline(tab.e, tab.lam_lo), CubicSpline(tab.e, tab.lam_hi)
    rng = np.random.default_rng(2)
    for _ in range(200):
        e = rng.uniform(0.0, tab.e[-1])
        s = rng.uniform(0.0, 1.0)
        lam = lo(e) + s * (hi(e) - lo(e))
        phi = TABLE3.voltage_scale * math.sqrt(e)
        expected = TABLE3.force_scale * sur._spline.ev(e, (lam - lo(e)) / (hi(e) - lo(e)))
        assert sur.force(lam * TABLE3.L, phi) == pytest.approx(float(expected), rel=1e-11, abs=1e-14)
    assert sur.n_solves == 0  # nothing inside the table calls the exact solver
