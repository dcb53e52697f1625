"""
Calibrating the model to a record: ``harness identify``
=======================================================

``python -m harness identify RECORD... --fit NAMES`` fits the model's parameters to measured records (a
time record through the FMU, a frequency record through the linearization, a static record through the
relaxed equilibrium) by ``scipy.optimize.least_squares`` in log scale, with standard errors, correlations
and warnings for what the data cannot determine. Its Python API: :func:`harness.identify.spec.problem`
builds the set-up from the command's options, :func:`harness.identify.records.read_records` reads and
checks the records, :class:`harness.identify.fit.Fit` fits.

The record here is the paper's own identification result, eq 38's Bode from 0.1 to 100 rad/s
(``harness/identify/eq38_bode.csv``, shipped), fitted with the full shape (the surrogate) at the Table 3
geometry about the 2 kV bias, twice: mu, c and tau at the paper's 20.04 g load, and with the moving mass m
free as well. A frequency record needs no FMU: it runs on the physics core.
"""
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import harness.identify
from harness.identify.fit import Fit
from harness.identify.records import read_records
from harness.identify.spec import problem

record = Path(harness.identify.__file__).with_name("eq38_bode.csv")
fits = {}
for names in ("mu,c,tau", "mu,c,tau,m"):
    prob = problem(fit=names, geometry_text="table3", bias=2000.0)
    records = read_records([record], len(prob.fit))
    fits[names] = result = Fit(prob, records).run()
    est = ", ".join(f"{n} = {result['estimates'][n]:.4g}" for n in prob.fit)
    print(f"--fit {names}: {est}; RMS residual (log ratio) {result['records'][0]['rms']:.3g}; "
          f"{result['evaluations']} evaluations, {result['wall_s']:.2f} s")
    for w in result["warnings"]:
        print("   warning:", w)
rec = records[0]
f = rec.columns["frequency"]
w = 2 * np.pi * f

# %%
# Measured (eq 38) against fitted. At 20.04 g no modulus gives eq 38's gain and its resonance at once;
# with the moving mass free the fit is exact (m = 40.1 g, mu = 42.3 kPa) and gives back eq 39's damping
# and RC pole.
fig, (am, ap) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 5.2))
am.loglog(w, rec.columns["gain"] * 1e3, "ko", ms=3, label="eq 38 (the record)")
ap.semilogx(w, np.degrees(np.unwrap(np.radians(rec.columns["phase"]))), "ko", ms=3)
for k, (names, result) in enumerate(fits.items()):
    model = result["records"][0]["model"]
    label = f"fitted {names}" + ("" if "m" in names.split(",") else " (m = 20.04 g)")
    am.loglog(w, np.abs(model) * 1e3, "-", color=f"C{k}", label=label)
    ap.semilogx(w, np.degrees(np.unwrap(np.angle(model))), "-", color=f"C{k}")
am.set_ylabel("|x1/u| (mm/V)")
am.set_title("harness identify: eq 38's Bode, surrogate shape, Table 3 tube")
am.legend(fontsize=8)
ap.set_ylabel("phase (deg)")
ap.set_xlabel("frequency (rad/s)")
fig.tight_layout()
