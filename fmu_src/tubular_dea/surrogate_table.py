"""The surrogate's table: exact shape solutions over aspect ratio, voltage and stretch.

Dimensionless, the membrane force t = F_el/(2 pi R H mu) of the full shape
(eqs 21-24, neo-Hookean) depends only on the stretch lambda = x1/L, on
e = Phi*^2 = eps Phi^2/(mu H^2) and on the aspect ratio a = L/R: one table
serves every tube with a in :data:`A_RANGE` (Table 1: 3.78, Table 3: 9.76).

Domain, for each (a, e) with e in [0, e_max]:

* lower end lambda_lo(e, a): where the tension is ``T_FLOOR`` (a load of about
  2 gf for Table 3), solved as a force-controlled problem; below it the
  shape approaches the slack state, where it turns singular (it folds flat
  at the disks), and the spring continues the force linearly to zero;
* upper end lambda_hi(e, a): stretch 2 (:data:`STRETCH_CAP`), or the limit
  point (pull-in) where it comes first. The two meet at e*(a), where the
  limit point reaches stretch 2: the upper end has a kink there, so the
  table has two patches, ``low`` (e in [0, e*], lambda_hi = 2) and ``high``
  (e in [e*, e_max], lambda_hi = the limit point), and no interpolant
  crosses e*.

In each patch the coordinates are eta = (e - e0)/(e1 - e0), sigma with
s = (1 - cos(pi sigma))/2, s = (lambda - lambda_lo)/(lambda_hi - lambda_lo),
all in [0, 1], and log(a); t is analytic in all three inside a patch, so the
nodes are Chebyshev-Gauss-Lobatto points and the interpolant is the tensor
Chebyshev (barycentric) one, spectrally accurate. sigma rather than s: just
below lambda_lo lies the slack end, where the shape turns singular, and just
above the limit point the symmetric family ends (dF/dx1 -> -inf); in s
these nearby singularities slow the convergence (1e-3 with 25 points in s
near the lower end), in sigma each end is stretched quadratically. The table is built by continuation
along its grid, one aspect ratio per task (:func:`build_table`).

Beside the force, the table holds the 0-V shape factor k(lambda, a) = t(lambda, 0, a)/(lambda - lambda^-3)
(:mod:`tubular_dea.shape_factor`: the viscoelastic branches' lumped force) for lambda in [1, STRETCH_CAP],
on the aspect ratios' nodes times :data:`K_NODES` Lobatto points of x = sqrt(lambda - 1)/K_U_MAX in
[0, 1]. Not in lambda itself: k = 3/4 + c(a) sqrt(lambda - 1) + ... has an infinite slope at lambda = 1
(boundary layers of width R sqrt(lambda - 1) at the disks), while it is analytic in sqrt(lambda - 1), so
its Chebyshev interpolant there converges geometrically. The node x = 0 is k(1) = 3/4 (the limit, no
solve: t and lambda - lambda^-3 both vanish there); the others are exact solves at e = 0.

Beside t, at the same nodes and from the same solves, the dimensionless capacitance of the deformed wall
c = C H/(2 pi eps R L) = (1/(R^2 L)) integral_0^L r^2 lambda1^2 dX (:mod:`tubular_dea.capacitance`; the shape
of eqs 21-24), by the solver's Clenshaw-Curtis weights on the half tube (:func:`capacitance_of_state`), and
its slope dc/dlambda at the lower end, from the lower end's solve's own sensitivities (as dt/dlambda there).
c is a function of (lambda, e, a) alone, like t (the uniform cylinder: c = lambda^2).
"""
from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from .chebyshev import grid
from .closed_form import SHAPE_FACTOR_AT_REST, uniaxial_pull_in_e
from .errors import ConvergenceError, ShapeFamilyEndError, SlackMembraneError
from .params import TABLE3
from .pull_in import limit_point
from .shape import ShapeSolver
from .threads import limit_process

