"""The paper's closed-loop experiments (section 5) through the FMU.

The experiments are the scene files harness/scenes/paper_*.toml; the large strokes
(:func:`run_strokes`) the scene files stroke_*.toml.
Operating point: the Table 3 preset with its 20.04 g load, biased at
u0 = 2 kV (the paper's x3 = 2000 V), amplifier limits 0 ... 10 kV (below
the 12.85 kV pull-in at this load). References: sines of 0.003 Hz and 1 Hz
and a step, 0.1 mm amplitude, each with and without taps (force pulses
F_ext = 0.02 N for 10 ms at the paper's times) and with 2 um RMS laser
noise. Controllers, each mapping mm to V (see :mod:`harness.control.controllers`):

* ``PID eq40`` -- eq 40 as printed with unit gain;
* ``PID eq40 x perf`` -- times the paper's performance gain (2e-4 fast, 1.43e-5 slow);
* ``Hinf eq44`` -- the printed reduced controller, unit gain;
* ``Hinf eq44 x perf`` -- times 5e-4 (fast) or 7e-5 (slow);
* ``Hinf FMU`` -- mixsyn with eqs 41-42 on the FMU's own linearization, reduced to order 2;
* ``PI spec FMU`` -- tuned on the FMU's linearization to the paper's
  specification (settling within 2 s, no overshoot).

Writes out/experiments/: signals as CSV, Figs 10-17-like PNGs; returns
the summary records (also written to out/summary.json by the demo).
"""
from __future__ import annotations

import json
import time

import control as ct
import numpy as np
from tqdm import tqdm

from tubular_dea import Linearization

from ..analysis.plants import paper_plant, plant_from_linearization
from ..common import OUT, U_BIAS, pyplot, safe_name, write_csv
from ..control import controllers as C
from ..control.demo_controllers import controllers_for, design
from ..fmus.runner import CoSimFMU
from ..loops.closed_loop import run
from ..loops.metrics import closed_loop_record
from ..scenes import SCENES_DIR, load, paper_experiments, run_scene, signal_path


def linear_checks(info_fmu):
    """Stability of each continuous loop on eq 38 and on the FMU's linearization, and step specs."""
    G_paper = paper_plant()
    G_fmu = plant_from_linearization(Linearization(**info_fmu["linearization"]))
    _, K_red, _, _ = C.hinf_mixsyn(G_fmu)
    candidates = {
        "PID eq40": C.pid_eq40().tf(),
        "PID eq40 x perf (fast)": C.pid_eq40().scaled(C.PID_GAIN["fast"]).tf(),
        "Hinf eq44": C.paper_Kr_eq44(),
        "Hinf eq44 x perf (fast)": C.paper_Kr_eq44() * C.HINF_GAIN["fast"],
        "Hinf FMU": K_red,
        "PI spec FMU": C.PIDGains(**info_fmu["pi_spec"]).tf(),
    }
    rows = []
    for name, K in candidates.items():
        for plant_name, G in (("eq 38", G_paper), ("FMU", G_fmu)):
            cl = ct.feedback(K * G, 1)
            stable = bool(np.all(np.real(cl.poles()) < 0))
            si = ct.step_info(cl, SettlingTimeThreshold=0.02) if stable else {}
            rows.append(dict(controller=name, plant=plant_name, stable=stable,
                             settling_s=float(si.get("SettlingTime", np.nan)),
                             overshoot_pct=float(si.get("Overshoot", np.nan))))
    return rows


#: Rows at most in a signal's CSV: the loops run at 1 ms; a 300 s loop is written every 15th sample, so that
#: the demo's outputs stay near 60 MB (every sample: 590 MB). The RMS figures use every sample.
SIGNAL_ROWS = 20_000


