"""The FMUs in real hosts, a fresh process per run (issues 12 and 14): python -m harness hosts, 5 runs per cell."""
import pytest

from harness.conformance import hosts


@pytest.fixture(scope="module")
def host_table(built_fmus):
    return hosts.table(runs=5)


def test_the_native_fmus_run_agree_and_exit_cleanly_in_every_host(host_table):
    assert {"fmpy FMI 2 CS", "fmpy FMI 3 ME", "libcosim FMI 2"} <= set(host_table)
    if hosts._ecos_runs():
        assert {"ecos FMI 2", "ecos FMI 3"} <= set(host_table)
    for host, by_kind in host_table.items():  # each with shape_model = "cylinder" set, agreeing with the core's
        r = by_kind["native"]
        assert (r["ran"], r["agrees"], r["clean"]) == (5, 5, 5), (host, r)


def test_the_ecos_host_is_there(host_table):
    if not hosts._ecos_runs():
        pytest.skip("the ecos host (ecospy) needs Debian's libtbb12: run `make native-hosts` as root to install it")
    assert {"ecos FMI 2", "ecos FMI 3"} <= set(host_table)


def test_the_python_fmus_run_agree_and_exit_cleanly_in_every_host(host_table):
    """pythonfmu3's export library rebuilt with the project's patch, pythonfmu's keeper released at exit."""
    for host, by_kind in host_table.items():
        if "python" in by_kind:
            r = by_kind["python"]
            assert (r["ran"], r["agrees"], r["clean"]) == (5, 5, 5), (host, r)


@pytest.mark.parametrize("fmu, version, platform", [("TubularDEA.fmu", 2, "linux64"),
                                                    ("TubularDEA_fmi3.fmu", 3, "x86_64-linux")])
def test_a_host_python_without_numpy_gets_a_message_and_a_refused_instantiation(built_fmus, tmp_path, fmu,
                                                                                  version, platform):
    """A native C host (tests/hosts/c_host.c) whose Python lacks numpy: fmiInstantiate returns NULL, and the
    logged message names the missing package and the cure; no crash. numpy is hidden by a stub package."""
    import shutil
    import subprocess
    import zipfile
    from pathlib import Path

    from fmpy import read_model_description

    from harness.conformance.hosts import _python_in_native_host_env
    from tubular_dea_build.native import fmi_headers

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    host = tmp_path / "c_host"
    subprocess.run([cc, "-std=c99", f"-I{fmi_headers()}", str(Path(__file__).parent / "hosts" / "c_host.c"), "-o",
                    str(host), "-ldl"], check=True)
    path = built_fmus[0].parent / fmu
    d = tmp_path / "fmu"
    zipfile.ZipFile(path).extractall(d)
    md = read_model_description(str(path))
    stub = tmp_path / "hide" / "numpy"
    stub.mkdir(parents=True)
    (stub / "__init__.py").write_text('raise ModuleNotFoundError("No module named numpy", name="numpy")\n')
    binary = d / "binaries" / platform / f"{md.coSimulation.modelIdentifier}.so"
    args = [str(host), str(version), str(binary), md.guid, (d / "resources").as_uri()]
    for hide, want in ((True, 3), (False, 0)):
        env = _python_in_native_host_env("python")
        if hide:
            env["PYTHONPATH"] = f"{stub.parent}:{env['PYTHONPATH']}"
        p = subprocess.run(args, env=env, capture_output=True, text=True, timeout=120)
        assert p.returncode == want, (p.returncode, p.stdout[-1500:], p.stderr[-1500:])
        if hide:
            assert "lacks numpy" in p.stdout and f"pythonfmu deploy -f {fmu}" in p.stdout
