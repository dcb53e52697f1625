"""Running a scene: open loop (the input drive of [input]) or closed loop (each of [control]'s controllers).

:func:`run_scene` runs one and writes its signals as CSV (:func:`signal_path`); each run leaves a
:class:`harness.loops.metrics.RunRecord`.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..common import OUT, U_BIAS, safe_name, write_csv
from ..control.controllers import DesignError
from ..control.demo_controllers import SCHEDULE_NAMES, controllers_for, design
from ..fmus.runner import CoSimFMU, StepDiscarded
from ..loops.closed_loop import run as close_loop
from ..loops.metrics import closed_loop_record, run_record
from ..sensing import CapacitanceSensor, SensingError
from ..sensing import build as build_sensing
from .schema import Scene, SceneError


def signal_path(out, scene: Scene, controller=None) -> Path:
    """The CSV :func:`run_scene` writes a run's signals to, in the folder ``out``: one per scene in open
    loop, one per scene and controller in closed loop."""
    name = scene.name if controller is None else f"{scene.name}__{controller}"
    return Path(out) / f"{safe_name(name)}.csv"


def _drive(scene):
    i = scene.values["input"]
    kind, u0, u1, ts, a, f, rate = i["kind"], i["u0"], i["u1"], i["t_step"], i["amplitude"], i["frequency"], i["rate"]
    if kind == "constant":
        return lambda t: u0
    if kind == "step":
        return lambda t: u1 if t >= ts else u0
    if kind == "sine":
        return lambda t: u0 + a * math.sin(2 * math.pi * f * t)
    return lambda t: u0 + rate * max(0.0, t - ts)


def run_open_loop(scene: Scene, out=None, progress=None, fmus=None):
    """Run an open-loop scene; returns (its RunRecord, recorded arrays)."""
    h = scene["step"]
    n = int(round(scene["duration"] / h))
    outputs = scene["record.outputs"]
    drive = _drive(scene)
    d = scene.values["disturbance"]
    taps, f_tap, dur = d["taps"], d["force"], d["duration"]
    rows = np.full((n + 1, len(outputs) + 3), np.nan)
    status = "ok"
    t0 = time.perf_counter()
    with CoSimFMU(scene.fmu_path(fmus), scene.fmu_parameters(), {"u": drive(0.0)}) as fmu:
        k_end = n
        for k in range(n + 1):
            t = k * h
            u = drive(t)
            F = f_tap if any(t0_ <= t < t0_ + dur for t0_ in taps) else 0.0
            rows[k, :3] = (t, u, F)
            rows[k, 3:] = fmu.get(*outputs) if len(outputs) > 1 else [fmu.get(*outputs)]
            if k == n:
                break
            fmu.set(u=u, F_ext=F)
            try:
                fmu.step(h)
            except StepDiscarded:
                status, k_end = "discarded", k
                break
        n_solves = fmu.get_int("n_shape_solves")
        messages = [m for s, m in fmu.messages if s >= 2]
    refused = [m for m in messages if "initialization failed" in m]
    if refused:  # pythonfmu's FMI 2.0 FMU cannot refuse at initialization: its first step says why
        raise SceneError(f"the FMU refused the scene's parameters or initial input: {refused[-1]}")
    wall = time.perf_counter() - t0
    rows = rows[: k_end + 1]
    summary = run_record(scene=scene.name, mode="open loop", status=status, simulated_s=float(rows[-1, 0]),
                         wall_s=wall, seconds_per_simulated_second=float(wall / max(rows[-1, 0], h)),
                         n_shape_solves=n_solves, messages=messages[-3:],
                         final={o: float(rows[-1, 3 + i]) for i, o in enumerate(outputs)})
    if out is not None:
        write_csv(signal_path(out, scene), ["t_s", "u_V", "F_ext_N", *outputs], rows)
    return summary, rows


def run_closed_loop(scene: Scene, out=None, fmus=None):
    """Run a closed-loop scene for each of its controllers; returns a list of RunRecords."""
    exp = scene.experiment()
    if exp.kind == "step" and exp.step_time >= exp.t_end:
        raise SceneError(f"control.t_step = {exp.step_time!r} s is not before the end of the scene (duration = "
                         f"{scene['duration']!r} s){' in ' + str(scene.path) if scene.path else ''}: the reference "
                         "step would never come, and its step response has nothing to measure")
    shape = scene["plant.shape_model"]
    make, info = design(shape)
    names = scene["control.controllers"]
    u0 = scene["input.u0"]
    scheduled_only = all(n in SCHEDULE_NAMES for n in names)
    if u0 != U_BIAS and not scheduled_only:
        raise SceneError(f"input.u0 = {u0!r}: closed-loop scenes use the designs' bias {U_BIAS} V (only the "
                         f"controllers {', '.join(SCHEDULE_NAMES)} take another)")
    sensing = scene_sensing(scene, fmus)  # before the designs: a capacitance it cannot have is the scene's error
    try:
        ctrls = controllers_for(make, scene["control.speed"], info, scene.fmu_path(fmus), scene.fmu_parameters(),
                                names, bias=u0)
    except DesignError as exc:
        raise SceneError(f"control.controllers = {names}: {exc}") from None
    summaries = []
    for name in names:
        t0 = time.perf_counter()
        with CoSimFMU(scene.fmu_path(fmus), scene.fmu_parameters(), {"u": u0}) as fmu:
            # the reference about the design's operating point, or, biased elsewhere or on another material
            # (a viscoelastic tube rests where its equilibrium modulus puts it), or with another circuit, the
            # plant's own rest position
            own = (scene["plant.material"] or scene["plant.parameters"]
                   or scene["plant.electrical_model"] != "rc")  # another plant than the design's
            x_op = fmu.get("x1") if scheduled_only or own else info["x_op_m"]
            res = close_loop(fmu, ctrls[name], exp, x_op, u0, ts=scene["step"], sensor=sensing)
            n_solves = fmu.get_int("n_shape_solves")
        wall = time.perf_counter() - t0
        summaries.append(closed_loop_record(scene.name, res, exp, x_op, wall, scene["step"], shape,
                                            scene.fmu_path(fmus), u0, controller=ctrls[name],
                                            n_shape_solves=n_solves))
        if out is not None:
            write_csv(signal_path(out, scene, name), ["t_s", "r_m", "y_m", "u_V", "F_ext_N", "y_seen_m"],
                      zip(res.t, res.r, res.y, res.u, res.F_ext, res.y_est))
    return summaries


def scene_sensing(scene: Scene, fmus=None):
    """The scene's self-sensing object (:func:`harness.sensing.build`), or None for the laser; a capacitance
    sensor the FMU or its shape model cannot serve is a SceneError, before any step."""
    s = scene.values["sensor"]
    if s["kind"] == "laser":
        return None
    try:
        return build_sensing(scene.fmu_path(fmus), scene.fmu_parameters(), scene["input.u0"], scene["step"],
                             s["estimator"], CapacitanceSensor(s["capacitance_noise"], s["rate"]), s["seed"],
                             model_params=s["observer_parameters"] or None)
    except SensingError as exc:
        raise SceneError(f"sensor.kind = \"capacitance\"{' in ' + str(scene.path) if scene.path else ''}: {exc}") from None


def run_scene(scene: Scene, out=OUT / "scenes", fmus=None):
    """Run a scene (open or closed loop), its signals written under ``out`` (None: not written), each CSV
    atomically: a list of RunRecords."""
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
    if scene.closed_loop:
        return run_closed_loop(scene, out, fmus)
    return [run_open_loop(scene, out, fmus=fmus)[0]]
