"""The FMUs (issue 3): built, validated, simulated in fmpy and libcosim, against the physics core."""
import gc
import contextlib
import math
import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tubular_dea import TABLE3, DynamicModel

from harness.fmus.runner import CoSimFMU, StepDiscarded


@pytest.fixture(scope="session")
def fmus(built_fmus):
    return {"fmi2": built_fmus[0], "fmi3": built_fmus[1]}


@pytest.fixture(scope="session")
def reference():
    """Physics core: x1(t) for a 2 kV step at t = 0 from the 0 V equilibrium (solve_ivp, rtol 1e-12)."""
    dm = DynamicModel(TABLE3, "cylinder", "rc")
    x0 = dm.equilibrium(0.0)
    sol = solve_ivp(lambda t, y: dm.rhs(*y, 2000.0), (0, 1.0), [x0, 0.0, 0.0], method="DOP853",
                    rtol=1e-12, atol=1e-15, dense_output=True)
    return x0, sol.sol


STEP_START = lambda x0: dict(shape_model="cylinder", init_equilibrium=False, x1_0=x0, v_0=0.0, phi_0=0.0)  # noqa: E731


def _run_cs(path, params, inputs, t_end, h):
    with CoSimFMU(path, params, inputs) as f:
        n = int(round(t_end / h))
        ts, xs = [0.0], [f.get("x1")]
        for _ in range(n):
            f.step(h)
            ts.append(f.time)
            xs.append(f.get("x1"))
    return np.array(ts), np.array(xs)


def test_both_fmus_validate(fmus):
    from fmpy.validation import validate_fmu

    for path in fmus.values():
        assert validate_fmu(str(path)) == []


@pytest.mark.parametrize("kind", ["fmi2", "fmi3"])
def test_model_description_declares_units_descriptions_and_structure(fmus, kind):
    from fmpy import read_model_description

    md = read_model_description(str(fmus[kind]))
    assert float(md.defaultExperiment.stepSize) == pytest.approx(1e-3)
    reals = [v for v in md.modelVariables if v.type in ("Real", "Float64")]
    units = {u.name for u in md.unitDefinitions}
    for v in reals:
        assert v.unit in units, v.name
        assert v.description, v.name
    names = {v.name for v in md.modelVariables}
    assert {"u", "F_ext", "x1", "v", "phi", "F_el", "stretch", "r_min", "R", "H", "L", "mu", "eps",
            "m", "c", "tau", "g", "R_series", "R_leak", "shape_model", "electrical_model"} <= names
    outputs = {o.variable.name for o in md.outputs}
    branch_states = {f"visco_a{i}_{n}" for n in (1, 2, 3) for i in (1, 3)}  # the viscoelastic branches' states
    assert outputs == {"x1", "v", "phi", "F_el", "F_visc", "stretch", "r_min", "C_mem", "Q_mem", "I_amp",
                       "n_shape_solves", *branch_states}
    assert {u.variable.name for u in md.initialUnknowns} >= outputs
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate
    if kind == "fmi3":
        assert md.modelExchange is not None
        assert [d.variable.name for d in md.derivatives] == ["der_x1", "der_v", "der_phi", *(
            f"der_visco_a{i}_{n}" for n in (1, 2, 3) for i in (1, 3))]
    with zipfile.ZipFile(fmus[kind]) as z:
        req = z.read("resources/requirements.txt").decode()
    assert "numpy" in req and "scipy" in req