def run_all(fmu_path, shape_model="cylinder", quick=False, out=OUT / "experiments", controllers=None,
            only=None, sensors=(None,)):
    """The paper's experiments on one FMU and shape model, each controller with each of ``sensors`` (None:
    the laser; else a :class:`harness.sensing.SelfSensing`). Returns (records, results, design info)."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "signals").mkdir(exist_ok=True)
    make, info = design(shape_model, fmu=fmu_path)  # designed on the FMU itself (harness design's method)
    x_op = info["x_op_m"]
    records, results = [], []
    exps = paper_experiments(quick)
    if only:
        exps = [(e, s) for e, s in exps if only(e)]
    total = sum(int(round(e.t_end / 1e-3)) for e, _ in exps) * len(controllers or make("fast")) * len(sensors)
    with tqdm(total=total, desc=f"closed loops ({shape_model})", unit="step", unit_scale=True) as bar:
        for exp, speed in exps:
            ctrls = controllers_for(make, speed, info, fmu_path, {"shape_model": shape_model}, controllers)
            for cname, sensor in ((c, s) for c in ctrls for s in sensors):
                ctrl = ctrls[cname]
                with CoSimFMU(fmu_path, {"shape_model": shape_model}, {"u": U_BIAS}) as plant:
                    t0 = time.perf_counter()
                    res = run(plant, ctrl, exp, x_op, U_BIAS, progress=bar, sensor=sensor)
                    wall = time.perf_counter() - t0
                res.extra["shape_model"] = shape_model
                results.append(res)
                records.append(closed_loop_record(exp.name, res, exp, x_op, wall, 1e-3, shape_model, fmu_path,
                                                  U_BIAS, controller=ctrl))
                every = max(1, len(res.t) // SIGNAL_ROWS)  # the 300 s loops: every 15th sample (15 ms)
                tag = "" if sensor is None else "__" + getattr(sensor, "tag", sensor.name)
                write_csv(out / "signals" / f"{safe_name(f'{exp.name}__{cname}__{shape_model}{tag}')}.csv",
                          ["t_s", "r_m", "y_m", "u_V", "F_ext_N", "y_seen_m"],
                          zip(*(a[::every] for a in (res.t, res.r, res.y, res.u, res.F_ext, res.y_est))))
    return records, results, info


def run_strokes(out=OUT / "experiments"):
    """The large strokes (:mod:`harness.control.schedule`), the scene files ``stroke_*.toml``: the PI tuned at
    2 kV against the scheduled PI; RunRecords for the demo's summary, and one plot each."""
    signals = out / "signals"
    signals.mkdir(parents=True, exist_ok=True)
    records = []
    plt = pyplot()
    for path in sorted(SCENES_DIR.glob("stroke_*.toml")):
        scene = load(path)
        summaries = run_scene(scene, out=signals)
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        records += summaries
        for k, s in enumerate(summaries):
            data = np.loadtxt(signal_path(signals, scene, s["controller"]), delimiter=",", skiprows=1)
            if k == 0:
                a1.plot(data[:, 0], data[:, 1] * 1e3, "k--", lw=1, label="reference")
            a1.plot(data[:, 0], data[:, 2] * 1e3, lw=0.8, label=f"{s['controller']} ({s['status']})")
            a2.plot(data[:, 0], data[:, 3] / 1e3, lw=0.8)
        a1.set(ylabel="x1 (mm)", title=f"{scene.name} (surrogate shape)")
        a2.set(xlabel="time (s)", ylabel="u (kV)")
        a1.legend(fontsize=7, loc="best")
        fig.tight_layout()
        fig.savefig(out / f"{safe_name(scene.name)}.png", dpi=110)
        plt.close(fig)
    return records


