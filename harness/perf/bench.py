"""Performance benchmark (printed figures; exits non-zero only when the code errs, never on a timing).

    python -m harness bench [--json] [--quick]

All ratios are measured side by side in one process:

* floor: an empty FMU built with the same wrapper (pythonfmu; one input, one
  output, a do_step that does nothing), stepped by fmpy at 1 ms with the same
  loop (set u, doStep, get x1) as the tubular DEA FMU at each shape model;
* the exact shape model on the 2 kV step, the 0.5 Hz sine 6 +- 5 kV and the
  0.003 Hz loop (``exact_*``, :mod:`harness.studies.exact_scenes`), against the floor;
* the native FMU against its own floor: the same C sources built with a
  doStep that only advances time (``native_*`` keys);
* the shape solver: median warm-started displacement-controlled solve, and
  the time to build the surrogate table;
* start-up: instantiate + initialize of each FMU;
* the paper's longest experiment (0.003 Hz sine, 300 s at 1 kHz) in closed
  loop through the Python FMI 2.0 FMU and the native one, with the cylinder
  and the surrogate (``*_surrogate``): wall time, real-time factor, speed-up;
* model exchange: one derivative call, and a CVode run of the step scene.
"""
from __future__ import annotations

import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from ctypes import c_double
from pathlib import Path

from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Model

import tubular_dea_fmu
from tubular_dea import TABLE1
from tubular_dea.viscoelastic import VHB_4910, material_parameters
from tubular_dea_build import native as native_build
from tubular_dea_build.fmus import surrogate_table

from ..common import U_BIAS
from ..control.demo_controllers import design
from ..fmus.catalog import FMU_PATHS, ROOT, ensure_fmus
from ..fmus.runner import CoSimFMU
from ..loops.closed_loop import run as close_loop
from ..scenes import SCENES_DIR, load
from ..studies.exact_scenes import run_case
from . import bench_shape

#: Three Maxwell branches on: the VHB 4910 preset's start values (issue 26's speed figures)
VISCO = material_parameters(VHB_4910)
#: The charge circuit (issue 28) at its defaults: eq 31's tau at Table 3's 2 kV rest point.
CHARGE = {"electrical_model": "charge"}
#: The Table 1 tube (L/R = 3.78) through the FMU's parameters: the surrogate serves it from the shipped table.
TABLE1_PARAMS = dict(shape_model="surrogate", R=TABLE1.R, H=TABLE1.H, L=TABLE1.L, mu=TABLE1.mu)


def _floor_fmu(dest):
    """Build the empty FMU in a separate process (pythonfmu's builder imports the model module)."""
    script = Path(__file__).parent / "floor" / "EmptyFloor.py"
    shipped = Path(dest) / "floor_res" / "tubular_dea_fmu"  # the clean exit, as in the tubular DEA FMU
    shipped.mkdir(parents=True, exist_ok=True)
    for f in ("__init__.py", "host.py"):
        shutil.copy(Path(tubular_dea_fmu.__file__).parent / f, shipped / f)
    subprocess.run([sys.executable, "-c", "import sys; from pythonfmu.builder import FmuBuilder; "
                    "FmuBuilder.build_FMU(sys.argv[1], dest=sys.argv[2], project_files=[sys.argv[3]])",
                    str(script), str(dest), str(shipped)], check=True, stdout=subprocess.DEVNULL)
    return Path(dest) / "EmptyFloor.fmu"


def _per_step(path, params=None, n=2000, inputs=("u",), output="x1", repeats=3):
    """Median over repeats of the mean cost (us) of one set-input/doStep/get-output cycle."""
    costs = []
    with CoSimFMU(path, params or {}, {"u": U_BIAS} if output == "x1" else {}) as f:
        vr_in = f._vr(inputs[0])
        vr_out = f._vr(output)
        set_, get_ = (f.fmu.setReal, f.fmu.getReal) if not f.fmi3 else (f.fmu.setFloat64, f.fmu.getFloat64)
        do = f.fmu.doStep
        for _ in range(repeats):
            t = f.time
            t0 = time.perf_counter()
            for k in range(n):
                set_([vr_in], [U_BIAS + 10.0 * (k & 1)])
                do(t, 1e-3)
                t += 1e-3
                get_([vr_out])
            costs.append((time.perf_counter() - t0) / n * 1e6)
            f.time = t
    return statistics.median(costs)


def _exact_scenes(fmi2, quick):
    """The exact shape model on issue 16's scenes (:mod:`harness.studies.exact_scenes`, each from its start, shortened):
    us per 1 ms step of each; ``exact_us_per_step`` the slowest of the three."""
    out = {}
    for name, key, duration in (("step_2kV", "step", 0.3 if quick else 1.0), ("sine_0.5Hz", "sine", 0.5 if quick else 2.0),
                                ("loop_0.003Hz", "loop", 2.0 if quick else 5.0)):
        x, wall = run_case(name, fmi2, duration)
        out[f"exact_{key}_us_per_step"] = wall / len(x) * 1e6
    out["exact_us_per_step"] = max(out.values())
    return out


