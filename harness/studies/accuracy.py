"""What accuracy costs in time: a work-precision study of the FMU (issue 7).

    python -m harness accuracy [--quick] [--scheduler ADDR|serial] [--workers K]

Scenes (each through the FMUs, x1 sampled at 1 ms where the step allows):

* ``step`` -- open loop, u: 0 -> 2 kV at t = 0.1 s (0.02 s with --quick);
* ``closed 1 Hz`` -- the 1 Hz sine tracking of section 5 with the ``PI spec FMU``
  controller (no noise, so that runs differ only by the model's numerics);
* ``large`` -- open loop, u = 6 kV + 5 kV sin(2 pi 0.5 t): large stretch, where the shape matters.

Durations 1 s (0.1 s with --quick). Reference: the exact shape model with the shape solver at rtol 1e-12 and the
co-simulation at cs_tolerance 1e-12, 1 ms steps; its convergence is shown by
the same run at rtol 1e-11 / cs_tolerance 1e-11 (the "reference check" row).

Knobs swept: shape model (cylinder, uniaxial, surrogate at 12, 24, 40 points
per axis, exact at rtol 1e-6 ... 1e-10), cs_tolerance (1e-4 ... 1e-10), the
communication step (1e-4 ... 1e-1 s, open loop only: the closed loop's
sample time is part of the controller), and model exchange with fmpy's CVode
at several tolerances (open loop). Errors are against the reference on the
common samples: the maximum, the RMS and the final value of |x1 - x1_ref|;
the cost is the wall time per simulated second (median of repeated runs in
one process). The runs are cases of :func:`harness.studies.sweep.run` (a LocalCluster
by default, one worker per core). Writes out/accuracy/points.csv and one
log-log plot per scene with the Pareto front marked.
"""
from __future__ import annotations

import functools
import math
import statistics
import time

import numpy as np
from fmpy import simulate_fmu

from ..common import OUT, U_BIAS, pyplot, safe_name, write_csv
from ..control.demo_controllers import design
from ..fmus.catalog import FMU_PATHS, ensure_fmus
from ..fmus.runner import CoSimFMU
from ..loops.closed_loop import Experiment, run as close_loop
from . import sweep

REF = dict(shape_model="exact", shape_rtol=1e-12, cs_tolerance=1e-12)
REF_CHECK = dict(shape_model="exact", shape_rtol=1e-11, cs_tolerance=1e-11)


def scenes(quick):
    d = 0.1 if quick else 1.0
    t_step = 0.02 if quick else 0.1
    return {
        "step": dict(kind="open", duration=d, u=lambda t: U_BIAS if t >= t_step else 0.0),
        "closed 1 Hz": dict(kind="closed", duration=d),
        "large": dict(kind="open", duration=d, u=lambda t: 6000.0 + 5000.0 * math.sin(math.pi * t)),
    }


def settings(quick):
    out = [("reference check", dict(REF_CHECK), 1e-3, "cs")]
    for sm in ("cylinder", "uniaxial"):
        out.append((sm, dict(shape_model=sm), 1e-3, "cs"))
    out.append(("surrogate", dict(shape_model="surrogate"), 1e-3, "cs"))
    for r in ((1e-6,) if quick else (1e-6, 1e-8, 1e-10)):
        out.append((f"exact rtol {r:g}", dict(shape_model="exact", shape_rtol=r), 1e-3, "cs"))
    for tol in ((1e-4, 1e-8) if quick else (1e-4, 1e-6, 1e-8, 1e-10)):
        out.append((f"surrogate cs_tol {tol:g}", dict(shape_model="surrogate", cs_tolerance=tol), 1e-3, "cs"))
    for h in ((1e-2, 1e-1) if quick else (1e-4, 1e-3, 1e-2, 1e-1)):
        out.append((f"surrogate step {h:g}", dict(shape_model="surrogate"), h, "cs"))
    for tol in ((1e-6,) if quick else (1e-4, 1e-6, 1e-8)):
        out.append((f"ME CVode rtol {tol:g} (cylinder)", dict(shape_model="cylinder", me_rtol=tol), 1e-3, "me"))
    return out


def _run_cs(scene, params, h, fmi2):
    n = int(round(scene["duration"] / h))
    every = max(1, int(round(1e-3 / h)))
    if scene["kind"] == "open":
        u = scene["u"]
        xs = []
        with CoSimFMU(fmi2, params, {"u": u(0.0)}) as f:
            t0 = time.perf_counter()
            for k in range(n):
                if k % every == 0 or h > 1e-3:
                    xs.append(f.get("x1"))
                f.set(u=u(k * h))
                f.step(h)
            xs.append(f.get("x1"))
            wall = time.perf_counter() - t0
        t = np.arange(len(xs)) * max(h, 1e-3)
        return t, np.array(xs), wall
    make, info = _design()  # the same controller for every setting
    exp = Experiment("closed 1 Hz", "sine", scene["duration"], 1e-4, 1.0, noise_std=0.0)
    with CoSimFMU(fmi2, params, {"u": U_BIAS}) as f:
        t0 = time.perf_counter()
        res = close_loop(f, make("fast")["PI spec FMU"], exp, info["x_op_m"], U_BIAS)
        wall = time.perf_counter() - t0
    return res.t, res.y, wall


