"""The viscoelastic branches in the model and the FMUs (issue 26) against the limits they must meet:
the elastic model's equilibria with mu = G_eq (relaxed) and mu = G_eq + sum G_n (unrelaxed at 0 V), the
closed form of a relaxation at held stretch, passivity, and a relaxation time far below the step.
Parameters unlike the VHB preset's, so that nothing here matches a preset by construction."""
import ctypes
import math
import subprocess
import sys

import numpy as np
import pytest
from fmpy.fmi2 import FMU2Model, FMU2Slave
from scipy.integrate import solve_ivp

from tubular_dea import TABLE3, DynamicModel, Plant
from tubular_dea import viscoelastic as V
from tubular_dea.shape import ShapeSolver
from tubular_dea_build.fmus import surrogate_table
from tubular_dea_fmu.variables import STATES

P = TABLE3
VISCO = {"mu": 22e3, "visco_G1": 35e3, "visco_tau1": 0.05, "visco_G2": 14e3, "visco_tau2": 0.3}
GE, GU = 22e3, 22e3 + 35e3 + 14e3  # the equilibrium and the short-time moduli


@pytest.fixture(scope="module")
def native(native_fmi2):
    return native_fmi2  # conftest's: the native FMI 2.0 FMU, unzipped once per module


def _native(native, params, me=False):
    md, unzip, vr = native
    f = (FMU2Model if me else FMU2Slave)(guid=md.guid, unzipDirectory=unzip,
                                         modelIdentifier=md.coSimulation.modelIdentifier, instanceName="visco")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    for k, v in params.items():
        if isinstance(v, str):
            f.setString([vr[k]], [v])
        elif isinstance(v, bool):
            f.setBoolean([vr[k]], [v])
        else:
            f.setReal([vr[k]], [float(v)])
    f.exitInitializationMode()
    return f, vr


def _settle_native(native, params, t_end, h=0.01):
    f, vr = _native(native, params)
    for k in range(round(t_end / h)):
        f.doStep(k * h, h)
    x1 = f.getReal([vr["x1"]])[0]
    f.terminate()
    f.freeInstance()
    return x1


def _elastic_equilibrium(shape_model, mu, u):
    kw = {"path": surrogate_table()} if shape_model == "surrogate" else {}
    return DynamicModel(P.with_(mu=mu), shape_model, **kw).equilibrium(u)


@pytest.mark.parametrize("shape_model", ["cylinder", "uniaxial", "surrogate"])
def test_relaxed_the_native_fmu_rests_at_the_elastic_equilibrium_of_the_equilibrium_modulus(native, shape_model):
    # from the undeformed tube (branches unstrained) to 2 kV, held 20 s: the slowest creep time is about 0.6 s
    params = {**VISCO, "shape_model": shape_model, "init_equilibrium": False, "x1_0": P.L, "u": 2000.0,
              "c": 1.0, "cs_tolerance": 1e-11}
    x1 = _settle_native(native, params, 20.0)
    assert x1 == pytest.approx(_elastic_equilibrium(shape_model, GE, 2000.0), rel=1e-9)


@pytest.mark.parametrize("shape_model", ["cylinder", "uniaxial", "surrogate"])
def test_unrelaxed_at_zero_volts_the_tube_rests_at_the_short_time_moduluss_equilibrium(native, shape_model):
    params = {**VISCO, "visco_tau1": 1e9, "visco_tau2": 1e9, "shape_model": shape_model, "init_equilibrium": False,
              "x1_0": P.L, "c": 1.0, "cs_tolerance": 1e-11}
    x1 = _settle_native(native, params, 3.0)
    # The branches relax by t/tau = 3e-9 meanwhile: 1e-10 of the stretch. The surrogate's branches take the
    # table's 0-V shape factor k_s (within 7e-8 of the exact one), its elastic force the table's t: they
    # agree to 9e-7 of the force inside the table, so to about 1e-7 of the strain here (2 %), 2e-9 of x1.
    rel = 1e-8 if shape_model == "surrogate" else 1e-9
    assert x1 == pytest.approx(_elastic_equilibrium(shape_model, GU, 0.0), rel=rel)
    if shape_model == "surrogate":  # and the full shape itself, to the table's accuracy
        assert x1 == pytest.approx(ShapeSolver(P.with_(mu=GU)).solve_force(P.m * P.g, 0.0).x1, rel=1e-7)


