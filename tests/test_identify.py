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

from harness.fmus.catalog import fmu_for
from harness.fmus.runner import CoSimFMU
from harness.identify import run
from harness.identify.fit import _covariance, residual
from harness.identify.records import read_record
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
}
BAD_OPTIONS = {
    "unknown parameter": (dict(fit="mu,cc"), "'cc' is not a real parameter of the FMU; did you mean c?"),
    "start bound": (dict(start=["tau=-0.1"]), "tau = -0.1 s violates the FMU's bound tau > 0"),
    "fix bound": (dict(fix=["c=-1"]), "c = -1 N.s/m violates the FMU's bound c >= 0"),
    "fix unknown": (dict(fix=["muu=1"]), "'muu' is not a real parameter"),
    "fit and fix": (dict(fix=["mu=5e4"]), "mu is also in --fit"),
    "freq without bias": (None, "needs --bias"),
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
