"""``harness viscoelastic``: which material serves the paper's quasi-static and dynamic experiments (issue 26).

The paper calibrates one shear modulus per setup: 13.2 kPa for the Table 1 strain (section 2.3, quasi-static,
with the full shape) and 76.5 kPa for Table 3 (section 3.3, dynamic). A relaxing material has both at once;
this study puts Wang et al.'s VHB 4910 (J. Mech. Phys. Solids 95, 2016: G_eq = 15.36 kPa and three Maxwell
branches, :data:`tubular_dea.viscoelastic.VHB_4910`) into the model with the full shape (the surrogate, the
FMUs' default) and reports what it gives, with no parameter tuned:

1. :func:`creep_study` -- the Table 1 tube under 20.04 gf, loaded at t = 0 undeformed (branches unstrained):
   the strain after 1, 10, 100 s and relaxed against the paper's 3.846 %, and the elastic model at 13.2 kPa;
2. :func:`response_study` -- the Table 3 tube at the 2 kV bias: x1/u from the linearization over every
   state (eq 32 extended by the branches') at the relaxed equilibrium, 0.01-100 rad/s, against eq 38 and
   the elastic model at 76.5 and 13.2 kPa, at the 20.04 g load and at the 78 g moving mass the paper's
   lambda1 = 1.1127 suggests (``docs/paper-notes.md``); checked by sines through the native FMU
   (:func:`sine_check`);
3. :func:`loop_study` -- section 5's loops (eq 40's PID, eq 44's H-infinity and eqs 41-44's synthesis on
   the FMU), designed on the elastic plant as the demo designs them, run on the VHB plant: the RMS of
   eq 45 beside the elastic plant's, and the 300 s 0.003 Hz loop plotted.

Writes ``out/viscoelastic/``: ``creep.csv``/``.png``, ``freqresp.csv``/``.png``, ``sine_check.csv``,
``loops.csv``, ``loop_sine_0.003Hz.csv``/``.png``; :func:`run` prints the tables (or one JSON object).
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict

import control as ct
import numpy as np
from scipy.linalg import expm

from tubular_dea import TABLE1, TABLE3, Linearization, Plant
from tubular_dea.dynamics import PAPER
from tubular_dea.errors import ConvergenceError, DomainError
from tubular_dea.shape import ShapeSolver
from tubular_dea.viscoelastic import VHB_4910, with_material

from ..analysis.plants import plant_from_linearization
from ..common import OUT, U_BIAS, json_ready, pyplot, write_csv
from ..control import controllers as C
from ..control.demo_controllers import controllers_for, design
from ..fmus.catalog import fmu_for
from ..fmus.core import core_model
from ..fmus.runner import CoSimFMU
from ..loops.closed_loop import run as close_loop
from ..scenes import paper_experiments

OUT_DIR = OUT / "viscoelastic"
SHAPE = "surrogate"  # the full shape, the FMUs' default
#: Section 2.3: 20.04 gf on the Table 1 tube, 78 mm -> 81 mm.
PAPER_STRAIN = 0.03846
#: Section 2.3 on its Fig 5 (the paper's only words on the transient).
FIG5 = ("the model does not account for the viscous effects in the actuator so it provides the final "
        "equilibrium displacement of the DEA while the experimental data has to go through the transient "
        "stages in order to reach the equilibrium state for an applied load")
CREEP_TIMES = (1.0, 10.0, 100.0)  # s
CREEP_END = 2000.0  # s: 33 times the longest relaxation time
#: The creep's stepper tolerance: at the default 1e-8 the explicit stepper, held at rest by its stability
#: limit, leaves x1 jittering by 1e-8 m (6e-6 of the Table 1 strain); 1e-11 costs no more here.
CREEP_TOLERANCE = 1e-11
#: The moving mass for which eq 34 at 76.5 kPa gives the paper's lambda1 = 1.1127 (paper-notes: about 78 g).
HEAVY_MASS = 78e-3
W = np.logspace(-2, 2, 401)  # rad/s
SINE_W = (0.3, 3.0, 30.0)  # rad/s: where the branches, the RC circuit and the mass dominate
SINE_DU = 20.0  # V: small beside the 2 kV bias (the force goes with phi^2: 1 % second harmonic)
SINE_SETTLE = 60.0  # s: the modes of 1 s and faster gone, the 13 s one at exp(-4.6); the fit takes the drift left
TS = 1e-3  # s: the paper's sample time, the loops' and the sines' communication step
LOOP_CONTROLLERS = ("PID eq40", "Hinf eq44", "Hinf FMU")
SIGNAL_ROWS = 20_000  # rows at most in a loop's CSV (as harness.studies.experiments)


def vhb(params):
    """The geometry, load, damping and circuit of ``params`` with the VHB 4910 preset (mu = G_eq)."""
    return with_material(params, VHB_4910)


def with_mass(params, m):
    """``params`` with the moving mass m, kg, and the damping rate c/m of eq 39's fit kept (c scaled)."""
    return params.with_(m=m, c=params.c * m / params.m)


