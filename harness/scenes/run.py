"""Scenes: a TOML file says what one experiment needs, and only that is simulated.

A scene maps onto the FMU's parameters, so that what is switched off costs
nothing: ``electrical_model = "ideal"`` integrates no RC circuit, the
``cylinder`` and ``uniaxial`` shape models never call the shape solver,
and shape outputs (``r_min``) are computed only when recorded. The FMU
output ``n_shape_solves`` counts the shape solves.

Keys (every one optional but ``name``; defaults in :data:`SCHEMA`)::

    name = "..."   duration = 2.0 (s)   step = 1e-3 (s)   fmu = "auto" (native where it can) | "fmi2" | "fmi3" | "native"
    [plant]    shape_model, electrical_model, damping (N s/m), gravity (m/s2), load (kg), tau (s),
               x1_0 (m), v_0 (m/s)  -- given initial states instead of the equilibrium
    [input]    kind = constant | step | sine | ramp, u0, u1 (V), t_step (s), amplitude (V),
               frequency (Hz), rate (V/s)                      -- open loop
    [control]  controllers = [...], speed = slow | fast, reference = sine | step,
               amplitude (m), frequency (Hz), t_step (s)       -- closed loop about u0 = input.u0
    [disturbance] taps = [t, ...] (s), force (N), duration (s)
    [sensor]   noise (m RMS), seed
    [record]   outputs = [x1, v, phi, F_el, stretch, r_min, n_shape_solves]

``python -m harness scene FILE`` runs one; ``python -m harness scene-bench``
times every shipped scene and what each effect costs.
"""
from __future__ import annotations

import math
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tubular_dea import ELECTRICAL_MODELS, SHAPE_MODELS

from .closed_loop import Experiment
from .controllers import DesignError
from .common import FMU_PATHS, OUT, U_BIAS, fmu_key, write_csv
from .design import ALL_CONTROLLERS, SCHEDULE_NAMES, controllers_for, design

SCENES_DIR = Path(__file__).resolve().parent / "scenes"
OUTPUTS = ("x1", "v", "phi", "F_el", "stretch", "r_min", "n_shape_solves")


class SceneError(ValueError):
    """A scene file with an unknown key, an unknown effect or a value out of range."""


