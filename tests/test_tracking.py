"""Controller prototyping beyond the paper (issue 17): 2-DOF tracking and gain scheduling on the nonlinear FMU.

Brief loops on the native FMU (surrogate shape, the paper's sensor noise): the
feedforward's static inverse returns the FMU's own equilibrium voltage, the
2-DOF loops meet the issue's bounds (1 Hz: RMS error <= 10 % of the
amplitude, 0.003 Hz: <= 0.5 %), the scheduled PI keeps its margins and the
specification at every design point and on a step at 9 kV where the fixed
2 kV design overshoots, and a design point past pull-in is a clear error.
"""
import warnings

import pytest

from harness.analysis.plants import plant_from_linearization
from harness.control import schedule
from harness.loops.closed_loop import Experiment, run
from harness.constants import U_BIAS
from harness.fmus.catalog import FMU_PATHS
from harness.fmus.core import core_model
from harness.control.demo_controllers import controllers_for, design
from harness.control.feedforward import static_inverse
from harness.fmus.runner import CoSimFMU

SURROGATE = {"shape_model": "surrogate"}


@pytest.fixture(scope="module")
def fmu(built_fmus):
    return FMU_PATHS["native"]


@pytest.fixture(scope="module")
def two_dof(fmu):
    warnings.simplefilter("ignore")
    make, info = design("surrogate")
    return controllers_for(make, "fast", info, fmu, SURROGATE, ["PID eq40 + FF", "Hinf FMU + FF"]), info


@pytest.mark.parametrize("u", [1234.5, 4321.0, 8765.4])
def test_the_static_inverse_returns_the_fmus_equilibrium_voltage(fmu, u):
    inv = static_inverse(fmu, SURROGATE)
    with CoSimFMU(fmu, SURROGATE, {"u": u}) as f:  # the FMU's own equilibrium, off the table's nodes
        x = f.get("x1")
    assert inv(x) == pytest.approx(u, rel=1e-6)


def _loop(fmu, ctrl, exp):
    with CoSimFMU(fmu, SURROGATE, {"u": U_BIAS}) as plant:
        return run(plant, ctrl, exp, plant.get("x1"), U_BIAS)


@pytest.mark.parametrize("name", ["PID eq40 + FF", "Hinf FMU + FF"])
@pytest.mark.parametrize("frequency, duration, bound", [(1.0, 3.0, 0.10), (0.003, 3.0, 0.005)])
def test_two_dof_tracking_meets_the_bounds_with_sensor_noise(fmu, two_dof, name, frequency, duration, bound):
    ctrls, _ = two_dof
    exp = Experiment("sine", "sine", duration, 1e-4, frequency, noise_std=2e-6, seed=0)
    res = _loop(fmu, ctrls[name], exp)
    assert res.status == "ok"
    assert res.metrics()["rms_error_m"] <= bound * exp.amplitude
    assert res.u.min() >= 0.0 and res.u.max() <= 10000.0  # within the amplifier's limits
    # the feedback alone (today's best loop at 1 Hz tracks to 65 %): the feedforward does the work
    if frequency == 1.0:
        make, info = design("surrogate")
        fb = _loop(fmu, make("fast")["PI spec FMU"], exp)
        assert fb.metrics()["rms_error_m"] > 3 * res.metrics()["rms_error_m"]


def test_a_reference_past_the_amplifiers_strokes_is_clipped_and_the_run_says_so(fmu, two_dof):
    ctrls, _ = two_dof
    ctrl = ctrls["PID eq40 + FF"]
    exp = Experiment("deep sine", "sine", 2.0, 1e-3, 0.5, noise_std=0.0)  # 1 mm: below the 0 V rest position
    res = _loop(fmu, ctrl, exp)
    assert res.status == "ok"
    assert ctrl.inverse.clipped > 0


def test_the_scheduled_design_keeps_its_margins_and_the_specification_at_every_point(fmu):
    """Designed on the FMU's pulse-response linearizations (as the demo does), checked on the physics core's."""
    import control as ct

    points = schedule.design_points("surrogate", fmu_path=fmu)
    assert len(points) >= 5
    dm = core_model("surrogate")
    for V, x, gains, _ in points:
        x_core = dm.equilibrium(V)
        assert x == pytest.approx(x_core, rel=1e-9)
        G = plant_from_linearization(dm.jacobian(x_core, V))
        gm, pm, _, _, _, _ = ct.stability_margins(gains.tf() * G)
        assert gm > 3.0 and pm > 60.0, (V, gm, pm)
        info = ct.step_info(ct.feedback(gains.tf() * G, 1), SettlingTimeThreshold=0.02)
        assert info["SettlingTime"] < 2.0 and info["Overshoot"] < 0.5, (V, info)


def test_at_9_kV_the_scheduled_pi_keeps_the_specification_where_the_fixed_one_overshoots(fmu):
    from harness.loops.metrics import step_metrics

    ctrls = schedule.controllers(fmu, SURROGATE, bias=9000.0)
    exp = Experiment("step", "step", 3.0, 1e-4, 0.0, step_time=0.5, noise_std=2e-6, seed=0)
    out = {}
    for name, ctrl in ctrls.items():
        with CoSimFMU(fmu, SURROGATE, {"u": 9000.0}) as plant:
            x0 = plant.get("x1")
            res = run(plant, ctrl, exp, x0, 9000.0)
        out[name] = step_metrics(res, exp, x0)
    assert out["PI spec scheduled"]["settling_s"] < 2.0 and out["PI spec scheduled"]["overshoot"] < 0.01
    assert out["PI spec 2 kV (fixed)"]["overshoot"] > 0.05


@pytest.mark.fmu  # the native FMU and the surrogate's table (build products)
def test_a_design_point_past_pull_in_is_a_clear_error(built_fmus):
    with pytest.raises(ValueError, match="no design point at 13500 V"):
        schedule.design_points("surrogate", voltages=(2000.0, 13500.0))


def test_a_design_point_that_fails_for_another_reason_is_not_called_pull_in(monkeypatch):
    def broken(*args, **kwargs):
        raise TypeError("a coding error in the linearization")

    monkeypatch.setattr(schedule, "linearize_co_simulation", broken)
    with pytest.raises(TypeError, match="a coding error"):
        schedule.design_points("surrogate", voltages=(2000.0,), fmu_path="any.fmu")
