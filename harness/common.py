"""Small helpers shared by the harness commands (one place for each): the output folder, file names, CSV,
plots; and the constants of :mod:`harness.constants`.

The FMU catalog (which FMU runs what, where the FMUs are) is :mod:`harness.fmus.catalog`, the physics
core's model :mod:`harness.fmus.core`.
"""
from __future__ import annotations

import csv
from pathlib import Path

from .constants import GF, U_BIAS, U_MAX, U_MIN  # noqa: F401 -- re-exported

#: Where the commands write (relative to the working directory).
OUT = Path("out")


def safe_name(name: str) -> str:
    """A file name from a scene's, controller's or experiment's name: letters, digits and ``._-`` kept, the
    rest ``_`` (the one sanitizer of the harness's output files)."""
    return "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in name)


def write_csv(path: Path, header, rows) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path


def pyplot():
    """matplotlib.pyplot with a non-interactive backend (no screen here)."""
    import matplotlib  # lazy: heavy, and only the commands that plot need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
