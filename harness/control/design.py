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

from tubular_dea.viscoelastic import material as named_material
from tubular_dea.viscoelastic import material_parameters

from ..analysis.linearize import linearize_co_simulation
from ..analysis.plants import plant_from_linearization, plant_mm_per_V
from ..analysis.state_space import linearize_state_space
from ..common import OUT, U_BIAS
from ..fmus.catalog import FMU_PATHS, NATIVE_SHAPES, fmu_for, model_exchange_twin
from ..fmus.parameters import check_parameters, read_parameter_file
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


def needs_state_space(params):
    """Whether eq 32's three entries cannot represent the plant: viscoelastic branches on (more states),
    the charge circuit (its phi row couples to x1 and v), or the ideal one (no phi state: the co-simulation
    pulses of eq 32 have no RC pole to measure)."""
    return (params.get("electrical_model") in ("charge", "ideal")
            or any(params.get(f"visco_G{n}", 0.0) > 0.0 for n in (1, 2, 3)))


def _state_space_plant(path, voltage, shape_model, params):
    """The plant over every state (the branches' too, the charge circuit's couplings) from the FMU's model
    exchange (a native FMU, or the Python FMI 3.0 one beside a Python FMI 2.0), with eq 32's entries where
    they still have a meaning: f1 at high frequency (the branches frozen: the v row's x1 entry), the relaxed
    f1 of the DC gain, and the phi row's couplings to x1 (V/(s m)) and v (V/m: the charge circuit's
    motional current). With the ideal circuit phi is no state: f3 is then the v row's u entry."""
    md_path = model_exchange_twin(path)
    try:
        A, B, x0, names = linearize_state_space(md_path, voltage, shape_model, params)
    except FMICallException as exc:
        raise DesignError(f"{md_path.name} has no static equilibrium at u = {voltage:g} V with the {shape_model} "
                          f"shape model (past pull-in, or outside its domain): {exc}") from None
    G = plant_mm_per_V(A, B, names)
    iv, ix = names.index("v"), names.index("x1")
    lin = {"states": names, "electrical_model": params.get("electrical_model", "rc"),
           "f1_high_frequency": float(A[iv, ix]), "f2": float(A[iv, iv])}
    if "phi" in names:
        ip = names.index("phi")
        # DC: phi/u = B_phi/(-A_phi,phi) (1 without leakage), x1/u = f3 (phi/u)/(-f1_relaxed)
        lin.update(f3=float(A[iv, ip]), inv_rc=float(-A[ip, ip]), phi_x1=float(A[ip, ix]), phi_v=float(A[ip, iv]),
                   f1_relaxed=float(-A[iv, ip] * B[ip, 0] / (-A[ip, ip]) / (ct.dcgain(G) * 1e-3)))
    else:
        lin.update(f3=float(B[iv, 0]), inv_rc=None, f1_relaxed=float(-B[iv, 0] / (ct.dcgain(G) * 1e-3)))
    return G, x0, lin, md_path


#: The electrostatic force is quadratic in the voltage: at 0 V its slope f3 = dF_el/du/m is 0.
_NO_AUTHORITY = ("no control authority at u = {voltage:g} V: f3 = {f3:.3g} m/(s^2 V), the electrostatic force "
                 "being quadratic in the voltage (its slope vanishes at 0 V), so the input does not move the plant "
                 "to first order and no linear design exists; bias the tube (e.g. --voltage 2000)")


def design(fmu=None, voltage=U_BIAS, shape_model="cylinder", params=None):
    """The design record for one FMU and operating point (see the module docstring). ``params``: FMU start
    values (a material's: viscoelastic branches on, or ``electrical_model = "charge"``, make the plant of
    every state, by model exchange)."""
    if not (math.isfinite(voltage) and voltage >= 0.0):
        raise DesignError(f"voltage must be finite and >= 0, got {voltage!r}")
    if voltage == 0.0:  # f3 is proportional to the voltage (F_el ~ u^2): exactly 0 here, for every circuit
        raise DesignError(_NO_AUTHORITY.format(voltage=voltage, f3=0.0))
    path = _fmu_path(fmu, shape_model)
    params = dict(params or {})
    if needs_state_space(params):
        G, x0, linearization, path = _state_space_plant(path, voltage, shape_model, params)
        if linearization["f3"] == 0.0:
            raise DesignError(_NO_AUTHORITY.format(voltage=voltage, f3=linearization["f3"]))
        if not (linearization["f1_relaxed"] < 0.0 and linearization["f3"] > 0.0):
            raise DesignError(f"the linearization at u = {voltage:g} V is singular or unstable: at or past pull-in "
                              "no linear design holds")
    else:
        try:
            lin, x0, _ = linearize_co_simulation(path, voltage, shape_model=shape_model, params=params or None)
        except FMICallException as exc:
            raise DesignError(f"{path.name} has no static equilibrium at u = {voltage:g} V with the {shape_model} "
                              f"shape model (past pull-in, or outside its domain): {exc}") from None
        if lin.f3 == 0.0:
            raise DesignError(_NO_AUTHORITY.format(voltage=voltage, f3=lin.f3))
        if not (lin.f1 < 0.0 and lin.f3 > 0.0 and lin.inv_rc > 0.0):
            raise DesignError(f"the linearization at u = {voltage:g} V is singular or unstable (f1 = {lin.f1:.4g} "
                              f"1/s^2, f3 = {lin.f3:.4g}): at or past pull-in no linear design holds")
        G = plant_from_linearization(lin)  # mm/V
        linearization = {"f1": lin.f1, "f2": lin.f2, "f3": lin.f3, "inv_rc": lin.inv_rc}
    K, Kr, gamma_opt, gamma = C.hinf_mixsyn(G)
    sg = C.small_gain(Kr, G)
    closed = ct.feedback(Kr * G, 1)
    return {
        "fmu": path.name, "shape_model": shape_model, "voltage_V": float(voltage), "parameters": params,
        "x_op_m": float(x0[0]), "linearization": linearization,
        "plant_mm_per_V": _tf(G), "plant_dc_mm_per_V": float(ct.dcgain(G)), "plant_poles": _poles(G),
        "hinf": {"gamma_opt": gamma_opt, "gamma_used": gamma, "order": int(K.nstates),
                 "poles": _poles(K)},
        "hinf_reduced": {**_tf(Kr), "poles": _poles(Kr)},
        "margins_reduced": _margins(Kr * G), "margins_full": _margins(K * G),
        "closed_loop_stable": bool(np.all(np.real(closed.poles()) < 0.0)),
        "small_gain": sg,
    }


