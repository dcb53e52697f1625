"""The native FMUs under AddressSanitizer, UndefinedBehaviorSanitizer and ThreadSanitizer (issue 37, item 4).

The FMU's own sources (its ``sources/``, as shipped) are compiled with the system gcc and its sanitizers
into a copy of the FMU, and driven by:

* the project's C host (``tests/hosts/fmi_check.c``, compiled with the same sanitizers): the conformance
  cases, and at least 10,000 corrupted serialized states per standard (bit flips, truncations and
  extensions, spliced bytes, and contents changed with the checksum made right again, so that the fields'
  own checks are exercised, not only the checksum);
* the project's fuzzer (harness/conformance/fuzz.py, its call programs in fresh processes) through fmpy,
  with the sanitizers' runtime preloaded into Python;
* a ThreadSanitizer build: 32 instances stepped on 4 threads, the instances moving between threads.

Any report fails: the sanitizers stop the process at the first one (halt_on_error), and their banner in the
output fails the test too. Leaks are reported in the C host's runs (every instance and state is freed
there), not under Python (whose own allocations are not freed at exit by design).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from tubular_dea_build.native import MODEL_IDENTIFIER, fmi_headers

pytestmark = [pytest.mark.fmu, pytest.mark.host]
HOST = Path(__file__).parent / "hosts" / "fmi_check.c"
ROOT = Path(__file__).resolve().parents[1]
ASAN = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer")
TSAN = ("-fsanitize=thread",)
REPORTS = ("ERROR: AddressSanitizer", "runtime error:", "WARNING: ThreadSanitizer", "ERROR: LeakSanitizer")
FUZZ_CASES = 10008  # per standard: 9 variants (shape model x circuit x interface) of 1112 each


def _gcc():
    cc = shutil.which("gcc")
    if cc is None:
        pytest.skip("the sanitized builds need gcc (its AddressSanitizer and ThreadSanitizer runtimes)")
    for lib in ("libasan.so", "libubsan.so", "libtsan.so"):
        if not Path(subprocess.run([cc, f"-print-file-name={lib}"], capture_output=True, text=True).stdout.strip()).is_absolute():
            pytest.skip(f"gcc has no {lib}")
    return cc


@pytest.fixture(scope="module")
def builds(built_fmus, tmp_path_factory):
    """version -> dict(asan=FMU path, tsan=binary, host_asan, host_tsan, token, vrfile, md)."""
    cc = _gcc()
    out = {}
    d = tmp_path_factory.mktemp("sanitized")
    common = ["-std=c99", "-g", "-O1", "-ffp-contract=off", "-fPIC", "-w"]
    for version in (2, 3):
        fmu = built_fmus[0].parent / f"TubularDEA_native_fmi{version}.fmu"
        md = read_model_description(str(fmu))
        unzip = d / f"fmu{version}"
        zipfile.ZipFile(fmu).extractall(unzip)
        src = unzip / "sources"
        files = [str(src / f) for s in md.buildConfigurations[0].sourceFileSets for f in s.sourceFiles]
        folder = "linux64" if version == 2 else "x86_64-linux"
        shutil.rmtree(unzip / "binaries")
        so = unzip / "binaries" / folder / f"{MODEL_IDENTIFIER}.so"
        so.parent.mkdir(parents=True)
        subprocess.run([cc, *common, *ASAN, "-shared", f"-I{src}", *files, "-o", str(so), "-lm"], check=True)
        tsan = d / f"tsan{version}.so"
        subprocess.run([cc, *common, *TSAN, "-shared", f"-I{src}", *files, "-o", str(tsan), "-lm"], check=True)
        asan_fmu = d / f"TubularDEA_native_fmi{version}_asan.fmu"
        with zipfile.ZipFile(asan_fmu, "w") as z:
            for p in sorted(unzip.rglob("*")):
                if p.is_file():
                    z.write(p, p.relative_to(unzip).as_posix())
        vrfile = d / f"vrs{version}.txt"
        vrfile.write_text("".join(f"{v.name} {v.valueReference}\n" for v in md.modelVariables))
        out[version] = dict(asan=asan_fmu, asan_so=so, tsan=tsan, vrfile=vrfile,
                            token=md.guid if version == 2 else md.instantiationToken)
    for name, flags, extra in (("host_asan", ASAN, []), ("host_tsan", TSAN, ["-DFMI_CHECK_THREADS", "-lpthread"])):
        exe = d / name
        subprocess.run([cc, "-std=c99", "-g", "-O1", *flags, "-w", "-DFMI_CHECK_THREADS", f"-I{fmi_headers()}",
                        str(HOST), "-o", str(exe), "-ldl", "-lm", *extra, "-lpthread"], check=True)
        out[name] = exe
    return out


ENV = dict(ASAN_OPTIONS="halt_on_error=1:abort_on_error=0:detect_leaks=1",
           UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1", TSAN_OPTIONS="halt_on_error=1")


def _check(result):
    text = result.stdout + result.stderr
    for banner in REPORTS:
        assert banner not in text, text[-4000:]
    assert result.returncode == 0, text[-4000:]
    return result.stdout


def _host(builds, version, host, binary, *command):
    b = builds[version]
    return _check(subprocess.run([str(builds[host]), str(version), str(binary), b["token"], str(b["vrfile"]),
                                  *command], capture_output=True, text=True, timeout=1800,
                                 env=dict(os.environ, **ENV)))


@pytest.mark.parametrize("version", [2, 3])
def test_the_conformance_cases_under_address_and_undefined_behaviour_sanitizers(builds, version):
    out = _host(builds, version, "host_asan", builds[version]["asan_so"], "cases")
    assert "FAIL" not in out and "fmu_state deserialized_again 1" in out


@pytest.mark.parametrize("version", [2, 3])
def test_ten_thousand_corrupted_serialized_states_crash_nothing(builds, version):
    out = _host(builds, version, "host_asan", builds[version]["asan_so"], "fuzz-state", str(FUZZ_CASES), "1")
    line = next(ln for ln in out.splitlines() if ln.startswith("fuzz_state cases"))
    cases, refused, taken = (int(w) for w in line.split()[2:7:2])
    assert cases >= 10000
    # flips, truncations and splices break the checksum: most are refused; a re-sealed change to a parameter
    # within its bounds is a valid state and is taken
    assert refused > cases / 2 and taken > 0


def test_many_instances_on_threads_under_thread_sanitizer(builds):
    for version in (2, 3):
        out = _host(builds, version, "host_tsan", builds[version]["tsan"], "threads", "32", "4")
        assert "threads instances 32 threads 4" in out


@pytest.mark.parametrize("kind, version", [("native_fmi2", 2), ("native_fmi3", 3)])
def test_the_fuzzers_call_programs_under_the_sanitizers(builds, kind, version):
    """harness/conformance/fuzz.py through fmpy, the sanitizers' runtime preloaded (each program in a child)."""
    cc = _gcc()
    preload = " ".join(subprocess.run([cc, f"-print-file-name={lib}"], capture_output=True, text=True).stdout.strip()
                       for lib in ("libasan.so", "libubsan.so"))
    env = dict(os.environ, **dict(ENV, ASAN_OPTIONS="halt_on_error=1:detect_leaks=0"), LD_PRELOAD=preload,
               TUBULAR_DEA_FUZZ_FMU=str(builds[version]["asan"]))
    code = ("from harness.conformance import fuzz; t = fuzz.fuzz(%r, max_examples=6, seed=0); "
            "print('calls', sum(t.values()))" % kind)
    out = _check(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                                timeout=1800, env=env))
    assert int(out.split("calls")[-1]) > 20


