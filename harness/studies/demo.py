"""The main job (``make demo``): build the FMUs, run the paper's closed-loop experiments,
print the summary, write plots and out/summary.json."""
from __future__ import annotations

import json
import time

import numpy as np

from ..analysis.plants import paper_plant
from ..common import OUT
from ..control import controllers as C
from ..control.demo_controllers import FF_NAMES
from ..fmus.catalog import FMU_PATHS, build_fmus, fmu_for
from . import experiments as E
from . import self_sensing_study


def hinf_on_paper_plant():
    """Section 4.2 on eq 38: the synthesis against eq 43/44 and the small-gain check."""
    G = paper_plant()
    K, Kr, g_opt, g = C.hinf_mixsyn(G)
    w = np.logspace(-2, 2, 400)
    K43 = C.paper_K_eq43()
    dev = float(np.max(np.abs(np.abs(K(1j * w)) / np.abs(K43(1j * w)) - 1.0)))
    sg_paper = C.small_gain(K43, G)
    sg_ours = C.small_gain(K, G)
    return dict(gamma_opt=g_opt, gamma_used=g, max_gain_deviation_vs_eq43=dev,
                poles_K=sorted(np.real(K.poles()).tolist()), poles_Kr=sorted(np.real(Kr.poles()).tolist()),
                poles_eq44=sorted(np.real(C.paper_Kr_eq44().poles()).tolist()),
                M_inf_eq43=sg_paper["M_inf"], M_inf_synth=sg_ours["M_inf"], M_inf_printed=C.PAPER_M_INF,
                dG_inf=sg_paper["dG_inf"], small_gain_bound=sg_paper["bound"],
                robustly_stable=sg_ours["robustly_stable"] and sg_paper["robustly_stable"])


def run(quick=False, fmu="native"):
    """``fmu``: ``native`` runs the loops through the native FMU where it has the shape model, ``python``
    through the Python FMI 2.0 FMU (the numbers agree to 1e-12 m)."""
    t0 = time.perf_counter()
    build_fmus()
    fmi2, fmi3 = fmu_for("cylinder", fmu), FMU_PATHS["fmi3"]
    hinf = hinf_on_paper_plant()
    records, results, info = E.run_all(fmi2, "cylinder", quick=quick)
    # The same runner through the FMI 3.0 FMU (co-simulation).
    r3, res3, _ = E.run_all(fmi3, "cylinder", quick=True, controllers=["PI spec FMU"],
                            only=lambda e: e.name == "step")
    records += r3
    # Self-sensing (issue 28): the paper's PID and H-infinity loops closed on the capacitance (static inverse,
    # Kalman filter) beside the laser, the 0.003 Hz sines shortened to 60 s as below.
    ss = self_sensing_study.run(fmi2, "cylinder")
    # ... and on estimators built on a model that is not the plant, and with a useless sensor (the filter must
    # not run on its model alone)
    ss_mm = self_sensing_study.run_mismatch(fmi2, "cylinder")
    # The full shape from the surrogate (the FMUs' default) beside the cylinder, with the
    # controllers designed on its own linearization, and the paper's eq 40 for comparison.
    # (the 300 s sine shortened to 60 s, as --quick does: the surrogate costs twice the cylinder)
    rs, ress, _ = E.run_all(fmu_for("surrogate", fmu), "surrogate", quick=True,
                            controllers=["PID eq40", "Hinf FMU", "PI spec FMU"])
    records += rs
    results += ress
    # Two-degree-of-freedom tracking (issue 17): the feedforward from the FMU's own static equilibria and
    # linearization, plus eq 40 or the H-infinity feedback, on the same full-shape experiments.
    rf, resf, _ = E.run_all(fmu_for("surrogate", fmu), "surrogate", quick=True, controllers=list(FF_NAMES))
    records += rf
    results += resf
    # Large strokes: the PI tuned at 2 kV against the PI scheduled over voltages (scene files stroke_*.toml).
    records += E.run_strokes()
    # The full shape on the step (the exact solver at every call: slow, so one short experiment).
    rx, resx, info_x = E.run_all(FMU_PATHS["fmi2"], "exact", quick=True, controllers=["PI spec FMU", "Hinf FMU"],
                                 only=lambda e: e.name == "step")
    records += rx
    # the figures: the self-sensing runs beside the others (their laser runs repeat the cylinder's, shortened)
    E.plot(results + resx, records + [r for r in ss if r["sensor"] != "laser"])
    checks = E.linear_checks(info)
    E.write_summary(records + ss + ss_mm)
    (OUT / "design.json").write_text(json.dumps(dict(operating_point=info, exact_operating_point=info_x,
                                                     hinf_paper_plant=hinf, linear_checks=checks), indent=1,
                                                default=float))
    print()
    print(E.summary_table(records))
    print()
    print(f"Self-sensing (cylinder, 0.003 Hz sines 60 s; {self_sensing_study.CapacitanceSensor().describe()}):")
    print(self_sensing_study.table(ss))
    print("The estimators on a model that is not the plant (PID eq40; * a run that did not end ok):")
    print(self_sensing_study.mismatch_table(ss_mm, ss))
    print()
    print(f"H-infinity on eq 38: gamma_opt {hinf['gamma_opt']:.4f}; controller at {hinf['gamma_used']:.4f}; "
          f"gain within {100 * hinf['max_gain_deviation_vs_eq43']:.2f} % of eq 43 over 0.01-100 rad/s")
    print(f"  ||K/(1+KG)||inf: eq 43 {hinf['M_inf_eq43']:.2f}, synthesized {hinf['M_inf_synth']:.2f}, "
          f"printed {C.PAPER_M_INF}; small-gain bound 1/||dG_b||inf = {hinf['small_gain_bound']:.2f} "
          f"-> robustly stable: {hinf['robustly_stable']}")
    print(f"  reduced poles: synthesized {hinf['poles_Kr']}, eq 44 {hinf['poles_eq44']}")
    print("Continuous loops, step settling (2 %):")
    for c in checks:
        print(f"  {c['controller']:26s} on {c['plant']:5s}: stable {c['stable']}, settling {c['settling_s']:9.2f} s, "
              f"overshoot {c['overshoot_pct']:5.2f} %")
    print(f"\nwrote {OUT / 'summary.json'}, plots and signals in {OUT / 'experiments'}/, "
          f"in {time.perf_counter() - t0:.0f} s")
