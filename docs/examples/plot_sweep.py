"""
A Monte Carlo sweep on a local Dask cluster
===========================================

``python -m harness montecarlo`` runs every demo controller on the paper's step and slow-sine loops through
the native FMU for N parameter sets (mu, eps, H, m, c and tau each drawn as nominal x (1 + 0.1 U(-1, 1))),
and checks section 4.2's small-gain bound against what the nonlinear simulation did. Its cases go to a
``dask.distributed`` client (:mod:`harness.studies.sweep`): without a scheduler address, a LocalCluster
here, one worker process per core with one thread each, the FMU's bytes scattered to every worker once.
Pointed at ``tcp://HOST:8786`` the same call runs on a real cluster.

This is the study's own function (:func:`harness.studies.montecarlo.run`) at a docs build's size: 4 samples
instead of 40, the loops shortened to 3 s (from 5 s and 60 s) by a settings file of its format, its outputs
in a temporary folder. The cluster is started here and handed to the study by its address, as a remote
scheduler would be: a LocalCluster of 2 workers **in threads of this process** (``processes=False``), not
the command's worker processes. Worker processes are started by *spawning* a new Python that imports the
main script again, so a script that starts them needs the ``if __name__ == "__main__":`` guard around
everything, which an executed example cannot have; and the FMUs hold the GIL, so the two threads share one
core: this shows the API, not the speed-up (``python -m harness montecarlo --workers 2`` has that).
"""
import contextlib
import io
import tempfile
import warnings
from pathlib import Path

import matplotlib.pyplot as plt
import tomllib
from distributed import LocalCluster
from scipy.signal import BadCoefficients

from harness.studies import montecarlo

# python-control's deprecation note (connect(), inside its H-infinity augmentation) and scipy's note on the
# conditioning of the controllers' transfer functions: the library's, not this example's
warnings.filterwarnings("ignore", category=FutureWarning, module=r"control\.")
warnings.filterwarnings("ignore", category=BadCoefficients)

work = Path(tempfile.mkdtemp())
shipped = tomllib.loads(montecarlo.CONFIG.read_text())  # the spreads, seed and sample count of the study
spread = "\n".join(f"{k} = {v}" for k, v in shipped["spread"].items())
config = work / "montecarlo.toml"
config.write_text(f"samples = 4\nseed = {shipped['seed']}\n\n[spread]\n{spread}\n\n"
                  "[loops]\nstep_s = 3.0\nsine_s = 3.0\n")

# (the sweep's progress bar, on stderr, is kept off the page)
with (LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster,
      contextlib.redirect_stderr(io.StringIO())):
    rows, summary = montecarlo.run(scheduler=cluster.scheduler_address, config=config, out=work / "out")
montecarlo.print_summary(summary)

# %%
# Each sample's RMS tracking error per controller (dots), on the step and on the first 3 s of the
# 0.003 Hz sine. The paper's performance gains ("x perf") leave the loops nearly open: their error is the
# reference's own.
exps = list(dict.fromkeys(r["experiment"] for r in rows))
names = list(dict.fromkeys(r["controller"] for r in rows))
fig, axes = plt.subplots(1, len(exps), figsize=(10, 4.2), sharey=True)
for ax, e in zip(axes, exps):
    for i, c in enumerate(names):
        mine = [r for r in rows if r["experiment"] == e and r["controller"] == c]
        ok = [r["rms_error_m"] * 1e6 for r in mine if r["stable"]]
        ax.plot([i] * len(ok), ok, "o", color=f"C{i}", ms=5, alpha=0.7)
    ax.set_yscale("log")
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize=8)
    ax.set_title(f"{e}, {summary['samples']} samples, +-10 %")
    ax.grid(alpha=0.3, axis="y")
axes[0].set_ylabel("RMS tracking error (um)")
fig.tight_layout()