def start_values(params, shape_model=SHAPE, **extra):
    """The FMU's start values for a parameter set: the FMU's parameters carry the core's names."""
    return {**asdict(params), "shape_model": shape_model, **extra}


def exact_stretch(params, phi):
    """x1/L of the equilibrium by the exact shape solver (eqs 21-24 at ``params.mu``: for a viscoelastic set
    G_eq, the relaxed equilibrium), None if it fails."""
    try:
        return ShapeSolver(params).solve_force(params.weight, phi).x1 / params.L
    except (DomainError, ConvergenceError):  # the solver's refusals only: the table shows the column missing
        return None


# -- 1. creep of the Table 1 tube ----------------------------------------------------------------------------
def creep_grid(t_end=CREEP_END):
    """Communication points, s: 2 ms to 2 s (the fall onto the load), 20 ms to 100 s, 0.5 s to the end."""
    t, pts = 0.0, [0.0]
    for end, h in ((2.0, 2e-3), (100.0, 2e-2), (t_end, 0.5)):
        n = round((min(end, t_end) - t) / h)
        pts += [t + (k + 1) * h for k in range(n)]
        t = pts[-1]
    return np.array(pts)


def creep(fmu, params, t_end=CREEP_END, shape_model=SHAPE):
    """The undeformed tube loaded at t = 0 (``init_equilibrium`` false, x1_0 = L, u = 0: branches unstrained).

    Returns
    -------
    dict
        ``t`` (s), ``strain`` (x1/L - 1), ``F_el`` and ``F_visc`` (N: the equilibrium network's and the
        branches' forces; at rest they carry the weight m g together).
    """
    t = creep_grid(t_end)
    rec = np.empty((len(t), 3))
    sv = start_values(params, shape_model, init_equilibrium=False, x1_0=params.L, v_0=0.0, phi_0=0.0,
                      cs_tolerance=CREEP_TOLERANCE)
    with CoSimFMU(fmu, sv, {"u": 0.0}) as f:
        rec[0] = f.get("x1", "F_el", "F_visc")
        for k in range(1, len(t)):
            f.advance(t[k] - t[k - 1], 0.0, 0.0)
            rec[k] = f.get("x1", "F_el", "F_visc")
    return dict(t=t, strain=rec[:, 0] / params.L - 1.0, F_el=rec[:, 1], F_visc=rec[:, 2])


def _time_to(t, strain, level):
    """The first time the strain reaches ``level``, s (None if it never does)."""
    i = np.nonzero(strain >= level)[0]
    return float(t[i[0]]) if len(i) else None


