"""The exact shape model made fast (issue 16): the same answers as the Newton solver it replaced.

* The FMU's trajectories on the three scenes of the issue (2 kV step, 0.5 Hz
  sine 6 +- 5 kV, 0.003 Hz closed loop) stay within 1e-10 m of those the
  full-Newton solver gave before the change (``tests/data/exact_reference.json``,
  written by ``tests/exact_cases.py`` from that commit's FMU).
* At random points (hypothesis, fixed seed) the chord iteration, alone or for
  a batch of stages, returns the force the Newton solver (the path every
  solve took before, kept as the fallback) gives from the same warm start,
  and its fields satisfy the collocation equations: one exact Newton
  correction from them is below NEWTON_TOL.
* The sensitivities it hands out (``force_and_gradient``) are the cold solver's.

Timings are in ``python -m harness bench`` (keys ``exact_*``), not here.
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import lu_factor, lu_solve

from tubular_dea import TABLE3
from tubular_dea import collocation as col
from tubular_dea.shape import ShapeSolver

import exact_cases

P = TABLE3
REFERENCE = exact_cases.load_reference()


@pytest.mark.parametrize("name", sorted(exact_cases.CASES))
def test_trajectory_stays_within_1e_10_m_of_the_newton_solvers(built_fmus, name):
    x, _ = exact_cases.run_case(name, built_fmus[0])  # the whole scene (1, 2 and 20 s)
    ref = REFERENCE[name]
    assert len(x) == len(ref)
    worst = max(abs(a - b) for a, b in zip(x, ref))
    assert worst < 1e-10, f"{name}: {worst:.3e} m from the Newton solver's trajectory"


def _newton_correction(solver, state):
    """max |J^-1 r| at a state, with J the exact Jacobian there: how far it is from the discrete solution."""
    g = col._hot_grid(state.n, solver.half)
    res, aux = col._residual(solver.material, g.Dxi, g.wxi, state.zeta, state.e, state.rho, state.theta,
                             state.lam, state.t)
    J = g.template.copy()
    col._update_jacobian(J, g.Dxi, g.wxi, state.lam, aux)
    return float(np.abs(lu_solve(lu_factor(J), res)).max())


def _newton_force(solver, x1, phi):
    """The force by Newton from the solver's warm start (the solver before issue 16), leaving it untouched."""
    st_ = solver._newton_adaptive(0.5 * x1 / P.R, P.e(phi), solver.last)
    return st_.t * P.force_scale


# a start (stretch, voltage) and up to six moves from it, as a time step's stages make them. (Closer to
# the slack end the chord contracts slowly: it hands over to Newton, which the integrator then uses.)
START = st.tuples(st.floats(5.0, 60.0), st.floats(0.0, 10500.0))  # load (gf), voltage (V)
F_TOL = 10 * col.NEWTON_TOL * P.force_scale  # N: both solutions are within NEWTON_TOL of the discrete one
MOVES = st.lists(st.tuples(st.floats(-2e-4, 2e-4), st.floats(-30.0, 30.0)), min_size=1, max_size=6)


def _warm_solver(load_gf, phi):
    """A solver whose warm start is the equilibrium under the load, with a factorization."""
    solver = ShapeSolver(P)
    x1 = solver.solve_force(load_gf * 9.80665e-3, phi).x1
    solver.force(x1 * 1.00001, phi)
    return solver, x1


@settings(max_examples=25, deadline=None, derandomize=True)
@given(START, MOVES)
def test_chord_solves_agree_with_newton(start, moves):
    solver, x1 = _warm_solver(*start)
    newton_solves = []
    fallback = solver._solve_from
    solver._solve_from = lambda *a: newton_solves.append(a) or fallback(*a)
    phi = start[1]
    for dx, dphi in moves:
        x1, phi = x1 * (1.0 + dx), max(0.0, phi + dphi)
        F_newton = _newton_force(solver, x1, phi)
        F = solver.force(x1, phi)
        st_ = solver.last
        assert F == pytest.approx(F_newton, rel=0, abs=F_TOL)
        assert st_.error <= solver.rtol
        assert _newton_correction(solver, st_) < 10 * col.NEWTON_TOL
    assert not newton_solves  # the chord, not the fallback, did the work


@settings(max_examples=15, deadline=None, derandomize=True)
@given(START, st.floats(1e-6, 1e-4), st.floats(0.0, 20.0))
def test_a_batch_of_stages_agrees_with_cold_newton(start, spread, dphi):
    solver, x1 = _warm_solver(*start)
    phi = start[1]
    c = np.array([0.2, 0.3, 0.8, 8 / 9, 1.0, 1.0])  # the Dormand-Prince stages' times
    xs = (x1 * (1.0 + spread * c)).tolist()
    phis = (phi + dphi * c).tolist()
    batch = solver.stage_batch()
    for _ in range(8):
        done = batch.sweep(xs, phis)
        if done is not False:
            break
    assert done is True
    for i, (xi, pi, F) in enumerate(zip(xs, phis, batch.forces)):
        assert F == pytest.approx(_newton_force(solver, xi, pi), rel=0, abs=F_TOL)
        assert _newton_correction(solver, batch.batch.state(i)) < 10 * col.NEWTON_TOL


@pytest.mark.parametrize("phi", [0.0, 2000.0, 9000.0])
def test_sensitivities_after_chord_solves_are_the_cold_solvers(phi):
    solver = ShapeSolver(P)
    x1 = solver.solve_force(P.m * P.g, phi).x1
    for k in range(5):  # chord solves move the warm start away from its factorization
        solver.force(x1 * (1.0 + 3e-4 * k), phi + 5.0 * k)
    got = solver.force_and_gradient(x1 * 1.0013, phi + 22.0)
    want = ShapeSolver(P).force_and_gradient(x1 * 1.0013, phi + 22.0, warm=False)  # cold: from the cylinder
    assert got[0] == pytest.approx(want[0], rel=1e-10)
    assert got[1] == pytest.approx(want[1], rel=1e-8)
    if phi > 0.0:
        assert got[2] == pytest.approx(want[2], rel=1e-8)
    assert solver.last.exact_sensitivities


def test_a_restored_warm_start_rebuilds_the_factorization_to_the_bit():
    """The chord's LU is not serialized: it is rebuilt from its point, and the next solves give the same bits."""
    solver = ShapeSolver(P)
    x1 = solver.solve_force(P.m * P.g, 3000.0).x1
    solver.force(x1 * 1.0001, 3000.0)
    plain = solver.warm_start().to_plain()
    a = [solver.force(x1 * (1.0 + 1e-4 * k), 3000.0 + k) for k in range(4)]
    other = ShapeSolver(P)
    other.set_warm_start(col.CollocationState.from_plain(plain))
    b = [other.force(x1 * (1.0 + 1e-4 * k), 3000.0 + k) for k in range(4)]
    assert a == b
    assert not math.isnan(a[-1])


def test_a_stage_through_the_top_disk_is_contact_not_a_bad_argument():
    """The disk thrown up through the slack membrane: a Dormand-Prince stage reaches x1 <= 0. The exact
    spring says ContactError (the FMU's Discard, state kept), as the final-state check does, not
    ValueError (which the FMU reported as an internal error)."""
    from tubular_dea.dynamics import DynamicModel
    from tubular_dea.errors import ContactError
    from tubular_dea.stepping import Plant

    model = DynamicModel(P, "exact")
    plant = Plant(model, 0.3 * P.L, v=-50.0, phi=0.0)
    before = plant.snapshot()
    with pytest.raises(ContactError, match="top disk"):
        plant.step(1e-3, 0.0)
    assert plant.snapshot() == before