def test_a_surrogate_instance_costs_at_most_64_kib_of_heap(built_fmus, tmp_path):
    """100 surrogate instances of one geometry share one set of patches (2.2 MB): glibc's mallinfo2 over the
    shipped binary, from a host of its own."""
    cc = _gcc()
    exe = tmp_path / "host_heap"
    subprocess.run([cc, "-std=c99", "-O1", "-w", "-DFMI_CHECK_HEAP", f"-I{fmi_headers()}", str(HOST), "-o", str(exe),
                    "-ldl", "-lm"], check=True)
    fmu = built_fmus[0].parent / "TubularDEA_native_fmi2.fmu"
    md = read_model_description(str(fmu))
    zipfile.ZipFile(fmu).extractall(tmp_path / "fmu")
    vrfile = tmp_path / "vrs.txt"
    vrfile.write_text("".join(f"{v.name} {v.valueReference}\n" for v in md.modelVariables))
    so = tmp_path / "fmu" / "binaries" / "linux64" / f"{MODEL_IDENTIFIER}.so"
    per = {}
    for n in (1, 100):
        out = subprocess.run([str(exe), "2", str(so), md.guid, str(vrfile), "heap", str(n)], capture_output=True,
                             text=True, check=True).stdout
        per[n] = int(out.split("per_instance")[1])
    print(f"heap per surrogate instance: {per[1]} B alone, {per[100]} B each of 100")
    assert per[100] <= 64 * 1024
    assert per[1] > 1e6  # the patches themselves: the instances share them, they did not vanish
