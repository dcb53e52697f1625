"""The core's time stepper (tubular_dea.stepping) against scipy's DOP853, without an FMU."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tubular_dea import TABLE3, DynamicModel, Plant, StepInputError
from tubular_dea.errors import DomainError
from tubular_dea.stepping import VELOCITY_SCALE


def _reference(dm, x0, v0, phi0, drive, t_end, h):
    """DOP853 at rtol 1e-12 over each held-input interval (the stepper's zero-order hold)."""
    y = [x0, v0, phi0]
    out = [list(y)]
    for k in range(int(round(t_end / h))):
        u, F = drive(k * h)
        sol = solve_ivp(lambda t, s: dm.rhs(*s, u, F), (0.0, h), y, method="DOP853", rtol=1e-12, atol=1e-15)
        y = list(sol.y[:, -1])
        if dm.electrical_model == "ideal":
            y[2] = u
        out.append(list(y))
    return np.array(out)


def _run(plant, drive, t_end, h):
    out = [[plant.x1, plant.v, plant.phi]]
    for k in range(int(round(t_end / h))):
        u, F = drive(k * h)
        plant.step(h, u, F)
        out.append([plant.x1, plant.v, plant.phi])
    return np.array(out)


def _sine(t):
    return 6000.0 + 5000.0 * math.sin(2 * math.pi * 0.5 * t), (0.02 if 0.2 <= t < 0.21 else 0.0)


@pytest.mark.parametrize("shape_model, electrical_model, h", [
    ("cylinder", "rc", 1e-3), ("cylinder", "rc", 2e-2), ("uniaxial", "rc", 1e-3), ("cylinder", "ideal", 1e-3),
])
def test_stepper_agrees_with_dop853(shape_model, electrical_model, h):
    dm = DynamicModel(TABLE3, shape_model, electrical_model)
    x0 = dm.equilibrium(1000.0)
    ref = _reference(dm, x0, 0.0, 1000.0, _sine, 0.6, h)
    got = _run(Plant(dm, x0, 0.0, 1000.0, tolerance=1e-10), _sine, 0.6, h)
    swing = np.ptp(ref[:, 0])
    assert swing > 1e-4  # the drive moves the disk (0.1 mm and more)
    # Tolerance 1e-10 on the scales L (x1) and L * VELOCITY_SCALE (v): x1 within 10 tolerances
    # of L plus the velocity's tolerance over the run (5e-9 m; the voltage jumps of the ideal
    # source make that term count).
    tol, t_end = 1e-10, 0.6
    assert np.max(np.abs(got[:, 0] - ref[:, 0])) < 10 * tol * TABLE3.L * (1.0 + VELOCITY_SCALE * t_end)
    assert np.max(np.abs(got[:, 2] - ref[:, 2])) < 1e-9 * 11000.0


def test_stiff_rc_circuit_is_exact_for_any_tau():
    # phi(h) = u + (phi0 - u) exp(-h/tau), the closed-form solution of eq 31
    dm = DynamicModel(TABLE3.with_(tau=1e-6))
    plant = Plant(dm, dm.equilibrium(0.0), 0.0, 0.0)
    plant.step(1e-3, 2000.0)
    assert plant.phi == 2000.0 + (0.0 - 2000.0) * math.exp(-1e-3 / 1e-6)
    plant.step(1e-3, 500.0)
    assert plant.phi == pytest.approx(500.0, rel=1e-15)


def test_free_fall_without_membrane_force_matches_the_closed_form():
    # Slack membrane (x1 well above L, F_el = 0), no damping: x1(t) = x0 + v0 t + g t^2 / 2.
    dm = DynamicModel(TABLE3.with_(c=0.0))
    x0, v0 = 0.5 * TABLE3.L, -0.3
    plant = Plant(dm, x0, v0, 0.0, tolerance=1e-12)
    for _ in range(20):
        plant.step(1e-3, 0.0)
    t = 0.02
    assert dm.spring.force(plant.x1, 0.0) == 0.0
    assert plant.x1 == pytest.approx(x0 + v0 * t + 0.5 * TABLE3.g * t * t, rel=1e-13)
    assert plant.v == pytest.approx(v0 + TABLE3.g * t, rel=1e-13)


def test_a_refused_step_leaves_the_state_and_the_next_step_unchanged():
    dm = DynamicModel(TABLE3)
    a = Plant(dm, dm.equilibrium(0.0), 0.0, 0.0)
    b = Plant(DynamicModel(TABLE3), a.x1, 0.0, 0.0)
    for plant in (a, b):
        plant.step(1e-3, 2000.0)
    before = a.snapshot()
    for bad in (dict(h=0.0, u=1.0), dict(h=-1e-3, u=1.0), dict(h=math.nan, u=1.0), dict(h=1e-3, u=math.inf)):
        with pytest.raises(StepInputError):
            a.step(bad["h"], bad["u"])
        assert a.snapshot() == before
    ideal = Plant(DynamicModel(TABLE3, electrical_model="ideal"), a.x1, 0.0, 0.0)
    kept = ideal.snapshot()
    with pytest.raises(DomainError):  # A = 1 - Phi*^2 <= 0: eq 24 has no positive root
        ideal.step(1e-3, 1.01 * TABLE3.voltage_scale)
    assert ideal.snapshot() == kept
    for plant in (a, b):
        plant.step(1e-3, 2500.0)
    assert a.snapshot() == b.snapshot()


def test_snapshot_restore_replays_bit_for_bit_with_the_exact_shape():
    dm = DynamicModel(TABLE3, "exact")
    plant = Plant(dm, dm.equilibrium(0.0), 0.0, 0.0)
    plant.step(1e-3, 2000.0)
    saved = plant.snapshot()
    first = [(plant.step(1e-3, 2000.0), plant.x1)[1] for _ in range(5)]
    plant.restore(saved)
    again = [(plant.step(1e-3, 2000.0), plant.x1)[1] for _ in range(5)]
    assert first == again


def test_derivatives_are_eqs_29_to_31():
    dm = DynamicModel(TABLE3)
    p = TABLE3
    x1, v, phi, u, F_ext = 0.0826, 0.01, 1500.0, 2000.0, 0.003
    dx, dv, dphi = Plant(dm, x1, v, phi).derivatives(u, F_ext)
    lam = x1 / p.L
    F_el = p.force_scale * ((1 - p.e(phi)) * lam - lam ** -3)  # eq 34
    assert dx == v
    assert dv == pytest.approx(p.g + (F_ext - F_el - p.c * v) / p.m, rel=1e-14)
    assert dphi == pytest.approx((u - phi) / p.tau, rel=1e-15)


def test_a_step_that_would_need_too_many_sub_steps_is_refused_not_a_hang():
    # The fuzzer's doStep(1e308) never returned: the sub-step count is bounded.
    from tubular_dea.errors import ConvergenceError
    from tubular_dea.stepping import MAX_SUBSTEPS

    dm = DynamicModel(TABLE3)
    plant = Plant(dm, dm.equilibrium(0.0), 0.0, 0.0)
    plant.step(1e-3, 2000.0)
    before = plant.snapshot()
    with pytest.raises(ConvergenceError, match=str(MAX_SUBSTEPS)):
        plant.step(1e308, 2000.0)
    assert plant.snapshot() == before


def test_a_denormal_step_does_not_shrink_the_next_steps_sub_steps():
    # The fuzzer's h = 5e-324 was carried over as the sub-step size; the next 1 ms step then
    # climbed back by x5 per sub-step. The carried size is error control's proposal.
    dm = DynamicModel(TABLE3)
    a = Plant(dm, dm.equilibrium(0.0), 0.0, 0.0)
    a.step(1e-3, 2000.0)
    carried = a.snapshot().substep
    a.step(5e-324, 2000.0)
    assert a.snapshot().substep == carried


def test_the_bottom_disk_never_passes_through_the_top_disk():
    # A large upward force: the cylinder's closed form would push further up past x1 = 0 and run
    # away (the fuzzer saw x1 = -1e20 m with every step OK). The step that would cross is refused.
    from tubular_dea import ContactError

    dm = DynamicModel(TABLE3)
    plant = Plant(dm, dm.equilibrium(0.0), 0.0, 0.0)
    with pytest.raises(ContactError):
        for _ in range(10000):
            kept = plant.snapshot()
            plant.step(1e-3, 0.0, -50.0)
    assert plant.snapshot() == kept and plant.x1 > 0.0


def test_the_fmus_shape_solves_run_on_one_blas_thread():
    # The FMU's own limit (tubular_dea.threads.OneBlasThread), whatever the host's BLAS threads: on a busy
    # 2-core machine two spinning OpenBLAS threads made a warm exact solve twice as slow.
    pytest.importorskip("threadpoolctl")
    import scipy.linalg  # noqa: F401 -- scipy's own OpenBLAS must be loaded to be limited
    from threadpoolctl import ThreadpoolController

    from tubular_dea.threads import OneBlasThread as _OneBlasThread

    before = [lib["num_threads"] for lib in ThreadpoolController().info()]
    one = _OneBlasThread()
    for _ in range(2):  # the context is made once and entered at every step
        with one:
            assert all(lib["num_threads"] == 1 for lib in ThreadpoolController().info() if lib["user_api"] == "blas")
        assert [lib["num_threads"] for lib in ThreadpoolController().info()] == before  # the host's counts put back


def _fenced(edge):
    """The cylinder's model with a wall at x1 = edge: past it the spring raises DomainError (the table's end,
    the shape family's end, A <= 0 stand for it in the real springs)."""
    dm = DynamicModel(TABLE3)
    inner = dm.spring.force

    def force(x1, phi):
        if x1 > edge:
            raise DomainError(f"x1 = {x1!r} m is past the wall at {edge!r} m")
        return inner(x1, phi)

    dm.spring.force = force
    return dm


def test_a_stage_that_overshoots_the_domain_shrinks_the_sub_step():
    # A 1 s sub-step carried over from rest and a 1 s step, the disk moving at 0.01 m/s: its stages land 2 mm
    # away, past a wall 1 mm below, while the trajectory swings by v/omega = 0.16 mm only. Before, the
    # step was Discarded; now the stage's sub-step is rejected and the trajectory is the unfenced one.
    from tubular_dea.stepping import PlantState

    x0 = DynamicModel(TABLE3).equilibrium(0.0)
    fenced, free = Plant(_fenced(x0 + 1e-3), x0, 0.01, 0.0), Plant(DynamicModel(TABLE3), x0, 0.01, 0.0)
    fenced.restore(PlantState((x0, 0.01), 0.0, 1.0, None, None))
    fenced.step(1.0, 0.0)
    free.step(1.0, 0.0)
    assert fenced.x1 == pytest.approx(free.x1, abs=1e-9)  # the sub-steps differ, not the trajectory
    assert fenced.v == pytest.approx(free.v, abs=1e-8)


def test_a_trajectory_that_reaches_the_domains_edge_raises_and_keeps_the_state():
    # The same swing against a wall 0.05 mm below: the trajectory itself crosses it (no smaller step helps)
    x0 = DynamicModel(TABLE3).equilibrium(0.0)
    plant = Plant(_fenced(x0 + 5e-5), x0, 0.01, 0.0)
    with pytest.raises(DomainError, match="past the wall"):
        for _ in range(100):
            kept = plant.snapshot()
            plant.step(1e-3, 0.0)
    assert plant.snapshot() == kept and plant.x1 < x0 + 5e-5
    # and it got there: the wall is within the disk's travel in a nanosecond's sub-step (EDGE_SUBSTEP)
    assert x0 + 5e-5 - plant.x1 < 0.01 * 1e-3
