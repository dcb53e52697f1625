"""The 0-V shape factor k_s(lambda) of a spring: the viscoelastic branches' force on each shape model.

On the uniform cylinder (lambda = x1/L) a Maxwell branch pulls with F_n = 2 pi R H G_n (lambda a1 - a3
lambda^-3) (:mod:`tubular_dea.viscoelastic`); for the other shape models it is lumped as
F_n = 2 pi R H G_n k_s(lambda) (lambda a1 - a3 lambda^-3) with

    k_s(lambda) = t_s(lambda, 0) / (lambda - lambda^-3),

t_s(lambda, 0) = F_el(lambda L, 0)/(2 pi R H mu) the spring's dimensionless force at zero voltage, so that
an unstrained branch (a1 = a3 = 1) pulls exactly as the shape does at 0 V, scaled by G_n/mu. It depends
on lambda and L/R only. Numerator and denominator vanish at lambda = 1, so k_s is never formed by
dividing there:

* cylinder: t = lambda - lambda^-3, k = 1;
* free uniaxial state: t = lambda - lambda^-2, k_u = lambda (lambda^2 + lambda + 1)/((lambda + 1)(lambda^2 + 1))
  (:func:`tubular_dea.closed_form.uniaxial_shape_factor`), k_u(1) = 3/4;
* full shape (:class:`ExactShapeFactor` here, and the surrogate's table,
  :mod:`tubular_dea.surrogate_table`): the middle of the tube is in the free uniaxial state, and a
  boundary layer at each disk, where r = R is held, carries the radius back to R. Its width ell follows
  from the hoop balance: the hoop stress, of order mu (lambda - 1), is held by the meridional tension,
  of order mu (lambda - 1), times the meridian's curvature, of order (lambda - 1) R/ell^2, so
  ell ~ R sqrt(lambda - 1). As lambda -> 1 the layers vanish and k_s(1) = 3/4 at every aspect ratio
  (the small-strain modulus in uniaxial tension, 3 mu, over the cylinder's 4 mu; also t_s'(1)/4), but
  the layers' share of the length gives k_s = 3/4 + c sqrt(lambda - 1) + O(lambda - 1), c about
  0.47 R/L (measured from L/R = 2 to 40): k_s is continuous at 1 with an infinite slope there,
  dk_s/dlambda ~ c/(2 sqrt(lambda - 1)). It is analytic in u = sqrt(lambda - 1) (its Chebyshev
  coefficients in u decay geometrically), so it is interpolated in x = u/u_max on [0, 1]: Lobatto
  points, k = 3/4 at x = 0 (no solve), exact solves at e = 0 at the others.

Below lambda = 1 (the membrane shortened below its length: slack in the elastic model) every spring
returns k_s(1), the constant continuation.

The hot path evaluates a not-a-knot cubic spline (:class:`PlainCubic`) through the Chebyshev interpolant
resampled on a fine Lobatto grid in x, in plain floats: a square root, a bisection and a Horner scheme
(about 1 us).
"""
from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

from .chebyshev import cheb_coefficients
from .closed_form import SHAPE_FACTOR_AT_REST
from .surrogate_table import interpolation_matrix, lam_of_x, lobatto, shape_factor_at, shape_factor_solver

#: The exact spring's shape factor is interpolated on [1, LAM_K] (above it: one exact solve per call).
#: Points in x = sqrt(lambda - 1) on [0, 1] of the shape factor's cubic: within 1e-10 of the
#: Chebyshev interpolant at L/R in [2, 20] (the interpolation in L/R costs more: 7e-8).
RESAMPLE_K = 257
LAM_K = 3.0
U_K = math.sqrt(LAM_K - 1.0)
#: Lobatto nodes in x: from K_NODES_START, doubled (the nodes nest, each solve is kept) until the tail of
#: the Chebyshev coefficients (their last quarter) is below K_TAIL_TOL, at most K_NODES_MAX (the first
#: node above 1 is then at lambda - 1 = 5e-8, where t carries 8 digits; below L/R = 1 the tail stays
#: above the tolerance: 1e-8 at L/R = 0.1, ``error_estimate`` says so).
K_NODES_START = 33
K_NODES_MAX = 129
K_TAIL_TOL = 1e-10
#: The hot path's cubic: RESAMPLE_START Lobatto points in x, doubled until it is within RESAMPLE_TOL of
#: the Chebyshev interpolant at the midpoints between them (257 at L/R >= 2, 4097 at L/R = 0.1).
RESAMPLE_START = 257
RESAMPLE_MAX = 16385
RESAMPLE_TOL = 1e-11


