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

Modules: :mod:`~tubular_dea.chebyshev` (nodes, differentiation, quadrature),
:mod:`~tubular_dea.collocation` (the discrete equations and Newton),
this module (the displacement-controlled problem and the solver's public
API), :mod:`~tubular_dea.force_control` (the load given),
:mod:`~tubular_dea.pull_in` (limit points and the pull-in trace) and
:mod:`~tubular_dea.closed_form` (the cylinder and free uniaxial states).

Invariants used by the tests: s1 sin(theta) = t (eq 51) and the first
integral s1 lambda1 - W_Phi = const (X does not appear in the equations,
so the 'Hamiltonian' of the membrane energy is conserved along X).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import collocation as col
from . import pull_in
from .chebyshev import cheb_coefficients, chebyshev, grid
from .collocation import CollocationState, NewtonFailure
from .errors import ConvergenceError, NoPositiveRootError, ShapeFamilyEndError, SlackMembraneError
from .force_control import force_state
from .material import NEO_HOOKEAN, positive_quartic_root, stresses
from .params import Parameters

N_START = 40  # Chebyshev degree of a cold start
N_MIN = 24  # smallest degree kept as a warm start
N_MAX = 240  # beyond it the shape is taken as singular
N_GROWTH = 1.5  # degree growth while the tail is above the tolerance
DEFAULT_RTOL = 1e-10
STAGE_REFRESH_SWEEPS = 3
CONTINUATION_ITER = 10  # Newton iterations of one continuation step (a small step converges in a few)
CONTINUATION_MIN_STEP = 1e-3  # of the way: a shorter step that fails marks the end of the shapes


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
    state: CollocationState = field(repr=False)

    @property
    def stretch(self) -> float:
        """x1/L: the end-to-end stretch."""
        return self.x1 / (self.X[-1] - self.X[0])


