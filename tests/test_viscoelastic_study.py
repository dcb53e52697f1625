"""``harness viscoelastic`` (issue 26, item 5) against references computed here, not read from the study:

* the creep's end is the elastic model's equilibrium at mu = G_eq (the core's force-controlled solve);
* the frequency response's static gain is dx1/du of the relaxed elastic model (a central difference of its
  equilibria), its high-frequency end that of the unrelaxed stiffness (the network's tangent plus the
  branches' frozen at their relaxed state, each differenced here);
* the sines simulated through the native FMU have the gain and phase of the core's linearization
  discretized with zero-order hold (python-control's c2d, not the study's exponential);
* the loops on the elastic plant are the demo's runner's (``harness.studies.experiments.run_all``).

One quick run of the command (``--quick --json``, in a scratch folder) serves every check.
"""
import csv
import json
import math
import subprocess
import sys

import control as ct
import numpy as np
import pytest

from harness.studies import experiments
from harness.studies import viscoelastic_study as S
from tubular_dea import TABLE1, TABLE3, DynamicModel, Plant
from tubular_dea.dynamics import PAPER
from tubular_dea.viscoelastic import VHB_4910, with_material
from tubular_dea_build.fmus import surrogate_table

U0 = 2000.0


def _model(params):
    return DynamicModel(params, "surrogate", path=surrogate_table())


@pytest.fixture(scope="module")
def study(built_fmus, tmp_path_factory):
    cwd = tmp_path_factory.mktemp("viscoelastic")
    done = subprocess.run([sys.executable, "-m", "harness", "viscoelastic", "--quick", "--json"], cwd=cwd,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout), cwd / "out" / "viscoelastic"


def _row(rows, key, value):
    return next(r for r in rows if r[key] == value)


# -- no FMU: the pieces on known cases ------------------------------------------------------------------------
def test_eq38s_resonance_is_the_paper_notes_factorization():
    # paper-notes: s^3 + 16 s^2 + 900 s + 3000 has omega_n = 29.26 rad/s, zeta = 0.2135
    wn, zeta = S.resonance(np.roots(PAPER["eq38"]["den"]))
    assert wn == pytest.approx(29.26, abs=0.005) and zeta == pytest.approx(0.2135, abs=5e-4)


def test_the_response_of_a_mass_on_a_spring_is_its_closed_form():
    k, m, c = 3.0, 0.5, 0.2
    A, b = np.array([[0.0, 1.0], [-k / m, -c / m]]), np.array([0.0, 1.0 / m])
    w = np.array([0.0, 0.7, 2.0, 9.0])
    assert S.response(A, b, w) == pytest.approx(1.0 / (k - m * w ** 2 + 1j * c * w), rel=1e-12)
    Hd = S.zoh_response(A, b, w[1:], ts=0.01)
    sysd = ct.c2d(ct.ss(A, b.reshape(2, 1), [[1.0, 0.0]], 0.0), 0.01, method="zoh")
    assert Hd == pytest.approx(np.array([complex(sysd(np.exp(1j * x * 0.01))) for x in w[1:]]), rel=1e-10)


def test_the_creep_grid_has_the_reported_times_and_the_masses_damping_rate_is_kept():
    t = S.creep_grid()
    for x in S.CREEP_TIMES + (S.CREEP_END,):
        assert np.min(np.abs(t - x)) < 1e-9
    assert np.all(np.diff(t) > 0)
    p = S.with_mass(TABLE3, 0.078)
    assert p.m == 0.078 and p.c / p.m == pytest.approx(TABLE3.c / TABLE3.m, rel=1e-14)


