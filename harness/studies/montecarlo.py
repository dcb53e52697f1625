"""Monte Carlo robustness: the demo's controllers against the spread of a real tube's parameters.

    python -m harness montecarlo [--samples N] [--seed S] [--scheduler ADDR] [--workers K] [--quick]

Each sample draws mu, eps, H, m, c and tau, each times 1 + spread U(-1, 1)
(default +-10 %, ``harness/montecarlo.toml``), and runs every demo controller
(designed once, on the nominal cylinder linearization, as in the demo) on
the paper's step and 0.003 Hz sine loops through the native FMU (surrogate
shape) with those parameters: sensor noise of the paper, seeded per sample,
the reference about the sample's own rest position at the 2 kV bias.

Section 4.2's small-gain test, per sample and controller: with G0 the
nominal plant's linearization (eq 33, the same shape model) and
dG = G_sample - G0 the sample's own additive deviation, ||M dG||inf < 1
(M = K/(1 + K G0)) guarantees a stable loop; the sample is inside the
paper's uncertainty set when |dG| <= |dG_b| at every frequency (dG_b of
section 4.2). ``summary.json`` says whether every sample the bound covers
was stable in the nonlinear simulation.

Writes out/montecarlo/results.csv (a row per sample, controller and
experiment), summary.json and box plots; runs on :mod:`harness.studies.sweep`
(LocalCluster by default, ``--scheduler serial`` in this process).
"""
from __future__ import annotations

import json
import math
import tomllib
import warnings
from dataclasses import replace, fields
from functools import lru_cache
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException
from scipy.linalg import LinAlgWarning

from tubular_dea import TABLE3, Linearization
from tubular_dea.errors import DomainError

from ..analysis.plants import plant_from_linearization
from ..common import OUT, U_BIAS, pyplot, write_csv
from ..control import controllers as C
from ..control.demo_controllers import CONTROLLER_NAMES, design
from ..fmus.catalog import FMU_PATHS, ensure_fmus
from ..fmus.core import core_model
from ..fmus.parameters import read_parameter_file
from ..fmus.runner import CoSimFMU
from ..loops.closed_loop import run as close_loop
from ..scenes import SCENES_DIR, load
from . import sweep

CONFIG = Path(__file__).with_name("montecarlo.toml")
PARAMS = ("mu", "eps", "H", "m", "c", "tau")
#: A row's status: "ok" (the loop ran and stayed stable), "unstable" (the plant: the loop diverged, the FMU
#: discarded a step or refused the sample's parameters) or "error" (the harness failed: the message says
#: with what exception; such a row counts neither as stable nor as unstable).
COLUMNS = ("sample",) + PARAMS + ("controller", "experiment", "status", "rms_error_m", "rms_effort_V", "stable",
                                   "small_gain", "covered_by_bound", "message")
OMEGA = np.logspace(-3, 4, 1500)  # rad/s, for the H-infinity norms


def load_config(path=CONFIG):
    """The Monte Carlo settings: spreads (fractions), sample count, seed, loop durations."""
    cfg = tomllib.loads(Path(path).read_text())
    spread = cfg.get("spread", {})
    unknown = set(spread) - set(PARAMS)
    if unknown:
        raise ValueError(f"{path}: unknown parameter(s) in [spread]: {sorted(unknown)}; allowed {list(PARAMS)}")
    for k, v in spread.items():
        if not (isinstance(v, (int, float)) and 0.0 <= v < 1.0):
            raise ValueError(f"{path}: spread.{k} must be a fraction in [0, 1), got {v!r}")
    return cfg


def draw(samples, seed, spread, nominal):
    """The parameter sets: nominal * (1 + spread U(-1, 1)), one generator for all, in PARAMS order."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1.0, 1.0, size=(samples, len(PARAMS)))
    return [{k: float(nominal[k] * (1.0 + spread.get(k, 0.0) * u[i, j])) for j, k in enumerate(PARAMS)}
            for i in range(samples)]


@lru_cache(maxsize=1)
def _controllers():
    """The demo's controllers (discrete factories) and their continuous forms, per speed."""
    make, info = design("cylinder")
    _, K_red, _, _ = C.hinf_mixsyn(plant_from_linearization(_lin(info["linearization"])))
    pi_spec = C.PIDGains(**info["pi_spec"])
    continuous = {}
    for speed in ("fast", "slow"):
        continuous[speed] = {
            "PID eq40": C.pid_eq40().tf(),
            "PID eq40 x perf": C.pid_eq40().scaled(C.PID_GAIN[speed]).tf(),
            "Hinf eq44": C.paper_Kr_eq44(),
            "Hinf eq44 x perf": C.paper_Kr_eq44() * C.HINF_GAIN[speed],
            "Hinf FMU": K_red,
            "PI spec FMU": pi_spec.tf(),
        }
    return make, continuous, CONTROLLER_NAMES


def _lin(d):
    return Linearization(**d)


