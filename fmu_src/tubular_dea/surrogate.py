"""The surrogate spring: the exact shape's force F_el(x1, Phi) from a table, for any tube with L/R in [2, 20].

The table (:mod:`tubular_dea.surrogate_table`) holds the dimensionless force
t = F_el/(2 pi R H mu) of the full shape (eqs 21-24) on Chebyshev nodes in
(log L/R, e = Phi*^2, sigma: the stretch mapped between the domain's ends,
stretched quadratically at both), in two patches split where the domain's upper end switches from
stretch 2 to the limit point. A :class:`SurrogateSpring` interpolates it once,
at construction, to its own aspect ratio (spectrally, in log L/R) and samples
each patch's Chebyshev interpolant on a fine uniform grid, from which the hot
path evaluates piecewise bicubic polynomials in plain floats (two bisections
and a Horner scheme, about 2 us).

Outside the table: below the lower end (a tension of T_FLOOR, near slack)
the force is continued linearly to zero (the membrane would wrinkle there;
the model does not describe it) and is 0 below; above the upper end, past
e_max, or for an aspect ratio outside the table, the exact solver is called
(``n_solves`` counts it). The table never extrapolates.

The 0-V shape factor k_s(lambda) (:meth:`SurrogateSpring.shape_factor`, :mod:`tubular_dea.shape_factor`)
comes from the table's own k nodes, interpolated to the aspect ratio as the force is and resampled on
RESAMPLE_K Lobatto points of x = sqrt(lambda - 1) in [0, 1] (stretch 1 to 2) for a cubic spline in
plain floats; above stretch 2, or for an aspect ratio outside the table, from the exact spring's
(:class:`~tubular_dea.shape_factor.ExactShapeFactor`).

The membrane's capacitance C(x1, phi) (:meth:`SurrogateSpring.capacitance`) comes from the table's c =
C H/(2 pi eps R L) nodes (the exact shape's integral of r^2 lambda1^2, eqs 21-24), resampled as t is, with
the derivatives of the same piecewise polynomials; its near-slack band and the exact solver beyond the table
as for the force.
"""
from __future__ import annotations

import math
from bisect import bisect_right
from math import acos, sqrt

import numpy as np

from . import capacitance as cap
from . import viscoelastic
from .errors import DomainError, NoPositiveRootError, SlackMembraneError
from .params import TABLE3, Parameters
from .shape import ShapeSolver
from .shape_factor import RESAMPLE_K, U_K, ExactShapeFactor, resampled_cubic  # noqa: F401 -- RESAMPLE_K: native.py's
from .shape_factor import PlainCubic as _PlainCubic
from .springs import EQUILIBRIUM_LAM_LOW, FD_PHI_FLOOR, FD_STEP
from .surrogate_table import (A_RANGE, K_LAM_MAX, K_U_MAX, T_FLOOR, SurrogateTable, interpolation_matrix, lam_of_x,
                              lobatto, shape_factor_at, shape_factor_solver)
from .threads import limit_process

# Lobatto points per patch axis on which the hot path's piecewise polynomials are fitted to the
# Chebyshev interpolant (clustered at the ends, where the force is steepest: near the lower end
# and near e_max; uniform points would need four times as many for the same 2e-6). The domain's
# ends are 1-D and cheap: finely, because an error in lambda_lo shows in the steep force there.
RESAMPLE_ENDS = 512
INV_PI = 1.0 / math.pi
UPPER_SLACK = 1.0 + 1e-12  # x1/L rounds: the upper end's last ulps still belong to the table
RESAMPLE_FORCE = 64
#: Below this s (1 - s) the capacitance's slope in s is taken from the curvature in sigma (the limit
#: dc/ds = +-2 c_sigma_sigma / pi^2 at sigma = 0, 1; relative error about 2 s there) instead of
#: c_sigma / (pi sqrt(s (1 - s))), whose division amplifies the interpolant's slope residue at the end
#: (nonzero: an even function of sigma, fitted on [0, 1] alone) without bound.
C_END_Q = 1e-6


