"""One conformance table, run against both implementations of the FMU (issue 25, item 3).

The Python side is the instance the Python FMUs run (``tubular_dea_fmu.instance.TubularDEAModel`` over
the core); the C side is the native FMU, reached through its FMI 2.0 value-reference API with fmpy
(co-simulation and model exchange), never through a mirror of its struct. Every case compares the
outputs after initialization (x1, v, phi, F_el, stretch, r_min where the native FMU has it, the three
derivatives), a 1000-step co-simulation drive, the derivatives at a state set by model exchange and
the directional derivatives against the core's Jacobian (eq 32); every refusal in the table must be a
refusal in both, with the state kept where a step is refused.

Why 1e-12 m: the two implementations run the same operations on the same numbers (the tableau and
constants are generated from the Python core), but C and Python round ``exp``, ``pow`` and ``sqrt``
independently, and the equilibria come from different root finders (bisection here, brentq there)
that both stop at 1e-15 of the stretch: the largest difference seen over these cases is about 1e-16 m.
"""
from __future__ import annotations

import ctypes
import math
import shutil

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave

from tubular_dea import TABLE1, Parameters
from tubular_dea.springs import FD_PHI_FLOOR, FD_STEP
from tubular_dea_build.fmus import surrogate_table
from tubular_dea_fmu.instance import StepRejected, TubularDEAModel
from tubular_dea_fmu.variables import PHYSICAL, STATES, SURROGATE_TABLE, VARIABLES

pytestmark = pytest.mark.fmu

