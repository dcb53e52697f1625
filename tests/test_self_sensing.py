"""Self-sensing (issue 28, items 3-4): the static inverse of C_mem, the Kalman filter on the capacitance, the
paper's loops closed on them, and the scene errors.

References: the cylinder's closed form C = 2 pi eps R L (x1/L)^2/H inverted; the FMU's equilibria that the
table was not built from; the Kalman filter's error by the linear theory (the sensor's noise through the
filter's error dynamics, a Lyapunov equation, and the forces the filter does not know), with the spread of
a sample RMS over the run as the tolerance.
"""
import math
import shutil
import zipfile

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov

from tubular_dea import TABLE3 as P

from harness.fmus.catalog import FMU_PATHS
from harness.fmus.runner import CoSimFMU
from harness.scenes import SCENES_DIR, SceneError, load, parse, run_scene, signal_path
from harness.scenes.run import scene_sensing
from harness.sensing import CapacitanceSensor, KalmanObserver, SensingError, StaticInverse, check_capacitance
from harness.sensing import self_sensing
from harness.studies.self_sensing_study import predicted_kalman_rms

C_REST = 2.0 * math.pi * P.eps * P.R * P.L / P.H  # the undeformed cylinder's capacitance


@pytest.fixture(scope="module")
def cylinder_inverse(built_fmus):
    return StaticInverse.from_fmu(FMU_PATHS["native"], {"shape_model": "cylinder"})


def test_static_inverse_is_the_cylinders_closed_form(cylinder_inverse):
    # x1 = L sqrt(C H/(2 pi eps R L)) at (C, phi) between the table's rows and knots. The splines' own error
    # bound, 5/384 h^4 max|x1''''| with knots 3 pF apart on 470 pF, is 2e-12 m; 1e-8 m is 1/1700 of the
    # position noise of one estimate (17 um): the table costs the sensor nothing.
    rng = np.random.default_rng(28)
    inv = cylinder_inverse
    for _ in range(200):
        k = rng.integers(0, len(inv.rows))
        phi = float(np.clip(inv.phi[k] + rng.uniform(-200.0, 200.0), 0.0, 10e3))
        knots = inv.rows[k][1]
        C = float(rng.uniform(knots[1], knots[-2]))
        assert inv(C, phi) == pytest.approx(P.L * math.sqrt(C / C_REST), abs=1e-8)


def test_static_inverse_of_the_full_shape_at_equilibria_it_was_not_built_from(built_fmus):
    # the surrogate's C depends on phi as well: the inverse at (C, phi) of equilibria between the table's
    # voltages and loads gives their x1 to 0.1 um (1/340 of one estimate's 34 um) over 0.3-9.8 kV
    fmu = FMU_PATHS["native"]
    inv = StaticInverse.from_fmu(fmu, {"shape_model": "surrogate"})
    for u, F in ((330.0, 0.081), (2250.0, 0.033), (2250.0, -0.071), (5125.0, -0.11), (8730.0, 0.011), (9800.0, 0.12)):
        with CoSimFMU(fmu, {"shape_model": "surrogate"}, {"u": u, "F_ext": F}) as f:
            phi, x1, C = f.get("phi", "x1", "C_mem")
        assert inv(C, phi) == pytest.approx(x1, abs=1e-7), (u, F)
    # and at a fixed x1 the voltage matters: the row of 0 V read at 6 kV would be millimetres off
    with CoSimFMU(fmu, {"shape_model": "surrogate"}, {"u": 6000.0}) as f:
        phi, x1, C = f.get("phi", "x1", "C_mem")
    assert abs(inv(C, 0.0) - x1) > 1e-3


