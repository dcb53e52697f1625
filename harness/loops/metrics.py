"""What a run is measured by, and the one record a run leaves.

* :func:`rms` -- eq 45;
* :func:`step_metrics` -- settling time and overshoot of a step response;
* :class:`RunRecord` -- the summary of one run (an open-loop scene, a closed loop of a scene or of the
  demo's experiments): every producer builds it with :func:`run_record`, so the keys, their order and
  their meaning are the same everywhere (``harness scene`` prints it, the demo writes a list of them to
  ``out/summary.json``).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import TypedDict

import numpy as np


def rms(x):
    """Eq 45: sqrt(sum(x^2)/N)."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x)))


def step_metrics(res, exp, x_op, band=0.02):
    """Settling time (s after the step, to within ``band`` of the step's size, for good) and overshoot
    (fraction of the step's size) of a step experiment's true position."""
    t, y = res.t, res.y
    after = t >= exp.step_time
    if not np.any(after):  # the run ended (discarded, diverged) before the step: nothing to measure
        return dict(settling_s=math.nan, overshoot=math.nan)
    dev = (y[after] - x_op) / exp.amplitude  # 0 before the step, 1 at the target
    outside = np.nonzero(np.abs(dev - 1.0) > band)[0]
    settled = len(outside) == 0 or outside[-1] < len(dev) - 1
    settling = (t[after][outside[-1] + 1] - exp.step_time if len(outside) else 0.0) if settled else math.nan
    return dict(settling_s=float(settling), overshoot=float(max(0.0, dev.max() - 1.0)))


class RunRecord(TypedDict, total=False):
    """The summary of one run; a key that does not apply to the run (a controller in open loop) is absent."""

    scene: str  #: the scene's (or experiment's) name
    mode: str  #: "open loop" or "closed loop"
    controller: str
    status: str  #: "ok", "discarded" (the FMU left its domain) or "diverged"
    simulated_s: float
    wall_s: float
    seconds_per_simulated_second: float
    n_shape_solves: int
    shape_model: str
    reference_amplitude_m: float
    sensor: str  #: what the controller saw: "laser", or "capacitance/kalman", "capacitance/static"
    rms_error_m: float  #: eq 45 of the tracking error (the true x1's)
    rms_effort_V: float  #: eq 45 of u - u_bias
    rms_u_V: float
    max_abs_error_m: float
    estimate_rms_error_m: float  #: eq 45 of the position the controller saw minus the true x1
    predicted_estimate_rms_m: float  #: the Kalman filter's, by the linear theory (harness.studies.self_sensing_study)
    settling_s: float  #: step references only (:func:`step_metrics`)
    overshoot: float
    reference_clipped: int  #: controllers with the static inverse: samples whose reference it clipped
    estimates_clipped: int  #: the capacitance's static inverse: estimates held at its table's x1 range
    observer_model: str  #: the estimators' model where it is not the plant's (harness.studies.self_sensing_study)
    capacitance_noise_F: float  #: the capacitance sensor's noise of such a run (F RMS)
    amplifier_saturated: int
    disturbance: bool  #: taps in the run
    noise_std_m: float
    operating_voltage_V: float  #: the bias u0
    fmu: str  #: the FMU's file name
    messages: list  #: the FMU's last warnings and errors
    final: dict  #: open loop: the recorded outputs at the end


#: The keys of a :class:`RunRecord`, in the order every record has them.
RECORD_KEYS = tuple(RunRecord.__annotations__)


def run_record(**fields) -> RunRecord:
    """A :class:`RunRecord` from its fields, in :data:`RECORD_KEYS` order; None means "does not apply"."""
    unknown = set(fields) - set(RECORD_KEYS)
    if unknown:
        raise TypeError(f"not fields of a RunRecord: {sorted(unknown)}")
    return RunRecord(**{k: fields[k] for k in RECORD_KEYS if fields.get(k) is not None})


def closed_loop_record(scene, res, exp, x_op, wall, ts, shape_model, fmu_path, u_bias, controller=None,
                       n_shape_solves=None) -> RunRecord:
    """The record of one closed loop (:func:`harness.loops.closed_loop.run`'s Result ``res`` of ``exp``):
    its metrics, the step response's for a step, and what a controller with the static inverse clipped."""
    simulated = float(res.t[-1] + ts)
    inverse = getattr(controller, "inverse", None)
    return run_record(
        scene=scene, mode="closed loop", controller=res.controller, status=res.status, simulated_s=simulated,
        wall_s=wall, seconds_per_simulated_second=wall / simulated, n_shape_solves=n_shape_solves,
        shape_model=shape_model, reference_amplitude_m=exp.amplitude, sensor=res.sensor, **res.metrics(),
        **(step_metrics(res, exp, x_op) if exp.kind == "step" else {}),
        reference_clipped=inverse.clipped if inverse is not None else None,
        estimates_clipped=res.extra.get("estimates_clipped"),
        amplifier_saturated=controller.saturated if inverse is not None else None,
        disturbance=bool(exp.taps), noise_std_m=exp.noise_std, operating_voltage_V=u_bias,
        fmu=Path(fmu_path).name)