A_RANGE = (2.0, 20.0)  # aspect ratios L/R the table covers
T_FLOOR = 0.01  # dimensionless tension at the lower end (0.01 * 2 pi R H mu = 2.1 gf for Table 3)
STRETCH_CAP = 2.0  # upper end where the limit point lies beyond it
E_MARGIN = 0.98  # e_max = E_MARGIN * (e at which the free uniaxial limit point carries T_FLOOR)
PATCHES = ("low", "high")
NODES = dict(n_a=13, n_e=25, n_s=33)  # the shipped table
#: The shape factor's nodes: Lobatto points of x = sqrt(lambda - 1)/K_U_MAX on [0, 1] (lambda from 1 to
#: K_LAM_MAX = STRETCH_CAP, the table's upper end at e = 0). 33: the Chebyshev tail is 2e-9 at L/R = 2
#: (the slowest; 1e-12 from L/R = 7 up), below the interpolation in L/R (7e-8 near stretch 2 on the 13
#: nodes of log a).
K_NODES = 33
K_LAM_MAX = STRETCH_CAP
K_U_MAX = math.sqrt(K_LAM_MAX - 1.0)
#: The shape factor's exact solves: k = t/(lambda - lambda^-3) loses the digits t loses, relative to
#: lambda - 1 (1e-5 at the first node above 1), so they are solved far tighter than the force's nodes;
#: the boundary layers at the disks are about R sqrt(lambda - 1) wide there, hence the larger degree.
K_SOLVE_RTOL = 1e-12
K_N_MAX = 1000
#: Version of the saved table's layout: 2 added the shape factor ``k``, 3 the capacitance ``c`` and ``dc_lo``.
#: A file of another version is refused by :meth:`SurrogateTable.load` (build_fmu.py caches tables by a hash
#: of these sources, so a stale one is never picked up by name either).
TABLE_FORMAT = 3


def lobatto(n):
    """n Chebyshev-Gauss-Lobatto points on [0, 1], from 0 to 1."""
    return 0.5 * (1.0 - np.cos(np.pi * np.arange(n) / (n - 1)))


def interpolation_matrix(n, x):
    """Rows of barycentric weights: values at the n Lobatto points of [0, 1] -> values at x."""
    nodes = lobatto(n)
    w = (-1.0) ** np.arange(n)
    w[0] *= 0.5
    w[-1] *= 0.5
    x = np.atleast_1d(np.asarray(x, dtype=float))
    d = x[:, None] - nodes[None, :]
    exact = d == 0.0
    d[exact] = 1.0
    M = w / d
    M /= M.sum(axis=1, keepdims=True)
    rows = exact.any(axis=1)
    M[rows] = exact[rows].astype(float)
    return M


def s_of_sigma(sigma):
    """The stretch coordinate s in [0, 1] at sigma in [0, 1]: quadratic at both ends."""
    return 0.5 * (1.0 - np.cos(np.pi * sigma))


def a_coordinate(a):
    """Position of aspect ratio a in [0, 1] (log-spaced between the ends of A_RANGE)."""
    lo, hi = A_RANGE
    return (math.log(a) - math.log(lo)) / (math.log(hi) - math.log(lo))


def e_max():
    """Top of the voltage range: beyond it the limit point carries less than about T_FLOOR."""
    return E_MARGIN * uniaxial_pull_in_e(T_FLOOR)