def test_kalman_output_row_is_the_cylinders_dC_dx1(built_fmus):
    s = CapacitanceSensor()
    ob = KalmanObserver.from_fmu(FMU_PATHS["native"], 2000.0, {"shape_model": "cylinder"}, s.noise_F, 2, 1e-3)
    # C = C0 (x1/L)^2: dC/dx1 = 2 C/x1, independent of v and phi
    assert ob.C_op == pytest.approx(C_REST * (ob.x_op / P.L) ** 2, rel=1e-12)
    assert ob.Cy[ob.names.index("x1")] == pytest.approx(2.0 * ob.C_op / ob.x_op, rel=1e-7)
    assert abs(ob.Cy[ob.names.index("phi")]) < 1e-9 * ob.Cy[ob.names.index("x1")]
    assert ob.mass == pytest.approx(P.m, rel=1e-9)


def _rms_spread(ob, n_corrections):
    """The relative standard deviation of a sample RMS of the noise's x1 error over ``n_corrections``
    corrections (Gaussian: var(mean e^2)/E[e^2]^2 = (2/n) sum_j rho_j^2 over all lags, rho_j the error's
    autocorrelation at the corrections, from the same Lyapunov solution), half of it for the RMS."""
    K = np.eye(len(ob.names)) - np.outer(ob.M, ob.Cy)
    S = solve_discrete_lyapunov(K @ ob.AN, ob.R * np.outer(ob.M, ob.M))
    rho, Pj, j = [], S, 0
    while j < 10_000:
        rho.append(Pj[ob.ix, ob.ix] / S[ob.ix, ob.ix])
        if abs(rho[-1]) < 1e-6:
            break
        Pj, j = K @ ob.AN @ Pj, j + 1
    r = np.array(rho)
    return 0.5 * math.sqrt(2.0 / n_corrections * (1.0 + 2.0 * np.sum(r[1:] ** 2)))


#: The paper's scenes, shortened where they are long (the 0.003 Hz sines keep their first tap at 20 s).
PAPER = [("paper_step.toml", 5.0), ("paper_step_taps.toml", 5.0), ("paper_sine_1Hz.toml", 10.0),
         ("paper_sine_1Hz_taps.toml", 10.0), ("paper_sine_0.003Hz_taps.toml", 25.0)]


@pytest.mark.parametrize("name,duration", PAPER)
def test_kalman_estimate_error_is_bounded_on_the_papers_scenes(built_fmus, tmp_path, name, duration):
    scene = load(SCENES_DIR / name).with_changes(**{
        "duration": duration, "fmu": "native", "control.controllers": ["PID eq40"],
        "sensor.kind": "capacitance", "sensor.estimator": "kalman"})
    rec = run_scene(scene, out=tmp_path)[0]
    assert rec["status"] == "ok" and rec["sensor"] == "capacitance/kalman"
    ob = scene_sensing(scene).observer  # the same design the run used, for its theory
    predicted = predicted_kalman_rms(ob, scene.experiment())
    spread = _rms_spread(ob, duration / (ob.every * ob.ts))
    # within three standard deviations of a sample RMS: above, of the prediction with the forces the filter
    # does not know (the electrostatic curvature for the voltage the reference asks for: more than the 1 Hz
    # loops, which do not track, apply); below, of the sensor noise's part alone (the rest adds to it)
    measured = rec["estimate_rms_error_m"]
    assert (1.0 - 3.0 * spread) * ob.noise_rms() <= measured <= (1.0 + 3.0 * spread) * predicted
    # and far better than one estimate alone (17 um), by the filter; the loop still tracks
    assert rec["estimate_rms_error_m"] < 0.5 * CapacitanceSensor().noise_F / ob.Cy[ob.ix]
    assert rec["rms_error_m"] < 1.2 * scene["control.amplitude"]