def creep_study(fmu, t_end=CREEP_END):
    """Section 2.3's tube with the VHB preset and the paper-calibrated elastic model (:data:`TABLE1`)."""
    p = vhb(TABLE1)
    relaxed = core_model(SHAPE, TABLE1.with_(mu=VHB_4910.G_eq)).equilibrium(0.0) / p.L - 1.0
    unrelaxed = core_model(SHAPE, TABLE1.with_(mu=VHB_4910.short_time_modulus)).equilibrium(0.0) / p.L - 1.0
    curves = {"VHB 4910": creep(fmu, p, t_end), "elastic 13.2 kPa": creep(fmu, TABLE1, t_end)}
    rows = []
    for name, c in curves.items():
        at = {f"strain_{t:g}s": float(np.interp(t, c["t"], c["strain"])) for t in CREEP_TIMES}
        rows.append(dict(model=name, **at, strain_end=float(c["strain"][-1]), t_end_s=float(c["t"][-1])))
    v = curves["VHB 4910"]
    return dict(rows=rows, curves=curves, paper_strain=PAPER_STRAIN, relaxed_strain=relaxed,
                relaxed_strain_exact=exact_stretch(TABLE1.with_(mu=VHB_4910.G_eq), 0.0) - 1.0,
                unrelaxed_strain=unrelaxed, elastic_strain=core_model(SHAPE, TABLE1).equilibrium(0.0) / p.L - 1.0,
                t90_s=_time_to(v["t"], v["strain"], 0.9 * relaxed), t99_s=_time_to(v["t"], v["strain"], 0.99 * relaxed),
                fig5=FIG5)


# -- 2. the Table 3 tube's frequency response ----------------------------------------------------------------
def linear_model(params, u0=U_BIAS, shape_model=SHAPE):
    """The linearization at the relaxed equilibrium at u0 (eq 32 over every state, the branches' included).

    Returns
    -------
    dict
        ``x1`` (m), ``A`` (n x n), ``b`` (d(states)/du), ``names`` (the states, x1 first), ``model``.
    """
    dm = core_model(shape_model, params)
    x1 = dm.equilibrium(u0)
    A, B = dm.linearize(Plant(dm, x1, 0.0, u0).states, u0)  # the branches relaxed at x1, phi = u0
    return dict(x1=x1, A=A, b=B[:, 0], names=dm.state_names, model=dm)


def response(A, b, w):
    """x1/u (m/V) of dx/dt = A x + b u at the angular frequencies w (rad/s; 0 gives the static gain)."""
    eye = np.eye(len(b))
    return np.array([np.linalg.solve(1j * wk * eye - A, b)[0] for wk in np.atleast_1d(w)])


def eq38(w):
    """Eq 38, G(s) = 1.1/(s^3 + 16 s^2 + 900 s + 3000), in mm/V (the paper's units) at s = j w."""
    s = 1j * np.atleast_1d(w)
    return np.polyval(PAPER["eq38"]["num"], s) / np.polyval(PAPER["eq38"]["den"], s)


def resonance(poles):
    """(omega_n rad/s, zeta) of the complex pole pair with the largest imaginary part (the mass on the
    membrane's spring; the RC circuit and the branches' modes are real), (nan, nan) if none."""
    cplx = [p for p in poles if p.imag > 1e-9]
    if not cplx:
        return math.nan, math.nan
    p = max(cplx, key=lambda z: z.imag)
    return abs(p), -p.real / abs(p)


def response_models():
    """{label: (parameters or None for eq 38, material)}: the VHB preset at both masses, the elastic models."""
    return {
        "eq 38 (paper's fit)": (None, "fit"),
        "VHB 4910, 20.04 g": (vhb(TABLE3), "VHB"),
        "VHB 4910, 78 g": (vhb(with_mass(TABLE3, HEAVY_MASS)), "VHB"),
        "elastic 76.5 kPa, 20.04 g": (TABLE3, "elastic"),
        "elastic 76.5 kPa, 78 g": (with_mass(TABLE3, HEAVY_MASS), "elastic"),
        "elastic 13.2 kPa, 20.04 g": (TABLE3.with_(mu=TABLE1.mu), "elastic"),
    }


def _phase_deg(H):
    return np.degrees(np.unwrap(np.angle(H)))


