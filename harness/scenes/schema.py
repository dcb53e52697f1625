"""The scene schema: a TOML file says what one experiment needs, and only that is simulated.

A scene maps onto the FMU's parameters, so that what is switched off costs
nothing: ``electrical_model = "ideal"`` integrates no RC circuit, the
``cylinder`` and ``uniaxial`` shape models never call the shape solver,
and shape outputs (``r_min``) are computed only when recorded. The FMU
output ``n_shape_solves`` counts the shape solves.

Keys (every one optional but ``name``; defaults in :data:`SCHEMA`)::

    name = "..."   duration = 2.0 (s)   step = 1e-3 (s)   fmu = "auto" (native where it can) | "fmi2" | "fmi3" | "native"
    [plant]    shape_model, electrical_model = rc | ideal | charge, damping (N s/m), gravity (m/s2),
               load (kg), tau (s), R_series (Ohm), R_leak (Ohm, or "none": no leakage, the default)
               -- the charge circuit's resistances,
               x1_0 (m), v_0 (m/s)  -- given initial states instead of the equilibrium,
               material = "vhb4910"   -- a viscoelastic material (tubular_dea.viscoelastic.MATERIALS: its
               equilibrium modulus as mu and its Maxwell branches), else the elastic FMU's mu,
               parameters = "fit.toml"  -- the FMU's start values from a parameter file (harness identify
               --out; relative to the scene file), under the keys above
    [input]    kind = constant | step | sine | ramp, u0, u1 (V), t_step (s), amplitude (V),
               frequency (Hz), rate (V/s)                      -- open loop
    [control]  controllers = [...], speed = slow | fast, reference = sine | step,
               amplitude (m), frequency (Hz), t_step (s)       -- closed loop about u0 = input.u0
    [disturbance] taps = [t, ...] (s), force (N), duration (s)
    [sensor]   kind = laser | capacitance, noise (m RMS: the laser's), seed,
               estimator = kalman | static, capacitance_noise (F RMS, <= 1e-9), rate (Hz, dividing 1/step),
               observer_parameters = { m = ..., mu = ... }  -- the capacitance's; the last: the estimators'
               model's start values over the plant's (a nominal model that is not the plant)
    [record]   outputs = [x1, v, phi, F_el, F_visc, stretch, r_min, C_mem, Q_mem, I_amp, n_shape_solves]

``python -m harness scene FILE`` runs one; ``python -m harness scene-bench``
times every shipped scene and what each effect costs.
"""
from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from tubular_dea import ELECTRICAL_MODELS, SHAPE_MODELS
from tubular_dea.viscoelastic import MATERIALS, material, material_parameters

from ..common import U_BIAS
from ..control.demo_controllers import ALL_CONTROLLERS
from ..fmus.parameters import check_parameters, read_parameter_file
from ..fmus.catalog import FMU_PATHS, fmu_key
from ..loops.closed_loop import Experiment
from ..sensing import CAPACITANCE_NOISE_F, CAPACITANCE_NOISE_MAX_F, CAPACITANCE_RATE_HZ, ESTIMATORS, SENSOR_KINDS

#: The shipped scene files (package data of harness.scenes).
SCENES_DIR = Path(__file__).resolve().parent
OUTPUTS = ("x1", "v", "phi", "F_el", "F_visc", "stretch", "r_min", "C_mem", "Q_mem", "I_amp", "n_shape_solves")


class SceneError(ValueError):
    """A scene file with an unknown key, an unknown effect or a value out of range."""


