"""Hard cases through the FMUs (issue 8): each with its expected behaviour."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from tubular_dea import TABLE3, DynamicModel, ShapeSolver
from tubular_dea.errors import ConvergenceError, DomainError, StepInputError
from tubular_dea.params import STRETCH_MAX
from tubular_dea.stepping import Plant

from harness import scenes as S
from harness.fmus.runner import CoSimFMU, StepDiscarded

PULL_IN_20GF = 12849.93  # V, the full shape's limit point at 20.04 gf (tests/test_shape.py)


@pytest.fixture(scope="module")
def fmu2(built_fmus):
    return built_fmus[0]


@pytest.fixture(scope="module")
def fmu3(built_fmus):
    return built_fmus[1]


def _stays_put(path, params, u, steps=50):
    with CoSimFMU(path, params, {"u": u}) as f:
        x0 = f.get("x1")
        for _ in range(steps):
            f.step(1e-3)
        return x0, f.get("x1")


@pytest.mark.parametrize("frac", [0.9, 0.99, 0.999])
def test_near_pull_in_the_full_shape_initializes_and_stays_put(fmu2, frac):
    x0, x1 = _stays_put(fmu2, {"shape_model": "surrogate", "electrical_model": "ideal"}, frac * PULL_IN_20GF)
    assert abs(x1 - x0) < 1e-9
    assert x0 / TABLE3.L < 1.2752  # below the limit point's stretch
    if frac == 0.999:
        exact = ShapeSolver(TABLE3).solve_force(TABLE3.m * TABLE3.g, frac * PULL_IN_20GF).x1
        assert x0 == pytest.approx(exact, abs=1e-6)  # the surrogate near its fold


@pytest.mark.parametrize("frac", [0.9, 0.99, 0.999])
def test_near_the_cylinders_limit_A_to_0_it_initializes_and_stays_put(fmu2, frac):
    u = frac * TABLE3.voltage_scale
    # the stretch grows without bound as A -> 0: (1 - e) lambda^4 > 1 at the root of eq 24 (the core)
    x_eq = DynamicModel(TABLE3, "cylinder", "ideal").equilibrium(u)
    assert x_eq / TABLE3.L > (1.0 - frac ** 2) ** -0.25
    if x_eq > STRETCH_MAX * TABLE3.L:  # 99.9 %: stretch 48, beyond what the elastomer can do: refused
        with CoSimFMU(fmu2, {"shape_model": "cylinder", "electrical_model": "ideal"}, {"u": u}) as f:
            with pytest.raises(StepDiscarded, match=r"stretch x1/L = 47.97 .* beyond 6"):
                f.step(1e-3)
        return
    x0, x1 = _stays_put(fmu2, {"shape_model": "cylinder", "electrical_model": "ideal"}, u)  # 1.66, 5.18
    assert x0 == pytest.approx(x_eq, rel=1e-12) and abs(x1 - x0) < 1e-9 * x0


def test_slow_ramp_across_pull_in_runs_away_then_discards_cleanly(fmu2):
    summary, rows = S.run_open_loop(S.load(S.SCENES_DIR / "hard_pull_in_ramp.toml"))
    assert summary["status"] == "discarded"
    assert "limit point" in summary["messages"][-1] or "snap" in summary["messages"][-1]
    x = rows[:, 3]
    assert np.all(np.isfinite(x))
    # the runaway: past the pull-in voltage the disk leaves towards the limit point's stretch
    assert rows[-1, 1] > PULL_IN_20GF
    assert x[-1] / TABLE3.L > 1.274


def test_step_past_pull_in_and_rollback_after_discard(fmu2):
    with CoSimFMU(fmu2, {"shape_model": "surrogate", "electrical_model": "ideal"}, {"u": 12000.0}) as f:
        good = f.get_state()
        x_good = f.get("x1", "v")
        f.set(u=14000.0)
        # communication steps of 10 ms (the runaway reaches the limit point at about 37 ms with either 1 ms or
        # 10 ms: the same Discard, "no symmetric shape ... beyond the limit point", state kept): the FMU's own
        # sub-steps do the work, the host's step count only adds calls (about 13 s against 22 s idle)
        with pytest.raises(StepDiscarded, match="beyond the limit point"):  # within 2 s (a hang: pytest-timeout)
            for _ in range(200):
                f.step(1e-2)
        assert all(math.isfinite(v) for v in f.get("x1", "v"))
        f.set_state(good)  # back to the last good state, carry on
        assert f.get("x1", "v") == x_good
        f.set(u=12000.0)
        for _ in range(10):
            f.step(1e-3)
        assert f.get("x1") == pytest.approx(x_good[0], abs=1e-9)


def test_slack_membrane_free_flight_then_caught(fmu2):
    summary, rows = S.run_open_loop(S.load(S.SCENES_DIR / "hard_slack_throw.toml"))
    assert summary["status"] == "ok"
    F = rows[:, 5]
    slack = F == 0.0
    assert slack[:5].all()  # thrown from above the natural length: no force
    # free flight: while slack only gravity and damping act, dv/dt = g - c v/m
    v = rows[:, 4]
    k = np.nonzero(slack[:-1] & slack[1:])[0][:20]
    v_mid = 0.5 * (v[k] + v[k + 1])
    assert np.allclose(np.diff(v)[k] / 1e-3, TABLE3.g - TABLE3.c * v_mid / TABLE3.m, rtol=1e-4)
    assert not slack[-100:].any()  # caught again: the membrane carries the load
    assert F[-1] == pytest.approx(TABLE3.m * TABLE3.g, rel=0.05)


@pytest.mark.parametrize("shape_model", ["cylinder", "surrogate"])
@pytest.mark.parametrize("load_g", [1.0, 20.04, 369.0])
def test_small_and_large_loads_up_to_stretch_2(fmu2, shape_model, load_g):
    x0, x1 = _stays_put(fmu2, {"shape_model": shape_model, "m": load_g * 1e-3}, 0.0)
    assert abs(x1 - x0) < 1e-9 * x0
    if load_g == 369.0 and shape_model == "surrogate":
        assert x0 / TABLE3.L == pytest.approx(2.0, abs=0.01)  # 369.6 gf doubles the length


@pytest.fixture(scope="module")
def reference():
    dm = DynamicModel(TABLE3)
    x0 = dm.equilibrium(0.0)
    sol = solve_ivp(lambda t, y: dm.rhs(*y, 2000.0), (0, 3.0), [x0, 0.0, 0.0], method="DOP853",
                    rtol=1e-12, atol=1e-15, dense_output=True)
    return x0, sol.sol


def test_communication_steps_from_1e7_to_1s_and_variable_steps(fmu2, reference):
    x0, ref = reference
    start = dict(shape_model="cylinder", init_equilibrium=False, x1_0=x0, v_0=0.0, phi_0=0.0)
    with CoSimFMU(fmu2, start, {"u": 2000.0}) as f:
        for _ in range(1000):
            f.step(1e-7)
        assert f.get("x1") == pytest.approx(ref(1e-4)[0], abs=1e-12)
    with CoSimFMU(fmu2, start, {"u": 2000.0}) as f:
        for _ in range(3):
            f.step(1.0)
        assert f.get("x1") == pytest.approx(ref(3.0)[0], abs=1e-8)
    rng = np.random.default_rng(3)
    with CoSimFMU(fmu2, start, {"u": 2000.0}) as f:
        while f.time < 0.5:
            f.step(float(min(10 ** rng.uniform(-5, -2), 0.5 - f.time + 1e-12)))
        assert f.get("x1") == pytest.approx(ref(f.time)[0], abs=1e-8)


def test_negative_voltage_acts_as_its_square(fmu2):
    runs = []
    for u in (2000.0, -2000.0):
        with CoSimFMU(fmu2, {}, {"u": 0.0}) as f:
            xs = []
            for k in range(300):
                f.set(u=u if k > 10 else 0.0)
                f.step(1e-3)
                xs.append(f.get("x1"))
            runs.append(xs)
    assert runs[0] == runs[1]


def test_no_damping_conserves_energy(fmu2):
    p = TABLE3.with_(c=0.0)
    x_eq = DynamicModel(p).equilibrium(0.0)
    from scipy.integrate import quad

    spring = DynamicModel(p).spring

    def energy(x, v):
        return 0.5 * p.m * v * v + quad(lambda s: spring.force(s, 0.0), x_eq, x, epsabs=1e-15)[0] \
            - p.m * p.g * (x - x_eq)

    start = dict(shape_model="cylinder", c=0.0, init_equilibrium=False, x1_0=1.005 * x_eq, v_0=0.0, phi_0=0.0, cs_tolerance=1e-11)
    with CoSimFMU(fmu2, start, {"u": 0.0}) as f:
        E0 = energy(*f.get("x1", "v"))
        for _ in range(1000):
            f.step(1e-3)
        E1 = energy(*f.get("x1", "v"))
    assert E1 == pytest.approx(E0, rel=1e-6)


@pytest.mark.parametrize("kind", ["fmi2", "fmi3"])
def test_bad_input_gets_the_standard_status(built_fmus, kind):
    path = built_fmus[0] if kind == "fmi2" else built_fmus[1]
    refused = 2 if kind == "fmi2" else 3  # pythonfmu cannot return fmi2Error
    for name, value in (("u", float("inf")), ("F_ext", float("nan"))):
        with CoSimFMU(path, {}, {"u": 0.0}) as f:
            before = f.get("x1", "v", "phi")
            f.set(**{name: value})
            with pytest.raises(StepDiscarded) as err:
                f.step(1e-3)
            assert err.value.status == 2 and f.get("x1", "v", "phi") == before
    # the exact shape model refuses an aspect ratio it does not support: fmi3Error at initialization (the
    # rebuilt wrapper), a logged Error and refused steps in FMI 2
    messages = []
    if kind == "fmi3":
        from fmpy.fmi1 import FMICallException

        with pytest.raises(FMICallException) as err:
            CoSimFMU(path, {"shape_model": "exact", "L": 0.5}, logger=messages.append)
        assert err.value.status == refused
    else:
        with CoSimFMU(path, {"shape_model": "exact", "L": 0.5}, logger=messages.append) as f:
            with pytest.raises(StepDiscarded) as err:
                f.step(1e-3)
            assert err.value.status == refused
    assert any("aspect ratio" in m for m in messages)


def test_step_before_initialization_is_refused(fmu3):
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(fmu3))
    d = extract(str(fmu3))
    f = FMU3Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier)
    f.instantiate()
    with pytest.raises(FMICallException) as err:
        f.doStep(0.0, 1e-3)
    assert err.value.status == 3
    f.freeInstance()


# -- property-based ------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(scale=st.floats(0.5, 2.0), mu=st.floats(2e4, 2e5), m=st.floats(1e-3, 0.2), x=st.floats(0.5, 2.5),
       phi=st.floats(-30000, 30000), v=st.floats(-1, 1), shape=st.sampled_from(["cylinder", "uniaxial"]))
def test_physics_core_rhs_is_finite_or_a_clean_domain_error(scale, mu, m, x, phi, v, shape):
    p = TABLE3.with_(R=TABLE3.R * scale, mu=mu, m=m)
    dm = DynamicModel(p, shape)
    try:
        out = dm.rhs(x * p.L, v, phi, phi)
    except DomainError:
        return
    assert all(math.isfinite(o) for o in out)


@pytest.fixture(scope="module")
def instance(fmu2):
    f = CoSimFMU(fmu2, {"shape_model": "surrogate"}, {"u": 2000.0})
    yield f
    f.close()


@pytest.fixture(scope="module")
def after_one_step_from_rest(fmu2):
    """x1, v, phi after one 1 ms step at 2 kV from the instance's start, in an instance of its own."""
    with CoSimFMU(fmu2, {"shape_model": "surrogate"}, {"u": 2000.0}) as f:
        f.step(1e-3)
        return f.get("x1", "v", "phi")


