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
from tubular_dea.params import Parameters
from tubular_dea.springs import CylinderSpring
from tubular_dea.stepping import Plant

C0 = 5.0e-10  # F: a capacitance held constant


@pytest.fixture
def constant_capacitance(monkeypatch):
    monkeypatch.setattr(CylinderSpring, "capacitance", lambda self, x1, phi: (C0, 0.0, 0.0))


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