def _startup(path, params=None, repeats=3, first=False):
    """Median instantiate + initialize time; with first=True the first one's (the surrogate's slice for a
    new L/R is computed once per process, later instances of that geometry share it)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f = CoSimFMU(path, params or {}, {"u": U_BIAS})
        times.append(time.perf_counter() - t0)
        f.close()
    return times[0] if first else statistics.median(times)


def _native(n, quick):
    """The native FMU (surrogate, the default) against an empty native FMU built the same way, interleaved;
    the paper's 300 s loop through it."""
    with tempfile.TemporaryDirectory() as tmp:
        floor = native_build.build(2, Path(tmp), surrogate_table(), floor=True)
        f, d, c, v, cv, q, cq = [], [], [], [], [], [], []
        for _ in range(3):
            f.append(_per_step(floor, n=5 * n, repeats=1))
            d.append(_per_step(FMU_PATHS["native"], n=5 * n, repeats=1))
            c.append(_per_step(FMU_PATHS["native"], {"shape_model": "cylinder"}, n=5 * n, repeats=1))
            v.append(_per_step(FMU_PATHS["native"], VISCO, n=5 * n, repeats=1))
            cv.append(_per_step(FMU_PATHS["native"], {"shape_model": "cylinder", **VISCO}, n=5 * n, repeats=1))
            q.append(_per_step(FMU_PATHS["native"], CHARGE, n=5 * n, repeats=1))
            cq.append(_per_step(FMU_PATHS["native"], {"shape_model": "cylinder", **CHARGE}, n=5 * n, repeats=1))
    res = {"native_floor_us_per_step": statistics.median(f), "native_us_per_step": statistics.median(d),
           "native_cylinder_us_per_step": statistics.median(c), "native_visco_us_per_step": statistics.median(v),
           "native_cylinder_visco_us_per_step": statistics.median(cv), "native_charge_us_per_step": statistics.median(q),
           "native_cylinder_charge_us_per_step": statistics.median(cq)}
    res["native_ratio_to_floor"] = res["native_us_per_step"] / res["native_floor_us_per_step"]
    # issue 26's figures: three Maxwell branches on (VHB 4910) against the elastic model, side by side
    res["native_visco_ratio"] = res["native_visco_us_per_step"] / res["native_us_per_step"]
    res["native_cylinder_visco_ratio"] = res["native_cylinder_visco_us_per_step"] / res["native_cylinder_us_per_step"]
    # issue 28's: the charge circuit (phi integrated with the mechanics, C_mem at every stage) against rc
    res["native_charge_ratio"] = res["native_charge_us_per_step"] / res["native_us_per_step"]
    res["native_cylinder_charge_ratio"] = res["native_cylinder_charge_us_per_step"] / res["native_cylinder_us_per_step"]
    for shape, tag in (("cylinder", ""), ("surrogate", "_surrogate")):
        paper = _paper_experiment(FMU_PATHS["native"], quick, shape)
        res.update({f"native_{k}{tag}": v for k, v in paper.items()})
    return res


