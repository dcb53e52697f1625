"""Every refusal names the parameter, its value and unit, and the likely mistake (issue 30, item 3).

The mistakes a new user makes: the paper's tables in millimetres, grams and
kilopascals (R = 8.2, H = 0.52, m = 20.04, mu = 76.5), a relative permittivity
for eps. Each is refused where the model cannot hold it (the aspect ratio
L/R, the thin wall H/R, no equilibrium) with the SI value it most likely
meant, in all four FMUs, and the paper's own SI values get no hint.
"""
import math
import subprocess
import sys

import pytest

from harness.fmus.catalog import FMU_PATHS
from harness.fmus.runner import CoSimFMU, InitializationRefused
from tubular_dea import TABLE1, TABLE3, Parameters
from tubular_dea.params import H_OVER_R_MAX, unit_hints

PAPER_UNITS = {"R": 8.2, "m": 20.04, "mu": 76.5}  # Table 3 and section 2.3 as printed (mm, g, kPa)
HINTS = ("R = 8.2 m: the FMU takes SI units; 8.2 looks like millimetres (R = 0.0082 m)",
         "mu = 76.5 Pa: the FMU takes SI units; 76.5 looks like kilopascals (mu = 76500 Pa)",
         "m = 20.04 kg: the FMU takes SI units; 20.04 looks like grams (m = 0.02004 kg)")


def test_the_papers_si_values_get_no_hint_and_its_printed_units_do():
    for p in (TABLE1, TABLE3):
        assert unit_hints({k: getattr(p, k) for k in ("R", "H", "L", "mu", "eps", "m")}) == []
    assert unit_hints(PAPER_UNITS) == list(HINTS)
    (eps,) = unit_hints({"eps": 4.7})
    assert "relative permittivity (eps = 4.16147e-11 F/m)" in eps  # 4.7 * 8.854e-12


def test_a_wall_thick_against_its_radius_is_refused_with_the_bound():
    Parameters(H=0.99 * H_OVER_R_MAX * TABLE3.R)  # just inside
    with pytest.raises(ValueError, match=r"H/R = 63.41 \(H = 0.52 m, R = 0.0082 m\) is above 0.2"):
        Parameters(H=0.52)


@pytest.mark.parametrize("kind", ("fmi3", "native", "native_fmi3"))
@pytest.mark.parametrize("params, named", [
    (PAPER_UNITS, HINTS),
    ({"H": 0.52}, ("H/R = 63.41", "H = 0.52 m: the FMU takes SI units; 0.52 looks like millimetres")),
    ({"L": 80.0}, ("aspect ratio L/R = 9756 (L = 80 m, R = 0.0082 m)", "80 looks like millimetres (L = 0.08 m)")),
    ({"mu": -1.0}, ("parameter mu must be", "-1", "Pa")),
])
def test_each_fmu_refuses_with_the_parameter_named(built_fmus, kind, params, named):
    with pytest.raises(InitializationRefused) as err:
        CoSimFMU(FMU_PATHS[kind], params, {"u": 0.0})
    for text in named:
        assert text in err.value.reason, err.value.reason


_SIMULATE = r"""
import sys
from fmpy import simulate_fmu
r = simulate_fmu(sys.argv[1], start_values={"R": 8.2, "m": 20.04, "mu": 76.5}, stop_time=0.1, output=["x1", "F_el"])
print(repr(float(r["x1"][-1])), repr(float(r["F_el"][-1])))
"""


def test_pythonfmus_fmi2_fmu_shows_a_fmpy_user_the_refusal(built_fmus):
    # pythonfmu's FMI 2.0 wrapper cannot answer fmi2Error at initialization: what a user of fmpy's defaults
    # sees is the reason on stderr, the logged Error (fmpy's logger prints it: the adapter forwards Warnings
    # and above with debug logging off, issue 37) and NaN outputs
    p = subprocess.run([sys.executable, "-c", _SIMULATE, str(FMU_PATHS["fmi2"])], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    *logged, last = p.stdout.strip().splitlines()
    x1, F = (float(v) for v in last.split())
    assert math.isnan(x1) and math.isnan(F)  # not x1 = 0.08, F_el = 0 that look like a result
    for text in HINTS:
        assert text in p.stderr, p.stderr
        assert any(line.startswith("[ERROR]") and text in line for line in logged), p.stdout


@pytest.mark.parametrize("kind", ("fmi2", "fmi3", "native", "native_fmi3"))
def test_a_load_in_grams_is_refused_even_where_the_model_has_an_equilibrium(built_fmus, kind):
    # the cylinder has one for 20.04 kg: stretch 96 (x1 = 7.67 m), which looked like a result before
    messages = []
    if kind == "fmi2":  # pythonfmu: no Error from initialization; every step refused instead
        with CoSimFMU(FMU_PATHS[kind], {"m": 20.04, "shape_model": "cylinder"}, logger=messages.append) as f:
            assert math.isnan(f.get("x1"))
    else:
        with pytest.raises(InitializationRefused):
            CoSimFMU(FMU_PATHS[kind], {"m": 20.04, "shape_model": "cylinder"}, logger=messages.append)
    text = " ".join(messages)
    assert "stretch x1/L = 95.89" in text and "beyond 6" in text and "20.04 looks like grams" in text, text


@pytest.mark.parametrize("kind", ("fmi3", "native", "native_fmi3"))
def test_a_value_that_looks_like_another_unit_is_said_at_initialization_even_when_accepted(built_fmus, kind):
    # eps = 4.7 holds at 0 V (the field is zero): accepted, with a warning that names it
    messages = []
    with CoSimFMU(FMU_PATHS[kind], {"eps": 4.7}, {"u": 0.0}, logger=messages.append) as f:
        f.step(1e-3)
        assert any(status == 1 and "parameters accepted, but eps = 4.7 F/m" in m and "relative permittivity" in m
                   for status, m in f.messages), f.messages
