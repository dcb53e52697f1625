"""The demo's self-sensing experiments (issue 28, item 3): the paper's loops closed on the capacitance.

The paper's printed PID (eq 40) and H-infinity controller (eq 44), each on the paper's six experiments
(the scenes ``paper_*.toml``; the 0.003 Hz sines shortened to 60 s, as the demo's full-shape runs are),
three times: on the laser (2 um RMS), on the static inverse of the capacitance, and on the Kalman filter
(:mod:`harness.sensing`). Every run's tracking error is the true x1's; the estimate's own error is the
position the controller saw minus the true x1. Beside the Kalman filter's measured error, its prediction
by the linear theory (the sensor's noise through the filter, and each scene's taps as an unknown force:
:meth:`harness.sensing.KalmanObserver.noise_rms`, :meth:`~harness.sensing.KalmanObserver.force_error`).
"""
from __future__ import annotations

import math

import numpy as np

from tubular_dea import TABLE3

from ..common import OUT, U_BIAS, safe_name
from ..scenes import paper_experiments
from ..sensing import CapacitanceSensor, StaticInverse
from ..sensing import build as build_sensing
from . import experiments as E

#: The paper's loops: its printed controllers, unit gain (the performance gains' loops do not track).
CONTROLLERS = ("PID eq40", "Hinf eq44")
TS = 1e-3


def predicted_kalman_rms(observer, exp, ts=TS, t_end=None):
    """The Kalman estimate's RMS error (m) the linear theory predicts for an experiment (over ``t_end``, default
    the experiment's): the sensor noise's part, and in quadrature (the noise has zero mean) the error of the
    forces the filter does not know: the taps, and the electrostatic force's second-order term for the
    voltage the reference asks for at DC, (r - x_op)/G(0) (:meth:`KalmanObserver.quadratic_force`)."""
    n = int(round((t_end or exp.t_end) / ts))
    t = np.arange(n) * ts
    dphi = np.array([exp.reference(tk, observer.x_op) - observer.x_op for tk in t]) / observer.dc_gain
    F = np.array([exp.force(tk) for tk in t]) + observer.quadratic_force(dphi)
    e = observer.force_error(F)
    return math.sqrt(observer.noise_rms() ** 2 + float(np.mean(e ** 2)))


#: The estimators' models that are not the plant (:func:`run_mismatch`), as factors on Table 3's values: the
#: load weighed to 10 % and the modulus known to 10 % (VHB's shear modulus varies with the batch, the
#: prestretch and the temperature by that much), the capacitance map exact (calibrated on the device: C at
#: known positions); and the permittivity 5 % off as well (a datasheet's eps: VHB 4910's is quoted 4.5-4.8).
MISMATCHES = {"m +10 %, mu -10 %": {"m": 1.10, "mu": 0.90},
              "m +10 %, mu -10 %, eps +5 %": {"m": 1.10, "mu": 0.90, "eps": 1.05}}
MISMATCH_EXPERIMENTS = ("step+taps", "sine 1 Hz+taps")
#: The useless sensor of the mismatch table: the noise times 1000 (200 pF RMS, 40 % of the capacitance).
USELESS = 1e3
#: The mismatched static inverses' voltages (V): 0-5 kV, the default table's spacing.
MISMATCH_VOLTAGES = tuple(np.linspace(0.0, 5000.0, 21))


def model_parameters(factors):
    """Start values of Table 3 scaled by ``factors`` (name -> factor)."""
    return {k: f * getattr(TABLE3, k) for k, f in factors.items()}


def run_mismatch(fmu_path, shape_model="cylinder", out=OUT / "experiments" / "mismatch", sensor=None):
    """The estimators on models that are not the plant (:data:`MISMATCHES`), and the Kalman filter with a useless
    sensor (the noise x :data:`USELESS`) on the exact and the first mismatched model: the paper's PID on
    :data:`MISMATCH_EXPERIMENTS`. RunRecords with ``observer_model`` and ``capacitance_noise_F``. The static inverses'
    tables over 0-5 kV only (:data:`MISMATCH_VOLTAGES`: the loops stay within 1 kV of the 2 kV bias; an
    estimate past a table is clipped and counted), to keep the demo short."""
    params = {"shape_model": shape_model}
    sensor = sensor or CapacitanceSensor()
    useless = CapacitanceSensor(sensor.noise_F * USELESS, sensor.rate_Hz)
    cases = [("exact", None, "kalman", useless)]
    for i, (label, factors) in enumerate(MISMATCHES.items()):
        mp = model_parameters(factors)
        cases += [(label, mp, "static", sensor), (label, mp, "kalman", sensor)] + \
            ([(label, mp, "kalman", useless)] if i == 0 else [])
    sensors = []
    for label, mp, estimator, sens in cases:
        inverse = (StaticInverse.from_fmu(fmu_path, {**params, **mp}, voltages=MISMATCH_VOLTAGES)
                   if estimator == "static" else None)
        s = build_sensing(fmu_path, params, U_BIAS, TS, estimator, sens, model_params=mp, inverse=inverse)
        s.tag = safe_name(f"{s.name}__{label}__{sens.noise_F:g}F")
        sensors.append(s)
    records, _, _ = E.run_all(fmu_path, shape_model, quick=True, out=out, controllers=["PID eq40"],
                              only=lambda e: e.name in MISMATCH_EXPERIMENTS, sensors=tuple(sensors))
    for r, (label, _, _, sens) in zip(records, cases * len(MISMATCH_EXPERIMENTS)):
        r.update(observer_model=label, capacitance_noise_F=sens.noise_F)
    return records