# -- the study -------------------------------------------------------------------------------------------------
def test_the_creep_ends_at_the_elastic_equilibrium_of_the_equilibrium_modulus(study):
    res, _ = study
    rows = res["creep"]["rows"]
    vhb, elastic = _row(rows, "model", "VHB 4910"), _row(rows, "model", "elastic 13.2 kPa")
    relaxed = _model(TABLE1.with_(mu=VHB_4910.G_eq)).equilibrium(0.0) / TABLE1.L - 1.0
    # 2000 s is 18 times the slowest creep time (110 s, the linearization's slowest mode): what is left is the
    # stepper's jitter at cs_tolerance 1e-11, 2e-8 of the strain
    assert vhb["strain_end"] == pytest.approx(relaxed, rel=1e-7)
    assert vhb["strain_1s"] < vhb["strain_10s"] < vhb["strain_100s"] < vhb["strain_end"]
    # unrelaxed at 1 s already partly relaxed: above the short-time modulus' strain, below the relaxed one
    unrelaxed = _model(TABLE1.with_(mu=VHB_4910.short_time_modulus)).equilibrium(0.0) / TABLE1.L - 1.0
    assert unrelaxed < vhb["strain_1s"] < relaxed
    # the elastic model at the paper-calibrated 13.2 kPa is at the paper's 3.846 % once its damper settled
    assert elastic["strain_10s"] == pytest.approx(S.PAPER_STRAIN, abs=5e-7)
    assert elastic["strain_end"] == pytest.approx(elastic["strain_10s"], abs=1e-10)


def test_the_creep_curve_is_written_and_agrees_with_the_table(study):
    res, out = study
    with open(out / "creep.csv") as fh:
        data = list(csv.DictReader(fh))
    t = np.array([float(r["t_s"]) for r in data])
    strain = np.array([float(r["strain_VHB 4910"]) for r in data])
    vhb = _row(res["creep"]["rows"], "model", "VHB 4910")
    assert np.interp(10.0, t, strain) == pytest.approx(vhb["strain_10s"], rel=1e-12)
    # the load: at the end the network and the branches hold the weight, the branches nothing
    F = float(data[-1]["F_el_N_VHB 4910"]) + float(data[-1]["F_visc_N_VHB 4910"])
    assert F == pytest.approx(TABLE1.weight, rel=1e-7) and abs(float(data[-1]["F_visc_N_VHB 4910"])) < 1e-7 * F
    for name in ("creep.png", "freqresp.png", "loop_sine_0.003Hz.png", "freqresp.csv", "loops.csv"):
        assert (out / name).stat().st_size > 0


@pytest.mark.parametrize("label, params", [("VHB 4910, 20.04 g", TABLE3.with_(mu=VHB_4910.G_eq)),
                                           ("VHB 4910, 78 g", S.with_mass(TABLE3, 0.078).with_(mu=VHB_4910.G_eq)),
                                           ("elastic 76.5 kPa, 20.04 g", TABLE3),
                                           ("elastic 13.2 kPa, 20.04 g", TABLE3.with_(mu=TABLE1.mu))])
def test_the_static_gain_is_the_relaxed_elastic_models_dx1_du(study, label, params):
    row = _row(study[0]["frequency_response"]["rows"], "model", label)
    dm = _model(params)  # elastic, mu = G_eq for the VHB rows
    du = 1.0
    gain = (dm.equilibrium(U0 + du) - dm.equilibrium(U0 - du)) / (2.0 * du)
    assert row["static_gain_mm_per_V"] == pytest.approx(1e3 * gain, rel=1e-5)
    assert row["stretch"] == pytest.approx(dm.equilibrium(U0) / params.L, rel=1e-12)


def _unrelaxed_plant(params):
    """The VHB plant at its relaxed equilibrium with the branches frozen: (A, b) of x1, v, phi, its stiffness
    the equilibrium network's tangent plus the branches' (each differenced here)."""
    dm = _model(params)
    x1 = dm.equilibrium(U0)
    z = dm.internal_rest(x1)
    _, dFdx, dFdphi = _model(params.with_(visco_G1=0.0, visco_G2=0.0, visco_G3=0.0)).spring.force_and_gradient(x1, U0)
    h = 1e-7 * params.L
    k = dFdx + (dm.branch_force(x1 + h, z) - dm.branch_force(x1 - h, z)) / (2.0 * h)
    A = np.array([[0.0, 1.0, 0.0], [-k / params.m, -params.c / params.m, -dFdphi / params.m],
                  [0.0, 0.0, -1.0 / params.tau]])
    return A, np.array([0.0, 0.0, 1.0 / params.tau])