T1 = {"R": TABLE1.R, "H": TABLE1.H, "L": TABLE1.L, "mu": TABLE1.mu}
#: name -> (parameters, initial u): the cases both implementations run
CASES = {
    "cylinder_rc": ({"shape_model": "cylinder"}, 1000.0),
    "cylinder_ideal": ({"shape_model": "cylinder", "electrical_model": "ideal"}, 1000.0),
    "uniaxial_rc": ({"shape_model": "uniaxial"}, 1000.0),
    "surrogate_rc": ({"shape_model": "surrogate"}, 1000.0),
    "surrogate_ideal": ({"shape_model": "surrogate", "electrical_model": "ideal"}, 2000.0),
    "surrogate_table1": ({"shape_model": "surrogate", **T1}, 0.0),
    "cylinder_free_start": ({"shape_model": "cylinder", "init_equilibrium": False, "x1_0": 0.085, "v_0": 0.01,
                             "phi_0": 500.0}, 1500.0),
    # viscoelastic branches (issue 26), moduli and times unlike the VHB preset's; the uniaxial case leaves
    # branch 2 off (its states held), the free start begins with the branches unstrained at x1_0 = L
    "cylinder_visco": ({"shape_model": "cylinder", "mu": 20e3, "visco_G1": 31e3, "visco_tau1": 0.15,
                        "visco_G2": 17e3, "visco_tau2": 2.3, "visco_G3": 9e3, "visco_tau3": 40.0}, 2000.0),
    "uniaxial_visco": ({"shape_model": "uniaxial", "mu": 60e3, "visco_G1": 40e3, "visco_tau1": 0.08,
                        "visco_G3": 12e3, "visco_tau3": 5.0}, 1000.0),
    "surrogate_visco": ({"shape_model": "surrogate", "mu": 55e3, "visco_G1": 33e3, "visco_tau1": 0.2,
                         "visco_G2": 21e3, "visco_tau2": 3.0}, 1500.0),
    "surrogate_visco_table1": ({"shape_model": "surrogate", **T1, "visco_G2": 9e3, "visco_tau2": 0.7}, 0.0),
    "cylinder_visco_free_start": ({"shape_model": "cylinder", "mu": 20e3, "visco_G1": 31e3, "visco_tau1": 0.3,
                                   "init_equilibrium": False, "x1_0": 0.08}, 0.0),
    # the charge circuit (issue 28): phi integrated with the mechanics, resistances unlike the defaults
    "cylinder_charge": ({"shape_model": "cylinder", "electrical_model": "charge", "R_series": 2.0e8}, 1000.0),
    "uniaxial_charge_leak": ({"shape_model": "uniaxial", "electrical_model": "charge", "R_series": 3.0e8,
                              "R_leak": 2.5e9}, 1500.0),
    "surrogate_charge": ({"shape_model": "surrogate", "electrical_model": "charge"}, 2000.0),
    "cylinder_charge_from_0V": ({"shape_model": "cylinder", "electrical_model": "charge"}, 0.0),  # phi = 0 at start
    "surrogate_charge_visco": ({"shape_model": "surrogate", "electrical_model": "charge", "R_series": 1.5e8,
                                "R_leak": 4.0e9, "mu": 55e3, "visco_G1": 33e3, "visco_tau1": 0.2}, 500.0),
    "surrogate_charge_free_start": ({"shape_model": "surrogate", "electrical_model": "charge",
                                     "init_equilibrium": False, "x1_0": 0.083, "v_0": -0.01, "phi_0": 800.0}, 0.0),
}
#: name -> parameters both implementations refuse at initialization (with a message)
REFUSALS = {
    "negative_R": {"R": -8.2e-3}, "nan_mu": {"mu": float("nan")}, "zero_tau": {"tau": 0.0},
    "negative_c": {"c": -0.1}, "negative_g": {"g": -9.8},
    "cs_tolerance_above": {"cs_tolerance": 0.1}, "cs_tolerance_below": {"cs_tolerance": 1e-16},
    "shape_rtol_above": {"shape_rtol": 1e-3}, "aspect_ratio": {"L": 50 * 8.2e-3 * 1.1},
    "thick_wall": {"H": 0.3 * 8.2e-3}, "stretch_beyond_lock": {"init_equilibrium": False, "x1_0": 7 * 0.08},
    "x1_0_nonpositive": {"init_equilibrium": False, "x1_0": 0.0},
    "no_equilibrium": {"shape_model": "cylinder", "u": 1.01 * Parameters().voltage_scale},
    "negative_visco_G": {"visco_G2": -1.0}, "nan_visco_G": {"visco_G1": float("nan")},
    "inf_visco_G": {"visco_G3": float("inf")}, "zero_visco_tau": {"visco_G1": 1e4, "visco_tau1": 0.0},
    "negative_visco_tau": {"visco_tau2": -1.0}, "inf_visco_tau": {"visco_tau3": float("inf")},
    "denormal_visco_tau": {"visco_G1": 1e4, "visco_tau1": 5e-324},  # > 0, but 1/tau is not finite
    "zero_R_series": {"R_series": 0.0}, "negative_R_series": {"R_series": -1e8},
    "nan_R_series": {"R_series": float("nan")}, "inf_R_series": {"R_series": float("inf")},
    "zero_R_leak": {"R_leak": 0.0}, "negative_R_leak": {"R_leak": -1e9}, "nan_R_leak": {"R_leak": float("nan")},
    "minus_inf_R_leak": {"R_leak": -float("inf")},
    "denormal_R_series": {"electrical_model": "charge", "R_series": 5e-324},  # > 0, but 1/R is not finite
    # above 1 GPa (tubular_dea.params.MODULUS_MAX): far above any elastomer, a unit mistake (issue 37)
    "huge_mu": {"mu": 1e12}, "huge_visco_G": {"visco_G2": 2e9, "visco_tau2": 1.0},
}
KINDS = {v.name: v.kind for v in VARIABLES}
TOL = 1e-12


def _tol(params):
    """The comparison's precision for a case. The charge circuit's rate on the surrogate divides by the
    table's dC/dphi and multiplies its dC/dx1: slopes of an interpolant whose nodes at the tube's L/R Python
    makes through BLAS and C in loops (last bits apart), so its phi and derivatives agree to 5e-12, not to
    rounding; 1e-10 holds that on any BLAS kernel. Every other case: TOL."""
    return 1e-10 if params.get("electrical_model") == "charge" and params["shape_model"] == "surrogate" else TOL


@pytest.fixture(scope="module")
def native(native_fmi2):
    return native_fmi2  # conftest's: the native FMI 2.0 FMU, unzipped once per module


@pytest.fixture(scope="module")
def resources(tmp_path_factory):
    d = tmp_path_factory.mktemp("res")
    shutil.copy(surrogate_table(), d / SURROGATE_TABLE)
    return d