class ShapeSolver:
    """Solve the shape of one tube (fixed geometry and material).

    Keeps the last solution as a warm start, with the Jacobian factorized
    at an earlier point, so repeated solves at nearby end positions or
    voltages cost two chord iterations (one residual and one triangular
    solve each, :func:`tubular_dea.collocation.chord`), and Newton only
    where the chord stops contracting fast; :meth:`warm_start` and
    :meth:`set_warm_start` hand it over (an FMU's saved state carries it,
    so that a restored run replays bit for bit).

    Parameters
    ----------
    params : Parameters
        Geometry and material constants (R, H, L, mu, eps are used).
    rtol : float
        Tolerance of the Chebyshev coefficient tail (relative to O(1) fields).
    material : object
        Elastic energy (see :mod:`tubular_dea.material`); neo-Hookean by default.
    n_max : int
        Largest Chebyshev degree; a shape that needs more is taken as singular (ConvergenceError).
    """

    def __init__(self, params: Parameters, rtol: float = DEFAULT_RTOL, material=NEO_HOOKEAN, n_max: int = N_MAX):
        params.check_aspect_ratio()
        if not (0.0 < rtol < 1e-2):
            raise ValueError(f"rtol must be in (0, 1e-2), got {rtol!r}")
        self.p = params
        self.rtol = float(rtol)
        self.material = material
        self.half = 0.5 * params.L / params.R
        self.n_max = int(n_max)
        self._fs = params.force_scale
        self._last: CollocationState | None = None
        self.n_solves = 0

    # -- warm start ---------------------------------------------------------
    @property
    def last(self) -> CollocationState | None:
        """The last converged state (the warm start)."""
        return self._last

    def warm_start(self):
        """The warm start (None before the first solve), for :meth:`set_warm_start`.

        Not a copy: the solver never changes a state once made (each solve
        makes a new one), so a saved warm start stays valid however the
        solver goes on; a time step that saves and restores it costs nothing.
        """
        return self._last

    def set_warm_start(self, state) -> None:
        """Continue from a warm start returned by :meth:`warm_start` (None: cold)."""
        self._last = state

    # -- public API ---------------------------------------------------------
    def solve_displacement(self, x1: float, phi: float, warm: bool = True) -> ShapeSolution:
        """Displacement-controlled problem: the shape and the force for end position x1.

        Raises SlackMembraneError if the required axial force is not
        positive and NoPositiveRootError if A <= 0 at the disks.
        """
        st = self._displacement_state(x1, phi, warm)
        return self.solution(st, phi)

    def displacement_state(self, x1: float, phi: float, warm: bool = True) -> CollocationState:
        """The half tube's converged collocation state at (x1, phi), its sensitivities exact (dy: the
        shape's derivatives in zeta = x1/(2R) and e), e.g. for :func:`tubular_dea.capacitance.from_state`."""
        return self._displacement_state(x1, phi, warm)

    def force(self, x1: float, phi: float, warm: bool = True) -> float:
        """Membrane axial force F_el(x1, phi) in N (displacement-controlled; the sensitivities not refreshed)."""
        st = self._displacement_state(x1, phi, warm, False)
        return st.t * self._fs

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
        stays well posed up to the limit point. Raises PullInError past it
        (:mod:`tubular_dea.force_control`).
        """
        if not (math.isfinite(F) and F > 0.0):
            raise ValueError(f"load F must be finite and > 0, got {F!r}")
        st = force_state(self, F / self.p.force_scale, self.p.e(phi), warm)
        return self.solution(st, phi)

    def limit_point(self, phi: float, x1_hint: float | None = None):
        """Largest axial force at voltage phi and where it occurs: (F_max in N, x1 in m).

        See :func:`tubular_dea.pull_in.limit_point`.
        """
        return pull_in.limit_point(self, phi, x1_hint)

    def pull_in_voltage(self, F: float, phi_guess: float | None = None, rtol: float = 1e-10,
                        x1_hint: float | None = None):
        """Voltage at which the load F (N) reaches the limit point: (phi, x1).

        See :func:`tubular_dea.pull_in.pull_in_voltage`.
        """
        return pull_in.pull_in_voltage(self, F, phi_guess, rtol, x1_hint)

    def trace_pull_in(self, loads, max_halvings: int = 8):
        """Pull-in voltage against load by continuation: a list of (F, phi_pull, x1_fold)."""
        return list(self.trace_pull_in_iter(loads, max_halvings))

    def trace_pull_in_iter(self, loads, max_halvings: int = 8):
        """Yield (F, phi_pull, x1_fold) for each load in turn (:func:`tubular_dea.pull_in.trace`)."""
        return pull_in.trace(self, loads, max_halvings)

    def stage_batch(self):
        """Solves of several points at once from the warm start (a time step's stages), or None while the
        warm start has no factorization (:class:`StageSolves`)."""
        st = self._last
        if st is None or not st.can_chord:
            return None
        return StageSolves(self, col.ChordBatch(self.half, self.material, st, self.rtol))

    # -- displacement control (dimensionless) ----------------------------------
    def _displacement_state(self, x1, phi, warm, sensitivities=True):
        if not math.isfinite(x1) or x1 <= 0.0:
            raise ValueError(f"end position x1 must be finite and > 0, got {x1!r}")
        if not math.isfinite(phi):
            raise ValueError(f"voltage phi must be finite, got {phi!r}")
        zeta = 0.5 * x1 / self.p.R
        e = self.p.e(phi)
        if e >= 1.0:
            raise NoPositiveRootError(
                f"phi = {phi:.6g} V: A = 1 - (Phi* r/R)^2 <= 0 at the disks, eq 24 has no positive root"
            )
        return self.solve_zeta(zeta, e, warm, sensitivities)

    def solve_zeta(self, zeta, e, warm=True, sensitivities=True, walk=True) -> CollocationState:
        """Displacement-controlled solve at zeta = x1/(2R), e = Phi*^2, with fallbacks.

        Warm: chord iterations with the warm start's factorization first,
        Newton if they do not converge fast. sensitivities=False leaves
        dt_dzeta, dt_de (and the tangent) those of the factorization's
        point, which is all the next predictor needs; True makes them exact
        at the solution. walk=False: no continuation (nor cold retry) when
        Newton from the warm start fails, for searches that probe next to a
        known shape, where a failure means the family has ended there. Raises SlackMembraneError, ShapeFamilyEndError or
        NoPositiveRootError at the domain's limits and ConvergenceError if
        the shape needs more than N_MAX points; keeps the result as the
        next warm start.
        """
        start = self._last if (warm and self._last is not None) else None
        if start is not None and start.can_chord:
            st = col.chord(self.half, self.material, zeta, e, start, self.rtol)
            if st is not None:
                if sensitivities or st.rate > col.CHORD_REFRESH_RATE:
                    st = col.refresh(self.half, self.material, st)
                self.n_solves += 1
                self._last = st
                return st
        try:
            try:
                st = self._solve_from(zeta, e, start) if walk or start is None else self._newton_adaptive(zeta, e, start)
            except (ConvergenceError, ShapeFamilyEndError, SlackMembraneError, NewtonFailure):
                far = walk and start is not None and (abs(start.e - e) > 0.02 or abs(start.zeta / zeta - 1.0) > 0.05)
                if not far:
                    raise
                # A distant warm start can lead Newton or the path to another branch
                # or around the domain's edges: retry from the undeformed tube.
                st = self._solve_from(zeta, e, None)
        except NewtonFailure as exc:  # internal: never leaves the solver
            raise self._classify_failure(zeta, e, exc, start) from None
        self.n_solves += 1
        self._last = st.compact if st.compact is not None else st
        return st

    def _solve_from(self, zeta, e, start):
        try:
            return self._newton_adaptive(zeta, e, start)
        except (NewtonFailure, ConvergenceError, SlackMembraneError):
            return self._continuation(zeta, e, start)

    def _newton(self, zeta, e, start):
        return col.newton(self.half, self.material, zeta, e, start)

    def _newton_adaptive(self, zeta, e, start):
        """Newton, then more points until the Chebyshev tail meets rtol; a compact warm start."""
        if start is None:
            first = col.guess(self.half, self.material, zeta, e, N_START)
        else:
            first = col.predict(start, zeta, e)
        st = self._newton(zeta, e, first)
        while st.error > self.rtol:
            n_new = int(math.ceil(st.n * N_GROWTH))
            if n_new > self.n_max:
                raise ConvergenceError(
                    f"shape needs more than {self.n_max} Chebyshev points (tail {st.error:.2e}) at "
                    f"x1/L = {2 * zeta * self.p.R / self.p.L:.6g}, e = {e:.6g}"
                )
            st = self._newton(zeta, e, col.resample(st, n_new))
        # Over-resolved (e.g. after a thin boundary layer): keep a smaller warm start.
        if st.n > N_MIN:
            a = np.maximum(np.abs(cheb_coefficients(st.rho)), np.abs(cheb_coefficients(st.theta)))
            big = np.nonzero(a > 0.05 * self.rtol)[0]
            n_need = max(N_MIN, int(1.2 * (big[-1] + 3))) if len(big) else N_MIN
            if n_need < 0.75 * st.n:
                small = col.resample(st, n_need)
                small.dt_dzeta, small.dt_de, small.error, small.iterations = st.dt_dzeta, st.dt_de, st.error, st.iterations
                st.compact = small
        return st

    def _continuation(self, zeta, e, start):
        """Walk from a solvable state to the target: first the end position, then the voltage.

        Rising voltage at fixed end position lowers the tension monotonically,
        so the second leg stays taut whenever the target is.
        """
        if start is not None:
            cur = start
        else:
            z0 = 0.5 * self.p.L / self.p.R * 1.01
            cur = self._newton(z0, 0.0, col.guess(self.half, self.material, z0, 0.0, N_START))
        e_mid = min(cur.e, e)
        for z_to, e_to in ((zeta, e_mid), (zeta, e)):
            z0, e0 = cur.zeta, cur.e
            s, ds = 0.0, 0.25
            while s < 1.0:
                s_try = min(1.0, s + ds)
                zt = z0 + s_try * (z_to - z0)
                et = e0 + s_try * (e_to - e0)
                try:
                    cur = col.newton(self.half, self.material, zt, et, col.predict(cur, zt, et), CONTINUATION_ITER)
                    s = s_try
                    ds = min(0.5, ds * 1.5)
                except (NewtonFailure, ConvergenceError) as exc:
                    ds *= 0.5
                    if ds < CONTINUATION_MIN_STEP:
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

    def solution(self, st: CollocationState, phi: float) -> ShapeSolution:
        """The whole tube in SI units from a converged half-tube state (symmetric about X = L/2)."""
        p = self.p
        n = st.n
        xi, _, _ = grid(n, self.half)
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



class StageSolves:
    """The forces at a time step's stages, solved together by chord sweeps (:class:`~tubular_dea.collocation.ChordBatch`).

    In SI units for :func:`tubular_dea.stepping.integrate`: ``force0`` is the
    warm start's force (N), :meth:`sweep` takes the stages' end positions (m)
    and voltages (V) and returns True (converged), False (go on) or None
    (the integrator then takes the stages in turn, with their full error
    handling), ``forces`` the stages' forces (N) after the last sweep.
    :meth:`commit` makes the last point's shape the solver's warm start
    (factorized again there when the chord contracted slowly).
    """

    def __init__(self, solver, batch):
        p = solver.p
        self.solver, self.batch = solver, batch
        self._to_zeta = 0.5 / p.R
        self._k_e = p.k_e  # e = k_e phi phi, as the solver forms it (p.e rounds otherwise)
        self._fs = solver._fs
        self.force0 = batch.start.t * self._fs
        self.forces = None

    def sweep(self, x1s, phis):
        zeta = np.array(x1s) * self._to_zeta
        phi = np.array(phis)
        e = self._k_e * phi * phi
        if not (zeta.min() > 0.0 and e.max() < 1.0):
            return None
        done = self.batch.sweep(zeta, e)
        if done is not None:
            self.forces = (self.batch.t * self._fs).tolist()
        return done

    def commit(self):
        solver, batch = self.solver, self.batch
        st = batch.state(batch.Y.shape[1] - 1)
        if batch.sweeps >= STAGE_REFRESH_SWEEPS and st.rate > col.CHORD_REFRESH_RATE:
            st = col.refresh(solver.half, solver.material, st)
        solver.n_solves += batch.Y.shape[1]
        solver._last = st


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