def test_fmi2_fmi3_cs_and_me_agree_with_the_physics_core(fmus, reference):
    from fmpy import simulate_fmu

    x0, ref = reference
    start = STEP_START(x0)
    t2, x2 = _run_cs(fmus["fmi2"], start, {"u": 2000.0}, 1.0, 1e-3)
    t3, x3 = _run_cs(fmus["fmi3"], start, {"u": 2000.0}, 1.0, 1e-3)
    res = simulate_fmu(str(fmus["fmi3"]), fmi_type="ModelExchange", solver="CVode", stop_time=1.0,
                       output_interval=1e-3, relative_tolerance=1e-10, start_values={**start, "u": 2000.0},
                       output=["x1"])
    x_ref = ref(t2)[0]
    amplitude = np.ptp(x_ref)
    assert amplitude > 1e-4  # the step moves the disk (0.2 mm)
    np.testing.assert_array_equal(x2, x3)  # one shared model: identical to the bit
    assert np.max(np.abs(x2 - x_ref)) < 1e-9  # CS: Dormand-Prince 5(4) at cs_tolerance 1e-8
    x_me = np.interp(t2, res["time"], res["x1"])
    assert np.max(np.abs(x_me - x_ref)) < 2e-8  # ME: CVode at rtol 1e-10


@pytest.mark.parametrize("electrical_model", ["rc", "charge"])
def test_me_derivatives_with_the_exact_shape_do_not_depend_on_the_calls_before(electrical_model):
    # CVode's finite-difference Jacobian: the derivatives at a state, then with x1 moved by its increment, then
    # at states sharing the first (x1, phi) (the v column: an increment of 2.5e-21 m/s after a voltage step;
    # the branches' columns). Those must come back to the bit: any difference, over such an increment, is a
    # Jacobian entry (it was dv/dv = +7e5 1/s from the shape solver's warm start moving by a few ulps, and
    # model exchange with the exact shape drifted 1.3 mm)
    from tubular_dea_fmu.instance import TubularDEAModel
    from tubular_dea_fmu.variables import STATES

    m = TubularDEAModel()
    m.shape_model, m.electrical_model = "exact", electrical_model
    m.enter_initialization()
    assert m.try_initialize() is None
    m.u = 2000.0
    rest = [getattr(m, n) for n in STATES]
    for x1_rel, v, phi in ((1.0, -2.9e-14, 4.7e-6), (1.002, 1e-4, 600.0)):
        base = [rest[0] * x1_rel, v, phi, *rest[3:]]
        assert m.set_states(base) is None
        first = m.derivatives()
        moved = list(base)
        moved[0] *= 1.0 + 1.5e-8  # the x1 column
        assert m.set_states(moved) is None
        assert m.derivatives()[1] != first[1]  # x1 enters the force
        for i in range(3, len(STATES)):  # the branches' columns (off: they enter nothing)
            column = list(base)
            column[i] *= 1.0 + 1.5e-8
            assert m.set_states(column) is None
            assert m.derivatives() == first, STATES[i]
        assert m.set_states(base) is None
        assert m.derivatives() == first


@pytest.mark.parametrize("electrical_model", ["rc", "charge"])
def test_me_with_the_exact_shape_follows_co_simulation(fmus, electrical_model):
    # a 2 kV step at 0.05 s: fmpy's CVode over the exact shape against the co-simulation's own stepper (the
    # trial's case: 1.5 mm off at rtol 1e-6, 12 um at 1e-10, and CVode's error test failing at 1e-10 to 2.5 s)
    from fmpy import simulate_fmu

    u = np.array([(0, 0, 0), (0.05, 0, 0), (0.05, 2000, 0), (1.0, 2000, 0)],
                 dtype=[("time", float), ("u", float), ("F_ext", float)])
    start = {"shape_model": "exact", "electrical_model": electrical_model}
    cs = simulate_fmu(str(fmus["fmi3"]), fmi_type="CoSimulation", input=u, stop_time=1.0, output_interval=1e-2,
                      start_values=start, output=["x1"])
    assert np.ptp(cs["x1"]) > 1e-4  # the step moves the disk (0.15 mm)
    for rtol, tol in ((1e-6, 2e-6), (1e-10, 1e-8)):
        me = simulate_fmu(str(fmus["fmi3"]), fmi_type="ModelExchange", input=u, stop_time=1.0, output_interval=1e-2,
                          relative_tolerance=rtol, start_values=start, output=["x1"])
        assert np.max(np.abs(np.interp(cs["time"], me["time"], me["x1"]) - cs["x1"])) < tol, rtol