class Native:
    """The native FMU by value reference (fmpy's FMI 2.0 low-level classes)."""

    def __init__(self, native, params, u, me=False):
        md, unzip, self.vr = native
        cls = FMU2Model if me else FMU2Slave
        self.f = cls(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.modelExchange.modelIdentifier,
                     instanceName="conformance")
        self.f.instantiate()
        Native.live += 1
        try:
            self.f.setupExperiment(startTime=0.0)
            self.f.enterInitializationMode()
            for name, value in {**params, "u": u}.items():
                kind = KINDS[name]
                if kind == "string":
                    self.f.setString([self.vr[name]], [value])
                elif kind == "boolean":
                    self.f.setBoolean([self.vr[name]], [value])
                else:
                    self.f.setReal([self.vr[name]], [value])
            self.f.exitInitializationMode()  # raises FMICallException on a refusal
        except BaseException:  # a refusal: the instance is freed here, as no caller can close it
            self._free()
            raise

    #: Instances instantiated and not yet freed (the module's teardown checks that none is left).
    live = 0

    def get(self, *names):
        return self.f.getReal([self.vr[n] for n in names])

    def close(self):
        try:
            self.f.terminate()
        finally:
            self._free()

    def _free(self):
        self.f.freeInstance()
        Native.live -= 1


@pytest.fixture(scope="module", autouse=True)
def _no_instance_left():
    """Every instance this module made is freed: refused ones too (they used to leak, about 30 per run)."""
    yield
    assert Native.live == 0, f"{Native.live} native FMI 2.0 instance(s) left unfreed"


def python(params, u, resources):
    m = TubularDEAModel()
    m.resources = str(resources)
    for name, value in {**params, "u": u}.items():
        setattr(m, name, value)
    m.enter_initialization()
    return m, m.try_initialize()


def _py_outputs(m, names):
    der = dict(zip([f"der_{n}" for n in STATES], m.derivatives()))
    return [der[n] if n in der else m.phi_out if n == "phi" else getattr(m, n) for n in names]


def _drive(k):
    return 6000.0 + 5000.0 * math.sin(math.pi * k * 1e-3), (0.02 if 100 <= k < 110 else 0.0)


@pytest.mark.parametrize("case", sorted(CASES))
def test_outputs_and_steps_agree(case, native, resources):
    params, u = CASES[case]
    py, err = python(params, u, resources)
    assert err is None
    c = Native(native, params, u)
    try:
        names = ["x1", "v", "phi", "F_el", "F_visc", "stretch", "C_mem", "Q_mem", "I_amp", *STATES[3:],
                 *(f"der_{n}" for n in STATES)]
        if params["shape_model"] in ("cylinder", "uniaxial"):  # the native FMU has r_min for these
            names.append("r_min")
        tol = _tol(params)
        np.testing.assert_allclose(c.get(*names), _py_outputs(py, names), rtol=tol, atol=TOL)
        xs = []
        for k in range(1000):
            uk, F = _drive(k)
            c.f.setReal([c.vr["u"], c.vr["F_ext"]], [uk, F])
            py.u, py.F_ext = uk, F
            c.f.doStep(k * 1e-3, 1e-3)
            py.step(k * 1e-3, 1e-3)
            xs.append((c.get("x1", "v", "phi", *STATES[3:], "C_mem"),
                       (py.x1, py.v, py.phi_out, *(getattr(py, n) for n in STATES[3:]), py.C_mem)))
        xs = np.array(xs)
        assert np.ptp(xs[:, 1, 0]) > 1e-3  # the large sine moves the disk by millimetres
        assert np.max(np.abs(xs[:, 0, 0] - xs[:, 1, 0])) <= max(TOL, tol * params.get("L", Parameters().L))
        np.testing.assert_allclose(xs[:, 0, 2], xs[:, 1, 2], rtol=tol)
        np.testing.assert_allclose(xs[:, 0, 3:], xs[:, 1, 3:], rtol=tol)  # the branches' states and C_mem
    finally:
        c.close()


