"""Self-sensing in the loop: the position the controller sees, from the capacitance sensor (issue 28).

:func:`build` makes the object a closed loop (:func:`harness.loops.closed_loop.run`'s ``sensor``) reads
the position from: the capacitance sensor (:mod:`~harness.sensing.sensor`) and an estimator, the static
inverse of C_mem (:mod:`~harness.sensing.inverse`) or the Kalman filter on the FMU's linearization
(:mod:`~harness.sensing.observer`). :func:`check_capacitance` says, before any step, whether the FMU and
its shape model give a capacitance at all.
"""
from __future__ import annotations

import math

from fmpy import read_model_description

from ..fmus.runner import CoSimFMU
from .inverse import StaticInverse
from .observer import BIAS_FORCE_Q, KalmanObserver
from .sensor import CapacitanceSensor

#: The scenes' ``sensor.kind`` and ``sensor.estimator``.
SENSOR_KINDS = ("laser", "capacitance")
ESTIMATORS = ("kalman", "static")


class SensingError(ValueError):
    """A capacitance sensor the FMU or its shape model cannot serve."""


def check_capacitance(fmu_path, params, u0):
    """SensingError unless the FMU has a C_mem output and gives a positive capacitance at its equilibrium
    for u0 with ``params`` (its shape model among them)."""
    names = {v.name for v in read_model_description(str(fmu_path)).modelVariables}
    if "C_mem" not in names:
        raise SensingError(f"{fmu_path} has no output C_mem (an FMU built before the capacitance output): rebuild "
                           "it (python -m harness fmus) or use sensor.kind = \"laser\"")
    with CoSimFMU(fmu_path, params, {"u": float(u0)}) as f:
        C = f.get("C_mem")
    if not (math.isfinite(C) and C > 0.0):
        raise SensingError(f"the {params.get('shape_model')} shape model of {fmu_path} gives no capacitance at its "
                           f"equilibrium for u = {u0:g} V (C_mem = {C!r}): a capacitance sensor needs one")


class SelfSensing:
    """The loop's position from the capacitance: ``start`` before a run, ``read(k)`` at sample k (a new
    estimate every ``sensor.every(ts)`` samples, held between), ``applied(u)`` with each command."""

    def __init__(self, sensor: CapacitanceSensor, estimator, ts, inverse=None, observer=None, seed=0):
        if estimator not in ESTIMATORS:
            raise SensingError(f"estimator {estimator!r}: expected one of {', '.join(ESTIMATORS)}")
        self.sensor, self.estimator, self.ts, self.seed = sensor, estimator, ts, seed
        self.inverse, self.observer = inverse, observer
        self.every = sensor.every(ts)
        self.clipped = 0  # static estimates held at the table's range (its splines extrapolate without bound)

    @property
    def name(self):
        return f"capacitance/{self.estimator}"

    def start(self, plant, n):
        self._plant, self._x, self.clipped = plant, math.nan, 0
        self._noise = self.sensor.noise(n // self.every + 1, self.seed)
        if self.observer is not None:
            self.observer.reset()

    def read(self, k):
        if k % self.every == 0:
            C, phi = self._plant.get("C_mem", "phi")
            C += self._noise[k // self.every]
            if self.observer is not None:
                self.observer.correct(C)
            else:
                x, (lo, hi) = self.inverse(C, phi), self.inverse.x_range
                if not lo <= x <= hi:  # past the tabulated equilibria: held at their range, and counted
                    x, self.clipped = min(max(x, lo), hi), self.clipped + 1
                self._x = x
        return self.observer.position() if self.observer is not None else self._x

    def applied(self, u):
        if self.observer is not None:
            self.observer.predict(u)


def build(fmu_path, params, u0, ts, estimator="kalman", sensor=None, seed=0, inverse=None, model_params=None,
          bias_force=BIAS_FORCE_Q):
    """The :class:`SelfSensing` for a loop on ``fmu_path`` with ``params`` about u0 (checked first with
    :func:`check_capacitance`). ``inverse``: a StaticInverse already built for the estimators' model
    (building one initializes the FMU 533 times). ``model_params``: start values over ``params`` for the
    estimators' model only (the nominal model an observer is designed on, which the plant need not be: a
    load mass, a modulus, a permittivity known to some per cent); None: the estimators are exact copies of the
    plant, which lets the Kalman filter predict the position from the commands alone. ``bias_force``: the
    intensity (N^2/s) of the Kalman filter's random-walk force state, the force its model misses
    (:data:`harness.sensing.observer.BIAS_FORCE_Q`; 0: no such state, the filter trusts its model at DC)."""
    sensor = sensor or CapacitanceSensor()
    if not sensor.divides(ts):
        raise SensingError(f"a capacitance rate of {sensor.rate_Hz:g} Hz does not divide the loop's "
                           f"{1.0 / ts:g} Hz: the sensor gives an estimate every whole number of samples")
    # the estimators are built on equilibria: given initial states are the loop's, not theirs
    params = {k: v for k, v in params.items() if k not in ("init_equilibrium", "x1_0", "v_0", "phi_0")}
    check_capacitance(fmu_path, params, u0)
    model = {**params, **(model_params or {})}
    if model_params:
        check_capacitance(fmu_path, model, u0)
    if estimator == "static":
        return SelfSensing(sensor, estimator, ts, inverse=inverse or StaticInverse.from_fmu(fmu_path, model),
                           seed=seed)
    if estimator == "kalman":
        observer = KalmanObserver.from_fmu(fmu_path, u0, model, sensor.noise_F, sensor.every(ts), ts,
                                           q_bias=bias_force)
        return SelfSensing(sensor, estimator, ts, observer=observer, seed=seed)
    raise SensingError(f"estimator {estimator!r}: expected one of {', '.join(ESTIMATORS)}")
