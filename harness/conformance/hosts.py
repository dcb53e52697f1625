"""The FMUs in real hosts: each FMU N times, a fresh process per run, in every host it can run in.

``python -m harness hosts [--runs N]`` prints the table host x FMU -> runs,
agrees, exits cleanly (counts) and writes it to ``out/hosts.json``. The hosts:
fmpy (FMI 2 CS and ME, FMI 3 CS and ME), libcosim through libcosimpy (FMI 2)
and ecos, the native co-simulation library ecospy wraps (FMI 2 and FMI 3).
Every run selects a shape model that is not the default, ``shape_model =
"cylinder"`` (a String, the same spelling in all four FMUs and every host:
fmpy's start values, libcosim's string initial value, an ecos parameter
set), and lasts 0.2 s at 1 ms steps: in fmpy a 2 kV step at 10 ms from rest,
in libcosim and ecos a hold at 2 kV (its start value: they set no input
later). "agrees" compares the last x1 with the physics core's cylinder run in
this process (co-simulation: 1e-12 m; model exchange under CVode: 1e-7 m), so
a host that ignored the shape model (the surrogate's x1 is 0.5 mm away) would
not agree. "clean" is exit status 0 with no crash, abort or hang.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from tubular_dea.stepping import Plant

from ..common import OUT, U_BIAS
from ..fmus.catalog import BY_VERSION, FMU_PATHS, ROOT
from ..fmus.core import core_model
from .host_run import HOSTS, SHAPE, STEP, STEP_AT, STOP  # noqa: F401 -- the runs' settings, shared with the child

TIMEOUT_S = 180.0
#: (implementation, FMI version) -> FMU (the catalog's BY_VERSION)
FMUS = {key: FMU_PATHS[kind] for key, kind in BY_VERSION.items()}
#: What each FMU offers: the pythonfmu FMI 2 FMU has no model exchange.
NOT_PROVIDED = {("python", "fmpy FMI 2 ME")}


def _drive(t):
    """u(t) of the fmpy runs: 0 V, then a 2 kV step at STEP_AT."""
    return U_BIAS if t >= STEP_AT - 1e-12 else 0.0


def reference():
    """x1 at STOP from the physics core's cylinder, by scenario: the fmpy step, the 2 kV hold (libcosim, ecos)."""
    model = core_model(SHAPE)
    out = {}
    for name, u0, drive in (("step", 0.0, _drive), ("hold", U_BIAS, lambda t: U_BIAS)):
        plant = Plant(model, model.equilibrium(u0), 0.0, u0)  # the FMUs' init_equilibrium at the start value of u
        for k in range(round(STOP / STEP)):
            plant.step(STEP, u=drive(k * STEP))
        out[name] = plant.x1
    return out


def _python_in_native_host_env(kind):
    """A native host's environment: nothing for the native FMUs; libpython and this venv for the Python ones."""
    env = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp")}
    if kind == "python":
        libdir = Path(sysconfig.get_config_var("LIBDIR"))
        env["LD_PRELOAD"] = str(libdir / sysconfig.get_config_var("LDLIBRARY"))
        env["PYTHONHOME"] = sys.base_prefix
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p.endswith("site-packages"))
    return env


def one_run(host, kind):
    """(exit status or 'timeout', x1 or None, stderr's tail) of one run in a fresh process."""
    fmu = FMUS[(kind, HOSTS[host][0])]
    try:
        p = subprocess.run([sys.executable, "-m", "harness.conformance.host_run", host, str(fmu)], cwd=ROOT, capture_output=True,
                           text=True, timeout=TIMEOUT_S)
        rc, err = p.returncode, p.stderr
        line = next((ln for ln in p.stdout.splitlines() if ln.startswith('{"x1"')), None)
        x1 = json.loads(line)["x1"] if line else None
    except subprocess.TimeoutExpired:
        return "timeout", None, ""
    return rc, x1, err[-400:]


def _ecos_runs():
    """ecospy's native library loads (it needs Debian's libtbb12: ``make native-hosts`` installs it)."""
    try:
        return subprocess.run([sys.executable, "-c", "import ecospy.lib"], capture_output=True,
                              timeout=60).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def available_hosts():
    hosts = [h for h in HOSTS if HOSTS[h][1] != "ecos" or _ecos_runs()]
    try:
        import libcosimpy  # noqa: F401 -- optional (the test extra): is it there?
    except ImportError:
        hosts = [h for h in hosts if HOSTS[h][1] != "libcosim"]
    return hosts


def table(runs=50, kinds=("native", "python"), hosts=None, jobs=2):
    """{host: {kind: {runs, ran, agrees, clean, exit_codes, last_error}}} over fresh processes."""
    ref = reference()
    hosts = hosts or available_hosts()
    cells = [(h, k) for h in hosts for k in kinds if (k, h) not in NOT_PROVIDED]
    with ThreadPoolExecutor(jobs) as pool:
        futures = {(h, k): [pool.submit(one_run, h, k) for _ in range(runs)] for h, k in cells}
        out = {}
        for (h, k), fs in futures.items():
            results = [f.result() for f in fs]
            want, tol = ref[HOSTS[h][2]], HOSTS[h][3]
            codes = Counter(str(rc) for rc, _, _ in results)
            bad = [err for rc, _, err in results if rc != 0]
            out.setdefault(h, {})[k] = {
                "runs": runs, "ran": sum(x1 is not None for _, x1, _ in results),
                "agrees": sum(x1 is not None and abs(x1 - want) <= tol for _, x1, _ in results),
                "clean": codes.get("0", 0), "exit_codes": dict(codes), "last_error": bad[-1] if bad else ""}
    return out


def run(runs=50, as_json=False):
    result = table(runs)
    OUT.mkdir(exist_ok=True)
    (OUT / "hosts.json").write_text(json.dumps(result, indent=2))
    if as_json:
        print(json.dumps(result))
        return result
    print(f"{'host':<16} {'FMU':<7} {'runs':>5} {'ran':>5} {'agrees':>7} {'clean':>6}  exit codes")
    for h, by_kind in result.items():
        for k, r in by_kind.items():
            print(f"{h:<16} {k:<7} {r['runs']:>5} {r['ran']:>5} {r['agrees']:>7} {r['clean']:>6}  {r['exit_codes']}")
    print(f"written: {OUT / 'hosts.json'}")
    return result
