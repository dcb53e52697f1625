"""The native FMUs' binaries for every platform, cross-compiled from Linux with one toolchain (issue 36).

Why zig (the ``ziglang`` wheel, a dependency): one pip-installable compiler (clang) with the C libraries of
every target inside it, so that ``make fmus`` needs no system package: Windows (its MinGW-w64 CRT over the
UCRT), Linux against an old glibc (``x86_64-linux-gnu.2.17``: the manylinux2014 floor, so the binary loads
on RHEL 7/8 and Ubuntu 18.04; today's gcc build needed glibc 2.29) and macOS (libSystem's stubs). The same
sources and the same flags for each; Debian's gcc-mingw-w64 or gcc-aarch64-linux-gnu would have served one
target each, and none of them macOS.

Its first Windows build compiles zig's MinGW CRT (about 2 minutes, once per machine: zig caches it, and
every unchanged compile, under ~/.cache/zig); ``make cross-tools`` does that ahead.

Apple silicon in FMI 2.0, whose only macOS folder is ``darwin64``: a universal (fat) Mach-O of the
x86_64 and arm64 slices, as Apple's ``lipo`` writes it (:func:`universal`: ``lipo`` is not on Linux and no
package on PyPI writes the format, which is a 20-byte-per-slice header). FMI 3.0 names both.
"""
from __future__ import annotations

import importlib.util
import os
import struct
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

#: FMI 3.0 platform -> (zig's target, the binary's suffix, the FMI 2.0 folder or None). The macOS floors:
#: 10.13 for Intel (what FMI tools' macOS builds still support), 11.0 for Apple silicon (its first).
TARGETS = {
    "x86_64-linux": ("x86_64-linux-gnu.2.17", ".so", "linux64"),
    "aarch64-linux": ("aarch64-linux-gnu.2.17", ".so", None),
    "x86_64-windows": ("x86_64-windows-gnu", ".dll", "win64"),
    "x86_64-darwin": ("x86_64-macos.10.13", ".dylib", "darwin64"),
    "aarch64-darwin": ("aarch64-macos.11.0", ".dylib", None),
}
#: FMI 2.0's darwin64 carries both macOS slices in one universal binary.
DARWIN_SLICES = ("x86_64-darwin", "aarch64-darwin")
#: The platform of this machine (the benchmark's floor FMU is built for it only).
HOST = "x86_64-linux"
#: The C flags of every native binary: C99, no contraction into FMA (x86_64 and aarch64 give the same
#: bits: aarch64's FMA would change them), no sanitizer (zig's cc adds UBSan's trap mode in debug builds),
#: the FMI functions the only exports (fmiXFunctions.h marks them; the model's own names stay inside, so
#: two FMUs in one process cannot interpose each other's).
CFLAGS = ("-std=c99", "-O2", "-g0", "-ffp-contract=off", "-fno-sanitize=all", "-fvisibility=hidden", "-Wall",
          "-Wextra")
GLIBC_FLOOR = (2, 17)


def zig() -> list[str]:
    """The zig compiler driver: ``python -m ziglang`` of this interpreter (the ``ziglang`` wheel)."""
    if importlib.util.find_spec("ziglang") is None:
        raise RuntimeError("the native FMUs are cross-compiled with zig: pip install ziglang (a dependency of "
                           "tubular-dea: pip install -e . installs it)")
    return [sys.executable, "-m", "ziglang"]


def compile_binary(platform: str, sources: list[Path], include: Path, out: Path, defines=()) -> Path:
    """Compile ``sources`` into one shared library for ``platform`` (a key of :data:`TARGETS`)."""
    target, _, _ = TARGETS[platform]
    out.parent.mkdir(parents=True, exist_ok=True)
    pic = [] if "windows" in platform else ["-fPIC"]
    cmd = [*zig(), "cc", "-target", target, *CFLAGS, *pic, *defines, "-shared", f"-I{include}",
           *map(str, sources), "-o", str(out)]
    if "linux" in platform:
        cmd.append("-lm")
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"zig cc for {platform} failed (exit code {result.returncode}):\n{result.stderr}")
    for extra in out.parent.glob(out.stem + ".pdb"):  # zig's debug database beside a DLL: not shipped
        extra.unlink()
    for extra in out.parent.glob(out.stem + ".lib"):  # the import library: a host loads the DLL itself
        extra.unlink()
    return out


def compile_all(platforms, sources, include: Path, outdir: Path, name: str, defines=()) -> dict[str, Path]:
    """Compile for each platform at once (zig runs one clang per file; the machine's cores share them)."""
    def one(p):
        return p, compile_binary(p, sources, include, outdir / p / (name + TARGETS[p][1]), defines)

    with ThreadPoolExecutor(max_workers=max(1, min(len(platforms), os.cpu_count() or 1))) as pool:
        return dict(pool.map(one, platforms))


def universal(slices: list[Path], out: Path) -> Path:
    """A universal (fat) Mach-O from thin 64-bit slices, as ``lipo -create`` writes it: a big-endian header
    (0xCAFEBABE, the slice count, then per slice its CPU type and subtype, offset, size and alignment as a
    power of two), each slice at an offset aligned to 2^14 (the arm64 page; lipo's alignment for both)."""
    align = 14
    thin = [p.read_bytes() for p in slices]
    header = struct.pack(">II", 0xCAFEBABE, len(thin))
    offset = -(-(len(header) + 20 * len(thin)) // (1 << align)) * (1 << align)
    entries, body = b"", b""
    for data in thin:
        magic, cputype, cpusubtype = struct.unpack("<Iii", data[:12])
        if magic != 0xFEEDFACF:
            raise ValueError("a universal binary takes thin 64-bit Mach-O slices")
        entries += struct.pack(">iiIII", cputype, cpusubtype, offset + len(body), len(data), align)
        body += data + b"\0" * (-len(data) % (1 << align))
    pad = b"\0" * (offset - len(header) - len(entries))
    out.write_bytes(header + entries + pad + body)
    return out


def fat_slices(path: Path) -> list[tuple[int, bytes]]:
    """The (CPU type, slice) pairs of a universal Mach-O; [(cputype, whole file)] for a thin one."""
    data = path.read_bytes()
    if struct.unpack(">I", data[:4])[0] != 0xCAFEBABE:
        return [(struct.unpack("<i", data[4:8])[0], data)]
    n = struct.unpack(">I", data[4:8])[0]
    out = []
    for k in range(n):
        cputype, _, offset, size, _ = struct.unpack(">iiIII", data[8 + 20 * k: 28 + 20 * k])
        out.append((cputype, data[offset: offset + size]))
    return out


def warm(dest: Path) -> None:
    """Compile a small library for every target once: zig builds and caches each target's C library (the
    MinGW CRT takes about 2 minutes the first time), so that the first FMU build or test run does not."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "warm.c"
        # exported: zig's Mach-O linker crashes on a library that exports nothing
        src.write_text("#include <math.h>\n#include <stdio.h>\n__attribute__((visibility(\"default\"))) "
                       "int warm(char *b, double x) "
                       "{ return snprintf(b, 32, \"%g\", exp(x)); }\n")
        compile_all(list(TARGETS), [src], Path(tmp), Path(dest), "warm")


if __name__ == "__main__":
    import time

    t0 = time.perf_counter()
    with __import__("tempfile").TemporaryDirectory() as out:
        warm(Path(out))
    print(f"zig: every target's C library ready ({time.perf_counter() - t0:.0f} s)")