@pytest.mark.parametrize("case", sorted(CASES))
def test_model_exchange_and_directional_derivatives_agree(case, native, resources):
    params, u = CASES[case]
    py, _ = python(params, u, resources)
    c = Native(native, params, u, me=True)
    try:
        c.f.enterContinuousTimeMode()
        nx = len(STATES)
        # a state off the equilibrium; the branches (on or off) off their relaxed values
        x = [1.02 * py.x1, -0.03, 0.9 * u + 50.0] + [getattr(py, n) * (0.97 if "a1" in n else 1.02)
                                                       for n in STATES[3:]]
        c.f.setContinuousStates((ctypes.c_double * nx)(*x), nx)
        assert py.set_states(x) is None
        der = (ctypes.c_double * nx)()
        c.f.getDerivatives(der, nx)
        np.testing.assert_allclose(list(der), py.derivatives(), rtol=_tol(params), atol=TOL)
        # the whole Jacobian by directional derivatives (the C glue's rows of dea_jacobian, analytic for the
        # branches) against the core's DynamicModel.linearize over the model's states and the inputs (the
        # held states of branches that are off: zero rows and columns), and eq 32's f1, f2, f3
        dm = py.plant.model
        named = dict(zip(STATES, x))
        A_m, B = dm.linearize([named[n] for n in dm.state_names], u)
        index = [STATES.index(n) for n in dm.state_names]
        A = np.zeros((nx, nx))
        A[np.ix_(index, index)] = A_m
        B_full = np.zeros((nx, 2))
        B_full[index] = B
        knowns = [*STATES, "u", "F_ext"]
        got = np.array([[c.f.getDirectionalDerivative([c.vr[f"der_{s}"]], [c.vr[k]], [1.0])[0] for k in knowns]
                        for s in STATES])
        expected = np.hstack([A, B_full])
        # The precision of the path: the cylinder's gradient is eq 34 differentiated in both (rounding only).
        # The uniaxial and surrogate gradients are central differences with the same steps in both
        # (springs.FD_STEP), over forces that C and Python evaluate in another order of operations (the
        # surrogate's slice at L/R goes through BLAS in Python): a quotient divides their difference by its
        # step. So the bound of those columns is the two forces' largest difference over the stencil,
        # measured here, over the step (2e-15 N over 2e-4 V at 2 kV: 1e-6 of f3).
        rtol = 1e-7
        atol = np.full(nx + 2, 1e-12) * np.abs(expected).max(axis=0).clip(min=1e-300)
        ideal = params.get("electrical_model") == "ideal"
        if params["shape_model"] != "cylinder":
            phi_m = dm.membrane_voltage(x[2], u)
            dx, dp = FD_STEP * x[0], FD_STEP * max(abs(phi_m), FD_PHI_FLOOR * dm.p.voltage_scale)
            diff = 0.0
            for x1s, ph in ((x[0] + dx, phi_m), (x[0] - dx, phi_m), (x[0], phi_m + dp), (x[0], phi_m - dp)):
                c.f.setContinuousStates((ctypes.c_double * nx)(x1s, x[1], x[2] if ideal else ph, *x[3:]), nx)
                c.f.setReal([c.vr["u"]], [ph if ideal else u])
                diff = max(diff, abs(c.get("F_el")[0] - dm.spring.force(x1s, ph)))
            c.f.setContinuousStates((ctypes.c_double * nx)(*x), nx)
            c.f.setReal([c.vr["u"]], [u])
            atol[0] += 2 * diff / (dm.p.m * dx)
            atol[nx + 0 if ideal else 2] += 2 * diff / (dm.p.m * dp)
        bad = ~(np.abs(got - expected) <= rtol * np.abs(expected) + atol)  # NaN is bad too
        assert not bad.any(), [(i, j, got[i, j], expected[i, j], atol[j]) for i, j in np.argwhere(bad)]
        # the capacitance's directional derivatives (C_mem, Q_mem) against the core's gradient: analytic for the
        # cylinder and the free uniaxial state (the same operations: rounding only), the same interpolant's for
        # the surrogate, whose slice at L/R Python makes through BLAS and C in loops: nodes that differ in their
        # last bits, a slope that divides them by the knot spacing (2e-12 seen; 1e-9 on any BLAS kernel)
        phi_m = dm.membrane_voltage(x[2], u)
        C, Cx, Cp = dm.spring.capacitance(x[0], phi_m)
        j_phi = knowns.index("u") if ideal else 2
        for out, want in (("C_mem", {0: Cx, j_phi: Cp}), ("Q_mem", {0: phi_m * Cx, j_phi: C + phi_m * Cp})):
            row = [c.f.getDirectionalDerivative([c.vr[out]], [c.vr[k]], [1.0])[0] for k in knowns]
            expected_row = [want.get(j, 0.0) for j in range(len(knowns))]
            rt = 1e-9 if params["shape_model"] == "surrogate" else 1e-12
            np.testing.assert_allclose(row, expected_row, rtol=rt, atol=rt * max(map(abs, expected_row)))
        if dm.branches or dm.phi_integrated:
            return  # eq 32's f1 is the elastic spring's alone, its 1/RC eq 31's
        lin = dm.jacobian(x[0], dm.membrane_voltage(x[2], u))  # eq 32's f1, f2, f3
        j3 = nx if ideal else 2
        assert abs(got[1, 0] - lin.f1) <= rtol * abs(lin.f1) + atol[0]
        assert got[1, 1] == pytest.approx(lin.f2, rel=rtol)
        assert abs(got[1, j3] - lin.f3) <= rtol * abs(lin.f3) + atol[j3]
    finally:
        c.close()


