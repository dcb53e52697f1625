"""Surrogate of the exact spring: a table of displacement-controlled solutions with a smooth interpolant.

Dimensionless, the membrane force t = F_el/(2 pi R H mu) of the full shape
(eqs 21-24, neo-Hookean) depends only on the stretch lambda = x1/L, on
e = Phi*^2 = eps Phi^2/(mu H^2) and on the aspect ratio L/R: one table serves
every R, H, mu and eps with the same L/R.

Domain of the table, for each e on a grid in [0, e_max]:

* lower end lambda_lo(e): where the tension is ``t_floor`` (a load of about
  1 gf for Table 3), solved as a force-controlled problem; below it the shape
  approaches the slack state, where it turns singular (it folds flat at the
  disks), and the force is continued linearly to zero (the membrane would
  wrinkle there; the model does not describe it) and is 0 below;
* upper end lambda_hi(e): stretch 2, or the limit point (pull-in) where it
  comes first; beyond it the surrogate defers to the exact solver.

In between, t is tabulated at Chebyshev points of s = (lambda - lambda_lo)/(lambda_hi - lambda_lo)
and interpolated by a bicubic spline in (s, e); lambda_lo and lambda_hi by
cubic splines in e. Outside [0, e_max] the exact solver is called too.
"""
from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

from .closed_form import uniaxial_pull_in_e
from .errors import ConvergenceError, DomainError, NoPositiveRootError, SlackMembraneError
from .params import Parameters
from .shape import ShapeSolver
from .springs import central_gradient

T_FLOOR = 0.01  # dimensionless tension at the lower end (0.01 * 2 pi R H mu = 2.1 gf for Table 3)


@dataclass
class SurrogateTable:
    aspect_ratio: float
    e: np.ndarray  # (ne,)
    s: np.ndarray  # (ns,)
    lam_lo: np.ndarray  # (ne,)
    lam_hi: np.ndarray  # (ne,)
    dt_lo: np.ndarray  # (ne,) dt/dlambda at lambda_lo
    t: np.ndarray  # (ne, ns)

    def save(self, path):
        np.savez(path, aspect_ratio=self.aspect_ratio, e=self.e, s=self.s, lam_lo=self.lam_lo,
                 lam_hi=self.lam_hi, dt_lo=self.dt_lo, t=self.t)

    @classmethod
    def load(cls, path):
        d = np.load(path)
        return cls(float(d["aspect_ratio"]), d["e"], d["s"], d["lam_lo"], d["lam_hi"], d["dt_lo"], d["t"])


def build_table(params: Parameters, ne=40, ns=40, progress=None) -> SurrogateTable:
    """Tabulate the exact solver (rtol 1e-10) over the domain described in the module docstring."""
    solver = ShapeSolver(params)
    fs = params.force_scale
    e_max = 0.98 * uniaxial_pull_in_e(T_FLOOR)
    # Chebyshev-spaced in e: the domain narrows and the shapes sharpen towards e_max.
    es = e_max * 0.5 * (1.0 - np.cos(np.pi * np.arange(ne) / (ne - 1)))
    s_nodes = 0.5 * (1.0 - np.cos(np.pi * np.arange(ns) / (ns - 1)))
    lam_lo, lam_hi, dt_lo = (np.empty(ne) for _ in range(3))
    t = np.empty((ne, ns))
    vs = params.voltage_scale
    L = params.L
    for j, e in enumerate(es):
        phi = vs * math.sqrt(e)
        lo = solver.solve_force(T_FLOOR * fs, phi)
        lam_lo[j] = lo.x1 / L
        dt_lo[j] = lo.dF_dx1 * L / fs
        hi = 2.0
        if e > 0.0:
            try:
                _, x_fold = solver.limit_point(phi)
                if x_fold / L < hi:
                    hi = x_fold / L
            except ConvergenceError:
                pass  # no limit point below stretch 3
        lam_hi[j] = hi
        for i, s in enumerate(s_nodes):
            lam = lam_lo[j] + s * (hi - lam_lo[j])
            t[j, i] = solver.force(lam * L, phi) / fs
        if progress is not None:
            progress(j + 1, ne)
    return SurrogateTable(params.L / params.R, es, s_nodes, lam_lo, lam_hi, dt_lo, t)