def run(as_json=False, quick=False, fmu=None):
    """fmu: "native" or "python" measures only that FMU's keys; None both."""
    ensure_fmus()
    res = {}
    fmi2, fmi3 = FMU_PATHS["fmi2"], FMU_PATHS["fmi3"]
    n = 500 if quick else 2000
    if fmu in (None, "native"):
        res.update(_native(n, quick))
    if fmu == "native":
        return _report(res, as_json)
    # The floor and the default fidelity side by side in one fresh process (the floor FMU is built there).
    out = subprocess.run([sys.executable, "-m", "harness.perf.bench", "--floor-pair", str(n)], check=True,
                         capture_output=True, text=True, cwd=ROOT)
    pair = json.loads(out.stdout.strip().splitlines()[-1])
    res["floor_us_per_step"] = pair["floor"]
    res["default_us_per_step"] = pair["default"]
    res["ratio_to_floor"] = pair["default"] / pair["floor"]
    res["cylinder_us_per_step"] = pair["cylinder"]
    res["cylinder_ratio_to_floor"] = pair["cylinder"] / pair["floor"]
    res["visco_us_per_step"], res["cylinder_visco_us_per_step"] = pair["visco"], pair["cylinder_visco"]
    res["visco_ratio"] = pair["visco"] / pair["default"]  # three branches on (VHB 4910) against the elastic model
    res["cylinder_visco_ratio"] = pair["cylinder_visco"] / pair["cylinder"]
    res["charge_us_per_step"], res["cylinder_charge_us_per_step"] = pair["charge"], pair["cylinder_charge"]
    res["charge_ratio"] = pair["charge"] / pair["default"]  # the charge circuit against eq 31's rc
    res["cylinder_charge_ratio"] = pair["cylinder_charge"] / pair["cylinder"]
    res["fmi3_cs_us_per_step"] = _per_step(fmi3, {}, n=n)
    res["uniaxial_us_per_step"] = _per_step(fmi2, {"shape_model": "uniaxial"}, n=n)
    res.update(_exact_scenes(fmi2, quick))
    res["exact_ratio_to_floor"] = res["exact_us_per_step"] / res["floor_us_per_step"]  # issue 16's figure
    res["ideal_source_us_per_step"] = _per_step(fmi2, {"electrical_model": "ideal"}, n=n)
    res["surrogate_us_per_step"] = res["default_us_per_step"]
    # shape solver
    shape = bench_shape.run(repeat=20 if quick else 50, as_json=None)
    res["shape_solve_warm_ms"] = shape["displacement_warm_ms"]
    res["shape_solve_cold_ms"] = shape["displacement_cold_ms"]
    res.update(_surrogate_table())
    # start-up
    res["startup_s"] = max(_startup(fmi2), _startup(fmi3))
    res["startup_fmi2_s"], res["startup_fmi3_s"] = _startup(fmi2), _startup(fmi3)
    res["startup_exact_s"] = _startup(fmi2, {"shape_model": "exact"})
    res["startup_cylinder_s"] = _startup(fmi2, {"shape_model": "cylinder"})
    res["startup_table1_surrogate_s"] = _startup(fmi2, TABLE1_PARAMS, first=True)
    res.update(_paper_experiment(fmi2, quick))
    res.update({k + "_surrogate": v for k, v in _paper_experiment(fmi2, quick, "surrogate").items()})
    # model exchange
    res.update(_model_exchange(fmi3, quick))
    if "native_paper_300s_wall_s" in res:  # the same loop through the Python FMU over the native one
        for tag in ("", "_surrogate"):
            res[f"native_speedup_paper_300s{tag}"] = (res[f"paper_300s_wall_s{tag}"]
                                                      / res[f"native_paper_300s_wall_s{tag}"])
    return _report(res, as_json)


def _report(res, as_json):
    if as_json:
        print(json.dumps(res))
    else:
        for k, v in res.items():
            print(f"  {k:30s} {v:12.4g}" if isinstance(v, float) else f"  {k:30s} {v}")
    return res


def _surrogate_table():
    """The shipped table's build time and accuracy, as build_fmu.py measured and wrote them."""
    info = json.loads(surrogate_table().with_suffix(".json").read_text())
    return {"surrogate_build_s": info["build_s"], "surrogate_build_nodes": " x ".join(map(str, info["nodes"])),
            "surrogate_force_error": info["accuracy"]["force"],
            "surrogate_stiffness_error": info["accuracy"]["stiffness"],
            "surrogate_voltage_gain_error": info["accuracy"]["voltage_gain"]}


def _paper_experiment(fmi2, quick, shape="cylinder"):
    """The paper's longest experiment (0.003 Hz, 300 s, closed loop with the PI tuned to the 2 s specification
    on the cylinder's linearization, "PI spec FMU") through an FMU at a shape model: wall time and
    real-time factor."""
    scene = load(SCENES_DIR / "paper_sine_0.003Hz.toml")
    if quick:
        scene = scene.with_changes(duration=30.0)
    make, info = design("cylinder")
    with CoSimFMU(fmi2, {"shape_model": shape}, {"u": U_BIAS}) as fmu:
        t0 = time.perf_counter()
        r = close_loop(fmu, make("slow")["PI spec FMU"], scene.experiment(), info["x_op_m"], U_BIAS)
        wall = time.perf_counter() - t0
    wall_300 = wall * (300.0 / scene["duration"])
    return {"paper_300s_wall_s": wall_300, "rtf_paper_300s": 300.0 / wall_300, "paper_300s_status": r.status}


def _model_exchange(fmi3, quick):
    md = read_model_description(str(fmi3))
    d = extract(str(fmi3))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU3Model(guid=md.guid, unzipDirectory=d, modelIdentifier=md.modelExchange.modelIdentifier,
                    instanceName="bench")
    fmu.instantiate()
    fmu.enterInitializationMode()
    fmu.setFloat64([vr["u"]], [U_BIAS])
    fmu.exitInitializationMode()
    fmu.enterContinuousTimeMode()
    n = 1000 if quick else 5000
    nx = len(md.derivatives)  # x1, v, phi and the viscoelastic branches' states
    buf = (c_double * nx)()
    states = (c_double * nx)()
    fmu.getContinuousStates(states, nx)
    t0 = time.perf_counter()
    for k in range(n):
        fmu.setContinuousStates(states, nx)
        fmu.getContinuousStateDerivatives(buf, nx)
    per_call = (time.perf_counter() - t0) / n * 1e6
    fmu.terminate()
    fmu.freeInstance()
    t0 = time.perf_counter()
    simulate_fmu(str(fmi3), fmi_type="ModelExchange", solver="CVode", stop_time=2.0, output_interval=1e-3,
                 start_values={"u": U_BIAS}, relative_tolerance=1e-8)
    return {"me_derivative_us": per_call, "me_cvode_step_scene_s": time.perf_counter() - t0}


