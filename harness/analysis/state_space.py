"""The FMU's whole linearization through model exchange: A, B over every state it has (issues 26, 28).

The elastic model's eq 32 has three states (x1, v, phi: :mod:`harness.analysis.linearize`); with the
viscoelastic branches on, each adds two (A_n's a1, a3); with the charge circuit (``electrical_model =
"charge"``) the phi row couples to x1 and v (the motional current), which eq 32 has no entry for. Here
the FMU's model-exchange derivatives (fmpy, FMI 2.0 or 3.0) are differenced centrally over all its
continuous states and u, with steps h ~ eps^(1/3) times each state's scale, at the static equilibrium
(``init_equilibrium``: the branches relaxed there). Any parameter can be set (Reals, the structural
Strings such as ``electrical_model``, Booleans). Outputs (``C_mem`` for a capacitance observer) are
differenced along, as rows over the same states. The states of branches that are off are held by the
FMU (zero rows): they are dropped, so the plant has no modes at 0 that are no physics.
"""
from __future__ import annotations

import shutil
from ctypes import c_double
from dataclasses import dataclass

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import FMU3Model

EPS3 = np.finfo(float).eps ** (1.0 / 3.0)  # ~6e-6: the central difference's optimal relative step


@dataclass
class StateSpaceLinearization:
    """d(derivatives, outputs)/d(states, u) at an equilibrium, over the states that move.

    A, B : (n, n), (n, len(inputs)); Cy, Dy : (len(outputs), n), (len(outputs), len(inputs)); x0 : the
    states there; y0 : the outputs there; names : the states, in the FMU's declared order; u0 : the input
    there (F_ext is 0).
    """

    A: np.ndarray
    B: np.ndarray
    Cy: np.ndarray
    Dy: np.ndarray
    x0: np.ndarray
    y0: np.ndarray
    names: list
    outputs: tuple
    u0: float


def _set_parameter(fmu, var, value, three):
    vr = [var.valueReference]
    if var.type in ("Real", "Float64"):
        (fmu.setFloat64 if three else fmu.setReal)(vr, [float(value)])
    elif var.type == "String":
        fmu.setString(vr, [str(value)])
    elif var.type == "Boolean":
        fmu.setBoolean(vr, [bool(value)])
    else:
        (fmu.setInt32 if three else fmu.setInteger)(vr, [int(value)])


def linearize_model_exchange_full(fmu_path, u0, shape_model="cylinder", params=None, outputs=(), inputs=("u",)):
    """The :class:`StateSpaceLinearization` at the equilibrium for u = u0 (F_ext = 0). The FMU must offer
    model exchange (the native FMUs, or the Python FMI 3.0 one). ``params``: start values by name (any
    type); ``outputs``: Real outputs to difference too (KeyError for a name the FMU does not have);
    ``inputs``: B's and Dy's columns (u, and F_ext for a disturbance)."""
    md = read_model_description(str(fmu_path))
    if md.modelExchange is None:
        raise ValueError(f"{fmu_path}: no model exchange interface (use the native FMU or TubularDEA_fmi3.fmu)")
    variables = {v.name: v for v in md.modelVariables}
    missing = [o for o in outputs if o not in variables]
    if missing:
        raise KeyError(f"{fmu_path}: no output {', '.join(missing)} (an older build?)")
    d = extract(str(fmu_path))
    three = md.fmiVersion.startswith("3")
    fmu = (FMU3Model if three else FMU2Model)(guid=md.guid, unzipDirectory=d,
                                               modelIdentifier=md.modelExchange.modelIdentifier, instanceName="ss")
    set_real = fmu.setFloat64 if three else fmu.setReal
    get_real = fmu.getFloat64 if three else fmu.getReal
    vr_u = variables["u"].valueReference
    vr_in = [variables[i].valueReference for i in inputs]
    vr_y = [variables[o].valueReference for o in outputs]
    names = [der.variable.derivative.name for der in md.derivatives]
    floor = 1e-2  # a state's scale: its value, or where that is 0 (v at rest) 1e-2 of its unit
    n = len(names)
    try:
        fmu.instantiate()
        if not three:
            fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        _set_parameter(fmu, variables["shape_model"], shape_model, three)
        for k, v in (params or {}).items():
            _set_parameter(fmu, variables[k], v, three)
        set_real([vr_u], [float(u0)])
        fmu.exitInitializationMode()
        fmu.enterContinuousTimeMode()
        x, der = (c_double * n)(), (c_double * n)()
        fmu.getContinuousStates(x, n)
        x0 = np.array(x[:])
        get_der = fmu.getContinuousStateDerivatives if three else fmu.getDerivatives

        def f(xs, w):
            set_real(vr_in, list(w))
            x[:] = list(xs)
            fmu.setContinuousStates(x, n)
            get_der(der, n)
            y = list(get_real(vr_y)) if vr_y else []
            return np.array(der[:] + y)

        w0 = np.array([float(u0) if i == "u" else 0.0 for i in inputs])
        J = np.zeros((n + len(outputs), n))
        for j in range(n):
            h = EPS3 * max(abs(x0[j]), floor)
            xp, xm = x0.copy(), x0.copy()
            xp[j] += h
            xm[j] -= h
            J[:, j] = (f(xp, w0) - f(xm, w0)) / (2.0 * h)
        Ju = np.zeros((n + len(outputs), len(inputs)))
        for j, name in enumerate(inputs):  # u in V (100 V floor), a force in N (1e-2 N floor)
            h = EPS3 * max(abs(w0[j]), 100.0 if name == "u" else floor)
            wp, wm = w0.copy(), w0.copy()
            wp[j] += h
            wm[j] -= h
            Ju[:, j] = (f(x0, wp) - f(x0, wm)) / (2.0 * h)
        y0 = f(x0, w0)[n:]
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(d, ignore_errors=True)
    A, B = J[:n], Ju[:n]
    # a state whose rate is identically 0 (a branch that is off, phi with the ideal circuit) stays where it is:
    # dropped whatever its column says (the exact shape's solves leave ~1e-10 there, differencing noise)
    keep = [j for j in range(n) if np.any(A[j, :] != 0.0) or np.any(B[j] != 0.0)]
    return StateSpaceLinearization(
        A=A[np.ix_(keep, keep)], B=B[keep], Cy=J[n:][:, keep], Dy=Ju[n:],
        x0=x0[keep], y0=np.asarray(y0), names=[names[j] for j in keep], outputs=tuple(outputs), u0=float(u0))


def linearize_state_space(fmu_path, u0, shape_model="cylinder", params=None):
    """(A, B, x0, names): d(derivatives)/d(states) and d/du at the equilibrium for u = u0, over the states
    that move (the branches that are on included), in the FMU's declared order
    (:func:`linearize_model_exchange_full` without outputs)."""
    lin = linearize_model_exchange_full(fmu_path, u0, shape_model, params)
    return lin.A, lin.B, lin.x0, lin.names
