"""Which FMU runs what: the one catalog of the four FMUs, their names, where they are, and what each can run.

Every command and module of the harness names an FMU by its kind (:data:`FMU_PATHS`'s keys):

=============== ============================== ===========================================================
kind            file                           what it is
=============== ============================== ===========================================================
``fmi2``        TubularDEA.fmu                 Python FMI 2.0 co-simulation (pythonfmu): every shape model
``fmi3``        TubularDEA_fmi3.fmu            Python FMI 3.0 co-simulation and model exchange (pythonfmu3)
``native``      TubularDEA_native_fmi2.fmu     native C99 FMI 2.0, co-simulation and model exchange
``native_fmi3`` TubularDEA_native_fmi3.fmu     native C99 FMI 3.0, co-simulation and model exchange
=============== ============================== ===========================================================

The native FMUs have every shape model but the exact shape solver (:data:`NATIVE_SHAPES`); the command
line's ``--fmu native|python`` is a *choice* (:func:`fmu_key` maps it, with the shape model, to a kind).
The hosts and the fuzzer address the same four by (implementation, FMI version) (:data:`BY_VERSION`) and by
:data:`FUZZ_NAMES`. The physics core's model for a shape model (the same physics without an FMU) is
:func:`harness.fmus.core.core_model`.

Standard library only: the hosts' and the fuzzer's child processes import it and start fast.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: The source tree (harness/ beside pyproject.toml), or None when the project is installed.
TREE = ROOT if (ROOT / "pyproject.toml").exists() else None
#: Where the FMUs are: dist/ of the source tree; installed, $TUBULAR_DEA_DIST or ./dist (``tubular-dea fmus``).
DIST = Path(os.environ.get("TUBULAR_DEA_DIST") or (TREE / "dist" if TREE else Path("dist")))
#: The FMUs that the build (tubular_dea_build, ``python build_fmu.py``) writes, by kind.
FMU_PATHS = {"fmi2": DIST / "TubularDEA.fmu", "fmi3": DIST / "TubularDEA_fmi3.fmu",
             "native": DIST / "TubularDEA_native_fmi2.fmu", "native_fmi3": DIST / "TubularDEA_native_fmi3.fmu"}
#: The shape models the native FMU has (the exact shape solver is Python's only).
NATIVE_SHAPES = ("cylinder", "uniaxial", "surrogate")
#: The command line's ``--fmu`` choices for the loops (the FMI 2.0 FMU of each implementation).
CHOICES = ("native", "python")
#: (implementation, FMI version) -> kind: how the hosts' table addresses the four FMUs.
BY_VERSION = {("python", 2): "fmi2", ("python", 3): "fmi3", ("native", 2): "native", ("native", 3): "native_fmi3"}
#: The fuzzer's names for the four FMUs (``harness fuzz --fmu NAME``) -> kind.
FUZZ_NAMES = {"python_fmi2": "fmi2", "python_fmi3": "fmi3", "native_fmi2": "native", "native_fmi3": "native_fmi3"}


def fmu_key(shape_model, choice="native"):
    """The kind to run a shape model through: ``native`` where the native FMU has it (and ``choice`` is
    native), else ``fmi2``."""
    return "native" if choice == "native" and shape_model in NATIVE_SHAPES else "fmi2"


def fmu_for(shape_model, choice="native"):
    """The FMU to run a shape model through (:func:`fmu_key`)."""
    return FMU_PATHS[fmu_key(shape_model, choice)]


def model_exchange_twin(path):
    """The FMU with model exchange for a co-simulation FMU's path: the FMU itself (the native ones and the
    Python FMI 3.0 one have both interfaces), or for the Python FMI 2.0 FMU (co-simulation only) its FMI 3.0
    sibling in the same folder."""
    path = Path(path)
    return path.with_name(FMU_PATHS["fmi3"].name) if path.name == FMU_PATHS["fmi2"].name else path


def ensure_fmus(quiet=False):
    """Build the FMUs (tubular_dea_build, in a separate process) unless they are all in DIST."""
    if not all(p.exists() for p in FMU_PATHS.values()):
        print(f"building the FMUs into {DIST} (first use: about a minute with the surrogate's table; "
              "`tubular-dea fmus --out DIR` builds them elsewhere, TUBULAR_DEA_DIST=DIR finds them there)",
              file=sys.stderr)
        build_fmus(DIST, quiet=quiet)
    return FMU_PATHS


def build_fmus(dest=None, quiet=False):
    """Build and validate every FMU into ``dest`` (default DIST) in a separate process: pythonfmu's builder
    imports the model module, which stays out of this one."""
    subprocess.run([sys.executable, "-m", "tubular_dea_build", "--dest", str(dest or DIST)], check=True,
                   stdout=subprocess.DEVNULL if quiet else None)
