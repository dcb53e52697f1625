"""Closed loops of section 5: a Python controller between co-simulation steps.

The plant is anything with ``get("x1")`` and ``advance(h, u, F_ext)`` (set the
inputs, step by h, return x1): the FMI 2.0 or FMI 3.0 FMU through :class:`harness.fmus.runner.CoSimFMU`,
or :class:`LinearPlant` (a discretized transfer function, for checks).

Per sample k (period ``ts``): the sensor reads y_k = x1(t_k) + noise (the laser), or a self-sensing
object gives its estimate of x1(t_k) (``sensor``: :mod:`harness.sensing`); the controller maps
e_k = r_k - y_k (mm) to u_k (V); u_k and the disturbance force are held over [t_k, t_k + ts)
(zero-order hold); the plant steps. The tracking error is always the true x1's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np

from ..fmus.runner import StepDiscarded
from .metrics import rms


@dataclass
class Experiment:
    """A reference, disturbances and sensor noise for one closed-loop run (SI units).

    kind : "sine" or "step"; the reference is x_op + amplitude sin(2 pi f t)
    or x_op + amplitude for t >= step_time. Taps are force pulses of
    ``tap_force`` N lasting ``tap_duration`` s on the bottom disk (F_ext),
    standing for the paper's taps on the stand.
    """

    name: str
    kind: str
    t_end: float
    amplitude: float = 1e-4  # m
    frequency: float = 0.0  # Hz
    step_time: float = 0.5  # s
    taps: tuple = ()
    tap_force: float = 0.02  # N
    tap_duration: float = 0.01  # s
    noise_std: float = 2e-6  # m, laser sensor
    seed: int = 0

    def reference(self, t, x_op):
        if self.kind == "sine":
            return x_op + self.amplitude * math.sin(2.0 * math.pi * self.frequency * t)
        return x_op + (self.amplitude if t >= self.step_time else 0.0)

    def force(self, t):
        for t0 in self.taps:
            if t0 <= t < t0 + self.tap_duration:
                return self.tap_force
        return 0.0

    def with_disturbance(self, taps):
        return Experiment(**{**self.__dict__, "name": self.name + "+taps", "taps": tuple(taps)})


@dataclass
class Result:
    experiment: str
    controller: str
    t: np.ndarray
    r: np.ndarray
    y: np.ndarray
    u: np.ndarray
    F_ext: np.ndarray
    u_bias: float
    status: str = "ok"
    extra: dict = field(default_factory=dict)
    y_est: np.ndarray | None = None  #: the position the controller saw (the laser's reading, or the estimate)
    sensor: str = "laser"

    @property
    def error(self):
        return self.r - self.y

    def metrics(self):
        """RMS (eq 45) of the tracking error (m) and of the control effort u - u_bias (V), and of the error of
        the position the controller saw (the laser's noise, or the estimate's error) against the true x1."""
        out = dict(rms_error_m=rms(self.error), rms_effort_V=rms(self.u - self.u_bias),
                   rms_u_V=rms(self.u), max_abs_error_m=float(np.max(np.abs(self.error))))
        if self.y_est is not None:
            out["estimate_rms_error_m"] = rms(self.y_est - self.y)
        return out


def run(plant, controller, exp: Experiment, x_op, u_bias, ts=1e-3, progress=None, sensor=None):
    """Close the loop for ``exp.t_end`` seconds. Returns a :class:`Result`.

    ``sensor``: None for the laser (x1 plus ``exp.noise_std``), else a self-sensing object
    (:class:`harness.sensing.SelfSensing`: ``start(plant, n)``, ``read(k)`` -> the position estimate,
    ``applied(u)``).

    A discarded step (the plant left its domain) ends the run early with
    status ``discarded``; a run whose error exceeds 50 times the amplitude is
    marked ``diverged``.
    """
    n = int(round(exp.t_end / ts))
    rng = np.random.default_rng(exp.seed)
    # plain floats on the loop: numpy scalars cost as much as the native FMU's step
    noise = (rng.normal(0.0, exp.noise_std, n) if exp.noise_std > 0 else np.zeros(n)).tolist()
    t = (np.arange(n) * ts).tolist()
    r, y, u, F, seen = [], [], [], [], []
    read = applied = None
    if sensor is not None:
        sensor.start(plant, n)
        read, applied = sensor.read, sensor.applied
    track = getattr(controller, "track", None)  # a reference-aware controller: (t, measured position) -> u
    if track is not None:
        controller.prepare(lambda t: exp.reference(t, x_op), x_op)
    controller.reset()
    status = "ok"
    limit = 50.0 * max(exp.amplitude, 1e-6)
    ref, force = exp.reference, exp.force
    advance = plant.advance
    yk = plant.get("x1")
    for k in range(n):
        tk = t[k]
        rk = ref(tk, x_op)
        yk_seen = read(k) if read is not None else yk + noise[k]
        uk = track(tk, yk_seen) if track is not None else controller(1e3 * (rk - yk_seen))
        if applied is not None:
            applied(uk)
        fk = force(tk)
        r.append(rk)
        y.append(yk)
        u.append(uk)
        F.append(fk)
        seen.append(yk_seen)
        if abs(rk - yk) > limit:
            status = "diverged"
            break
        try:
            yk = advance(ts, uk, fk)
        except StepDiscarded:
            status = "discarded"
            break
        if progress is not None and k % 1000 == 0:
            progress.update(min(1000, n - k))
    m = len(r)
    res = Result(exp.name, controller.name, np.array(t[:m]), np.array(r), np.array(y), np.array(u), np.array(F),
                 u_bias, status, y_est=np.array(seen), sensor=sensor.name if sensor is not None else "laser")
    if getattr(sensor, "inverse", None) is not None:  # the static inverse's estimates held at its table's range
        res.extra["estimates_clipped"] = sensor.clipped
    return res


class LinearPlant:
    """A continuous transfer function (input V, output m) discretized with zero-order hold.

    Stands in for the FMU in tests of the loop itself: ``get("x1")`` is
    y0 + G(u - u0) in discrete time.
    """

    def __init__(self, G, ts, y0=0.0, u0=0.0):
        self.sys = ct.ss(ct.c2d(ct.ss(G), ts, method="zoh"))
        self.x = np.zeros(self.sys.nstates)
        self.y0, self.u0, self.ts = y0, u0, ts
        self.u = u0

    def set(self, u=None, F_ext=None):
        if u is not None:
            self.u = u

    def step(self, h):
        assert abs(h - self.ts) < 1e-15
        self.x = self.sys.A @ self.x + self.sys.B[:, 0] * (self.u - self.u0)

    def get(self, name):
        return self.y0 + float((self.sys.C @ self.x)[0])

    def advance(self, h, u, F_ext=0.0):
        self.set(u=u, F_ext=F_ext)
        self.step(h)
        return self.get("x1")