def mismatch_table(records, nominal=()):
    """The mismatch runs (:func:`run_mismatch`) beside the exact model's (``nominal``: :func:`run`'s records),
    the paper's PID: RMS tracking and estimate error (um)."""
    lines = [f"{'experiment':16s} {'estimators model':28s} {'sensor':>9s} {'estimator':>9s} {'tracking':>9s} "
             f"{'estimate':>9s}"]
    rows = [dict(r, observer_model="exact", capacitance_noise_F=CapacitanceSensor().noise_F) for r in nominal
            if r["controller"] == "PID eq40" and r["scene"] in MISMATCH_EXPERIMENTS and r["sensor"] != "laser"]
    for r in sorted(rows + list(records), key=lambda r: (r["scene"], r["observer_model"] != "exact")):
        lines.append(f"{r['scene']:16s} {r['observer_model']:28s} {r['capacitance_noise_F'] * 1e12:6.4g} pF "
                     f"{r['sensor'].split('/')[-1]:>9s} {r['rms_error_m'] * 1e6:9.2f} "
                     f"{r['estimate_rms_error_m'] * 1e6:9.2f}{'' if r['status'] == 'ok' else ' *'}")
    return "\n".join(lines)


def run(fmu_path, shape_model="cylinder", out=OUT / "experiments", sensor=None):
    """RunRecords of the self-sensing experiments (module docstring), each with ``predicted_estimate_rms_m``
    for the Kalman filter's runs."""
    params = {"shape_model": shape_model}
    sensor = sensor or CapacitanceSensor()
    inverse = StaticInverse.from_fmu(fmu_path, params)
    static = build_sensing(fmu_path, params, U_BIAS, TS, "static", sensor, inverse=inverse)
    kalman = build_sensing(fmu_path, params, U_BIAS, TS, "kalman", sensor)
    records, _, _ = E.run_all(fmu_path, shape_model, quick=True, out=out, controllers=list(CONTROLLERS),
                              sensors=(None, static, kalman))
    predicted = {e.name: predicted_kalman_rms(kalman.observer, e) for e, _ in paper_experiments(quick=True)}
    for r in records:
        if r["sensor"] == kalman.name:
            r["predicted_estimate_rms_m"] = predicted[r["scene"]]
    return records


def table(records):
    """The demo's self-sensing table: per experiment and controller, the RMS tracking error (um) with the
    laser and with each estimator side by side, and the estimates' own RMS error (um)."""
    by = {}
    for r in records:
        by.setdefault((r["scene"], r["controller"]), {})[r.get("sensor", "laser")] = r
    head = (f"{'experiment':22s} {'controller':10s} {'RMS tracking error (um)':>40s}   "
            f"{'estimate RMS error (um)':>33s}\n{'':33s} {'laser':>12s} {'static':>12s} {'Kalman':>12s}   "
            f"{'static':>9s} {'Kalman':>9s} {'predicted':>11s}")
    lines = [head]
    for (scene, ctrl), rs in by.items():
        laser, st, kf = rs.get("laser"), rs.get("capacitance/static"), rs.get("capacitance/kalman")

        def cell(r, key, width, scale=1e6):
            ok = r is not None and r.get(key) is not None
            mark = "" if r is None or r["status"] == "ok" else "*"
            return f"{(r[key] * scale if ok else math.nan):{width - 1}.2f}{mark or ' '}"
        lines.append(f"{scene:22s} {ctrl:10s} {cell(laser, 'rms_error_m', 12)} {cell(st, 'rms_error_m', 12)} "
                     f"{cell(kf, 'rms_error_m', 12)}   {cell(st, 'estimate_rms_error_m', 9)} "
                     f"{cell(kf, 'estimate_rms_error_m', 9)} {cell(kf, 'predicted_estimate_rms_m', 11)}")
    lines.append("(* a run that did not end ok: diverged or discarded)")
    return "\n".join(lines)
