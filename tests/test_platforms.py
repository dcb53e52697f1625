"""The native FMUs on every platform (issue 36): each binary's structure, and the ones this machine can run,
run on the conformance cases against the x86_64-linux binary.

The host is the project's own, ``tests/hosts/fmi_check.c``, cross-compiled for each target with the FMU's
compiler (zig) and run natively, under wine (x86_64-windows) and under qemu-user (aarch64-linux). macOS
binaries cannot run here: they are checked for their format, architecture, exports and imports only.

Why 1e-12 of x1 (RTOL; the other numbers RTOL_OTHER): the same C and the same flags, but each platform's libm
rounds exp, pow and log in its own way. Measured: aarch64-linux (glibc's libm, -ffp-contract=off) gives the x86_64 binary's bits; the
Windows DLL (the UCRT's libm) differs in the last bits of the surrogate's and the branches' cases, at most
a few 1e-15 relative (the cylinder's and the charge circuit's x1 bit-equal). A real change (another sub-step
sequence, another refusal) is orders of magnitude above.
"""
from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from tubular_dea_build import cross
from tubular_dea_build.native import MODEL_IDENTIFIER, fmi_headers

pytestmark = pytest.mark.fmu
HOST = Path(__file__).parent / "hosts" / "fmi_check.c"
RTOL = 1e-12
#: the other numbers (v, phi, F_el, C_mem, I_amp): an x1 difference of 1e-12 x1 becomes a few 1e-12 of a
#: velocity that is decaying to 0 (measured on Windows: 5.8e-12 of v, 1.3e-15 m/s); 1e-9 still fails a
#: changed sub-step sequence, whose differences are of the integrator's tolerance (1e-8)
RTOL_OTHER = 1e-9
QEMU_ROOT = Path("/usr/aarch64-linux-gnu")
WINE_PREFIX = Path.home() / ".cache" / "tubular-dea" / "wineprefix"
#: what Apple's linker puts in every dylib's export table (its header and the DSO handle, ___dso_handle)
MACHO_LINKER_SYMBOLS = {"mh_dylib_header", "dso_handle"}


def _expected_binaries(version):
    if version == 3:
        return {f"binaries/{p}/{MODEL_IDENTIFIER}{ext}" for p, (_, ext, _) in cross.TARGETS.items()}
    return {f"binaries/{f2}/{MODEL_IDENTIFIER}{ext}" for _, (_, ext, f2) in cross.TARGETS.items() if f2}


@pytest.fixture(scope="module")
def native(built_fmus, tmp_path_factory):
    """version -> (folder the FMU is unzipped in, its modelDescription, a value-reference file)."""
    out = {}
    for version in (2, 3):
        fmu = built_fmus[0].parent / f"TubularDEA_native_fmi{version}.fmu"
        d = tmp_path_factory.mktemp(f"native{version}")
        zipfile.ZipFile(fmu).extractall(d)
        md = read_model_description(str(fmu))
        vrfile = d / "vrs.txt"
        vrfile.write_text("".join(f"{v.name} {v.valueReference}\n" for v in md.modelVariables))
        out[version] = (d, md, vrfile)
    return out


def _fmi_functions(version):
    """Every function the standard's header declares (FMIx_Export fmixNameTYPE fmixName;)."""
    text = (fmi_headers() / f"fmi{version}Functions.h").read_text()
    return set(re.findall(rf"FMI{version}_Export\s+fmi{version}\w+TYPE\s+(fmi{version}\w+)\s*;", text))


# -- structure ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("version", [2, 3])
def test_each_fmu_carries_every_platforms_binary(native, version):
    d, md, _ = native[version]
    found = {p.relative_to(d).as_posix() for p in (d / "binaries").rglob("*") if p.is_file()}
    assert found == _expected_binaries(version)


def _lief(path):
    lief = pytest.importorskip("lief")
    lief.logging.disable()
    return lief, lief.parse(str(path))


@pytest.mark.parametrize("version", [2, 3])
def test_every_binary_exports_the_fmi_functions_and_nothing_else(native, version):
    d, _, _ = native[version]
    wanted = _fmi_functions(version)
    assert len(wanted) > 40
    for binary in (d / "binaries").rglob("*.*"):
        for cputype, data in cross.fat_slices(binary) if binary.suffix == ".dylib" else [(None, None)]:
            lief = pytest.importorskip("lief")
            lief.logging.disable()
            b = lief.parse(list(data)) if data is not None else lief.parse(str(binary))
            names = {f.name.lstrip("_") if binary.suffix == ".dylib" else f.name for f in b.exported_functions}
            names -= MACHO_LINKER_SYMBOLS
            assert names == wanted, (binary, sorted(names ^ wanted)[:10])