@dataclass
class SurrogateTable:
    """t, lambda_lo, lambda_hi, dt/dlambda at lambda_lo on the nodes, per patch (index 0 low, 1 high);
    the 0-V shape factor k on the aspect ratios' nodes times the K_NODES Lobatto points of
    x = sqrt(lambda - 1)/K_U_MAX; the capacitance c on t's nodes and dc/dlambda at lambda_lo."""

    a: np.ndarray  # (K,) aspect ratios at the Lobatto points of log a
    e_star: np.ndarray  # (K,) the kink: the limit point at stretch 2
    e_max: float
    lam_lo: np.ndarray  # (2, K, J)
    lam_hi: np.ndarray  # (2, K, J)
    dt_lo: np.ndarray  # (2, K, J)
    t: np.ndarray  # (2, K, J, I)
    k: np.ndarray  # (K, N): k(lambda = 1 + (K_U_MAX x_n)^2) at each aspect ratio, x_n the Lobatto points
    c: np.ndarray  # (2, K, J, I): c = C H/(2 pi eps R L) at t's nodes
    dc_lo: np.ndarray  # (2, K, J): dc/dlambda at lambda_lo

    @property
    def shape(self):
        return self.t.shape[1:]

    def e_range(self, patch: int, e_star: float):
        return (0.0, e_star) if patch == 0 else (e_star, self.e_max)

    def save(self, path):
        np.savez(path, format=TABLE_FORMAT, a=self.a, e_star=self.e_star, e_max=self.e_max, lam_lo=self.lam_lo,
                 lam_hi=self.lam_hi, dt_lo=self.dt_lo, t=self.t, k=self.k, c=self.c, dc_lo=self.dc_lo)

    @classmethod
    def load(cls, path):
        """A table saved by :meth:`save`; ValueError for a file of another layout (an older build's)."""
        with np.load(path) as d:  # closes the file (an open NpzFile held it for the instance's life)
            found = int(d["format"]) if "format" in d.files else 1
            if found != TABLE_FORMAT:
                raise ValueError(f"{getattr(path, 'name', path)}: surrogate table of layout {found}, this "
                                 f"tubular_dea reads layout {TABLE_FORMAT} (with the capacitance c): rebuild "
                                 "it (tubular_dea_build.fmus.surrogate_table(), or python build_fmu.py)")
            return cls(d["a"], d["e_star"], float(d["e_max"]), d["lam_lo"], d["lam_hi"], d["dt_lo"], d["t"],
                       d["k"], d["c"], d["dc_lo"])

    def covers(self, aspect_ratio: float) -> bool:
        return A_RANGE[0] <= aspect_ratio <= A_RANGE[1]

    def at_aspect_ratio(self, aspect_ratio: float):
        """The table interpolated to one aspect ratio: (e_star, [per patch: (lam_lo, lam_hi, dt_lo, t)])."""
        w = interpolation_matrix(len(self.a), a_coordinate(aspect_ratio))[0]
        e_star = float(w @ self.e_star)
        patches = [tuple(np.tensordot(w, arr[p], axes=1) for arr in (self.lam_lo, self.lam_hi, self.dt_lo, self.t))
                   for p in range(2)]
        return e_star, patches

    def c_at_aspect_ratio(self, aspect_ratio: float):
        """The capacitance interpolated to one aspect ratio, as the force: [per patch: (dc_lo, c)]."""
        w = interpolation_matrix(len(self.a), a_coordinate(aspect_ratio))[0]
        return [tuple(np.tensordot(w, arr[p], axes=1) for arr in (self.dc_lo, self.c)) for p in range(2)]

    def k_at_aspect_ratio(self, aspect_ratio: float) -> np.ndarray:
        """The shape factor's nodes (K_NODES values over x) interpolated to one aspect ratio, as the force."""
        w = interpolation_matrix(len(self.a), a_coordinate(aspect_ratio))[0]
        return np.tensordot(w, self.k, axes=1)


def shape_factor_solver(params, n_max: int = K_N_MAX) -> ShapeSolver:
    """A shape solver for the shape factor's exact solves (rtol K_SOLVE_RTOL) of the tube of params."""
    return ShapeSolver(params, rtol=K_SOLVE_RTOL, n_max=n_max)


def lam_of_x(x, u_max):
    """The stretch at the shape factor's coordinate x = sqrt(lambda - 1)/u_max (array or float)."""
    u = u_max * np.asarray(x, dtype=float)
    return 1.0 + u * u