def test_the_full_shape_meets_both_limits_against_the_shape_solver():
    # The exact shape model in the core. Near the undeformed tube its solver needs more points than it has
    # (the shape folds at the disks as it goes slack), so the runs start stretched: relaxed, from the 0 V
    # equilibrium (branches relaxed there) to 2 kV, against the force-controlled shape solver at mu = G_eq;
    # unrelaxed, from 1.05 L with the branches unstrained (A_n = I), at 0 V against it at G_eq + sum G_n.
    p = P.with_(**VISCO, c=1.0)
    dm = DynamicModel(p, "exact")
    x0 = dm.equilibrium(0.0)
    plant = Plant(dm, x0, 0.0, 2000.0, tolerance=1e-10)
    for _ in range(300):  # 15 s: 25 times the slowest creep time
        plant.step(0.05, 2000.0)
    assert plant.x1 == pytest.approx(ShapeSolver(P.with_(mu=GE)).solve_force(P.m * P.g, 2000.0).x1, rel=2e-8)
    p = P.with_(**{**VISCO, "visco_tau1": 1e9, "visco_tau2": 1e9}, c=1.0)
    plant = Plant(DynamicModel(p, "exact"), 1.05 * P.L, 0.0, 0.0, tolerance=1e-10, internal=(1.0,) * 4)
    for _ in range(40):
        plant.step(0.05, 0.0)
    assert plant.x1 == pytest.approx(ShapeSolver(P.with_(mu=GU)).solve_force(P.m * P.g, 0.0).x1, rel=2e-8)


def test_a_relaxation_at_held_stretch_follows_its_closed_form_through_model_exchange(native):
    # x1 held at 1.3 L: the native FMU's branch derivatives integrated by DOP853 against relax_held, and
    # F_visc at the result against F_n(0) exp(-t/tau)
    params = {**VISCO, "shape_model": "cylinder", "init_equilibrium": False, "x1_0": P.L}
    f, vr = _native(native, params, me=True)
    f.enterContinuousTimeMode()
    lam, t = 1.3, 0.4
    x = (ctypes.c_double * len(STATES))()
    der = (ctypes.c_double * len(STATES))()

    def rhs(_, z):
        x[:] = [lam * P.L, 0.0, 0.0, *z]
        f.setContinuousStates(x, len(STATES))
        f.getDerivatives(der, len(STATES))
        return der[3:]

    sol = solve_ivp(rhs, (0.0, t), [1.0] * 6, method="DOP853", rtol=1e-12, atol=1e-14)
    for n, (G, tau) in enumerate(((35e3, 0.05), (14e3, 0.3))):
        assert tuple(sol.y[2 * n:2 * n + 2, -1]) == pytest.approx(V.relax_held(lam, 1.0, 1.0, tau, t), rel=1e-10)
    assert tuple(sol.y[4:, -1]) == (1.0, 1.0)  # branch 3 is off: its states are held
    x[:] = [lam * P.L, 0.0, 0.0, *sol.y[:, -1]]
    f.setContinuousStates(x, len(STATES))
    F0 = sum(V.force(P.R, P.H, G, lam, 1.0, 1.0) for G in (35e3, 14e3))
    expected = sum(V.force(P.R, P.H, G, lam, 1.0, 1.0) * math.exp(-t / tau) for G, tau in ((35e3, 0.05), (14e3, 0.3)))
    assert f.getReal([vr["F_visc"]])[0] == pytest.approx(expected, rel=1e-9) and expected < 0.5 * F0
    f.terminate()
    f.freeInstance()


def _energy(p, x1, v, z):
    """Kinetic + gravity + the cylinder's elastic energy at 0 V + the branches' Psi_n (closed forms)."""
    lam = x1 / p.L
    E = 0.5 * p.m * v * v - p.m * p.g * x1 + p.force_scale * p.L * 0.5 * (lam - 1.0 / lam) ** 2
    for j, (_, G, _) in enumerate(p.branches):
        E += 2.0 * math.pi * p.R * p.H * G * p.L * V.psi(lam, z[2 * j], z[2 * j + 1])
    return E


@pytest.mark.parametrize("shape_model", ["cylinder", "exact"])
def test_passivity_a_free_oscillation_loses_energy_only_with_a_branch_on(shape_model):
    # c = 0, 0 V, from 1.12 L at rest (the swing stays taut, above L): the elastic tube keeps its energy (to the stepper's tolerance), the
    # viscoelastic one loses it at every sample. The exact shape's energy is its own (not the cylinder's):
    # there the test is the amplitude of the swing.
    amp_off = None  # the elastic swing's amplitude (the exact shape): the first run's
    for on in (False, True):
        p = P.with_(c=0.0, **(VISCO if on else {"mu": GE}))
        plant = Plant(DynamicModel(p, shape_model), 1.12 * P.L, 0.0, 0.0, tolerance=1e-10)
        E, xs = [], []
        for _ in range(80 if shape_model == "cylinder" else 30):
            plant.step(0.01, 0.0)
            E.append(_energy(p, plant.x1, plant.v, plant.y[2:]))
            xs.append(plant.x1)
        if shape_model == "cylinder":
            drift = max(E) - min(E)
            if on:
                assert all(b <= a + 1e-12 for a, b in zip(E, E[1:])) and E[0] - E[-1] > 1e3 * 1e-12
            else:
                assert drift < 1e-9 * abs(E[0])
        else:
            amplitude = max(xs) - min(xs)
            if on:
                assert amplitude < 0.9 * amp_off
            amp_off = amplitude


