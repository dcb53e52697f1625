"""Design from the FMU itself: linearize any FMU at any voltage, synthesize, report (issue 17, item 3).

``python -m harness design --fmu native|python|PATH --voltage V [--shape-model S]`` linearizes the
FMU's co-simulation interface at the static equilibrium for u = V (pulse responses with get/set
FMU state, :func:`harness.analysis.linearize.linearize_co_simulation`: it works for every FMU, model
exchange or not), builds the plant of eq 33 (mm/V), synthesizes the mixed-sensitivity H-infinity
controller with the weights of eqs 41-42 and its balanced second-order reduction
(:func:`harness.control.controllers.hinf_mixsyn`), and prints and writes (``out/design/*.json``) the
linearization, both controllers, the loop's gain and phase margins and section 4.2's small-gain
check.
"""
from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

import control as ct
import numpy as np
from fmpy.fmi1 import FMICallException

from ..analysis.linearize import linearize_co_simulation
from ..common import OUT, U_BIAS
from ..fmus.catalog import FMU_PATHS, NATIVE_SHAPES, fmu_for
from . import controllers as C


class DesignError(ValueError):
    """A design point the method cannot serve (no equilibrium, or a singular linearization)."""


def _fmu_path(fmu, shape_model):
    if fmu is None:  # native where it has the shape model, else the Python FMI 2.0
        return fmu_for(shape_model)
    if fmu == "native":
        if shape_model not in NATIVE_SHAPES:
            raise DesignError(f"the native FMU has no {shape_model!r} shape model: use --fmu python")
        return FMU_PATHS["native"]
    if fmu == "python":
        return FMU_PATHS["fmi2"]
    path = Path(fmu)
    if not path.is_file() or not zipfile.is_zipfile(path):
        raise DesignError(f"--fmu {fmu}: not an FMU file (give native, python or the path of an .fmu)")
    return path


def _poles(sys):
    """The poles as [real, imaginary] pairs (1/s), by real part: a complex pair stays a pair."""
    return [[float(p.real), float(p.imag)] for p in sorted(np.atleast_1d(sys.poles()), key=lambda p: (p.real, p.imag))]


def _tf(sys):
    t = ct.tf(sys)
    return {"num": [float(c) for c in np.atleast_1d(np.squeeze(t.num[0][0]))],
            "den": [float(c) for c in np.atleast_1d(np.squeeze(t.den[0][0]))]}


def _margins(L):
    gm, pm, _, wg, wp, _ = ct.stability_margins(L)
    return {"gain_margin": float(gm) if math.isfinite(gm) else None, "phase_margin_deg": float(pm),
            "phase_crossover_rad_s": float(wg) if math.isfinite(wg) else None,
            "gain_crossover_rad_s": float(wp)}


def design(fmu=None, voltage=U_BIAS, shape_model="cylinder"):
    """The design record for one FMU and operating point (see the module docstring)."""
    if not (math.isfinite(voltage) and voltage >= 0.0):
        raise DesignError(f"voltage must be finite and >= 0, got {voltage!r}")
    path = _fmu_path(fmu, shape_model)
    try:
        lin, x0, _ = linearize_co_simulation(path, voltage, shape_model=shape_model)
    except FMICallException as exc:
        raise DesignError(f"{path.name} has no static equilibrium at u = {voltage:g} V with the {shape_model} "
                          f"shape model (past pull-in, or outside its domain): {exc}") from None
    if not (lin.f1 < 0.0 and lin.f3 > 0.0 and lin.inv_rc > 0.0):
        raise DesignError(f"the linearization at u = {voltage:g} V is singular or unstable (f1 = {lin.f1:.4g} "
                          f"1/s^2, f3 = {lin.f3:.4g}): at or past pull-in no linear design holds")
    G = C.plant_from_linearization(lin)  # mm/V
    K, Kr, gamma_opt, gamma = C.hinf_mixsyn(G)
    sg = C.small_gain(Kr, G)
    closed = ct.feedback(Kr * G, 1)
    return {
        "fmu": path.name, "shape_model": shape_model, "voltage_V": float(voltage),
        "x_op_m": float(x0[0]), "linearization": {"f1": lin.f1, "f2": lin.f2, "f3": lin.f3, "inv_rc": lin.inv_rc},
        "plant_mm_per_V": _tf(G), "plant_dc_mm_per_V": float(ct.dcgain(G)),
        "hinf": {"gamma_opt": gamma_opt, "gamma_used": gamma, "order": int(K.nstates),
                 "poles": _poles(K)},
        "hinf_reduced": {**_tf(Kr), "poles": _poles(Kr)},
        "margins_reduced": _margins(Kr * G), "margins_full": _margins(K * G),
        "closed_loop_stable": bool(np.all(np.real(closed.poles()) < 0.0)),
        "small_gain": sg,
    }


def run(fmu=None, voltage=U_BIAS, shape_model="cylinder", as_json=False, out=OUT / "design"):
    try:
        rec = design(fmu, voltage, shape_model)
    except DesignError as exc:
        print(f"design error: {exc}")
        return 2
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"design_{shape_model}_{voltage:.0f}V.json"
    path.write_text(json.dumps(rec, indent=1))
    if as_json:
        print(json.dumps(rec))
        return 0
    lin, m = rec["linearization"], rec["margins_reduced"]
    print(f"{rec['fmu']}, {shape_model}, u = {voltage:g} V: x1 = {1e3 * rec['x_op_m']:.4f} mm")
    print(f"  f1 = {lin['f1']:.6g} 1/s^2, f2 = {lin['f2']:.6g} 1/s, f3 = {lin['f3']:.6g} m/(s^2 V), "
          f"1/RC = {lin['inv_rc']:.6g} 1/s; plant DC gain {rec['plant_dc_mm_per_V']:.4g} mm/V")
    print(f"  mixsyn: gamma_opt {rec['hinf']['gamma_opt']:.4g} (used {rec['hinf']['gamma_used']:.4g}), order "
          f"{rec['hinf']['order']} -> 2; reduced K = {rec['hinf_reduced']['num']} / {rec['hinf_reduced']['den']}")
    gm = "inf" if m["gain_margin"] is None else f"{m['gain_margin']:.3g}"
    print(f"  margins (reduced): gain {gm}, phase {m['phase_margin_deg']:.1f} deg at "
          f"{m['gain_crossover_rad_s']:.3g} rad/s; closed loop stable: {rec['closed_loop_stable']}")
    sg = rec["small_gain"]
    print(f"  small gain (section 4.2): ||K/(1+KG)||inf = {sg['M_inf']:.4g} against 1/||dG_b||inf = "
          f"{sg['bound']:.4g}: robustly stable {sg['robustly_stable']}")
    print(f"  written: {path}")
    return 0
