"""Quasi-static curves: the paper's Figs 2 and 3, uniform cylinder against the full shape.

Writes to ``out/curves/``:

* ``stretch_vs_voltage.csv/png`` -- x1/L against Phi at the preset's load;
  the full-shape curve ends at the pull-in voltage (marked), the cylinder
  runs on towards H sqrt(mu/eps), where A = 0.
* ``stretch_vs_load.csv/png`` -- x1/L against the load at 0 V and at a bias.
* ``pull_in_vs_load.csv/png`` -- the pull-in voltage against the load, traced
  by continuation, with the free uniaxial estimate.
"""
from __future__ import annotations

import math

import numpy as np
from tqdm import tqdm

from tubular_dea import CylinderSpring, ShapeSolver, UniaxialSpring, preset
from tubular_dea.closed_form import uniaxial_pull_in_e
from tubular_dea.errors import DomainError
from tubular_dea.threads import one_blas_thread

from ..common import GF, OUT, pyplot, write_csv


def stretch_vs_voltage(p, F, n=60):
    solver = ShapeSolver(p)
    phi_pull, x1_pull = solver.pull_in_voltage(F)
    cyl, uni = CylinderSpring(p), UniaxialSpring(p)
    rows = []
    phis = np.concatenate((np.linspace(0, 0.98 * phi_pull, n), phi_pull * (1 - np.logspace(-2, -3, 5))))
    for phi in tqdm(phis, desc="stretch vs voltage", leave=False):
        full = solver.solve_force(F, phi).stretch
        try:
            u = uni.equilibrium(F, phi) / p.L
        except DomainError:
            u = float("nan")
        rows.append((phi, cyl.equilibrium(F, phi) / p.L, u, full))
    rows.append((phi_pull, cyl.equilibrium(F, phi_pull) / p.L, float("nan"), x1_pull / p.L))
    # The cylinder approximation continues to the A = 0 limit.
    for phi in np.linspace(phi_pull, 0.97 * p.voltage_scale, 20)[1:]:
        rows.append((phi, cyl.equilibrium(F, phi) / p.L, float("nan"), float("nan")))
    return rows, phi_pull, x1_pull


def stretch_vs_load(p, phis=(0.0, 6000.0), loads_gf=None):
    loads_gf = loads_gf if loads_gf is not None else np.linspace(1, 200, 60)
    solver, cyl = ShapeSolver(p), CylinderSpring(p)
    rows = []
    for phi in phis:
        for f in tqdm(loads_gf, desc=f"stretch vs load at {phi:.0f} V", leave=False):
            try:
                full = solver.solve_force(f * GF, phi).stretch
            except DomainError:
                full = float("nan")
            rows.append((phi, f, cyl.equilibrium(f * GF, phi) / p.L, full))
    return rows


def pull_in_vs_load(p, loads_gf):
    """The pull-in voltage against the load by continuation; on one BLAS thread (the solver's matrices are
    small: a second thread only spins, and on a busy host it costs three times the time)."""
    with one_blas_thread():
        return _pull_in_vs_load(p, loads_gf)


def _pull_in_vs_load(p, loads_gf):
    solver = ShapeSolver(p, rtol=1e-8)
    start = 20.04
    up = [f for f in loads_gf if f >= start]
    down = [f for f in loads_gf if f < start][::-1]
    rows = []
    for seq in ([start] + up, [start] + down):
        for F, phi, x1 in tqdm(solver.trace_pull_in_iter([f * GF for f in seq]), total=len(seq),
                               desc="pull-in vs load", leave=False):
            e_u = uniaxial_pull_in_e(F / p.force_scale)
            rows.append((F / GF, phi, x1 / p.L, p.voltage_scale * math.sqrt(e_u)))
    rows = sorted(set(rows))
    return rows


def run(preset_name="table3", out=OUT / "curves", quick=False):
    p = preset(preset_name)
    plt = pyplot()
    out.mkdir(parents=True, exist_ok=True)
    F = p.m * p.g

    rows, phi_pull, x1_pull = stretch_vs_voltage(p, F, n=25 if quick else 60)
    write_csv(out / "stretch_vs_voltage.csv", ["phi_V", "stretch_cylinder", "stretch_uniaxial", "stretch_full"], rows)
    a = np.array(rows, dtype=float)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.plot(a[:, 0] / 1e3, a[:, 1], label="uniform cylinder (eq 34)")
    ax.plot(a[:, 0] / 1e3, a[:, 2], ":", label="free uniaxial")
    ax.plot(a[:, 0] / 1e3, a[:, 3], label="full shape (eqs 21-24)")
    ax.plot([phi_pull / 1e3], [x1_pull / p.L], "ro", label=f"pull-in {phi_pull / 1e3:.3f} kV")
    ax.axvline(p.voltage_scale / 1e3, color="grey", lw=0.8, ls="--", label="A = 0")
    ax.set(xlabel="voltage (kV)", ylabel="stretch x1/L", title=f"{preset_name}, load {F / GF:.2f} gf (cf. Fig 2)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "stretch_vs_voltage.png", dpi=120)
    plt.close(fig)

    rows = stretch_vs_load(p, loads_gf=np.linspace(1, 200, 20 if quick else 60))
    write_csv(out / "stretch_vs_load.csv", ["phi_V", "load_gf", "stretch_cylinder", "stretch_full"], rows)
    a = np.array(rows, dtype=float)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for phi in np.unique(a[:, 0]):
        s = a[a[:, 0] == phi]
        ax.plot(s[:, 1], s[:, 2], "--", label=f"cylinder, {phi / 1e3:.0f} kV")
        ax.plot(s[:, 1], s[:, 3], label=f"full shape, {phi / 1e3:.0f} kV")
    ax.set(xlabel="load (gf)", ylabel="stretch x1/L", title=f"{preset_name} (cf. Fig 3)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "stretch_vs_load.png", dpi=120)
    plt.close(fig)

    loads = [3, 5, 10, 50, 100, 200] if quick else [2, 3, 5, 7.5, 10, 15, 30, 50, 75, 100, 150, 200, 300]
    rows = pull_in_vs_load(p, loads)
    write_csv(out / "pull_in_vs_load.csv", ["load_gf", "phi_pull_V", "stretch_at_pull_in", "phi_pull_uniaxial_V"], rows)
    a = np.array(rows, dtype=float)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.plot(a[:, 0], a[:, 1] / 1e3, "o-", label="full shape (limit point)")
    ax.plot(a[:, 0], a[:, 3] / 1e3, "--", label="free uniaxial estimate")
    ax.axhline(p.voltage_scale / 1e3, color="grey", ls=":", label="A = 0 (cylinder's only limit)")
    ax.set(xlabel="load (gf)", ylabel="pull-in voltage (kV)", title=preset_name)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "pull_in_vs_load.png", dpi=120)
    plt.close(fig)
    print(f"pull-in at {F / GF:.2f} gf: {phi_pull:.2f} V (stretch {x1_pull / p.L:.4f}); curves in {out}/")
    return out
