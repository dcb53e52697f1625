"""The surrogate's capacitance (issue 28): its table's c = C H/(2 pi eps R L) against the exact solver, the
envelope theorem dF_el/dphi = -phi dC/dx1 on the surrogate's own outputs, and the native C
(dea_surrogate.c compiled here with the generated headers, called through ctypes) against the Python one."""
from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from tubular_dea import TABLE1, TABLE3
from tubular_dea import capacitance as cap
from tubular_dea.surrogate import SurrogateSpring, accuracy
from tubular_dea.surrogate_table import A_RANGE

pytestmark = pytest.mark.fmu  # the surrogate's table is a build product

C_BOUND = 1e-4  # the issue's: c within 1e-4 of the exact integral (relative; c >= about 1)
GRADIENT_BOUND = 3e-3  # dc/dlambda, dc/dPhi* of max(|exact|, 1); measured 1.0e-3 / 3.8e-4 over 2200 points


def test_against_the_exact_solver_for_table1_table3_and_two_random_geometries(table):
    # as the force's test (tests/test_surrogate.py): a quarter of the build's 2200 points, on four tubes
    rng = np.random.default_rng(28)
    ratios = [TABLE1.L / TABLE1.R, TABLE3.L / TABLE3.R, *rng.uniform(*A_RANGE, size=2)]
    acc = accuracy(table, n=4 * 60, n_edge=4 * 12, seed=28, aspect_ratios=ratios)
    assert acc["points"] >= 280
    assert acc["capacitance"] <= C_BOUND, acc
    assert acc["capacitance_stretch"] <= GRADIENT_BOUND, acc
    assert acc["capacitance_voltage"] <= GRADIENT_BOUND, acc


@pytest.mark.parametrize("p", [TABLE3, TABLE1], ids=["table3", "table1"])
def test_the_undeformed_tube_is_the_cylinders_and_slack_continues_linearly(table, p):
    # at 0 V and lambda = 1 the shape is the undeformed tube: C = 2 pi eps R L / H (the closed form); below
    # the table's lower end the continuation is a straight line in x1 (second differences vanish)
    sur = SurrogateSpring(p, table)
    assert sur.capacitance(p.L, 0.0)[0] == pytest.approx(cap.cylinder(p, p.L), rel=1e-6)
    lo = sur.bounds(2000.0)[0] * p.L
    xs = [lo * (1.0 - f) for f in (0.01, 0.02, 0.03)]
    C = [sur.capacitance(x, 2000.0) for x in xs]
    assert C[0][0] - 2 * C[1][0] + C[2][0] == pytest.approx(0.0, abs=1e-12 * C[1][0])
    assert C[0][1] == C[2][1] and C[1][0] < cap.exact(p, lo, 2000.0)


@pytest.mark.parametrize("p", [TABLE3, TABLE1], ids=["table3", "table1"])
@pytest.mark.parametrize("s, e_frac", [(0.02, 0.01), (0.1, 0.05), (0.5, 0.2), (0.9, 0.4), (0.3, 0.7), (0.7, 0.95)])
def test_the_envelope_theorem_on_the_surrogates_own_outputs(table, p, s, e_frac):
    # dF_el/dphi = -phi dC/dx1 holds for the exact shapes (tests/test_capacitance.py); here both sides are
    # the table's, at s of the way between its ends and e = e_frac e_max: dF/dphi from force_and_gradient
    # (differences), dC/dx1 from capacitance (the bicubic's slope). t and c are interpolated apart, so they
    # agree to the interpolants' derivative errors, not to rounding: measured up to 1.1e-5 of
    # max(|dF/dphi|, force scale/voltage scale) here (6e-4 at s = 0.999, where both slopes degrade).
    sur = SurrogateSpring(p, table)
    phi = p.voltage_scale * math.sqrt(e_frac * table.e_max)
    lo, hi = sur.bounds(phi)
    x1 = (lo + s * (hi - lo)) * p.L
    _, _, dF_dphi = sur.force_and_gradient(x1, phi)
    _, dC_dx1, _ = sur.capacitance(x1, phi)
    scale = max(abs(dF_dphi), p.force_scale / p.voltage_scale)
    assert abs(dF_dphi + phi * dC_dx1) <= 1e-4 * scale
    assert sur.n_solves == 0


