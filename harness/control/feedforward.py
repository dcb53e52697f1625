"""Two-degree-of-freedom tracking (issue 17, item 1): a feedforward from the model itself, plus feedback.

u = phi_d + tau dphi_d/dt + K(e),  phi_d = V_s(x_op + D_m F d(t + 3T)),  d = r - x_op,
e = x_op + F d(t + 3T) - y_measured

* V_s -- the **static inverse**: the voltage whose static equilibrium is the
  position, tabulated once from the FMU itself (initialized at each of 121
  voltages over the amplifier's range) and interpolated by a cubic spline
  (:class:`StaticInverse`); a position outside the tabulated range is
  clipped to it and counted (the run says so);
* the **dynamic inverse** of the linearization (eq 32 at the operating
  point, the same shape model), split where the nonlinearity sits: the
  mechanics' D_m = (s^2 - f2 s - f1)/(-f1) acts on the position (the lead
  for the resonance), V_s maps that to the membrane voltage phi_d, and the
  RC circuit is inverted on the voltage, u = phi_d + tau dphi_d/dt (the
  lead for the RC pole; on the position it would ask the static map for
  strokes it does not have). F = 1/(T s + 1)^3, T = 2 ms, makes D_m F and
  s D_m F proper;
* the known reference is read 3T ahead (F's low-frequency delay), so the
  model-following reference F d lags r by a second-order term only;
* K -- eq 40's PID or the H-infinity controller, on the error with respect
  to the model-following reference, without bias or clipping of its own:
  the sum is clipped to the amplifier's limits.
"""
from __future__ import annotations

import math

import control as ct
import numpy as np
from scipy.interpolate import CubicSpline

from tubular_dea import Linearization

from ..analysis.plants import plant_from_linearization
from ..common import U_MAX, U_MIN
from ..fmus.runner import CoSimFMU
from . import controllers as C

FILTER_T = 2e-3  # s
N_TABLE = 121


class StaticInverse:
    """V_s(x): the voltage whose static equilibrium is x (m), from the FMU's own equilibria."""

    def __init__(self, fmu_path, params=None, u_min=U_MIN, u_max=U_MAX, n=N_TABLE):
        us = np.linspace(u_min, u_max, n)
        xs = []
        for u in us:
            with CoSimFMU(fmu_path, dict(params or {}), {"u": float(u)}) as f:
                xs.append(f.get("x1"))
        xs = np.array(xs)
        if not np.all(np.diff(xs) > 0.0):
            raise ValueError("the static equilibrium is not monotonic in the voltage over the amplifier's range")
        self.x_min, self.x_max = float(xs[0]), float(xs[-1])
        self.u_min, self.u_max = float(u_min), float(u_max)
        self._spline = CubicSpline(xs, us)
        self._slope = self._spline.derivative()
        self.clipped = 0

    def __call__(self, x):
        return self.value_and_slope(x)[0]

    def value_and_slope(self, x):
        """(V_s(x), dV_s/dx); a position outside the table is clipped to it (and counted), slope 0."""
        if x < self.x_min or x > self.x_max:
            self.clipped += 1
            return float(self._spline(min(self.x_max, max(self.x_min, x)))), 0.0
        return float(self._spline(x)), float(self._slope(x))


def _filters(lin, ts, T=FILTER_T):
    """Discrete (Tustin) state space from the deviation d (m) to [D_m F d, s D_m F d, F d] (m, m/s, m).

    D_m = (s^2 - f2 s - f1)/(-f1): the mechanics' inverse at unit DC gain (eq 32's first two rows).
    """
    F = np.polymul(np.polymul([T, 1.0], [T, 1.0]), [T, 1.0])
    Dm = np.array([1.0, -lin.f2, -lin.f1]) / -lin.f1
    sys = ct.ss(ct.tf([[Dm], [np.polymul(Dm, [1.0, 0.0])], [[1.0]]], [[F], [F], [F]]))
    d = ct.c2d(sys, ts, method="tustin")
    return [np.asarray(m, dtype=float) for m in ct.ssdata(d)]