#: Steps every FMU must discard whatever the state: a non-finite input (a terminal Discard).
MUST_DISCARD = [(math.nan, 0.0, 1e-3), (math.inf, 0.0, 1e-3), (-math.inf, 0.0, 1e-2)]


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seq=st.lists(st.tuples(st.one_of(st.floats(-25000, 25000), st.just(math.nan), st.just(math.inf)),
                              st.floats(-0.5, 0.5),
                              st.sampled_from([1e-4, 1e-3, 1e-2])), min_size=0, max_size=8),
       last=st.sampled_from(MUST_DISCARD))
def test_fmu_steps_are_finite_or_discarded_bounded_in_time_and_roll_back_exactly(instance, after_one_step_from_rest,
                                                                                seq, last):
    f = instance
    start = f.get_state()
    x_start = f.get("x1", "v", "phi")
    discarded = False
    for u, F, h in [*seq, last]:  # ends with a step that must be discarded, unless one was already
        before = f.get("x1", "v", "phi")
        f.set(u=u, F_ext=F)
        try:
            f.step(h)  # returns: a step that hangs is pytest-timeout's (pyproject.toml), not a wall-time bound
        except StepDiscarded:
            discarded = True
        vals = f.get("x1", "v", "phi")
        assert all(math.isfinite(v) for v in vals)
        if discarded:  # the FMU kept the last good state, bit for bit
            assert vals == before, (u, F, h, before, vals)
            break
    assert discarded, f"{last} was not discarded"
    f.set_state(start)
    assert f.get("x1", "v", "phi") == x_start
    # recovered: from the restored state the FMU steps on exactly as a fresh instance does from rest
    f.set(u=2000.0, F_ext=0.0)
    f.step(1e-3)
    assert f.get("x1", "v", "phi") == after_one_step_from_rest
    f.set_state(start)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(seq=st.lists(st.tuples(st.sampled_from([0.0, 2000.0, 6000.0, 11000.0, 13360.0, 25000.0, -3000.0]),
                              st.sampled_from([1e-3, 0.02, 10.0, 1e-12])), min_size=1, max_size=25),
       electrical=st.sampled_from(["rc", "ideal", "charge"]))
def test_after_a_discard_a_valid_input_steps_on_uniaxial(seq, electrical):
    """Issue 19 item 10: from the state a Discard kept, a valid input steps on (no setFMUstate needed)."""
    dm = DynamicModel(TABLE3, "uniaxial", electrical)
    p = Plant(dm, dm.equilibrium(0.0), 0.0, 0.0)
    for u, h in seq:
        try:
            p.step(h, u)
        except (DomainError, ConvergenceError, StepInputError):
            p.step(1e-3, 0.0)  # must not raise: 0 V from the kept state is a step the physics can take
