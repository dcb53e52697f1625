"""Controllers and closed loops (issue 4)."""
import math

import control as ct
import numpy as np
import pytest

from tubular_dea import TABLE3, DynamicModel

from harness.analysis.plants import paper_plant, plant_from_linearization
from harness.control import controllers as C
from harness.constants import U_BIAS
from harness.control.demo_controllers import design
from harness.loops.closed_loop import Experiment, LinearPlant, rms, run
from harness.fmus.runner import CoSimFMU


@pytest.fixture(scope="module")
def fmu2(built_fmus):
    return built_fmus[0]


def test_rms_of_eq45_on_signals_with_known_rms():
    t = np.arange(0, 10, 1e-3)  # ten whole periods of 1 Hz
    assert rms(3.0 * np.sin(2 * np.pi * t)) == pytest.approx(3.0 / math.sqrt(2), rel=1e-9)
    assert rms(np.full(7, -2.5)) == 2.5
    sq = np.where((t % 1.0) < 0.5, 1.0, -1.0)
    assert rms(2 * sq) == pytest.approx(2.0)


def test_synthesis_on_eq38_reproduces_eq43():
    G = paper_plant()
    K, Kr, g_opt, g = C.hinf_mixsyn(G)
    w = np.logspace(-2, 2, 400)
    K43 = C.paper_K_eq43()
    assert np.max(np.abs(np.abs(K(1j * w)) / np.abs(K43(1j * w)) - 1)) < 0.02
    M = C.small_gain(K, G)["M_inf"]
    assert M == pytest.approx(2778.86, rel=1e-3)
    # The printed controller itself gives the printed norm, and the small-gain test of section 4.2 holds.
    sg = C.small_gain(K43, G)
    assert sg["M_inf"] == pytest.approx(2778.86, rel=1e-3)
    assert sg["bound"] == pytest.approx(14285.71, rel=1e-4) and sg["robustly_stable"]
    # Reduced to order 2: the integrator-like pole of eq 44 at -0.000628.
    assert min(abs(np.real(Kr.poles()))) == pytest.approx(0.000628, rel=1e-2)


def test_loop_runner_equals_python_control_simulation_of_the_discretized_loop():
    ts = 1e-3
    G_mm = paper_plant()  # mm/V
    G_m = G_mm * 1e-3  # the runner measures metres
    ctrl = C.DiscreteController("Hinf eq44", K=C.paper_Kr_eq44(), ts=ts)
    exp = Experiment("sine", "sine", 3.0, amplitude=1e-4, frequency=0.5, noise_std=0.0)
    res = run(LinearPlant(G_m, ts), ctrl, exp, x_op=0.0, u_bias=0.0, ts=ts)
    # python-control: the same discrete loop, e = r - y, y = Gd(z) Kd(z) e with a one-sample
    # measurement-to-actuation structure (y_k depends on u up to k-1: Gd strictly proper).
    # State space throughout: the transfer-function route loses digits on eq 44's near-integrator.
    Gd = ct.c2d(ct.ss(G_mm), ts, method="zoh")
    Kd = ct.c2d(ct.ss(C.paper_Kr_eq44()), ts, method="tustin")
    cl = ct.feedback(Gd * Kd, 1)
    r_mm = 1e3 * res.r
    y = ct.forced_response(cl, T=res.t, U=r_mm).outputs
    np.testing.assert_allclose(1e3 * res.y, y, rtol=0, atol=1e-9 * np.max(np.abs(y)) + 1e-15)
    u = ct.forced_response(ct.feedback(Kd, Gd), T=res.t, U=r_mm).outputs
    np.testing.assert_allclose(res.u, u, rtol=1e-9, atol=1e-9)


def test_paper_performance_gains_make_the_loop_four_orders_slower():
    G = paper_plant()
    ok = ct.step_info(ct.feedback(C.pid_eq40().tf() * G, 1))
    slow = ct.step_info(ct.feedback(C.pid_eq40().scaled(C.PID_GAIN["fast"]).tf() * G, 1))
    assert ok["SettlingTime"] < 2.0 and ok["Overshoot"] < 0.5  # the paper's spec, at unit gain
    assert slow["SettlingTime"] > 1000.0


def test_pi_tuned_to_spec_on_the_fmu_linearization():
    dm = DynamicModel(TABLE3, "cylinder")
    x = dm.equilibrium(2000.0)
    G = plant_from_linearization(dm.jacobian(x, 2000.0))
    info = ct.step_info(ct.feedback(C.pid_for_spec(G).tf() * G, 1), SettlingTimeThreshold=0.02)
    assert info["SettlingTime"] < 2.0 and info["Overshoot"] < 0.5


@pytest.mark.parametrize("shape_model", ["cylinder", "exact"])
def test_closed_loops_through_the_fmu_are_stable_and_track(fmu2, shape_model):
    make, info = design(shape_model)
    ctrls = make("slow")
    exp = Experiment("sine 0.05 Hz", "sine", 6.0, amplitude=1e-4, frequency=0.05, noise_std=2e-6,
                     taps=(3.0,))
    for name in ("PI spec FMU", "Hinf FMU", "PID eq40"):
        with CoSimFMU(fmu2, {"shape_model": shape_model}, {"u": U_BIAS}) as plant:
            res = run(plant, ctrls[name], exp, info["x_op_m"], U_BIAS)
        assert res.status == "ok"
        late = res.t > 4.0  # after the tap has been rejected
        # Tracking: RMS error well below the amplitude (0.1 mm) -- under 10 um.
        assert rms(res.error[late]) < 1e-5, (name, rms(res.error[late]))