def response_study(w=W):
    """Frequency responses (mm/V) and the table: stretch, resonance, gains at 0.1 and 1 rad/s, static gain."""
    curves, rows, lins = {}, [], {}
    for label, (p, kind) in response_models().items():
        if p is None:
            H, poles = eq38, np.roots(PAPER["eq38"]["den"])
            stretch, exact, m = PAPER["operating_point"]["lambda1"], None, None
        else:
            lin = lins[label] = linear_model(p)
            H = (lambda x, lin=lin: 1e3 * response(lin["A"], lin["b"], x))
            poles = np.linalg.eigvals(lin["A"])
            stretch, exact, m = lin["x1"] / p.L, exact_stretch(p, U_BIAS), p.m
        wn, zeta = resonance(poles)
        g = H([0.1, 1.0])
        ph = _phase_deg(g)
        curves[label] = H(w)
        rows.append(dict(model=label, material=kind, mass_kg=m, stretch=stretch, stretch_exact=exact,
                         omega_n_rad_s=wn, zeta=zeta, gain_0p1_mm_per_V=float(abs(g[0])), phase_0p1_deg=float(ph[0]),
                         gain_1_mm_per_V=float(abs(g[1])), phase_1_deg=float(ph[1]),
                         static_gain_mm_per_V=float(H(0.0)[0].real),
                         unrelaxed_gain_mm_per_V=None if p is None else 1e3 * unrelaxed_gain(lin)))
    return dict(w=w, curves=curves, rows=rows, linearizations=lins)


def unrelaxed_gain(lin):
    """dx1/du, m/V, with the branches' states held (the block of x1, v, phi): the static gain the plant
    would have if its branches never relaxed, i.e. of the stiffness the response sees above the branches'
    rates (the static gain itself if elastic)."""
    return float(response(lin["A"][:3, :3], lin["b"][:3], 0.0)[0].real)


def zoh_response(A, b, w, ts=TS):
    """x1/u of the linearization discretized with zero-order hold at ts (what sampled, held inputs see)."""
    n = len(b)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A * ts, b * ts
    E = expm(M)
    Ad, bd = E[:n, :n], E[:n, n]
    z = np.exp(1j * np.atleast_1d(w) * ts)
    return np.array([np.linalg.solve(zk * np.eye(n) - Ad, bd)[0] for zk in z])


def sine_point(fmu, params, w, du=SINE_DU, u0=U_BIAS, settle=SINE_SETTLE, ts=TS, shape_model=SHAPE):
    """x1/u (m/V) at w (rad/s) from the FMU: u = u0 + du sin(w t) from the relaxed equilibrium at u0.

    After ``settle`` s, over at least 3 whole periods and 10 s, x1 is projected on sin/cos (with the second
    harmonic, and an offset and a parabola for what is left of the branches' slowest transients).
    """
    T = 2.0 * math.pi / w
    periods = max(3, math.ceil(10.0 / T))
    n = round((settle + periods * T) / ts)
    x = np.empty(n)
    with CoSimFMU(fmu, start_values(params, shape_model), {"u": u0}) as f:  # init_equilibrium: relaxed at u0
        x0 = f.get("x1")
        for k in range(n):
            x[k] = f.advance(ts, u0 + du * math.sin(w * k * ts), 0.0)
    t = (np.arange(n) + 1) * ts  # x[k] is x1 at t_(k+1)
    keep = t >= t[-1] - periods * T
    tt, y = t[keep], x[keep] - x0
    s = (tt - tt.mean()) / (tt[-1] - tt[0])
    M = np.column_stack((np.sin(w * tt), np.cos(w * tt), np.sin(2 * w * tt), np.cos(2 * w * tt),
                         np.ones_like(tt), s, s * s))
    a, bb, *_ = np.linalg.lstsq(M, y, rcond=None)[0]
    return complex(a, bb) / du


def sine_check(fmu, lin, params, ws=SINE_W):
    """The simulated sines against the linearization (ZOH at the 1 ms step, and continuous)."""
    rows = []
    for w in ws:
        Hs = sine_point(fmu, params, w)
        Hd, Hc = zoh_response(lin["A"], lin["b"], w)[0], response(lin["A"], lin["b"], w)[0]
        rows.append(dict(w_rad_s=w, gain_sim_mm_per_V=1e3 * abs(Hs), gain_zoh_mm_per_V=1e3 * abs(Hd),
                         gain_lin_mm_per_V=1e3 * abs(Hc), gain_rel_err=abs(Hs) / abs(Hd) - 1.0,
                         phase_err_deg=math.degrees(np.angle(Hs / Hd)),
                         phase_sim_deg=math.degrees(np.angle(Hs)), phase_lin_deg=math.degrees(np.angle(Hc))))
    return rows


