"""FMI-independent glue shared by the FMI 2.0 and FMI 3.0 adapters.

* :data:`VARIABLES` -- the one declarative table of the FMUs' variables
  (name, type, causality, variability, start, unit, description); both
  adapters register exactly these, so the two FMUs have the same interface.
* :class:`TubularDEAModel` -- one FMU instance's model: parameters, inputs,
  states, initialization at the static equilibrium, the co-simulation step
  and the model-exchange derivatives, save/restore of the state.

No FMI library is imported here (like the physics core below it).

Co-simulation integration
-------------------------
The inputs are held constant over a communication step (zero-order hold).
The RC circuit, tau dphi/dt = u - phi (eq 31), is linear and is integrated
exactly: phi(t + s) = u + (phi(t) - u) exp(-s/tau), so any tau is stable,
however small against the step. The mechanics (eqs 29-30), driven by that
exact phi(t), are integrated by an adaptive Dormand-Prince 5(4) method with
step-size control on a mixed absolute/relative error (tolerance
``cs_tolerance``), as many sub-steps as each communication step needs; the
last accepted sub-step size is carried over to the next communication step.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path

from tubular_dea import DynamicModel, Parameters
from tubular_dea.errors import ConvergenceError, DomainError
from tubular_dea.params import TABLE3

UNITS = {
    # name: SI base-unit exponents (kg, m, s, A)
    "m": dict(m=1),
    "m/s": dict(m=1, s=-1),
    "m/s2": dict(m=1, s=-2),
    "kg": dict(kg=1),
    "s": dict(s=1),
    "N": dict(kg=1, m=1, s=-2),
    "N.s/m": dict(kg=1, s=-1),
    "V": dict(kg=1, m=2, s=-3, A=-1),
    "V/s": dict(kg=1, m=2, s=-4, A=-1),
    "Pa": dict(kg=1, m=-1, s=-2),
    "F/m": dict(kg=-1, m=-3, s=4, A=2),
    "1": dict(),
}


@dataclass(frozen=True)
class Var:
    """One FMU variable. ``kind`` is real, string, boolean or integer."""

    name: str
    kind: str
    causality: str  # parameter, input, output, local
    variability: str  # fixed, continuous, discrete
    start: object
    unit: str | None
    description: str
    derivative_of: str | None = None  # model exchange: the state this is the derivative of
    me_only: bool = False


P = TABLE3
VARIABLES = (
    # inputs
    Var("u", "real", "input", "continuous", 0.0, "V", "Amplifier voltage command (the RC circuit's input, eq 31)"),
    Var("F_ext", "real", "input", "continuous", 0.0, "N",
        "External force on the bottom disk, positive downward (taps, disturbances)"),
    # outputs (x1, v, phi are the continuous states)
    Var("x1", "real", "output", "continuous", None, "m",
        "Position of the bottom disk below the top disk (z(L)); state"),
    Var("v", "real", "output", "continuous", None, "m/s", "Velocity of the bottom disk, positive downward; state"),
    Var("phi", "real", "output", "continuous", None, "V",
        "Voltage across the membrane; state with electrical_model = rc, equal to u with ideal"),
    Var("F_el", "real", "output", "continuous", None, "N",
        "Axial force of the membrane on the bottom disk, upward (0 when the membrane is slack)"),
    Var("stretch", "real", "output", "continuous", None, "1", "End-to-end stretch x1/L"),
    Var("r_min", "real", "output", "continuous", None, "m",
        "Smallest radius of the tube (R for the cylinder model); computed only when read"),
    Var("n_shape_solves", "integer", "output", "discrete", None, None,
        "Number of shape solves (eqs 21-24) so far: 0 when no effect needs the shape"),
    # physical parameters (Table 3 preset)
    Var("R", "real", "parameter", "fixed", P.R, "m", "Undeformed tube radius (and the disks' radius)"),
    Var("H", "real", "parameter", "fixed", P.H, "m", "Undeformed membrane thickness"),
    Var("L", "real", "parameter", "fixed", P.L, "m", "Undeformed membrane length between the disks"),
    Var("mu", "real", "parameter", "fixed", P.mu, "Pa", "Shear modulus (neo-Hookean, eq 17)"),
    Var("eps", "real", "parameter", "fixed", P.eps, "F/m", "Permittivity of the membrane"),
    Var("m", "real", "parameter", "fixed", P.m, "kg", "Moving mass: the load on the bottom disk"),
    Var("c", "real", "parameter", "fixed", P.c, "N.s/m", "Lumped viscous damping of the disk (eq 30)"),
    Var("tau", "real", "parameter", "fixed", P.tau, "s", "RC time constant of the circuit (eq 31)"),
    Var("g", "real", "parameter", "fixed", P.g, "m/s2", "Gravitational acceleration"),
    # structural parameters
    Var("shape_model", "string", "parameter", "fixed", "cylinder", None,
        "Membrane spring: cylinder (eq 34), uniaxial (free uniaxial state), surrogate (table of exact "
        "solutions) or exact (full shape, eqs 21-24)"),
    Var("electrical_model", "string", "parameter", "fixed", "rc", None,
        "rc: tau dphi/dt = u - phi; ideal: phi = u"),
    # initialization and numerics
    Var("init_equilibrium", "boolean", "parameter", "fixed", True, None,
        "Start at the static equilibrium for the initial inputs (else from x1_0, v_0, phi_0)"),
    Var("x1_0", "real", "parameter", "fixed", P.L, "m", "Initial x1 when init_equilibrium is false"),
    Var("v_0", "real", "parameter", "fixed", 0.0, "m/s", "Initial v when init_equilibrium is false"),
    Var("phi_0", "real", "parameter", "fixed", 0.0, "V", "Initial phi when init_equilibrium is false"),
    Var("cs_tolerance", "real", "parameter", "fixed", 1e-8, "1",
        "Co-simulation: relative tolerance of the internal Dormand-Prince 5(4) integration"),
    Var("shape_rtol", "real", "parameter", "fixed", 1e-10, "1",
        "Exact shape model: tolerance of the shape solver (Chebyshev coefficient tail)"),
    Var("surrogate_points", "integer", "parameter", "fixed", 40, None,
        "Surrogate: table points per axis; other than the shipped 40 builds a table at initialization"),
    # model exchange derivatives
    Var("der_x1", "real", "local", "continuous", None, "m/s", "Derivative of x1", derivative_of="x1", me_only=True),
    Var("der_v", "real", "local", "continuous", None, "m/s2", "Derivative of v", derivative_of="v", me_only=True),
    Var("der_phi", "real", "local", "continuous", None, "V/s", "Derivative of phi", derivative_of="phi", me_only=True),
)

PHYSICAL = ("R", "H", "L", "mu", "eps", "m", "c", "tau", "g")
SURROGATE_TABLE = "surrogate_table.npz"  # in the FMU's resources, built by build_fmu.py
SURROGATE_POINTS = 40  # per axis, the shipped table
STATES = ("x1", "v", "phi")

DEFAULT_EXPERIMENT = dict(start_time=0.0, stop_time=2.0, step_size=1e-3, tolerance=1e-8)

DESCRIPTION = (
    "Dielectric elastomer tubular actuator: a hanging mass on a neo-Hookean tube driven through an "
    "RC circuit (physics-lumped model, eqs 27-31 made consistent). SI units."
)

# Dormand-Prince 5(4) coefficients.
_C2, _C3, _C4, _C5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
_A21 = 1 / 5
_A31, _A32 = 3 / 40, 9 / 40
_A41, _A42, _A43 = 44 / 45, -56 / 15, 32 / 9
_A51, _A52, _A53, _A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
_A61, _A62, _A63, _A64, _A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
_B1, _B3, _B4, _B5, _B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
_E1, _E3, _E4, _E5, _E6, _E7 = (71 / 57600, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40)


class StepRejected(Exception):
    """A communication step the physics cannot take; the state is left as it was.

    ``error`` marks a step refused because the instance cannot step at all
    (failed or missing initialization): FMI 3 returns Error for it, not Discard.
    """

    def __init__(self, message, error=False):
        super().__init__(message)
        self.error = error


class TubularDEAModel:
    """The state and the numerics of one FMU instance (FMI-independent)."""

    def __init__(self):
        for v in VARIABLES:
            if v.start is not None:
                setattr(self, v.name, v.start)
        self.x1 = P.L
        self.v = 0.0
        self.phi = 0.0
        self.time = 0.0
        self.dyn: DynamicModel | None = None
        self._h = None  # sub-step size carried between communication steps
        self._fsal = None  # (x1, v, phi, F_ext, dv/dt) at the end of the last step
        self._rmin_cache = (None, None, None)
        self.domain_message = None
        self.resources = None  # the FMU's resources folder (the surrogate table lives there)
        self.error = None  # set when initialization failed: every later step reports it

    # -- initialization -------------------------------------------------------
    def try_initialize(self):
        """Initialize; on invalid input keep the message in ``self.error`` and return it.

        The adapters never let an exception reach the FMI wrapper: pythonfmu
        turns any Python exception into fmi2Fatal/fmi3Fatal (and the FMI 2.0
        wrapper then crashes in fmi2FreeInstance). The error is logged at
        initialization and returned by every later doStep instead.
        """
        self.error = None
        try:
            self.initialize()
        except (ValueError, ConvergenceError) as exc:
            self.error = f"initialization failed: {exc}"
            self.dyn = None
        except Exception as exc:  # noqa: BLE001 -- never let it reach the wrapper (fatal)
            self.error = f"initialization failed: internal error {type(exc).__name__}: {exc}"
            self.dyn = None
        return self.error

    def initialize(self):
        """Validate the parameters and set the initial state. Raises ValueError with a message."""
        params = Parameters(**{k: getattr(self, k) for k in PHYSICAL})
        if not (isinstance(self.cs_tolerance, float) and 1e-14 <= self.cs_tolerance <= 1e-2):
            raise ValueError(f"parameter cs_tolerance must be in [1e-14, 1e-2], got {self.cs_tolerance!r}")
        if self.shape_model == "exact":
            params.check_aspect_ratio()
        for name in ("u", "F_ext"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"input {name} must be finite, got {getattr(self, name)!r}")
        if not (isinstance(self.shape_rtol, float) and 1e-14 <= self.shape_rtol <= 1e-4):
            raise ValueError(f"parameter shape_rtol must be in [1e-14, 1e-4], got {self.shape_rtol!r}")
        if not (isinstance(self.surrogate_points, int) and 6 <= self.surrogate_points <= 80):
            raise ValueError(f"parameter surrogate_points must be an integer in [6, 80], got {self.surrogate_points!r}")
        kwargs = {}
        if self.shape_model == "exact":
            kwargs["rtol"] = self.shape_rtol
        elif self.shape_model == "surrogate":
            table = Path(self.resources) / SURROGATE_TABLE if self.resources else None
            if self.surrogate_points == SURROGATE_POINTS and table is not None and table.exists():
                kwargs["path"] = table
            else:  # another resolution (or no shipped table): built now, a few seconds
                from tubular_dea.surrogate import build_table

                kwargs["table"] = build_table(params, ne=self.surrogate_points, ns=self.surrogate_points)
        self.dyn = DynamicModel(params, self.shape_model, self.electrical_model, **kwargs)
        if self.init_equilibrium:
            phi = self.u
            try:
                self.x1 = self.dyn.equilibrium(phi, self.F_ext)
            except DomainError as exc:
                raise ValueError(f"no static equilibrium for the initial inputs u = {self.u!r} V, "
                                 f"F_ext = {self.F_ext!r} N: {exc}") from None
            self.v = 0.0
            self.phi = phi
        else:
            for name in ("x1_0", "v_0", "phi_0"):
                if not math.isfinite(getattr(self, name)):
                    raise ValueError(f"parameter {name} must be finite, got {getattr(self, name)!r}")
            if self.x1_0 <= 0.0:
                raise ValueError(f"parameter x1_0 must be > 0, got {self.x1_0!r}")
            self.x1, self.v = self.x1_0, self.v_0
            self.phi = self.u if self.electrical_model == "ideal" else self.phi_0
        self._force(self.x1, self.phi)  # raises if the initial state is outside the domain
        self._h = None
        self._fsal = None

    # -- outputs --------------------------------------------------------------
    def _phi_eff(self):
        return self.u if self.electrical_model == "ideal" else self.phi

    def _force(self, x1, phi):
        return self.dyn.spring.force(x1, phi)

    @property
    def phi_out(self):
        return self._phi_eff()

    @property
    def F_el(self):
        if self.dyn is None:
            return 0.0
        try:
            return self._force(self.x1, self._phi_eff())
        except Exception:  # noqa: BLE001 -- outside the domain (ME may set any state): no force
            return 0.0

    @property
    def n_shape_solves(self):
        spring = self.dyn.spring if self.dyn is not None else None
        return int(getattr(spring, "n_solves", 0))

    @property
    def stretch(self):
        return self.x1 / self.L

    @property
    def r_min(self):
        if self.dyn is None:
            return self.R
        key = (self.x1, self._phi_eff())
        if self._rmin_cache[0] != key:
            try:
                r = self.dyn.spring.r_min(*key)
            except Exception:  # noqa: BLE001 -- no shape there: report the disks' radius
                r = self.R
            self._rmin_cache = (key, None, r)
        return self._rmin_cache[2]

    # -- model exchange -------------------------------------------------------------
    def derivatives(self):
        """[dx1/dt, dv/dt, dphi/dt] at the current states and inputs (eqs 29-31)."""
        dyn = self.dyn
        if dyn is None:
            self.domain_message = self.error or "derivatives requested before initialization"
            return [0.0, 0.0, 0.0]
        phi = self._phi_eff()
        try:
            F = dyn.spring.force(self.x1, phi)
        except Exception:  # noqa: BLE001 -- domain errors above all; never fatal
            F = 0.0  # outside the domain the membrane carries no force; the caller logs it
            self.domain_message = f"t = {self.time:.6g} s: x1 = {self.x1!r} m, phi = {phi!r} V outside the model's domain"
        p = dyn.p
        dv = p.g + (self.F_ext - F - p.c * self.v) / p.m
        dphi = 0.0 if self.electrical_model == "ideal" else (self.u - self.phi) / p.tau
        return [self.v, dv, dphi]

    # -- co-simulation --------------------------------------------------------------
    def step(self, t, h):
        """Advance from t to t + h. Raises StepRejected (state unchanged) if the physics cannot."""
        if self.error is not None:
            raise StepRejected(self.error, error=True)
        if self.dyn is None:
            raise StepRejected("doStep called before initialization (exitInitializationMode)", error=True)
        u, F_ext = self.u, self.F_ext
        if not (math.isfinite(u) and math.isfinite(F_ext)):
            raise StepRejected(f"non-finite input at t = {t:.6g} s: u = {u!r}, F_ext = {F_ext!r}")
        if not (math.isfinite(h) and h > 0.0):
            raise StepRejected(f"communication step must be finite and > 0, got {h!r}")
        saved = (self.x1, self.v, self.phi, self._h)
        try:
            self._integrate(h, u, F_ext)
        except (DomainError, ConvergenceError) as exc:
            self.x1, self.v, self.phi, self._h = saved
            raise StepRejected(f"step from t = {t:.9g} s by {h:.3g} s rejected, state kept: {exc}") from None
        except Exception as exc:  # noqa: BLE001 -- an unexpected failure must not become fmiFatal
            self.x1, self.v, self.phi, self._h = saved
            raise StepRejected(f"step from t = {t:.9g} s rejected by an internal error, state kept: "
                               f"{type(exc).__name__}: {exc}") from None
        if not (math.isfinite(self.x1) and math.isfinite(self.v)):
            self.x1, self.v, self.phi, self._h = saved
            raise StepRejected(f"step from t = {t:.9g} s by {h:.3g} s gave a non-finite state; state kept")
        self.time = t + h

    def _integrate(self, h, u, F_ext):
        """Exact RC circuit plus adaptive Dormand-Prince 5(4) for the mechanics (see module doc).

        Hot path: plain floats, no per-stage function call for phi (d0 = 0 for
        the ideal source makes phi = u), and the first stage reused (FSAL)
        when the state and the force input are those the last step ended with.
        """
        dyn = self.dyn
        p = dyn.p
        force = dyn.spring.force
        g, c, inv_m = p.g, p.c, 1.0 / p.m
        exp = math.exp
        d0 = 0.0 if self.electrical_model == "ideal" else self.phi - u
        inv_tau = 1.0 / p.tau
        rtol = self.cs_tolerance
        atol_x = rtol * p.L
        atol_v = rtol * p.L * 100.0  # 1/s: velocity scale L per 10 ms

        x, v = self.x1, self.v
        s = 0.0
        hs = self._h if self._h is not None else min(h, 1e-3)
        hs = min(hs, h)
        fsal = self._fsal
        if fsal is not None and fsal[0] == x and fsal[1] == v and fsal[2] == self.phi and fsal[3] == F_ext:
            k1v = fsal[4]
        else:
            k1v = g + (F_ext - force(x, u + d0) - c * v) * inv_m
        k1x = v
        n_reject = 0
        while s < h:
            last = s + hs >= h * (1.0 - 1e-12)
            if last:
                hs = h - s
            x2 = x + hs * _A21 * k1x
            v2 = v + hs * _A21 * k1v
            k2x = v2
            k2v = g + (F_ext - force(x2, u + d0 * exp(-(s + _C2 * hs) * inv_tau)) - c * v2) * inv_m
            x3 = x + hs * (_A31 * k1x + _A32 * k2x)
            v3 = v + hs * (_A31 * k1v + _A32 * k2v)
            k3x = v3
            k3v = g + (F_ext - force(x3, u + d0 * exp(-(s + _C3 * hs) * inv_tau)) - c * v3) * inv_m
            x4 = x + hs * (_A41 * k1x + _A42 * k2x + _A43 * k3x)
            v4 = v + hs * (_A41 * k1v + _A42 * k2v + _A43 * k3v)
            k4x = v4
            k4v = g + (F_ext - force(x4, u + d0 * exp(-(s + _C4 * hs) * inv_tau)) - c * v4) * inv_m
            x5 = x + hs * (_A51 * k1x + _A52 * k2x + _A53 * k3x + _A54 * k4x)
            v5 = v + hs * (_A51 * k1v + _A52 * k2v + _A53 * k3v + _A54 * k4v)
            k5x = v5
            k5v = g + (F_ext - force(x5, u + d0 * exp(-(s + _C5 * hs) * inv_tau)) - c * v5) * inv_m
            ph_end = u + d0 * exp(-(s + hs) * inv_tau)
            x6 = x + hs * (_A61 * k1x + _A62 * k2x + _A63 * k3x + _A64 * k4x + _A65 * k5x)
            v6 = v + hs * (_A61 * k1v + _A62 * k2v + _A63 * k3v + _A64 * k4v + _A65 * k5v)
            k6x = v6
            k6v = g + (F_ext - force(x6, ph_end) - c * v6) * inv_m
            xn = x + hs * (_B1 * k1x + _B3 * k3x + _B4 * k4x + _B5 * k5x + _B6 * k6x)
            vn = v + hs * (_B1 * k1v + _B3 * k3v + _B4 * k4v + _B5 * k5v + _B6 * k6v)
            k7x = vn
            k7v = g + (F_ext - force(xn, ph_end) - c * vn) * inv_m
            ex = hs * (_E1 * k1x + _E3 * k3x + _E4 * k4x + _E5 * k5x + _E6 * k6x + _E7 * k7x)
            ev = hs * (_E1 * k1v + _E3 * k3v + _E4 * k4v + _E5 * k5v + _E6 * k6v + _E7 * k7v)
            sx = atol_x + rtol * max(abs(x), abs(xn))
            sv = atol_v + rtol * max(abs(v), abs(vn))
            err = math.sqrt(0.5 * ((ex / sx) ** 2 + (ev / sv) ** 2))
            if err <= 1.0 or hs <= 1e-14 * max(1.0, h):
                s = h if last else s + hs
                x, v = xn, vn
                k1x, k1v = k7x, k7v  # FSAL
                fac = 0.9 * err ** -0.2 if err > 1e-10 else 5.0
                hs = hs * min(5.0, max(0.2, fac))
                self._h = hs
            else:
                n_reject += 1
                if n_reject > 200:
                    raise ConvergenceError("internal integration: too many rejected sub-steps")
                hs *= max(0.1, 0.9 * err ** -0.25)
        phi = u + d0 * exp(-h * inv_tau)
        self.x1, self.v, self.phi = x, v, phi
        # k7 is the derivative at the new state for this F_ext: reusable while nothing changes.
        self._fsal = (x, v, phi, F_ext, k1v)

    # -- state save / restore -------------------------------------------------------
    def _solver(self):
        """The spring's shape solver if it has one yet (never creates it)."""
        if self.dyn is None:
            return None
        d = vars(self.dyn.spring)
        return d.get("solver") or d.get("_exact")

    def get_state(self):
        solver = self._solver()
        warm = copy.deepcopy(solver._last) if solver is not None else None
        return (self.time, self.x1, self.v, self.phi, self.u, self.F_ext, self._h, self._fsal, warm)

    def set_state(self, state):
        self.time, self.x1, self.v, self.phi, self.u, self.F_ext, self._h, self._fsal, warm = state
        solver = self._solver()
        if solver is not None:
            solver._last = copy.deepcopy(warm)
            solver._pending_small = None
        self._rmin_cache = (None, None, None)