def floor_pair(n):
    """Floor, the default (surrogate) and the cylinder, interleaved in this process: us per step each."""
    fmi2 = FMU_PATHS["fmi2"]
    with tempfile.TemporaryDirectory() as tmp:
        floor = _floor_fmu(tmp)
        f, d, c, v, cv, q, cq = [], [], [], [], [], [], []
        for _ in range(3):
            f.append(_per_step(floor, n=n, output="y", repeats=1))
            d.append(_per_step(fmi2, {}, n=n, repeats=1))
            c.append(_per_step(fmi2, {"shape_model": "cylinder"}, n=n, repeats=1))
            v.append(_per_step(fmi2, VISCO, n=n, repeats=1))
            cv.append(_per_step(fmi2, {"shape_model": "cylinder", **VISCO}, n=n, repeats=1))
            q.append(_per_step(fmi2, CHARGE, n=n, repeats=1))
            cq.append(_per_step(fmi2, {"shape_model": "cylinder", **CHARGE}, n=n, repeats=1))
    return {"floor": statistics.median(f), "default": statistics.median(d), "cylinder": statistics.median(c),
            "visco": statistics.median(v), "cylinder_visco": statistics.median(cv), "charge": statistics.median(q),
            "cylinder_charge": statistics.median(cq)}


def _per_step_one(path, shape, n):
    """Per-step cost (us) of one FMU at one shape model: 200 steps to settle, then n timed."""
    kind = {v.name: v.type for v in read_model_description(str(path)).modelVariables}["shape_model"]
    choice = {"cylinder": 1, "surrogate": 3}[shape] if kind == "Enumeration" else shape  # before issue 30
    with CoSimFMU(path, {"shape_model": choice}, {"u": U_BIAS}) as f:
        for k in range(200):
            f.advance(1e-3, U_BIAS, 0.0)
        t0 = time.perf_counter()
        for k in range(n):
            f.advance(1e-3, U_BIAS + 500.0 * ((k // 100) % 2), 0.0)
        return (time.perf_counter() - t0) / n * 1e6


def compare(old_dist, new_dist, n=3000, repeats=5):
    """Per-step cost (us) of the FMUs in two folders (before and after a change, each built from its
    checkout), native and Python FMI 2.0, surrogate and cylinder, interleaved:
    ``python -m harness.perf.bench --compare OLD_DIST NEW_DIST``. {(fmu, shape): (old, new)}, medians.

    The native FMUs run in this process (each binary is its own). The Python FMUs each run in a fresh
    process: two builds of them in one process would share the first one's modules (``tubular_dea``:
    Python imports a module once), so both would run the same core (before issue 25 this function
    compared them in one process, and its Python rows measured one core twice)."""
    def one(path, shape):
        if "native" in path.name:
            return _per_step_one(path, shape, n)
        out = subprocess.run([sys.executable, "-m", "harness.perf.bench", "--one", str(path), shape, str(n)],
                             capture_output=True, text=True, check=True)
        return float(out.stdout.strip().splitlines()[-1])

    cases = [(fmu, shape) for fmu in ("TubularDEA_native_fmi2.fmu", "TubularDEA.fmu") for shape in ("surrogate",
                                                                                               "cylinder")]
    runs = {}
    for _ in range(repeats):
        for case in cases:
            for tag, d in (("old", old_dist), ("new", new_dist)):
                runs.setdefault(case + (tag,), []).append(one(Path(d) / case[0], case[1]))
    return {case: (statistics.median(runs[case + ("old",)]), statistics.median(runs[case + ("new",)]))
            for case in cases}


if __name__ == "__main__":
    if sys.argv[1:2] == ["--compare"]:
        for (fmu, shape), (o, nw) in compare(sys.argv[2], sys.argv[3]).items():
            print(f"{fmu:28s} {shape:10s} before {o:7.2f} us  after {nw:7.2f} us  after/before {nw / o:5.3f}")
    elif sys.argv[1:2] == ["--one"]:  # compare's Python FMU, in its own process
        print(_per_step_one(Path(sys.argv[2]), sys.argv[3], int(sys.argv[4])))
    elif sys.argv[1:2] == ["--floor-pair"]:
        print(json.dumps(floor_pair(int(sys.argv[2]))), flush=True)
