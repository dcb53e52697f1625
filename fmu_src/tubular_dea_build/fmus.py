"""Build the FMUs into dist/ and check them with fmpy's validate_fmu.

    python build_fmu.py [--dest dist]          (in the source tree)
    tubular-dea fmus [--out DIR]               (installed: python -m harness fmus)

* dist/TubularDEA.fmu              FMI 2.0 co-simulation (pythonfmu)
* dist/TubularDEA_fmi3.fmu         FMI 3.0 model exchange + co-simulation (pythonfmu3)
* dist/TubularDEA_native_fmi2.fmu  FMI 2.0 model exchange + co-simulation, C99, no Python in the host
* dist/TubularDEA_native_fmi3.fmu  FMI 3.0 model exchange + co-simulation, C99, no Python in the host
                                   (both by tubular_dea_build/native.py, with the system C compiler)

Exits non-zero if a build fails or validate_fmu reports any problem. What the FMUs are made of is the
core ``tubular_dea`` and ``tubular_dea_fmu`` (the variable table, the instance, the adapters, the C
sources), in the source tree (``fmu_src/``) and installed alike; this package only runs at build time. The surrogate's table and the rebuilt
pythonfmu3 library are cached: under ``build/`` in the source tree, else in ``$TUBULAR_DEA_CACHE`` or
``~/.cache/tubular-dea``.
"""
from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import tubular_dea
import tubular_dea_fmu
from tubular_dea.surrogate import accuracy, shape_factor_accuracy
from tubular_dea.surrogate_table import build_table
from tubular_dea_fmu.variables import SURROGATE_TABLE

from . import generate, native, pythonfmu3_patch

SRC = Path(__file__).resolve().parents[1]  # fmu_src/ (or site-packages, installed)
CORE = Path(tubular_dea.__file__).resolve().parent
SHIPPED = Path(tubular_dea_fmu.__file__).resolve().parent
#: The source tree's root when this runs from it (fmu_src/ beside pyproject.toml), else None (installed).
TREE = SRC.parent if (SRC.parent / "pyproject.toml").exists() and SRC.name == "fmu_src" else None
#: What the Python FMUs carry in their resources beside the adapter: the core and tubular_dea_fmu's
#: Python modules (the C sources and the adapters stay out).
SHIPPED_MODULES = ("__init__.py", "variables.py", "calls.py", "instance.py", "host.py")
#: resources/requirements.txt of the Python FMUs: what `pythonfmu deploy` installs into a host's Python.
REQUIREMENTS = "numpy>=1.24\nscipy>=1.11\nthreadpoolctl>=3.1\n"
DEFAULT_DEST = TREE / "dist" if TREE else Path("dist")

TARGETS = {
    "TubularDEA.fmu": ("pythonfmu", SHIPPED / "TubularDEA.py",
                       dict(canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                            canHandleVariableCommunicationStepSize=True)),
    "TubularDEA_fmi3.fmu": ("pythonfmu3", SHIPPED / "TubularDEA_fmi3.py",
                            dict(canGetAndSetFMUState=True, canSerializeFMUState=True,
                                 canHandleVariableCommunicationStepSize=True,
                                 needsCompletedIntegratorStep=False)),
}


def _builder(package):
    if package == "pythonfmu":
        from pythonfmu.builder import FmuBuilder
    else:
        from pythonfmu3.builder import FmuBuilder
    return FmuBuilder


CACHE = Path(os.environ.get("TUBULAR_DEA_CACHE")
             or (TREE / "build" if TREE else Path.home() / ".cache" / "tubular-dea"))