def _pos(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x > 0


def _nonneg(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x >= 0


def _finite(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


# key -> (default, check, description of the allowed values)
SCHEMA = {
    "": {
        "name": (None, lambda x: isinstance(x, str) and x, "a non-empty string"),
        "description": ("", lambda x: isinstance(x, str), "a string"),
        "duration": (2.0, _pos, "a duration > 0 in s"),
        "step": (1e-3, lambda x: _pos(x) and x <= 1.0, "a communication step in (0, 1] s"),
        "fmu": ("auto", lambda x: x == "auto" or x in FMU_PATHS, "auto or one of " + ", ".join(FMU_PATHS)),
    },
    "plant": {
        "shape_model": ("surrogate", lambda x: x in SHAPE_MODELS, "one of " + ", ".join(SHAPE_MODELS)),
        "electrical_model": ("rc", lambda x: x in ELECTRICAL_MODELS, "one of " + ", ".join(ELECTRICAL_MODELS)),
        "damping": (None, _nonneg, "c >= 0 in N s/m"),
        "gravity": (None, _nonneg, "g >= 0 in m/s2"),
        "load": (None, _pos, "a mass > 0 in kg"),
        "tau": (None, _pos, "a time constant > 0 in s"),
        "x1_0": (None, _pos, "an initial position > 0 in m"),
        "v_0": (None, _finite, "a finite initial velocity in m/s"),
    },
    "input": {
        "kind": ("constant", lambda x: x in ("constant", "step", "sine", "ramp"), "constant, step, sine or ramp"),
        "u0": (U_BIAS, _finite, "a finite voltage in V"),
        "u1": (0.0, _finite, "a finite voltage in V"),
        "t_step": (0.0, _nonneg, "a time >= 0 in s"),
        "amplitude": (0.0, _finite, "a finite voltage amplitude in V"),
        "frequency": (1.0, _pos, "a frequency > 0 in Hz"),
        "rate": (0.0, _finite, "a finite ramp rate in V/s"),
    },
    "control": {
        "controllers": (None, lambda x: isinstance(x, list) and x and all(c in ALL_CONTROLLERS for c in x),
                        "a non-empty list from " + ", ".join(ALL_CONTROLLERS)),
        "speed": ("fast", lambda x: x in ("slow", "fast"), "slow or fast"),
        "reference": ("step", lambda x: x in ("sine", "step"), "sine or step"),
        "amplitude": (1e-4, _finite, "a finite amplitude in m"),
        "frequency": (1.0, _pos, "a frequency > 0 in Hz"),
        "t_step": (0.5, _nonneg, "a time >= 0 in s"),
    },
    "disturbance": {
        "taps": ([], lambda x: isinstance(x, list) and all(_nonneg(t) for t in x), "a list of times >= 0 in s"),
        "force": (0.02, _finite, "a finite force in N"),
        "duration": (0.01, _pos, "a duration > 0 in s"),
    },
    "sensor": {
        "noise": (0.0, _nonneg, "a noise level >= 0 in m RMS"),
        "seed": (0, lambda x: isinstance(x, int) and not isinstance(x, bool), "an integer"),
    },
    "record": {
        "outputs": (["x1"], lambda x: isinstance(x, list) and x and all(o in OUTPUTS for o in x),
                    "a non-empty list from " + ", ".join(OUTPUTS)),
    },
}


@dataclass
class Scene:
    name: str
    values: dict  # section -> key -> value, defaults filled in
    path: Path | None = None
    raw: dict | None = None  # as given

    def __getitem__(self, key):
        section, _, k = key.rpartition(".")
        return self.values[section][k]

    @property
    def closed_loop(self) -> bool:
        return self.values["control"]["controllers"] is not None

    def fmu_path(self, fmus=None):
        """auto (the default): the native FMU where it has what the scene needs (its shape model; r_min
        and the exact solver's continuation past the surrogate's table are the Python FMUs'), else the
        Python FMI 2.0 FMU. ``fmus``: where the FMUs are, by FMU_PATHS's names (a sweep's worker)."""
        if self["fmu"] == "auto":
            key = fmu_key(self["plant.shape_model"], "python" if "r_min" in self["record.outputs"] else "native")
        else:
            key = self["fmu"]
        return (fmus or FMU_PATHS)[key]

    def experiment(self) -> Experiment:
        """The closed-loop experiment this scene describes (reference, taps, sensor noise)."""
        c, d, s = self.values["control"], self.values["disturbance"], self.values["sensor"]
        return Experiment(self.name, c["reference"], self["duration"], c["amplitude"], c["frequency"],
                          step_time=c["t_step"], taps=tuple(d["taps"]), tap_force=d["force"],
                          tap_duration=d["duration"], noise_std=s["noise"], seed=s["seed"])

    def fmu_parameters(self):
        p = self.values["plant"]
        params = {"shape_model": p["shape_model"], "electrical_model": p["electrical_model"]}
        for key, fmu_name in (("damping", "c"), ("gravity", "g"), ("load", "m"), ("tau", "tau")):
            if p[key] is not None:
                params[fmu_name] = p[key]
        if p["x1_0"] is not None:
            params.update(init_equilibrium=False, x1_0=p["x1_0"], v_0=p["v_0"] or 0.0,
                          phi_0=self["input.u0"])
        return params

    def with_changes(self, **changes):
        """A copy with ``section.key = value`` changes (validated again)."""
        import copy

        raw = copy.deepcopy(self.raw or {})
        for dotted, value in changes.items():
            section, _, k = dotted.rpartition(".")
            (raw.setdefault(section, {}) if section else raw)[k] = value
        return parse(raw, self.path)


def parse(data: dict, path=None) -> Scene:
    """Validate a scene dictionary (as read from TOML); SceneError names the key and the allowed values."""
    where = f" in {path}" if path else ""
    values = {}
    top = SCHEMA[""]
    for key in data:
        if key not in top and key not in SCHEMA:
            raise SceneError(f"unknown key {key!r}{where}; allowed: {', '.join(list(top) + list(SCHEMA)[1:])}")
    for section, spec in SCHEMA.items():
        given = data if section == "" else data.get(section, {})
        if section and not isinstance(given, dict):
            raise SceneError(f"[{section}]{where} must be a table")
        out = {}
        for key, value in given.items():
            if section == "" and key in SCHEMA:
                continue
            if key not in spec:
                raise SceneError(f"unknown key {section + '.' if section else ''}{key!r}{where}; "
                                 f"allowed: {', '.join(spec)}")
            default, check, allowed = spec[key]
            if not check(value):
                raise SceneError(f"{section + '.' if section else ''}{key} = {value!r}{where}: "
                                 f"expected {allowed}")
            out[key] = value
        for key, (default, _, allowed) in spec.items():
            if key not in out:
                if default is None and section == "" and key == "name":
                    raise SceneError(f"missing key 'name'{where}: {allowed}")
                out[key] = list(default) if isinstance(default, list) else default
        values[section] = out
    if data.get("control") and not values["control"]["controllers"]:
        raise SceneError(f"control.controllers{where}: expected {SCHEMA['control']['controllers'][2]}")
    _check_times(values, where)
    return Scene(values[""]["name"], values, path, data)


def _check_times(values, where):
    """A communication step longer than the scene is a mistake. An input step or a tap after the end is not: a
    shortened scene (``--duration``, the demo's ``--quick``, a sweep's short loops) just ends before it; only a
    closed-loop scene run for its step response needs its reference step (:func:`run_closed_loop`)."""
    duration, step = values[""]["duration"], values[""]["step"]
    if step > duration:
        raise SceneError(f"step = {step!r} s is longer than duration = {duration!r} s{where}: nothing would be "
                         "simulated")


def load(path) -> Scene:
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise SceneError(f"{path}: cannot read the scene file: {exc.strerror}") from None
    return parse(data, path)


def shipped():
    return [load(p) for p in sorted(SCENES_DIR.glob("*.toml"))]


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


def paper_experiments(quick=False):
    """The paper's experiments, the scene files paper_*.toml: [(Experiment, speed)].

    ``quick`` shortens the 300 s runs to 60 s.
    """
    out = []
    for path in sorted(SCENES_DIR.glob("paper_*.toml")):
        scene = load(path)
        if quick and scene["duration"] > 60.0:
            scene = scene.with_changes(duration=60.0)
        out.append((scene.experiment(), scene["control.speed"]))
    return out


def run_open_loop(scene: Scene, out=None, progress=None, fmus=None):
    """Run an open-loop scene; returns (summary dict, recorded arrays)."""
    from .runner import CoSimFMU, StepDiscarded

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
    summary = dict(scene=scene.name, mode="open loop", status=status, simulated_s=float(rows[-1, 0]),
                   wall_s=wall, seconds_per_simulated_second=float(wall / max(rows[-1, 0], h)),
                   n_shape_solves=n_solves, messages=messages[-3:],
                   final={o: float(rows[-1, 3 + i]) for i, o in enumerate(outputs)})
    if out is not None:
        write_csv(Path(out) / f"{_fname(scene.name)}.csv", ["t_s", "u_V", "F_ext_N", *outputs], rows)
    return summary, rows


def run_closed_loop(scene: Scene, out=None, fmus=None):
    """Run a closed-loop scene for each of its controllers; returns a list of summaries."""
    from .closed_loop import run
    from .runner import CoSimFMU

    from .experiments import step_metrics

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
    try:
        ctrls = controllers_for(make, scene["control.speed"], info, scene.fmu_path(fmus), scene.fmu_parameters(),
                                names, bias=u0)
    except DesignError as exc:
        raise SceneError(f"control.controllers = {names}: {exc}") from None
    summaries = []
    for name in names:
        t0 = time.perf_counter()
        with CoSimFMU(scene.fmu_path(fmus), scene.fmu_parameters(), {"u": u0}) as fmu:
            # the reference about the design's operating point, or, biased elsewhere, the rest position there
            x_op = fmu.get("x1") if scheduled_only else info["x_op_m"]
            res = run(fmu, ctrls[name], exp, x_op, u0, ts=scene["step"])
            n_solves = fmu.get_int("n_shape_solves")
        wall = time.perf_counter() - t0
        extra = step_metrics(res, exp, x_op) if exp.kind == "step" else {}
        inverse = getattr(ctrls[name], "inverse", None)
        if inverse is not None:  # a controller with the static inverse says how often it clipped the reference
            extra["reference_clipped"] = inverse.clipped
        summaries.append(dict(scene=scene.name, mode="closed loop", controller=name, status=res.status,
                              simulated_s=float(res.t[-1] + scene["step"]), wall_s=wall,
                              seconds_per_simulated_second=wall / float(res.t[-1] + scene["step"]),
                              n_shape_solves=n_solves, shape_model=shape, reference_amplitude_m=exp.amplitude,
                              **res.metrics(), **extra))
        if out is not None:
            write_csv(Path(out) / f"{_fname(scene.name + '__' + name)}.csv", ["t_s", "r_m", "y_m", "u_V", "F_ext_N"],
                      zip(res.t, res.r, res.y, res.u, res.F_ext))
    return summaries


def run_scene(scene: Scene, out=OUT / "scenes", fmus=None):
    out.mkdir(parents=True, exist_ok=True)
    if scene.closed_loop:
        return run_closed_loop(scene, out, fmus)
    return [run_open_loop(scene, out, fmus=fmus)[0]]


def _fname(name):
    return "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in name)


# -- benchmark -------------------------------------------------------------------------
EFFECT_OFF = {
    "rc circuit": {"plant.electrical_model": "ideal"},
    "damping": {"plant.damping": 0.0},
    "shape (-> cylinder)": {"plant.shape_model": "cylinder"},
    "disturbance": {"disturbance.taps": []},
    "sensor noise": {"sensor.noise": 0.0},
    "recorded outputs (-> x1)": {"record.outputs": ["x1"]},
}


def bench(quick=False, scenes=None, scheduler="serial", workers=None):
    """Wall time per simulated second of each scene, and of the same scene with one effect off.

    Every (scene, effect) run is a case of :func:`harness.sweep.run` (``scheduler``: "serial", the
    default, times them one after the other in this process, where they do not compete for the cores).
    """
    from . import sweep

    cases = []
    for scene in scenes or shipped():
        limit = 2.0 if quick else 10.0
        sc = scene.with_changes(duration=min(scene["duration"], limit))
        if sc.closed_loop:
            sc = sc.with_changes(**{"control.controllers": sc["control.controllers"][:1]})
        cases.append((scene.name, None, sc))
        for effect, change in EFFECT_OFF.items():
            key, value = next(iter(change.items()))
            if sc[key] != value:  # else already off in this scene
                cases.append((scene.name, effect, sc.with_changes(**change)))
    costs = sweep.run(_bench_case, cases, scheduler=scheduler, files=FMU_PATHS, desc="scene bench", workers=workers)
    rows = {}
    for (name, effect, _), cost in zip(cases, costs):
        row = rows.setdefault(name, {"scene": name, **{e: None for e in EFFECT_OFF}})
        if effect is None:
            row["s_per_s"] = cost
        else:
            row[effect] = cost
    for row in rows.values():
        for e in EFFECT_OFF:
            if isinstance(row[e], float) and isinstance(row["s_per_s"], float):
                row[e] = row["s_per_s"] - row[e]  # what the effect costs: s/s saved when it is off
    return list(rows.values())


def _bench_case(case, fmus):
    """One scene of the benchmark (a sweep task): its wall seconds per simulated second."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        try:
            return run_scene(case[2], out=Path(tmp), fmus=fmus)[0]["seconds_per_simulated_second"]
        except SceneError as exc:  # e.g. no design meets its specification with the effect off: a cell, not a crash
            return str(exc)


def print_bench(rows):
    effects = list(EFFECT_OFF)
    notes = []

    def cell(value, width):
        if value is None:
            return f"{'--':>{width}s}"
        if isinstance(value, str):  # the scene could not run so: a numbered note below the table
            notes.append(value)
            return f"{'n/a [' + str(len(notes)) + ']':>{width}s}"
        return f"{value:{width}.4f}"

    widths = [max(10, len(e)) for e in effects]
    print(f"{'scene':32s} {'s/s':>9s} " + " ".join(f"{e:>{w}s}" for e, w in zip(effects, widths)))
    for r in rows:
        first = cell(r["s_per_s"], 9)
        print(f"{r['scene'][:32]:32s} {first} " + " ".join(cell(r[e], w) for e, w in zip(effects, widths)))
    print("s/s: wall seconds per simulated second; effect columns: what it costs (s/s saved when switched off); "
          "--: already off")
    for k, note in enumerate(notes, start=1):
        print(f"[{k}] {note}")
