"""The surrogate for every geometry (issue 13): against the exact solver, in the FMUs, at its edges."""
import math

import numpy as np
import pytest

from tubular_dea import TABLE1, TABLE3
from tubular_dea.surrogate import SurrogateSpring, accuracy
from tubular_dea.surrogate_table import A_RANGE, SurrogateTable

from harness.fmus.catalog import FMU_PATHS
from harness.fmus.runner import CoSimFMU

FORCE_BOUND = 1e-4  # of max(|F|, T_FLOOR * 2 pi R H mu), T_FLOOR * 2 pi R H mu = 2.1 gf for Table 3
GRADIENT_BOUND = 1e-3  # dt/dlambda and dt/dPhi*, of max(|exact|, 1)


@pytest.fixture(scope="module")
def table(built_fmus):
    from tubular_dea_build.fmus import surrogate_table

    return SurrogateTable.load(surrogate_table())


def test_against_the_exact_solver_for_table1_table3_and_two_random_geometries(table):
    rng = np.random.default_rng(13)
    ratios = [TABLE1.L / TABLE1.R, TABLE3.L / TABLE3.R, *rng.uniform(*A_RANGE, size=2)]
    acc = accuracy(table, n=4 * 60, n_edge=4 * 12, seed=13, aspect_ratios=ratios)
    assert acc["points"] >= 280
    assert acc["force"] <= FORCE_BOUND, acc
    assert acc["stiffness"] <= GRADIENT_BOUND, acc
    assert acc["voltage_gain"] <= GRADIENT_BOUND, acc


def test_table1_strain_of_the_paper_from_the_fmu_without_a_shape_solve(built_fmus):
    # Section 2.3: 20.04 gf stretch Table 1's tube by 3.846 % (mu = 13 209 Pa is calibrated to it
    # with the exact shape); the FMU's surrogate gives it from the shipped table.
    params = dict(R=TABLE1.R, H=TABLE1.H, L=TABLE1.L, mu=TABLE1.mu)
    for path in built_fmus:
        with CoSimFMU(path, params, {"u": 0.0}) as f:
            assert f.get("stretch") - 1.0 == pytest.approx(0.03846, abs=5e-6)
            f.step(1e-3)
            assert f.get_int("n_shape_solves") == 0


@pytest.mark.parametrize("ratio", [1.5, 25.0])
def test_outside_the_table_the_exact_solver_serves_and_says_so(built_fmus, table, ratio):
    p = TABLE3.with_(L=ratio * TABLE3.R)
    sur = SurrogateSpring(p, table)
    assert not sur.covered
    x1 = 1.03 * p.L
    assert sur.force(x1, 2000.0) == pytest.approx(sur.solver.force(x1, 2000.0, warm=False), rel=1e-12)
    with CoSimFMU(built_fmus[0], {"L": p.L}, {"u": 2000.0}) as f:
        f.step(1e-3)
        assert any("outside the surrogate's table" in m for _, m in f.messages)
        assert f.get_int("n_shape_solves") > 0


@pytest.mark.parametrize("kind", list(FMU_PATHS))
def test_every_fmu_defaults_to_the_surrogate(built_fmus, kind):
    # all four FMUs, the two native ones included: the declared start value, and the behaviour without it
    from fmpy import read_model_description

    path = FMU_PATHS[kind]
    md = read_model_description(str(path))
    var = next(v for v in md.modelVariables if v.name == "shape_model")
    assert var.start == "surrogate", (path.name, var.start)
    x1 = {}
    for shape in (None, "surrogate", "cylinder"):
        with CoSimFMU(path, {} if shape is None else {"shape_model": shape}, {"u": 2000.0}) as f:
            f.step(1e-3)
            x1[shape] = f.get("x1")
    assert x1[None] == x1["surrogate"] and abs(x1[None] - x1["cylinder"]) > 1e-4, (path.name, x1)


def test_the_table_never_extends_past_stretch_2_or_the_limit_point(table):
    assert np.all(table.lam_hi <= 2.0)
    assert np.all(table.lam_hi[0] == 2.0)  # low patch: the cap
    assert np.all(np.diff(table.lam_hi[1], axis=1) < 0)  # high patch: the limit point falls with the voltage
    p = TABLE3
    sur = SurrogateSpring(p, table)
    for e in np.linspace(0.0, table.e_max, 200):
        lo, hi = sur.bounds(p.voltage_scale * math.sqrt(e))
        assert 1.0 < lo < hi <= 2.0 + 1e-12
