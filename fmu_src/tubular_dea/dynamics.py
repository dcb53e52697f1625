"""Lumped dynamic model of the actuator (eqs 27-31, made consistent).

States: x1 (m), the bottom disk's position below the top disk, positive
downward; v = dx1/dt (m/s); phi (V), the voltage across the membrane.

    dx1/dt  = v                                               (eq 29)
    m dv/dt = m g - F_el(x1, phi) - c v + F_ext               (eq 30)
    tau dphi/dt = u - phi                                     (eq 31)

Eqs 27-28 drop gravity through a pre-stretch argument; here the disk hangs
on the membrane, whose end sits at z = x1, and F_el is the axial force of
the displacement-controlled shape problem (:mod:`tubular_dea.springs`). At
rest F_el = m g + F_ext: the quasi-static problem of section 2. A slack
membrane carries no force, so the disk then falls freely. With the ideal
electrical model phi = u and there is no phi state.

The charge circuit (``electrical_model = "charge"``, issue 28) replaces eq 31's fitted lag by the
circuit it stands for: the amplifier drives the membrane's charge Q = C(x1, phi) phi through a series
resistance R_s, and a leakage resistance R_leak (none by default) lets it through the wall,

    dQ/dt = (u - phi)/R_s - phi/R_leak,          C: :mod:`tubular_dea.capacitance` (every shape model).

The state stays phi (the FMUs' declared state; Q is an output): with dQ/dt = (C + phi dC/dphi) dphi/dt
+ phi (dC/dx1) v,

    dphi/dt = [(u - phi)/R_s - phi/R_leak - phi (dC/dx1) v] / (C + phi dC/dphi),

the same ODE as in Q, explicit (C depends on phi through the shape, so phi = Q/C(x1, phi) would be an
implicit equation at every call). phi (dC/dx1) v is the motional current of a capacitor whose plates
move. With C constant and no leakage it is eq 31 with tau = R_s C; the default R_s makes R_s (C + phi
dC/dphi) = tau at the 2 kV rest point of Table 3 (:class:`tubular_dea.params.Parameters`). Unlike eq 31
it is integrated with the mechanics (Dormand-Prince), not exactly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from . import viscoelastic
from .errors import DomainError
from .generated import lumped as K
from .models import ELECTRICAL_MODELS, make_spring
from .params import Parameters
from .springs import FD_STEP


class StateSpec(NamedTuple):
    """One continuous state as the FMUs declare it (the variable table and the C header are made from these).

    ``nominal = nominal_in_L * L + nominal_abs`` (model exchange: an importer's absolute tolerances scale
    with it); ``integrated`` is False for the RC circuit's phi, which the stepper integrates exactly.
    """

    name: str
    unit: str
    derivative_unit: str
    description: str
    nominal_in_L: float
    nominal_abs: float
    integrated: bool = True


#: The states of eqs 29-31, in their declared order (the FMUs' continuous states). The nominals: x1 in
#: L, v in L per 0.1 s, phi in kV (pythonfmu3's default, 1 for all three, asked CVode for 1e-4 V on a
#: membrane at kilovolts).
STATES = (
    StateSpec("x1", "m", "m/s", "Position of the bottom disk below the top disk (z(L)); state", 1.0, 0.0),
    StateSpec("v", "m/s", "m/s2", "Velocity of the bottom disk, positive downward; state", 10.0, 0.0),
    StateSpec("phi", "V", "V/s", "Voltage across the membrane; state with electrical_model = rc or charge, "
              "equal to u with ideal", 0.0, 1000.0, integrated=False),
)


#: A branch whose tau is below this fraction of a step that failed is named in the refusal (the explicit
#: stepper follows it with sub-steps of about 3 tau); the native FMUs' header has it.
STIFF_TAU_FRACTION = 1e-2


def branch_states(n: int) -> tuple:
    """The two states of Maxwell branch n (:mod:`tubular_dea.viscoelastic`): A_n's axial and thickness
    entries, dimensionless, 1 when unstrained, lambda^-2 and lambda^2 when relaxed at stretch lambda."""
    return (StateSpec(f"visco_a1_{n}", "1", "1/s", f"Branch {n}'s internal variable a1 (A_{n}'s axial entry: "
                      "1 unstrained, (x1/L)^-2 relaxed); state", 0.0, 1.0),
            StateSpec(f"visco_a3_{n}", "1", "1/s", f"Branch {n}'s internal variable a3 (A_{n}'s thickness entry: "
                      "1 unstrained, (x1/L)^2 relaxed); state", 0.0, 1.0))


class DynamicModel:
    """Right-hand side, static equilibrium and linearization of eqs 29-31.

    Parameters
    ----------
    params : Parameters
    shape_model : {"cylinder", "uniaxial", "surrogate", "exact"}
        The spring F_el(x1, phi), see :mod:`tubular_dea.models`.
    electrical_model : {"rc", "ideal", "charge"}
        ``rc``: tau dphi/dt = u - phi; ``ideal``: phi = u; ``charge``: the membrane's charge through
        R_series, with its capacitance and leakage (module docstring).
    """

    def __init__(self, params: Parameters, shape_model: str = "cylinder",
                 electrical_model: str = "rc", **spring_kwargs):
        if electrical_model not in ELECTRICAL_MODELS:
            raise ValueError(
                f"unknown electrical_model {electrical_model!r}; choose one of {list(ELECTRICAL_MODELS)}"
            )
        self.p = params
        self.shape_model = shape_model
        self.electrical_model = electrical_model
        self.spring = make_spring(shape_model, params, **spring_kwargs)
        #: dv/dt of eq 30 made consistent, g + (F_ext - F_el - c v)/m: the generated kernel's closure
        #: (tubular_dea_build/lumped.py), called as acceleration(F_el, v, F_ext) at every stage
        self.acceleration = K.make_acceleration(params.g, params.c, 1.0 / params.m)
        self._inv_m = 1.0 / params.m
        self._c = params.c
        self._g = params.g
        self._inv_tau = 1.0 / params.tau
        self._ideal = electrical_model == "ideal"
        self._charge = electrical_model == "charge"
        self._inv_rs = 1.0 / params.R_series
        self._inv_leak = 1.0 / params.R_leak  # 0 for R_leak = inf: no leakage
        self._inv_L = 1.0 / params.L
        #: the branches that are on: (n, 2 pi R H G_n, 1/tau_n)
        self.branches = tuple((n, K.branch_scale(params.R, params.H, G)[0], 1.0 / tau) for n, G, tau in params.branches)
        for n, coef, inv_tau in self.branches:  # finite parameters whose products are not (5e-324 s, 1e308 Pa)
            if not (math.isfinite(inv_tau) and math.isfinite(coef)):
                raise ValueError(f"visco_tau{n} = {getattr(params, f'visco_tau{n}')!r} s, visco_G{n} = "
                                 f"{getattr(params, f'visco_G{n}')!r} Pa: the branch's rate 1/tau or its force "
                                 "scale 2 pi R H G is not finite")
        if self._charge and not (math.isfinite(self._inv_rs) and math.isfinite(self._inv_leak)):
            raise ValueError(f"R_series = {params.R_series!r} Ohm, R_leak = {params.R_leak!r} Ohm: a conductance "
                             "1/R is not finite (a denormal resistance)")
        if self._charge:  # phi is integrated with the mechanics
            self.states = self.states[:2] + (self.states[2]._replace(integrated=True),)
        if self.branches:
            self.states = self.states + tuple(spec for n, _, _ in self.branches for spec in branch_states(n))
            self.branch_factor = viscoelastic.energy_factor(self.spring)
            self.rates = viscoelastic.rates_function(self)  # generated: the stepper calls it at every stage
        if self._charge:
            self.rates = self._charge_rates(self.rates)

    #: The states in their declared order (:data:`STATES`); with viscoelastic branches on, two per branch
    #: follow (integrated: the stepper's Dormand-Prince method takes them with x1 and v).
    states = STATES

    @property
    def phi_integrated(self) -> bool:
        """True when phi is integrated with the mechanics (the charge circuit): the stepper's states are then
        (x1, v, phi, branches), and ``rates`` takes u after F_ext."""
        return self._charge

    def _charge_rates(self, mech):
        """rates(F_el, x1, v, phi, *z, F_ext, u) -> (dv/dt, dphi/dt, dz/dt ...): the mechanics' ``mech`` and
        the charge circuit's voltage rate (module docstring)."""
        cap = self.spring.capacitance
        inv_rs, inv_leak = self._inv_rs, self._inv_leak
        def refuse(phi, v, u, C, C_x1, C_phi):
            raise DomainError(f"phi = {phi!r} V: the membrane's differential capacitance C + phi dC/dphi = "
                              f"{C!r} + {phi!r} * {C_phi!r} F is not positive")

        # dphi/dt, D = C + phi dC/dphi > 0 checked: the generated kernel's closure
        rate = K.make_charge_rate(inv_rs, inv_leak, refuse)
        if not self.branches:  # the elastic model: eq 30 inline, no argument packing (called at every stage)
            acc = self.acceleration

            def elastic(F_el, x1, v, phi, F_ext, u):
                C, Cx, Cp = cap(x1, phi)
                return acc(F_el, v, F_ext), rate(phi, v, u, C, Cx, Cp)

            return elastic

        def rates(F_el, x1, v, phi, *rest):
            C, Cx, Cp = cap(x1, phi)
            dphi = rate(phi, v, rest[-1], C, Cx, Cp)
            k = mech(F_el, x1, v, *rest[:-1])
            return (k[0], dphi, *k[1:])

        return rates

    def charge(self, x1: float, phi: float) -> float:
        """The membrane's charge Q = C(x1, phi) phi, C (every electrical model: the voltage across it)."""
        return self.spring.capacitance(x1, phi)[0] * phi

    def amplifier_current(self, x1: float, v: float, phi: float, u: float) -> float:
        """The current drawn from the amplifier, A: (u - phi)/R_series for the charge circuit; for rc and
        ideal, where the circuit is not modelled, the membrane's charging current dQ/dt = (C + phi dC/dphi)
        dphi/dt + phi (dC/dx1) v (ideal: the voltage held over a step, dphi/dt = 0)."""
        if self._charge:
            return K.series_current(phi, u, self._inv_rs)[0]
        return K.membrane_current(phi, v, self.voltage_rate(phi, u), *self.spring.capacitance(x1, phi))[0]

    def steady_voltage(self, u: float) -> float:
        """The membrane voltage at rest under a held u: u (rc, ideal), u R_leak/(R_leak + R_series) (charge:
        the divider the leakage makes; u without leakage)."""
        if not self._charge or self._inv_leak == 0.0:
            return u
        return u * self._inv_rs / (self._inv_rs + self._inv_leak)

    @property
    def state_names(self) -> tuple:
        return tuple(s.name for s in self.states)

    @property
    def integrated_states(self) -> tuple:
        """x1, v, then any internal states: what the Dormand-Prince method integrates (phi is exact)."""
        return tuple(s.name for s in self.states if s.integrated)

    @property
    def internal_states(self) -> tuple:
        """The integrated states beyond x1 and v (the branches'; phi first with the charge circuit)."""
        return self.integrated_states[2:]

    @property
    def internal_atol(self) -> tuple:
        """The internal states' absolute tolerances per unit tolerance, (in L, absolute) pairs: their
        nominal values (the stepper's atol = tolerance * (L * in_L + absolute), as the native FMUs')."""
        specs = {s.name: s for s in self.states}
        return tuple((specs[n].nominal_in_L, specs[n].nominal_abs) for n in self.internal_states)

    def stiffness_hint(self, h: float) -> str:
        """'; visco_tau1 = 1e-09 s is far below this step: ...' when a branch relaxes much faster than the
        step h (the explicit integration follows it with sub-steps of about 3 tau), or the charge circuit
        charges much faster, else ''."""
        if self._charge:  # the circuit's time constant, C of the undeformed tube (the order of magnitude)
            tau_c = self.p.capacitance_scale / (self._inv_rs + self._inv_leak)
            if tau_c < STIFF_TAU_FRACTION * h:
                what = "C R_series" if self._inv_leak == 0.0 else "C R_series R_leak/(R_series + R_leak)"
                rc = (", or electrical_model = rc with tau = C R_series (eq 31, integrated exactly)"
                      if self._inv_leak == 0.0 else "")
                return (f"; the charge circuit's time constant {what} = {tau_c:.3g} s (C: the undeformed tube's) is "
                        "far below this step: the explicit integration follows it with sub-steps of about 3 times "
                        f"that, so take shorter steps, or model exchange{rc}")
        if not self.branches:
            return ""
        n, _, inv_tau = max(self.branches, key=lambda b: b[2])
        if not 1.0 / inv_tau < STIFF_TAU_FRACTION * h:
            return ""
        return (f"; visco_tau{n} = {1.0 / inv_tau:.3g} s is far below this step: the explicit integration follows "
                "the branch with sub-steps of about 3 tau, so take shorter steps, or model exchange")

    def internal_rest(self, x1: float) -> tuple:
        """The internal states at rest at x1: each branch relaxed there, (lambda^-2, lambda^2) (none in the
        elastic model). The tube has hung at x1 for ever; at x1 = L the branches are unstrained."""
        lam = x1 * self._inv_L
        return tuple(a for _ in self.branches for a in viscoelastic.relaxed(lam))

    def branch_force(self, x1: float, z) -> float:
        """The branches' axial force sum F_n, N (:mod:`tubular_dea.viscoelastic`), z = (a1, a3) per branch."""
        if not self.branches:
            return 0.0
        viscoelastic.refuse_branch_states(self.branches, z)  # as the rates refuse it
        rho, drho = self.branch_factor(x1 * self._inv_L)
        F = 0.0
        for j, (_, coef, _) in enumerate(self.branches):  # the generated kernel's force, in the branches' order
            F += K.branch(x1, z[2 * j], z[2 * j + 1], self._inv_L, coef, 0.0, rho, drho)[0]
        return F

    def rates(self, F_el: float, x1: float, v: float, *internal_and_F_ext):
        """(dv/dt, d(internal)/dt ...): the integrated states' derivatives beyond dx1/dt = v.

        The stepper calls :meth:`acceleration` itself when there are no internal states; a model
        with internal states overrides this (``internal_and_F_ext`` = (z1, ..., F_ext)).
        """
        *z, F_ext = internal_and_F_ext
        return (self.acceleration(F_el, v, F_ext),)

    def membrane_voltage(self, phi: float, u: float) -> float:
        """The voltage across the membrane: the state phi (rc), or u itself (ideal source)."""
        return u if self._ideal else phi

    def voltage_rate(self, phi: float, u: float) -> float:
        """dphi/dt of eq 31: (u - phi)/tau; 0 for the ideal source (phi = u, no state)."""
        return 0.0 if self._ideal else K.rc_rate(phi, u, self._inv_tau)[0]

    def derivatives(self, states, u: float, F_ext: float = 0.0, F_el: float | None = None) -> tuple:
        """The states' time derivatives in their declared order (eqs 29-31: dx1/dt, dv/dt, dphi/dt).

        F_el is the spring's force at (x1, membrane voltage) unless given
        (a caller outside the spring's domain may pass 0: no force).
        """
        x1, v, phi, *z = states
        if F_el is None:
            F_el = self.spring.force(x1, self.membrane_voltage(phi, u))
        if self._charge:
            return (v, *self.rates(F_el, x1, v, phi, *z, F_ext, u))
        rest = self.rates(F_el, x1, v, *z, F_ext)
        return (v, rest[0], self.voltage_rate(phi, u), *rest[1:])

    def rhs(self, *args, F_el: float | None = None):
        """:meth:`derivatives` with the states and inputs in a row: ``rhs(x1, v, phi, u[, F_ext[, F_el]])``
        (the form scipy's solve_ivp takes: ``lambda t, y: model.rhs(*y, u)``)."""
        n = len(self.state_names)
        states, inputs = args[:n], args[n:]
        if len(inputs) > 2:
            F_el = inputs[2]
        return self.derivatives(states, inputs[0], inputs[1] if len(inputs) > 1 else 0.0, F_el)

    def equilibrium(self, phi: float, F_ext: float = 0.0) -> float:
        """Static x1 (m) with F_el(x1, phi) = m g + F_ext: the force-controlled problem (phi the membrane
        voltage: :meth:`steady_voltage` of a held u)."""
        return self.spring.equilibrium(self.p.m * self.p.g + F_ext, phi)

    def linearize(self, states, u: float, F_ext: float = 0.0):
        """(A, B): d(derivatives)/d(states) and d(derivatives)/d(u, F_ext) at a point, for any number of
        declared states (eq 32 for x1, v, phi, extended to the branches).

        The Jacobian is the generated kernel's (``jacobian_rc``, ``jacobian_ideal``, ``jacobian_charge`` of
        :mod:`tubular_dea.generated.lumped`): the rates of tubular_dea_build/lumped.py differentiated by
        sympy, the shape model's own gradient of the force (exact for the closed forms) and energy factor
        entering through the chain rule; 0 where the disk sees no force (the total F_el + sum F_n clipped at
        0). The charge circuit's phi row is differenced (:meth:`_charge_row`): it needs the capacitance's
        second derivatives. A model with a state that lumped.py does not declare (a prototype subclass) is
        differenced instead (:meth:`_differenced_linearization`).
        """
        states = [float(x) for x in states]
        names = self.state_names
        if not set(names) <= set(K.COLUMNS):
            return self._differenced_linearization(states, u, F_ext)
        n = len(states)
        x1, phi = states[0], states[2]
        z = states[3:]
        phi_m = self.membrane_voltage(phi, u)
        F0, Fx, Fp = self.spring.force_and_gradient(x1, phi_m)
        args = {"x1": x1, "F_x1": Fx, "F_phi": Fp, "c": self._c, "inv_m": self._inv_m, "inv_L": self._inv_L,
                "inv_tau": self._inv_tau, "rho": 1.0, "drho": 0.0, "d2rho": 0.0}
        for b in range(1, len(viscoelastic.BRANCHES) + 1):  # a branch that is off: no force, no rate
            args.update({f"coef{b}": 0.0, f"inv_tau{b}": 0.0, f"visco_a1_{b}": 1.0, f"visco_a3_{b}": 1.0})
        F_total = F0
        if self.branches:
            lam = x1 * self._inv_L
            args["rho"], args["drho"] = self.branch_factor(lam)
            args["d2rho"] = viscoelastic.curvature(self.branch_factor, lam)
            for j, (b, coef, inv_tau) in enumerate(self.branches):
                args.update({f"coef{b}": coef, f"inv_tau{b}": inv_tau, f"visco_a1_{b}": z[2 * j],
                             f"visco_a3_{b}": z[2 * j + 1]})
            F_total = F0 + self.branch_force(x1, z)
        args["on"] = 1.0 if F_total > 0.0 else 0.0  # slack: no force, no gradient
        kernel = getattr(K, f"jacobian_{self.electrical_model}")
        values = kernel(*(args[a] for a in K.ARGUMENTS[kernel.__name__]))
        col = {name: k for k, name in enumerate((*names, "u", "F_ext"))}
        J = np.zeros((n, n + 2))
        for (row, column), value in zip(K.ENTRIES[kernel.__name__], values):
            if row in col and column in col:  # the branches that are off have no states here
                J[col[row], col[column]] = value
        if self._charge:
            J[2, :3], J[2, n] = self._charge_row(x1, states[1], phi, u)
        return J[:, :n], J[:, n:]

    def _differenced_linearization(self, states, u, F_ext):
        """(A, B) by central differences of :meth:`derivatives`, the membrane force held on its tangent (the
        spring's own gradient): for eqs 29-31, linear in everything but the force, exact up to rounding;
        for a state the generated model does not know, its rates' own differences."""
        n = len(states)
        i_x, i_phi = self.state_names.index("x1"), self.state_names.index("phi")
        phi_m = self.membrane_voltage(states[i_phi], u)
        F0, Fx, Fp = self.spring.force_and_gradient(states[i_x], phi_m)

        def f(z):  # z = states + (u, F_ext), the force on its tangent
            dphi_m = self.membrane_voltage(z[i_phi], z[n]) - phi_m
            F = F0 + Fx * (z[i_x] - states[i_x]) + Fp * dphi_m
            return np.array(self.derivatives(z[:n], z[n], z[n + 1], F_el=F))

        z0 = np.array(list(states) + [u, F_ext])
        scale = np.array([s.nominal_in_L * self.p.L + s.nominal_abs for s in self.states]
                         + [max(abs(u), 1.0), max(abs(F_ext), self.p.m * self.p.g, 1e-6)])
        J = np.empty((n, n + 2))
        for k in range(n + 2):
            dz = np.zeros(n + 2)
            dz[k] = 1e-6 * scale[k]
            J[:, k] = (f(z0 + dz) - f(z0 - dz)) / (2.0 * dz[k])
        return J[:, :n], J[:, n:]

    def _charge_row(self, x1, v, phi, u):
        """d(dphi/dt)/d(x1, v, phi) and d/du of the charge circuit: central differences of its rate, steps
        FD_STEP times the states' nominals (u: phi's), as the native FMUs' dea_jacobian. The rate holds C and
        its first derivatives; the row needs their derivatives too, which only the shape model has (the
        surrogate's as its interpolant's)."""
        rate = self._charge_rates(lambda F, x1, v, *zF: (0.0,))
        z0 = [x1, v, phi, u]
        L = self.p.L
        nominal = [s.nominal_in_L * L + s.nominal_abs for s in STATES]
        row = []
        for k, h in enumerate((*nominal, nominal[2])):
            dz = FD_STEP * h
            zp, zm = list(z0), list(z0)
            zp[k] += dz
            zm[k] -= dz
            row.append((rate(0.0, zp[0], zp[1], zp[2], 0.0, zp[3])[1] - rate(0.0, zm[0], zm[1], zm[2], 0.0, zm[3])[1])
                       / (2.0 * dz))
        return row[:3], row[3]

    def jacobian(self, x1: float, phi: float):
        """f1, f2, f3, 1/RC of eq 32 from the spring's own gradient (any shape model; the rc and ideal
        circuits: the charge circuit's phi row couples to x1 and v, which eq 32 has no place for, so there
        it is ValueError: use :meth:`linearize`)."""
        if self._charge:
            raise ValueError("electrical_model charge: eq 32's f1, f2, f3, 1/RC do not describe its phi row (the "
                             "motional current couples phi to v); use DynamicModel.linearize over every state")
        _, dF_dx1, dF_dphi = self.spring.force_and_gradient(x1, phi)
        return Linearization(
            f1=-dF_dx1 * self._inv_m, f2=-self._c * self._inv_m,
            f3=-dF_dphi * self._inv_m, inv_rc=self._inv_tau,
        )