def shape_factor_at(solver: ShapeSolver, lams) -> np.ndarray:
    """k = t(lambda, 0)/(lambda - lambda^-3) from exact solves at e = 0 (every lambda > 1), in the given order.

    Each solve is warm-started from the one before (the first from the undeformed tube): give the
    stretches from the top down, where each layer is thinner than the last. Only solver.half enters
    (at e = 0 the dimensionless shape depends on L/R alone).
    """
    solver.set_warm_start(None)
    out = np.empty(len(lams))
    for i, lam in enumerate(lams):
        lam = float(lam)
        st = solver.solve_zeta(lam * solver.half, 0.0, sensitivities=False)
        out[i] = st.t / (lam - lam ** -3)
    return out


def shape_factor_nodes(solver: ShapeSolver, n: int, u_max: float) -> np.ndarray:
    """k at the n Lobatto points of x = sqrt(lambda - 1)/u_max in [0, 1]: 3/4 at x = 0, exact solves above."""
    lam = lam_of_x(lobatto(n), u_max)
    k = np.empty(n)
    k[0] = SHAPE_FACTOR_AT_REST
    k[:0:-1] = shape_factor_at(solver, lam[:0:-1])
    return k


def capacitance_of_state(st, half: float):
    """(c, dc/dlambda) of a converged half-tube state (dimensionless, lambda = zeta/half).

    c = (1/(R^2 L)) integral_0^L r^2 lambda1^2 dX = (1/half) sum_j w_j rho_j^2 lambda1_j^2 (the Clenshaw-Curtis
    weights w on xi = X/R in [0, half], the tube symmetric about its middle; eqs 21-24's shape); dc/dlambda
    from the state's sensitivities d(rho, lambda1)/dzeta (exact at a solve with sensitivities).
    """
    n = st.n
    w = grid(n, half)[2]
    rho, lam = st.rho, st.lam
    c = float((w * rho * rho * lam * lam).sum()) / half
    if st.dy is None:
        return c, float("nan")
    d_rho, d_lam = st.dy[: n + 1, 0], st.dy[2 * (n + 1): 3 * (n + 1), 0]
    return c, 2.0 * float((w * rho * lam * (lam * d_rho + rho * d_lam)).sum())


BUILD_RTOL = 1e-8  # the nodes: four orders below the accuracy claim; long tubes near slack at high e need it
BUILD_N_MAX = 480  # long tubes near the slack end at high voltage have very thin boundary layers


def _solver(a):
    return ShapeSolver(TABLE3.with_(L=a * TABLE3.R), rtol=BUILD_RTOL, n_max=BUILD_N_MAX)


def _phi(solver, e):
    return solver.p.voltage_scale * math.sqrt(e)


def _slope(solver, z, e):
    """dt/dzeta at (z, e), or None past the end of the symmetric family."""
    try:
        return solver.solve_zeta(z, e).dt_dzeta
    except (ShapeFamilyEndError, ConvergenceError):
        return None


def _fold(solver, e, zeta_guess):
    """zeta of the limit point (dt/dzeta = 0) at Phi*^2 = e: secant steps from a nearby guess.

    The displacement-controlled problem is well posed at the limit point,
    but the symmetric family ends just beyond it, so the iteration starts on
    the rising side and a step that overshoots the family's end is halved.
    The general search of :mod:`tubular_dea.pull_in` brackets it from scratch.
    """
    z0 = zeta_guess * (1.0 - 5e-3)
    g0 = _slope(solver, z0, e)
    while g0 is None or g0 < 0.0:
        z0 *= 1.0 - 5e-3
        g0 = _slope(solver, z0, e)
    z1 = z0 * (1.0 + 1e-3)
    for _ in range(60):
        g1 = _slope(solver, z1, e)
        if g1 is None:  # beyond the family's end: back towards the last good point
            z1 = 0.5 * (z0 + z1)
            continue
        if abs(z1 - z0) <= 1e-13 * z1 or g1 == g0:
            return z1
        z_new = z1 - g1 * (z1 - z0) / (g1 - g0)
        z0, g0 = z1, g1
        z1 = min(max(z_new, 0.95 * z0), 1.05 * z0)
    # Not tracked from this guess (a coarse table's steps in e are long): the general search.
    _, x = limit_point(solver, _phi(solver, e), 2 * zeta_guess * solver.p.R)
    return x / (2 * solver.p.R)


