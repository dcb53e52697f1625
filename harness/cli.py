"""Command line of the harness: ``python -m harness COMMAND`` (or the console script ``tubular-dea``).

The commands are declared in :data:`COMMANDS`, one row each: name -> :class:`Command` (its help, the
function that adds its options, the function that runs it and returns the exit status). ``--verbose``
anywhere on the line shows the dependencies' warnings, hidden by default. Exit status: 0 done, 1 a check
failed (``fuzz``, ``regress``), 2 a usage or input error (a bad scene, a design point the method cannot
serve, ...).
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import warnings
from dataclasses import dataclass
from typing import Callable

from tubular_dea import ELECTRICAL_MODELS, SHAPE_MODELS

from .analysis import curves, freqresp, linearize
from .common import OUT, U_BIAS, OutputError, check_writable, json_ready
from .conformance import fuzz, hosts, regress
from .control import design
from .fmus.catalog import CHOICES, DIST, FUZZ_NAMES, build_fmus, ensure_fmus
from .fmus.runner import InitializationRefused
from .identify import run as identify_run
from .perf import bench, bench_shape, scene_bench
from .scenes import SceneError, load, run_scene
from .studies import accuracy, capacitance_study, demo, montecarlo, sweep, viscoelastic_study


@dataclass(frozen=True)
class Command:
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    handler: Callable[[argparse.Namespace], int | None]


def _none(p):
    """No options."""


def _sweep_args(p, default=None):
    p.add_argument("--scheduler", default=default,
                   help="dask scheduler address tcp://HOST:PORT, or 'serial' (this process); default: "
                        + ("serial" if default == "serial" else "a LocalCluster on this machine"))
    p.add_argument("--workers", type=int, help="LocalCluster worker processes (default: one per core)")


# -- fmus ------------------------------------------------------------------------------------------
def _fmus_args(p):
    p.add_argument("--out", help="folder for the FMUs (default: dist/ of the source tree, else ./dist)")


def _fmus(a):
    try:
        build_fmus(a.out or DIST)
    except subprocess.CalledProcessError as exc:  # the build said why on stderr
        return exc.returncode or 1


# -- analyses --------------------------------------------------------------------------------------
def _curves_args(p):
    p.add_argument("--preset", default="table3", choices=["table1", "table3"])
    p.add_argument("--quick", action="store_true", help="fewer points")


def _curves(a):
    curves.run(a.preset, quick=a.quick)


def _linearize_args(p):
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--shape-model", default="cylinder", choices=SHAPE_MODELS)
    p.add_argument("--fmu", choices=CHOICES, help="the FMUs to linearize (default: native where they have the "
                   "shape model)")
    _circuit_args(p)


def _circuit_args(p):
    p.add_argument("--electrical-model", choices=ELECTRICAL_MODELS, help="rc (eq 31, the default), ideal, or "
                   "charge (the membrane's charge through R_series: the plant over every state)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="an FMU start value (repeatable), e.g. R_series=3e8, R_leak=1e12 or R_leak=none")


def _linearize(a):
    try:
        params = design.parse_assignments(a.param)
    except ValueError as exc:
        print(f"linearize error: {exc}")
        return 2
    if params and (a.electrical_model or "rc") == "rc":
        print("linearize error: --param needs --electrical-model charge or ideal (eq 32's routes take Table 3)")
        return 2
    linearize.run(as_json=a.json, shape_model=a.shape_model, fmu=a.fmu, electrical_model=a.electrical_model or "rc",
                  params={k: v for k, v in params.items() if isinstance(v, float)})
    return 0


def _freqresp_args(p):
    p.add_argument("--quick", action="store_true")


def _freqresp(a):
    freqresp.run(quick=a.quick)


# -- scenes ----------------------------------------------------------------------------------------
def _scene_args(p):
    p.add_argument("file", help="a scene file (TOML), or a shipped scene's name (e.g. paper_step, open_step_2kV)")
    p.add_argument("--fmu", choices=CHOICES, help="override the scene's FMU (default: native where it has the "
                   "shape model)")
    p.add_argument("--duration", type=float, help="override the scene's duration (s)")
    p.add_argument("--json", action="store_true", help="print the runs' summaries as one JSON list (NaN as null)")
    p.add_argument("--no-signals", action="store_true", help="write no signal CSVs (default: out/scenes/)")


def _scene(a):
    try:
        scene = load(a.file)
        if a.duration is not None:
            if not (math.isfinite(a.duration) and a.duration > 0.0):
                raise SceneError(f"--duration must be finite and > 0 s, got {a.duration!r}")
            scene = scene.with_changes(duration=a.duration)
        if a.fmu:
            scene = scene.with_changes(fmu="native" if a.fmu == "native" else "fmi2")
    except SceneError as exc:
        print(f"scene error: {exc}", file=sys.stderr)
        return 2
    out = None if a.no_signals else OUT / "scenes"
    try:  # before the work: not a traceback after the whole run
        if out is not None:
            check_writable(out, "the signals' folder")
    except OutputError as exc:
        print(f"scene error: {exc} (--no-signals writes none)", file=sys.stderr)
        return 2
    ensure_fmus(quiet=a.json)
    try:
        summaries = run_scene(scene, out=out)
    except SceneError as exc:
        print(f"scene error: {exc}", file=sys.stderr)
        return 2
    except InitializationRefused as exc:  # the FMU refused the scene's plant or initial input
        print(f"scene error: the FMU refused the scene's parameters or initial input: {exc.reason}",
              file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps(json_ready(list(summaries)), allow_nan=False))
        return 0
    for s in summaries:
        print({k: v for k, v in s.items() if k != "messages"})
        for m in s.get("messages", []):
            print("   FMU:", m)
    return 0


def _scene_bench_args(p):
    p.add_argument("--quick", action="store_true")
    _sweep_args(p, default="serial")


def _scene_bench(a):
    ensure_fmus()
    scene_bench.print_bench(scene_bench.bench(quick=a.quick, scheduler=a.scheduler, workers=a.workers))


# -- performance -----------------------------------------------------------------------------------
def _bench_shape_args(p):
    p.add_argument("--repeat", type=int, default=50)
    p.add_argument("--json", action="store_true")


def _bench_shape(a):
    bench_shape.run(a.repeat, as_json=a.json)


def _bench_args(p):
    p.add_argument("--json", action="store_true")
    p.add_argument("--quick", action="store_true")
    p.add_argument("--fmu", choices=CHOICES, help="measure only that FMU's keys (default: both)")


def _bench(a):
    bench.run(as_json=a.json, quick=a.quick, fmu=a.fmu)


# -- studies ---------------------------------------------------------------------------------------
def _accuracy_args(p):
    p.add_argument("--quick", action="store_true", help="reduced sweep (under two minutes)")
    _sweep_args(p)


def _accuracy(a):
    accuracy.run(quick=a.quick, scheduler=a.scheduler, workers=a.workers)


def _montecarlo_args(p):
    p.add_argument("--samples", type=int, help="parameter sets (default: harness/studies/montecarlo.toml)")
    p.add_argument("--seed", type=int, help="random seed (default: harness/studies/montecarlo.toml)")
    p.add_argument("--quick", action="store_true", help="8 samples, 2 s step and 10 s sine loops")
    p.add_argument("--config", help="settings file (default harness/studies/montecarlo.toml)")
    p.add_argument("--params", metavar="FILE.toml", help="the nominal plant from a parameter file (harness "
                   "identify --out; default Table 3)")
    _sweep_args(p)


def _montecarlo(a):
    try:
        _, summary = montecarlo.run(a.samples, a.seed, a.scheduler, a.workers, a.quick,
                                    config=a.config or montecarlo.CONFIG, params_file=a.params)
    except (sweep.SweepError, ValueError) as exc:
        print(f"montecarlo: {exc}", file=sys.stderr)
        return 2
    montecarlo.print_summary(summary)
    return 0


def _demo_args(p):
    p.add_argument("--quick", action="store_true", help="60 s instead of 300 s for the 0.003 Hz sine")
    p.add_argument("--fmu", choices=CHOICES, default="native",
                   help="the FMU of the loops: native where it has the shape model (default), or the Python FMI 2.0")


def _demo(a):
    demo.run(quick=a.quick, fmu=a.fmu)


def _viscoelastic_args(p):
    p.add_argument("--quick", action="store_true", help="the 300 s loops shortened to 60 s")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _viscoelastic(a):
    ensure_fmus(quiet=a.json)
    viscoelastic_study.run(quick=a.quick, as_json=a.json)


def _capacitance_args(p):
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _capacitance(a):
    capacitance_study.run(as_json=a.json)


# -- control design --------------------------------------------------------------------------------
def _design_args(p):
    p.add_argument("--fmu", help="native (default where it has the shape model), python, or an FMU's path")
    p.add_argument("--voltage", type=float, default=U_BIAS, help="operating point u (V)")
    p.add_argument("--shape-model", choices=SHAPE_MODELS, help="default: the parameter file's, else cylinder")
    p.add_argument("--material", help="a viscoelastic material's preset (vhb4910: Wang et al. 2016): the plant "
                   "over every state, its Maxwell branches' too")
    p.add_argument("--params", metavar="FILE.toml", help="the FMU's start values from a parameter file "
                   "(harness identify --out)")
    _circuit_args(p)
    p.add_argument("--json", action="store_true")


def _design(a):
    if a.fmu in (None, "native", "python"):  # the catalog's FMUs; an FMU's path needs no build
        ensure_fmus(quiet=a.json)
    return design.run(a.fmu, a.voltage, a.shape_model, as_json=a.json, material=a.material, params_file=a.params,
                      electrical_model=a.electrical_model, assignments=a.param)


# -- identification --------------------------------------------------------------------------------
def _identify_args(p):
    p.add_argument("files", nargs="+", metavar="DATA.csv", help="records, SI units: time (time, u, x1 or dx, F_ext "
                   "optional), frequency (frequency, gain, phase; with --bias) or static (no time or frequency "
                   "column: u, x1 or strain, sigma, the row's uncertainty; F_ext, R, H, L, m optional); "
                   "comma- or semicolon-separated")
    p.add_argument("--geometry", help="table1, table3 (the preset's R, H, L and mu as start) or R,H,L in m "
                   "(default: Table 3)")
    p.add_argument("--mass", type=float, help="moving mass m (kg)")
    p.add_argument("--shape-model", default="surrogate", choices=SHAPE_MODELS)
    p.add_argument("--material", help="a viscoelastic preset to start from (vhb4910)")
    p.add_argument("--fit", default="mu,c,tau", help="the parameters to fit, NAME,... (default mu,c,tau)")
    p.add_argument("--fix", action="append", default=[], metavar="NAME=VALUE", help="a held value (repeatable)")
    p.add_argument("--start", action="append", default=[], metavar="NAME=VALUE",
                   help="a fitted parameter's start value (repeatable)")
    p.add_argument("--bias", type=float, help="bias voltage of the frequency records (V)")
    p.add_argument("--out", help="write the fitted parameters to FILE.toml")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--no-plots", action="store_true", help="draw no plots (default: out/identify/)")


def _identify(a):
    return identify_run(a.files, a.fit, a.fix, a.start, a.geometry, a.mass, a.shape_model, a.material, a.bias,
                        a.out, as_json=a.json, plots=not a.no_plots, argv=sys.argv[1:],
                        before_fit=lambda: ensure_fmus(quiet=a.json))


# -- conformance -----------------------------------------------------------------------------------
def _hosts_args(p):
    p.add_argument("--runs", type=int, default=50, help="runs per host and FMU")
    p.add_argument("--json", action="store_true")


def _hosts(a):
    ensure_fmus()
    hosts.run(runs=a.runs, as_json=a.json)


def _fuzz_args(p):
    p.add_argument("--minutes", type=float, default=5.0)
    p.add_argument("--fmu", action="append", choices=list(FUZZ_NAMES),
                   help="the FMUs to fuzz (repeatable; default: all four)")


def _fuzz(a):
    ensure_fmus()
    totals = fuzz.run(minutes=a.minutes, kinds=a.fmu)
    return 1 if any(k[0] == "PROBLEM" for t in totals.values() for k in t) else 0


def _regress_args(p):
    p.add_argument("--bitwise", action="store_true", help="compare to the bit with out/regress/trajectories.json "
                   "(written by the first call or --write): before and after a refactoring, on one machine")
    p.add_argument("--write", action="store_true", help="with --bitwise: record this machine's trajectories anew")
    p.add_argument("--write-reference", action="store_true",
                   help="rewrite tests/data/trajectories.json (a deliberate change of the numerics)")


def _regress(a):
    if a.write and not a.bitwise:
        print("regress: --write goes with --bitwise (--write-reference rewrites tests/data)", file=sys.stderr)
        return 2
    return regress.run(bitwise=a.bitwise, write=a.write, write_reference=a.write_reference)


#: Every command: name -> Command(help, add_arguments, handler), in the order ``--help`` lists them.
COMMANDS = {
    "fmus": Command("build and validate the four FMUs (the surrogate's table built or cached)", _fmus_args, _fmus),
    "curves": Command("quasi-static curves (Figs 2-3) and pull-in against load", _curves_args, _curves),
    "bench-shape": Command("timing of the shape solver (printed figures)", _bench_shape_args, _bench_shape),
    "linearize": Command("linearize the FMU (model exchange and co-simulation) against eq 34", _linearize_args,
                         _linearize),
    "freqresp": Command("sine sweep through the co-simulation FMU, Bode plot", _freqresp_args, _freqresp),
    "scene": Command("run a scene file (TOML)", _scene_args, _scene),
    "scene-bench": Command("wall time per simulated second of each shipped scene and effect", _scene_bench_args,
                           _scene_bench),
    "bench": Command("performance: cost per step against an empty FMU, start-up, real-time factor", _bench_args,
                     _bench),
    "accuracy": Command("work-precision study: error against wall time per simulated second", _accuracy_args,
                        _accuracy),
    "montecarlo": Command("robustness of the demo's controllers over the parameters' spread", _montecarlo_args,
                          _montecarlo),
    "hosts": Command("each FMU in every host (fmpy, libcosim, ecos), a fresh process per run", _hosts_args, _hosts),
    "identify": Command("fit the model's parameters to measured records (time or frequency responses, static "
                        "strains)",
                        _identify_args, _identify),
    "design": Command("linearize an FMU at a voltage and design the H-infinity controller", _design_args, _design),
    "fuzz": Command("stateful fuzzer of the FMI call sequence, each example in its own process", _fuzz_args, _fuzz),
    "regress": Command("replay the stored co-simulation trajectories: at the precision of each path against "
                       "tests/data, or --bitwise against a file of this machine's under out/regress/", _regress_args,
                       _regress),
    "viscoelastic": Command("VHB 4910 against the paper's two moduli: Table 1 creep, Table 3 frequency response, "
                            "section 5's loops on the viscoelastic plant", _viscoelastic_args, _viscoelastic),
    "capacitance": Command("the membrane's capacitance against stretch for both tubes, and its sensitivity at rest",
                           _capacitance_args, _capacitance),
    "demo": Command("the main job: build the FMUs and run the experiments", _demo_args, _demo),
}


def parser():
    ap = argparse.ArgumentParser(prog="tubular-dea (or python -m harness)",
                                 description="Command line of the harness: ``python -m harness COMMAND``.",
                                 epilog="--verbose (anywhere): show the dependencies' warnings, hidden by default")
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name, command in COMMANDS.items():
        command.add_arguments(sub.add_parser(name, help=command.help))
    return ap


def main(argv=None):
    """Run one command line; returns its exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    verbose = "--verbose" in argv  # anywhere on the line: the dependencies' warnings are shown
    args = parser().parse_args([a for a in argv if a != "--verbose"])
    if not verbose:
        warnings.simplefilter("ignore")  # python-control's and scipy's notes would flood the tables
    return COMMANDS[args.cmd].handler(args) or 0


def run():
    """The console script ``tubular-dea`` (the same commands as ``python -m harness``)."""
    sys.exit(main() or 0)
