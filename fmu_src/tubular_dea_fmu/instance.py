"""One FMU instance, FMI-independent: what both Python adapters (FMI 2.0 and 3.0) share.

:class:`TubularDEAModel` holds the variables' values of :data:`~tubular_dea_fmu.variables.VARIABLES`,
initializes (parameters checked, the static equilibrium) and maps the physics core's exceptions to
what an FMI call reports. The physics, the time stepping and the state live in the core
(:class:`tubular_dea.Plant` over :class:`tubular_dea.DynamicModel`); no FMI library is imported here.
"""
from __future__ import annotations

import contextlib
import math
from pathlib import Path

from tubular_dea import DynamicModel, Parameters, Plant
from tubular_dea.collocation import CollocationState
from tubular_dea.errors import ConvergenceError, DomainError, StepInputError
from tubular_dea.params import NUMERICS_RANGES, STRETCH_MAX, unit_hints
from tubular_dea.stepping import PlantState
from tubular_dea.surrogate_table import A_RANGE
from tubular_dea.threads import OneBlasThread
from tubular_dea.viscoelastic import relaxed

from .calls import ALLOWED, refusal
from .variables import (BRANCH_STATE_MAX, COMPUTED, P, PARAMETERS, PHYSICAL, STATES, SURROGATE_TABLE, VARIABLES,
                        X1_MAX_IN_L)


class StepRejected(Exception):
    """A communication step the physics cannot take; the state is left as it was.

    ``error`` marks a step refused because the instance cannot step at all
    (failed or missing initialization) or an internal error: FMI 3 returns
    Error for it, not Discard. ``terminal`` marks a Discard no smaller step
    can avoid (the trajectory or the inputs leave the model's domain: past
    the limit point, the disk at the top disk): the FMUs ask the host to
    stop (FMI 3 doStep's terminateSimulation, FMI 2's fmi2Terminated).
    """

    def __init__(self, message, error=False, terminal=False):
        super().__init__(message)
        self.error = error
        self.terminal = terminal


def _internal(exc):
    return f"internal error {type(exc).__name__}: {exc}"