def test_a_relaxation_time_far_below_the_step_is_stable(native):
    # tau1 = 1e-4 s under 10 ms steps: the branch is relaxed within a few tau and acts as a small damper; the
    # disk ends at the elastic equilibrium of G_eq (held at 3 kV after a 1 s ramp, 7 s: the RC lag gone)
    params = {"mu": GE, "visco_G1": 35e3, "visco_tau1": 1e-4, "shape_model": "cylinder", "u": 1000.0}
    f, vr = _native(native, params)
    for k in range(800):
        f.setReal([vr["u"]], [1000.0 + 2000.0 * min(1.0, k / 100)])
        f.doStep(k * 0.01, 0.01)
    x1 = f.getReal([vr["x1"]])[0]
    assert math.isfinite(x1) and x1 == pytest.approx(_elastic_equilibrium("cylinder", GE, 3000.0), rel=1e-6)
    f.terminate()
    f.freeInstance()


def test_the_fmu_state_of_a_viscoelastic_tube_round_trips(native):
    params = {**VISCO, "shape_model": "uniaxial", "u": 2000.0}
    f, vr = _native(native, params)
    names = ["x1", "v", "F_visc", *STATES[3:]]
    for k in range(50):
        f.setReal([vr["u"]], [2000.0 + 1000.0 * math.sin(k * 0.1)])
        f.doStep(k * 0.01, 0.01)
    state = f.serializeFMUstate(f.getFMUstate())
    f.setReal([vr["u"]], [4000.0])
    f.doStep(0.5, 0.2)
    after = f.getReal([vr[n] for n in names])
    f.setFMUstate(f.deSerializeFMUstate(state))
    f.setReal([vr["u"]], [4000.0])
    f.doStep(0.5, 0.2)
    assert f.getReal([vr[n] for n in names]) == after
    assert np.ptp([f.getReal([vr[n]])[0] for n in STATES[3:7]]) > 0.05  # the branches moved
    f.terminate()
    f.freeInstance()


@pytest.mark.parametrize("shape_model", ["cylinder", "surrogate"])
def test_the_linearization_relaxed_at_low_frequency_unrelaxed_at_high(built_fmus, shape_model):
    # Through the native FMU's model exchange (central differences over all nine states, the off branch's
    # held states dropped) at 2 kV: the DC gain is the relaxed elastic model's static gain dx1/du (the
    # equilibria of mu = G_eq, differenced here); with the branches frozen the stiffness is the equilibrium
    # network's plus each branch's tangent about its relaxed state, G_n rho psi_ll = G_n rho 4/lambda^2
    # (closed forms); at small strain that is the unrelaxed elastic model's (mu = G_eq + sum G_n).
    import control as ct

    from harness.analysis.plants import plant_mm_per_V
    from harness.analysis.state_space import linearize_state_space
    fmu = built_fmus[0].parent / "TubularDEA_native_fmi2.fmu"
    A, B, x0, names = linearize_state_space(fmu, 2000.0, shape_model, VISCO)
    assert names == list(STATES[:7])  # branch 3 is off
    kw = {"path": surrogate_table()} if shape_model == "surrogate" else {}
    elastic = DynamicModel(P.with_(mu=GE), shape_model, **kw)
    du = 1.0
    gain = (elastic.equilibrium(2000.0 + du) - elastic.equilibrium(2000.0 - du)) / (2 * du)
    assert ct.dcgain(plant_mm_per_V(A, B, names)) * 1e-3 == pytest.approx(gain, rel=1e-5)
    visco = DynamicModel(P.with_(**VISCO), shape_model, **kw)
    lam = x0[0] / P.L
    rho = visco.branch_factor(lam)[0]
    _, Fx, _ = elastic.spring.force_and_gradient(x0[0], 2000.0)
    k_frozen = Fx + sum(2 * math.pi * P.R * P.H * G * rho * 4.0 / lam ** 2 / P.L for G in (35e3, 14e3))
    assert -A[1, 0] * P.m == pytest.approx(k_frozen, rel=1e-6)
    # at 0 V under a load of 1 g (strain 0.3 %): the unrelaxed elastic stiffness, to the strain's order
    light = {**VISCO, "m": 1e-3}
    A0, _, x00, _ = linearize_state_space(fmu, 0.0, shape_model, light)
    unrelaxed = DynamicModel(P.with_(mu=GU, m=1e-3), shape_model, **kw).spring.force_and_gradient(x00[0], 0.0)[1]
    assert -A0[1, 0] * 1e-3 == pytest.approx(unrelaxed, rel=3 * (x00[0] / P.L - 1.0))