class _Patch:
    """One patch at one aspect ratio: ends and force in plain-float piecewise polynomials."""

    def __init__(self, e0, e1, lam_lo, lam_hi, dt_lo, t, dc_lo, c, n_ends=RESAMPLE_ENDS, n_force=RESAMPLE_FORCE):
        from scipy.interpolate import CubicSpline, RectBivariateSpline

        self.e0, self.e1 = e0, e1
        self.inv_de = 1.0 / (e1 - e0)
        u = lobatto(n_ends)
        Me = interpolation_matrix(t.shape[0], u)
        self.lo = _PlainCubic(CubicSpline(u, Me @ lam_lo))
        self.hi = _PlainCubic(CubicSpline(u, Me @ lam_hi))
        self.dt_lo = _PlainCubic(CubicSpline(u, Me @ dt_lo))
        self.dc_lo = _PlainCubic(CubicSpline(u, Me @ dc_lo))
        u = lobatto(n_force)
        Me, Ms = interpolation_matrix(t.shape[0], u), interpolation_matrix(t.shape[1], u)
        self.t = _PlainBicubic(RectBivariateSpline(u, u, Me @ t @ Ms.T, kx=3, ky=3))
        self.c = _PlainBicubic(RectBivariateSpline(u, u, Me @ c @ Ms.T, kx=3, ky=3))


_TABLES = {}  # sha1 of a table file -> the table: instances share it (each FMU instance has its own copy)
_MAX_SLICES = 8  # per table, the aspect ratios whose patches are kept for the next instance


def _load(path):
    import hashlib
    import io

    data = open(path, "rb").read()
    key = hashlib.sha1(data).hexdigest()
    if key not in _TABLES:
        if len(_TABLES) >= 4:
            _TABLES.clear()
        _TABLES[key] = SurrogateTable.load(io.BytesIO(data))
    return _TABLES[key]


def _slice(table, aspect_ratio):
    """(e_star, patches) of the table at one aspect ratio, kept on the table for later instances.

    The patches are read-only, so instances of the same geometry share them: a
    second instance starts at once and takes no memory of its own for them.
    """
    cache = table.__dict__.setdefault("_slices", {})
    if aspect_ratio not in cache:
        if len(cache) >= _MAX_SLICES:
            cache.clear()
        e_star, data = table.at_aspect_ratio(aspect_ratio)
        cdata = table.c_at_aspect_ratio(aspect_ratio)
        cache[aspect_ratio] = (e_star, tuple(_Patch(*table.e_range(k, e_star), *data[k], *cdata[k]) for k in range(2)))
    return cache[aspect_ratio]


def _k_slice(table, aspect_ratio):
    """The shape factor's cubic at one aspect ratio (x = sqrt(lambda - 1) in [0, 1]), kept as _slice keeps."""
    cache = table.__dict__.setdefault("_k_slices", {})
    if aspect_ratio not in cache:
        if len(cache) >= _MAX_SLICES:
            cache.clear()
        cache[aspect_ratio] = resampled_cubic(table.k_at_aspect_ratio(aspect_ratio), RESAMPLE_K)
    return cache[aspect_ratio]