def plot(results, records, out=OUT / "experiments"):
    """The demo's figures: each experiment's signals (cf. Figs 10-13) and the RMS bars (cf. Figs 14-17).

    Every controller keeps one colour in every figure (tab20, hatched past 20), each figure one legend
    outside its axes."""
    plt = pyplot()
    labels = list(dict.fromkeys([_label(r) for r in records] + [_label(_as_record(r)) for r in results]))
    cmap = plt.get_cmap("tab20")
    style = {c: dict(facecolor=cmap(i % 20), hatch=(None, "//", "..")[i // 20 % 3], edgecolor="black", linewidth=0.3)
             for i, c in enumerate(labels)}
    by_exp = {}
    for r in results:
        shape = r.extra.get("shape_model", "cylinder")
        key = r.experiment if shape == "cylinder" else f"{r.experiment} ({shape})"
        by_exp.setdefault(key, []).append(r)
    for name, rs in by_exp.items():
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
        a1.plot(rs[0].t, rs[0].r * 1e3, "k--", lw=1, label="reference")
        for r in rs:
            color = style[_label(_as_record(r))]["facecolor"]
            a1.plot(r.t, r.y * 1e3, lw=0.8, color=color, label=f"{r.controller} ({r.status})")
            a2.plot(r.t, r.u / 1e3, lw=0.8, color=color)
        a1.set(ylabel="x1 (mm)", title=f"{name} (cf. Figs 10-13)")
        a2.set(xlabel="time (s)", ylabel="u (kV)")
        fig.legend(*a1.get_legend_handles_labels(), loc="center left", bbox_to_anchor=(0.78, 0.5), fontsize=7,
                   frameon=False)
        fig.tight_layout(rect=(0, 0, 0.78, 1))
        fig.savefig(out / f"{safe_name(name)}.png", dpi=110)
        plt.close(fig)
    # Figs 14-17: RMS error and effort without and with disturbance, and the strokes beyond the paper.
    panels = (("no taps (cf. Figs 14-15)", lambda r: not r["disturbance"] and not r["scene"].startswith("stroke")),
              ("with taps (cf. Figs 16-17)", lambda r: r["disturbance"]),
              ("large strokes (beyond the paper)", lambda r: r["scene"].startswith("stroke")))
    for metric, label, fname in (("rms_error_m", "RMS tracking error (um)", "rms_error"),
                                 ("rms_effort_V", "RMS control effort u - u0 (V)", "rms_effort")):
        scale = 1e6 if metric == "rms_error_m" else 1.0
        fig, axes = plt.subplots(1, 3, figsize=(16, 5.5), sharey=True, gridspec_kw=dict(width_ratios=(3, 3, 2)))
        for ax, (title, keep) in zip(axes, panels):
            recs = [r for r in records if keep(r)]
            exps = sorted({r["scene"] for r in recs})
            for j, e in enumerate(exps):  # each experiment's bars side by side, only the controllers it ran
                here = {_label(r): r[metric] for r in recs if r["scene"] == e}
                present = [c for c in labels if c in here]
                w = 0.8 / max(1, len(present))
                for i, c in enumerate(present):
                    ax.bar(j - 0.4 + (i + 0.5) * w, here[c] * scale, w, **style[c])
            ax.set_xticks(range(len(exps)), exps, fontsize=8, rotation=20, ha="right")
            ax.set_yscale("log")
            ax.set_title(title)
        axes[0].set_ylabel(label)
        handles = [plt.Rectangle((0, 0), 1, 1, **style[c]) for c in labels]
        fig.legend(handles, labels, loc="center left", bbox_to_anchor=(0.82, 0.5), fontsize=7, frameon=False)
        fig.tight_layout(rect=(0, 0, 0.82, 1))
        fig.savefig(out / f"{fname}.png", dpi=110)
        plt.close(fig)


def _as_record(result):
    """The fields of a run's result that :func:`_label` reads."""
    return dict(controller=result.controller, shape_model=result.extra.get("shape_model", "cylinder"),
                sensor=result.sensor)


def _label(record):
    """The controller's name, with the shape model where it is not the paper's cylinder and the sensor where it
    is not the laser."""
    shape, sensor = record["shape_model"], record.get("sensor", "laser")
    tags = [t for t, default in ((shape, "cylinder"), (sensor, "laser")) if t != default]
    return record["controller"] + "".join(f" [{t}]" for t in tags)


def summary_table(records):
    lines = [f"{'experiment':22s} {'controller':18s} {'shape':8s} {'status':9s} {'RMS e (um)':>11s} {'RMS u-u0 (V)':>13s}"]
    for r in records:
        sensor = r.get("sensor", "laser")
        name = r["controller"] if sensor == "laser" else f"{r['controller']} [{sensor.split('/')[-1]}]"
        lines.append(f"{r['scene']:22s} {name:18s} {r['shape_model']:8s} {r['status']:9s} "
                     f"{r['rms_error_m'] * 1e6:11.2f} {r['rms_effort_V']:13.2f}")
    return "\n".join(lines)


def write_summary(records, path=OUT / "summary.json"):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(records, indent=1))
    return path