@pytest.mark.parametrize("case", sorted(REFUSALS))
def test_every_refusal_is_a_refusal_in_both(case, native, resources):
    params = dict(REFUSALS[case])
    u = params.pop("u", 0.0)
    _, err = python(params, u, resources)
    assert err is not None and err.startswith("initialization failed")
    with pytest.raises(FMICallException):
        Native(native, params, u)


#: name -> (parameters, u of the step, the Python refusal's message, terminal, states compared): steps the physics
#: cannot take. Past the voltage limit A <= 0 (eq 24 has no positive root; the ideal source puts u across the
#: membrane at once): no smaller step avoids it. A charge circuit of R_series = 100 Ohm: R C = 4.5e-8 s under
#: 1 ms steps, far past the explicit integration's stability: shorter steps would do, and the message says so.
STEP_REFUSALS = {
    "past_the_voltage_limit": ({"shape_model": "cylinder", "electrical_model": "ideal"},
                               1.01 * Parameters().voltage_scale, "no positive root", True, ("x1", "v")),
    "charge_circuit_far_faster_than_the_step": (
        {"shape_model": "cylinder", "electrical_model": "charge", "R_series": 100.0}, 2000.0,
        r"charge circuit's time constant C R_series = 4.46e-08 s \(C: the undeformed tube's\)", False,
        ("x1", "phi")),
}


@pytest.mark.parametrize("case", sorted(STEP_REFUSALS))
def test_a_step_the_physics_cannot_take_is_refused_in_both_and_the_state_kept(case, native, resources):
    params, u, match, terminal, names = STEP_REFUSALS[case]
    py, _ = python(params, 0.0, resources)
    c = Native(native, params, 0.0)
    try:
        before = c.get(*names), tuple(getattr(py, n) for n in names)
        c.f.setReal([c.vr["u"]], [u])
        py.u = u
        with pytest.raises(StepRejected, match=match) as exc:
            py.step(0.0, 1e-3)
        assert exc.value.terminal == terminal
        with pytest.raises(FMICallException) as call:
            c.f.doStep(0.0, 1e-3)
        assert call.value.status == 2  # fmi2Discard
        assert (c.get(*names), tuple(getattr(py, n) for n in names)) == before
    finally:
        c.close()


def test_the_exact_shape_is_python_only(native, resources):
    _, err = python({"shape_model": "exact"}, 0.0, resources)
    assert err is None
    with pytest.raises(FMICallException):
        Native(native, {"shape_model": "exact"}, 0.0)


def test_the_native_surrogate_gives_the_paper_table1_strain(native):
    # section 2.3: 3.846 % at 20.04 gf and 0 V, from the native surrogate by value reference
    c = Native(native, {"shape_model": "surrogate", **T1}, 0.0)
    try:
        assert c.get("stretch")[0] - 1.0 == pytest.approx(0.03846, abs=5e-6)
    finally:
        c.close()


@pytest.mark.parametrize("fmu", ["TubularDEA.fmu", "TubularDEA_fmi3.fmu", "TubularDEA_native_fmi2.fmu",
                                 "TubularDEA_native_fmi3.fmu"])
def test_the_parameters_bounds_are_in_every_modeldescription(fmu, built_fmus):
    # the variable table's min and max (tubular_dea.params' bounds), in both standards, Python and native
    bounds = {v.name: (v.min, v.max) for v in read_model_description(str(built_fmus[0].parent / fmu)).modelVariables}
    for name in PHYSICAL:
        assert float(bounds[name][0]) == 0.0
    assert [float(b) for b in bounds["cs_tolerance"]] == [1e-14, 1e-2]
    assert [float(b) for b in bounds["shape_rtol"]] == [1e-14, 1e-4]