class SurrogateSpring:
    """F_el(x1, phi) from a :class:`~tubular_dea.surrogate_table.SurrogateTable`; the exact solver outside it.

    ``has_warm_start`` is True: outside the table a call moves the exact solver's warm start.

    Parameters
    ----------
    params : Parameters
    table : SurrogateTable, optional
        The table; or ``path`` to one saved with ``SurrogateTable.save``.
    rtol : float
        Tolerance of the exact solver used outside the table.
    """

    has_warm_start = True

    name = "surrogate"

    def __init__(self, params: Parameters, table: SurrogateTable | None = None, path=None, rtol=1e-10):
        if table is None:
            if path is None:
                raise ValueError("the surrogate needs its table (table= or path=): "
                                 "tubular_dea_build.fmus.surrogate_table() builds it once (about a minute), "
                                 "caches it and returns its path, as the FMU build does")
            table = _load(path)
        self.p = params
        self.table = table
        self.aspect_ratio = params.L / params.R
        self.covered = table.covers(self.aspect_ratio)
        self._fs = params.force_scale
        self._k_e = params.k_e
        self._inv_L = 1.0 / params.L
        self._k_c = 2.0 * math.pi * params.eps * params.R * params.L / params.H  # C = k_c c
        self._e_max = table.e_max if self.covered else -1.0  # uncovered: every call goes to the exact solver
        self._e_star = 0.0
        self._patches = ()
        self._k = None  # the shape factor's cubic in x = sqrt(lambda - 1)/K_U_MAX, inside the table
        self._k_lam_max = K_LAM_MAX * UPPER_SLACK
        self._inv_k_u = 1.0 / K_U_MAX
        if self.covered:
            self._e_star, self._patches = _slice(table, self.aspect_ratio)
            self._k = _k_slice(table, self.aspect_ratio)
        self._k_exact = ExactShapeFactor(params)  # above stretch 2 or outside the table; built when needed
        self._k_rest = self._k(0.0) if self._k is not None else self._k_exact(1.0)
        self._exact = None
        self._rtol = rtol

    @property
    def solver(self):
        if self._exact is None:
            self._exact = ShapeSolver(self.p, rtol=self._rtol)
        return self._exact

    @property
    def n_solves(self) -> int:
        return self._exact.n_solves if self._exact is not None else 0

    def warm_start(self):
        """The exact solver's warm start (None while it has not been needed)."""
        return self._exact.warm_start() if self._exact is not None else None

    def set_warm_start(self, state) -> None:
        if self._exact is not None or state is not None:
            self.solver.set_warm_start(state)

    def _exact_force(self, x1, phi):
        try:
            return self.solver.force(x1, phi)
        except SlackMembraneError:
            return 0.0

    def _patch(self, e):
        return self._patches[0] if e <= self._e_star else self._patches[1]

    def force(self, x1: float, phi: float) -> float:
        e = self._k_e * phi * phi
        if e >= 1.0:
            raise NoPositiveRootError(f"phi = {phi:.6g} V: A = 1 - Phi*^2 <= 0, eq 24 has no positive root")
        if e > self._e_max:
            return self._exact_force(x1, phi)
        lam = x1 * self._inv_L
        P = self._patches[0] if e <= self._e_star else self._patches[1]
        eta = (e - P.e0) * P.inv_de
        lo = P.lo(eta)
        if lam < lo:
            # Near-slack band: continue linearly from the table's lower end to zero.
            t = T_FLOOR + P.dt_lo(eta) * (lam - lo)
            return self._fs * t if t > 0.0 else 0.0
        hi = P.hi(eta)
        if lam > hi * UPPER_SLACK:
            return self._exact_force(x1, phi)
        s = (lam - lo) / (hi - lo)
        return self._fs * P.t(eta, acos(1.0 - 2.0 * s) * INV_PI if s < 1.0 else 1.0)

    def capacitance(self, x1: float, phi: float):
        """(C, dC/dx1, dC/dphi) in F, F/m, F/V: C = 2 pi eps R L c/H from the table's c (eqs 21-24's shape).

        c(lambda, e) is the patch's bicubic in (eta, sigma), as the force's t; its derivatives are the
        bicubic's own (chain rule through sigma(s), s = (lambda - lambda_lo)/(lambda_hi - lambda_lo) and the
        ends' cubics in eta), so one call costs about one force and the C code's ``dea_surrogate_c`` gives
        the same numbers. Within C_END_Q of the ends in s(1 - s) the slope in s is the sigma-curvature limit.
        Below the table's lower end (the near-slack band and below it, where the force is 0) c is continued
        linearly in lambda from its value and the exact slope dc/dlambda at the lower end (``dc_lo``,
        tabulated); not clamped: it stays above 0 for lambda > 0.68 (the highest zero, at L/R = 20, e_max). Above the
        upper end, past e_max or outside the table's aspect ratios: the exact shape's
        (:func:`tubular_dea.capacitance.exact_and_gradient`; the uniform cylinder's where it is slack, as
        :class:`~tubular_dea.springs.ExactSpring`'s).
        """
        e = self._k_e * phi * phi
        if e >= 1.0:
            raise NoPositiveRootError(f"phi = {phi:.6g} V: A = 1 - Phi*^2 <= 0, eq 24 has no positive root")
        if e > self._e_max:
            return self._exact_capacitance(x1, phi)
        lam = x1 * self._inv_L
        P = self._patches[0] if e <= self._e_star else self._patches[1]
        eta = (e - P.e0) * P.inv_de
        lo, lo_eta = _value_slope(P.lo, eta)
        if lam < lo:
            c0, c0_eta, _, _ = P.c.derivatives(eta, 0.0)
            g, g_eta = _value_slope(P.dc_lo, eta)
            c, c_lam, c_eta = c0 + g * (lam - lo), g, c0_eta + g_eta * (lam - lo) - g * lo_eta
        else:
            hi, hi_eta = _value_slope(P.hi, eta)
            if lam > hi * UPPER_SLACK:
                return self._exact_capacitance(x1, phi)
            w = hi - lo
            s = (lam - lo) / w
            if s >= 1.0:
                s = 1.0
            c, c_eta, c_sig, c_sig2 = P.c.derivatives(eta, acos(1.0 - 2.0 * s) * INV_PI)
            q = s * (1.0 - s)
            if q > C_END_Q:
                c_s = c_sig * INV_PI / sqrt(q)
            else:
                c_s = 2.0 * INV_PI * INV_PI * (c_sig2 if s < 0.5 else -c_sig2)
            c_lam = c_s / w
            c_eta -= c_s * (lo_eta * (1.0 - s) + hi_eta * s) / w
        k = self._k_c
        return k * c, k * c_lam * self._inv_L, k * c_eta * P.inv_de * 2.0 * self._k_e * phi

    def _exact_capacitance(self, x1, phi):
        try:
            return cap.exact_and_gradient(self.p, x1, phi, self.solver)
        except SlackMembraneError:
            return cap.cylinder_and_gradient(self.p, x1, phi)

    def _region(self, x1, phi):
        """Which approximation serves (x1, phi): (patch, 'inside' | 'below'), or 'exact'."""
        ends = self.bounds(phi)
        lam = x1 * self._inv_L
        if ends is None or lam > ends[1] * UPPER_SLACK:
            return "exact"
        return (0 if self._k_e * phi * phi <= self._e_star else 1, "below" if lam < ends[0] else "inside")

    def force_and_gradient(self, x1: float, phi: float):
        """(F, dF/dx1, dF/dphi); differences stay on one side of the table's edges and patches."""
        region = self._region(x1, phi)
        if region == "exact":
            try:
                return self.solver.force_and_gradient(x1, phi)
            except SlackMembraneError:
                return 0.0, 0.0, 0.0
        F = self.force(x1, phi)
        dx = FD_STEP * x1
        dp = FD_STEP * max(abs(phi), FD_PHI_FLOOR * self.p.voltage_scale)
        return (F, _one_sided(lambda h: self.force(x1 + h, phi), lambda h: self._region(x1 + h, phi), F, dx, region),
                _one_sided(lambda h: self.force(x1, phi + h), lambda h: self._region(x1, phi + h), F, dp, region))

    def bounds(self, phi: float):
        """(lambda_lo, lambda_hi) of the table at voltage phi, or None where it has none."""
        e = self._k_e * phi * phi
        if not (self.covered and e <= self._e_max):
            return None
        P = self._patch(e)
        eta = (e - P.e0) * P.inv_de
        return P.lo(eta), P.hi(eta)

    def equilibrium(self, F: float, phi: float) -> float:
        from scipy.optimize import brentq

        ends = self.bounds(phi)
        if ends is None or F <= 0.0:
            return self.solver.solve_force(F, phi).x1
        lo, hi = ends
        g = lambda lam: self.force(lam * self.p.L, phi) - F  # noqa: E731
        if g(hi) < 0.0:
            return self.solver.solve_force(F, phi).x1  # above the table: pull-in or stretch > 2
        return self.p.L * brentq(g, max(EQUILIBRIUM_LAM_LOW, lo - 1.0), hi, xtol=1e-14, rtol=1e-14)

    def r_min(self, x1: float, phi: float) -> float:
        try:
            return self.solver.solve_displacement(x1, phi).r_min
        except DomainError:
            return self.p.R

    def shape_factor(self, lam: float) -> float:
        """k_s(lambda) = t_s(lambda, 0)/(lambda - lambda^-3) from the table, a plain float (about 1 us).

        The table's k nodes (exact solves at 0 V on Lobatto points of sqrt(lambda - 1), where
        k_s = 3/4 + c sqrt(lambda - 1) + ... is analytic; :mod:`tubular_dea.surrogate_table`), interpolated
        to the aspect ratio as the force is, then the cubic spline of the resampled interpolant: within
        7e-8 of the exact k_s (6.8e-8 over 200 random points; the interpolation in L/R). The native
        FMU's ``dea_surrogate_k`` evaluates the same numbers the same way (they agree to 1e-15). Above
        stretch 2, or outside the table's aspect ratios, the exact shape factor
        (:class:`~tubular_dea.shape_factor.ExactShapeFactor`, as the force goes to the exact solver
        there; ``shape_factor_solves`` counts its solves). For lambda < 1 (slack) k_s(1) = 3/4: the
        constant continuation.
        """
        if lam <= 1.0:
            return self._k_rest
        k = self._k
        if k is None or not lam <= self._k_lam_max:  # NaN to the exact one, which refuses it
            return self._k_exact(lam)
        x = sqrt(lam - 1.0) * self._inv_k_u
        return k(x if x < 1.0 else 1.0)

    def energy_factor(self):
        """The viscoelastic branches' energy factor lambda -> (rho, rho') (:mod:`tubular_dea.viscoelastic`):
        :func:`~tubular_dea.viscoelastic.rho_cubic` over the table's k nodes at this aspect ratio (RESAMPLE_K
        uniform points of x; the native surrogate computes the same numbers); above stretch 2, or outside
        the table, the exact shape's (:meth:`tubular_dea.springs.ExactSpring.energy_factor`'s, built when
        first needed)."""
        exact = viscoelastic.LazyRho(lambda: viscoelastic.rho_cubic(self._k_exact.curve.nodes, U_K, RESAMPLE_K))
        if self._k is None:
            return exact
        k = self.table.k_at_aspect_ratio(self.aspect_ratio)
        return viscoelastic.rho_cubic(k, K_U_MAX, RESAMPLE_K, beyond=exact)

    @property
    def shape_factor_solves(self) -> int:
        """Exact solves of the shape factor (above stretch 2 or outside the table); not in n_solves."""
        return self._k_exact.n_solves


