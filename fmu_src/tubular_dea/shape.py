"""Shape of the tube: the two-point boundary value problem of eqs 21-24.

Equations (dimensionless: lengths divided by R, stresses by mu, xi = X/R,
rho = r/R = lambda2, e = Phi*^2, t = F/(2 pi R H mu) = F*/R)::

    d rho/d xi   = -lambda1 cos(theta)                     (eq 21)
    d theta/d xi = (s2/s1) sin(theta)                      (eq 22)
    s1(lambda1, rho) sin(theta) = t                        (eq 15, i.e. eq 23/24)
    d z/d xi     = lambda1 sin(theta)                      (eq 21)

with rho(0) = rho(L/R) = 1 and z(0) = 0. For the neo-Hookean material the
third line multiplied by lambda1^3/sin(theta) is the quartic of eq 24,
A lambda1^4 - B lambda1^3 - C = 0 with A = 1 - e rho^2, B = t/sin(theta),
C = rho^-2.

Why not single shooting
-----------------------
Linearized about the free uniaxial state in the middle of the tube, the
equations have a saddle: perturbations grow like exp(+-k X) with k L about
55 for Table 3. Shooting from X = 0 must hit the stable manifold to within
exp(-55) ~ 1e-24 in theta(0), below double precision, so trajectories that
differ in the last bit of theta(0) leave the tube before X = L.

What is done instead
--------------------
Global Chebyshev collocation on the half tube, Newton on all nodal values at
once. The equations are reversible (X -> L - X, theta -> pi - theta) and
the boundary conditions symmetric, so the physical (symmetric) solution has
theta = pi/2 at X = L/2; the unknowns are rho, theta and lambda1 at the
N + 1 Chebyshev-Gauss-Lobatto points of [0, L/2], plus t when the end
position is prescribed. A global method is well conditioned here because
the growing and the decaying modes are each pinned by a boundary condition
at their own end (rho(0) = 1 for the layer at the disk, theta(L/2) = pi/2
in the middle): the discrete Jacobian has a condition number of order N^2,
not exp(k L). The solution is analytic, so the Chebyshev coefficients
decay geometrically; the tail of the coefficients is the error estimate,
and N grows until the estimate meets the tolerance. Points cluster at
both ends of the half tube, which is where the boundary layer sits.

lambda1 is an unknown field with the force balance (eq 24 for neo-Hookean)
as its equation, solved directly at every node; :func:`track_lambda1_eq26`
tracks the same root with the paper's ODE (eq 26) instead, and the tests
show that both agree. The material enters only through
:func:`tubular_dea.material.stresses`.

Invariants used by the tests: s1 sin(theta) = t (eq 51) and the first
integral s1 lambda1 - W_Phi = const (X does not appear in the equations,
so the 'Hamiltonian' of the membrane energy is conserved along X).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.fft import dct
from scipy.linalg import lu_factor, lu_solve

from .errors import (
    ConvergenceError,
    NoPositiveRootError,
    PullInError,
    ShapeFamilyEndError,
    SlackMembraneError,
)
from .material import NEO_HOOKEAN, positive_quartic_root, stresses
from .params import Parameters

HALF_PI = 0.5 * math.pi
N_START = 40
N_MIN = 24
N_MAX = 240
DEFAULT_RTOL = 1e-10


# ---------------------------------------------------------------------------
# Chebyshev machinery
# ---------------------------------------------------------------------------
@lru_cache(maxsize=32)
def chebyshev(n: int):
    """Nodes t_j = cos(pi j/n), differentiation matrix and Clenshaw-Curtis weights on [-1, 1]."""
    j = np.arange(n + 1)
    t = np.cos(np.pi * j / n)
    c = np.where((j == 0) | (j == n), 2.0, 1.0) * (-1.0) ** j
    dt = t[:, None] - t[None, :]
    D = np.outer(c, 1.0 / c) / (dt + np.eye(n + 1))
    D -= np.diag(D.sum(axis=1))
    theta = np.pi * j / n
    w = np.zeros(n + 1)
    v = np.ones(n - 1)
    inner = theta[1:-1]
    if n % 2 == 0:
        w[0] = w[n] = 1.0 / (n * n - 1)
        for k in range(1, n // 2):
            v -= 2.0 * np.cos(2 * k * inner) / (4 * k * k - 1)
        v -= np.cos(n * inner) / (n * n - 1)
    else:
        w[0] = w[n] = 1.0 / (n * n)
        for k in range(1, (n - 1) // 2 + 1):
            v -= 2.0 * np.cos(2 * k * inner) / (4 * k * k - 1)
    w[1:-1] = 2.0 * v / n
    t.setflags(write=False)
    D.setflags(write=False)
    w.setflags(write=False)
    return t, D, w


def cheb_coefficients(values):
    """Chebyshev coefficients of the interpolant through values at t_j = cos(pi j/n)."""
    n = len(values) - 1
    a = dct(values, type=1) / n
    a[0] *= 0.5
    a[-1] *= 0.5
    return a


def cheb_interpolate(values, t_new):
    """Evaluate the Chebyshev interpolant of nodal values at points t_new in [-1, 1]."""
    return np.polynomial.chebyshev.chebval(t_new, cheb_coefficients(values))


@lru_cache(maxsize=32)
def _grid(n: int, half_length: float):
    t, D, w = chebyshev(n)
    xi = 0.5 * half_length * (1.0 - t)  # xi_0 = 0 (disk), xi_n = half length (middle)
    Dxi = (-2.0 / half_length) * D
    wxi = 0.5 * half_length * w
    return xi, np.ascontiguousarray(Dxi), wxi


# ---------------------------------------------------------------------------
# Solution object
# ---------------------------------------------------------------------------
@dataclass
class ShapeSolution:
    """A converged shape of the whole tube, in SI units.

    Attributes
    ----------
    X, r, z, theta, lambda1 : ndarray
        Reference coordinate (m), radius (m), axial position (m), angle of
        the meridian with the horizontal (rad) and longitudinal stretch,
        from the top disk (X = 0) to the bottom disk (X = L).
    x1 : float
        z(L), the bottom disk's position below the top disk, m.
    F : float
        Axial force of the membrane, N (eq 15).
    phi : float
        Voltage across the membrane, V.
    r_min : float
        Smallest radius, m.
    dF_dx1, dF_dphi : float
        Sensitivities of the membrane force at fixed voltage and at fixed
        end position (the exact-shape spring constant and voltage gain).
    wrinkled : bool
        True if the hoop stress s2 is negative somewhere: a real membrane
        would wrinkle there, which this model does not describe.
    n : int
        Chebyshev degree used; ``error_estimate`` is the coefficient tail.
    """

    X: np.ndarray
    r: np.ndarray
    z: np.ndarray
    theta: np.ndarray
    lambda1: np.ndarray
    x1: float
    F: float
    phi: float
    r_min: float
    dF_dx1: float
    dF_dphi: float
    wrinkled: bool
    n: int
    error_estimate: float
    newton_iterations: int
    state: "_State" = field(repr=False)

    @property
    def stretch(self) -> float:
        """x1/L: the end-to-end stretch."""
        return self.x1 / (self.X[-1] - self.X[0])


@dataclass
class _State:
    """Nodal unknowns on the half tube (dimensionless), reusable as a warm start."""

    rho: np.ndarray
    theta: np.ndarray
    lam: np.ndarray
    t: float
    zeta: float  # half length z(L/2)/R
    e: float
    dt_dzeta: float = float("nan")
    dt_de: float = float("nan")
    dy: np.ndarray | None = None  # d(rho, theta, lam, t)/d(zeta, e), shape (3n+4, 2)
    iterations: int = 0
    error: float = float("nan")

    @property
    def n(self) -> int:
        return len(self.rho) - 1


# ---------------------------------------------------------------------------
# Solver
# ---------------------------------------------------------------------------
class ShapeSolver:
    """Solve the shape of one tube (fixed geometry and material).

    Keeps the last solution as a warm start, so repeated solves at nearby
    end positions or voltages cost one or two Newton iterations.

    Parameters
    ----------
    params : Parameters
        Geometry and material constants (R, H, L, mu, eps are used).
    rtol : float
        Tolerance of the Chebyshev coefficient tail (relative to O(1) fields).
    material : object
        Elastic energy (see :mod:`tubular_dea.material`); neo-Hookean by default.
    """

    def __init__(self, params: Parameters, rtol: float = DEFAULT_RTOL, material=NEO_HOOKEAN):
        params.check_aspect_ratio()
        if not (0.0 < rtol < 1e-2):
            raise ValueError(f"rtol must be in (0, 1e-2), got {rtol!r}")
        self.p = params
        self.rtol = float(rtol)
        self.material = material
        self.half = 0.5 * params.L / params.R
        self._last: _State | None = None
        self._pending_small: _State | None = None
        self.n_solves = 0

    # -- public API ---------------------------------------------------------
    def solve_displacement(self, x1: float, phi: float, warm: bool = True) -> ShapeSolution:
        """Displacement-controlled problem: the shape and the force for end position x1.

        Raises SlackMembraneError if the required axial force is not
        positive and NoPositiveRootError if A <= 0 at the disks.
        """
        st = self._displacement_state(x1, phi, warm)
        return self._solution(st, phi)

    def force(self, x1: float, phi: float, warm: bool = True) -> float:
        """Membrane axial force F_el(x1, phi) in N (displacement-controlled)."""
        st = self._displacement_state(x1, phi, warm)
        return st.t * self.p.force_scale

    def force_and_gradient(self, x1: float, phi: float, warm: bool = True):
        """(F_el, dF_el/dx1, dF_el/dphi) in N, N/m, N/V."""
        st = self._displacement_state(x1, phi, warm)
        p = self.p
        fs = p.force_scale
        de_dphi = 2.0 * p.eps * phi / (p.mu * p.H * p.H)
        return st.t * fs, st.dt_dzeta * fs / (2.0 * p.R), st.dt_de * fs * de_dphi

    def solve_force(self, F: float, phi: float, warm: bool = True) -> ShapeSolution:
        """Force-controlled problem: the shape under load F (N) at voltage phi.

        Solved through the displacement-controlled problem, with a
        safeguarded Newton iteration on the end position along the stable
        branch (the one reached by loading from the undeformed tube), so it
        stays well posed up to the limit point. Raises PullInError past it.
        """
        if not (math.isfinite(F) and F > 0.0):
            raise ValueError(f"load F must be finite and > 0, got {F!r}")
        st = self._force_state(F / self.p.force_scale, self.p.e(phi), warm)
        return self._solution(st, phi)

    # -- internals ------------------------------------------------------------
    def _check_inputs(self, x1, phi):
        if not math.isfinite(x1) or x1 <= 0.0:
            raise ValueError(f"end position x1 must be finite and > 0, got {x1!r}")
        if not math.isfinite(phi):
            raise ValueError(f"voltage phi must be finite, got {phi!r}")

    def _displacement_state(self, x1, phi, warm):
        self._check_inputs(x1, phi)
        zeta = 0.5 * x1 / self.p.R
        e = self.p.e(phi)
        if e >= 1.0:
            raise NoPositiveRootError(
                f"phi = {phi:.6g} V: A = 1 - (Phi* r/R)^2 <= 0 at the disks, eq 24 has no positive root"
            )
        return self._solve_zeta(zeta, e, warm)

    def _solve_zeta(self, zeta, e, warm=True):
        """Displacement-controlled solve in dimensionless variables, with fallbacks."""
        start = self._last if (warm and self._last is not None) else None
        try:
            try:
                st = self._solve_from(zeta, e, start)
            except (ConvergenceError, ShapeFamilyEndError, SlackMembraneError, _NewtonFailure):
                far = start is not None and (abs(start.e - e) > 0.02 or abs(start.zeta / zeta - 1.0) > 0.05)
                if not far:
                    raise
                # A distant warm start can lead Newton or the path to another branch
                # or around the domain's edges: retry from the undeformed tube.
                st = self._solve_from(zeta, e, None)
        except _NewtonFailure as exc:  # internal: never leaves the solver
            raise self._classify_failure(zeta, e, exc, start) from None
        self.n_solves += 1
        small, self._pending_small = self._pending_small, None
        self._last = small if small is not None else st
        return st

    def _solve_from(self, zeta, e, start):
        try:
            return self._newton_adaptive(zeta, e, start)
        except (_NewtonFailure, ConvergenceError, SlackMembraneError):
            return self._continuation(zeta, e, start)

    def _newton_adaptive(self, zeta, e, start):
        if start is None:
            guess = self._guess(zeta, e, N_START)
        else:
            guess = self._predict(start, zeta, e)
        st = self._newton(zeta, e, guess)
        # Grow N until the Chebyshev tail meets the tolerance.
        while st.error > self.rtol:
            n_new = int(math.ceil(st.n * 1.5))
            if n_new > N_MAX:
                raise ConvergenceError(
                    f"shape needs more than {N_MAX} Chebyshev points (tail {st.error:.2e}) at "
                    f"x1/L = {2 * zeta * self.p.R / self.p.L:.6g}, e = {e:.6g}"
                )
            st = self._newton(zeta, e, self._resample(st, n_new))
        # Over-resolved (e.g. after a thin boundary layer): keep a smaller warm start.
        if st.n > N_MIN:
            a = np.maximum(np.abs(cheb_coefficients(st.rho)), np.abs(cheb_coefficients(st.theta)))
            big = np.nonzero(a > 0.05 * self.rtol)[0]
            n_need = max(N_MIN, int(1.2 * (big[-1] + 3))) if len(big) else N_MIN
            if n_need < 0.75 * st.n:
                small = self._resample(st, n_need)
                small.dt_dzeta, small.dt_de, small.error, small.iterations = st.dt_dzeta, st.dt_de, st.error, st.iterations
                small.dy = None
                self._pending_small = small
        return st

    @staticmethod
    def _predict(st, zeta, e):
        """First-order predictor along the solution's tangent (Euler step of the continuation)."""
        if st.dy is None:
            return st
        m = st.n + 1
        y = np.concatenate((st.rho, st.theta, st.lam, (st.t,)))
        y = y + st.dy @ np.array([zeta - st.zeta, e - st.e])
        if y[0:m].min() <= 0.05 or y[2 * m:3 * m].min() <= 0.05:
            return st
        th = y[m:2 * m]
        if th.min() <= 1e-3 or th.max() >= math.pi - 1e-3:
            return st
        return _State(y[0:m], th, y[2 * m:3 * m], float(y[3 * m]), zeta, e)

    def _continuation(self, zeta, e, start):
        """Walk from a solvable state to the target: first the end position, then the voltage.

        Rising voltage at fixed end position lowers the tension monotonically,
        so the second leg stays taut whenever the target is.
        """
        if start is not None:
            cur = start
        else:
            z0 = 0.5 * self.p.L / self.p.R * 1.01
            cur = self._newton(z0, 0.0, self._guess(z0, 0.0, N_START))
        e_mid = min(cur.e, e)
        for z_to, e_to in ((zeta, e_mid), (zeta, e)):
            z0, e0 = cur.zeta, cur.e
            s, ds = 0.0, 0.25
            while s < 1.0:
                s_try = min(1.0, s + ds)
                zt = z0 + s_try * (z_to - z0)
                et = e0 + s_try * (e_to - e0)
                try:
                    cur = self._newton(zt, et, self._predict(cur, zt, et))
                    s = s_try
                    ds = min(0.5, ds * 1.5)
                except (_NewtonFailure, ConvergenceError) as exc:
                    ds *= 0.5
                    if ds < 1e-4:
                        raise self._classify_failure(zeta, e, exc, cur) from None
        return self._newton_adaptive(zeta, e, cur)

    def _classify_failure(self, zeta, e, exc, last_good):
        """Name the limit behind a failed continuation from last_good towards (zeta, e).

        Two ends bound the taut symmetric shapes. Towards the slack end the
        tension falls to zero and the meridian turns horizontal at the
        disks (theta(0) -> 180 deg). Past the limit point the falling
        branch ends where dF/dx1 -> -inf. Which one was met follows from
        the last converged state: the sign of the predicted change of the
        tension along the path, and of dF/dx1.
        """
        x = 2 * zeta * self.p.R / self.p.L
        where = f"x1/L = {x:.6g}, Phi*^2 = {e:.6g}"
        if getattr(exc, "t", None) is not None and exc.t <= 0.0:
            last_good = None
        if last_good is None:
            return SlackMembraneError(f"no taut shape at {where}: the membrane goes slack")
        dt = last_good.dt_dzeta * (zeta - last_good.zeta) + last_good.dt_de * (e - last_good.e)
        if last_good.dt_dzeta < 0.0 or dt > 0.0:
            return ShapeFamilyEndError(
                f"no symmetric shape at {where}: beyond the limit point the falling branch ends "
                "(dF/dx1 -> -inf), the tube would snap to another shape"
            )
        return SlackMembraneError(
            f"no taut shape at {where}: the axial force falls to zero and the membrane goes "
            "slack (it folds flat at the disks)"
        )

    def _guess(self, zeta, e, n):
        """Cold start: the uniform cylinder at the mean stretch."""
        xi, _, _ = _grid(n, self.half)
        lam_bar = zeta / self.half
        lam = np.full(n + 1, lam_bar)
        rho = np.ones(n + 1)
        theta = np.full(n + 1, HALF_PI)
        s1 = stresses(self.material, lam_bar, 1.0, e)[0]
        return _State(rho, theta, lam, float(s1), zeta, e)

    def _resample(self, st, n_new):
        t_new, _, _ = chebyshev(n_new)
        return _State(
            cheb_interpolate(st.rho, t_new),
            cheb_interpolate(st.theta, t_new),
            cheb_interpolate(st.lam, t_new),
            st.t,
            st.zeta,
            st.e,
        )

    def _newton(self, zeta, e, guess, max_iter=30):
        """Newton on the collocation equations at fixed end position (unknowns rho, theta, lambda1, t)."""
        n = guess.n
        _, Dxi, wxi = _grid(n, self.half)
        m = n + 1
        rho, theta, lam, t = guess.rho.copy(), guess.theta.copy(), guess.lam.copy(), guess.t
        mat = self.material
        J = np.zeros((3 * m + 1, 3 * m + 1))
        idx = np.arange(m)
        J[0:m, 0:m] = Dxi
        J[m:2 * m, m:2 * m] = Dxi
        J[0, :] = 0.0
        J[0, 0] = 1.0
        J[2 * m - 1, :] = 0.0
        J[2 * m - 1, 2 * m - 1] = 1.0
        J[2 * m:3 * m, 3 * m] = -1.0

        def residual(rho, theta, lam, t):
            s1, s2, s1l, s1r, s2l, s2r = stresses(mat, lam, rho, e)
            sn, cs = np.sin(theta), np.cos(theta)
            q = s2 / s1
            r_rho = Dxi @ rho + lam * cs
            r_rho[0] = rho[0] - 1.0
            r_th = Dxi @ theta - q * sn
            r_th[-1] = theta[-1] - HALF_PI
            r_lam = s1 * sn - t
            r_z = wxi @ (lam * sn) - zeta
            res = np.concatenate((r_rho, r_th, r_lam, (r_z,)))
            return res, (s1, s2, s1l, s1r, s2l, s2r, sn, cs, q)

        res, aux = residual(rho, theta, lam, t)
        norm = np.max(np.abs(res))
        for it in range(1, max_iter + 1):
            s1, s2, s1l, s1r, s2l, s2r, sn, cs, q = aux
            q_l = (s2l - q * s1l) / s1
            q_r = (s2r - q * s1r) / s1
            # d r_rho
            J[idx[1:], m + idx[1:]] = -lam[1:] * sn[1:]
            J[idx[1:], 2 * m + idx[1:]] = cs[1:]
            # d r_theta (rows m .. 2m-2); diagonal of Dxi plus the q term
            rows = m + idx[:-1]
            J[rows, idx[:-1]] = -sn[:-1] * q_r[:-1]
            J[rows, m + idx[:-1]] = Dxi[idx[:-1], idx[:-1]] - q[:-1] * cs[:-1]
            J[rows, 2 * m + idx[:-1]] = -sn[:-1] * q_l[:-1]
            # d r_lambda
            rows = 2 * m + idx
            J[rows, idx] = s1r * sn
            J[rows, m + idx] = s1 * cs
            J[rows, 2 * m + idx] = s1l * sn
            # d r_z
            J[3 * m, m:2 * m] = wxi * lam * cs
            J[3 * m, 2 * m:3 * m] = wxi * sn
            try:
                lu = lu_factor(J, check_finite=False)
            except (np.linalg.LinAlgError, ValueError) as exc:
                raise _NewtonFailure(f"singular Jacobian: {exc}", t) from None
            delta = lu_solve(lu, -res, check_finite=False)
            if not np.all(np.isfinite(delta)):
                raise _NewtonFailure("singular Jacobian", t)
            dmax = np.max(np.abs(delta))
            # Damped step: keep stretches positive, theta in (0, pi), residual decreasing.
            step = 1.0
            for _ in range(12):
                rho_n = rho + step * delta[0:m]
                th_n = theta + step * delta[m:2 * m]
                lam_n = lam + step * delta[2 * m:3 * m]
                t_n = t + step * delta[3 * m]
                ok = (
                    rho_n.min() > 0.05
                    and lam_n.min() > 0.05
                    and th_n.min() > 1e-3
                    and th_n.max() < math.pi - 1e-3
                )
                if ok:
                    res_n, aux_n = residual(rho_n, th_n, lam_n, t_n)
                    # Affine-invariant monotonicity test (Deuflhard): the simplified
                    # Newton correction must shrink. Residual norms would be dominated
                    # by the differentiation-matrix rows.
                    dbar = np.max(np.abs(lu_solve(lu, -res_n, check_finite=False)))
                    if np.isfinite(dbar) and (dbar <= (1.0 - 0.25 * step) * dmax or dmax < 1e-9):
                        break
                step *= 0.5
            else:
                raise _NewtonFailure(f"no decrease of the residual (|res| = {norm:.3e})", t)
            rho, theta, lam, t = rho_n, th_n, lam_n, t_n
            res, aux = res_n, aux_n
            norm = np.max(np.abs(res))
            if dmax < 1e-12 * max(1.0, abs(t)):
                break
        else:
            raise _NewtonFailure(f"no convergence in {max_iter} iterations (|res| = {norm:.3e})", t)
        if t <= 0.0:
            raise SlackMembraneError(
                f"at x1/L = {2 * zeta * self.p.R / self.p.L:.6g} the membrane would need a "
                f"compressive axial force ({t * self.p.force_scale:.3e} N): it goes slack"
            )
        if np.max(e * rho * rho) >= 1.0:
            raise NoPositiveRootError("A = 1 - (Phi* r/R)^2 <= 0 inside the tube: eq 24 has no positive root")
        # Sensitivities by the implicit function theorem, J dy = -dR.
        s1, s2, *_ = aux
        lu_rhs = np.zeros((3 * m + 1, 2))
        lu_rhs[3 * m, 0] = 1.0  # d r_z / d zeta = -1  ->  rhs = +1
        # d/de: s1_e = -lam rho^2, s2_e = -rho lam^2
        s1e = -lam * rho * rho
        s2e = -rho * lam * lam
        q_e = (s2e - q * s1e) / s1
        d_e = np.concatenate((np.zeros(m), -q_e * sn, s1e * sn, (0.0,)))
        d_e[2 * m - 1] = 0.0
        lu_rhs[:, 1] = -d_e
        # Jacobian at the converged point (updated in the loop before the last step).
        sens = lu_solve(lu, lu_rhs, check_finite=False)
        error = max(
            np.max(np.abs(cheb_coefficients(rho)[-3:])),
            np.max(np.abs(cheb_coefficients(theta)[-3:])),
        )
        return _State(
            rho, theta, lam, float(t), zeta, e,
            dt_dzeta=float(sens[3 * m, 0]), dt_de=float(sens[3 * m, 1]), dy=sens,
            iterations=it, error=float(error),
        )

    def _solution(self, st: _State, phi: float) -> ShapeSolution:
        p = self.p
        n = st.n
        xi, _, _ = _grid(n, self.half)
        # z by integrating the Chebyshev interpolant of lambda1 sin(theta).
        tnodes, _, _ = chebyshev(n)
        a = cheb_coefficients(st.lam * np.sin(st.theta))
        ai = np.polynomial.chebyshev.chebint(a, lbnd=1.0)  # integral from t = 1 (xi = 0)
        z_half = -0.5 * self.half * np.polynomial.chebyshev.chebval(tnodes, ai)
        zeta = z_half[-1]
        X = np.concatenate((xi, 2 * self.half - xi[-2::-1])) * p.R
        r = np.concatenate((st.rho, st.rho[-2::-1])) * p.R
        z = np.concatenate((z_half, 2 * zeta - z_half[-2::-1])) * p.R
        theta = np.concatenate((st.theta, math.pi - st.theta[-2::-1]))
        lam = np.concatenate((st.lam, st.lam[-2::-1]))
        s2 = stresses(self.material, st.lam, st.rho, st.e)[1]
        fs = p.force_scale
        de_dphi = 2.0 * p.eps * phi / (p.mu * p.H * p.H)
        return ShapeSolution(
            X=X, r=r, z=z, theta=theta, lambda1=lam,
            x1=2.0 * st.zeta * p.R, F=st.t * fs, phi=phi,
            r_min=float(st.rho.min() * p.R),
            dF_dx1=st.dt_dzeta * fs / (2.0 * p.R), dF_dphi=st.dt_de * fs * de_dphi,
            wrinkled=bool(s2.min() < 0.0), n=n, error_estimate=st.error,
            newton_iterations=st.iterations, state=st,
        )

    # -- force control ----------------------------------------------------------
    def _force_state(self, t_target, e, warm):
        """Stable root of t(zeta) = t_target (zeta = half end position / R).

        Newton on zeta inside a bracket [lo, hi]: lo is on the rising branch
        below the root, hi beyond it (t > target, or past the fold where
        dt/dzeta <= 0 or the shape family ends). Starting from the uniform
        cylinder's stretch, a lower bound, the iteration climbs the rising
        branch, so it finds the physical (stable) root, never the one on
        the falling branch.
        """
        if e >= 1.0:
            raise NoPositiveRootError("A = 1 - (Phi* r/R)^2 <= 0 at the disks: eq 24 has no positive root")
        half = self.half
        lam_c = cylinder_stretch_dimensionless(t_target, e)
        if warm and self._last is not None and abs(self._last.e - e) < 0.05 and \
                abs(self._last.t - t_target) < 0.5 * t_target:
            zeta = self._last.zeta  # a nearby solution: start from it
        else:
            zeta = half * lam_c
        lo, hi = half * min(1.0, lam_c), None
        taut = False  # a taut shape has been found on the way up
        for _ in range(100):
            try:
                st = self._solve_zeta(zeta, e)
            except (SlackMembraneError, ConvergenceError) as exc:
                if isinstance(exc, ConvergenceError) and taut:
                    st = None  # above a taut state: the shape family ends
                else:
                    # Slack, or the singular shape just above the slack end: move up.
                    lo = zeta
                    zeta = 0.5 * (zeta + hi) if hi is not None else zeta + 0.01 * half
                    continue
            except ShapeFamilyEndError:
                st = None
            else:
                taut = True
            if st is None or st.dt_dzeta <= 0.0:
                # Past the fold: is the load above the largest force?
                fold = self._fold(lo, zeta, e)
                if fold.t < t_target * (1.0 - 1e-12):
                    raise PullInError(
                        f"load {t_target * self.p.force_scale:.6g} N exceeds the largest axial force "
                        f"{fold.t * self.p.force_scale:.6g} N the membrane carries at this voltage "
                        f"(limit point at x1/L = {fold.zeta / half:.6g})"
                    )
                hi = fold.zeta
                if fold.t - t_target <= 1e-12 * t_target:
                    return fold
                zeta = 0.5 * (lo + hi)
                continue
            g = st.t - t_target
            if abs(g) <= 1e-13 * t_target:
                return st
            if g < 0:
                lo = max(lo, zeta)
            else:
                hi = zeta if hi is None else min(hi, zeta)
            z_new = zeta - g / st.dt_dzeta
            if not (z_new > lo and (hi is None or z_new < hi)):
                z_new = 0.5 * (lo + hi) if hi is not None else zeta + 2.0 * (zeta - lo) + 1e-3
            if abs(z_new - zeta) <= 1e-14 * zeta or (hi is not None and hi - lo <= 1e-14 * hi):
                return st
            zeta = z_new
        raise ConvergenceError(f"force-controlled solve did not converge (t = {t_target:.6g}, e = {e:.6g})")

    def _fold(self, z_a, z_b, e):
        """Maximum of t(zeta) for zeta near [z_a, z_b].

        Each trial end position is rising (dt/dzeta > 0), beyond the fold
        (dt/dzeta <= 0, or no shape: the family has ended) or slack. The
        bracket [rising, beyond] is narrowed by secant steps on
        dt/dzeta = 0 where both ends have a derivative, by bisection
        elsewhere; slack points move the search up (at small loads the
        rising branch is short and lies just above the slack end).
        """
        rise = beyond = None
        z_beyond = None
        z_slack = self.half  # below: compression for sure
        for z in (z_a, z_b):
            kind, st = self._classify(z, e, rise)
            if kind == "rise":
                rise = st if rise is None or st.zeta > rise.zeta else rise
            elif kind == "beyond":
                if z_beyond is None or z < z_beyond:
                    z_beyond, beyond = z, st
            else:
                z_slack = max(z_slack, z)
        if z_beyond is None:
            # Both ends rise or are slack: look further up.
            z = max(z_a, z_b)
            while z_beyond is None:
                z += 0.02 * self.half
                if z > 3.0 * self.half:
                    raise ConvergenceError(f"no limit point below x1/L = 3 at Phi*^2 = {e:.6g}")
                kind, st = self._classify(z, e, rise)
                if kind == "beyond":
                    z_beyond, beyond = z, st
                elif kind == "rise":
                    rise = st
        for _ in range(100):
            if rise is None:
                z = 0.5 * (z_slack + z_beyond)
            elif beyond is not None:
                da, db = rise.dt_dzeta, beyond.dt_dzeta
                z = beyond.zeta - db * (beyond.zeta - rise.zeta) / (db - da)
                width = beyond.zeta - rise.zeta
                if not (rise.zeta + 0.01 * width < z < beyond.zeta - 0.01 * width):
                    z = 0.5 * (rise.zeta + beyond.zeta)
            else:
                z = 0.5 * (rise.zeta + z_beyond)
            kind, st = self._classify(z, e, rise)
            if kind == "rise":
                rise = st
            elif kind == "beyond":
                z_beyond, beyond = z, st
            else:
                z_slack = z
            if rise is not None:
                if z_beyond - rise.zeta < 1e-12 * z_beyond or abs(rise.dt_dzeta) < 1e-13:
                    break
                if beyond is not None and abs(beyond.dt_dzeta) < 1e-13:
                    break
            elif z_beyond - z_slack < 1e-12 * z_beyond:
                raise SlackMembraneError(f"no taut rising branch at Phi*^2 = {e:.6g}")
        if rise is None:
            raise SlackMembraneError(f"no taut rising branch at Phi*^2 = {e:.6g}")
        return rise if (beyond is None or rise.t >= beyond.t) else beyond

    def _classify(self, z, e, rise=None):
        """Kind of end position z: rising branch, beyond the fold, or slack.

        A shape that needs more Chebyshev points than allowed is singular:
        below a known rising state that is the slack end, above it the end
        of the family.
        """
        try:
            st = self._solve_zeta(z, e)
        except SlackMembraneError:
            return "slack", None
        except ConvergenceError:
            return ("beyond" if rise is not None and z > rise.zeta else "slack"), None
        except ShapeFamilyEndError:
            return "beyond", None
        return ("rise" if st.dt_dzeta > 0.0 else "beyond"), st

    def limit_point(self, phi: float, x1_hint: float | None = None):
        """Largest axial force at voltage phi and where it occurs: (F_max in N, x1 in m).

        The force-controlled problem has no solution for loads above F_max
        (pull-in). The search starts at the free uniaxial state's limit
        point (or x1_hint), walks along the end position until dF/dx1
        changes sign, and refines with a secant iteration on dF/dx1 = 0.
        """
        if not math.isfinite(phi):
            raise ValueError(f"voltage phi must be finite, got {phi!r}")
        e = self.p.e(phi)
        if e >= 1.0:
            raise NoPositiveRootError(f"phi = {phi:.6g} V: A <= 0 at the disks, eq 24 has no positive root")
        to_zeta = 1.0 / (2 * self.p.R)
        if x1_hint is None:
            x1_hint = (uniaxial_limit(e)[1] if e > 1e-9 else 3.0) * self.p.L
        # The full shape's fold lies a little below the uniaxial one; start below it.
        z = 0.97 * min(x1_hint, 3.0 * self.p.L) * to_zeta
        dz = 0.01 * self.half
        st = None
        for _ in range(40):
            try:
                st = self._solve_zeta(z, e)
                break
            except SlackMembraneError:
                z += dz
            except (ShapeFamilyEndError, ConvergenceError):
                z -= dz
        if st is None:
            raise ConvergenceError(f"no taut shape found near the limit point at phi = {phi:.6g} V")
        direction = 1.0 if st.dt_dzeta > 0 else -1.0
        prev = st
        for _ in range(400):
            z = prev.zeta + direction * dz
            if z <= 0.5 * self.half * 2 * 1.00001 or z > 3.0 * self.half:
                break
            try:
                cur = self._solve_zeta(z, e)
            except (ShapeFamilyEndError, ConvergenceError):
                if direction > 0:
                    fold = self._fold(prev.zeta, z, e)
                    return fold.t * self.p.force_scale, 2 * fold.zeta * self.p.R
                raise
            if (cur.dt_dzeta > 0) != (prev.dt_dzeta > 0):
                a, b = (prev, cur) if direction > 0 else (cur, prev)
                fold = self._fold(a.zeta, b.zeta, e)
                return fold.t * self.p.force_scale, 2 * fold.zeta * self.p.R
            prev = cur
        raise ConvergenceError(f"no limit point found for x1/L in (1, 3) at phi = {phi:.6g} V")

    def pull_in_voltage(self, F: float, phi_guess: float | None = None, rtol: float = 1e-10,
                        x1_hint: float | None = None):
        """Voltage at which the load F (N) reaches the limit point: returns (phi, x1).

        Newton on the limit-point force F_max(Phi) = F: by the envelope
        theorem dF_max/dPhi is the partial dF_el/dPhi at the fold.
        """
        if not (math.isfinite(F) and F > 0.0):
            raise ValueError(f"load F must be finite and > 0, got {F!r}")
        p = self.p
        t_target = F / p.force_scale
        # Start from the free uniaxial estimate (the notes: it agrees closely).
        e = p.e(phi_guess) if phi_guess is not None else uniaxial_pull_in_e(t_target)
        lo_e, hi_e = 0.0, 1.0
        x1_fold = x1_hint
        for _ in range(60):
            fold_t, fold_zeta, dt_de = self._fold_at_e(e, x1_fold)
            x1_fold = 2 * fold_zeta * p.R
            g = fold_t - t_target
            if abs(g) <= 1e-13 * t_target:
                break
            if g > 0:
                lo_e = max(lo_e, e)
            else:
                hi_e = min(hi_e, e)
            e_new = e - g / dt_de if dt_de < 0 else 0.5 * (lo_e + hi_e)
            if not lo_e <= e_new <= hi_e:
                e_new = 0.5 * (lo_e + hi_e)
            if abs(e_new - e) <= rtol * e:
                e = e_new
                break
            e = e_new
        else:
            raise ConvergenceError(f"pull-in voltage for F = {F:.6g} N did not converge")
        phi = p.voltage_scale * math.sqrt(e)
        return phi, x1_fold

    def trace_pull_in(self, loads, max_halvings: int = 8):
        """Pull-in voltage against load by continuation: a list of (F, phi_pull, x1_fold)."""
        return list(self.trace_pull_in_iter(loads, max_halvings))

    def trace_pull_in_iter(self, loads, max_halvings: int = 8):
        """Yield (F, phi_pull, x1_fold) for each load in turn.

        Loads are visited in the given order; each limit point starts from
        a secant prediction through the previous two, and a step that fails
        is split in two (up to ``max_halvings`` times), so the trace
        follows one branch.
        """
        hist = []  # converged (F, phi, x1)
        for F in loads:
            targets = [float(F)]
            depth = 0
            while targets:
                Ft = targets[-1]
                phi_g = x1_g = None
                if len(hist) >= 2:
                    (Fa, pa, xa), (Fb, pb, xb) = hist[-2], hist[-1]
                    w = (Ft - Fb) / (Fb - Fa)
                    phi_g, x1_g = pb + w * (pb - pa), xb + w * (xb - xa)
                elif hist:
                    _, phi_g, x1_g = hist[-1]
                saved = self._last
                try:
                    phi_t, x1_t = self.pull_in_voltage(Ft, phi_guess=phi_g, x1_hint=x1_g)
                except (ConvergenceError, SlackMembraneError, ShapeFamilyEndError):
                    self._last = saved
                    if not hist or depth >= max_halvings:
                        raise
                    depth += 1
                    targets.append(0.5 * (hist[-1][0] + Ft))
                    continue
                targets.pop()
                hist.append((Ft, phi_t, x1_t))
            yield hist[-1]

    def _fold_at_e(self, e, x1_hint=None):
        """(t, zeta, dt/de) at the limit point for Phi*^2 = e."""
        if x1_hint is not None:
            z = x1_hint / (2 * self.p.R)
            f = self._fold(0.98 * z, 1.02 * z, e)
            if f.dt_dzeta >= 0 and abs(f.dt_dzeta) < 1e-6 * f.t / self.half:
                return f.t, f.zeta, f.dt_de
        phi = self.p.voltage_scale * math.sqrt(e)
        _, x1 = self.limit_point(phi, x1_hint)
        f = self._solve_zeta(x1 / (2 * self.p.R), e)
        return f.t, f.zeta, f.dt_de


