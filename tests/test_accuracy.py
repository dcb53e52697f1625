"""Work-precision study (issue 7)."""
import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.studies.accuracy import errors, pareto

ROOT = Path(__file__).resolve().parents[1]


def test_pareto_front_of_known_points():
    pts = [(1.0, 1e-3), (2.0, 1e-5), (3.0, 1e-4), (0.5, 1e-2), (4.0, 1e-6), (2.5, 1e-5)]
    assert sorted(pareto(pts)) == [0, 1, 3, 4]


def test_errors_against_a_reference_with_a_known_offset():
    t = np.linspace(0, 1, 101)
    ref = np.sin(t)
    emax, erms, efin = errors(t, ref + 1e-6 * t, t, ref)
    assert emax == pytest.approx(1e-6, rel=1e-9) and efin == pytest.approx(1e-6, rel=1e-9)
    assert erms == pytest.approx(1e-6 * np.sqrt(np.mean(t ** 2)), rel=1e-9)


def test_quick_sweep_writes_every_point(built_fmus):
    out = subprocess.run([sys.executable, "-m", "harness", "accuracy", "--quick"], cwd=ROOT,
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    with open(ROOT / "out" / "accuracy" / "points.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {"scene", "setting", "error_max_m", "error_rms_m", "error_final_m",
            "seconds_per_simulated_second"} <= set(rows[0])
    by = {(r["scene"], r["setting"]): r for r in rows}
    # the reference converged: tightening it once more changes x1 by less than 1e-12 m
    for scene in ("step", "closed 1 Hz", "large"):
        assert float(by[(scene, "reference check")]["error_max_m"]) < 1e-12
    # the surrogate sits between the cylinder and the exact solver in accuracy
    assert float(by[("large", "surrogate")]["error_max_m"]) < 1e-2 * float(by[("large", "cylinder")]["error_max_m"])