def parse_assignments(items):
    """``NAME=VALUE`` strings (``--param``) as start values: checked against the FMU's parameters as a
    parameter file's are (a number, ``inf``/``none`` for R_leak's no leakage, or a String's item)."""
    table = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ValueError(f"--param {item!r}: expected NAME=VALUE")
        value = value.strip()
        if value.lower() == "none":
            value = math.inf
        else:
            try:
                value = float(value)
            except ValueError:
                pass
        table[name.strip()] = value
    return check_parameters(table, "--param")


def run(fmu=None, voltage=U_BIAS, shape_model=None, as_json=False, out=OUT / "design", material=None,
        params_file=None, electrical_model=None, assignments=()):
    """The command. ``params_file``: a parameter file's start values (harness identify --out; its
    shape_model unless one is given); ``material``: a preset's, over them; ``assignments``: ``NAME=VALUE``
    start values over both (``--param``); ``electrical_model``: rc (eq 31), ideal or charge."""
    params = {}
    try:
        if params_file is not None:
            params = read_parameter_file(params_file)
        if material is not None:
            params.update(material_parameters(named_material(material)))
        params.update(parse_assignments(assignments))
    except ValueError as exc:
        print(f"design error: {exc}")
        return 2
    if electrical_model is not None:
        params["electrical_model"] = electrical_model
    circuit = params.get("electrical_model", "rc")
    given = [k for k in ("R_series", "R_leak") if k in params]
    if given and circuit != "charge":
        print(f"design error: {', '.join(given)} {'is' if len(given) == 1 else 'are'} the charge circuit's: "
              f"give --electrical-model charge (here {circuit!r}, which has no {given[0]})")
        return 2
    shape_model = shape_model or params.pop("shape_model", None) or "cylinder"
    params.pop("shape_model", None)
    # the real start values and the electrical model (the other Strings and Booleans are not the design's)
    params = {k: v for k, v in params.items() if isinstance(v, float) or k == "electrical_model"}
    try:
        rec = design(fmu, voltage, shape_model, params)
    except DesignError as exc:
        print(f"design error: {exc}")
        return 2
    out.mkdir(parents=True, exist_ok=True)
    resistances = "".join(f"_{k}={params[k]:g}" for k in ("R_series", "R_leak") if k in params)
    path = out / (f"design_{shape_model}_{voltage:.0f}V{'_' + material if material else ''}"
                  f"{'' if circuit == 'rc' else '_' + circuit}{resistances}.json")
    path.write_text(json.dumps(rec, indent=1))
    if as_json:
        print(json.dumps(rec))
        return 0
    lin, m = rec["linearization"], rec["margins_reduced"]
    print(f"{rec['fmu']}, {shape_model}{', ' + material if material else ''}, {circuit} circuit, u = {voltage:g} V: x1 = "
          f"{1e3 * rec['x_op_m']:.4f} mm")
    if "states" in lin:
        print(f"  {len(lin['states'])} states ({', '.join(lin['states'])}); f1 = {lin['f1_high_frequency']:.6g} 1/s^2 "
              f"with the branches frozen, {lin['f1_relaxed']:.6g} relaxed (the DC gain's), f2 = {lin['f2']:.6g} 1/s, "
              f"f3 = {lin['f3']:.6g} m/(s^2 V); plant DC gain {rec['plant_dc_mm_per_V']:.4g} mm/V")
        if lin.get("inv_rc") is not None:
            print(f"  phi row: 1/RC = {lin['inv_rc']:.6g} 1/s, d(dphi/dt)/dx1 = {lin['phi_x1']:.6g} V/(s m), "
                  f"d(dphi/dt)/dv = {lin['phi_v']:.6g} V/m (the charge circuit's motional current)")
    else:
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