class _NewtonFailure(Exception):
    def __init__(self, msg, t=None):
        super().__init__(msg)
        self.t = t


# ---------------------------------------------------------------------------
# Closed forms used for starting values and as limit cases
# ---------------------------------------------------------------------------
def cylinder_stretch_dimensionless(t, e):
    """Stretch of the uniform cylinder (r = R, theta = 90 deg) under t: eq 24 at rho = 1."""
    return float(positive_quartic_root(1.0 - e, t, 1.0))


def uniaxial_force_dimensionless(lam, e):
    """t of the free uniaxial state (s2 = 0) at stretch lam, neo-Hookean.

    s2 = 0 gives rho^4 = 1/(lam^2 (1 - e lam^2)); then t = s1(lam, rho).
    Raises NoPositiveRootError where 1 - e lam^2 <= 0.
    """
    a = 1.0 - e * lam * lam
    if a <= 0.0:
        raise NoPositiveRootError("1 - Phi*^2 lambda1^2 <= 0: no free uniaxial state")
    rho = (lam * lam * a) ** -0.25
    return lam - 1.0 / (lam ** 3 * rho * rho) - e * lam * rho * rho, rho


def uniaxial_limit(e):
    """Largest force of the free uniaxial state at Phi*^2 = e: (t_max, stretch at it)."""
    from scipy.optimize import minimize_scalar

    lam_hi = 0.999999 / math.sqrt(e) if e > 1e-12 else 50.0
    res = minimize_scalar(lambda l: -uniaxial_force_dimensionless(l, e)[0],
                          bounds=(1.0, lam_hi), method="bounded", options={"xatol": 1e-10})
    return -res.fun, res.x