def test_the_linux_binaries_need_glibc_2_17_and_link_only_libc_and_libm(native):
    for version in (2, 3):
        d, _, _ = native[version]
        for binary in (d / "binaries").glob("*linux*/*.so"):
            _, b = _lief(binary)
            assert sorted(b.libraries) == ["libc.so.6", "libm.so.6"], binary
            versions = {s.symbol_version.symbol_version_auxiliary.name for s in b.dynamic_symbols
                        if s.has_version and s.symbol_version.has_auxiliary_version}
            glibc = [tuple(int(x) for x in v[len("GLIBC_"):].split(".")) for v in versions if v.startswith("GLIBC_")]
            assert glibc and max(glibc) <= cross.GLIBC_FLOOR, (binary, sorted(versions))
            arch = {"x86_64-linux": "X86_64", "linux64": "X86_64", "aarch64-linux": "AARCH64"}[binary.parent.name]
            assert b.header.machine_type.name == arch


def test_the_macos_binaries_are_mach_o_of_their_architecture_and_import_only_libsystem(native):
    lief = pytest.importorskip("lief")
    lief.logging.disable()
    cpu = {7 | 0x01000000: "x86_64", 12 | 0x01000000: "arm64"}  # CPU_TYPE_X86_64, CPU_TYPE_ARM64
    seen = {}
    for version in (2, 3):
        d, _, _ = native[version]
        for binary in (d / "binaries").glob("*darwin*/*.dylib"):
            slices = cross.fat_slices(binary)
            seen[(version, binary.parent.name)] = sorted(cpu[c] for c, _ in slices)
            for _, data in slices:
                b = lief.parse(list(data))
                assert b.header.file_type.name == "DYLIB"
                libs = [lib.name for lib in b.libraries][1:]  # the first is its own install name
                assert libs == ["/usr/lib/libSystem.B.dylib"], (binary, libs)
    assert seen == {(2, "darwin64"): ["arm64", "x86_64"], (3, "x86_64-darwin"): ["x86_64"],
                    (3, "aarch64-darwin"): ["arm64"]}


def test_the_windows_dll_is_x86_64_and_imports_only_the_c_runtime_and_kernel32(native):
    for version, folder in ((2, "win64"), (3, "x86_64-windows")):
        d, _, _ = native[version]
        _, b = _lief(d / "binaries" / folder / f"{MODEL_IDENTIFIER}.dll")
        assert b.header.machine.name == "AMD64"
        for lib in b.libraries:
            assert lib.lower() == "kernel32.dll" or lib.lower().startswith("api-ms-win-crt-"), lib


# -- runs ----------------------------------------------------------------------------------------------------
def _need(tool, what):
    """The emulator, or a skip naming it (a failure in CI, which always installs it: make cross-tools)."""
    if shutil.which(tool) is None or (tool == "qemu-aarch64" and not (QEMU_ROOT / "lib").exists()):
        message = f"{what} needs {tool} (Debian's {'wine' if tool == 'wine' else 'qemu-user, libc6-arm64-cross'}): " \
                  "make cross-tools installs it"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)


RUNNERS = {"x86_64-linux": lambda: [],
           "x86_64-windows": lambda: (_need("wine", "the Windows binary's run"), ["wine"])[1],
           "aarch64-linux": lambda: (_need("qemu-aarch64", "the aarch64 binary's run"),
                                     ["qemu-aarch64", "-L", str(QEMU_ROOT)])[1]}
FOLDER = {(2, "x86_64-linux"): "linux64", (2, "x86_64-windows"): "win64"}


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    """fmi_check compiled for each platform that runs here, by the FMUs' own compiler."""
    d = tmp_path_factory.mktemp("hosts")
    out = {}
    for platform in RUNNERS:
        target = cross.TARGETS[platform][0]
        exe = d / (f"fmi_check_{platform}" + (".exe" if "windows" in platform else ""))
        libs = [] if "windows" in platform else ["-ldl", "-lm"]
        subprocess.run([*cross.zig(), "cc", "-target", target, "-std=c99", "-O1", f"-I{fmi_headers()}", str(HOST),
                        "-o", str(exe), *libs], check=True, capture_output=True)
        out[platform] = exe
    return out