def experiments(cfg):
    """(name, Experiment, speed) of the two loops, durations from the settings."""
    out = []
    for name, scene, key in (("step", "paper_step.toml", "step_s"), ("sine 0.003 Hz", "paper_sine_0.003Hz.toml",
                                                                      "sine_s")):
        sc = load(SCENES_DIR / scene)
        sc = sc.with_changes(duration=float(cfg["loops"][key]))
        out.append((name, sc.experiment(), sc["control.speed"]))
    return out


def run_sample(case, paths):
    """Every controller's loops for one parameter set (a sweep task): a list of row dicts (:data:`COLUMNS`)."""
    make, _, names = _controllers()
    params, sample = case["params"], case["sample"]
    rows = []
    for exp_name, exp, speed in experiments(case["cfg"]):
        exp = replace(exp, seed=exp.seed + sample)  # the sensor's noise, its own per sample
        ctrls = make(speed)
        for cname in names:
            row = dict(sample=sample, **params, controller=cname, experiment=exp_name, status="unstable",
                       rms_error_m=math.nan, rms_effort_V=math.nan, stable=False, message="")
            log = []
            try:
                with CoSimFMU(paths["fmu"], dict(params), {"u": U_BIAS}, logger=log.append) as plant:
                    res = close_loop(plant, ctrls[cname], exp, plant.get("x1"), U_BIAS)
            except FMICallException as exc:  # the FMU refused the sample (its parameters, or a call): the plant's
                row["message"] = f"{type(exc).__name__}: {exc}" + (f" ({log[-1]})" if log else "")
            except Exception as exc:  # noqa: BLE001 -- the harness failed, not the plant: a row that says so
                row.update(status="error", message=f"error: {type(exc).__name__}: {exc}")
            else:
                m = res.metrics()
                row.update(rms_error_m=m["rms_error_m"], rms_effort_V=m["rms_effort_V"], stable=res.status == "ok",
                           status="ok" if res.status == "ok" else "unstable",
                           message="" if res.status == "ok" else f"loop {res.status} at t = {res.t[-1]:.3f} s")
            rows.append(row)
    return rows


def _freq(sys):
    return np.asarray(sys(1j * OMEGA)).ravel()


def small_gain_columns(rows, samples, nominal, cfg):
    """Section 4.2 for every row: ||M dG||inf and whether |dG| <= |dG_b| (dG_b of the paper) everywhere."""
    with warnings.catch_warnings():
        # python-control's deprecation notes (FutureWarning: connect() inside augw, when the H-infinity design
        # is first made in this process) and scipy's conditioning notes on the samples' linearizations
        for category in (FutureWarning, DeprecationWarning):
            warnings.filterwarnings("ignore", category=category, module=r"control\.")
        warnings.filterwarnings("ignore", category=LinAlgWarning)
        _small_gain_columns(rows, samples, nominal, cfg)


def _small_gain_columns(rows, samples, nominal, cfg):
    def plant(p):
        dm = core_model("surrogate", TABLE3.with_(**p))
        x = dm.equilibrium(U_BIAS)
        return _freq(plant_from_linearization(dm.jacobian(x, U_BIAS)))

    _, continuous, _ = _controllers()
    G0 = plant(nominal)
    bound = np.abs(_freq(C.paper_dG_bound()))
    speed = {name: s for name, _, s in experiments(cfg)}
    dG = {}
    for i, p in enumerate(samples):
        try:
            dG[i] = plant(p) - G0
        except DomainError:  # the physics' refusal: no equilibrium at the bias, the bound says nothing
            dG[i] = None
        except Exception as exc:  # noqa: BLE001 -- the harness failed: the sample's rows say so
            dG[i] = f"error: small gain: {type(exc).__name__}: {exc}"
    M = {}
    for r in rows:
        key = (r["controller"], speed[r["experiment"]])
        if key not in M:
            Kf = _freq(continuous[key[1]][key[0]])
            M[key] = Kf / (1.0 + Kf * G0)
        d = dG[r["sample"]]
        if isinstance(d, str):
            r["small_gain"], r["covered_by_bound"] = math.nan, False
            r.update(status="error", stable=False, message="; ".join(m for m in (r["message"], d) if m))
        elif d is None:
            r["small_gain"], r["covered_by_bound"] = math.nan, False
        else:
            r["small_gain"] = float(np.max(np.abs(M[key] * d)))
            r["covered_by_bound"] = bool(np.all(np.abs(d) <= bound))


def summarize(rows):
    """Per controller (and per experiment): samples, unstable, errors (the harness's, not the plant's), p50/p95
    RMS error over the stable runs, and the small-gain checks: runs guaranteed stable by ||M dG||inf < 1
    that were not, samples the paper's bound covers that were not."""
    out = {}
    for cname in dict.fromkeys(r["controller"] for r in rows):
        mine = [r for r in rows if r["controller"] == cname]
        entry = _stats(mine)
        entry["by_experiment"] = {e: _stats([r for r in mine if r["experiment"] == e])
                                  for e in dict.fromkeys(r["experiment"] for r in mine)}
        out[cname] = entry
    return out