def test_initializes_at_equilibrium_and_stays_put(fmus):
    for path in fmus.values():
        _, xs = _run_cs(path, {"shape_model": "cylinder"}, {"u": 3000.0, "F_ext": 0.01}, 0.2, 1e-3)
        x_eq = DynamicModel(TABLE3, "cylinder").equilibrium(3000.0, 0.01)
        assert np.max(np.abs(xs - x_eq)) < 1e-12


@pytest.mark.parametrize("h, t_end", [(1e-6, 2e-3), (1e-4, 0.1), (1e-3, 0.3), (1e-2, 0.3), (0.1, 0.3)])
def test_cs_accurate_for_any_communication_step(fmus, reference, h, t_end):
    x0, ref = reference
    ts, xs = _run_cs(fmus["fmi2"], STEP_START(x0), {"u": 2000.0}, t_end, h)
    # cs_tolerance 1e-8: within 1e-8 m of the reference (1e-4 of the 0.1 mm response) at any step.
    assert np.max(np.abs(xs - ref(ts)[0])) < 1e-8


def test_stiff_rc_circuit_is_integrated_exactly(fmus):
    # tau = 1 us with 1 ms steps: phi reaches u within one step, no instability.
    x0 = DynamicModel(TABLE3, "cylinder").equilibrium(0.0)
    with CoSimFMU(fmus["fmi2"], {**STEP_START(x0), "tau": 1e-6}, {"u": 2000.0}) as f:
        f.step(1e-3)
        assert f.get("phi") == pytest.approx(2000.0, rel=1e-12)
        for _ in range(300):
            f.step(1e-3)
        ideal = DynamicModel(TABLE3, "cylinder", "ideal").equilibrium(2000.0)
        assert abs(f.get("x1") - ideal) < 5e-5  # settling towards the ideal-source equilibrium