def _is_material(name):
    """A material preset's name, spelled as ``harness design --material`` takes it (case, '-' and '_' aside)."""
    try:
        material(name)
    except ValueError:
        return False
    return True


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
        "R_series": (None, _pos, "a series resistance > 0 in Ohm (electrical_model = charge)"),
        "R_leak": (None, lambda x: x == "none" or x == math.inf or _pos(x), 'a leakage resistance > 0 in Ohm, or "none" (no leakage; '
                   "electrical_model = charge)"),
        "x1_0": (None, _pos, "an initial position > 0 in m"),
        "v_0": (None, _finite, "a finite initial velocity in m/s"),
        "material": (None, lambda x: isinstance(x, str) and _is_material(x), "one of " + ", ".join(MATERIALS)),
        "parameters": (None, lambda x: isinstance(x, str) and x.endswith(".toml"),
                       "a parameter file's path (.toml; relative to the scene file)"),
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
        "kind": ("laser", lambda x: x in SENSOR_KINDS, "one of " + ", ".join(SENSOR_KINDS)),
        "noise": (0.0, _nonneg, "a noise level >= 0 in m RMS (the laser's)"),
        "seed": (0, lambda x: isinstance(x, int) and not isinstance(x, bool), "an integer"),
        "estimator": ("kalman", lambda x: x in ESTIMATORS, "one of " + ", ".join(ESTIMATORS)
                      + " (the capacitance sensor's position estimate)"),
        "capacitance_noise": (CAPACITANCE_NOISE_F, lambda x: _nonneg(x) and x <= CAPACITANCE_NOISE_MAX_F,
                              f"a noise level >= 0 in F RMS (the capacitance's; at most {CAPACITANCE_NOISE_MAX_F:g} F, "
                              "twice the tube's capacitance: a larger value looks like picofarads, 0.2 pF = 2e-13)"),
        "rate": (CAPACITANCE_RATE_HZ, _pos, "the capacitance estimates' rate > 0 in Hz"),
        "observer_parameters": ({}, lambda x: isinstance(x, dict),
                                "a table of FMU start values, e.g. { m = 0.022, mu = 68850.0 }: the model the "
                                "estimators are built on, over the plant's (default: the plant's own)"),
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
        params = dict(p.get("start_values") or {})  # a parameter file's, under the scene's own keys
        params.update(shape_model=p["shape_model"], electrical_model=p["electrical_model"])
        for key, fmu_name in (("damping", "c"), ("gravity", "g"), ("load", "m"), ("tau", "tau"),
                              ("R_series", "R_series"), ("R_leak", "R_leak")):
            if p[key] is not None:
                params[fmu_name] = math.inf if p[key] == "none" else float(p[key])
        if p["material"] is not None:
            params.update(material_parameters(material(p["material"])))
        if p["x1_0"] is not None:
            params.update(init_equilibrium=False, x1_0=p["x1_0"], v_0=p["v_0"] or 0.0,
                          phi_0=self["input.u0"])
        return params

    def with_changes(self, **changes):
        """A copy with ``section.key = value`` changes (validated again); a change of ``sensor.kind`` drops the
        other kind's keys (the laser's noise for a capacitance sensor)."""
        raw = copy.deepcopy(self.raw or {})
        kind = changes.get("sensor.kind")
        if kind is not None and kind != self["sensor.kind"]:  # the other kind's keys go with it (not ignored)
            for key in _CAPACITANCE_KEYS if kind == "laser" else _LASER_KEYS:
                raw.get("sensor", {}).pop(key, None)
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
                out[key] = type(default)(default) if isinstance(default, (list, dict)) else default
        values[section] = out
    if values["plant"]["parameters"] is not None:  # read now: a bad file is a scene error before any step
        file = Path(values["plant"]["parameters"])
        if not file.is_absolute() and path is not None:
            file = Path(path).parent / file
        try:
            values["plant"]["start_values"] = read_parameter_file(file)
        except ValueError as exc:
            raise SceneError(f"plant.parameters{where}: {exc}") from None
        if "shape_model" in values["plant"]["start_values"] and "shape_model" not in data.get("plant", {}):
            values["plant"]["shape_model"] = values["plant"]["start_values"]["shape_model"]
    if data.get("control") and not values["control"]["controllers"]:
        raise SceneError(f"control.controllers{where}: expected {SCHEMA['control']['controllers'][2]}")
    given_plant = data.get("plant", {})
    for key in ("R_series", "R_leak"):
        if key in given_plant and values["plant"]["electrical_model"] != "charge":
            raise SceneError(f"plant.{key}{where} is the charge circuit's: it needs plant.electrical_model = "
                             f"\"charge\" (here {values['plant']['electrical_model']!r}, which has no {key})")
    if values["sensor"]["kind"] != "laser" and values["control"]["controllers"] is None:
        raise SceneError(f"sensor.kind = {values['sensor']['kind']!r}{where}: a sensor closes a loop; an open-loop "
                         "scene has none (give [control] controllers, or record C_mem in [record] outputs)")
    _check_sensor(data.get("sensor", {}), values, where)
    _check_times(values, where)
    return Scene(values[""]["name"], values, path, data)


