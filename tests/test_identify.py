"""harness identify (issue 27): parameters identified from records the FMU generates from a known truth.

The truth differs from every preset (Table 3: mu 76 500 Pa, c 0.2504 N s/m, tau 0.2854 s; Table 1: mu
13 209 Pa; VHB 4910: G_eq 15 360 Pa): mu = 58 700 Pa, c = 0.331 N s/m, tau = 0.212 s on the Table 3 tube
with 20.04 g, the surrogate shape. The records carry 2 um of laser noise and a sampling jitter of
+-0.2 ms on 1 ms; each is generated here by the native FMU stepped sample to sample (the zero-order
hold of the inputs that identify assumes), so the truth is exactly representable.
"""
from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import tomllib

import numpy as np
import pytest

from harness import cli
from harness.fmus.catalog import fmu_for
from harness.fmus.runner import CoSimFMU
from harness.identify import run
from harness.identify.fit import _covariance, residual
from harness.identify.records import read_record
from tubular_dea import DynamicModel, Parameters, Plant
from tubular_dea.params import TABLE1, TABLE3
from tubular_dea.viscoelastic import VHB_4910, material_parameters

TRUTH = {"mu": 58700.0, "c": 0.331, "tau": 0.212}
NOISE = 2e-6  # m, the laser's
JITTER = 0.2e-3  # s, on a 1 ms sampling


def _times(T, rng, fs=1000.0):
    n = int(round(T * fs)) + 1
    t = np.arange(n) / fs + rng.uniform(-JITTER, JITTER, n)
    t[0] = 0.0
    return t


def _step_sweep(t, t_step=0.2, t_sweep=2.0, f0=0.1, f1=10.0):
    """0 V, a step to 2 kV at t_step, then a 0.1-10 Hz exponential sine sweep of 500 V about 2 kV."""
    u = np.where(t < t_step, 0.0, 2000.0)
    s, T = t >= t_sweep, t[-1] - t_sweep
    k = math.log(f1 / f0)
    u[s] = 2000.0 + 500.0 * np.sin(2 * math.pi * f0 * T / k * (np.exp((t[s] - t_sweep) / T * k) - 1.0))
    return u


def _write(path, t, u, y, out="dx", F=None, rng=None):
    """Simulate with the native FMU (inputs held from sample to sample), add the noise, write the CSV."""
    F = np.zeros(len(t)) if F is None else F
    fmu = CoSimFMU(fmu_for("surrogate"), {"shape_model": "surrogate", **y}, {"u": u[0], "F_ext": F[0]})
    x = np.empty(len(t))
    x[0] = fmu.get("x1")
    for k in range(1, len(t)):
        x[k] = fmu.advance(t[k] - t[k - 1], u[k - 1], F[k - 1])
    fmu.close()
    meas = (x - x[0] if out == "dx" else x) + rng.normal(0.0, NOISE, len(t))
    cols = {"time": t, "u": u, out: meas, **({"F_ext": F} if np.any(F) else {})}
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(list(cols))
        w.writerows(zip(*(c.tolist() for c in cols.values())))
    return path


