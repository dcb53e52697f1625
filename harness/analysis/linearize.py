"""Linearize the FMU around a static operating point, two independent ways (issue 5).

* Model exchange (FMI 3.0, fmpy's FMU3Model): set the states and inputs,
  read the derivatives; central differences with steps near the optimum
  for a smooth function, h ~ (eps)^(1/3) times the variable's scale.
* Co-simulation (FMI 2.0) with getFMUstate/setFMUstate: only inputs can be
  set, so the states are moved by short input pulses (F_ext for x1 and v,
  u for phi) from the saved equilibrium, and the derivatives at the reached
  states are measured by stepping a short h from a restored state
  (Richardson extrapolation over h and h/2). Symmetric (+/-) pulses cancel
  the quadratic terms; f1, f2 follow from two pulse lengths, f3 and 1/RC
  from a voltage pulse.

Both give A, B, C, D of eq 32 (python-control StateSpace) and f1, f2, f3,
1/RC, compared with the analytic values of eq 34 derived correctly
(:func:`tubular_dea.analytic_linearization`) and the paper's printed ones.
"""
from __future__ import annotations

import dataclasses
import json
import shutil
from ctypes import c_double
from pathlib import Path

import control as ct
import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Model

from tubular_dea import TABLE3, DynamicModel, Linearization, analytic_linearization
from tubular_dea.dynamics import PAPER, paper_eq37

from ..common import OUT, U_BIAS
from ..fmus.catalog import FMU_PATHS, NATIVE_SHAPES, ensure_fmus
from ..fmus.core import core_model
from ..fmus.runner import CoSimFMU
from .state_space import linearize_model_exchange_full

U0 = U_BIAS


def _state_space(lin: Linearization):
    return ct.ss(*lin.state_space(), inputs=["u"], outputs=["x1"], states=["x1", "v", "phi"])


def _set_choice(fmu, md, name, item):
    """Set shape_model / electrical_model by item name (a String in every FMU)."""
    fmu.setString([next(v.valueReference for v in md.modelVariables if v.name == name)], [item])


