"""Small helpers shared by the harness commands."""
from __future__ import annotations

import csv
from pathlib import Path

GF = 9.80665e-3  # N per gram-force
OUT = Path("out")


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