# -- 3. the paper's loops on the viscoelastic plant ----------------------------------------------------------
class _Recorder:
    """The FMU as :func:`harness.loops.closed_loop.run` steps it, reading F_visc after each step."""

    def __init__(self, fmu):
        self.fmu, self.F_visc = fmu, [fmu.get("F_visc")]  # F_visc[k] at t_k, as the loop's y[k]

    def get(self, name):
        return self.fmu.get(name)

    def advance(self, h, u, F_ext):
        x = self.fmu.advance(h, u, F_ext)
        self.F_visc.append(self.fmu.get("F_visc"))
        return x


def loop_plants():
    """{name: FMU start values}: today's elastic plant (Table 3, the FMU's defaults) and the VHB preset."""
    return {"elastic": start_values(TABLE3), "VHB 4910": start_values(vhb(TABLE3))}


def loop_stability(info, lins):
    """The continuous loops K G on each plant's linearization ({plant: :func:`linear_model`}): the rightmost
    closed-loop pole, and the slowest (its time constant is how long the loop takes to follow the creep)."""
    _, K_fmu, _, _ = C.hinf_mixsyn(plant_from_linearization(Linearization(**info["linearization"])))
    rows = []
    for name, K in (("PID eq40", C.pid_eq40().tf()), ("Hinf eq44", C.paper_Kr_eq44()), ("Hinf FMU", K_fmu)):
        for plant, lin in lins.items():
            n = len(lin["b"])
            # minimal: each branch has a mode at -1/tau_n that moves no force (unobservable in x1)
            P = ct.minreal(ct.ss(lin["A"], 1e3 * lin["b"].reshape(n, 1), np.eye(1, n), 0.0), verbose=False)
            poles = ct.feedback(ct.ss(K) * P, 1).poles()
            rows.append(dict(controller=name, plant=plant, max_real_pole=float(np.max(poles.real)),
                             slowest_time_constant_s=float(1.0 / np.min(np.abs(poles.real)))))
    return rows


def loop_study(fmu, quick=False, lins=None):
    """Section 5's experiments with :data:`LOOP_CONTROLLERS` designed on the elastic plant (the FMU's own
    linearization at the FMU's defaults, as the demo designs them), on the elastic and the VHB plant.

    The reference is about each plant's own rest position at the bias (relaxed: the tube has hung there),
    so that both loops start at rest on their references.
    """
    make, info = design(SHAPE, fmu=fmu)
    rows, sine = [], {}
    for exp, speed in paper_experiments(quick):
        ctrls = controllers_for(make, speed, info, fmu, {"shape_model": SHAPE}, LOOP_CONTROLLERS)
        for plant, sv in loop_plants().items():
            for name, ctrl in ctrls.items():
                t0 = time.perf_counter()
                with CoSimFMU(fmu, sv, {"u": U_BIAS}) as f:
                    x_op = f.get("x1")
                    rec = _Recorder(f) if exp.kind == "sine" and exp.frequency < 0.01 and not exp.taps else f
                    res = close_loop(rec, ctrl, exp, x_op, U_BIAS, ts=TS)
                m = res.metrics()
                smooth = np.convolve(res.u, np.ones(1000) / 1000, mode="valid")  # 1 s means: the noise out
                k, kr = int(np.argmax(smooth)) + 500, int(np.argmax(res.r))
                rows.append(dict(experiment=exp.name, controller=name, plant=plant, status=res.status,
                                 x_op_mm=1e3 * x_op, rms_error_um=1e6 * m["rms_error_m"],
                                 rms_effort_V=m["rms_effort_V"],
                                 effort_peak_V=float(smooth[k - 500] - U_BIAS), effort_peak_s=float(res.t[k]),
                                 reference_peak_s=float(res.t[kr]),
                                 wall_s=time.perf_counter() - t0))
                if rec is not f:
                    sine[(plant, name)] = (res, np.array(rec.F_visc[: len(res.t)]), x_op)
    stability = loop_stability(info, lins) if lins else []
    gains = {k: (lin_gain(v), 1e3 * unrelaxed_gain(v)) for k, v in (lins or {}).items()}
    return dict(rows=rows, sine=sine, stability=stability, design_x_op_mm=1e3 * info["x_op_m"], gains=gains)


