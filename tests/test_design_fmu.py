"""python -m harness design: the FMU's own linearization, the mixsyn design and its checks (issue 17, item 3)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from tubular_dea import TABLE3, analytic_linearization

from harness.control import design as design_fmu

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("fmu", ["native", "python"])
def test_design_at_2kV_rests_on_eq34s_linearization(built_fmus, fmu):
    rec = design_fmu.design(fmu, 2000.0, "cylinder")
    lin = analytic_linearization(TABLE3, rec["x_op_m"] / TABLE3.L, 2000.0)  # eq 34, a closed form
    for k in ("f1", "f3", "inv_rc"):
        assert rec["linearization"][k] == pytest.approx(getattr(lin, k), rel=1e-6), k
    assert rec["closed_loop_stable"] and rec["margins_reduced"]["phase_margin_deg"] > 30.0
    assert len(rec["hinf_reduced"]["den"]) == 3 and rec["hinf"]["gamma_used"] > rec["hinf"]["gamma_opt"]
    assert rec["small_gain"]["robustly_stable"]


def test_a_point_past_pull_in_is_a_clear_error(built_fmus, tmp_path):
    p = subprocess.run([sys.executable, "-m", "harness", "design", "--voltage", "14000", "--shape-model",
                        "surrogate"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "no static equilibrium" in p.stdout and "pull-in" in p.stdout
    with pytest.raises(design_fmu.DesignError, match="native FMU has no 'exact'"):
        design_fmu.design("native", 2000.0, "exact")


def test_command_writes_one_json_record(built_fmus):
    p = subprocess.run([sys.executable, "-m", "harness", "design", "--voltage", "6000", "--json"], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-1500:]
    rec = json.loads(p.stdout.strip().splitlines()[-1])
    assert rec["voltage_V"] == 6000.0 and rec["fmu"] == "TubularDEA_native_fmi2.fmu"
    assert json.loads((ROOT / "out" / "design" / "design_cylinder_6000V.json").read_text()) == rec


def test_the_poles_keep_their_imaginary_parts(built_fmus):
    # against an independent representation: the roots of the reduced controller's denominator (the same
    # record's transfer function); before, the real parts alone made a complex pair look like a double pole
    import numpy as np

    rec = design_fmu.design("native", 3000.0, "cylinder")
    reported = [complex(re, im) for re, im in rec["hinf_reduced"]["poles"]]  # sorted by (real, imag)
    roots = sorted(np.roots(rec["hinf_reduced"]["den"]), key=lambda p: (p.real, p.imag))
    assert np.allclose(reported, roots, rtol=1e-6, atol=1e-9)
    full = [complex(re, im) for re, im in rec["hinf"]["poles"]]
    assert any(p.imag != 0.0 for p in full)  # the full controller has a complex pair at 3 kV
    assert all(min(abs(p.conjugate() - q) for q in full) < 1e-9 * max(1.0, abs(p)) for p in full)  # pairs


@pytest.mark.parametrize("fmu", ["missing.fmu", "README.md"])
def test_an_fmu_path_that_is_no_fmu_is_a_clear_error(fmu):
    p = subprocess.run([sys.executable, "-m", "harness", "design", "--fmu", fmu], cwd=ROOT, capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 2 and "not an FMU file" in p.stdout and "Traceback" not in p.stderr
