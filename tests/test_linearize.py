"""Linearization and frequency response of the FMU (issue 5)."""
import json
import math
import subprocess
import sys

import control as ct
import numpy as np
import pytest

from tubular_dea import TABLE3, DynamicModel

from harness.analysis import freqresp, linearize as L
from harness.fmus.catalog import ROOT


@pytest.fixture(scope="module")
def fmus(built_fmus):
    return built_fmus


@pytest.fixture(scope="module")
def cylinder(fmus):
    return L.linearize(*fmus, shape_model="cylinder")


def test_both_routes_agree_with_eq34_to_1e6(cylinder):
    a = cylinder["analytic"]
    for route in ("model_exchange", "co_simulation"):
        r = cylinder[route]
        for k in ("f1", "f2", "f3", "inv_rc"):
            assert r[k] == pytest.approx(a[k], rel=1e-6), (route, k)
    # Analytic values are the derivative of eq 34 (SI): f1 < 0 (a spring), f3 > 0 at phi > 0.
    assert a["f1"] < 0 and a["f3"] > 0


def test_exact_shape_reports_the_difference_the_shape_makes(fmus):
    res = L.linearize(*fmus, shape_model="exact")
    me, cs, a = res["model_exchange"], res["co_simulation"], res["analytic"]
    # The two FMI routes agree with each other and with the solver's implicit derivative ...
    for k in ("f1", "f3"):
        assert cs[k] == pytest.approx(me[k], rel=1e-5)
        assert me[k] == pytest.approx(res["shape_model_gradient"][k], rel=1e-6)
    # ... and the full shape is softer and has half the voltage gain of eq 34.
    assert 0.7 < me["f1"] / a["f1"] < 0.9
    assert 0.4 < me["f3"] / a["f3"] < 0.6


def test_command_prints_one_json_object_with_the_required_keys(fmus, tmp_path):
    out = subprocess.run([sys.executable, "-m", "harness", "linearize", "--json"], capture_output=True,
                         text=True, check=True, cwd=str(ROOT))  # not harness/: its control/ shadows python-control
    data = json.loads(out.stdout)
    assert {"operating_point", "analytic", "model_exchange", "co_simulation"} <= set(data)
    for key in ("analytic", "model_exchange", "co_simulation"):
        assert set(data[key]) == {"f1", "f2", "f3", "inv_rc"}
    assert data["paper"]["printed_analytic_eq35_37"] == {"f1": -870.0983, "f3": 0.3093}


def test_export_and_load_give_python_control_objects(cylinder, tmp_path):
    from tubular_dea import Linearization

    lin = Linearization(**cylinder["model_exchange"])
    path = L.export(lin, tmp_path / "lin.json", cylinder["operating_point"])
    ss, tf, lin2 = L.load(path)
    assert lin2 == lin
    w = np.logspace(-1, 2, 50)
    np.testing.assert_allclose(ss(1j * w).ravel(), tf(1j * w).ravel(), rtol=1e-9)
    # DC gain of eq 33: f3/(-f1) (m/V).
    assert ct.dcgain(ss) == pytest.approx(lin.f3 / -lin.f1, rel=1e-9)


def test_small_amplitude_sweep_matches_the_linearization(fmus):
    lin, _, _ = L.linearize_model_exchange(fmus[1])
    freqs = [0.05, 0.7, 4.0]
    ref, _ = freqresp.linear_reference(lin, freqs)
    for f, g_ref in zip(freqs, ref):
        g, _, h2 = freqresp.sweep_point(fmus[0], f, 20.0)
        assert abs(g) == pytest.approx(abs(g_ref), rel=1e-3)
        assert math.degrees(abs(np.angle(g / g_ref))) < 0.1
        assert h2 < 0.01


def test_large_amplitude_sweep_shows_the_phi_squared_nonlinearity(fmus):
    # phi^2 = u0^2 + 2 u0 du sin + du^2 sin^2: a second harmonic of du/(4 u0) in the force
    # and a mean shift of du^2/2 in phi^2.
    g, mean, h2 = freqresp.sweep_point(fmus[0], 0.05, 1500.0)
    assert h2 == pytest.approx(1500.0 / (4 * L.U0), rel=0.05)
    x_eq = DynamicModel(TABLE3).equilibrium(L.U0)
    x_mean_static = DynamicModel(TABLE3).equilibrium(math.sqrt(L.U0 ** 2 + 1500.0 ** 2 / 2))
    assert mean - x_eq == pytest.approx(x_mean_static - x_eq, rel=0.05)
