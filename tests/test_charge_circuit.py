"""The charge circuit (issue 28, item 2): dQ/dt = (u - phi)/R_series - phi/R_leak, Q = C_mem(x1, phi) phi.

References, none of them the code's own output: the closed-form solutions of a linear RC (eq 31 with
tau = R_s C, and the leakage's divider) when the capacitance is held constant; charge conservation
(the integral of the amplifier current is the change of C phi) on a trajectory whose capacitance moves;
the exact shape's differential capacitance for the default R_series; the closed-form linearization of
the cylinder's circuit at rest.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tubular_dea import TABLE3, DynamicModel
from tubular_dea.capacitance import exact_and_gradient
from tubular_dea.generated import lumped as K
from tubular_dea.params import Parameters
from tubular_dea.stepping import Plant

C0 = 5.0e-10  # F: a capacitance held constant


@pytest.fixture
def constant_capacitance(monkeypatch):
    # the cylinder spring takes its capacitance from the generated kernel's closure when it is made
    monkeypatch.setattr(K, "make_cylinder_capacitance", lambda inv_L, k_c: (lambda x1, phi: (C0, 0.0, 0.0)))


def _run(model, u, t_end, h=1e-3, phi0=0.0):
    plant = Plant(model, model.equilibrium(phi0), 0.0, phi0, tolerance=1e-11)
    out = []
    for k in range(int(round(t_end / h))):
        plant.step(h, u)
        out.append(((k + 1) * h, *plant.states[:3]))
    return np.array(out)


def test_with_a_constant_capacitance_and_no_leakage_it_is_eq31(constant_capacitance):
    # R_s C0 dphi/dt = u - phi: eq 31 with tau = R_s C0, phi(t) = u (1 - exp(-t/tau)) from 0 V
    p = TABLE3.with_(R_series=4.0e8)
    tau = p.R_series * C0
    charge = _run(DynamicModel(p, "cylinder", "charge"), 2000.0, 0.5)
    rc = _run(DynamicModel(p.with_(tau=tau), "cylinder", "rc"), 2000.0, 0.5)
    closed = 2000.0 * (1.0 - np.exp(-charge[:, 0] / tau))
    # the charge circuit's phi is integrated by Dormand-Prince at rtol 1e-11 (rc's exactly): that precision
    np.testing.assert_allclose(charge[:, 3], closed, rtol=1e-9, atol=1e-7)
    np.testing.assert_allclose(charge[:, 1], rc[:, 1], rtol=1e-10)  # the mechanics driven alike


def test_the_leakage_makes_a_divider_with_its_own_time_constant(constant_capacitance):
    p = TABLE3.with_(R_series=4.0e8, R_leak=1.2e9)
    phi_inf = 2000.0 * p.R_leak / (p.R_leak + p.R_series)
    tau = C0 * p.R_series * p.R_leak / (p.R_series + p.R_leak)
    dm = DynamicModel(p, "cylinder", "charge")
    assert dm.steady_voltage(2000.0) == pytest.approx(phi_inf, rel=1e-15)
    out = _run(dm, 2000.0, 0.6)
    np.testing.assert_allclose(out[:, 3], phi_inf * (1.0 - np.exp(-out[:, 0] / tau)), rtol=1e-9, atol=1e-7)


@pytest.mark.parametrize("electrical", ["charge", "rc"])
def test_the_amplifier_current_integrates_to_the_change_of_charge(electrical):
    # a step to 6 kV: the disk moves (C = 2 pi eps R L (x1/L)^2 / H changes) while the membrane charges; the
    # amplifier current (charge: (u - phi)/R_s; rc: dQ/dt) integrated by Simpson's rule is Q(t) - Q(0)
    dm = DynamicModel(TABLE3, "cylinder", electrical)
    plant = Plant(dm, dm.equilibrium(0.0), 0.0, 0.0, tolerance=1e-11)
    h, u = 2e-4, 6000.0
    current, charge = [], []
    for k in range(2001):
        x1, v, phi = plant.states[:3]
        current.append(dm.amplifier_current(x1, v, phi, u))
        charge.append(dm.charge(x1, phi))
        if k < 2000:
            plant.step(h, u)
    current = np.array(current)
    simpson = h / 3.0 * (current[0] + current[-1] + 4.0 * current[1:-1:2].sum() + 2.0 * current[2:-1:2].sum())
    assert np.ptp([plant.x1, dm.equilibrium(0.0)]) > 1e-3  # the disk moved by millimetres
    assert simpson == pytest.approx(charge[-1] - charge[0], rel=1e-7)


def test_the_default_series_resistance_gives_the_papers_tau_at_2kV():
    # R_s (C + phi dC/dphi) = tau at Table 3's 2 kV rest point, the differential capacitance from the exact
    # shape's own sensitivities; the surrogate's (the FMUs' default) agrees with it to its table's accuracy
    p = TABLE3
    x1 = DynamicModel(p, "exact").equilibrium(2000.0)
    C, _, Cp = exact_and_gradient(p, x1, 2000.0)
    assert p.R_series * (C + 2000.0 * Cp) == pytest.approx(p.tau, rel=1e-4)
    dm = DynamicModel(p, "exact", "charge")
    A, B = dm.linearize((x1, 0.0, 2000.0), 2000.0)
    assert -A[2, 2] == pytest.approx(1.0 / p.tau, rel=1e-4)  # the circuit's own pole, at rest
    assert B[2, 0] == pytest.approx(1.0 / p.tau, rel=1e-4)


def test_the_cylinders_circuit_linearizes_to_its_closed_form_at_rest():
    # at rest (v = 0, phi = u, no leakage) the phi row of dphi/dt = [(u - phi)/R_s - phi C_x v]/C is
    # d/dx1 = 0, d/dv = -phi C_x/C, d/dphi = -1/(R_s C), d/du = 1/(R_s C), C = K lambda^2, C_x = 2 K lambda/L
    p = TABLE3.with_(R_series=3.0e8)
    dm = DynamicModel(p, "cylinder", "charge")
    u = 2500.0
    x1 = dm.equilibrium(u)
    lam = x1 / p.L
    K = 2.0 * math.pi * p.eps * p.R * p.L / p.H
    C, Cx = K * lam ** 2, 2.0 * K * lam / p.L
    A, B = dm.linearize((x1, 0.0, u), u)
    assert abs(A[2, 0]) <= 1e-9 * abs(A[2, 1]) / p.L
    assert A[2, 1] == pytest.approx(-u * Cx / C, rel=1e-8)
    assert A[2, 2] == pytest.approx(-1.0 / (p.R_series * C), rel=1e-8)
    assert B[2, 0] == pytest.approx(1.0 / (p.R_series * C), rel=1e-8)
    with pytest.raises(ValueError, match="linearize"):
        dm.jacobian(x1, u)  # eq 32's four numbers cannot hold the motional coupling


@pytest.mark.parametrize("name, value", [("R_series", 0.0), ("R_series", -1.0), ("R_series", math.nan),
                                         ("R_series", math.inf), ("R_leak", 0.0), ("R_leak", -5.0),
                                         ("R_leak", math.nan), ("R_leak", -math.inf)])
def test_bad_resistances_are_refused_by_name(name, value):
    with pytest.raises(ValueError, match=name):
        Parameters(**{name: value})


def test_no_leakage_is_an_infinite_leakage_resistance():
    assert Parameters(R_leak=math.inf).R_leak == math.inf
    assert DynamicModel(TABLE3, "cylinder", "charge").steady_voltage(1500.0) == 1500.0


# -- through the FMUs --------------------------------------------------------------------------------------
FMUS = ["TubularDEA.fmu", "TubularDEA_fmi3.fmu", "TubularDEA_native_fmi2.fmu", "TubularDEA_native_fmi3.fmu"]


def _initial_outputs(fmu, start, names):
    """The outputs right after initialization (fmpy's first sample), with these start values."""
    from fmpy import simulate_fmu

    r = simulate_fmu(str(fmu), stop_time=1e-3, step_size=1e-3, output_interval=1e-3, start_values=start,
                     output=names)
    return [float(r[n][0]) for n in names]


@pytest.mark.fmu
@pytest.mark.parametrize("fmu", FMUS)
def test_C_mem_through_every_fmu_is_the_shapes_integral(fmu, built_fmus):
    # states the project's tests did not place (a free start), the membrane voltage as the state phi; the
    # reference: the exact shape solved cold here and integrated (capacitance.exact), the cylinder's closed
    # form; the surrogate's table holds C within 1e-4 (its accuracy figure is 4e-6)
    from tubular_dea import TABLE1
    from tubular_dea.capacitance import exact

    path = built_fmus[0].parent / fmu
    shapes = ["cylinder", "surrogate"] + (["exact"] if "native" not in fmu else [])
    for shape, p, stretch, phi in (("cylinder", TABLE3, 1.0731, 3100.0), ("surrogate", TABLE3, 1.0417, 5230.0),
                                   ("surrogate", TABLE1, 1.0913, 1770.0), ("exact", TABLE3, 1.1210, 2650.0)):
        if shape not in shapes:
            continue
        start = {"shape_model": shape, "init_equilibrium": False, "x1_0": stretch * p.L, "phi_0": phi, "u": phi,
                 "R": p.R, "H": p.H, "L": p.L, "mu": p.mu}
        C, Q = _initial_outputs(path, start, ["C_mem", "Q_mem"])
        want = (2 * math.pi * p.eps * p.R * p.L * stretch ** 2 / p.H if shape == "cylinder"
                else exact(p, stretch * p.L, phi))
        assert C == pytest.approx(want, rel=1e-4 if shape == "surrogate" else 1e-9), (fmu, shape)
        assert Q == pytest.approx(C * phi, rel=1e-12)


@pytest.mark.fmu
@pytest.mark.parametrize("fmu", ["TubularDEA_fmi3.fmu", "TubularDEA_native_fmi2.fmu"])
def test_the_charge_circuit_in_model_exchange_is_its_co_simulation(fmu, built_fmus):
    # a 0 -> 4 kV step on the surrogate, with leakage: fmpy's CVode on the model-exchange derivatives against
    # the co-simulation's own stepper; both at tight tolerances, so they agree to the integration's error
    from fmpy import simulate_fmu

    path = str(built_fmus[0].parent / fmu)
    start = {"electrical_model": "charge", "R_leak": 3e9}
    sig = np.array([(0.0, 4000.0, 0.0), (1.0, 4000.0, 0.0)], dtype=[("time", float), ("u", float), ("F_ext", float)])
    kw = dict(stop_time=1.0, output_interval=1e-2, start_values=start, input=sig, output=["x1", "phi", "I_amp"])
    me = simulate_fmu(path, fmi_type="ModelExchange", relative_tolerance=1e-10, **kw)
    cs = simulate_fmu(path, fmi_type="CoSimulation", step_size=1e-3,
                      start_values={**start, "cs_tolerance": 1e-11}, **{k: v for k, v in kw.items() if k != "start_values"})
    phi_inf = 4000.0 * 3e9 / (3e9 + TABLE3.R_series)  # the leakage's divider
    assert cs["phi"][-1] == pytest.approx(phi_inf, rel=0.02)  # a second after the step: near its end value
    np.testing.assert_allclose(me["phi"], cs["phi"], rtol=1e-6, atol=1e-3)
    np.testing.assert_allclose(me["x1"], cs["x1"], rtol=1e-8)


@pytest.mark.fmu
def test_the_charge_circuits_fmu_state_replays_the_trajectory(native_fmi2, built_fmus):
    # get the FMU state after 50 steps of a 6 kV drive, run 50 more, restore, run them again: the same
    # numbers to the bit (phi is integrated with the mechanics here, so it lives in the stepper's state too)
    from fmpy.fmi2 import FMU2Slave

    md, unzip, vr = native_fmi2
    f = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="state")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.setString([vr["electrical_model"]], ["charge"])
    f.exitInitializationMode()
    f.setReal([vr["u"]], [6000.0])
    names = [vr[n] for n in ("x1", "v", "phi", "C_mem", "I_amp")]
    try:
        for k in range(50):
            f.doStep(k * 1e-3, 1e-3)
        state = f.getFMUstate()
        runs = []
        for _ in range(2):
            out = []
            for k in range(50, 100):
                f.doStep(k * 1e-3, 1e-3)
                out.append(f.getReal(names))
            runs.append(out)
            f.setFMUstate(state)
        assert runs[0] == runs[1]
        assert runs[0][-1][2] > 1000.0  # the membrane charged on the way
        f.freeFMUstate(state)
    finally:
        f.terminate()
        f.freeInstance()
