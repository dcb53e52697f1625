"""The membrane as the nonlinear spring of the lumped model: F_el(x1, Phi).

Every shape model (the registry is :mod:`tubular_dea.models`; the
``surrogate`` is in :mod:`tubular_dea.surrogate`) shares one interface:
``force`` returns the axial force in N (0 when the membrane is slack),
``force_and_gradient`` adds dF/dx1 (N/m) and dF/dPhi (N/V),
``equilibrium`` solves the force-controlled problem, ``r_min`` gives the
smallest radius, and ``warm_start``/``set_warm_start`` hand over what a
later call depends on (None for the closed forms), and ``shape_factor`` the
0-V shape factor k_s(lambda) = t_s(lambda, 0)/(lambda - lambda^-3) that scales the
viscoelastic branches' force (:mod:`tubular_dea.shape_factor`), and ``capacitance`` the membrane's
capacitance with its derivatives, (C, dC/dx1, dC/dPhi) in F, F/m, F/V (:mod:`tubular_dea.capacitance`;
the charge circuit calls it at every stage).

* :class:`CylinderSpring` -- the uniform-cylinder approximation behind eq 34
  (theta = 90 deg, r = R, so lambda2 = 1 and lambda1 = x1/L everywhere).
* :class:`UniaxialSpring` -- the free uniaxial state (hoop stress s2 = 0),
  which the middle of a long tube approaches; closed form.
* :class:`ExactSpring` -- the full shape of eqs 21-24, solved at each call
  (:class:`tubular_dea.shape.ShapeSolver`, warm-started).
"""
from __future__ import annotations

import math

from . import capacitance, viscoelastic
from .closed_form import (cylinder_stretch_dimensionless, uniaxial_force_dimensionless, uniaxial_limit,
                          uniaxial_shape_factor)
from .errors import ContactError, NoPositiveRootError, PullInError, SlackMembraneError
from .generated import lumped as K
from .params import Parameters
from .shape import ShapeSolver
from .shape_factor import RESAMPLE_K, U_K, ExactShapeFactor


def _check_static(e: float, F: float, phi: float) -> None:
    """Refuse a static problem outside the domain: A <= 0 at r = R, or a non-positive load."""
    if e >= 1.0:
        raise NoPositiveRootError(f"phi = {phi:.6g} V: A = 1 - Phi*^2 <= 0, eq 24 has no positive root")
    if F <= 0.0:
        raise SlackMembraneError(f"load {F:.6g} N is not positive: the membrane would be slack")


def _check_contact(x1: float) -> None:
    """A state with the bottom disk at or through the top disk: the model's domain ends (not a bad argument)."""
    if x1 <= 0.0:
        raise ContactError(f"x1 = {x1:.6g} m: the bottom disk would reach the top disk (x1 <= 0), "
                           "the model has no contact")


#: Central differences (the surrogate's gradients, here and in the native FMUs): the relative
#: step, and the floor of the voltage step in units of H sqrt(mu/eps).
FD_STEP = 1e-7
FD_PHI_FLOOR = 1e-3
#: The free uniaxial state's slack end is searched up from this stretch (doubling).
UNIAXIAL_SLACK_START = 1e-3
#: Relative tolerance of the stretch of a force-controlled equilibrium (root bracketing).
EQUILIBRIUM_RTOL = 1e-15
#: Relative tolerance of the stretch at the free uniaxial state's largest force, where a search stops
#: (the native FMUs' golden section; scipy's bounded search here, closed_form.uniaxial_limit).
LIMIT_SEARCH_RTOL = 1e-12
#: The golden section's ratio, (sqrt 5 - 1)/2: the native FMUs' search for that largest force.
GOLDEN_SECTION = (math.sqrt(5.0) - 1.0) / 2.0
#: The lowest stretch a force-controlled equilibrium is bracketed from (the surrogate's, below its table).
EQUILIBRIUM_LAM_LOW = 1e-3


class _ClosedForm:
    """Common constants of the closed-form springs (they keep no state between calls)."""

    n_solves = 0
    has_warm_start = False  # nothing to keep out of reads and rejected steps

    def __init__(self, params: Parameters):
        self.p = params
        self._fs = params.force_scale
        self._k_e = params.k_e  # e = k_e phi^2
        self._inv_L = 1.0 / params.L
        self._k_c = params.capacitance_scale  # C of the undeformed tube

    def warm_start(self):
        return None

    def set_warm_start(self, state) -> None:
        pass