def linearize_model_exchange(fmu3_path, u0=U0, F_ext=0.0, shape_model="cylinder", params=None):
    """f1, f2, f3, 1/RC by central differences of the FMI 3.0 model-exchange derivatives."""
    md = read_model_description(str(fmu3_path))
    d = extract(str(fmu3_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU3Model(guid=md.guid, unzipDirectory=d, modelIdentifier=md.modelExchange.modelIdentifier,
                    instanceName="lin")
    try:
        fmu.instantiate()
        fmu.enterInitializationMode()
        _set_choice(fmu, md, "shape_model", shape_model)
        for k, v in (params or {}).items():
            fmu.setFloat64([vr[k]], [float(v)])
        fmu.setFloat64([vr["u"], vr["F_ext"]], [u0, F_ext])
        fmu.exitInitializationMode()
        fmu.enterContinuousTimeMode()
        x0 = np.array(fmu.getFloat64([vr["x1"], vr["v"], vr["phi"]]))
        nx = len(md.derivatives)  # x1, v, phi, then the viscoelastic branches' states (held here)
        states, der = (c_double * nx)(), (c_double * nx)()
        fmu.getContinuousStates(states, nx)
        rest = list(states[3:])

        def deriv(x, u):
            fmu.setFloat64([vr["u"]], [u])
            states[:] = list(x) + rest
            fmu.setContinuousStates(states, nx)
            fmu.getContinuousStateDerivatives(der, nx)
            return np.array(der[:3])

        eps3 = np.finfo(float).eps ** (1.0 / 3.0)  # ~6e-6
        scales = np.array([x0[0], 0.01, max(abs(x0[2]), 100.0)])
        A = np.zeros((3, 3))
        for j in range(3):
            h = eps3 * scales[j]
            xp, xm = x0.copy(), x0.copy()
            xp[j] += h
            xm[j] -= h
            A[:, j] = (deriv(xp, u0) - deriv(xm, u0)) / (2 * h)
        hu = eps3 * max(abs(u0), 100.0)
        B = ((deriv(x0, u0 + hu) - deriv(x0, u0 - hu)) / (2 * hu)).reshape(3, 1)
        deriv(x0, u0)
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(d, ignore_errors=True)
    lin = Linearization(f1=A[1, 0], f2=A[1, 1], f3=A[1, 2], inv_rc=-A[2, 2])
    return lin, x0, ct.ss(A, B, [[1.0, 0.0, 0.0]], [[0.0]])


def linearize_co_simulation(fmu2_path, u0=U0, shape_model="cylinder", params=None,
                            dF=1e-4, pulse=2e-3, du=5.0, h=2e-5):
    """f1, f2, f3, 1/RC from pulse responses of the FMI 2.0 co-simulation FMU (get/set FMU state)."""
    with CoSimFMU(fmu2_path, {"shape_model": shape_model, "cs_tolerance": 1e-12, **(params or {})},
                  {"u": u0}) as f:
        s0 = f.get_state()
        x0 = np.array(f.get("x1", "v", "phi"))

        def pulse_to(F=0.0, u=u0, T=pulse):
            f.set_state(s0)
            f.set(F_ext=F, u=u)
            f.step(T)
            f.set(F_ext=0.0, u=u0)
            return f.get_state(), np.array(f.get("x1", "v", "phi"))

        def rate(saved):
            """d(x1, v, phi)/dt at a saved state, inputs u0 and F_ext = 0 (Richardson on h)."""
            out = []
            for hh in (h, h / 2):
                f.set_state(saved)
                y0 = np.array(f.get("x1", "v", "phi"))
                f.step(hh)
                out.append((np.array(f.get("x1", "v", "phi")) - y0) / hh)
            return 2 * out[1] - out[0]

        # f1, f2: symmetric force pulses of two lengths; a = f1 dx + f2 v.
        rows, rhs = [], []
        for T in (pulse, 2 * pulse):
            sp, yp = pulse_to(F=dF, T=T)
            sm, ym = pulse_to(F=-dF, T=T)
            ap, am = rate(sp)[1], rate(sm)[1]
            rows.append([yp[0] - ym[0], yp[1] - ym[1]])
            rhs.append(ap - am)
        f1, f2 = np.linalg.solve(np.array(rows), np.array(rhs))
        # f3 and 1/RC: symmetric voltage pulses; a = f1 dx + f2 v + f3 dphi, dphi/dt = -(phi - u0)/RC.
        sp, yp = pulse_to(u=u0 + du)
        sm, ym = pulse_to(u=u0 - du)
        rp, rm = rate(sp), rate(sm)
        dx, dv, dphi = yp - ym
        f3 = (rp[1] - rm[1] - f1 * dx - f2 * dv) / dphi
        inv_rc = -(rp[2] - rm[2]) / dphi
        f.set_state(s0)
    lin = Linearization(f1=float(f1), f2=float(f2), f3=float(f3), inv_rc=float(inv_rc))
    return lin, x0, _state_space(lin)


def linearize(fmu2_path, fmu3_path, u0=U0, shape_model="cylinder", params=TABLE3):
    """Both routes plus the analytic values: a JSON-ready dict."""
    dm = DynamicModel(params, shape_model)
    x_op = dm.equilibrium(u0)
    analytic = analytic_linearization(params, x_op / params.L, u0)  # eq 34 (cylinder)
    model_spring = dm.jacobian(x_op, u0)  # the shape model's own gradient (exact: implicit derivative)
    me, x_me, _ = linearize_model_exchange(fmu3_path, u0, shape_model=shape_model)
    cs, x_cs, _ = linearize_co_simulation(fmu2_path, u0, shape_model=shape_model)
    lam_p, phi_p = PAPER["operating_point"]["lambda1"], PAPER["operating_point"]["phi_V"]
    paper_point = analytic_linearization(params, lam_p, phi_p)
    return {
        "operating_point": {"u_V": u0, "phi_V": u0, "load_kg": params.m, "x1_m": x_op,
                            "stretch": x_op / params.L, "shape_model": shape_model},
        "analytic": analytic.as_dict(),
        "shape_model_gradient": model_spring.as_dict(),
        "model_exchange": me.as_dict(),
        "co_simulation": cs.as_dict(),
        "paper": {
            "printed_analytic_eq35_37": PAPER["analytic"],
            "fitted_eq38_39": PAPER["fitted"],
            "at_papers_operating_point": {
                "lambda1": lam_p, "phi_V": phi_p, "derived_eq34": paper_point.as_dict(),
                "eq37_as_printed": paper_eq37(params, lam_p, phi_p),
            },
            "interpretation": (
                "eq 35 and 37 carry an extra factor 2 pi H mu and eq 35 a sign error; the derived values "
                "are SI (f1 1/s^2, f3 m/(s^2 V)). The fit of eqs 38-39 reads in mm: its f3 (mm/(s^2 V)) "
                "compares with 1000 x the SI f3."
            ),
        },
    }


def linearize_circuit(fmu3_path, u0=U0, shape_model="cylinder", electrical_model="charge", params=None):
    """The whole linearization of a circuit eq 32 cannot represent (the charge circuit: its phi row couples
    to x1 and v; ideal: no phi state), two ways: the FMU's model exchange over every state, and the physics
    core's :meth:`tubular_dea.DynamicModel.linearize` at the FMU's equilibrium. ``params``: Real start
    values (R_series, R_leak, ...) over Table 3's."""
    floats = {k: float(v) for k, v in (params or {}).items()}
    me = linearize_model_exchange_full(fmu3_path, u0, shape_model, {**floats, "electrical_model": electrical_model})
    dm = core_model(shape_model, dataclasses.replace(TABLE3, **floats), electrical_model)
    states = [float(v) for v in me.x0[: len(dm.state_names)]]
    A_core, B_core = dm.linearize(states, u0)
    keep = [dm.state_names.index(n) for n in me.names]
    A_core, B_core = A_core[np.ix_(keep, keep)], B_core[keep, :1]
    scale = np.maximum(np.abs(A_core), 1e-12 * np.max(np.abs(A_core)))
    G = ct.ss(me.A, me.B, np.eye(1, len(me.names), me.names.index("x1")) * 1e3, [[0.0]])
    return {
        "operating_point": {"u_V": u0, "x1_m": float(me.x0[me.names.index("x1")]), "shape_model": shape_model,
                            "electrical_model": electrical_model,
                            "core_equilibrium_x1_m": dm.equilibrium(dm.steady_voltage(u0)), "parameters": floats},
        "states": me.names, "A_model_exchange": me.A.tolist(), "B_model_exchange": me.B.tolist(),
        "A_core": A_core.tolist(), "B_core": B_core.tolist(),
        "max_relative_difference_A": float(np.max(np.abs(me.A - A_core) / scale)),
        "max_relative_difference_B": float(np.max(np.abs(me.B - B_core) / np.maximum(np.abs(B_core), 1e-300))),
        "plant_dc_mm_per_V": float(ct.dcgain(G)),
        "plant_poles": sorted([[float(p.real), float(p.imag)] for p in np.atleast_1d(G.poles())]),
    }


def report_circuit(result):
    op = result["operating_point"]
    lines = [f"operating point: u = {op['u_V']:.0f} V, x1 = {op['x1_m'] * 1e3:.4f} mm (core: "
             f"{op['core_equilibrium_x1_m'] * 1e3:.4f} mm), shape model {op['shape_model']}, "
             f"{op['electrical_model']} circuit {op['parameters'] or ''}",
             f"states {', '.join(result['states'])}; A (model exchange), row by row, and the core's:"]
    for ra, rc in zip(result["A_model_exchange"], result["A_core"]):
        lines.append("  " + " ".join(f"{v:14.7g}" for v in ra) + "   |" + " ".join(f"{v:14.7g}" for v in rc))
    lines.append("B: " + " ".join(f"{b[0]:.7g}" for b in result["B_model_exchange"]) + "   | core: "
                 + " ".join(f"{b[0]:.7g}" for b in result["B_core"]))
    lines.append(f"largest relative difference: A {result['max_relative_difference_A']:.2e}, "
                 f"B {result['max_relative_difference_B']:.2e}; plant DC gain {result['plant_dc_mm_per_V']:.5g} "
                 f"mm/V, poles {', '.join(f'{p[0]:.5g}{p[1]:+.5g}j' for p in result['plant_poles'])} 1/s")
    return "\n".join(lines)


def export(lin: Linearization, path, operating_point=None):
    """Write the linear model to JSON; :func:`load` returns python-control objects."""
    A, B, C, D = lin.state_space()
    data = {"f": lin.as_dict(), "A": A.tolist(), "B": B.tolist(), "C": C.tolist(), "D": D.tolist(),
            "units": {"state": ["m", "m/s", "V"], "input": "V", "output": "m"},
            "transfer_function_eq33": dict(zip(("num", "den"), lin.transfer_function())),
            "operating_point": operating_point or {}}
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(data, indent=1))
    return path


def load(path):
    """(StateSpace, TransferFunction, Linearization) from a file written by :func:`export`."""
    data = json.loads(Path(path).read_text())
    lin = Linearization(**data["f"])
    ss = ct.ss(np.array(data["A"]), np.array(data["B"]), np.array(data["C"]), np.array(data["D"]))
    tf = ct.tf(*data["transfer_function_eq33"].values())
    return ss, tf, lin


def report(result):
    a, me, cs = result["analytic"], result["model_exchange"], result["co_simulation"]
    op = result["operating_point"]
    lines = [f"operating point: u = phi = {op['u_V']:.0f} V, x1 = {op['x1_m'] * 1e3:.4f} mm "
             f"(stretch {op['stretch']:.5f}), shape model {op['shape_model']}",
             f"{'':8s} {'analytic eq34':>15s} {'model exch.':>15s} {'co-sim':>15s} {'ME/analytic-1':>14s}"]
    for k in ("f1", "f2", "f3", "inv_rc"):
        lines.append(f"{k:8s} {a[k]:15.8g} {me[k]:15.8g} {cs[k]:15.8g} {me[k] / a[k] - 1:14.2e}")
    p = result["paper"]
    pp = p["at_papers_operating_point"]
    lines += [
        f"paper, printed (eq 35-37): f1 = {p['printed_analytic_eq35_37']['f1']}, f3 = {p['printed_analytic_eq35_37']['f3']}",
        f"paper, fitted (eq 38-39):  f1 = {p['fitted_eq38_39']['f1']}, f2 = {p['fitted_eq38_39']['f2']}, "
        f"f3 = {p['fitted_eq38_39']['f3']} (mm), 1/RC = {p['fitted_eq38_39']['inv_rc']}",
        f"at the paper's point (lambda1 = {pp['lambda1']}, {pp['phi_V']:.0f} V): derived f1 = "
        f"{pp['derived_eq34']['f1']:.1f} 1/s^2, f3 = {pp['derived_eq34']['f3']:.4e} m/(s^2 V); "
        f"eq 37 as printed = {pp['eq37_as_printed']:.4f}",
        p["interpretation"],
    ]
    return "\n".join(lines)


def run(as_json=False, shape_model="cylinder", out=OUT / "linearization", fmu=None, electrical_model="rc",
        params=None):
    """fmu: "native" (the native FMI 3.0 ME and FMI 2.0 CS; the default where they have the shape model) or
    "python" (the pythonfmu3 ME and pythonfmu CS). ``electrical_model`` other than rc: the whole
    linearization (:func:`linearize_circuit`), written to ``linear_model_<shape>_<circuit>.json``."""
    ensure_fmus(quiet=as_json)
    fmu = fmu or ("native" if shape_model in NATIVE_SHAPES else "python")
    if fmu == "native":
        fmu2, fmu3 = FMU_PATHS["native"], FMU_PATHS["native_fmi3"]
    else:
        fmu2, fmu3 = FMU_PATHS["fmi2"], FMU_PATHS["fmi3"]
    if electrical_model != "rc":
        result = linearize_circuit(fmu3, shape_model=shape_model, electrical_model=electrical_model, params=params)
        result["fmus"] = {"model_exchange": fmu3.name}
        path = out / f"linear_model_{shape_model}_{electrical_model}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(result, indent=1))
        print(json.dumps(result) if as_json else f"FMU: model exchange {fmu3.name}\n{report_circuit(result)}\n"
              f"linear model written to {path}")
        return result
    result = linearize(fmu2, fmu3, shape_model=shape_model)
    result["fmus"] = {"model_exchange": fmu3.name, "co_simulation": fmu2.name}
    export(Linearization(**result["model_exchange"]), out / f"linear_model_{shape_model}.json",
           result["operating_point"])
    if as_json:
        print(json.dumps(result))
    else:
        print(f"FMUs: model exchange {fmu3.name}, co-simulation {fmu2.name}")
        print(report(result))
        print(f"linear model written to {out / f'linear_model_{shape_model}.json'}")
    return result