def _one_sided(f, region_of, f0, h, region):
    """df/dh at 0: central where both neighbours lie in ``region``, else second-order one-sided inside it."""
    if region_of(h) == region and region_of(-h) == region:
        return (f(h) - f(-h)) / (2.0 * h)
    for s in (-1.0, 1.0):
        if region_of(s * h) == region and region_of(2 * s * h) == region:
            return s * (3.0 * f0 - 4.0 * f(s * h) + f(2 * s * h)) / (-2.0 * h)
    return (f(h) - f(-h)) / (2.0 * h)


def _value_slope(q: _PlainCubic, x):
    """(value, slope) of a plain cubic at x (its pieces as PlainCubic.__call__ finds them)."""
    i = min(max(bisect_right(q.x, x) - 1, 0), q.n)
    d = x - q.x[i]
    c0, c1, c2, c3 = q.c[i]
    return ((c0 * d + c1) * d + c2) * d + c3, (3.0 * c0 * d + 2.0 * c1) * d + c2


class _PlainBicubic:
    """A scipy RectBivariateSpline (cubic x cubic) as piecewise bicubic polynomials in plain floats.

    Within each knot span the spline is one bicubic polynomial; its 16
    coefficients are fitted exactly from 4 x 4 samples of the spline at
    build time, so evaluation is two bisections and a Horner scheme (~2 us
    against ~5 us for scipy's ev) with the spline's own values to rounding.
    """

    def __init__(self, spline):
        ux = np.unique(spline.tck[0])
        uy = np.unique(spline.tck[1])
        frac = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0])
        hx, hy = np.diff(ux), np.diff(uy)
        xs = (ux[:-1, None] + hx[:, None] * frac).ravel()
        ys = (uy[:-1, None] + hy[:, None] * frac).ravel()
        V = spline(xs, ys).reshape(len(hx), 4, len(hy), 4)
        Ax = np.linalg.inv(np.vander(frac, 4, increasing=True)[None] * (hx[:, None, None] ** np.arange(4)))
        Ay = np.linalg.inv(np.vander(frac, 4, increasing=True)[None] * (hy[:, None, None] ** np.arange(4)))
        C = np.einsum("iab,ibjc,jdc->ijad", Ax, V, Ay)  # C[i, j, a, d]: coefficient of dx^a dy^d
        self.ux = ux.tolist()
        self.uy = uy.tolist()
        self.C = C.reshape(len(hx), len(hy), 16).tolist()
        self.nx, self.ny = len(hx) - 1, len(hy) - 1

    def __call__(self, x, y):
        i = bisect_right(self.ux, x) - 1
        i = 0 if i < 0 else (self.nx if i > self.nx else i)
        j = bisect_right(self.uy, y) - 1
        j = 0 if j < 0 else (self.ny if j > self.ny else j)
        dx = x - self.ux[i]
        dy = y - self.uy[j]
        c = self.C[i][j]
        p0 = ((c[3] * dy + c[2]) * dy + c[1]) * dy + c[0]
        p1 = ((c[7] * dy + c[6]) * dy + c[5]) * dy + c[4]
        p2 = ((c[11] * dy + c[10]) * dy + c[9]) * dy + c[8]
        p3 = ((c[15] * dy + c[14]) * dy + c[13]) * dy + c[12]
        return ((p3 * dx + p2) * dx + p1) * dx + p0

    def derivatives(self, x, y):
        """(f, df/dx, df/dy, d2f/dy2) at (x, y): the same piece and Horner scheme as __call__."""
        i = bisect_right(self.ux, x) - 1
        i = 0 if i < 0 else (self.nx if i > self.nx else i)
        j = bisect_right(self.uy, y) - 1
        j = 0 if j < 0 else (self.ny if j > self.ny else j)
        dx = x - self.ux[i]
        dy = y - self.uy[j]
        c = self.C[i][j]
        p0 = ((c[3] * dy + c[2]) * dy + c[1]) * dy + c[0]
        p1 = ((c[7] * dy + c[6]) * dy + c[5]) * dy + c[4]
        p2 = ((c[11] * dy + c[10]) * dy + c[9]) * dy + c[8]
        p3 = ((c[15] * dy + c[14]) * dy + c[13]) * dy + c[12]
        q0 = (3.0 * c[3] * dy + 2.0 * c[2]) * dy + c[1]
        q1 = (3.0 * c[7] * dy + 2.0 * c[6]) * dy + c[5]
        q2 = (3.0 * c[11] * dy + 2.0 * c[10]) * dy + c[9]
        q3 = (3.0 * c[15] * dy + 2.0 * c[14]) * dy + c[13]
        r0 = 3.0 * 2.0 * c[3] * dy + 2.0 * c[2]
        r1 = 3.0 * 2.0 * c[7] * dy + 2.0 * c[6]
        r2 = 3.0 * 2.0 * c[11] * dy + 2.0 * c[10]
        r3 = 3.0 * 2.0 * c[15] * dy + 2.0 * c[14]
        return (((p3 * dx + p2) * dx + p1) * dx + p0, (3.0 * p3 * dx + 2.0 * p2) * dx + p1,
                ((q3 * dx + q2) * dx + q1) * dx + q0, ((r3 * dx + r2) * dx + r1) * dx + r0)