class CylinderSpring(_ClosedForm):
    """Eq 34: F_el = 2 pi R H mu [(1 - Phi*^2) lambda - lambda^-3], lambda = x1/L.

    Eq 34 is m x2' = -(2 pi H mu R L^3/x1^3)([1 - eps x3^2/(mu H^2)] x1^4/L^4 - 1) - c x2,
    i.e. m x2' = -F_el - c x2 with the F_el above (gravity is added by the
    consistent model of :mod:`tubular_dea.dynamics`). It is the positive root
    of eq 24 at r = R, theta = 90 deg solved for the force instead of lambda1.

    ``force`` and ``force_and_gradient`` are the generated kernels' closures
    (:mod:`tubular_dea.generated.lumped`, from tubular_dea_build/lumped.py: eq 34 is the material's s1 at
    l2 = 1, its gradient taken by sympy), the constants bound.
    """

    name = "cylinder"

    def __init__(self, params: Parameters):
        super().__init__(params)
        consts = (self._inv_L, self._k_e, self._fs, self._refuse)
        self.force = K.make_cylinder_force(*consts)
        self.force_and_gradient = K.make_cylinder_force_gradient(*consts)
        #: (C, dC/dx1, dC/dphi): C = 2 pi eps R L lambda^2/H, independent of phi (slack too: the wall's area
        #: and thickness follow lambda alone); the charge circuit calls it at every stage
        self.capacitance = K.make_cylinder_capacitance(self._inv_L, self._k_c)

    def _refuse(self, x1, phi):
        raise NoPositiveRootError(
            f"phi = {phi:.6g} V reaches H sqrt(mu/eps) = {self.p.voltage_scale:.6g} V: "
            "A = 1 - Phi*^2 <= 0, eq 24 has no positive root"
        )

    def equilibrium(self, F: float, phi: float) -> float:
        """x1 where F_el = F (eq 24 at r = R): the positive quartic root times L."""
        e = self._k_e * phi * phi
        _check_static(e, F, phi)
        return self.p.L * cylinder_stretch_dimensionless(F / self._fs, e)

    def r_min(self, x1: float, phi: float) -> float:
        return self.p.R

    def shape_factor(self, lam: float) -> float:
        """k_s = 1: at 0 V eq 34 is t = lambda - lambda^-3 itself (every lambda; slack below 1 in force only)."""
        return 1.0


class UniaxialSpring(_ClosedForm):
    """Free uniaxial state: s2 = 0 gives lambda2 = [lambda^2 (1 - Phi*^2 lambda^2)]^(-1/4).

    F_el = 2 pi R H mu s1(lambda, lambda2)/mu with lambda = x1/L. Unlike the
    cylinder, it has a largest force at each voltage (the pull-in limit
    point); beyond the stretch where 1 - Phi*^2 lambda^2 = 0 it has no state.
    """

    name = "uniaxial"

    def __init__(self, params: Parameters):
        super().__init__(params)
        consts = (self._inv_L, self._k_e, self._fs, self._refuse)
        self.force = K.make_uniaxial_force(*consts)
        self.force_and_gradient = K.make_uniaxial_force_gradient(*consts)  # exact: sympy's
        #: (C, dC/dx1, dC/dphi) of the free uniaxial state (C = K lambda/sqrt(1 - Phi*^2 lambda^2));
        #: NoPositiveRootError where the state does not exist, as the force
        self.capacitance = K.make_uniaxial_capacitance(self._inv_L, self._k_e, self._k_c, self._refuse)

    def _refuse(self, x1, phi):
        raise NoPositiveRootError(
            f"x1/L = {x1 * self._inv_L:.6g} at phi = {phi:.6g} V: 1 - Phi*^2 lambda^2 <= 0, no free uniaxial state"
        )

    def _state(self, x1, phi):
        """(a, F, l2^2) of the kernel; NoPositiveRootError where a = 1 - Phi*^2 lambda^2 <= 0."""
        a, F, _, _, l2sq = K.uniaxial_force(x1, phi, self._inv_L, self._k_e, self._fs)
        if not a > 0.0:
            self._refuse(x1, phi)
        return a, F, l2sq

    def equilibrium(self, F: float, phi: float) -> float:
        """x1 on the rising branch where F_el = F; PullInError above the largest force."""
        from scipy.optimize import brentq

        e = self._k_e * phi * phi
        _check_static(e, F, phi)
        t_max, lam_max = uniaxial_limit(e)
        t = F / self._fs
        if t > t_max:
            raise PullInError(
                f"load {F:.6g} N exceeds the free uniaxial state's largest force "
                f"{t_max * self._fs:.6g} N at {phi:.6g} V (pull-in)"
            )
        # Slack end: where t = 0 (equibiaxial-free stretch) or lambda = 1e-3.
        tu = uniaxial_force_dimensionless
        lo = UNIAXIAL_SLACK_START
        while tu(lo, e)[0] >= t and lo < lam_max:
            lo *= 2.0
        lam = brentq(lambda l: tu(l, e)[0] - t, lo, lam_max, xtol=EQUILIBRIUM_RTOL, rtol=EQUILIBRIUM_RTOL)
        return lam * self.p.L

    def r_min(self, x1: float, phi: float) -> float:
        a, r = K.uniaxial_radius(x1, phi, self._inv_L, self._k_e, self.p.R)
        if not a > 0.0:
            self._refuse(x1, phi)
        return min(self.p.R, r)

    def shape_factor(self, lam: float) -> float:
        """k_u = lambda (lambda^2 + lambda + 1)/((lambda + 1)(lambda^2 + 1)), a plain float.

        At 0 V the free uniaxial state has rho^2 = 1/lambda and t_u = lambda - lambda^-2; the factor
        lambda - 1 of t_u and of lambda - lambda^-3 cancels in closed form, so k_u is smooth through
        lambda = 1, where it is 3/4. For lambda < 1 (slack) k_u(1) = 3/4: the constant continuation
        (:func:`tubular_dea.closed_form.uniaxial_shape_factor`).
        """
        return uniaxial_shape_factor(lam)


