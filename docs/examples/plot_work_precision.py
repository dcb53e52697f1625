"""
What accuracy costs: the work-precision plot
============================================

``python -m harness accuracy`` runs three scenes through the FMUs with every fidelity knob (the shape
model, the integration tolerance ``cs_tolerance``, the communication step, model exchange under CVode) and
plots each setting's error, the maximum of \\|x1 - x1_ref\\| against the exact shape model at rtol 1e-12, over its
cost, the wall seconds per simulated second. This is that study reduced to fit a docs build: its two
open-loop scenes (the 2 kV step and the 6 kV +- 5 kV sine at 0.5 Hz, 1 s each) with the settings of its
``--quick`` run, each run once in this process (the command takes the median of three runs on a Dask cluster, and adds the
closed-loop scene). The cases and the error measure are the study's own
(:func:`harness.studies.accuracy.settings`, :func:`~harness.studies.accuracy.evaluate`,
:func:`~harness.studies.accuracy.errors`, :func:`~harness.studies.accuracy.pareto`).
"""
import contextlib
import io

import matplotlib.pyplot as plt

from harness.fmus.catalog import FMU_PATHS
from harness.studies import accuracy

fmus = {"fmi2": FMU_PATHS["fmi2"], "fmi3": FMU_PATHS["fmi3"]}  # the exact shape model is the Python FMUs'
quick = False  # the scenes' full 1 s (the --quick study's: 0.1 s)
points = {}
# (fmpy prints a note for the model exchange runs, whose input signal has u only: kept off the page)
with contextlib.redirect_stdout(io.StringIO()):
    for scene in ("step", "large"):
        reference = (scene, "reference", dict(accuracy.REF), 1e-3, "cs", quick, 1)
        _, _, _, t_ref, x_ref, _ = accuracy.evaluate(reference, fmus)
        points[scene] = []
        for name, params, h, mode in accuracy.settings(quick=True):
            _, _, _, t, x, cost = accuracy.evaluate((scene, name, params, h, mode, quick, 1), fmus)
            e_max, _, _ = accuracy.errors(t, x, t_ref, x_ref)
            points[scene].append((cost, max(e_max, 1e-16), name))

for scene, pts in points.items():
    print(scene)
    for cost, err, name in pts:
        print(f"  {name:34s} max error {err:9.2e} m  {cost:8.4f} s/s")

# %%
# The Pareto front (red) runs cylinder -> uniaxial -> surrogate -> exact: the surrogate, the FMUs'
# default, is the knee, nanometres from the exact shape for about twice the cylinder's cost.
fig, axes = plt.subplots(1, 2, figsize=(10, 4.6), sharey=True)
for ax, (scene, pts) in zip(axes, points.items()):
    front = set(accuracy.pareto(pts))
    for i, (cost, err, name) in enumerate(pts):
        ax.loglog(cost, err, "o", color="C3" if i in front else "C0", ms=5)
        ax.annotate(name, (cost, err), fontsize=5.5, xytext=(3, 2), textcoords="offset points")
    fr = sorted(pts[i] for i in front)
    ax.loglog([p[0] for p in fr], [p[1] for p in fr], "C3-", lw=1, label="Pareto front")
    ax.set(xlabel="wall seconds per simulated second", title=f"work-precision: {scene}")
    ax.grid(alpha=0.3, which="both", lw=0.4)
axes[0].set_ylabel("max |x1 - x1_ref| (m)")
axes[0].legend(fontsize=8, loc="lower left")
fig.tight_layout()