def _stats(rows):
    err = np.array([r["rms_error_m"] for r in rows if r["stable"]])
    guaranteed = [r for r in rows if r["small_gain"] < 1.0]
    covered = [r for r in rows if r["covered_by_bound"]]

    def unstable(rs):
        return sum(r["status"] == "unstable" for r in rs)

    return dict(samples=len(rows), unstable=unstable(rows), errors=sum(r["status"] == "error" for r in rows),
                rms_error_m_p50=float(np.percentile(err, 50)) if len(err) else math.nan,
                rms_error_m_p95=float(np.percentile(err, 95)) if len(err) else math.nan,
                small_gain_guaranteed=len(guaranteed),
                small_gain_guaranteed_but_unstable=unstable(guaranteed),
                covered_by_bound=len(covered), covered_but_unstable=unstable(covered))


def run(samples=None, seed=None, scheduler=None, workers=None, quick=False, out=OUT / "montecarlo", config=CONFIG,
        params_file=None):
    """The whole study; returns (rows, summary). ``params_file``: the nominal plant's start values (a parameter
    file, harness identify --out): PARAMS spread about its values, its other real parameters (the geometry,
    g, the viscoelastic branches) held in every sample; default Table 3. The plant stays the surrogate."""
    cfg = load_config(config)
    fixed = {}
    if params_file is not None:
        fixed = {k: v for k, v in read_parameter_file(params_file).items() if isinstance(v, float)}
    if quick:
        cfg = {**cfg, "loops": cfg["quick_loops"], "samples": cfg.get("quick_samples", 8)}
    samples = int(cfg["samples"] if samples is None else samples)
    seed = int(cfg["seed"] if seed is None else seed)
    nominal = {k: fixed.get(k, getattr(TABLE3, k)) for k in PARAMS}
    held = {k: v for k, v in fixed.items() if k not in PARAMS}
    sets = draw(samples, seed, cfg.get("spread", {}), nominal)
    ensure_fmus(quiet=True)
    cases = [dict(sample=i, params={**held, **p}, cfg={"loops": cfg["loops"]}) for i, p in enumerate(sets)]
    per_sample = sweep.run(run_sample, cases, scheduler=scheduler, files={"fmu": FMU_PATHS["native"]},
                           desc="monte carlo", workers=workers)
    rows = [r for rs in per_sample for r in rs]
    physical = {f.name for f in fields(TABLE3)}  # the core's parameters (the numerics are the FMU's alone)
    core_held = {k: v for k, v in held.items() if k in physical}
    small_gain_columns(rows, [{**core_held, **p} for p in sets], {**core_held, **nominal}, cfg)
    summary = dict(samples=samples, seed=seed, spread=cfg.get("spread", {}), loops_s=cfg["loops"],
                   controllers=summarize(rows), errors=[r["message"] for r in rows if r["status"] == "error"][:5])
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "results.csv", COLUMNS, [[r[c] for c in COLUMNS] for r in rows])
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    _plot(rows, out)
    return rows, summary


def _plot(rows, out):
    plt = pyplot()
    exps = list(dict.fromkeys(r["experiment"] for r in rows))
    names = list(dict.fromkeys(r["controller"] for r in rows))
    fig, axes = plt.subplots(1, len(exps), figsize=(6 * len(exps), 4.5), squeeze=False)
    for ax, e in zip(axes[0], exps):
        data = [[r["rms_error_m"] * 1e6 for r in rows if r["experiment"] == e and r["controller"] == c and r["stable"]]
                for c in names]
        ax.boxplot([d if d else [math.nan] for d in data], tick_labels=names)
        ax.set_yscale("log")
        ax.set(title=f"{e}: RMS tracking error over the samples", ylabel="RMS error (um)")
        ax.tick_params(axis="x", rotation=30, labelsize=7)
    fig.tight_layout()
    fig.savefig(out / "rms_error.png", dpi=110)
    plt.close(fig)


def print_summary(summary):
    print(f"Monte Carlo: {summary['samples']} samples, seed {summary['seed']}, spread {summary['spread']}")
    print(f"{'controller':18s} {'unstable':>9s} {'p50 um':>9s} {'p95 um':>9s} {'SG<1':>6s} {'SG<1 but unstable':>18s} "
          f"{'in bound':>9s} {'in bound but unstable':>22s}")
    for c, s in summary["controllers"].items():
        print(f"{c:18s} {s['unstable']:>5d}/{s['samples']:<3d} {s['rms_error_m_p50'] * 1e6:9.3f} "
              f"{s['rms_error_m_p95'] * 1e6:9.3f} {s['small_gain_guaranteed']:6d} "
              f"{s['small_gain_guaranteed_but_unstable']:18d} {s['covered_by_bound']:9d} {s['covered_but_unstable']:22d}")
    errors = sum(s["errors"] for s in summary["controllers"].values())
    if errors:  # the harness failed on these rows, not the plant: neither stable nor unstable
        print(f"{errors} row(s) are harness errors, not the plant's (results.csv, status 'error'); first: "
              f"{summary['errors'][0]}")