@dataclass(frozen=True)
class Linearization:
    """Entries of the Jacobian of eq 32, in SI units.

    f1 : 1/s^2 (d(dv/dt)/dx1), f2 : 1/s, f3 : m/(s^2 V), inv_rc : 1/s.
    """

    f1: float
    f2: float
    f3: float
    inv_rc: float

    def state_space(self):
        """(A, B, C, D) of eq 32 with output x1: numpy arrays."""
        A = np.array([[0.0, 1.0, 0.0], [self.f1, self.f2, self.f3], [0.0, 0.0, -self.inv_rc]])
        B = np.array([[0.0], [0.0], [self.inv_rc]])
        C = np.array([[1.0, 0.0, 0.0]])
        D = np.zeros((1, 1))
        return A, B, C, D

    def transfer_function(self):
        """(num, den) of eq 33: G(s) = (f3/RC) / (s^3 + (1/RC - f2) s^2 - (f1 + f2/RC) s - f1/RC)."""
        a = self.inv_rc
        return [self.f3 * a], [1.0, a - self.f2, -(self.f1 + self.f2 * a), -self.f1 * a]

    def as_dict(self):
        return {"f1": self.f1, "f2": self.f2, "f3": self.f3, "inv_rc": self.inv_rc}


def analytic_linearization(params: Parameters, lambda1: float, phi: float) -> Linearization:
    """Linearization of eq 34 (uniform cylinder) derived correctly.

    From F_el = 2 pi R H mu [(1 - eps phi^2/(mu H^2)) lambda1 - lambda1^-3],
    lambda1 = x1/L:

        f1 = -(2 pi H mu R/(m L)) (1 - eps phi^2/(mu H^2) + 3/lambda1^4)      [1/s^2]
        f2 = -c/m                                                             [1/s]
        f3 = 4 pi R eps lambda1 phi/(m H)                                     [m/(s^2 V)]
        1/RC = 1/tau                                                          [1/s]

    The paper's eq 35 has the bracket with the opposite sign and an extra
    factor 2 pi H mu; eqs 36 and 37 carry the same extra factor (249.95 N/m
    for Table 3), which is not a unit conversion. At its stated operating
    point (phi = 2000 V, lambda1 = 1.1127, m = 20.04 g, mu = 76500 Pa) the
    paper prints f1 = -870.0983 and f3 = 0.3093; the formulas above give
    f1 = -3766 1/s^2 and f3 = 1.2375e-3 m/(s^2 V). Eq 37 as printed does
    give 0.3093 (see :func:`paper_eq37`); no reading of eq 35 reproduces
    -870.0983 (``docs/paper-notes.md``).
    """
    p = params
    e = p.e(phi)
    f1 = -(2.0 * math.pi * p.H * p.mu * p.R / (p.m * p.L)) * (1.0 - e + 3.0 / lambda1 ** 4)
    f3 = 4.0 * math.pi * p.R * p.eps * lambda1 * phi / (p.m * p.H)
    return Linearization(f1=f1, f2=-p.c / p.m, f3=f3, inv_rc=1.0 / p.tau)


def paper_eq37(params: Parameters, lambda1: float, phi: float) -> float:
    """Eq 37 exactly as printed: (4 pi R eps/(m H)) lambda1 x3 * 2 pi H mu."""
    p = params
    return 4.0 * math.pi * p.R * p.eps / (p.m * p.H) * lambda1 * phi * 2.0 * math.pi * p.H * p.mu


#: The paper's printed numbers (section 3.3, eqs 38-39), for comparison only.
PAPER = {
    "operating_point": {"phi_V": 2000.0, "lambda1": 1.1127, "load_gf": 20.04},
    "analytic": {"f1": -870.0983, "f3": 0.3093},
    "fitted": {"f1": -856.2159, "f2": -12.4962, "f3": 0.3139, "inv_rc": 3.5038},
    "eq38": {"num": [1.1], "den": [1.0, 16.0, 900.0, 3000.0]},
}