class TwoDOF:
    """A 2-DOF controller for :func:`harness.loops.closed_loop.run` (it calls :meth:`track` with the time)."""

    def __init__(self, name, feedback, inverse, lin, ts=1e-3, u_min=U_MIN, u_max=U_MAX, T=FILTER_T):
        self.name, self.feedback, self.inverse = name, feedback, inverse
        self.u_min, self.u_max = u_min, u_max
        self.lead = 3.0 * T
        self.tau = 1.0 / lin.inv_rc
        self._abcd = _filters(lin, ts, T)
        self.reference = None
        self.x_op = None
        self.reset()

    def prepare(self, reference, x_op):
        """The run's reference r(t) (m) and operating point (m), known in advance."""
        self.reference, self.x_op = reference, x_op

    def reset(self):
        self.feedback.reset()
        self._x = np.zeros(self._abcd[0].shape[0])
        self.inverse.clipped = 0
        self.saturated = 0

    def track(self, t, y_measured):
        A, B, C, D = self._abcd
        r = self.reference(t + self.lead)
        if r < self.inverse.x_min or r > self.inverse.x_max:  # beyond the amplifier's strokes: what it can do
            self.inverse.clipped += 1
            r = min(self.inverse.x_max, max(self.inverse.x_min, r))
        d = r - self.x_op
        out = C @ self._x + D[:, 0] * d
        self._x = A @ self._x + B[:, 0] * d
        x_m, dx_m, r_f = float(out[0]), float(out[1]), float(out[2])
        phi, dphi_dx = self.inverse.value_and_slope(self.x_op + x_m)
        u = phi + self.tau * dphi_dx * dx_m  # the RC circuit's inverse, tau dphi/dt + phi (eq 31)
        u += self.feedback(1e3 * (self.x_op + r_f - y_measured))
        if u < self.u_min or u > self.u_max:
            self.saturated += 1
            u = min(self.u_max, max(self.u_min, u))
        return u

    def __call__(self, e):
        raise TypeError("a 2-DOF controller needs the reference: run it through harness.loops.closed_loop.run")


def for_design(fmu_path, info, params=None):
    """The 2-DOF controllers for a design record of :func:`harness.control.demo_controllers.design`: the H-infinity controller
    and the dynamic inverse on its linearization (the FMU's own when the design linearized it), the static
    inverse from the FMU's equilibria. Made once per FMU, parameters and linearization (the loop resets them)."""
    lin = Linearization(**info["linearization"])
    key = (str(fmu_path), tuple(sorted((params or {}).items())), tuple(sorted(info["linearization"].items())))
    if key not in _DESIGNS:
        _, K_red, _, _ = C.hinf_mixsyn(plant_from_linearization(lin))
        _DESIGNS[key] = make(fmu_path, lin, K_red, C.pid_eq40(), params)
    return _DESIGNS[key]


_DESIGNS = {}
_INVERSES = {}


def static_inverse(fmu_path, params=None):
    """:class:`StaticInverse` of an FMU and parameters, tabulated once per process."""
    key = (str(fmu_path), tuple(sorted((params or {}).items())))
    if key not in _INVERSES:
        _INVERSES[key] = StaticInverse(fmu_path, params)
    return _INVERSES[key]


def make(fmu_path, lin, K_hinf, pid, params=None, ts=1e-3):
    """The two 2-DOF controllers of the demo, sharing one static inverse: eq 40 and the H-infinity design."""
    inverse = static_inverse(fmu_path, params)
    kw = dict(ts=ts, bias=0.0, u_min=-math.inf, u_max=math.inf)
    return {"PID eq40 + FF": TwoDOF("PID eq40 + FF", C.DiscreteController("PID eq40", pid=pid, **kw), inverse, lin,
                                    ts),
            "Hinf FMU + FF": TwoDOF("Hinf FMU + FF", C.DiscreteController("Hinf FMU", K=K_hinf, **kw), inverse, lin,
                                    ts)}