def _kink(solver):
    """(e*, zeta*) where the limit point lies at stretch 2: secant on lambda_fold(e) - 2."""
    half = solver.half
    e_a, e_b = 0.22, 0.24
    _, x = limit_point(solver, _phi(solver, e_a))
    z_a = x / (2 * solver.p.R)
    z_b = _fold(solver, e_b, z_a)
    g_a, g_b = z_a / half - STRETCH_CAP, z_b / half - STRETCH_CAP
    for _ in range(40):
        e_new = e_b - g_b * (e_b - e_a) / (g_b - g_a)
        z_new = _fold(solver, e_new, z_b + (z_b - z_a) * (e_new - e_b) / (e_b - e_a))
        e_a, g_a, z_a = e_b, g_b, z_b
        e_b, g_b, z_b = e_new, z_new / half - STRETCH_CAP, z_new
        if abs(g_b) < 1e-12:
            return e_b, z_b
    raise ConvergenceError(f"kink of the surrogate's domain not found at L/R = {solver.p.L / solver.p.R:.4g}")


def _solve(solver, z, e):
    """solve_zeta, warm; cold once more if the warm start led Newton astray (near the lower end)."""
    try:
        return solver.solve_zeta(z, e)
    except ConvergenceError:
        return solver.solve_zeta(z, e, warm=False)


def _lower_end(solver, e, zeta_guess):
    """The state where t = T_FLOOR at Phi*^2 = e: Newton on zeta from a nearby guess (warm solves)."""
    z = zeta_guess
    for _ in range(60):
        try:
            st = _solve(solver, z, e)
        except SlackMembraneError:  # below the slack end: move up
            z *= 1.0 + 2e-3
            continue
        dz = -(st.t - T_FLOOR) / st.dt_dzeta
        z += max(min(dz, 0.02 * z), -0.02 * z)
        if abs(dz) <= 1e-14 * z:
            return st
    raise ConvergenceError(f"lower end of the table not tracked at Phi*^2 = {e:.6g} (L/R = {solver.p.L / solver.p.R:.4g})")


def _extrapolate(history, e):
    """Linear extrapolation in e of the last two (e, zeta) pairs (or the last one)."""
    if len(history) == 1:
        return history[-1][1]
    (e_a, z_a), (e_b, z_b) = history[-2:]
    return z_b + (z_b - z_a) * (e - e_b) / (e_b - e_a)


class _Continuation:
    """Three solvers, each continuing its own path: the limit point, the lower end, the rows."""

    def __init__(self, a):
        self.fold, self.lower, self.rows = (_solver(a) for _ in range(3))
        self.p = self.rows.p
        self.top = None  # warm start at the top of the last row
        self.kink_top = None  # that of the kink's row, where the high patch starts again
        self.lows = []  # (e, zeta) of the lower end so far, for the predictor

    def row(self, e, lam_hi, s_nodes):
        """(lam_lo, dt_lo, t at the s nodes, dc_lo, c at the s nodes) for one voltage."""
        p = self.p
        fs, phi, half = p.force_scale, _phi(self.rows, e), self.rows.half
        try:
            lo = _lower_end(self.lower, e, _extrapolate(self.lows, e)) if self.lows else None
        except ConvergenceError:  # not tracked from the guess: the general force-controlled solver
            lo = None
        if lo is None:
            lo = self.lower.solve_zeta(self.lower.solve_force(T_FLOOR * fs, phi, warm=False).x1 / (2 * p.R), e)
        self.lows.append((e, lo.zeta))
        lam_lo = lo.zeta / half
        # Each row from its top (well conditioned) down to the near-singular lower end,
        # the top warm-started from the last row's.
        t, c = np.empty(len(s_nodes)), np.empty(len(s_nodes))
        self.rows.set_warm_start(self.top)
        for i in range(len(s_nodes) - 1, -1, -1):
            st = _solve(self.rows, (lam_lo + s_nodes[i] * (lam_hi - lam_lo)) * half, e)
            t[i], c[i] = st.t, capacitance_of_state(st, half)[0]
            if i == len(s_nodes) - 1:
                self.top = self.rows.warm_start()
        return lam_lo, lo.dt_dzeta * half, t, capacitance_of_state(lo, half)[1], c