def _identify(*args, **kwargs):
    """run() with its stdout captured: (exit status, stdout)."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        status = run(*args, **kwargs)
    return status, buf.getvalue()


@pytest.fixture(scope="module")
def step_sweep_fit(built_fmus, tmp_path_factory):
    """The 20 s step plus sweep record at 1 kHz (dx, as a laser) and its fit of mu, c, tau, --out written."""
    tmp = tmp_path_factory.mktemp("identify")
    rng = np.random.default_rng(27)
    t = _times(20.0, rng)
    path = _write(tmp / "step_sweep.csv", t, _step_sweep(t), TRUTH, rng=rng)
    status, out = _identify([path], out_toml=tmp / "fit.toml", as_json=True, out=tmp / "plots")
    assert status == 0
    return path, tmp, json.loads(out)


def test_step_sweep_contains_the_truth(step_sweep_fit):
    _, tmp, res = step_sweep_fit
    for name, truth in TRUTH.items():
        est, se = res["estimates"][name], res["stderr"][name]
        assert abs(est - truth) <= 3.0 * se, (name, est, se, truth)
        assert se < 0.05 * est, (name, se, est)
    assert res["warnings"] == []
    (rms,) = res["rms_residual_m"].values()
    assert rms == pytest.approx(NOISE, rel=0.1)  # the residual is the noise: the model fits
    assert len(res["plots"]) == 1 and (tmp / "plots" / "step_sweep.png").exists()


def test_the_toml_reproduces_the_data_to_the_printed_rms(step_sweep_fit):
    path, tmp, res = step_sweep_fit
    values = tomllib.loads((tmp / "fit.toml").read_text())
    start = values["start_values"]
    assert values["plant"]["damping"] == start["c"] and values["plant"]["tau"] == start["tau"]
    rec = read_record(path)
    c = rec.columns
    fmu = CoSimFMU(fmu_for(start["shape_model"]), start, {"u": c["u"][0], "F_ext": 0.0})
    x = [fmu.get("x1")] + [fmu.advance(h, u, 0.0) for h, u in zip(np.diff(c["time"]), c["u"][:-1])]
    fmu.close()
    x = np.array(x)
    rms = float(np.sqrt(np.mean(residual(rec, x - x[0]) ** 2)))
    assert rms == pytest.approx(res["rms_residual_m"][str(path)], rel=1e-9)


def test_a_dx_record_whose_first_reading_is_off_is_not_anchored_by_it(built_fmus, tmp_path):
    # A laser's dx is measured from its first reading, whose noise every sample shares: here that reading is
    # off by 10 um (five times the noise). The fit profiles the offset out; the truth stays within 3 standard
    # errors (anchored to the first sample, mu came out tens of standard errors off: the user trial's finding).
    rng = np.random.default_rng(11)
    t = _times(8.0, rng)
    path = _write(tmp_path / "dx.csv", t, _step_sweep(t, t_sweep=1.0), TRUTH, rng=rng)
    rows = list(csv.reader(open(path)))
    i = rows[0].index("dx")
    for r in rows[1:]:
        r[i] = repr(float(r[i]) + 10e-6)
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    status, out = _identify([path], as_json=True, out=tmp_path)
    assert status == 0
    res = json.loads(out)
    for name, truth in TRUTH.items():
        assert abs(res["estimates"][name] - truth) <= 3.0 * res["stderr"][name], (name, res["estimates"][name])


def test_creep_under_a_load_step(built_fmus, tmp_path):
    """A 5 s record at 1 kV with a 50 mN load step at 0.5 s (absolute x1, F_ext column): mu and c."""
    rng = np.random.default_rng(5)
    t = _times(5.0, rng)
    F = np.where(t < 0.5, 0.0, 0.05)
    path = _write(tmp_path / "creep.csv", t, np.full(len(t), 1000.0), TRUTH, out="x1", F=F, rng=rng)
    status, out = _identify([path], fit="mu,c", fix=[f"tau={TRUTH['tau']}"], as_json=True, out=tmp_path)
    assert status == 0
    res = json.loads(out)
    for name in ("mu", "c"):
        assert abs(res["estimates"][name] - TRUTH[name]) <= 3.0 * res["stderr"][name]


def test_a_short_record_cannot_determine_a_60_s_relaxation(built_fmus, tmp_path):
    """0.5 s of the VHB tube (mu 14 kPa, the preset's branches) asked for visco_tau3 = 61.25 s: warned."""
    rng = np.random.default_rng(3)
    t = _times(0.5, rng)
    branches = {k: v for k, v in material_parameters(VHB_4910).items() if k != "mu"}
    path = _write(tmp_path / "short.csv", t, _step_sweep(t), {**TRUTH, "mu": 14000.0, **branches}, rng=rng)
    status, out = _identify([path], fit="mu,c,tau,visco_tau3", material="vhb4910", as_json=True, out=tmp_path)
    assert status == 0
    res = json.loads(out)
    assert any(w.startswith("visco_tau3") for w in res["warnings"]), res["warnings"]


def test_a_start_past_pull_in_is_reported_with_the_fmus_message(built_fmus, tmp_path, capsys):
    path = tmp_path / "pull_in.csv"
    path.write_text("time,u,dx\n" + "".join(f"{k * 1e-3},9500,0\n" for k in range(6)))
    assert run([path], fix=["eps=4e-10"], out=tmp_path / "plots", out_toml=tmp_path / "p.toml") == 2
    err = capsys.readouterr().err
    assert "pull_in.csv" in err and "no static equilibrium" in err
    assert not (tmp_path / "plots").exists() and not (tmp_path / "p.toml").exists()


# -- bad input: no FMU needed, refused before any simulation -------------------------------------------------
GOOD = "time,u,dx\n" + "".join(f"{k * 1e-3},{2000 if k else 0},0\n" for k in range(8))
BAD_FILES = {
    "missing.csv": ("time,u\n0,0\n0.001,0\n", "missing column(s) x1 or dx"),
    "text.csv": ("time,u,dx\n0,0,0\n0.001,abc,0\n0.002,0,0\n0.003,0,0\n0.004,0,0\n", "row 3, column 'u'"),
    "nan.csv": ("time,u,dx\n0,0,0\n0.001,0,nan\n0.002,0,0\n0.003,0,0\n0.004,0,0\n", "row 3, column 'dx'"),
    "backwards.csv": ("time,u,dx\n0,0,0\n0.002,0,0\n0.001,0,0\n0.003,0,0\n0.004,0,0\n", "row 4: time"),
    "few.csv": ("time,u,dx\n0,0,0\n0.001,0,0\n0.002,0,0\n", "3 sample(s) for 3 fitted"),
    "freq.csv": ("frequency,gain\n1,1e-6\n2,1e-6\n", "missing column(s) phase"),
    # static records (no time, no frequency column; sigma required)
    "nosigma.csv": ("u,strain\n0,0.038\n", "missing column(s) sigma"),
    "nostrain.csv": ("u,sigma\n0,0.001\n", "missing column(s) x1 or strain"),
    "both.csv": ("u,x1,strain,sigma\n0,0.08,0.03,0.001\n", "both x1 and strain given"),
    "sigma0.csv": ("u,strain,sigma\n0,0.038,0.001\n0,0.038,0\n", "row 3, column 'sigma'"),
    "statictext.csv": ("u,strain,sigma\n0,abc,0.001\n", "row 2, column 'strain'"),
    "percent.csv": ("u,strain,sigma\n0,-3.846,0.1\n", "row 2, column 'strain'"),
    "badR.csv": ("u,strain,sigma,R\n0,0.038,0.001,-0.02\n", "row 2, column 'R': R = -0.02 m violates"),
    "onerow.csv": ("u,strain,sigma\n0,0.038,0.001\n", "1 residual(s) in all the records for 3 fitted"),
    "freqL.csv": ("frequency,gain,phase,L\n" + "".join(f"{f},1e-6,-10,{0.08 if f < 3 else 0.09}\n" for f in range(1, 7)),
                  "row 4, column 'L': 0.09 differs from row 2's 0.08"),
    "timem.csv": ("time,u,dx,m\n" + "".join(f"{k * 1e-3},0,0,{0.02 if k < 5 else 0.03}\n" for k in range(8)),
                  "row 7, column 'm': 0.03 differs from row 2's 0.02"),
}
BAD_OPTIONS = {
    "unknown parameter": (dict(fit="mu,cc"), "'cc' is not a real parameter of the FMU; did you mean c?"),
    "start bound": (dict(start=["tau=-0.1"]), "tau = -0.1 s violates the FMU's bound tau > 0"),
    "fix bound": (dict(fix=["c=-1"]), "c = -1 N.s/m violates the FMU's bound c >= 0"),
    "fix unknown": (dict(fix=["muu=1"]), "'muu' is not a real parameter"),
    "fit and fix": (dict(fix=["mu=5e4"]), "mu is also in --fit"),
    "freq without bias": (None, "needs --bias"),
    "geometry in millimetres": (dict(geometry="8.2,0.52,80"), "looks like millimetres"),
    "mass in grams": (dict(mass=20.04), "looks like grams"),
}


@pytest.mark.parametrize("name", list(BAD_FILES))
def test_bad_records_are_refused_naming_the_file_and_row(name, tmp_path, capsys):
    text, message = BAD_FILES[name]
    path = tmp_path / name
    path.write_text(text)
    assert run([path], out=tmp_path / "plots", out_toml=tmp_path / "p.toml") == 2
    err = capsys.readouterr().err
    assert name in err and message in err, err
    assert not (tmp_path / "plots").exists() and not (tmp_path / "p.toml").exists()


@pytest.mark.parametrize("case", list(BAD_OPTIONS))
def test_bad_options_are_refused_naming_the_parameter(case, tmp_path, capsys):
    kwargs, message = BAD_OPTIONS[case]
    path = tmp_path / "good.csv"
    path.write_text(GOOD)
    if kwargs is None:  # a frequency record
        path.write_text("frequency,gain,phase\n" + "".join(f"{f},1e-6,-10\n" for f in (1, 2, 3, 4, 5)))
        kwargs = {}
    assert run([path], out=tmp_path / "plots", out_toml=tmp_path / "p.toml", **kwargs) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert not (tmp_path / "plots").exists() and not (tmp_path / "p.toml").exists()


def test_a_parameter_the_residuals_ignore_has_an_infinite_standard_error_alone():
    rng = np.random.default_rng(0)
    J = np.column_stack([rng.normal(size=50), rng.normal(size=50), np.zeros(50)])
    cov = _covariance(J, 1.0)
    assert np.all(np.isfinite(cov[:2, :2])) and np.isinf(cov[2, 2])
    assert np.allclose(cov[:2, :2], np.linalg.inv(J[:, :2].T @ J[:, :2]))


# -- static records (issue 27, item 5): the relaxed equilibrium, each row's own tube ----------------------------
STATIC_TRUTH = {"mu": 21700.0, "eps": 4.9e-11}  # neither a preset's (13 209, 76 500 Pa; 5.6234e-11 F/m)


def _reference(geom, u, F_ext=0.0, shape_model="cylinder"):
    """The core's static equilibrium x1 (m) of a tube at the truth, computed here (the test's reference)."""
    return DynamicModel(Parameters(**geom, **STATIC_TRUTH), shape_model).equilibrium(u, F_ext)


def test_static_records_of_two_tubes_identify_the_truth(tmp_path):
    """Table 1 rows as strain (the 20.04 g and a 35 g load, 0 and 6 kV) and Table 3 rows as x1 with an
    F_ext (0 and 4 kV), from the core's equilibrium at the truth: mu and eps identified back, the model
    values the reference's."""
    t1 = dict(R=TABLE1.R, H=TABLE1.H, L=TABLE1.L)
    rows1 = [(0.0, 0.02004), (6000.0, 0.02004), (0.0, 0.035)]
    strain = [_reference({**t1, "m": m}, u) / TABLE1.L - 1.0 for u, m in rows1]
    (tmp_path / "t1.csv").write_text("u,strain,sigma,R,H,L,m\n" + "".join(
        f"{u!r},{s!r},1e-5,{t1['R']!r},{t1['H']!r},{t1['L']!r},{m!r}\n" for (u, m), s in zip(rows1, strain)))
    rows3 = [(0.0, 0.01), (4000.0, 0.0)]
    x1 = [_reference(dict(R=TABLE3.R, H=TABLE3.H, L=TABLE3.L, m=TABLE3.m), u, F) for u, F in rows3]
    (tmp_path / "t3.csv").write_text("u,F_ext,x1,sigma\n" + "".join(
        f"{u!r},{F!r},{x!r},1e-7\n" for (u, F), x in zip(rows3, x1)))  # the command's tube: --geometry table3
    files = [tmp_path / "t1.csv", tmp_path / "t3.csv"]
    status, out = _identify(files, fit="mu,eps", geometry="table3", shape_model="cylinder", as_json=True,
                            out=tmp_path / "plots")
    assert status == 0, out
    res = json.loads(out)
    for name, truth in STATIC_TRUTH.items():
        assert res["estimates"][name] == pytest.approx(truth, rel=1e-6), name
    assert res["warnings"] == []
    got = res["static"]
    assert [r["model"] for r in got[str(files[0])]] == pytest.approx(strain, abs=1e-9)
    assert [r["model"] for r in got[str(files[1])]] == pytest.approx(x1, abs=1e-10)
    assert set(res["rms_residual_strain"]) == {str(files[0])} and set(res["rms_residual_m"]) == {str(files[1])}
    assert (tmp_path / "plots" / "t1.png").exists()


def test_a_static_record_and_a_frequency_record_each_on_its_own_tube(tmp_path):
    """A frequency record's R, H, L, m columns are its tube's (the command's geometry is another's), the
    static record's per row: the Table 1 strain and a Table 3 response at the truth, fitted on the
    cylinder from the Table 1 preset's geometry."""
    p3 = Parameters(**{**{k: getattr(TABLE3, k) for k in ("R", "H", "L", "m", "c", "tau")}, **STATIC_TRUTH})
    dm = DynamicModel(p3, "cylinder")
    A, B = dm.linearize(Plant(dm, dm.equilibrium(2000.0), 0.0, 2000.0).states, 2000.0)
    f = np.geomspace(0.05, 20.0, 12)
    h = np.array([np.linalg.solve(2j * math.pi * fk * np.eye(len(A)) - A, B[:, 0])[0] for fk in f])
    geo = f"{p3.R!r},{p3.H!r},{p3.L!r},{p3.m!r}"
    (tmp_path / "bode.csv").write_text("frequency,gain,phase,R,H,L,m\n" + "".join(
        f"{float(fk)!r},{float(abs(hk))!r},{math.degrees(float(np.angle(hk)))!r},{geo}\n" for fk, hk in zip(f, h)))
    strain = _reference(dict(R=TABLE1.R, H=TABLE1.H, L=TABLE1.L, m=0.02004), 0.0) / TABLE1.L - 1.0
    (tmp_path / "t1.csv").write_text(f"u,strain,sigma\n0,{strain!r},1e-4\n")  # the command's tube: table1
    status, out = _identify([tmp_path / "t1.csv", tmp_path / "bode.csv"], fit="mu,c,tau", geometry="table1",
                            fix=[f"eps={STATIC_TRUTH['eps']}"], bias=2000.0, shape_model="cylinder",
                            as_json=True, out=tmp_path / "plots")
    assert status == 0, out
    res = json.loads(out)
    assert res["estimates"]["mu"] == pytest.approx(STATIC_TRUTH["mu"], rel=1e-5)
    assert res["estimates"]["c"] == pytest.approx(p3.c, rel=1e-5)
    assert res["estimates"]["tau"] == pytest.approx(p3.tau, rel=1e-5)


def test_a_records_own_geometry_may_not_be_fitted(tmp_path, capsys):
    path = tmp_path / "t1.csv"
    path.write_text("u,strain,sigma,m\n0,0.038,0.001,0.02\n0,0.05,0.001,0.03\n0,0.06,0.001,0.035\n")
    assert run([path], fit="mu,m", out=tmp_path / "plots") == 2
    err = capsys.readouterr().err
    assert "t1.csv: column 'm' holds m for this record, but --fit names m" in err
    assert not (tmp_path / "plots").exists()


@pytest.mark.fmu  # the surrogate's table (built, as dist/ is: this test builds nothing, and needs no FMU)
def test_the_joint_fit_of_table1_and_eq38_on_the_command_line(tmp_path, monkeypatch, capsys):
    """The README's joint fit: the shipped Table 1 strain and eq 38, one material (the elastic model)."""
    import functools
    from pathlib import Path

    monkeypatch.setattr(cli, "identify_run", functools.partial(run, out=tmp_path / "plots"))
    files = [str(Path(cli.__file__).parent / "identify" / n) for n in ("table1_strain.csv", "eq38_bode.csv")]
    assert cli.main(["identify", *files, "--geometry", "table3", "--bias", "2000", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    (static,) = res["static"][files[0]]
    assert static["data"] == 0.03846 and static["sigma"] == 0.0037
    assert static["model"] == pytest.approx(0.0200, abs=5e-4)  # the README's 2.00 %
    assert res["rms_residual_log"][files[1]] == pytest.approx(0.260, abs=0.005)
    assert res["estimates"]["mu"] == pytest.approx(25.2e3, rel=0.01)
    assert len(res["plots"]) == 2


# -- issue 37: data in other units, sparse records, CSV dialects, outputs ---------------------------------------
def _sparse(tmp_path, mu, name="sparse.csv", rng=None):
    """11 samples 0.3 s apart (the user trial's record): 0 V, then 1 kV from the second sample, a laser's dx
    (2 um noise), the Table 3 tube at the modulus ``mu``."""
    t = np.arange(11) * 0.3
    u = np.where(t < 0.3, 0.0, 1000.0)
    return _write(tmp_path / name, t, u, {"mu": mu}, out="dx", rng=rng or np.random.default_rng(37))


def test_a_sparse_record_determines_mu_away_from_its_start(built_fmus, tmp_path):
    # It stopped at its start, 76 500 +- 16 500 Pa, the user trial's: scipy's first difference step was 1.5e-8
    # in log p (its relative step of theta = 0), and its gtol is absolute (a gradient of 1e-9 m^2 is "zero").
    path = _sparse(tmp_path, 47000.0)
    status, out = _identify([path], fit="mu", as_json=True, plots=False)
    assert status == 0
    res = json.loads(out)
    est, se = res["estimates"]["mu"], res["stderr"]["mu"]
    assert abs(est - 47000.0) <= 3.0 * se and se < 0.05 * est, (est, se)
    assert not any("did not move" in w for w in res["warnings"]), res["warnings"]


def test_a_fit_that_stays_at_its_start_is_warned(tmp_path):
    """The statistics at the start of a static fit whose optimum is elsewhere say that the fit did not move;
    at the optimum they do not (static records: the core's equilibrium, no FMU)."""
    from harness.identify.fit import Fit
    from harness.identify.records import read_records
    from harness.identify.spec import problem

    geom = dict(R=TABLE3.R, H=TABLE3.H, L=TABLE3.L, m=TABLE3.m)
    rows = [0.0, 2000.0, 4000.0]
    (tmp_path / "s.csv").write_text("u,x1,sigma\n" + "".join(f"{u!r},{_reference(geom, u)!r},1e-7\n" for u in rows))
    prob = problem("mu", fix=[f"eps={STATIC_TRUTH['eps']}"], shape_model="cylinder")
    fit = Fit(prob, read_records([tmp_path / "s.csv"], 1))
    fit._n = 3
    stuck = fit.statistics(np.zeros(1))
    assert any("did not move from its start" in w for w in stuck["warnings"]), stuck["warnings"]
    done = fit.run()
    assert done["estimates"]["mu"] == pytest.approx(STATIC_TRUTH["mu"], rel=1e-6)
    assert not any("did not move" in w for w in done["warnings"]), done["warnings"]


def test_a_misfit_far_above_the_records_noise_is_warned_and_reported(built_fmus, tmp_path, capsys):
    """mu held 30 % off the truth: the residual is hundreds of times the 2 um noise the record's own samples
    show: a warning in the output and in fit.toml. The good fit (step_sweep_fit) has none."""
    rng = np.random.default_rng(8)
    t = _times(3.0, rng)
    path = _write(tmp_path / "off.csv", t, _step_sweep(t, t_sweep=1.0), TRUTH, rng=rng)
    assert run([path], fit="c,tau", fix=["mu=41000"], out_toml=tmp_path / "fit.toml", plots=False) == 0
    out = capsys.readouterr().out
    assert "WARNING off.csv: the RMS residual" in out and "times the noise its samples show" in out, out
    (noise_line,) = [w for w in tomllib.loads((tmp_path / "fit.toml").read_text())["identify"]["warnings"]
                     if "times the noise" in w]
    noise = float(noise_line.split("samples show (")[1].split(" m")[0])
    assert noise == pytest.approx(NOISE, rel=0.2)  # the record's noise, from its samples alone


def _record_text(t, u, x, out="x1"):
    return f"time,u,{out}\n" + "".join(f"{float(a)!r},{float(b)!r},{float(c)!r}\n" for a, b, c in zip(t, u, x))


UNIT_RECORDS = {  # a step record on the Table 3 tube (L = 80 mm) written in another unit: refused with the hint
    "ms.csv": (_record_text(np.arange(2001) * 1.0, np.where(np.arange(2001) < 100, 0.0, 2000.0), np.full(2001, 0.0826)),
               "column 'time': sampled every 1 s over 2000 s: the records take seconds; this looks like milliseconds"),
    "kv.csv": (_record_text(np.arange(200) * 1e-3, np.where(np.arange(200) < 100, 0.0, 2.0), np.full(200, 0.0826)),
               "column 'u': the largest |u| is 2 V: the records take volts; 2 looks like kilovolts (u = 2000 V)"),
    "mm.csv": (_record_text(np.arange(200) * 1e-3, np.where(np.arange(200) < 100, 0.0, 2000.0), np.full(200, 82.6)),
               "row 2, column 'x1': 82.6 m is more than 6 times the tube's length L = 0.08 m: the records take metres; "
               "82.6 looks like millimetres (x1 = 0.0826 m)"),
    "dxmm.csv": (_record_text(np.arange(200) * 1e-3, np.where(np.arange(200) < 100, 0.0, 2000.0),
                              np.where(np.arange(200) < 100, 0.0, 0.1), out="dx"),
                 "row 102, column 'dx': 0.1 m is more than the tube's length L = 0.08 m"),
    "static_kv.csv": ("u,strain,sigma\n0,0.038,0.001\n6,0.05,0.001\n4,0.045,0.001\n2,0.04,0.001\n",
                      "column 'u': the largest |u| is 6 V"),
    "static_pct.csv": ("u,strain,sigma\n0,38.5,0.1\n0,39,0.1\n0,37,0.1\n0,36,0.1\n",
                       "row 2, column 'strain': 38.5 is a stretch beyond 6: strain is x1/L - 1, a fraction; 38.5 looks "
                       "like percent (strain = 0.385)"),
}


@pytest.mark.parametrize("name", list(UNIT_RECORDS))
def test_data_in_other_units_are_refused_with_the_hint(name, tmp_path, capsys):
    text, message = UNIT_RECORDS[name]
    (tmp_path / name).write_text(text)
    assert run([tmp_path / name], out=tmp_path / "plots", out_toml=tmp_path / "p.toml") == 2
    err = capsys.readouterr().err
    assert name in err and message in err, err
    assert not (tmp_path / "plots").exists() and not (tmp_path / "p.toml").exists()


STATIC_ROWS = [0.0, 2000.0, 4000.0]


def _static_text(sep=",", decimal="."):
    geom = dict(R=TABLE3.R, H=TABLE3.H, L=TABLE3.L, m=TABLE3.m)
    rows = [[repr(u), repr(_reference(geom, u)), "1e-7"] for u in STATIC_ROWS]
    return "\n".join(sep.join(c.replace(".", decimal) for c in row) for row in [["u", "x1", "sigma"], *rows]) + "\n"


@pytest.mark.parametrize("dialect", ["bom", "semicolon", "semicolon decimal comma", "bom semicolon"])
def test_excel_csv_dialects_read_as_the_plain_file(dialect, tmp_path):
    """Excel's "CSV UTF-8" (a BOM before the header) and a decimal-comma locale's semicolon-separated file give
    the same fit as the plain comma-separated file (static records: no FMU)."""
    text = _static_text(";" if "semicolon" in dialect else ",", "," if "comma" in dialect else ".")
    data = ("\ufeff" if "bom" in dialect else "") + text
    (tmp_path / "d.csv").write_bytes(data.encode("utf-8"))
    kwargs = dict(fit="mu", fix=[f"eps={STATIC_TRUTH['eps']}"], shape_model="cylinder", as_json=True, plots=False)
    status, out = _identify([tmp_path / "d.csv"], **kwargs)
    assert status == 0, out
    assert json.loads(out)["estimates"]["mu"] == pytest.approx(STATIC_TRUTH["mu"], rel=1e-6)


def test_a_semicolon_file_with_a_missing_column_names_the_columns_not_one_joined_name(tmp_path, capsys):
    (tmp_path / "d.csv").write_text("time;u\n0;0\n0,001;0\n")
    assert run([tmp_path / "d.csv"], out=tmp_path / "plots") == 2
    assert "missing column(s) x1 or dx (header: time, u)" in capsys.readouterr().err


@pytest.mark.parametrize("where", ["out_toml", "plots"])
def test_an_unwritable_output_is_refused_before_the_fit(where, tmp_path, capsys):
    """A regular file where a folder is needed fails for root too (permission bits do not): refused before any
    simulation (a static record here), exit status 2, no traceback, nothing written."""
    (tmp_path / "afile").write_text("")
    (tmp_path / "s.csv").write_text(_static_text())
    kwargs = dict(fit="mu", fix=[f"eps={STATIC_TRUTH['eps']}"], shape_model="cylinder", out=tmp_path / "plots")
    kwargs.update(out_toml=tmp_path / "afile" / "sub" / "fit.toml") if where == "out_toml" else kwargs.update(
        out=tmp_path / "afile" / "plots")
    calls = []
    from harness.identify import fit as fit_module

    real = fit_module.Fit.run
    try:
        fit_module.Fit.run = lambda self, *a, **k: calls.append(1) or real(self, *a, **k)
        assert run([tmp_path / "s.csv"], **kwargs) == 2
    finally:
        fit_module.Fit.run = real
    err = capsys.readouterr().err
    assert "cannot be written" in err and "afile is a file, not a folder" in err, err
    assert calls == []  # refused before the work
    assert not (tmp_path / "plots").exists()


def test_no_temporary_fmu_is_left_behind(built_fmus, tmp_path, monkeypatch):
    """fmpy's extract makes a folder in the temporary folder (1.6 MB each): none is left after a fit."""
    import tempfile

    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    path = _sparse(tmp_path, 60000.0)
    monkeypatch.setattr(tempfile, "tempdir", str(tmpdir))
    status, _ = _identify([path], fit="mu", as_json=True, plots=False)
    assert status == 0
    assert list(tmpdir.iterdir()) == []


def test_the_command_line_takes_no_plots_and_its_help_names_static_records(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.csv").write_text(_static_text())
    assert cli.main(["identify", "s.csv", "--fit", "mu", "--fix", f"eps={STATIC_TRUTH['eps']}", "--shape-model",
                     "cylinder", "--no-plots", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plots"] == [] and not (tmp_path / "out").exists()
    with pytest.raises(SystemExit):
        cli.main(["identify", "--help"])
    assert "static (no time or frequency column" in " ".join(capsys.readouterr().out.split())