class ExactSpring:
    """Full shape of eqs 21-24 at every call (displacement-controlled problem)."""

    name = "exact"
    has_warm_start = True  # each call moves the solver's warm start
    # sub-steps one communication step may take (stepping.integrate): a sub-step's shapes cost about 2 ms,
    # so 20 000 bound a step's cost near 40 s (measured: 41 s for a 1e308 s step through the FMU; about
    # 400 s of simulated time at rest); the closed forms and the table take stepping.MAX_SUBSTEPS
    max_substeps = 20_000

    def __init__(self, params: Parameters, rtol: float = 1e-10):
        self.p = params
        self.solver = ShapeSolver(params, rtol=rtol)
        self._k = ExactShapeFactor(params)  # built at its first call (shared by springs of the same L/R)

    @property
    def n_solves(self) -> int:
        return self.solver.n_solves

    def warm_start(self):
        return self.solver.warm_start()

    def set_warm_start(self, state) -> None:
        self.solver.set_warm_start(state)

    def stage_batch(self):
        """A time step's stage forces solved together (:meth:`ShapeSolver.stage_batch`), or None."""
        return self.solver.stage_batch()

    def force(self, x1: float, phi: float) -> float:
        _check_contact(x1)
        try:
            return self.solver.force(x1, phi)
        except SlackMembraneError:
            return 0.0

    def force_and_gradient(self, x1: float, phi: float):
        _check_contact(x1)
        try:
            return self.solver.force_and_gradient(x1, phi)
        except SlackMembraneError:
            return 0.0, 0.0, 0.0

    def equilibrium(self, F: float, phi: float) -> float:
        _check_static(self.p.e(phi), F, phi)
        return self.solver.solve_force(F, phi).x1

    def r_min(self, x1: float, phi: float) -> float:
        try:
            return self.solver.solve_displacement(x1, phi).r_min
        except SlackMembraneError:
            return self.p.R  # slack: no taut shape; the disks' radius is what remains defined

    def capacitance(self, x1: float, phi: float):
        """(C, dC/dx1, dC/dphi) of the solved shape (:func:`tubular_dea.capacitance.exact_and_gradient`:
        one warm solve with exact sensitivities). Slack, where no taut shape exists: the uniform
        cylinder's (the wall at r = R, stretched by x1/L)."""
        _check_contact(x1)
        try:
            return capacitance.exact_and_gradient(self.p, x1, phi, self.solver)
        except SlackMembraneError:
            return capacitance.cylinder_and_gradient(self.p, x1, phi)

    def energy_factor(self):
        """The viscoelastic branches' energy factor lambda -> (rho, rho') (:mod:`tubular_dea.viscoelastic`):
        :func:`~tubular_dea.viscoelastic.rho_cubic` over the exact shape factor's nodes (stretch 1 to 3;
        above, a DomainError)."""
        return viscoelastic.rho_cubic(self._k.curve.nodes, U_K, RESAMPLE_K)

    def shape_factor(self, lam: float) -> float:
        """k_s(lambda) = t_s(lambda, 0)/(lambda - lambda^-3) of the full shape, a plain float.

        :class:`tubular_dea.shape_factor.ExactShapeFactor`: exact solves at 0 V on Lobatto points of
        sqrt(lambda - 1) (k_s = 3/4 + c sqrt(lambda - 1) + ..., c about 0.47 R/L: analytic in
        sqrt(lambda - 1), not in lambda), built at the first call (0.2-0.5 s, then shared by every spring
        of the same L/R), a cubic spline in plain floats on [1, 3] (within 1e-11 of cold exact solves at
        L/R from 2 to 40), one exact solve per call above 3 (1-5 ms). Its solver is its own: this
        spring's warm start (the FMU state) is not moved, and a value depends on lambda alone. For
        lambda < 1 (slack) k_s(1) = 3/4: the constant continuation.
        """
        return self._k(lam)

    @property
    def shape_factor_solves(self) -> int:
        """Exact solves the shape factor made (its build, and each call above stretch 3); not in n_solves."""
        return self._k.n_solves