def test_above_the_branches_rates_the_response_is_the_unrelaxed_stiffnesss(study):
    res, out = study
    p = with_material(TABLE3, VHB_4910)
    A, b = _unrelaxed_plant(p)
    row = _row(res["frequency_response"]["rows"], "model", "VHB 4910, 20.04 g")
    assert row["unrelaxed_gain_mm_per_V"] == pytest.approx(1e3 * S.response(A, b, 0.0)[0].real, rel=1e-6)
    # the resonance (54 rad/s, 33 times the fastest branch's rate): branch 1 lags by 1/(w tau1) = 3 %
    wn, zeta = S.resonance(np.linalg.eigvals(A))
    assert row["omega_n_rad_s"] == pytest.approx(wn, rel=5e-3) and row["zeta"] == pytest.approx(zeta, abs=0.01)
    with open(out / "freqresp.csv") as fh:
        last = list(csv.DictReader(fh))[-1]
    w = float(last["w_rad_s"])
    assert w == pytest.approx(100.0)
    H = 1e3 * S.response(A, b, w)[0]
    assert float(last["gain_mm_per_V VHB 4910, 20.04 g"]) == pytest.approx(abs(H), rel=2e-3)
    # ... and it is not the relaxed one: the relaxed static gain is five times the unrelaxed
    assert row["static_gain_mm_per_V"] > 4.0 * row["unrelaxed_gain_mm_per_V"]


def test_the_simulated_sines_have_the_linearizations_gain_and_phase(study):
    dm = _model(with_material(TABLE3, VHB_4910))
    x1 = dm.equilibrium(U0)
    A, B = dm.linearize(Plant(dm, x1, 0.0, U0).states, U0)
    n = A.shape[0]
    sysd = ct.c2d(ct.ss(A, B[:, :1], np.eye(1, n), 0.0), S.TS, method="zoh")
    checks = study[0]["sine_check"]
    assert [c["w_rad_s"] for c in checks] == list(S.SINE_W)
    for c in checks:
        Hd = 1e3 * complex(sysd(np.exp(1j * c["w_rad_s"] * S.TS)))
        # 20 V about 2 kV: the phi^2 force's third-order terms are (du/u0)^2 = 1e-4 of the gain
        assert c["gain_sim_mm_per_V"] == pytest.approx(abs(Hd), rel=2e-4)
        assert c["phase_sim_deg"] == pytest.approx(math.degrees(np.angle(Hd)), abs=0.02)


def test_the_loops_rest_where_the_plants_do_and_the_elastic_ones_are_the_demos(study, built_fmus, tmp_path):
    rows = study[0]["closed_loops"]["rows"]
    assert {r["status"] for r in rows} == {"ok"}
    vhb_rest = _model(TABLE3.with_(mu=VHB_4910.G_eq)).equilibrium(U0)
    el_rest = _model(TABLE3).equilibrium(U0)
    for r in rows:
        assert r["x_op_mm"] == pytest.approx(1e3 * (vhb_rest if r["plant"] == "VHB 4910" else el_rest), rel=1e-9)
    fmu = built_fmus[0].parent / "TubularDEA_native_fmi2.fmu"
    recs, _, _ = experiments.run_all(fmu, "surrogate", quick=True, out=tmp_path, controllers=list(S.LOOP_CONTROLLERS),
                                     only=lambda e: e.name in ("step", "sine 1 Hz+taps"))
    assert len(recs) == 6
    for rec in recs:
        r = next(r for r in rows if (r["experiment"], r["controller"], r["plant"]) ==
                 (rec["scene"], rec["controller"], "elastic"))
        assert r["rms_error_um"] == pytest.approx(1e6 * rec["rms_error_m"], rel=1e-6)
        assert r["rms_effort_V"] == pytest.approx(rec["rms_effort_V"], rel=1e-6)
    # the VHB plant's loops are stable on its linearization, and their slowest mode is a relaxation time
    stab = [s for s in study[0]["closed_loops"]["stability"] if s["plant"] == "VHB 4910"]
    assert len(stab) == 3 and all(s["max_real_pole"] < 0 for s in stab)
    assert all(s["slowest_time_constant_s"] < 1.05 * VHB_4910.branches[2][1] for s in stab)
