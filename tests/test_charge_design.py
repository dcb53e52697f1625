"""The charge circuit in harness design and harness linearize (issue 28, item 2's harness part).

References: the circuit's phi row in closed form for the cylinder (C = C0 (x1/L)^2, dC/dx1 = 2 C/x1; at rest
v = 0 and phi = u): d(dphi/dt)/dphi = -1/(R_s C), d/dv = -phi (dC/dx1)/C = -2 phi/x1, d/du = 1/(R_s C),
d/dx1 = 0; the DC gain, which without leakage is eq 32's (phi = u at DC), from the co-simulation pulses;
the physics core's own linearization against the FMU's model exchange.
"""
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from tubular_dea import TABLE3 as P

from harness import cli
from harness.analysis.linearize import linearize_circuit
from harness.control import design as design_fmu
from harness.fmus.catalog import FMU_PATHS

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("fmu", ["native", "python"])
def test_design_on_the_charge_circuit_has_its_closed_form_phi_row(built_fmus, fmu):
    rec = design_fmu.design(fmu, 2000.0, "cylinder", {"electrical_model": "charge", "R_series": 3e8})
    lin, x1 = rec["linearization"], rec["x_op_m"]
    C = 2.0 * math.pi * P.eps * P.R * P.L * (x1 / P.L) ** 2 / P.H
    assert lin["states"] == ["x1", "v", "phi"] and lin["electrical_model"] == "charge"
    assert lin["inv_rc"] == pytest.approx(1.0 / (3e8 * C), rel=1e-6)
    assert lin["phi_v"] == pytest.approx(-2.0 * 2000.0 / x1, rel=1e-6)
    assert abs(lin["phi_x1"]) < 1e-6 * abs(lin["phi_v"])
    assert rec["closed_loop_stable"] and rec["small_gain"]["robustly_stable"]
    # without leakage phi = u at DC: the DC gain is the rc circuit's, measured by co-simulation pulses
    rc = design_fmu.design(fmu, 2000.0, "cylinder")
    assert rec["plant_dc_mm_per_V"] == pytest.approx(rc["plant_dc_mm_per_V"], rel=1e-5)


def test_the_default_series_resistance_gives_eq31s_tau_at_2kV(built_fmus):
    # R_s (C + phi dC/dphi) = tau at the 2 kV rest point of the FMUs' default shape (the surrogate's), to the
    # default's five digits; the cylinder's C is 0.3 % larger there
    rec = design_fmu.design("native", 2000.0, "surrogate", {"electrical_model": "charge"})
    assert rec["linearization"]["inv_rc"] == pytest.approx(1.0 / P.tau, rel=2e-5)


def test_leakage_divides_the_dc_voltage(built_fmus):
    # phi/u = R_leak/(R_s + R_leak) at DC: with R_leak = R_s the membrane sees half the voltage, and the
    # rest position is the equilibrium for u/2 (the rc circuit's, at 1 kV)
    rs = 6.0781e8
    rec = design_fmu.design("native", 2000.0, "cylinder", {"electrical_model": "charge", "R_leak": rs})
    half = design_fmu.design("native", 1000.0, "cylinder")
    assert rec["x_op_m"] == pytest.approx(half["x_op_m"], abs=1e-12)


@pytest.mark.parametrize("shape", ["cylinder", "surrogate"])
def test_linearize_circuit_model_exchange_against_the_core(built_fmus, shape):
    res = linearize_circuit(FMU_PATHS["native_fmi3"], 2000.0, shape, "charge", {"R_leak": 1e12})
    assert res["states"] == ["x1", "v", "phi"]
    assert res["max_relative_difference_A"] < 1e-5 and res["max_relative_difference_B"] < 1e-6
    assert res["operating_point"]["x1_m"] == pytest.approx(res["operating_point"]["core_equilibrium_x1_m"],
                                                           abs=1e-9)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "harness", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)


def test_design_command_with_the_circuit_and_its_resistances(built_fmus):
    p = _cli("design", "--electrical-model", "charge", "--param", "R_leak=none", "--param", "R_series=3e8",
             "--json")
    assert p.returncode == 0, p.stderr[-1500:]
    rec = json.loads(p.stdout.strip().splitlines()[-1])
    assert rec["parameters"] == {"electrical_model": "charge", "R_leak": math.inf, "R_series": 3e8}
    assert rec["linearization"]["electrical_model"] == "charge"


@pytest.mark.parametrize("args,match", [
    (("design", "--electrical-model", "charge", "--param", "R_leak=0"), "R_leak = 0.0 is outside"),
    (("design", "--param", "R_bogus=1"), "R_bogus: not a parameter"),
    (("design", "--param", "R_series"), "expected NAME=VALUE"),
    (("linearize", "--param", "R_series=3e8"), "--param needs --electrical-model"),
])
def test_bad_circuit_arguments_are_clear_errors(built_fmus, capsys, args, match):
    assert cli.main(list(args)) == 2  # in this process: refused before any FMU is opened
    assert match in capsys.readouterr().out


@pytest.mark.parametrize("args,match", [
    (("design", "--electrical-model", "rc", "--param", "R_series=1e8"), "R_series is the charge circuit's"),
    (("design", "--param", "R_leak=1e11"), "R_leak is the charge circuit's"),
    (("design", "--electrical-model", "charge", "--voltage", "0"), "no control authority at u = 0 V: f3 = 0"),
])
def test_circuit_resistances_without_the_circuit_and_zero_volts_are_refused(built_fmus, capsys, args, match):
    assert cli.main(list(args)) == 2
    out = capsys.readouterr().out
    assert match in out and "pull-in" not in out


def test_the_design_file_names_its_resistances(built_fmus, tmp_path):
    assert design_fmu.run(voltage=2000.0, out=tmp_path, electrical_model="charge",
                          assignments=["R_series=3e8"]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["design_cylinder_2000V_charge_R_series=3e+08.json"]
    assert design_fmu.run(voltage=2000.0, out=tmp_path, electrical_model="charge") == 0
    assert "design_cylinder_2000V_charge.json" in {p.name for p in tmp_path.iterdir()}