def lin_gain(lin):
    """The relaxed static gain dx1/du of a linearization, mm/V."""
    return 1e3 * float(response(lin["A"], lin["b"], 0.0)[0].real)


# -- output --------------------------------------------------------------------------------------------------
def write_outputs(creep_r, resp, checks, loops, out=OUT_DIR):
    """CSV and PNG files into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    plt = pyplot()
    names = list(creep_r["curves"])
    c0 = creep_r["curves"][names[0]]
    write_csv(out / "creep.csv", ["t_s"] + [f"{k}_{n}" for n in names for k in ("strain", "F_el_N", "F_visc_N")],
              zip(c0["t"], *(creep_r["curves"][n][k] for n in names for k in ("strain", "F_el", "F_visc"))))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for n in names:
        c = creep_r["curves"][n]
        a1.semilogx(c["t"][1:], 100 * c["strain"][1:], label=n)
        a2.semilogx(c["t"][1:], 1e3 * c["F_el"][1:], label=f"F_el, {n}")
        if np.any(c["F_visc"]):
            a2.semilogx(c["t"][1:], 1e3 * c["F_visc"][1:], label=f"F_visc, {n}")
    for level, style, label in ((PAPER_STRAIN, "k--", "paper 3.846 %"),
                                (creep_r["relaxed_strain"], "g:", "relaxed (G_eq)"),
                                (creep_r["unrelaxed_strain"], "r:", "unrelaxed (G_eq + sum G_n)")):
        a1.axhline(100 * level, color=style[0], ls=style[1:], lw=1, label=label)
    a1.set(ylabel="strain x1/L - 1 (%)", title="Table 1 tube, 20.04 gf from t = 0 (surrogate shape)")
    a2.set(xlabel="time (s)", ylabel="force (mN)")
    a1.legend(fontsize=8)
    a2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "creep.png", dpi=110)
    plt.close(fig)

    w, labels = resp["w"], list(resp["curves"])
    write_csv(out / "freqresp.csv", ["w_rad_s"] + [f"{k} {n}" for n in labels for k in ("gain_mm_per_V", "phase_deg")],
              zip(w, *(f(resp["curves"][n]) for n in labels for f in (np.abs, _phase_deg))))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for n in labels:
        style = dict(color="k", ls="--") if n.startswith("eq 38") else {}
        a1.loglog(w, np.abs(resp["curves"][n]), label=n, **style)
        a2.semilogx(w, _phase_deg(resp["curves"][n]), **style)
    a1.plot([c["w_rad_s"] for c in checks], [c["gain_sim_mm_per_V"] for c in checks], "ko", mfc="none",
            label="sine through the native FMU (VHB, 20.04 g)")
    a1.set(ylabel="|x1/u| (mm/V)", title="Table 3 tube at 2 kV (relaxed equilibrium, surrogate shape)")
    a2.set(xlabel="angular frequency (rad/s)", ylabel="phase (deg)")
    a1.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "freqresp.png", dpi=110)
    plt.close(fig)
    write_csv(out / "sine_check.csv", list(checks[0]), [list(c.values()) for c in checks])
    write_csv(out / "loops.csv", list(loops["rows"][0]), [list(r.values()) for r in loops["rows"]])
    if loops["sine"]:
        _plot_sine(loops["sine"], loops["gains"], out, plt)


def _plot_sine(sine, gains, out, plt):
    """The 0.003 Hz loop: position about the rest position, effort, and the branches' force (the creep)."""
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    cols, header = [], ["t_s"]
    colors = {n: f"C{i}" for i, n in enumerate(dict.fromkeys(n for _, n in sine))}
    for (plant, name), (res, F_visc, x_op) in sine.items():
        ls = "-" if plant != "elastic" else "--"
        if not cols:
            cols.append(res.t)
            axes[0].plot(res.t, 1e6 * (res.r - x_op), "k", lw=1.5, label="reference")
        axes[0].plot(res.t, 1e6 * (res.y - x_op), ls=ls, color=colors[name], lw=0.5, label=f"{name}, {plant}")
        axes[1].plot(res.t, res.u - res.u_bias, ls=ls, color=colors[name], lw=0.8)
        if plant != "elastic":
            axes[2].plot(res.t, 1e3 * F_visc, color=colors[name], lw=0.8, label=name)
        cols += [res.y - x_op, res.u, F_visc if plant != "elastic" else np.zeros(len(res.t))]
        header += [f"{k} {name} {plant}" for k in ("y_minus_x_op_m", "u_V", "F_visc_N")]
    r = next(iter(sine.values()))[0]
    for plant, (relaxed, unrelaxed) in gains.items():  # the voltage a static plant would need
        for g, ls, what in ((relaxed, ":", "relaxed"), (unrelaxed, "-.", "unrelaxed"))[: 1 + (unrelaxed != relaxed)]:
            axes[1].plot(r.t, 1e3 * (r.r - r.r[0]) / g, color="k", ls=ls, lw=0.8,
                         label=f"(r - rest)/static gain, {plant}" + (f" ({what})" if unrelaxed != relaxed else ""))
    axes[0].set(ylabel="x1 - rest position (um)", title="sine 0.003 Hz on the elastic (dashed) and VHB (solid) plant")
    axes[1].set(ylabel="u - 2 kV (V)")
    axes[1].legend(fontsize=7)
    axes[2].set(xlabel="time (s)", ylabel="F_visc (mN), VHB plant")
    axes[0].legend(fontsize=7, ncol=2)
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "loop_sine_0.003Hz.png", dpi=110)
    plt.close(fig)
    n = min(len(c) for c in cols)
    every = max(1, n // SIGNAL_ROWS)
    write_csv(out / "loop_sine_0.003Hz.csv", header, zip(*(c[:n:every] for c in cols)))


def summary_text(result):
    """The three tables, as printed."""
    cr, rs, lp = result["creep"], result["frequency_response"], result["closed_loops"]
    L = ["Table 1 tube, 20.04 gf from t = 0 (surrogate shape): strain (%)",
         f"{'model':18s} {'1 s':>7s} {'10 s':>7s} {'100 s':>7s} {'end':>7s}"]
    for r in cr["rows"]:
        L.append(f"{r['model']:18s} " + " ".join(f"{100 * r[f'strain_{t:g}s']:7.3f}" for t in CREEP_TIMES)
                 + f" {100 * r['strain_end']:7.3f}  (at {r['t_end_s']:g} s)")
    L += [f"relaxed (G_eq = {VHB_4910.G_eq / 1e3:g} kPa): {100 * cr['relaxed_strain']:.3f} % (exact shape "
          f"{100 * cr['relaxed_strain_exact']:.3f} %); unrelaxed ({VHB_4910.short_time_modulus / 1e3:g} kPa): "
          f"{100 * cr['unrelaxed_strain']:.3f} %; paper {100 * PAPER_STRAIN:.3f} %",
          f"VHB reaches 90 % of its relaxed strain at {cr['t90_s']:.4g} s, 99 % at {cr['t99_s']:.4g} s",
          f"Fig 5 (section 2.3): \"{FIG5}\"", "",
          "Table 3 tube at 2 kV, relaxed equilibrium (surrogate shape): x1/u in mm/V",
          f"{'model':28s} {'x1/L':>7s} {'exact':>7s} {'w_n':>7s} {'zeta':>6s} {'|G(0.1j)|':>10s} {'ph':>6s} "
          f"{'|G(1j)|':>10s} {'ph':>6s} {'G(0)':>10s} {'unrelaxed':>10s}"]
    for r in rs["rows"]:
        ex = f"{r['stretch_exact']:7.4f}" if r["stretch_exact"] else f"{'-':>7s}"
        L.append(f"{r['model']:28s} {r['stretch']:7.4f} {ex} {r['omega_n_rad_s']:7.2f} {r['zeta']:6.3f} "
                 f"{r['gain_0p1_mm_per_V']:10.3e} {r['phase_0p1_deg']:6.1f} {r['gain_1_mm_per_V']:10.3e} "
                 f"{r['phase_1_deg']:6.1f} {r['static_gain_mm_per_V']:10.3e} "
                 + (f"{r['unrelaxed_gain_mm_per_V']:10.3e}" if r["unrelaxed_gain_mm_per_V"] else f"{'-':>10s}"))
    L.append("Sines through the native FMU (VHB, 20.04 g, 20 V about 2 kV) against the linearization (ZOH, 1 ms):")
    for c in result["sine_check"]:
        L.append(f"  {c['w_rad_s']:5g} rad/s: {c['gain_sim_mm_per_V']:.4e} mm/V against {c['gain_zoh_mm_per_V']:.4e} "
                 f"({c['gain_rel_err']:+.1e}), phase {c['phase_err_deg']:+.4f} deg")
    rest = {r["plant"]: r["x_op_mm"] for r in lp["rows"]}
    L += ["", f"Section 5's loops, designed on the elastic plant (rest at {lp['design_x_op_mm']:.3f} mm), about "
          "each plant's rest at 2 kV (" + ", ".join(f"{k} {v:.3f} mm" for k, v in rest.items())
          + "): RMS error (um) / RMS effort (V)"]
    exps = list(dict.fromkeys(r["experiment"] for r in lp["rows"]))
    plants = list(dict.fromkeys(r["plant"] for r in lp["rows"]))
    L.append(f"{'experiment':20s} " + " ".join(f"{f'{c} {p}':>22s}" for c in LOOP_CONTROLLERS for p in plants))
    by = {(r["experiment"], r["controller"], r["plant"]): r for r in lp["rows"]}
    for e in exps:
        cells = []
        for c in LOOP_CONTROLLERS:
            for p in plants:
                r = by[(e, c, p)]
                flag = "" if r["status"] == "ok" else "!"
                cells.append(f"{r['rms_error_um']:.2f} / {r['rms_effort_V']:.0f}{flag}")
        L.append(f"{e:20s} " + " ".join(f"{c:>22s}" for c in cells))
    for r in lp["rows"]:
        if r["experiment"] == "sine 0.003 Hz":
            L.append(f"  sine 0.003 Hz, {r['controller']:9s} on {r['plant']:8s}: effort peaks at "
                     f"{r['effort_peak_V']:+.0f} V at {r['effort_peak_s']:.1f} s (the reference at "
                     f"{r['reference_peak_s']:.1f} s)")
    for s in lp["stability"]:
        L.append(f"  {s['controller']:10s} on {s['plant']:8s} (linearized): rightmost closed-loop pole "
                 f"{s['max_real_pole']:.4g} 1/s, slowest time constant {s['slowest_time_constant_s']:.4g} s")
    return "\n".join(L)


def run(quick=False, as_json=False, out=OUT_DIR, fmu=None):
    """The study: the three parts, files into ``out``, the tables printed (or one JSON object).

    ``quick``: the 300 s loops shortened to 60 s (``harness.scenes.paper_experiments``); the rest as is.
    Returns the result (the JSON object's content).
    """
    t0 = time.perf_counter()
    fmu = fmu or fmu_for(SHAPE)
    creep_r = creep_study(fmu)
    resp = response_study()
    lin = resp["linearizations"]["VHB 4910, 20.04 g"]
    checks = sine_check(fmu, lin, vhb(TABLE3))
    loops = loop_study(fmu, quick, {"elastic": resp["linearizations"]["elastic 76.5 kPa, 20.04 g"], "VHB 4910": lin})
    write_outputs(creep_r, resp, checks, loops, out)
    result = dict(
        creep={k: v for k, v in creep_r.items() if k != "curves"},
        frequency_response=dict(rows=resp["rows"]), sine_check=checks,
        closed_loops=dict(rows=loops["rows"], stability=loops["stability"], design_x_op_mm=loops["design_x_op_mm"]),
        quick=quick, shape_model=SHAPE, fmu=str(fmu), out=str(out), wall_s=time.perf_counter() - t0)
    if as_json:
        print(json.dumps(json_ready(result), allow_nan=False))
    else:
        print(summary_text(result))
        print(f"\nwrote {out}/ in {result['wall_s']:.0f} s")
    return result
