"""Small helpers and constants shared by the harness commands (one place for each)."""
from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DIST = ROOT / "dist"
#: The FMUs that build_fmu.py writes, by kind.
FMU_PATHS = {"fmi2": DIST / "TubularDEA.fmu", "fmi3": DIST / "TubularDEA_fmi3.fmu",
             "native": DIST / "TubularDEA_native_fmi2.fmu", "native_fmi3": DIST / "TubularDEA_native_fmi3.fmu"}
#: The shape models the native FMU has (the exact shape solver is Python's only).
NATIVE_SHAPES = ("cylinder", "uniaxial", "surrogate")


def fmu_key(shape_model, choice="native"):
    """The FMU_PATHS name to run a shape model through: ``native`` where the native FMU has it, else ``fmi2``."""
    return "native" if choice == "native" and shape_model in NATIVE_SHAPES else "fmi2"


def fmu_for(shape_model, choice="native"):
    """The FMU to run a shape model through (:func:`fmu_key`)."""
    return FMU_PATHS[fmu_key(shape_model, choice)]

GF = 9.80665e-3  # N per gram-force
OUT = Path("out")

#: The paper's operating point (section 3.3: x3 = 2000 V) and the amplifier's range.
U_BIAS = 2000.0
U_MIN, U_MAX = 0.0, 10000.0


def ensure_fmus(quiet=False):
    """Build the FMUs with build_fmu.py (in a separate process) unless they are all in dist/."""
    if not all(p.exists() for p in FMU_PATHS.values()):
        subprocess.run([sys.executable, str(ROOT / "build_fmu.py")], check=True, cwd=ROOT,
                       stdout=subprocess.DEVNULL if quiet else None)
    return FMU_PATHS


def core_model(shape_model="cylinder", params=None, electrical_model="rc"):
    """The physics core's DynamicModel for a shape model; the surrogate reads the table build_fmu.py made."""
    from tubular_dea import TABLE3, DynamicModel

    kwargs = {}
    if shape_model == "surrogate":
        if str(ROOT) not in sys.path:
            sys.path.insert(0, str(ROOT))
        from build_fmu import surrogate_table

        kwargs["path"] = surrogate_table()
    return DynamicModel(params or TABLE3, shape_model, electrical_model, **kwargs)


def write_csv(path: Path, header, rows) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path


def pyplot():
    """matplotlib.pyplot with a non-interactive backend (no screen here)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
