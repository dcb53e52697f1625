"""What ``harness identify`` prints and writes: the table (or one JSON object), the plots, the TOML file.

Nothing is written unless the fit converged: the plots (``out/identify/``) and ``--out`` come last.

The TOML file has two tables:

* ``[start_values]``: every FMU start value of the fitted model (shape_model and the physical
  parameters), as an fmpy user passes them: ``simulate_fmu(fmu, start_values=toml["start_values"])``;
* ``[plant]``: the part a scene's ``[plant]`` table accepts (:mod:`harness.scenes.schema`: shape_model,
  damping, load, tau, gravity); a scene has no key for mu, eps, the geometry or the branches.

and ``[identify]``, the estimates, standard errors and RMS residuals, for the record.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from tubular_dea.params import UNITS
from tubular_dea_fmu.variables import PHYSICAL

from ..common import OUT, OutputError, atomic_path, check_writable, json_ready, pyplot, safe_name, write_text
from .fit import Fit, SimulationRefused
from .records import IdentifyError, check_fitted, check_units, read_records
from .spec import problem

#: Scene keys (harness.scenes.schema's [plant]) of the FMU's parameters.
SCENE_KEYS = {"c": "damping", "m": "load", "tau": "tau", "g": "gravity"}


def _toml_value(v):
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a TOML basic string
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(float(v))


def toml_text(result, problem_, argv=None) -> str:
    """The parameter file: [start_values], [plant], [identify] (see the module's docstring)."""
    vals = result["values"]
    lines = ["# python -m harness " + (" ".join(argv) if argv else "identify"),
             "# [start_values]: the FMU's start values (fmpy: simulate_fmu(fmu, start_values=...)).",
             "# [plant]: what a scene's [plant] accepts; the whole file: a scene's [plant] parameters = FILE,",
             "# harness design --params FILE, harness montecarlo --params FILE.",
             "[start_values]"]
    lines += [f"{k} = {_toml_value(vals[k])}" for k in ["shape_model", *PHYSICAL] if k in vals]
    lines += ["", "[plant]", f"shape_model = {_toml_value(problem_.shape_model)}"]
    lines += [f"{key} = {_toml_value(vals[name])}" for name, key in SCENE_KEYS.items()]
    lines += ["", "[identify]", "fitted = [" + ", ".join(json.dumps(n) for n in result["names"]) + "]"]
    lines += [f"stderr_{n} = {_toml_value(result['stderr'][n])}" for n in result["names"]
              if math.isfinite(result["stderr"][n])]
    lines += [f"rms_residual_{i} = {_toml_value(r['rms'])}  # {r['kind']}: {r['file']}"
              for i, r in enumerate(result["records"])]
    lines += ["warnings = [" + ", ".join(json.dumps(w) for w in result["warnings"]) + "]"]
    return "\n".join(lines) + "\n"


def summary(result) -> dict:
    """The --json object: estimates, stderr, correlation (by name), rms_residual_m (time records and static
    ones in x1, by file), rms_residual_strain (static records in strain), rms_residual_log (frequency
    records: the complex log ratio's), static (by file: each row's u, model, data, sigma), evaluations,
    wall_s, warnings."""
    names = result["names"]
    corr = {a: {b: json_ready(result["correlation"][i][j]) for j, b in enumerate(names)} for i, a in enumerate(names)}
    return dict(estimates=result["estimates"], stderr={k: json_ready(v) for k, v in result["stderr"].items()},
                correlation=corr, noise_std=math.sqrt(result["noise_variance"]),
                rms_residual_m={r["file"]: r["rms"] for r in result["records"]
                                if r["kind"] == "time" or r["output"] == "x1"},
                rms_residual_strain={r["file"]: r["rms"] for r in result["records"] if r["output"] == "strain"},
                rms_residual_log={r["file"]: r["rms"] for r in result["records"] if r["kind"] == "freq"},
                static={r["file"]: [dict(u=float(u), model=float(mo), data=float(d), sigma=float(sg))
                                    for u, mo, d, sg in zip(r["u"], r["model"], r["data"], r["sigma"])]
                        for r in result["records"] if r["kind"] == "static"},
                evaluations=result["evaluations"], wall_s=result["wall_s"], warnings=result["warnings"],
                start=result["start"], plots=result.get("plots", []), out=result.get("out"))


def print_table(result, file=None):
    file = file or sys.stdout  # at the call: a redirected stdout (contextlib, pytest) is the one printed to
    names = result["names"]
    print(f"{'parameter':12s} {'estimate':>13s} {'stderr':>11s} {'rel':>8s}  unit   (start)", file=file)
    for n in names:
        p, s = result["estimates"][n], result["stderr"][n]
        rel = f"{100 * s / p:7.3f}%" if math.isfinite(s) else "    inf"
        print(f"{n:12s} {p:13.6g} {s:11.3g} {rel:>8s}  {UNITS.get(n, ''):6s} ({result['start'][n]:.6g})", file=file)
    print("correlation:", file=file)
    print("            " + " ".join(f"{n:>9s}" for n in names), file=file)
    for i, a in enumerate(names):
        print(f"{a:12s}" + " ".join(f"{result['correlation'][i][j]:9.4f}" for j in range(len(names))), file=file)
    print(f"noise (from the residuals): s = {math.sqrt(result['noise_variance']):.4g}, "
          f"{result['samples']} residuals", file=file)
    for r in result["records"]:
        unit = {"freq": "(log ratio: relative gain, phase in rad)", "strain": "(strain)"}.get(
            r["kind"] if r["kind"] == "freq" else r["output"], "m")
        print(f"RMS residual {r['file']}: {r['rms']:.4g} {unit} ({r['samples']} samples)", file=file)
        if r["kind"] == "static":
            for i, (u, mo, d, sg) in enumerate(zip(r["u"], r["model"], r["data"], r["sigma"])):
                print(f"  row {i + 2}: u = {u:g} V: {r['output']} model {mo:.6g} against {d:.6g} (sigma {sg:.3g}, "
                      f"{(mo - d) / sg:+.2f} sigma)", file=file)
    print(f"{result['evaluations']} record simulations, {result['wall_s']:.2f} s", file=file)
    for w in result["warnings"]:
        print(f"WARNING {w}", file=file)


def plot(result, records, out) -> list:
    """One figure per record (data and fitted model, residual below) in ``out``; returns the paths."""
    plt = pyplot()
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for rec, r in zip(records, result["records"]):
        fig, (ax, axr) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        if rec.kind == "static":
            k = np.arange(2, len(rec) + 2)
            scale, unit = (1e3, "mm") if rec.output == "x1" else (1e2, "%")
            ax.errorbar(k, r["data"] * scale, yerr=r["sigma"] * scale, fmt="o", label="data (sigma)")
            ax.plot(k, r["model"] * scale, "x", ms=8, label="fitted model (relaxed equilibrium)")
            ax.set_ylabel(f"{rec.output} ({unit})")
            axr.plot(k, r["residual"] / r["sigma"], "o")
            axr.set_ylabel("residual / sigma")
            axr.set_xlabel("row of the CSV")
        elif rec.kind == "time":
            t = rec.columns["time"]
            ax.plot(t, rec.columns[rec.output] * 1e3, ".", ms=2, label="data")
            ax.plot(t, r["model"] * 1e3, "-", lw=1, label="fitted model (FMU)")
            ax.set_ylabel(f"{rec.output} (mm)")
            axr.plot(t, r["residual"] * 1e6, ".", ms=2)
            axr.set_ylabel("residual (um)")
            axr.set_xlabel("time (s)")
        else:
            f, n = rec.columns["frequency"], len(rec)
            ax.loglog(f, rec.columns["gain"], "o", ms=3, label="data")
            ax.loglog(f, np.abs(r["model"]), "-", label="fitted model (linearization)")
            ax.set_ylabel("gain (m/V)")
            axr.semilogx(f, r["residual"][:n], "o-", ms=3, label="log gain ratio")
            axr.semilogx(f, r["residual"][n:], "s-", ms=3, label="phase error (rad)")
            axr.set_ylabel("residual")
            axr.set_xlabel("frequency (Hz)")
            axr.legend()
        ax.legend()
        ax.set_title(f"{rec.name}: RMS residual {r['rms']:.3g}")
        fig.tight_layout()
        path = out / f"{safe_name(rec.path.stem)}.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=90, format="png")
        plt.close(fig)
        paths.append(str(path))
    return paths


def run(files, fit="mu,c,tau", fix=(), start=(), geometry=None, mass=None, shape_model="surrogate",
        material=None, bias=None, out_toml=None, as_json=False, plots=True, out=OUT / "identify", argv=None,
        before_fit=None):
    """The command: returns the exit status (0 done, 2 bad input, a refused start or no convergence).
    ``before_fit``: called once the input is checked, before the first simulation, if a time record needs
    the FMU (the command line builds the FMUs there, so bad input is refused at once, nothing built;
    frequency and static records need only the physics core)."""
    try:
        prob = problem(fit, fix, start, geometry, mass, shape_model, material, bias)
        records = read_records(files, len(prob.fit))
        check_fitted(records, prob.fit)
        if any(r.kind == "freq" for r in records) and prob.bias is None:
            raise IdentifyError(f"{next(r.path for r in records if r.kind == 'freq')}: a frequency record needs "
                                "--bias V, the voltage its small-signal response is about")
        if out_toml is not None and Path(out_toml).suffix != ".toml":
            raise IdentifyError(f"--out {out_toml}: expected a .toml file")
        check_units(records, prob.values())
        # before the work: a fit that cannot be written is refused now, not after it ran
        if out_toml is not None:
            check_writable(Path(out_toml).parent, f"--out {out_toml}:")
        if plots:
            check_writable(out, "the plots' folder")
        if before_fit is not None and any(r.kind == "time" for r in records):
            before_fit()  # only time records run through the FMU
        result = Fit(prob, records).run()
        if prob.bias is not None and not any(r.kind == "freq" for r in records):
            result["warnings"].append(f"--bias {prob.bias:g} V: no frequency record takes it (ignored)")
    except (IdentifyError, SimulationRefused, OutputError) as exc:
        print(f"identify error: {exc}", file=sys.stderr)
        return 2
    try:  # each file atomically: an interrupted run leaves no half-written file
        if out_toml is not None:
            write_text(Path(out_toml), toml_text(result, prob, argv))
            result["out"] = str(out_toml)
        if plots:
            result["plots"] = plot(result, records, Path(out))
    except OSError as exc:  # the folder changed since the check (removed, filled up)
        print(f"identify error: cannot write the results: {exc}", file=sys.stderr)
        return 2
    if as_json:
        print(json.dumps(summary(result), allow_nan=False))
    else:
        print_table(result)
        for p in result.get("plots", []):
            print(f"plot: {p}")
        if out_toml is not None:
            print(f"parameters: {out_toml}")
    return 0