def test_beyond_the_table_the_exact_shape_serves(table):
    p = TABLE3
    sur = SurrogateSpring(p, table)
    phi = 6000.0
    x1 = 2.05 * p.L  # above stretch 2
    got = sur.capacitance(x1, phi)
    ref = cap.exact_and_gradient(p, x1, phi)
    assert got == pytest.approx(ref, rel=1e-9) and sur.n_solves > 0


@pytest.mark.parametrize("ratio", [2.0, TABLE1.L / TABLE1.R, TABLE3.L / TABLE3.R, 14.3, 20.0])
def test_native_surrogate_is_the_python_surrogates_to_rounding(table, native_surrogate, ratio):
    # the same piecewise polynomials and the same operations; the resampling's sums run in another order
    # (BLAS in Python, loops in C) and Python fits each piece's coefficients from samples (_PlainBicubic),
    # C builds them from the splines: c agrees to 1.5e-13 of max(|c|, 1); its slopes next to the ends, where
    # the slope in s is the piece's second derivative in sigma (rounding / h^2, h = 6e-4 the end spacing),
    # to 2.4e-7 (at s = 1e-12; 1e-10 inside), far below the interpolation's own error there (1e-3 to 1e-2)
    from tubular_dea.surrogate import UPPER_SLACK

    p = TABLE3.with_(L=ratio * TABLE3.R)
    sur = SurrogateSpring(p, table)
    k, k_e = sur._k_c, p.eps / (p.mu * p.H * p.H)
    s = native_surrogate.dea_surrogate_new(ratio)
    assert s
    out = (ctypes.c_double * 3)()
    rng = np.random.default_rng(5)
    try:
        for i in range(300):
            e = table.e_max * (rng.uniform() if i % 5 else rng.choice([0.0, 1e-9, 0.5, 1.0 - 1e-12]))
            phi = p.voltage_scale * math.sqrt(e)
            lo, hi = sur.bounds(phi)
            e = k_e * phi * phi  # the spring's own e, which both are then given
            # inside, below, next to both ends (where the slope in s is the curvature's limit), at the top; not
            # at lo itself, where an ulp of lo decides between the band's slope and the bicubic's
            f = [rng.uniform(), rng.uniform(-0.05, 0.0), 1e-9 * rng.uniform(), 1.0 - 1e-9 * rng.uniform(), 1.0,
                 1e-12][i % 6]
            lam = lo + f * (hi - lo) if i % 6 != 4 else hi * (0.5 + 0.5 * UPPER_SLACK)  # within the slack
            assert native_surrogate.dea_surrogate_c(s, lam, e, out) == 0, (lam, e)
            C, dx, dp = sur.capacitance(lam * p.L, phi)
            want = (C / k, dx * p.L / k, dp / (k * 2.0 * k_e * phi) if phi else None)
            for j in range(3 if phi else 2):
                assert out[j] == pytest.approx(want[j], abs=(1e-12 if j == 0 else 1e-6) * max(abs(want[j]), 1.0)), \
                    (i, j, lam, e)
        phi = p.voltage_scale * math.sqrt(0.2)
        e = k_e * phi * phi
        for lam, e_ in ((sur.bounds(phi)[1] * (1 + 1e-9), e), (1.2, table.e_max * (1 + 1e-12))):  # no answer in C
            out[0] = -1.0
            assert native_surrogate.dea_surrogate_c(s, lam, e_, out) == 1 and out[0] == -1.0
    finally:
        native_surrogate.dea_surrogate_free(s)