def test_static_estimate_error_is_one_estimates_noise(built_fmus, tmp_path):
    # the static inverse holds each estimate: its error is the noise over dC/dx1 (the cylinder's 2 C/x1)
    scene = load(SCENES_DIR / "paper_step.toml").with_changes(**{
        "duration": 3.0, "fmu": "native", "control.controllers": ["Hinf eq44"], "sensor.kind": "capacitance",
        "sensor.estimator": "static"})
    rec = run_scene(scene, out=tmp_path)[0]
    assert rec["status"] == "ok"
    with CoSimFMU(FMU_PATHS["native"], {"shape_model": "cylinder"}, {"u": 2000.0}) as f:
        x1, C = f.get("x1", "C_mem")
    expected = CapacitanceSensor().noise_F / (2.0 * C / x1)
    n = 3.0 / 2e-3  # independent estimates
    assert rec["estimate_rms_error_m"] == pytest.approx(expected, rel=3.0 / math.sqrt(2.0 * n) + 0.01)


# -- the scene's sensor and circuit keys, and their errors ------------------------------------------------------
def _scene(**sections):
    data = {"name": "s", "duration": 1.0, "control": {"controllers": ["PID eq40"]}}
    for k, v in sections.items():
        data.setdefault(k, {}).update(v)
    return data


@pytest.mark.parametrize("sensor,match", [({"kind": "sonar"}, "sensor.kind = 'sonar'.*laser, capacitance"),
                                          ({"kind": "capacitance", "estimator": "ekf"}, "sensor.estimator"),
                                          ({"capacitance_noise": -1e-12}, "capacitance_noise"),
                                          ({"rate": 0.0}, "sensor.rate")])
def test_bad_sensor_keys_are_scene_errors(sensor, match):
    with pytest.raises(SceneError, match=match):
        parse(_scene(sensor=sensor))


def test_capacitance_sensor_in_an_open_loop_scene_is_an_error():
    with pytest.raises(SceneError, match="a sensor closes a loop"):
        parse({"name": "open", "sensor": {"kind": "capacitance"}})


def test_circuit_resistances_in_scenes():
    s = parse(_scene(plant={"electrical_model": "charge", "R_series": 3e8, "R_leak": "none"}))
    assert s.fmu_parameters()["R_series"] == 3e8 and s.fmu_parameters()["R_leak"] == math.inf
    assert parse(_scene(plant={"electrical_model": "charge", "R_leak": 1e11})).fmu_parameters()["R_leak"] == 1e11
    for bad, match in ((-1.0, "R_series = -1.0"), (0.0, "R_series = 0.0")):
        with pytest.raises(SceneError, match=match):
            parse(_scene(plant={"electrical_model": "charge", "R_series": bad}))
    with pytest.raises(SceneError, match="R_leak = 0"):
        parse(_scene(plant={"electrical_model": "charge", "R_leak": 0}))
    with pytest.raises(SceneError, match="R_leak.*charge circuit's.*'rc'"):
        parse(_scene(plant={"R_leak": 1e11}))


def test_an_fmu_without_C_mem_is_a_scene_error_before_any_step(built_fmus, tmp_path):
    # an older build: the native FMU with its C_mem output renamed away in the model description
    old = tmp_path / "old.fmu"
    with zipfile.ZipFile(FMU_PATHS["native"]) as src, zipfile.ZipFile(old, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'name="C_mem"', b'name="C_old"')
            dst.writestr(item, data)
    scene = parse({**_scene(plant={"shape_model": "cylinder"}, sensor={"kind": "capacitance"}), "fmu": "native"})
    with pytest.raises(SceneError, match="has no output C_mem.*rebuild"):
        run_scene(scene, out=tmp_path, fmus={**FMU_PATHS, "native": old})
    assert not list(tmp_path.glob("*.csv"))  # nothing ran


def test_a_shape_model_without_capacitance_is_a_clear_error(built_fmus, monkeypatch):
    # no shipped shape model lacks one; a model whose C_mem reads NaN at its equilibrium is refused
    class NoCapacitance(CoSimFMU):
        def get(self, *names):
            return math.nan if names == ("C_mem",) else super().get(*names)

    monkeypatch.setattr(self_sensing, "CoSimFMU", NoCapacitance)
    with pytest.raises(SensingError, match="cylinder shape model.*gives no capacitance"):
        check_capacitance(FMU_PATHS["native"], {"shape_model": "cylinder"}, 2000.0)


