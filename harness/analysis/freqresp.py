"""Frequency response by a sine sweep through the co-simulation FMU (issue 5, item 3).

At each drive frequency f the FMU runs with u = u0 + du sin(2 pi f t)
(held over 1 ms communication steps) from its equilibrium at u0; the first
``settle`` seconds are discarded (the slowest pole, the RC circuit, decays as
exp(-3.5 t)) and the gain and phase at f are the projection of x1 on
sin/cos over whole periods. The linear reference is eq 33 from the
model-exchange linearization, discretized with zero-order hold at the same
1 ms (exact for sampled, held inputs); the paper's eq 38 is drawn beside it.
The voltage enters as phi^2, so a large du shifts the mean position and
distorts the response: the large-amplitude sweep shows where the
linearization stops holding.
"""
from __future__ import annotations

import math

import control as ct
import numpy as np
from tqdm import tqdm

from ..common import OUT, pyplot, write_csv
from ..fmus.catalog import FMU_PATHS, ensure_fmus
from ..fmus.runner import CoSimFMU
from .linearize import U0, linearize_model_exchange
from .plants import paper_plant, plant_from_linearization

TS = 1e-3


def sweep_point(fmu_path, f, du, u0=U0, settle=3.0, min_time=2.0, shape_model="cylinder", ts=TS):
    """Complex gain x1/u (m/V) at frequency f (Hz) from the steady state of one run."""
    periods = max(1, math.ceil(min_time * f))
    n_settle = int(round(settle / ts))
    n_per = round(periods / f / ts)
    with CoSimFMU(fmu_path, {"shape_model": shape_model}, {"u": u0}) as fmu:
        x = np.empty(n_settle + n_per)
        t = np.arange(n_settle + n_per) * ts
        w = 2 * math.pi * f
        for k in range(len(t)):
            x[k] = fmu.get("x1")
            fmu.set(u=u0 + du * math.sin(w * t[k]))
            fmu.step(ts)
    tt, xx = t[n_settle:], x[n_settle:]
    # Least squares on [sin, cos, sin 2wt, cos 2wt, 1] over the steady-state window.
    M = np.column_stack((np.sin(w * tt), np.cos(w * tt), np.sin(2 * w * tt), np.cos(2 * w * tt), np.ones_like(tt)))
    a, b, a2, b2, c = np.linalg.lstsq(M, xx, rcond=None)[0]
    return complex(a, b) / du, c, math.hypot(a2, b2) / math.hypot(a, b)


def sweep(fmu_path, freqs, du, **kw):
    out = []
    for f in tqdm(freqs, desc=f"sweep du = {du:g} V", leave=False):
        out.append((f, *sweep_point(fmu_path, f, du, **kw)))
    return out


def linear_reference(lin, freqs, ts=TS):
    G = plant_from_linearization(lin, to_mm=False)  # m/V
    Gd = ct.c2d(ct.ss(G), ts, method="zoh")
    w = 2 * math.pi * np.asarray(freqs)
    return np.array([complex(Gd(np.exp(1j * wi * ts))) for wi in w]), G


def run(quick=False, out=OUT / "freqresp", shape_model="cylinder"):
    ensure_fmus()
    fmu2, fmu3 = FMU_PATHS["fmi2"], FMU_PATHS["fmi3"]
    freqs = np.logspace(math.log10(0.02), math.log10(8.0), 8 if quick else 16)
    lin, _, _ = linearize_model_exchange(fmu3, shape_model=shape_model)
    ref, G = linear_reference(lin, freqs)
    small = sweep(fmu2, freqs, 20.0, shape_model=shape_model)
    large = sweep(fmu2, freqs, 1500.0, shape_model=shape_model)
    rows = []
    x_eq = small[0][2]
    for (f, gs, _, h2s), (_, gl, ml, h2l), gr in zip(small, large, ref):
        rows.append((f, abs(gs), math.degrees(np.angle(gs)), abs(gl), math.degrees(np.angle(gl)),
                     abs(gr), math.degrees(np.angle(gr)), h2s, h2l, ml - x_eq))
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "bode.csv", ["f_Hz", "gain_small_m_per_V", "phase_small_deg", "gain_large_m_per_V",
                                  "phase_large_deg", "gain_linear_m_per_V", "phase_linear_deg", "h2_ratio_small",
                                  "h2_ratio_large", "mean_shift_large_m"], rows)
    a = np.array(rows)
    wf = np.logspace(math.log10(0.02), math.log10(8.0), 300)
    paper = paper_plant()(2j * np.pi * wf) * 1e-3  # eq 38 in mm/V -> m/V
    lin_c = G(2j * np.pi * wf)
    plt = pyplot()
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    a1.loglog(wf, np.abs(lin_c), "k-", lw=1, label="linearization, eq 33")
    a1.loglog(wf, np.abs(paper), "g--", lw=1, label="paper eq 38 (read in mm/V)")
    a1.loglog(a[:, 0], a[:, 1], "bo", ms=4, label="sweep, du = 20 V")
    a1.loglog(a[:, 0], a[:, 3], "rx", ms=5, label="sweep, du = 1500 V")
    a2.semilogx(wf, np.degrees(np.unwrap(np.angle(lin_c))), "k-", lw=1)
    a2.semilogx(wf, np.degrees(np.unwrap(np.angle(paper))), "g--", lw=1)
    a2.semilogx(a[:, 0], np.degrees(np.unwrap(np.radians(a[:, 2]))), "bo", ms=4)
    a2.semilogx(a[:, 0], np.degrees(np.unwrap(np.radians(a[:, 4]))), "rx", ms=5)
    a1.set(ylabel="|x1/u| (m/V)", title=f"frequency response at u0 = {U0:.0f} V ({shape_model}); cf. Fig 7")
    a2.set(ylabel="phase (deg)")
    a3.loglog(a[:, 0], a[:, 7], "bo", ms=4, label="du = 20 V")
    a3.loglog(a[:, 0], a[:, 8], "rx", ms=5, label="du = 1500 V")
    a3.set(xlabel="frequency (Hz)", ylabel="2nd harmonic / fundamental")
    a3.legend(fontsize=8)
    a1.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "bode.png", dpi=120)
    plt.close(fig)
    err_small = np.max(np.abs(a[:, 1] / a[:, 5] - 1))
    err_large = np.max(np.abs(a[:, 3] / a[:, 5] - 1))
    print(f"sweep vs linearization: small amplitude (20 V) gain within {100 * err_small:.3f} %, "
          f"2nd harmonic {100 * a[:, 7].max():.2f} %; large amplitude (1500 V) gain within "
          f"{100 * err_large:.2f} % but 2nd harmonic up to {100 * a[:, 8].max():.1f} % of the fundamental and "
          f"the mean shifted by {a[0, 9] * 1e6:.1f} um (phi^2); {out / 'bode.png'}")
    return rows