def uniaxial_pull_in_e(t):
    """Phi*^2 at which the free uniaxial state's largest force equals t (starting estimate)."""
    from scipy.optimize import brentq

    if uniaxial_limit(1e-9)[0] <= t:
        return 1e-9
    return brentq(lambda e: uniaxial_limit(e)[0] - t, 1e-9, 0.999)


def track_lambda1_eq26(sol: ShapeSolution, params: Parameters, n_out: int = 400):
    """Track lambda1 along the converged shape with the paper's ODE, eq 26.

    Integrates d lambda1/dX of eq 26 (with d theta/dX and d r/dX from the
    converged shape, eqs 21-22) from the root of eq 24 at X = 0, with
    scipy's RK45 at tight tolerances. Returns (X, lambda1) on n_out points
    of the top half of the tube; compare with ``sol.lambda1``.
    """
    from scipy.integrate import solve_ivp

    p = params
    st = sol.state
    half = 0.5 * p.L / p.R
    a_rho = cheb_coefficients(st.rho)
    a_th = cheb_coefficients(st.theta)
    d_rho = np.polynomial.chebyshev.chebder(a_rho)
    d_th = np.polynomial.chebyshev.chebder(a_th)
    e = st.e
    Fs = st.t  # F*/R
    cv = np.polynomial.chebyshev.chebval

    def rhs(xi, y):
        tt = 1.0 - 2.0 * xi / half
        r = cv(tt, a_rho)
        th = cv(tt, a_th)
        dr = cv(tt, d_rho) * (-2.0 / half)
        dth = cv(tt, d_th) * (-2.0 / half)
        lam = y[0]
        s, c = math.sin(th), math.cos(th)
        # Eq 26 in R units (r* = r/R, R = 1): numerator and denominator as printed.
        num = -Fs * c * lam ** 3 / (s * s) * dth - 2.0 * (1.0 / r ** 3 - r * e * lam ** 4) * dr
        den = (4.0 * (1.0 - e * r * r) * lam - 3.0 * Fs / s) * lam * lam
        return [num / den]

    lam0 = float(positive_quartic_root(1.0 - e * st.rho[0] ** 2, Fs / math.sin(st.theta[0]), 1.0 / st.rho[0] ** 2))
    xi_out = np.linspace(0.0, half, n_out)
    out = solve_ivp(rhs, (0.0, half), [lam0], t_eval=xi_out, rtol=1e-12, atol=1e-13, method="DOP853")
    return xi_out * p.R, out.y[0]


def calibrate_mu(params: Parameters, strain: float, F: float, phi: float = 0.0,
                 bracket=(1e3, 1e6)) -> float:
    """Shear modulus for which the full shape gives *strain* (x1/L - 1) under load F at phi.

    This is how a preset's mu is obtained from a measured strain (section 2.3).
    """
    from scipy.optimize import brentq

    def g(mu):
        q = params.with_(mu=mu)
        return ShapeSolver(q).solve_force(F, phi).stretch - 1.0 - strain

    return brentq(g, *bracket, xtol=1e-6, rtol=1e-12)