def test_charge_scene_closes_the_loop(built_fmus, tmp_path):
    # the charge circuit at its default R_series has eq 31's tau at 2 kV: the loop tracks as with rc, here on
    # the capacitance as well; with leakage the tube rests elsewhere and the loop holds about that rest
    base = load(SCENES_DIR / "paper_step.toml").with_changes(**{"duration": 3.0, "fmu": "native",
                                                               "control.controllers": ["PID eq40"]})
    rc = run_scene(base, out=tmp_path)[0]
    charge = run_scene(base.with_changes(**{"plant.electrical_model": "charge", "plant.R_leak": "none",
                                            "sensor.kind": "capacitance"}), out=tmp_path)[0]
    leaky = run_scene(base.with_changes(**{"plant.electrical_model": "charge", "plant.R_leak": 1e11}), out=tmp_path)[0]
    assert rc["status"] == charge["status"] == leaky["status"] == "ok"
    assert charge["rms_error_m"] == pytest.approx(rc["rms_error_m"], rel=0.05)
    assert leaky["rms_error_m"] == pytest.approx(rc["rms_error_m"], rel=0.05)
    shutil.rmtree(tmp_path, ignore_errors=True)


def test_the_shipped_self_sensing_scene_runs(built_fmus, tmp_path):
    scene = load(SCENES_DIR / "selfsense_step.toml").with_changes(duration=1.5)
    recs = run_scene(scene, out=tmp_path)
    assert [r["sensor"] for r in recs] == ["capacitance/kalman"] * 2 and all(r["status"] == "ok" for r in recs)
    header = signal_path(tmp_path, scene, "PID eq40").read_text().splitlines()[0]
    assert header.endswith("y_seen_m")


# -- the estimators on a model that is not the plant, and a useless sensor -------------------------------------
def _step_scene(estimator, **sensor):
    return load(SCENES_DIR / "paper_step_taps.toml").with_changes(**{
        "duration": 4.0, "fmu": "native", "control.controllers": ["PID eq40"], "sensor.kind": "capacitance",
        "sensor.estimator": estimator, **{f"sensor.{k}": v for k, v in sensor.items()}})


@pytest.fixture(scope="module")
def one_estimate_noise(built_fmus):
    """The position noise of one 0.2 pF estimate, 0.2 pF/(2 C/x1), at the cylinder's 2 kV rest (m)."""
    with CoSimFMU(FMU_PATHS["native"], {"shape_model": "cylinder"}, {"u": 2000.0}) as f:
        x1, C = f.get("x1", "C_mem")
    return CapacitanceSensor().noise_F / (2.0 * C / x1), x1


def test_kalman_filter_needs_its_sensor(built_fmus, tmp_path, one_estimate_noise):
    # a filter that could predict the position from the commands alone would not care about the sensor. With
    # the noise x1000 (200 pF, 40 % of C) it must do worse than one estimate of the real sensor (it has no
    # better source of the position than the measurement: its random-walk force lets the model drift), and
    # several times worse than itself with the real sensor
    nominal = run_scene(_step_scene("kalman"), out=tmp_path)[0]
    useless = run_scene(_step_scene("kalman", capacitance_noise=2e-10), out=tmp_path)[0]
    assert nominal["estimate_rms_error_m"] < 0.6 * one_estimate_noise[0]
    assert useless["estimate_rms_error_m"] > one_estimate_noise[0]
    assert useless["estimate_rms_error_m"] > 3.0 * nominal["estimate_rms_error_m"]