class SurrogateSpring:
    """F_el(x1, phi) from a :class:`SurrogateTable`; the exact solver outside it."""

    name = "surrogate"

    def __init__(self, params: Parameters, table: SurrogateTable | None = None, path=None, rtol=1e-10):
        from scipy.interpolate import CubicSpline, RectBivariateSpline

        self.p = params
        if table is None and path is not None:
            table = SurrogateTable.load(path)
        if table is None or abs(table.aspect_ratio / (params.L / params.R) - 1.0) > 1e-9:
            table = build_table(params)
        self.table = table
        self._fs = params.force_scale
        self._k_e = params.eps / (params.mu * params.H * params.H)
        self._inv_L = 1.0 / params.L
        self._e_max = float(table.e[-1])
        self._spline = RectBivariateSpline(table.e, table.s, table.t, kx=3, ky=3)
        self._lo = _PlainCubic(CubicSpline(table.e, table.lam_lo))
        self._hi = _PlainCubic(CubicSpline(table.e, table.lam_hi))
        self._dlo = _PlainCubic(CubicSpline(table.e, table.dt_lo))
        self._bicubic = _PlainBicubic(self._spline)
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

    def force(self, x1: float, phi: float) -> float:
        e = self._k_e * phi * phi
        if e >= 1.0:
            raise NoPositiveRootError(f"phi = {phi:.6g} V: A = 1 - Phi*^2 <= 0, eq 24 has no positive root")
        lam = x1 * self._inv_L
        if e > self._e_max:
            return self._exact_force(x1, phi)
        lo = self._lo(e)
        if lam < lo:
            # Near-slack band: continue linearly from the table's lower end to zero.
            t = T_FLOOR + self._dlo(e) * (lam - lo)
            return self._fs * t if t > 0.0 else 0.0
        hi = self._hi(e)
        if lam > hi:
            return self._exact_force(x1, phi)
        s = (lam - lo) / (hi - lo)
        return self._fs * self._bicubic(e, s)

    def force_and_gradient(self, x1: float, phi: float):
        return central_gradient(self.force, x1, phi, self.p.voltage_scale)

    def equilibrium(self, F: float, phi: float) -> float:
        from scipy.optimize import brentq

        e = self._k_e * phi * phi
        if e > self._e_max or F <= 0.0:
            return self.solver.solve_force(F, phi).x1
        lo, hi = float(self._lo(e)), float(self._hi(e))
        g = lambda lam: self.force(lam * self.p.L, phi) - F  # noqa: E731
        a = 1e-3
        if g(hi) < 0.0:
            return self.solver.solve_force(F, phi).x1  # above the table: pull-in or stretch > 2
        return self.p.L * brentq(g, max(a, lo - 1.0), hi, xtol=1e-14, rtol=1e-14)

    def r_min(self, x1: float, phi: float) -> float:
        try:
            return self.solver.solve_displacement(x1, phi).r_min
        except DomainError:
            return self.p.R

    def worst_error(self, n=200, seed=0):
        """Largest |F_surrogate - F_exact| over random points inside the table (N, and relative)."""
        rng = np.random.default_rng(seed)
        solver = ShapeSolver(self.p)
        worst_abs = worst_rel = 0.0
        for _ in range(n):
            e = rng.uniform(0.0, self._e_max)
            lo, hi = float(self._lo(e)), float(self._hi(e))
            lam = rng.uniform(lo, hi)
            phi = self.p.voltage_scale * math.sqrt(e)
            try:
                F_ex = solver.force(lam * self.p.L, phi, warm=False)
            except DomainError:
                continue
            err = abs(self.force(lam * self.p.L, phi) - F_ex)
            worst_abs = max(worst_abs, err)
            worst_rel = max(worst_rel, err / max(F_ex, T_FLOOR * self._fs))
        return worst_abs, worst_rel


class _PlainCubic:
    """A scipy CubicSpline evaluated in plain floats (the hot path: ~1 us, not ~5 us)."""

    def __init__(self, spline):
        self.x = [float(v) for v in spline.x]
        self.c = [[float(v) for v in col] for col in spline.c.T]
        self.n = len(self.x) - 2

    def __call__(self, x):
        i = min(max(bisect_right(self.x, x) - 1, 0), self.n)
        d = x - self.x[i]
        c0, c1, c2, c3 = self.c[i]
        return ((c0 * d + c1) * d + c2) * d + c3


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
        self.ux = [float(v) for v in ux]
        self.uy = [float(v) for v in uy]
        self.C = [[[float(v) for v in C[i, j].ravel()] for j in range(len(hy))] for i in range(len(hx))]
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