def _column(args):
    """Every node of one aspect ratio: (e_star, lam_lo, lam_hi, dt_lo, t) as arrays over both patches, the
    shape factor's K_NODES values k, then (c, dc_lo) over both patches."""
    a, n_e, n_s, top = args
    c = _Continuation(a)
    eta, s_nodes = lobatto(n_e), s_of_sigma(lobatto(n_s))
    e_star, z_fold = _kink(c.fold)
    lam_lo, lam_hi, dt_lo = (np.empty((2, n_e)) for _ in range(3))
    t, cap = np.empty((2, n_e, n_s)), np.empty((2, n_e, n_s))
    dc_lo = np.empty((2, n_e))
    lam_hi[:, :] = STRETCH_CAP
    for j in range(n_e - 1, -1, -1):  # low patch, from the kink down (stretch 2 is its upper end)
        lam_lo[0, j], dt_lo[0, j], t[0, j], dc_lo[0, j], cap[0, j] = c.row(eta[j] * e_star, STRETCH_CAP, s_nodes)
        if j == n_e - 1:
            c.kink_top = c.top
    for arr in (lam_lo, dt_lo, t, dc_lo, cap):  # the kink row is shared
        arr[1, 0] = arr[0, -1]
    c.lows, c.top = c.lows[:1], c.kink_top
    folds = [(e_star, z_fold)]
    for j in range(1, n_e):  # high patch, from the kink up: the limit point continued
        e = e_star + eta[j] * (top - e_star)
        folds.append((e, _fold(c.fold, e, _extrapolate(folds, e))))
        lam_hi[1, j] = folds[-1][1] / c.fold.half
        lam_lo[1, j], dt_lo[1, j], t[1, j], dc_lo[1, j], cap[1, j] = c.row(e, lam_hi[1, j], s_nodes)
    k = shape_factor_nodes(shape_factor_solver(c.p), K_NODES, K_U_MAX)
    return e_star, lam_lo, lam_hi, dt_lo, t, k, cap, dc_lo


def build_table(n_a=NODES["n_a"], n_e=NODES["n_e"], n_s=NODES["n_s"], processes=2, progress=None):
    """Tabulate the exact solver (rtol 1e-10) on the nodes; one aspect ratio per task.

    ``progress(done, total)`` is called after each aspect ratio.
    """
    lo, hi = A_RANGE
    a_nodes = np.exp(math.log(lo) + (math.log(hi) - math.log(lo)) * lobatto(n_a))
    top = e_max()
    jobs = [(float(a), n_e, n_s, top) for a in a_nodes]
    if processes > 1:
        with ProcessPoolExecutor(processes, initializer=limit_process) as pool:
            results = []
            for r in pool.map(_column, jobs):
                results.append(r)
                if progress is not None:
                    progress(len(results), n_a)
    else:
        results = []
        for job in jobs:
            results.append(_column(job))
            if progress is not None:
                progress(len(results), n_a)
    e_star = np.array([r[0] for r in results])
    stack = [np.stack([r[i] for r in results], axis=1) for i in range(1, 5)]  # (2, K, ...)
    k = np.stack([r[5] for r in results])  # (K, K_NODES)
    cap, dc_lo = (np.stack([r[i] for r in results], axis=1) for i in (6, 7))  # (2, K, ...)
    return SurrogateTable(a_nodes, e_star, top, *stack, k, cap, dc_lo)