def test_kalman_filter_on_a_mismatched_mechanical_model(built_fmus, tmp_path, one_estimate_noise):
    # the load 10 % heavier and the modulus 10 % lower in the filter's model: the model's rest position is
    # half a millimetre off, yet the capacitance map is exact, so the DC comes from the measurement: the estimate
    # stays better than one estimate alone
    mp = {"m": 1.1 * P.m, "mu": 0.9 * P.mu}
    rec = run_scene(_step_scene("kalman", observer_parameters=mp), out=tmp_path)[0]
    assert rec["status"] == "ok" and rec["estimate_rms_error_m"] < one_estimate_noise[0]
    # without the filter's force state it would trust its model at DC, whose rest is far outside the noise
    scene = _step_scene("kalman", observer_parameters=mp)
    s = self_sensing.build(FMU_PATHS["native"], scene.fmu_parameters(), 2000.0, 1e-3, "kalman",
                           model_params=mp, bias_force=0.0)
    x_model = s.observer.x_op
    assert abs(x_model - one_estimate_noise[1]) > 10.0 * one_estimate_noise[0]


def test_static_inverse_on_a_wrong_permittivity_is_off_by_the_closed_form(built_fmus, tmp_path, cylinder_inverse):
    # the cylinder's C = C0 (x1/L)^2 with eps 5 % high in the model: the inverse reads x1/sqrt(1.05)
    inv = StaticInverse.from_fmu(FMU_PATHS["native"], {"shape_model": "cylinder", "eps": 1.05 * P.eps},
                                 voltages=np.linspace(0.0, 4000.0, 5))
    for phi, C in ((row[0], row[4]) for row in inv.rows):  # each row's middle capacitance
        x1 = P.L * math.sqrt(C / C_REST)  # the plant's position for that capacitance
        assert inv(C, phi) == pytest.approx(x1 / math.sqrt(1.05), abs=1e-8)
        assert x1 - inv(C, phi) > 1.5e-3  # 2 mm: a hundred estimates' noise, straight into the position


def test_static_estimates_past_the_table_are_clipped_and_counted(cylinder_inverse):
    class Plant:
        def get(self, *names):
            return (1e-6, 2000.0)  # a microfarad: far past the table

    s = self_sensing.SelfSensing(CapacitanceSensor(0.0), "static", 1e-3, inverse=cylinder_inverse)
    s.start(Plant(), 10)
    lo, hi = cylinder_inverse.x_range
    assert s.read(0) == hi and s.clipped == 1
    # the table's x1 range is its equilibria's: about the 0 V and 10 kV rests, +-1.6 mm of the force sweep
    assert P.L < lo < hi < 2.0 * P.L


@pytest.mark.parametrize("sensor,match", [
    ({"kind": "capacitance", "capacitance_noise": 0.2}, "looks like picofarads"),
    ({"kind": "laser", "estimator": "static"}, "sensor.estimator.*capacitance sensor's.*ignored"),
    ({"capacitance_noise": 2e-13}, "sensor.capacitance_noise.*ignored"),
    ({"rate": 500.0}, "sensor.rate.*ignored"),
    ({"kind": "capacitance", "noise": 2e-6}, "sensor.noise.*laser sensor's.*ignored"),
    ({"kind": "capacitance", "rate": 300.0}, "sensor.rate = 300.0.*1000, 500, 333.333"),
    ({"kind": "capacitance", "rate": 1e6}, "sensor.rate = 1000000.0.*whole number"),
    ({"kind": "capacitance", "observer_parameters": {"m_load": 0.02}}, "m_load: not a parameter"),
    ({"kind": "capacitance", "observer_parameters": {"m": -1.0}}, "m = -1.0 is outside"),
])
def test_sensor_keys_that_would_be_ignored_or_misread_are_scene_errors(sensor, match):
    with pytest.raises(SceneError, match=match):
        parse(_scene(sensor=sensor))
    assert parse(_scene(sensor={"kind": "capacitance", "rate": 250.0}))["sensor.rate"] == 250.0
