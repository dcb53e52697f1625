"""Installed, it is a tool (issue 30, item 7): ``pip install .`` carries the harness, the FMUs' sources and
their build, and ``python -m harness fmus --out DIR`` (the console script ``tubular-dea fmus``) builds
valid FMUs outside the source tree. Before, the wheel held ``tubular_dea`` only."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The project pip-installed (--target, no dependencies) into a folder of its own, once for the module."""
    site = tmp_path_factory.mktemp("site")
    p = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(ROOT)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    return site


def test_the_installed_project_builds_the_fmus_outside_the_source_tree(built_fmus, site, tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    assert (site / "bin" / "tubular-dea").exists()  # the console script
    # the installed copies only: the source tree is not on the path, the caches are the session's (no rebuild)
    env = {**os.environ, "PYTHONPATH": str(site), "TUBULAR_DEA_CACHE": str(ROOT / "build")}
    p = subprocess.run([sys.executable, "-m", "harness", "fmus", "--out", "fmus"], cwd=work, env=env,
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-2000:]
    names = sorted(f.name for f in (work / "fmus").iterdir())
    assert names == sorted(f.name for f in built_fmus[0].parent.glob("TubularDEA*.fmu") if "floor" not in f.name)
    assert p.stdout.count(": valid") == 4, p.stdout
    probe = ("import json, tubular_dea_build.fmus as fmu_build, harness; from fmpy import simulate_fmu; "
             "r = simulate_fmu('fmus/TubularDEA_fmi3.fmu', stop_time=0.1, start_values={'u': 2000.0}, output=['x1']); "
             "print(json.dumps([fmu_build.__file__, harness.__file__, float(r['x1'][-1])]))")
    p = subprocess.run([sys.executable, "-c", probe], cwd=work, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    build_module, harness_module, x1 = json.loads(p.stdout.strip().splitlines()[-1])
    assert build_module.startswith(str(site)) and harness_module.startswith(str(site))
    from harness.fmus.core import core_model

    assert x1 == pytest.approx(core_model("surrogate").equilibrium(2000.0), abs=1e-12)  # at rest


def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_sweep_runs_on_workers_that_have_the_project_installed_and_no_checkout(built_fmus, site, tmp_path):
    # issue 25, item 5: the README's cluster how-to, as a new user runs it. Before, the workers could not
    # import harness ("Scheduler and Client have different environments"): only tubular_dea was installed.
    work = tmp_path / "work"
    work.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site), "TUBULAR_DEA_DIST": str(built_fmus[0].parent),
           "TUBULAR_DEA_CACHE": str(ROOT / "build")}
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", str(port), "--dashboard-address", ":0"], cwd=work, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                       "--nworkers", "1", "--no-dashboard"], cwd=work, env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        probe = ("import sys, json; from distributed import Client; c = Client(sys.argv[1], timeout=60); "
                 "c.wait_for_workers(1, timeout=60); "
                 "print(json.dumps(c.submit(lambda: __import__('harness').__file__, pure=False).result()))")
        p = subprocess.run([sys.executable, "-c", probe, address], cwd=work, env=env, capture_output=True, text=True,
                           timeout=180)
        assert p.returncode == 0, p.stderr[-2000:]
        assert json.loads(p.stdout.strip().splitlines()[-1]).startswith(str(site))  # the installed copy
        p = subprocess.run([sys.executable, "-m", "harness", "montecarlo", "--quick", "--samples", "2", "--scheduler",
                            address], cwd=work, env=env, capture_output=True, text=True, timeout=900)
        assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
        assert "error" not in p.stdout.lower() and "2 samples" in p.stdout, p.stdout[-2000:]
    finally:
        for proc in procs[::-1]:
            proc.terminate()
            proc.wait(timeout=30)


def test_fmus_into_a_folder_that_cannot_be_made_is_one_clear_message(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    p = subprocess.run([sys.executable, "-m", "harness", "fmus", "--out", str(blocker / "dist")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode != 0 and "cannot write the FMUs to" in p.stderr and "Traceback" not in p.stderr