@functools.lru_cache(maxsize=1)
def _design():
    """The closed-loop scene's controller, designed once (2.5 s each time: it is the same for every setting)."""
    return design("cylinder")


def _run_me(scene, params, fmi3):
    if scene["kind"] != "open":
        return None
    d = scene["duration"]
    ts = np.arange(0.0, d + 1e-12, 1e-3)
    sig = np.array([(t, scene["u"](t), 0.0) for t in ts], dtype=[("time", float), ("u", float), ("F_ext", float)])
    p = {k: v for k, v in params.items() if k != "me_rtol"}
    t0 = time.perf_counter()
    res = simulate_fmu(str(fmi3), fmi_type="ModelExchange", solver="CVode", stop_time=d, output_interval=1e-3,
                       relative_tolerance=params["me_rtol"], input=sig, start_values={**p, "u": sig["u"][0]},
                       output=["x1"])
    wall = time.perf_counter() - t0
    return res["time"], res["x1"], wall


def evaluate(job, fmus):
    """One (scene, setting), a sweep task: (scene, setting, t, x1, median wall per simulated second)."""
    scene_name, setting_name, params, h, mode, quick, repeats = job
    scene = scenes(quick)[scene_name]
    walls = []
    for _ in range(repeats):
        out = _run_me(scene, params, fmus["fmi3"]) if mode == "me" else _run_cs(scene, params, h, fmus["fmi2"])
        if out is None:
            return None
        t, x, wall = out
        walls.append(wall)
    return scene_name, setting_name, h, t, x, statistics.median(walls) / scene["duration"]


def errors(t, x, t_ref, x_ref):
    xr = np.interp(t, t_ref, x_ref)
    e = np.abs(x - xr)
    return float(e.max()), float(np.sqrt(np.mean(e * e))), float(e[-1])


def pareto(points):
    """Indices of the points not dominated in (cost, error)."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def run(quick=False, scheduler=None, workers=None, out=OUT / "accuracy"):
    ensure_fmus()
    out.mkdir(parents=True, exist_ok=True)
    names = list(scenes(quick))
    ref_jobs = [(s, "reference", dict(REF), 1e-3, "cs", quick, 1) for s in names]
    jobs_list = [(s, name, params, h, mode, quick, 1 if "exact" in name or mode == "me" else 3)
                 for s in names for name, params, h, mode in settings(quick)
                 if not (scenes(quick)[s]["kind"] == "closed" and (mode == "me" or h != 1e-3))]
    results = {}
    fmus = {"fmi2": FMU_PATHS["fmi2"], "fmi3": FMU_PATHS["fmi3"]}
    for r in sweep.run(evaluate, ref_jobs + jobs_list, scheduler=scheduler, files=fmus, desc="accuracy sweep",
                       workers=workers):
        if r is not None:
            results[(r[0], r[1])] = r
    rows = []
    for s in names:
        _, _, _, t_ref, x_ref, cost_ref = results[(s, "reference")]
        rows.append((s, "reference", 0.0, 0.0, 0.0, cost_ref))
        for (sc, name), (_, _, h, t, x, cost) in results.items():
            if sc != s or name == "reference":
                continue
            rows.append((s, name, *errors(t, x, t_ref, x_ref), cost))
    write_csv(out / "points.csv", ["scene", "setting", "error_max_m", "error_rms_m", "error_final_m",
                                   "seconds_per_simulated_second"], rows)
    plt = pyplot()
    for s in names:
        pts = [(r[5], max(r[2], 1e-16), r[1]) for r in rows if r[0] == s and r[1] != "reference"]
        front = set(pareto(pts))
        fig, ax = plt.subplots(figsize=(7, 5))
        for i, (c, e, name) in enumerate(pts):
            ax.loglog(c, e, "o", color="C3" if i in front else "C0")
            ax.annotate(name, (c, e), fontsize=6, xytext=(3, 2), textcoords="offset points")
        fr = sorted(pts[i] for i in front)
        ax.loglog([p[0] for p in fr], [p[1] for p in fr], "C3-", lw=1, label="Pareto front")
        ax.set(xlabel="wall seconds per simulated second", ylabel="max |x1 - x1_ref| (m)",
               title=f"work-precision: {s}")
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / f"work_precision_{safe_name(s)}.png", dpi=120)
        plt.close(fig)
    for r in rows:
        print(f"{r[0]:12s} {r[1]:34s} max {r[2]:9.2e} m  rms {r[3]:9.2e} m  final {r[4]:9.2e} m  "
              f"{r[5]:9.4f} s/s")
    print(f"points in {out / 'points.csv'}")
    return rows
