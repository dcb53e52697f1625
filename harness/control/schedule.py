"""Large strokes and gain scheduling (issue 17, item 2).

The actuator's gain f3 grows with the voltage (the Maxwell stress goes as
Phi^2), so a PI tuned to the specification at 2 kV (settling within 2 s,
no overshoot: :func:`harness.control.controllers.pid_for_spec`) is too slow at
1 kV and too fast at 10 kV. :func:`design_points` linearizes the model at
several voltages (the FMU's shape model, at each static equilibrium) and
tunes the PI to the specification at each; :class:`ScheduledPI`
interpolates its gains in the voltage whose equilibrium is the reference
(the static inverse of :mod:`harness.control.feedforward`), with the same
conditional-integration anti-windup as the fixed PI. The design points are
linearized on the FMU itself (its co-simulation interface, as
``python -m harness design`` does).

The experiments are scene files (``harness/scenes/stroke_*.toml``): small
steps (0.1 mm) from the equilibria at 1, 5 and 9 kV, and a 0.1 Hz sine
whose positions span the equilibria from 1 kV to 10 kV, each with the
fixed 2 kV design and the scheduled one, on the full shape (surrogate);
the demo runs them (:func:`harness.studies.experiments.run_strokes`).
"""
from __future__ import annotations

import math
from dataclasses import fields

import control as ct
import numpy as np
from fmpy.fmi1 import FMICallException

from tubular_dea import TABLE3
from tubular_dea.errors import DomainError

from ..analysis.linearize import linearize_co_simulation
from ..analysis.plants import plant_from_linearization
from ..common import U_BIAS, U_MAX, U_MIN
from ..fmus.core import core_model
from ..fmus.runner import StepDiscarded
from . import controllers as C
from .feedforward import static_inverse

DESIGN_VOLTAGES = (1000.0, 2000.0, 3500.0, 5000.0, 6500.0, 8000.0, 10000.0)


def design_points(shape_model="surrogate", voltages=DESIGN_VOLTAGES, params=None, fmu_path=None):
    """[(voltage, x_eq, PIDGains, margins)] tuned to the specification at each operating point.

    The linearization is the FMU's own (pulse responses through its co-simulation interface,
    :func:`harness.analysis.linearize.linearize_co_simulation`, as ``python -m harness design`` does) when
    ``fmu_path`` is given, else the physics core's. A voltage without an equilibrium or with a
    singular linearization (pull-in) is a clear error: ValueError, with the refusal that says so. Any other
    failure is not the physics' and propagates as it is.
    """
    dm = None if fmu_path is not None else core_model(shape_model, TABLE3.with_(**(params or {})))
    out = []
    for V in voltages:
        try:
            if fmu_path is not None:
                lin, x0, _ = linearize_co_simulation(fmu_path, V, shape_model=shape_model, params=params)
                x = float(x0[0])
            else:
                x = dm.equilibrium(V)
                lin = dm.jacobian(x, V)
        # only the physics' own refusals mean "no operating point": the core's DomainError (pull-in, no root
        # of eq 24, ...), the FMU's refused initialization or discarded pulse (its reason in the message)
        except (DomainError, FMICallException, StepDiscarded) as exc:
            raise ValueError(f"no design point at {V:g} V (past pull-in, or outside the model's domain): "
                             f"{type(exc).__name__}: {exc}") from exc
        if not (lin.f1 < 0.0 and math.isfinite(lin.f3) and lin.f3 > 0.0):
            raise ValueError(f"the linearization at {V:g} V is singular (f1 = {lin.f1:.3g}, f3 = {lin.f3:.3g}): "
                             "at or past pull-in")
        G = plant_from_linearization(lin)
        gains = C.pid_for_spec(G)
        gm, pm, _, _, wp, _ = ct.stability_margins(gains.tf() * G)
        out.append((V, x, gains, dict(gain_margin=float(gm), phase_margin_deg=float(pm), crossover_rad_s=float(wp))))
    return out


class ScheduledPI:
    """A PI whose gains follow the operating point: interpolated in V_s(r), the reference's equilibrium voltage.

    u = bias + kp(V) e + I, I += ki(V) ts e, clipped; the bias is the equilibrium voltage of the
    run's start, as for the fixed PI, so the two differ only in their gains.
    """

    def __init__(self, name, points, inverse, ts=1e-3, bias=U_BIAS, u_min=U_MIN, u_max=U_MAX):
        self.name, self.inverse, self.ts = name, inverse, ts
        self.bias, self.u_min, self.u_max = bias, u_min, u_max
        self._v = np.array([p[0] for p in points])
        self._kp = np.array([p[2].kp for p in points])
        self._ki = np.array([p[2].ki for p in points])
        self.reference = None
        self.reset()

    def prepare(self, reference, x_op):
        self.reference = reference

    def reset(self):
        self._i = 0.0
        self.saturated = False
        self.inverse.clipped = 0

    def gains(self, voltage):
        """(kp, ki) at an operating voltage: linear in the voltage between the design points, held beyond."""
        return float(np.interp(voltage, self._v, self._kp)), float(np.interp(voltage, self._v, self._ki))

    def track(self, t, y_measured):
        r = self.reference(t)
        if r < self.inverse.x_min or r > self.inverse.x_max:  # beyond the amplifier's strokes: what it can do
            self.inverse.clipped += 1
            r = min(self.inverse.x_max, max(self.inverse.x_min, r))
        kp, ki = self.gains(self.inverse(r))
        e = 1e3 * (r - y_measured)  # mm, as every controller here
        v = self.bias + kp * e + self._i
        u = min(self.u_max, max(self.u_min, v))
        self.saturated = u != v
        if not (self.saturated and (v - u) * e > 0):
            self._i += ki * self.ts * e
        return u


def controllers(fmu_path, params=None, bias=U_BIAS):
    """The fixed 2 kV PI and the scheduled PI (SCHEDULE_NAMES of :mod:`harness.control.demo_controllers`),
    biased at ``bias``."""
    params = dict(params or {})
    shape = params.get("shape_model", "surrogate")
    physical = {f.name for f in fields(TABLE3)}  # the FMU's other parameters (electrical model, ...) aside
    points = _points(str(fmu_path), shape, tuple(sorted((k, v) for k, v in params.items() if k in physical)))
    fixed = next(p[2] for p in points if p[0] == U_BIAS)
    return {"PI spec 2 kV (fixed)": C.DiscreteController("PI spec 2 kV (fixed)", pid=fixed, bias=bias,
                                                         u_min=U_MIN, u_max=U_MAX),
            "PI spec scheduled": ScheduledPI("PI spec scheduled", points, static_inverse(fmu_path, params),
                                             bias=bias)}


_POINTS = {}


def _points(fmu_path, shape, params):
    """The design points from the FMU itself, once per process."""
    key = (fmu_path, shape, params)
    if key not in _POINTS:
        _POINTS[key] = design_points(shape, params=dict(params), fmu_path=fmu_path)
    return _POINTS[key]