class TubularDEAModel:
    """The variables and the plant of one FMU instance (FMI-independent).

    Parameters and inputs are plain attributes (named as in :data:`VARIABLES`);
    the states x1, v, phi are the plant's once it is initialized.
    ``report`` is called with the message of an error that an FMI getter
    cannot return as a status (the adapter logs it).

    ``interface`` is the FMI interface the instance was made for (``calls.ME`` or ``calls.CS``; None where
    the wrapper does not say: the phase alone is checked). The call sequence is
    :mod:`tubular_dea_fmu.calls`' table, the native FMUs' own: the adapters ask :meth:`check_call` at every
    FMI call that reaches Python; the methods here only move the phase.
    """

    def __init__(self, interface=None):
        for v in VARIABLES:
            if v.start is not None and v.name not in STATES:
                setattr(self, v.name, v.start)
        # states before initialization: the undeformed tube at rest, its branches unstrained (A_n = I)
        self._pending = {n: P.L if n == "x1" else (1.0 if n.startswith("visco_") else 0.0) for n in STATES}
        self._held = {}  # the states of the branches that are off (visco_G = 0): kept, derivative 0
        self._index = {}  # the plant's states by name (x1, v, phi and the branches that are on)
        self.time = 0.0
        self.plant: Plant | None = None
        self._rmin = (None, None)  # (key, r_min)
        self._cap = (None, None)  # (key, (C, dC/dx1, dC/dphi))
        self.domain_message = None
        self._retry = None  # a retryable Discard's (t, h, u, F_ext, *states): the same call fails again
        self.resources = None  # the FMU's resources folder (the surrogate table lives there)
        self.error = None  # set when initialization failed: every later step reports it
        self.report = lambda message: None
        self.notes = []  # what initialization says beside errors (the adapters log it as info)
        self.warnings = []  # ... and as warnings (values that look like another unit)
        self.interface = interface
        self._enter("instantiated")  # then initialization, running or failed, terminated (calls.PHASES)

    # -- the call sequence (tubular_dea_fmu/calls.py) ------------------------------
    def _enter(self, phase):
        self.phase = phase
        #: the calls that answer now (calls.ALLOWED): check_call's lookup, and the adapters' hot paths' own
        self.allowed = ALLOWED[self.interface, phase]

    def check_call(self, name):
        """None when the FMI call ``name`` (``"fmi2DoStep"``, ``"fmi3GetFloat64"``: calls.RULES' keys) is allowed
        on this instance now, else the refusal's message, worded as the native FMUs' di_call words it: the
        call, the interface or the phase, and what is allowed (calls.refusal). A getter after a refused
        initialization is refused too (no values: the adapter answers NaN). The OK path is one set lookup."""
        if name in self.allowed:
            return None
        return refusal(name, self.interface, self.phase, self.error or "")

    def enter_initialization(self):
        self._enter("initialization")

    def terminate(self):
        self._enter("terminated")

    def set_variable(self, name, value):
        """Set a parameter or an input (the adapter has checked the call: calls.SETTABLE's phases); a fixed
        parameter after initialization is refused (dea_instance.c's settable()): returns the refusal or None."""
        if self.phase == "running" and name in PARAMETERS:
            return (f"{name} is a fixed parameter: set it before exitInitializationMode; refused, "
                    f"nothing changed")
        setattr(self, name, value)
        return None

    def set_states(self, values):
        """Model exchange: the continuous states (:data:`STATES`' order) from the importer, once initialized
        (the adapter has checked the call); returns the refusal or None (nothing changed)."""
        if len(values) != len(STATES):
            return (f"the model has {len(STATES)} continuous states ({', '.join(STATES)}), got {len(values)} "
                    "values: refused")
        values = [float(x) for x in values]
        if not all(math.isfinite(x) for x in values):
            return f"non-finite continuous states ({', '.join(map(repr, values))}): refused, state kept"
        x1 = values[0]
        if not 0.0 < x1 <= X1_MAX_IN_L * self.L:
            return (f"x1 = {x1!r} m is outside (0, {X1_MAX_IN_L:g} L]: the disk would be at or above the top "
                    f"disk, or the tube no tube; refused, state kept")
        bad = [f"{n} = {x!r}" for n, x in zip(STATES, values)
               if n.startswith("visco_") and not 0.0 < x <= BRANCH_STATE_MAX]
        if bad:
            return (f"{', '.join(bad)}: a branch's internal variables must be in (0, {BRANCH_STATE_MAX:g}] (A_n "
                    "positive definite, of a tube's deformation); refused, state kept")
        named = dict(zip(STATES, values))
        self.plant.states = [named[n] for n in self._index]
        for n in self._held:
            self._held[n] = named[n]
        return None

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
            with OneBlasThread() if self.shape_model == "exact" else contextlib.nullcontext():
                self.initialize()
        except (ValueError, ConvergenceError) as exc:
            self.error = f"initialization failed: {exc}{self._unit_hints()}"
            self.plant = None
        except Exception as exc:  # noqa: BLE001 -- never let it reach the wrapper (fatal)
            self.error = f"initialization failed: {_internal(exc)}"
            self.plant = None
        self._enter("failed" if self.error else "running")
        return self.error

    def _unit_hints(self):
        """'; R = 8.2 m: the FMU takes SI units; ...' for each parameter that looks like another unit, or ''."""
        return "".join(f"; {h}" for h in unit_hints({k: getattr(self, k) for k in PHYSICAL}))

    def _check_numerics(self):
        for name, (low, high) in NUMERICS_RANGES.items():  # the variable table's min and max
            value = getattr(self, name)
            if not (isinstance(value, float) and low <= value <= high):
                raise ValueError(f"parameter {name} must be in [{low:g}, {high:g}], got {value!r}")
        for name in ("u", "F_ext"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"input {name} must be finite, got {getattr(self, name)!r}")

    def _spring_options(self, params):
        if self.shape_model == "exact":
            return {"rtol": self.shape_rtol}
        if self.shape_model != "surrogate":
            return {}
        table = Path(self.resources) / SURROGATE_TABLE if self.resources else None
        if table is None or not table.exists():
            raise ValueError(f"the surrogate's table {SURROGATE_TABLE} is missing from the FMU's resources")
        return {"path": table, "rtol": self.shape_rtol}

    def _initial_state(self, dyn):
        """(x1, v, phi): the static equilibrium for the initial inputs, or x1_0, v_0, phi_0."""
        if self.init_equilibrium:
            phi = dyn.steady_voltage(self.u)  # u, or the leakage's divider with the charge circuit
            try:
                return dyn.equilibrium(phi, self.F_ext), 0.0, phi
            except DomainError as exc:
                raise ValueError(f"no static equilibrium for the initial inputs u = {self.u!r} V, "
                                 f"F_ext = {self.F_ext!r} N: {exc}") from None
        for name in ("x1_0", "v_0", "phi_0"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"parameter {name} must be finite, got {getattr(self, name)!r}")
        if self.x1_0 <= 0.0:
            raise ValueError(f"parameter x1_0 must be > 0, got {self.x1_0!r}")
        return self.x1_0, self.v_0, dyn.membrane_voltage(self.phi_0, self.u)

    def initialize(self):
        """Validate the parameters and set the initial state. Raises ValueError with a message."""
        params = Parameters(**{k: getattr(self, k) for k in PHYSICAL})
        self._check_numerics()
        self.notes, self.warnings = [], []
        params.check_aspect_ratio()
        dyn = DynamicModel(params, self.shape_model, self.electrical_model, **self._spring_options(params))
        if self.shape_model == "surrogate" and not dyn.spring.covered:
            self.notes.append(f"L/R = {params.L / params.R:.4g} is outside the surrogate's table "
                              f"[{A_RANGE[0]:g}, {A_RANGE[1]:g}]: the exact shape solver is used at every call")
        x1, v, phi = self._initial_state(dyn)
        if not x1 <= STRETCH_MAX * params.L:
            raise ValueError(f"the initial state's stretch x1/L = {x1 / params.L:.4g} (x1 = {x1:.6g} m) is beyond "
                             f"{STRETCH_MAX:g}, where the elastomer's chains lock and the neo-Hookean model says "
                             "nothing")
        dyn.spring.force(x1, dyn.membrane_voltage(phi, self.u))  # raises if outside the domain
        hints = self._unit_hints()
        if hints:  # accepted, but a value looks like another unit: said at once, not only at the first refusal
            self.warnings.append(f"parameters accepted, but{hints[1:]}")
        self.plant = Plant(dyn, x1, v, phi, tolerance=self.cs_tolerance)
        self._index = {n: i for i, n in enumerate(dyn.state_names)}
        rest = dict(zip(STATES[3:], [a for _ in range(len(STATES[3:]) // 2) for a in relaxed(x1 / params.L)]))
        self._held = {n: rest[n] for n in STATES if n not in self._index}  # relaxed where they are, for ever
        solves_shapes = self.shape_model == "exact" or (self.shape_model == "surrogate" and not dyn.spring.covered)
        self._blas = OneBlasThread() if solves_shapes else None  # None: no BLAS on the hot path

    # -- outputs --------------------------------------------------------------
    def getter(self, attr):
        """A getter for an FMU variable: states and parameters read directly, computed outputs guarded."""
        if attr in STATES or attr not in COMPUTED:
            return lambda: getattr(self, attr)
        return lambda: self.read(attr)

    def read(self, attr):
        """The value of a computed output; an internal error is reported and reads as NaN."""
        try:
            return getattr(self, attr)
        except Exception as exc:  # noqa: BLE001 -- an FMI getter cannot return it; never fmiFatal
            self.report(f"t = {self.time:.6g} s: reading {attr}: {_internal(exc)}")
            return math.nan

    def _phi_eff(self):
        return self.plant.model.membrane_voltage(self.phi, self.u) if self.plant is not None else self.phi

    @property
    def phi_out(self):
        return self._phi_eff()

    def _pure(self, fn, *args):
        """fn(*args) with the shape solver's warm start put back: reading an output leaves no trace."""
        spring = self.plant.model.spring
        if not spring.has_warm_start:
            return fn(*args)
        warm = spring.warm_start()
        try:
            return fn(*args)
        finally:
            spring.set_warm_start(warm)

    @property
    def F_el(self):
        if self.plant is None:
            return 0.0
        try:
            return self._pure(self.plant.model.spring.force, self.x1, self._phi_eff())
        except DomainError:  # outside the domain (ME may set any state): no force
            return 0.0

    @property
    def F_visc(self):
        if self.plant is None or not self.plant.model.branches:
            return 0.0
        try:
            return self.plant.model.branch_force(self.x1, self.plant.states[3:])
        except DomainError as exc:  # past the exact shape's tabulated stretch 3: said, not a silent NaN
            self.report(f"t = {self.time:.6g} s: F_visc at x1 = {self.x1!r} m: {exc}; it reads as NaN")
            return math.nan

    def _capacitance(self):
        """(C, dC/dx1, dC/dphi) at the current state, cached on (x1, phi); NaN (said) where the shape model has
        no shape (model exchange may set any state)."""
        key = (self.x1, self._phi_eff())
        if self._cap[0] != key:
            try:
                c = self._pure(self.plant.model.spring.capacitance, *key)
            except DomainError as exc:
                self.report(f"t = {self.time:.6g} s: C_mem at x1 = {key[0]!r} m, phi = {key[1]!r} V: {exc}; it "
                            "reads as NaN")
                c = (math.nan,) * 3
            self._cap = (key, c)
        return self._cap[1]

    @property
    def C_mem(self):
        if self.plant is None:  # the undeformed tube
            return 2.0 * math.pi * self.eps * self.R * self.L / self.H
        return self._capacitance()[0]

    @property
    def Q_mem(self):
        return self.C_mem * self._phi_eff()

    @property
    def I_amp(self):
        if self.plant is None:
            return 0.0
        try:
            return self._pure(self.plant.model.amplifier_current, self.x1, self.v, self._phi_eff(), self.u)
        except DomainError as exc:
            self.report(f"t = {self.time:.6g} s: I_amp at x1 = {self.x1!r} m: {exc}; it reads as NaN")
            return math.nan

    @property
    def n_shape_solves(self):
        return int(self.plant.model.spring.n_solves) if self.plant is not None else 0

    @property
    def stretch(self):
        if self.plant is None:  # before or without a successful initialization: the undeformed tube
            return 1.0
        return self.x1 / self.L

    @property
    def r_min(self):
        if self.plant is None:
            return self.R
        key = (self.x1, self._phi_eff())
        if self._rmin[0] != key:
            try:
                r = self._pure(self.plant.model.spring.r_min, *key)
            except DomainError:  # no shape there: report the disks' radius
                r = self.R
            self._rmin = (key, r)
        return self._rmin[1]

    # -- model exchange -------------------------------------------------------------
    def derivatives(self):
        """[dx1/dt, dv/dt, dphi/dt] at the current states and inputs (eqs 29-31).

        Outside the spring's domain (past the limit point, beyond the table,
        A <= 0) the model has no force: the derivatives are NaN and the
        message is left in ``domain_message``; the adapter answers Discard
        (model exchange never integrates a force it does not have). A slack
        membrane is physics, not outside the domain: its force is 0.
        """
        plant = self.plant
        if plant is None:
            self.domain_message = self.error or "derivatives requested before initialization"
            return [0.0] * len(STATES)
        try:
            if self._blas is None:
                der = self._anchored_derivatives(plant)
            else:
                with self._blas:
                    der = self._anchored_derivatives(plant)
            if self._held:  # the branches that are off keep their states
                der = dict(zip(self._index, der))
                return [der.get(n, 0.0) for n in STATES]
            return list(der)
        except DomainError as exc:
            self.domain_message = (f"t = {self.time:.6g} s: x1 = {self.x1!r} m, phi = {self._phi_eff()!r} V "
                                   f"is outside the model's domain ({exc}): no derivatives there")
            return [math.nan] * len(STATES)
        except Exception as exc:  # noqa: BLE001 -- a getter cannot return a status; never fmiFatal
            self.report(f"t = {self.time:.6g} s: derivatives: {_internal(exc)}")
            return [math.nan] * len(STATES)

    def _anchored_derivatives(self, plant):
        """plant.derivatives, from a warm start that the call does not move unless it has to.

        Why: an importer's finite-difference Jacobian (fmpy's CVode: one column per state, increments as
        small as 1e-21 m/s for v right after a voltage step, when h is 1e-9 s) differences derivatives at
        states that share (x1, phi). The shape solver converges from its warm start to within its tolerance,
        not to the bit: solved from the previous call's shape (the x1 column's, say) F_el moved by a few
        ulps, and over such an increment that read as dv/dv = +7e5 1/s instead of -c/m = -623 1/s. Modified
        Newton with that matrix damps the v correction 4000-fold and "converges" in one iteration to a v
        that ignores dv/dt: v went negative while der_v stayed positive, x1 was 1.3 mm off at 1 s (rtol
        1e-6), and at rtol 1e-10 the error test failed repeatedly. So the derivatives are a function of the
        state and the warm start (which the FMU state holds: a restored run replays them), the same at the
        same (x1, phi) to the bit and smooth across a Jacobian's increments: the warm start stays put while
        the solve reuses its factorization (the chord), and only when the state has gone far enough that
        the solver made a new one does the new shape become the warm start, the derivatives then taken
        from it (as every later call there will take them).
        """
        spring = plant.model.spring
        if not spring.has_warm_start:
            return plant.derivatives(self.u, self.F_ext)
        x1, phi = self.x1, self._phi_eff()
        warm = spring.warm_start()
        try:
            F_el = spring.force(x1, phi)
            new = spring.warm_start()
            reused = warm is not None and new.chord is not None and new.chord is warm.chord  # the chord, no refresh
            if new is not warm and not reused:  # a new factorization (or a first solve): the warm start moves here
                warm = new
                spring.set_warm_start(warm)
                F_el = spring.force(x1, phi)
            spring.set_warm_start(warm)  # the rest (the charge circuit's capacitance) from the same start
            return plant.derivatives(self.u, self.F_ext, F_el)
        finally:
            spring.set_warm_start(warm)

    # -- co-simulation --------------------------------------------------------------
    def step(self, t, h):
        """Advance from t to t + h (the adapter has checked the call: the running phase). Raises StepRejected
        (state unchanged) if the physics cannot."""
        if self.plant is None:  # not initialized: the adapters' check_call refuses doStep before this
            raise StepRejected("doStep called before initialization (exitInitializationMode)", error=True)
        if not math.isfinite(t):  # the time would be NaN from here on
            raise StepRejected(f"doStep from t = {t!r} s: the communication point is not finite, refused (state "
                               "kept)", error=True)
        if self._retry is not None and (t, h, self.u, self.F_ext, *self.plant.states) == self._retry:
            # a host that retries the very step it was told to shorten (fmpy does, for ever) is asked to stop
            raise StepRejected(f"step from t = {t:.9g} s by {h:.3g} s: the same step, from the same state with "
                               "the same inputs, was discarded before and would be again (take a shorter step): "
                               "asking the host to stop", terminal=True)
        try:
            if self._blas is None:
                self.plant.step(h, self.u, self.F_ext)
            else:
                with self._blas:
                    self.plant.step(h, self.u, self.F_ext)
        except StepInputError as exc:  # a non-finite input no smaller step avoids; a bad step size it does
            terminal = not (math.isfinite(self.u) and math.isfinite(self.F_ext))
            self._retry = None if terminal else (t, h, self.u, self.F_ext, *self.plant.states)
            raise StepRejected(f"step at t = {t:.6g} s refused: {exc}" + ("; the simulation cannot go on with it"
                                                                         if terminal else ""),
                               terminal=terminal) from None
        except DomainError as exc:  # stepping.integrate: the trajectory itself reaches the domain's edge
            raise StepRejected(f"step from t = {t:.9g} s by {h:.3g} s rejected, state kept: {exc}; no smaller "
                               f"step avoids it: the simulation cannot go on{self._unit_hints()}",
                               terminal=True) from None
        except ConvergenceError as exc:
            self._retry = (t, h, self.u, self.F_ext, *self.plant.states)
            raise StepRejected(f"step from t = {t:.9g} s by {h:.3g} s rejected, state kept: {exc}"
                               f"{self.plant.model.stiffness_hint(h)}") from None
        except Exception as exc:  # noqa: BLE001 -- an unexpected failure must not become fmiFatal
            raise StepRejected(f"step from t = {t:.9g} s rejected, state kept: {_internal(exc)}",
                               error=True) from None
        self.time = t + h
        self._retry = None

    # -- state save / restore -------------------------------------------------------
    def get_state(self):
        """The FMU state as lists, floats and strings only: the wrappers serialize it as JSON (the exact shape
        model's warm start included), and the same plain form is restored in this process or another."""
        plant = self.plant.snapshot().to_plain() if self.plant is not None else None
        return [self.time, self.u, self.F_ext, plant, dict(self._pending), self.phase, dict(self._held)]

    def set_state(self, state):
        """Restore a state of get_state; returns the refusal (nothing changed) or None."""
        if not isinstance(state, (list, tuple)) or len(state) != 7:
            return "setFMUstate: not a state of this FMU: refused"
        if state[5] != self.phase:
            return (f"setFMUstate: the state was taken in another phase ({state[5]}) than the instance's "
                    f"({self.phase}): refused")
        self.time, self.u, self.F_ext, plant, pending, _, held = state
        if set(held) != set(self._held):
            return "setFMUstate: the state was taken with other viscoelastic branches on: refused"
        self._pending = dict(pending)
        self._held = dict(held)
        if plant is not None and self.plant is not None:
            self.plant.restore(PlantState.from_plain(plant, CollocationState.from_plain))
        self._rmin = self._cap = (None, None)
        self._retry = None  # a restored state's carried sub-step may differ: a retry is a new call
        return None


def _state(index, name):
    """The property of a state: the plant's once initialized (x1, v, phi by attribute: the hot path)."""
    direct = name in ("x1", "v", "phi")

    def get(self):
        plant = self.plant
        if plant is None:
            return self._pending[name]
        if direct:
            return getattr(plant, name)
        i = self._index.get(name)
        return self._held[name] if i is None else plant.states[i]

    def set_(self, value):
        plant = self.plant
        if plant is None:
            self._pending[name] = value
        elif direct:
            setattr(plant, name, value)
        elif name in self._held:
            self._held[name] = value
        else:
            states = list(plant.states)
            states[self._index[name]] = value
            plant.states = states

    return property(get, set_, doc=f"State {name}: the plant's once initialized")


for _i, _name in enumerate(STATES):  # the declared states (tubular_dea.dynamics.STATES)
    setattr(TubularDEAModel, _name, _state(_i, _name))
del _i, _name