def table_sources(start="surrogate_table"):
    """The core's files that produce the surrogate's table: its module and all it imports, found by parsing."""
    import ast

    pkg = CORE
    seen, todo = set(), [start]
    while todo:
        name = todo.pop()
        if name in seen or not (pkg / f"{name}.py").exists():
            continue
        seen.add(name)
        for node in ast.walk(ast.parse((pkg / f"{name}.py").read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                todo += [node.module] if node.module else [a.name for a in node.names]
    return sorted(pkg / f"{name}.py" for name in seen)


def surrogate_table() -> Path:
    """The surrogate's table (every L/R in [2, 20]), cached under build/ by a hash of the core's sources.

    When it is (re)built: a progress bar, then its accuracy against the exact
    solver over 2000 random points and 200 near the domain's edges, and that of
    its 0-V shape factor k_s over 200 random (L/R, stretch), printed and
    written beside it (``*.json``: build seconds, node counts, errors).
    """
    import hashlib
    import json

    from tqdm import tqdm

    h = hashlib.sha256()
    for source in table_sources():
        h.update(source.name.encode())
        h.update(source.read_bytes())
    path = CACHE / f"surrogate_{h.hexdigest()[:16]}.npz"
    if not path.exists():
        CACHE.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        with tqdm(total=1, desc="surrogate table (aspect ratios)", unit="L/R") as bar:
            def progress(done, total):
                bar.total = total
                bar.update(done - bar.n)

            table = build_table(progress=progress)
        seconds = time.perf_counter() - t0
        acc = accuracy(table, n=2000, n_edge=200)
        acc_k = shape_factor_accuracy(table, n=200)
        table.save(path)
        info = dict(build_s=seconds, nodes=list(table.t.shape), k_nodes=list(table.k.shape), accuracy=acc,
                    shape_factor_accuracy=acc_k)
        path.with_suffix(".json").write_text(json.dumps(info, indent=1, default=float))
        n_solved = table.t.size + table.k[:, 1:].size  # k's first node is the limit 3/4, not a solve
        print(f"surrogate table: {n_solved} exact solutions in {seconds:.0f} s; largest error "
              f"against the exact solver over {acc['points']} random points: force {acc['force']:.2e} of "
              f"max(|F|, T_FLOOR), dF/dx1 {acc['stiffness']:.2e}, dF/dphi {acc['voltage_gain']:.2e}; capacitance "
              f"{acc['capacitance']:.2e} (relative), dC/dx1 {acc['capacitance_stretch']:.2e}, dC/dphi "
              f"{acc['capacitance_voltage']:.2e}; "
              f"0-V shape factor k_s over {acc_k['points']}: {acc_k['k']:.2e} (relative)")
    return path


def _ship_patched_export_library(fmu: Path) -> None:
    """Replace the FMI 3.0 FMU's Linux binary by pythonfmu3's export library rebuilt with the project's fixes
    (tubular_dea_build/pythonfmu3_patch.py lists them: a clean exit, Error instead of Fatal for a bad call, a refused
    instantiation instead of a crash), and drop the binaries it was not rebuilt for (issue 36, item 5: the
    library links the build machine's libpython, so it is rebuilt for x86_64-linux only)."""
    import zipfile

    lib = pythonfmu3_patch.build(CACHE)
    tmp = fmu.with_suffix(f".{os.getpid()}.tmp")  # this process's own: a second build has another
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as out:
        names = [n for n in src.namelist() if n.startswith("binaries/x86_64-linux/") and n.endswith(".so")]
        if len(names) != 1:
            raise RuntimeError(f"{fmu.name}: expected one Linux binary, found {names}")
        for item in src.infolist():
            if item.filename == names[0]:
                out.write(lib, names[0])
            elif item.filename.startswith("binaries/"):
                # pythonfmu3's own, unpatched libraries for other platforms (x86_64-windows): a host there
                # would get a wrapper without the fixes, so the FMU lists only the platform it serves
                continue
            else:
                out.writestr(item, src.read(item.filename))
    tmp.replace(fmu)


@contextlib.contextmanager
def build_lock(folder: Path, what: str):
    """Hold an exclusive lock on ``folder`` for a build (flock on a file in the cache named after the folder's
    path, so that the folder holds the FMUs only): a second build of the same folder (two ``build_fmu.py`` at
    once, the test suite's and a user's) waits for the first, instead of both writing the same files. The
    lock goes with the process, however it ends."""
    import fcntl
    import hashlib

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    CACHE.mkdir(parents=True, exist_ok=True)
    key = hashlib.sha256(str(folder.resolve()).encode()).hexdigest()[:16]
    with open(CACHE / f"build-{key}.lock", "a") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            print(f"waiting for another build of {what} ({folder}) to finish", file=sys.stderr, flush=True)
            fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def build(dest: Path = DEFAULT_DEST, validate: bool = True) -> list[Path]:
    """Build (and validate) the four FMUs into ``dest``, holding the build locks of the cache and of ``dest``
    (:func:`build_lock`: the surrogate's table and the rebuilt library are shared by every build)."""
    dest = Path(dest)
    with contextlib.ExitStack() as locks:
        locks.enter_context(build_lock(CACHE, "the cache"))
        if dest.resolve() != CACHE.resolve():  # one lock per folder: a second flock of it would wait on itself
            locks.enter_context(build_lock(dest, "the FMUs"))
        return _build(dest, validate)


def _build(dest: Path, validate: bool) -> list[Path]:
    dest.mkdir(parents=True, exist_ok=True)
    built = []
    for name, (package, script, options) in TARGETS.items():
        with tempfile.TemporaryDirectory() as tmp:
            table = Path(tmp) / "res" / SURROGATE_TABLE
            table.parent.mkdir()
            shutil.copy(surrogate_table(), table)
            requirements = Path(tmp) / "res" / "requirements.txt"
            requirements.write_text(REQUIREMENTS)
            shipped = Path(tmp) / "res" / "tubular_dea_fmu"
            shipped.mkdir()
            for f in SHIPPED_MODULES:
                shutil.copy(SHIPPED / f, shipped / f)
            fmu = _builder(package).build_FMU(script, dest=tmp, project_files=[CORE, shipped, table, requirements],
                                              **options)
            target = dest / name
            # copied beside the target under this process's name, then renamed: a reader never sees half a file
            part = target.with_suffix(f".{os.getpid()}.part")
            shutil.copyfile(fmu, part)
            os.replace(part, target)
        if package == "pythonfmu3":
            _ship_patched_export_library(target)
        built.append(target)
    built += [native.build(version, dest, surrogate_table()) for version in (2, 3)]
    if validate:
        from fmpy.validation import validate_fmu

        failed = False
        for fmu in built:
            problems = validate_fmu(str(fmu))
            if problems:
                failed = True
                print(f"{fmu.name}: {len(problems)} problem(s)")
                for p in problems:
                    print("  ", p)
            else:
                print(f"{fmu.name}: valid ({fmu.stat().st_size / 1024:.0f} KiB)")
        if failed:
            raise SystemExit(1)
    return built


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dest", "--out", default=str(DEFAULT_DEST), help="folder for the FMUs (default: %(default)s)")
    args = ap.parse_args(argv)
    regenerate()
    dest = Path(args.dest)
    try:
        dest.mkdir(parents=True, exist_ok=True)
    except OSError as exc:  # a file there, no permission, a read-only file system: said, not a traceback
        raise SystemExit(f"cannot write the FMUs to {dest}: {exc.strerror or exc}") from None
    build(dest)


def regenerate() -> None:
    """The generated Python source first (:func:`tubular_dea_build.generate.write_all`): what the Python FMUs
    carry is the core's files on disk, so a stale generated module is rewritten before it is shipped. In the
    source tree a file rewritten here is a change to commit (the committed one was stale)."""
    try:
        written = generate.write_all()
    except OSError as exc:  # an installed core on a read-only file system whose generated files are stale
        raise SystemExit(f"cannot write the generated sources under {generate.SRC}: {exc.strerror or exc}") from None
    for path in written:
        print(f"regenerated {generate.shown(path)} (its producer gave other text: commit it)")


if __name__ == "__main__":
    main()