class PlainCubic:
    """A scipy CubicSpline evaluated in plain floats (the hot path: ~1 us, not ~5 us)."""

    def __init__(self, spline):
        self.x = np.asarray(spline.x, dtype=float).tolist()
        self.c = np.asarray(spline.c.T, dtype=float).tolist()
        self.n = len(self.x) - 2

    def __call__(self, x):
        i = min(max(bisect_right(self.x, x) - 1, 0), self.n)
        d = x - self.x[i]
        c0, c1, c2, c3 = self.c[i]
        return ((c0 * d + c1) * d + c2) * d + c3


def resampled_cubic(nodes, n_fine: int) -> PlainCubic:
    """The Chebyshev interpolant through values at the Lobatto points of [0, 1] as a not-a-knot cubic
    through its values at n_fine Lobatto points (the surrogate's resampling; the native C mirrors it)."""
    from scipy.interpolate import CubicSpline

    u = lobatto(n_fine)
    return PlainCubic(CubicSpline(u, interpolation_matrix(len(nodes), u) @ np.asarray(nodes, dtype=float)))


def chebyshev_tail(nodes) -> float:
    """Largest |Chebyshev coefficient| of the last quarter of the interpolant through Lobatto values."""
    c = cheb_coefficients(np.asarray(nodes, dtype=float))
    return float(np.max(np.abs(c[-max(2, len(c) // 4):])))


def fit_cubic(nodes, start=RESAMPLE_START, n_max=RESAMPLE_MAX, tol=RESAMPLE_TOL):
    """(cubic, its largest difference from the Chebyshev interpolant at the fine grid's midpoints):
    resampled on start, 2 start - 1, ... Lobatto points until that difference is below tol."""
    n = start
    while True:
        cubic = resampled_cubic(nodes, n)
        u = np.asarray(cubic.x)
        mid = 0.5 * (u[1:] + u[:-1])
        ref = interpolation_matrix(len(nodes), mid) @ np.asarray(nodes, dtype=float)
        err = float(np.max(np.abs(np.array([cubic(m) for m in mid.tolist()]) - ref)))
        if err <= tol or 2 * n - 1 > n_max:
            return cubic, err
        n = 2 * n - 1


class _Curve:
    """What a build made, shared by every spring of the same L/R: nodes, cubic, a warm start at LAM_K."""

    def __init__(self, nodes, tail, cubic, resample_error, anchor, solves):
        self.nodes, self.tail, self.cubic, self.resample_error = nodes, tail, cubic, resample_error
        self.anchor, self.solves = anchor, solves


_CURVES = {}  # solver.half (L/2R) -> _Curve
_MAX_CURVES = 16


def _build(params):
    """k on [1, LAM_K] at params' L/R: Lobatto nodes doubled until the tail is small, then the cubic."""
    solver = shape_factor_solver(params)
    n = K_NODES_START
    nodes = np.empty(n)
    nodes[0] = SHAPE_FACTOR_AT_REST
    x = lobatto(n)
    nodes[:0:-1] = shape_factor_at(solver, lam_of_x(x[:0:-1], U_K))
    tail = chebyshev_tail(nodes)
    while tail > K_TAIL_TOL and 2 * n - 1 <= K_NODES_MAX:
        n = 2 * n - 1
        finer = np.empty(n)
        finer[::2] = nodes
        x = lobatto(n)
        finer[-2::-2] = shape_factor_at(solver, lam_of_x(x[-2::-2], U_K))  # the new (odd) nodes, top down
        nodes = finer
        tail = chebyshev_tail(nodes)
    cubic, err = fit_cubic(nodes)
    solver.solve_zeta(LAM_K * solver.half, 0.0, warm=False)  # the direct solves' warm start
    return _Curve(nodes, tail, cubic, err, solver.warm_start(), solver.n_solves)


class ExactShapeFactor:
    """k_s(lambda) of the full shape (eqs 21-24) at one aspect ratio: the exact spring's shape factor.

    Built at the first call that needs it (0.2-0.3 s from L/R = 0.1 to 20, 0.5 s at 40, on one core;
    shared by every instance of the same L/R): on [1, LAM_K] from exact solves at e = 0 on Lobatto points of
    x = sqrt(lambda - 1)/sqrt(LAM_K - 1) (see the module's docstring), evaluated by a cubic spline in
    plain floats; above LAM_K by one exact solve per call, t/(lambda - lambda^-3), warm-started from
    the same stored shape at LAM_K each time (so a value depends on lambda alone, never on the calls
    before it). Its solver is its own: the spring's warm start is never moved.

    Parameters
    ----------
    params : Parameters
        Only L/R enters (at e = 0 the dimensionless shape depends on nothing else).

    Attributes
    ----------
    error_estimate : float
        The Chebyshev tail of the nodes plus the cubic's difference from their interpolant: 6e-12 to
        8e-12 at L/R from 2 to 40 (1.4e-8 at L/R = 0.1, where 129 nodes do not reach the tail's
        tolerance). Measured against cold exact solves at 40 random stretches in [1.002, LAM_K]: relative
        errors of 8e-12 or less at L/R from 2 to 40, 7e-11 at 0.5, 3e-9 at 0.1.
    n_solves : int
        Exact solves made (the build's, the direct ones above LAM_K).
    """

    def __init__(self, params):
        self.p = params
        self.half = 0.5 * params.L / params.R
        self.lam_max = LAM_K
        self._inv_u = 1.0 / U_K
        self._curve = None
        self._direct = None
        self._direct_solves = 0

    def _get(self):
        c = _CURVES.get(self.half)
        if c is None:
            if len(_CURVES) >= _MAX_CURVES:
                _CURVES.clear()
            c = _CURVES[self.half] = _build(self.p)
        self._curve = c
        return c

    @property
    def curve(self) -> _Curve:
        return self._curve or self._get()

    @property
    def error_estimate(self) -> float:
        c = self.curve
        return c.tail + c.resample_error

    @property
    def n_solves(self) -> int:
        return (self._curve.solves if self._curve is not None else 0) + self._direct_solves

    def __call__(self, lam: float) -> float:
        """k_s(lambda), a plain float; k_s(1) = 3/4 for lambda <= 1 (slack: the constant continuation)."""
        if lam <= 1.0:
            return SHAPE_FACTOR_AT_REST
        if lam <= LAM_K:
            c = self._curve or self._get()
            return c.cubic(math.sqrt(lam - 1.0) * self._inv_u)
        return self.direct(lam)  # NaN too: refused there

    def direct(self, lam: float) -> float:
        """k_s(lambda) from one exact solve, t/(lambda - lambda^-3), warm from the stored shape at LAM_K
        (for lambda well above 1: near 1 the division loses the digits of lambda - 1)."""
        if not math.isfinite(lam):
            raise ValueError(f"stretch must be finite, got {lam!r}")
        c = self.curve
        if self._direct is None:
            self._direct = shape_factor_solver(self.p)
        self._direct.set_warm_start(c.anchor)
        self._direct_solves += 1
        st = self._direct.solve_zeta(lam * self.half, 0.0, sensitivities=False)
        return st.t / (lam - lam ** -3)