# -- accuracy against the exact solver ---------------------------------------------------------
EDGE_FRACTION = 0.01  # the edge points lie within this fraction of an edge of the domain


def _draw(rng, n, n_edge, aspect_ratios, e_max):
    """Points (a, e, s): uniform in the domain, then n_edge near its six edges (two per coordinate)."""
    a_lo, a_hi = A_RANGE
    pts = []
    for k in range(n + n_edge):
        u = rng.uniform(size=3)
        if k >= n:  # one coordinate within EDGE_FRACTION of one of its ends
            c = (k - n) % 6
            f = EDGE_FRACTION * rng.uniform()
            u[c // 2] = f if c % 2 == 0 else 1.0 - f
        a = aspect_ratios[k % len(aspect_ratios)] if aspect_ratios else a_lo + u[0] * (a_hi - a_lo)
        pts.append((a, u[1] * e_max, u[2]))
    return pts


def _point_errors(args):
    """Errors at one point: (F, dF/dx1, dF/dphi, C, dC/dx1, dC/dphi), dimensionless, relative to the bounds'
    scales (:func:`accuracy`)."""
    table, a, e, s = args
    p = TABLE3.with_(L=a * TABLE3.R)
    sur = SurrogateSpring(p, table)
    phi = p.voltage_scale * math.sqrt(e)
    lo, hi = sur.bounds(phi)
    x1 = (lo + s * (hi - lo)) * p.L
    solver = ShapeSolver(p)
    try:
        ex = solver.solve_displacement(x1, phi, warm=False)
    except DomainError:
        return None
    F, dx, dp = sur.force_and_gradient(x1, phi)
    fs, L, vs, k = p.force_scale, p.L, p.voltage_scale, sur._k_c
    t_ex, dl_ex, dp_ex = ex.F / fs, ex.dF_dx1 * L / fs, ex.dF_dphi * vs / fs
    # the capacitance of the same cold shape (both calls start from it: no other solve)
    c_ex = cap.exact(p, x1, phi, solver) / k
    _, cl_ex, cp_ex = cap.exact_and_gradient(p, x1, phi, solver)
    cl_ex, cp_ex = cl_ex * L / k, cp_ex * vs / k
    C, cx, cp = sur.capacitance(x1, phi)
    return (a, e, s, abs(F / fs - t_ex) / max(abs(t_ex), T_FLOOR),
            abs(dx * L / fs - dl_ex) / max(abs(dl_ex), 1.0), abs(dp * vs / fs - dp_ex) / max(abs(dp_ex), 1.0),
            abs(C / k - c_ex) / abs(c_ex), abs(cx * L / k - cl_ex) / max(abs(cl_ex), 1.0),
            abs(cp * vs / k - cp_ex) / max(abs(cp_ex), 1.0))


def accuracy(table, n=2000, n_edge=200, seed=0, aspect_ratios=None, processes=2):
    """Largest errors of the surrogate against the exact solver (cold, rtol 1e-10) at random points.

    Points are uniform in (L/R, e, s) over the table's domain, plus ``n_edge``
    within 1 % of one of its six edges; with ``aspect_ratios`` the points
    cycle through those L/R instead. Errors are dimensionless: the force
    relative to max(|t|, T_FLOOR) (T_FLOOR: 2.1 gf for Table 3), the stiffness
    dt/dlambda and the voltage gain dt/dPhi* relative to max(|exact|, 1); the capacitance c = C H/(2 pi eps
    R L) (``capacitance``, against :func:`tubular_dea.capacitance.exact`) relative to |c| (about 1 or more),
    dc/dlambda and dc/dPhi* (``capacitance_stretch``, ``capacitance_voltage``, against
    :func:`~tubular_dea.capacitance.exact_and_gradient`) relative to max(|exact|, 1).
    Returns a dict of the largest of each and where it occurred.
    """
    rng = np.random.default_rng(seed)
    jobs = [(table, *pt) for pt in _draw(rng, n, n_edge, aspect_ratios, table.e_max)]
    if processes > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(processes, initializer=limit_process) as pool:
            rows = [r for r in pool.map(_point_errors, jobs, chunksize=16) if r is not None]
    else:
        rows = [r for r in map(_point_errors, jobs) if r is not None]
    out = {"points": len(rows)}
    for k, name in enumerate(("force", "stiffness", "voltage_gain", "capacitance", "capacitance_stretch",
                              "capacitance_voltage"), start=3):
        worst = max(rows, key=lambda r: r[k])
        out[name] = worst[k]
        out[name + "_at"] = dict(aspect_ratio=worst[0], e=worst[1], s=worst[2])
    return out


def _k_point_error(args):
    """The surrogate's shape factor at (L/R, lambda) against a direct exact solve: (a, lambda, relative error)."""
    table, a, lam = args
    p = TABLE3.with_(L=a * TABLE3.R)
    x = sqrt(lam - 1.0) * (1.0 / K_U_MAX)
    k = _k_slice(table, a)(x if x < 1.0 else 1.0)  # SurrogateSpring.shape_factor's arithmetic inside the table
    exact = float(shape_factor_at(shape_factor_solver(p), [lam])[0])
    return a, lam, abs(k - exact) / exact


def shape_factor_accuracy(table, n=200, seed=0, x_min=0.01, processes=2):
    """Largest relative error of the surrogate's shape factor k_s against direct exact solves at 0 V.

    Points: L/R log-uniform over the table's range, x = sqrt(lambda - 1) uniform in [x_min, 1]
    (stretches from 1 + x_min^2 = 1.0001 to 2, denser near 1); the exact k_s is t/(lambda - lambda^-3)
    from a cold solve at rtol 1e-12. Returns {"points", "k", "k_at": {aspect_ratio, lam}}.
    """
    rng = np.random.default_rng(seed)
    lo, hi = A_RANGE
    a = np.exp(rng.uniform(math.log(lo), math.log(hi), n))
    lam = lam_of_x(rng.uniform(x_min, 1.0, n), K_U_MAX)
    jobs = [(table, float(ai), float(li)) for ai, li in zip(a, lam)]
    if processes > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(processes, initializer=limit_process) as pool:
            rows = list(pool.map(_k_point_error, jobs, chunksize=16))
    else:
        rows = [_k_point_error(j) for j in jobs]
    worst = max(rows, key=lambda r: r[2])
    return {"points": len(rows), "k": worst[2], "k_at": dict(aspect_ratio=worst[0], lam=worst[1])}
