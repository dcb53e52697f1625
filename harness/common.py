"""Small helpers and constants shared by the harness commands (one place for each)."""
from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The source tree (harness/ beside pyproject.toml), or None when the project is installed.
TREE = ROOT if (ROOT / "pyproject.toml").exists() else None
#: Where the FMUs are: dist/ of the source tree; installed, $TUBULAR_DEA_DIST or ./dist (``tubular-dea fmus``).
DIST = Path(os.environ.get("TUBULAR_DEA_DIST") or (TREE / "dist" if TREE else Path("dist")))
#: The FMUs that the build (tubular_dea_build, ``python build_fmu.py``) writes, by kind.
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
    """Build the FMUs (tubular_dea_build, in a separate process) unless they are all in DIST."""
    if not all(p.exists() for p in FMU_PATHS.values()):
        build_fmus(DIST, quiet=quiet)
    return FMU_PATHS


def build_fmus(dest=None, quiet=False):
    """Build and validate every FMU into ``dest`` (default DIST) in a separate process: pythonfmu's builder
    imports the model module, which stays out of this one."""
    subprocess.run([sys.executable, "-m", "tubular_dea_build", "--dest", str(dest or DIST)], check=True,
                   stdout=subprocess.DEVNULL if quiet else None)


def core_model(shape_model="cylinder", params=None, electrical_model="rc"):
    """The physics core's DynamicModel for a shape model; the surrogate reads the table build_fmu.py made."""
    from tubular_dea import TABLE3, DynamicModel

    kwargs = {}
    if shape_model == "surrogate":
        from tubular_dea_build.fmus import surrogate_table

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