def test_the_analytic_jacobian_agrees_with_model_exchange_differences(native):
    # the native FMU's directional derivatives (dea_jacobian: the branches' rows and the branch force's
    # gradient analytic) against central differences of its own model-exchange derivatives, to 1e-6
    params = {**VISCO, "visco_G3": 8e3, "visco_tau3": 9.0, "shape_model": "uniaxial", "u": 1500.0}
    f, vr = _native(native, params, me=True)
    f.enterContinuousTimeMode()
    n = len(STATES)
    x = (ctypes.c_double * n)()
    f.getContinuousStates(x, n)
    x0 = [1.01 * x[0], 0.004, 1400.0] + [a * (0.98 if k % 2 else 1.01) for k, a in enumerate(x[3:])]
    der = (ctypes.c_double * n)()

    def deriv(xs):
        x[:] = xs
        f.setContinuousStates(x, n)
        f.getDerivatives(der, n)
        return np.array(der[:])

    x[:] = x0
    f.setContinuousStates(x, n)
    J = np.array([[f.getDirectionalDerivative([vr[f"der_{s}"]], [vr[k]], [1.0])[0] for k in STATES] for s in STATES])
    for j in range(n):
        h = 6e-6 * max(abs(x0[j]), 1e-2)
        xp, xm = list(x0), list(x0)
        xp[j] += h
        xm[j] -= h
        col = (deriv(xp) - deriv(xm)) / (2 * h)
        scale = np.abs(J).max(axis=1) + 1e-300
        assert np.all(np.abs(col - J[:, j]) <= 1e-6 * scale), (STATES[j], col, J[:, j])
    f.terminate()
    f.freeInstance()


def test_a_closed_loop_scene_on_the_vhb_plant_tracks_about_its_own_rest_position(built_fmus, tmp_path):
    # plant.material = "vhb4910": the tube rests 13 mm lower than the elastic design's operating point; the
    # loop's reference is about the plant's own rest position, so the step is tracked, not a 13 mm error
    from harness.scenes import load, run_scene
    path = tmp_path / "vhb.toml"
    path.write_text('name = "vhb"\nduration = 3.0\n[plant]\nmaterial = "vhb4910"\n'
                    '[control]\ncontrollers = ["PID eq40"]\nreference = "step"\n')
    rec, = run_scene(load(path), out=tmp_path)
    assert rec["status"] == "ok" and rec["max_abs_error_m"] <= 1.01e-4  # the 0.1 mm step itself, no more


def test_a_step_refused_for_a_branch_far_faster_than_it_names_the_branch(built_fmus):
    # tau1 = 1e-9 s under 1 ms steps: the explicit stepper gives up at the input step, and both FMUs say which
    # branch and what to do (shorter steps, or model exchange), not only "too many rejected sub-steps"
    from tubular_dea_fmu.instance import StepRejected, TubularDEAModel
    params = {"mu": GE, "visco_G1": 35e3, "visco_tau1": 1e-9, "shape_model": "cylinder"}
    py = TubularDEAModel()
    for k, v in params.items():
        setattr(py, k, v)
    assert py.try_initialize() is None
    py.u = 2000.0
    with pytest.raises(StepRejected, match="visco_tau1 = 1e-09 s is far below this step"):
        for k in range(50):
            py.step(k * 1e-3, 1e-3)
    # the native FMU through fmpy in a child process: a logger passed to simulate_fmu stays behind in fmpy's
    # logging proxy after the call and crashes a later FMU's message in the same process (fmpy's, not ours)
    script = (
        "import sys, numpy as np\n"
        "from fmpy import simulate_fmu\n"
        "u = np.array([(0.0, 0.0), (0.01, 0.0), (0.01, 2000.0), (0.05, 2000.0)], dtype=[('time', float), ('u', float)])\n"
        "msgs = []\n"
        f"r = simulate_fmu(sys.argv[1], start_values={params!r}, input=u, stop_time=0.05, step_size=1e-3,\n"
        "                 logger=lambda env, name, status, category, message: msgs.append(message.decode()))\n"
        "print('END', r['time'][-1]); print('\\n'.join(msgs))\n")
    out = subprocess.run([sys.executable, "-c", script, str(built_fmus[0].parent / "TubularDEA_native_fmi2.fmu")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.splitlines()
    end = next(float(line.split()[1]) for line in lines if line.startswith("END "))
    messages = lines[lines.index(f"END {end!r}") + 1:] if f"END {end!r}" in lines else lines
    assert end < 0.05  # refused at the input step, not run on
    assert any("visco_tau1 = 1e-09 s is far below this step" in m for m in messages), messages
