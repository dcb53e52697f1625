"""``harness capacitance``: the membrane's capacitance against stretch for both of the paper's tubes (issue 28).

C = (2 pi eps/(H R)) * integral of r^2 lambda1^2 dX over the deformed wall (:mod:`tubular_dea.capacitance`)
for each shape model, from the physics core (the FMUs' ``C_mem`` is the same function):

1. :func:`curves` -- C/C0 against the stretch x1/L at 0 V and at half the tube's pull-in-free voltage range,
   C0 = 2 pi eps R L/H the undeformed tube's (445.6 pF for Table 3, 569.4 pF for Table 1): the cylinder's
   lambda^2, the free uniaxial state's lambda/sqrt(1 - e lambda^2) and the full shape's integral (the
   surrogate's table within 4e-6 of it). The full shape necks between its disks, so its capacitance rises
   more slowly than the cylinder's: half as fast on Table 3, where the sensitivity dC/dx1 is what a
   self-sensing loop sees.
2. :func:`sensing_points` -- at the 20.04 g rest point for 0, 2 and 4 kV: C, dC/dx1 (pF/mm) and dC/dphi
   (pF/kV) per shape model, the numbers a capacitance sensor turns into position.

Writes ``out/capacitance/``: ``curves.csv``, ``capacitance.png``, ``sensing.csv``; :func:`run` prints the
tables (or one JSON object).
"""
from __future__ import annotations

import json

import numpy as np

from tubular_dea import TABLE1, TABLE3
from tubular_dea.errors import ConvergenceError, DomainError

from ..common import OUT, pyplot, write_csv
from ..fmus.core import core_model

OUT_DIR = OUT / "capacitance"
TUBES = {"Table 3": TABLE3, "Table 1": TABLE1}
MODELS = ("cylinder", "uniaxial", "surrogate", "exact")
STRETCHES = np.linspace(1.01, 1.6, 60)  # from just above the undeformed tube, where the full shape is singular
VOLTAGE_FRACTION = 0.5  # of H sqrt(mu/eps), where eq 24 loses its root: far from pull-in up to stretch 1.6
SENSING_VOLTAGES = (0.0, 2000.0, 4000.0)


def curves(stretches=STRETCHES):
    """Rows (tube, phi in V, shape model, stretch, C in F, C/C0) over the stretches, at 0 V and at
    :data:`VOLTAGE_FRACTION` of the voltage scale; a point where the membrane is slack or the shape model has
    no state is left out."""
    rows = []
    for tube, p in TUBES.items():
        for phi in (0.0, VOLTAGE_FRACTION * p.voltage_scale):
            for model in MODELS:
                spring = core_model(model, p).spring
                for lam in stretches:
                    try:
                        if not spring.force(float(lam) * p.L, phi) > 0.0:
                            continue  # slack at this voltage: no taut shape to integrate
                        C = spring.capacitance(float(lam) * p.L, phi)[0]
                    except (DomainError, ConvergenceError):  # past the limit point, no free uniaxial state
                        continue
                    rows.append((tube, phi, model, float(lam), C, C / p.capacitance_scale))
    return rows


def sensing_points():
    """Rows (tube, phi, shape model, stretch, C in pF, dC/dx1 in pF/mm, dC/dphi in pF/kV) at the rest point
    under the preset's load."""
    rows = []
    for tube, p in TUBES.items():
        for phi in SENSING_VOLTAGES:
            for model in MODELS:
                dm = core_model(model, p)
                x1 = dm.equilibrium(phi)
                C, Cx, Cp = dm.spring.capacitance(x1, phi)
                rows.append((tube, phi, model, x1 / p.L, C * 1e12, Cx * 1e9, Cp * 1e15))
    return rows


def plot(rows, path):
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    styles = {"cylinder": "k--", "uniaxial": "C1-.", "surrogate": "C0-", "exact": "C3:"}
    for ax, tube in zip(axes, TUBES):
        p = TUBES[tube]
        for phi, width in ((0.0, 1.6), (VOLTAGE_FRACTION * p.voltage_scale, 0.9)):
            for model in MODELS:
                pts = [(r[3], r[5]) for r in rows if r[0] == tube and r[1] == phi and r[2] == model]
                if pts:
                    lam, c = zip(*pts)
                    ax.plot(lam, c, styles[model], lw=width, label=f"{model}, {phi / 1e3:.1f} kV")
        ax.set_title(f"{tube} tube (L/R = {p.L / p.R:.2f}, C0 = {p.capacitance_scale * 1e12:.0f} pF)")
        ax.set_xlabel("stretch x1/L")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2, title="taut shapes only", title_fontsize=7)
    axes[0].set_ylabel("C_mem / C0")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run(as_json=False, out_dir=OUT_DIR):
    rows = curves()
    sensing = sensing_points()
    write_csv(out_dir / "curves.csv", ["tube", "phi_V", "shape_model", "stretch", "C_F", "C_over_C0"], rows)
    write_csv(out_dir / "sensing.csv", ["tube", "phi_V", "shape_model", "stretch", "C_pF", "dC_dx1_pF_per_mm",
                                        "dC_dphi_pF_per_kV"], sensing)
    png = plot(rows, out_dir / "capacitance.png")
    if as_json:
        print(json.dumps({"sensing": [dict(zip(("tube", "phi", "shape_model", "stretch", "C_pF", "dC_dx1_pF_mm",
                                                "dC_dphi_pF_kV"), r)) for r in sensing], "plot": str(png)}))
        return
    print("Capacitance at the 20.04 g rest point (what a capacitance sensor turns into position)")
    print(f"{'tube':8} {'phi kV':>6} {'model':10} {'stretch':>8} {'C pF':>9} {'dC/dx1 pF/mm':>13} {'dC/dphi pF/kV':>14}")
    for tube, phi, model, lam, C, Cx, Cp in sensing:
        print(f"{tube:8} {phi / 1e3:6.1f} {model:10} {lam:8.4f} {C:9.2f} {Cx:13.3f} {Cp:14.3f}")
    print(f"plot: {png}")