def test_runs_in_libcosim(fmus, reference):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    x0, ref = reference
    ns = 10 ** 9
    ex = CosimExecution.from_step_size(step_size=ns // 1000)
    idx = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(fmus["fmi2"]), instance_name="dea"))
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    for name, value in {**STEP_START(x0), "u": 2000.0}.items():
        if name == "init_equilibrium":
            ex.boolean_initial_value(idx, vr[name], value)
        elif name == "shape_model":
            ex.string_initial_value(idx, vr[name], value)
        else:
            ex.real_initial_value(idx, vr[name], value)
    assert ex.simulate_until(ns // 2)
    assert obs.last_real_values(idx, [vr["x1"]])[0] == pytest.approx(ref(0.5)[0], abs=1e-9)


def test_two_instances_stay_independent(fmus):
    a = CoSimFMU(fmus["fmi2"], {"m": 0.02, "shape_model": "cylinder"}, {"u": 2000.0}, instance_name="a")
    b = CoSimFMU(fmus["fmi2"], {"m": 0.05, "shape_model": "cylinder"}, {"u": 0.0}, instance_name="b")
    try:
        xa, xb = [], []
        for _ in range(200):
            a.step(1e-3)
            b.step(1e-3)
            xa.append(a.get("x1"))
            xb.append(b.get("x1"))
    finally:
        a.close()
        b.close()
    _, alone = _run_cs(fmus["fmi2"], {"m": 0.02, "shape_model": "cylinder"}, {"u": 2000.0}, 0.2, 1e-3)
    np.testing.assert_array_equal(np.array(xa), alone[1:])
    assert xb[-1] == pytest.approx(DynamicModel(TABLE3.with_(m=0.05), "cylinder").equilibrium(0.0), abs=1e-12)


def test_instantiate_and_free_100_times(fmus, rss_kib):
    from fmpy import extract

    d = extract(str(fmus["fmi2"]))
    for _ in range(10):
        CoSimFMU(fmus["fmi2"], unzipdir=d).close()
    gc.collect()
    before = rss_kib()
    for _ in range(100):
        f = CoSimFMU(fmus["fmi2"], unzipdir=d)
        f.step(1e-3)
        f.close()
    gc.collect()
    assert rss_kib() - before < 20 * 1024  # no growth beyond noise (20 MiB over 100 cycles)


@pytest.mark.parametrize("kind", ["fmi2", "fmi3"])
@pytest.mark.parametrize("shape_model", ["cylinder", "exact"])
def test_state_rollback_reproduces_the_trajectory_bit_for_bit(fmus, kind, shape_model):
    with CoSimFMU(fmus[kind], {"shape_model": shape_model}, {"u": 0.0}) as f:
        for _ in range(20):
            f.step(1e-3)
        saved = f.get_state()

        def run():
            out = []
            for k in range(30):
                f.set(u=1500.0 * math.sin(0.3 * k), F_ext=0.001 * (k % 3))
                f.step(1e-3 if k % 2 else 2.5e-4)
                out.append(f.get("x1", "v", "phi", "F_el"))
            return out

        first = run()
        f.set_state(saved)
        second = run()
        f.free_state(saved)
    assert first == second


@pytest.mark.parametrize("kind", ["fmi2", "fmi3"])
def test_invalid_parameter_is_reported_and_refused(fmus, kind):
    """FMI 3: fmi3Error from exitInitializationMode (the rebuilt wrapper). FMI 2: pythonfmu cannot return
    fmi2Error there; a logged Error (and stderr), every doStep refused (Discard) and the outputs NaN, so that
    a host that ignores both cannot take them for a result (issue 30)."""
    from fmpy.fmi1 import FMICallException

    for name, value in (("mu", -1.0), ("L", 0.0), ("tau", float("nan"))):
        messages = []
        if kind == "fmi3":
            with pytest.raises(FMICallException) as err:
                CoSimFMU(fmus[kind], {name: value}, logger=messages.append)
            assert err.value.status == 3 and "ExitInitializationMode" in str(err.value)
        else:
            with CoSimFMU(fmus[kind], {name: value}, logger=messages.append) as f:
                with pytest.raises(StepDiscarded) as err:
                    f.step(1e-3)
                assert err.value.status == 2
                assert math.isnan(f.get("stretch"))  # no result of a refused initialization
        assert any(re.search(rf"\b{name}\b", m) for m in messages), messages
    messages = []
    with pytest.raises(FMICallException) if kind == "fmi3" else contextlib.nullcontext():
        with CoSimFMU(fmus[kind], {"shape_model": "spline"}, logger=messages.append):
            pass
    assert any("shape_model" in m and "cylinder" in m for m in messages)


@pytest.mark.parametrize("kind", ["fmi2", "fmi3"])
def test_step_beyond_the_physics_is_discarded_and_the_state_kept(fmus, kind):
    with CoSimFMU(fmus[kind], {"shape_model": "cylinder"}, {"u": 0.0}) as f:
        f.step(1e-3)
        before = f.get("x1", "v", "phi")
        f.set(u=float("nan"))
        with pytest.raises(StepDiscarded) as err:
            f.step(1e-3)
        assert err.value.status == 2
        assert f.get("x1", "v", "phi") == before
        assert any("non-finite" in m for _, m in f.messages)
        # Past A = 0: the cylinder's limit voltage H sqrt(mu/eps) = 19.18 kV.
        f.set(u=25000.0)
        t_fail = None
        for _ in range(2000):
            last = f.get("x1", "v", "phi")
            try:
                f.step(1e-3)
            except StepDiscarded:
                t_fail = f.time
                break
        assert t_fail is not None
        assert f.get("x1", "v", "phi") == last
        assert last[2] < TABLE3.voltage_scale
        assert any("no positive root" in m for _, m in f.messages)
        # The instance stays usable: a lower voltage steps on.
        f.set(u=1000.0)
        f.step(1e-3)
        assert math.isfinite(f.get("x1"))


def test_every_fmu_declares_minimal_dependencies(fmus):
    # No false direct feedthrough: a host closing a loop from x1 to u must not see an algebraic loop.
    from fmpy import read_model_description

    native = fmus["fmi2"].parent / "TubularDEA_native_fmi2.fmu"
    for path in (fmus["fmi2"], fmus["fmi3"], native):
        md = read_model_description(str(path))
        unknowns = list(md.outputs) + list(md.derivatives)
        assert unknowns and all(u.dependencies is not None for u in unknowns), path.name
        deps = {u.variable.name: {d.name for d in u.dependencies} for u in unknowns}
        for out in ("x1", "v", "stretch"):
            assert not deps[out] & {"u", "F_ext"}, (path.name, out, deps[out])
        assert "u" in deps["F_el"]  # electrical_model = ideal: phi follows u (conservative for rc)


_REPLAY = """
import json, math, sys
from harness.fmus.runner import CoSimFMU
path, shape, data = sys.argv[1], sys.argv[2], bytes.fromhex(sys.stdin.read())
with CoSimFMU(path, {"shape_model": shape}, {"u": 0.0}) as f:
    f.set_state(f.deserialize_state(data))
    out = []
    for k in range(30):
        f.set(u=1500.0 * math.sin(0.3 * k) + 3000.0, F_ext=0.001 * (k % 3))
        f.step(1e-3 if k % 2 else 2.5e-4)
        out.append(f.get("x1", "v", "phi", "F_el"))
print(json.dumps(out))
"""


@pytest.mark.parametrize("kind", ["fmi2", "fmi3"])
@pytest.mark.parametrize("shape_model", ["cylinder", "uniaxial", "surrogate", "exact"])
def test_a_serialized_state_replays_bit_for_bit_in_another_process(fmus, kind, shape_model):
    import json
    import subprocess
    import sys

    from fmpy import read_model_description

    md = read_model_description(str(fmus[kind]))
    assert md.coSimulation.canSerializeFMUstate
    with CoSimFMU(fmus[kind], {"shape_model": shape_model}, {"u": 0.0}) as f:
        for k in range(20):
            f.set(u=200.0 * k)
            f.step(1e-3)
        saved = f.get_state()
        data = f.serialize_state(saved)
        here = []
        for k in range(30):
            f.set(u=1500.0 * math.sin(0.3 * k) + 3000.0, F_ext=0.001 * (k % 3))
            f.step(1e-3 if k % 2 else 2.5e-4)
            here.append(f.get("x1", "v", "phi", "F_el"))
        f.free_state(saved)
    p = subprocess.run([sys.executable, "-c", _REPLAY, str(fmus[kind]), shape_model], input=data.hex(), text=True,
                       capture_output=True, cwd=Path(__file__).resolve().parents[1], timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert json.loads(p.stdout.strip().splitlines()[-1]) == here


@pytest.mark.parametrize("kind", ["fmi2", "fmi3"])
def test_reads_and_rejected_steps_leave_no_trace_with_the_exact_shape(fmus, kind):
    """Issue 19 item 8: outputs are pure functions of the state, and a Discarded step is as if never asked."""
    def run(read):
        xs = []
        with CoSimFMU(fmus[kind], {"shape_model": "exact"}, {"u": 0.0}) as f:
            for k in range(25):
                f.set(u=4000.0 + 2000.0 * math.sin(0.4 * k))
                f.step(1e-3)
                if read:
                    a = f.get("F_el", "r_min")
                    assert f.get("F_el", "r_min") == a  # a second read at the same state: the same bits
                xs.append(f.get("x1"))
            if read:  # a step the physics cannot take (pull-in on the way to 25 kV), then one valid step twice
                saved = f.get_state()
                f.set(u=25000.0)
                with pytest.raises(StepDiscarded):
                    f.step(2.0)
                f.set(u=4000.0)
                f.step(1e-3)
                after_discard = f.get("x1", "v")
                f.set_state(saved)  # (the state holds the inputs too)
                f.set(u=4000.0)
                f.step(1e-3)
                assert f.get("x1", "v") == after_discard
                f.free_state(saved)
        return xs

    assert run(read=True) == run(read=False)


def test_fmi3_refuses_a_foreign_token_and_missing_resources_with_a_message(fmus, tmp_path):
    """Issue 19 items 7 and 11 in the Python FMI 3.0 FMU (its rebuilt wrapper): NULL from instantiation, a
    logged message, no crash or hang. (pythonfmu's FMI 2.0 wrapper checks neither: use the native FMU.)"""
    import shutil

    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(fmus["fmi3"]))
    d = extract(str(fmus["fmi3"]), str(tmp_path / "fmu"))
    for token, drop_resources, want in (("{00000000-0000-0000-0000-000000000000}", False, "wrong instantiation token"),
                                        (md.guid, True, "without its resources")):
        if drop_resources:
            shutil.rmtree(Path(d) / "resources")
            (Path(d) / "resources").mkdir()
        messages = []
        f = FMU3Slave(guid=token, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier)
        with pytest.raises(Exception):
            f.instantiate(logMessage=lambda env, status, category, message: messages.append(message.decode()))
        assert any(want in m for m in messages), messages


@pytest.mark.parametrize("kind", ["fmi2", "fmi3"])
def test_calls_in_the_wrong_state_change_nothing(fmus, kind):
    """Issue 19 item 4: a fixed parameter after initialization, a set or a doStep after terminate: refused
    (fmi3Error; pythonfmu's FMI 2 wrapper cannot return fmi2Error for a set: a logged Error), nothing changes."""
    from fmpy.fmi1 import FMICallException

    refused = pytest.raises(FMICallException) if kind == "fmi3" else contextlib.nullcontext()
    f = CoSimFMU(fmus[kind], {"shape_model": "cylinder"}, {"u": 2000.0})
    try:
        f.step(1e-3)
        stretch = f.get("stretch")
        with refused:
            f.set(L=0.12)
        assert f.get("stretch") == stretch
        with refused:
            f.set(electrical_model="ideal")
        f.set(u=3000.0)
        f.step(1e-3)
        assert f.get("phi") != 3000.0  # still the RC circuit
        assert any("fixed parameter" in m for _, m in f.messages)
        f.fmu.terminate()
        x = f.get("x1", "v", "phi")
        with refused:
            f.set(u=5000.0)
        with pytest.raises(StepDiscarded):
            f.step(1e-3)
        assert f.get("x1", "v", "phi") == x
        with refused:  # terminate again: the call-sequence table (calls.py) allows it in the running phase only
            f.fmu.terminate()
        assert any("fmi2Terminate in the terminated phase" in m or "fmi3Terminate in the terminated phase" in m
                   for _, m in f.messages), f.messages
    finally:  # no close(): it would terminate a third time
        f.fmu.freeInstance()
        shutil.rmtree(f.unzipdir, ignore_errors=True)


def test_fmi3_misuse_is_an_error_and_the_instance_stays_usable(fmus):
    """Issue 19 item 5 in the Python FMI 3.0 FMU (the rebuilt wrapper): Error, then the instance steps on."""
    from fmpy.fmi1 import FMICallException

    with CoSimFMU(fmus["fmi3"], {"shape_model": "cylinder"}, {"u": 2000.0}) as f:
        vr = {n: f._vr(n) for n in ("x1", "n_shape_solves")}
        for call in (lambda: f.fmu.getFloat64([987654]), lambda: f.fmu.getFloat64([vr["n_shape_solves"]]),
                     lambda: f.fmu.setFloat64([vr["x1"]], [float("nan")]), lambda: f.fmu.setFMUState(None)):
            with pytest.raises(FMICallException) as err:
                call()
            assert err.value.status == 3
            f.step(1e-3)
            assert math.isfinite(f.get("x1"))