def _run(hosts, native, version, platform, *command, binary=None):
    d, md, vrfile = native[version]
    folder = FOLDER.get((version, platform), platform)
    binary = binary or d / "binaries" / folder / f"{MODEL_IDENTIFIER}{cross.TARGETS[platform][1]}"
    token = md.guid if version == 2 else md.instantiationToken
    env = dict(os.environ, WINEDEBUG="-all", WINEPREFIX=str(WINE_PREFIX))
    WINE_PREFIX.parent.mkdir(parents=True, exist_ok=True)
    r = subprocess.run([*RUNNERS[platform](), str(hosts[platform]), str(version), str(binary), token, str(vrfile),
                        *command], capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, (platform, r.stdout[-2000:], r.stderr[-2000:])
    return [line for line in r.stdout.splitlines() if line.strip()]


def _number(token):
    try:
        return float(token)
    except ValueError:
        return None


def _agree(a_lines, b_lines):
    """Every line the same; x1 (the first number of an outputs line) within RTOL, the other numbers within
    RTOL_OTHER; the largest relative difference of x1 and of the rest."""
    assert len(a_lines) == len(b_lines), (a_lines, b_lines)
    worst = [0.0, 0.0]
    for a, b in zip(a_lines, b_lines):
        ta, tb = a.split(), b.split()
        assert len(ta) == len(tb), (a, b)
        first = next((k for k, x in enumerate(ta) if _number(x) is not None), None)
        for k, (x, y) in enumerate(zip(ta, tb)):
            fx, fy = _number(x), _number(y)
            if fx is None or fy is None or math.isnan(fx) or math.isnan(fy):
                assert x == y, (a, b)
            elif fx != fy:
                is_x1 = k == first and not ta[0] == "log"
                d = abs(fx - fy) / max(abs(fx), abs(fy))
                worst[0 if is_x1 else 1] = max(worst[0 if is_x1 else 1], d)
                assert d <= (RTOL if is_x1 else RTOL_OTHER), (a, b)
    return worst


@pytest.fixture(scope="module")
def reference(hosts, native):
    """The x86_64-linux binary's answers, and what they must say (the cases' own expectations)."""
    out = {v: _run(hosts, native, v, "x86_64-linux", "cases") for v in (2, 3)}
    for lines in out.values():
        text = "\n".join(lines)
        assert "FAIL" not in text
        for case in ("cs_surrogate", "cs_cylinder", "cs_visco", "cs_charge", "me_euler", "discard_pull_in",
                     "fmu_state"):
            assert f"{case} init 0" in text, case
        assert "refuse_negative_R init 3" in text and "parameter R must be finite and > 0" in text
        assert "refuse_negative_R get 3 nan" in text  # after a refused initialization: NaN and Error
        assert "refuse_shape set 3" in text and "'bogus' is not one of" in text
        assert re.search(r"discard_pull_in step \d+ status 2 kept 1", text)
        assert "fmu_state set_again 1" in text and "fmu_state deserialized_again 1" in text
    return out


@pytest.mark.host
@pytest.mark.parametrize("version, platform", [(2, "x86_64-windows"), (3, "x86_64-windows"), (3, "aarch64-linux")])
def test_the_binary_answers_as_the_linux_one(hosts, native, reference, version, platform):
    """Co-simulation with the surrogate, the cylinder, branches and the charge circuit; model exchange (the
    derivatives and the host's explicit Euler loop); the refusals and their messages; the Discard past
    pull-in; FMU state get/set and serialize/deserialize: the same answers, numbers within RTOL."""
    worst = _agree(reference[version], _run(hosts, native, version, platform, "cases"))
    print(f"FMI {version} {platform}: largest relative difference from x86_64-linux: x1 {worst[0]:.2e}, "
          f"the rest {worst[1]:.2e}")
    if platform == "aarch64-linux":
        assert worst == [0.0, 0.0]  # glibc's libm and no FMA: the same bits


@pytest.mark.host
@pytest.mark.parametrize("other", ["x86_64-windows", "aarch64-linux"])
def test_a_state_serialized_on_another_platform_is_refused_with_a_message(hosts, native, other, tmp_path):
    for version in (2, 3) if other == "x86_64-windows" else (3,):  # FMI 2.0 has no aarch64-linux
        own, theirs = tmp_path / f"own{version}.bin", tmp_path / f"{other}{version}.bin"
        _run(hosts, native, version, "x86_64-linux", "state-out", str(own))
        _run(hosts, native, version, other, "state-out", str(theirs))
        back = _run(hosts, native, version, "x86_64-linux", "state-in", str(own))
        assert back[-1].startswith("state_in status 0"), back
        refused = "\n".join(_run(hosts, native, version, "x86_64-linux", "state-in", str(theirs)))
        assert "state_in status 3" in refused
        assert f"a state serialized on {other}; this binary is x86_64-linux" in refused


# -- the source FMU ------------------------------------------------------------------------------------------
def _source_files(md):
    return [f for s in md.buildConfigurations[0].sourceFileSets for f in s.sourceFiles]


@pytest.mark.host
@pytest.mark.parametrize("version", [2, 3])
def test_the_sources_compile_with_fmpy_and_with_the_windows_cross_compiler_to_the_shipped_answers(
        hosts, native, reference, version, tmp_path):
    """fmpy's source-FMU build (cmake and the system compiler) on Linux, and zig for Windows from the file list
    the FMU declares (buildDescription.xml / SourceFiles): the same answers as the shipped binaries."""
    from fmpy.build import build_platform_binary

    if shutil.which("cmake") is None:
        pytest.skip("fmpy's source build needs cmake")
    d, md, _ = native[version]
    work = tmp_path / "fmu"
    shutil.copytree(d, work, ignore=shutil.ignore_patterns("binaries"))
    (tmp_path / "build").mkdir()
    # fmpy's CMake project links no library the build description names (the math library, Library "m")
    build_platform_binary(work, tmp_path / "build", cmake_options={"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm"})
    built = next((work / "binaries").rglob("*.so"))
    _agree(reference[version], _run(hosts, native, version, "x86_64-linux", "cases", binary=built))
    dll = tmp_path / f"{MODEL_IDENTIFIER}.dll"
    cross.compile_binary("x86_64-windows", [d / "sources" / f for f in _source_files(md)], d / "sources", dll)
    shipped = _run(hosts, native, version, "x86_64-windows", "cases")
    assert _run(hosts, native, version, "x86_64-windows", "cases", binary=dll) == shipped
