"""Build the FMUs from fmu_src/ into dist/ and check them with fmpy's validate_fmu.

    python build_fmu.py [--dest dist]

* dist/TubularDEA.fmu       FMI 2.0 co-simulation (pythonfmu)
* dist/TubularDEA_fmi3.fmu  FMI 3.0 model exchange + co-simulation (pythonfmu3)

Exits non-zero if a build fails or validate_fmu reports any problem.
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
SRC = ROOT / "fmu_src"
PROJECT_FILES = [SRC / "tubular_dea", SRC / "fmu_common.py", SRC / "requirements.txt"]

TARGETS = {
    "TubularDEA.fmu": ("pythonfmu", SRC / "TubularDEA.py",
                       dict(canGetAndSetFMUstate=True, canHandleVariableCommunicationStepSize=True)),
    "TubularDEA_fmi3.fmu": ("pythonfmu3", SRC / "TubularDEA_fmi3.py",
                            dict(canGetAndSetFMUState=True, canHandleVariableCommunicationStepSize=True,
                                 needsCompletedIntegratorStep=False)),
}


def _builder(package):
    if package == "pythonfmu":
        from pythonfmu.builder import FmuBuilder
    else:
        from pythonfmu3.builder import FmuBuilder
    return FmuBuilder


CACHE = ROOT / "build"


def surrogate_table() -> Path:
    """The surrogate table for the default parameters, cached under build/ by a hash of its sources.

    Prints its worst error against the exact solver when it is (re)built.
    """
    import hashlib

    if str(SRC) not in sys.path:
        sys.path.insert(0, str(SRC))
    from tubular_dea.params import TABLE3
    from tubular_dea.surrogate import SurrogateSpring, build_table

    h = hashlib.sha256()
    for source in sorted((SRC / "tubular_dea").glob("*.py")):  # every file of the core that may produce it
        h.update(source.name.encode())
        h.update(source.read_bytes())
    path = CACHE / f"surrogate_{h.hexdigest()[:16]}.npz"
    if not path.exists():
        CACHE.mkdir(exist_ok=True)
        t0 = time.perf_counter()
        table = build_table(TABLE3, ne=40, ns=40)
        table.save(path)
        worst_abs, worst_rel = SurrogateSpring(TABLE3, table).worst_error(n=200)
        print(f"surrogate table: {table.t.size} exact solutions in {time.perf_counter() - t0:.1f} s; "
              f"worst error against the exact solver over 200 random points: {worst_abs * 1e3:.3f} mN "
              f"({100 * worst_rel:.3f} % of max(F, 2 gf))")
    return path


def build(dest: Path = ROOT / "dist", validate: bool = True) -> list[Path]:
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    if str(SRC) not in sys.path:
        sys.path.insert(0, str(SRC))
    from fmu_common import SURROGATE_TABLE

    built = []
    for name, (package, script, options) in TARGETS.items():
        with tempfile.TemporaryDirectory() as tmp:
            table = Path(tmp) / "res" / SURROGATE_TABLE
            table.parent.mkdir()
            shutil.copy(surrogate_table(), table)
            fmu = _builder(package).build_FMU(script, dest=tmp, project_files=PROJECT_FILES + [table], **options)
            target = dest / name
            shutil.move(str(fmu), target)
        built.append(target)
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
    ap.add_argument("--dest", default=str(ROOT / "dist"))
    args = ap.parse_args(argv)
    build(Path(args.dest))


if __name__ == "__main__":
    main()