#: The [sensor] keys of each kind: given with the other kind they would be ignored.
_LASER_KEYS, _CAPACITANCE_KEYS = ("noise",), ("estimator", "capacitance_noise", "rate", "observer_parameters")


def _check_sensor(given, values, where):
    """The [sensor] keys that the kind would ignore, a rate the loop's cannot serve, and the observer's model's
    start values (checked as a parameter file's): scene errors, before any step."""
    s = values["sensor"]
    kind, ignored = s["kind"], _CAPACITANCE_KEYS if s["kind"] == "laser" else _LASER_KEYS
    for key in ignored:
        if key in given:
            other = "capacitance" if kind == "laser" else "laser"
            raise SceneError(f"sensor.{key}{where} is the {other} sensor's: with sensor.kind = {kind!r} it would "
                             f"be ignored (give sensor.kind = {other!r}, or drop the key)")
    if kind != "capacitance":
        return
    step = values[""]["step"]
    ratio = 1.0 / (s["rate"] * step)
    if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        rates = ", ".join(f"{1.0 / (k * step):g}" for k in range(1, 6))
        raise SceneError(f"sensor.rate = {s['rate']!r}{where}: the loop samples at {1.0 / step:g} Hz (step = "
                         f"{step!r} s) and the sensor gives an estimate every whole number of samples: {rates}, "
                         "... Hz")
    try:
        s["observer_parameters"] = check_parameters(s["observer_parameters"], f"sensor.observer_parameters{where}")
    except ValueError as exc:
        raise SceneError(str(exc)) from None
    if "shape_model" in s["observer_parameters"] or "electrical_model" in s["observer_parameters"]:
        raise SceneError(f"sensor.observer_parameters{where}: the shape and electrical models are the plant's "
                         "([plant]); the observer's model differs from it in numbers only")


def _check_times(values, where):
    """A communication step longer than the scene is a mistake. An input step or a tap after the end is not: a
    shortened scene (``--duration``, the demo's ``--quick``, a sweep's short loops) just ends before it; only a
    closed-loop scene run for its step response needs its reference step (:func:`run_closed_loop`)."""
    duration, step = values[""]["duration"], values[""]["step"]
    if step > duration:
        raise SceneError(f"step = {step!r} s is longer than duration = {duration!r} s{where}: nothing would be "
                         "simulated")


def shipped_path(name):
    """A shipped scene's file by its name (``paper_step`` or ``paper_step.toml``), or None: the scenes are package
    data (:data:`SCENES_DIR`), found so from any working directory, installed or in the source tree."""
    name = str(name)
    if not name or Path(name).name != name:  # a path with a folder is the user's file, not a shipped name
        return None
    candidate = SCENES_DIR / (name if name.endswith(".toml") else name + ".toml")
    return candidate if candidate.is_file() else None


def load(path) -> Scene:
    """A scene from its file, or a shipped scene by name (:func:`shipped_path`) where no such file exists.

    Raises
    ------
    SceneError
        Unreadable, not TOML, or a bad key or value (named).
    """
    path = Path(path)
    if not path.exists() and shipped_path(path) is not None:
        path = shipped_path(path)
    elif not path.exists() and Path(str(path)).name == str(path):
        names = ", ".join(p.stem for p in sorted(SCENES_DIR.glob("*.toml")))
        raise SceneError(f"{path}: no such scene file, and no shipped scene of that name (shipped: {names})")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise SceneError(f"{path}: cannot read the scene file: {exc.strerror}") from None
    return parse(data, path)


def shipped():
    return [load(p) for p in sorted(SCENES_DIR.glob("*.toml"))]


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
