"""The FMU's whole linearization through model exchange: A, B over every state it has (issue 26).

The elastic model's eq 32 has three states (x1, v, phi: :mod:`harness.analysis.linearize`); with the
viscoelastic branches on, each adds two (A_n's a1, a3). Here the FMU's model-exchange derivatives
(fmpy, FMI 2.0 or 3.0) are differenced centrally over all its continuous states and u, with steps
h ~ eps^(1/3) times each state's nominal (the modelDescription's), at the static equilibrium
(``init_equilibrium``: the branches relaxed there). The states of branches that are off are held by the
FMU (zero rows and columns): they are dropped, so the plant has no modes at 0 that are no physics.
"""
from __future__ import annotations

import shutil
from ctypes import c_double

import control as ct
import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import FMU3Model

EPS3 = np.finfo(float).eps ** (1.0 / 3.0)  # ~6e-6: the central difference's optimal relative step


def linearize_state_space(fmu_path, u0, shape_model="cylinder", params=None):
    """(A, B, x0, names): d(derivatives)/d(states) and d/du at the equilibrium for u = u0, over the states
    that move (the branches that are on included), in the FMU's declared order. The FMU must offer model
    exchange (the native FMUs, or the Python FMI 3.0 one)."""
    md = read_model_description(str(fmu_path))
    if md.modelExchange is None:
        raise ValueError(f"{fmu_path}: no model exchange interface (use the native FMU or TubularDEA_fmi3.fmu)")
    d = extract(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    three = md.fmiVersion.startswith("3")
    fmu = (FMU3Model if three else FMU2Model)(guid=md.guid, unzipDirectory=d,
                                               modelIdentifier=md.modelExchange.modelIdentifier, instanceName="ss")
    set_real = fmu.setFloat64 if three else fmu.setReal
    names = [der.variable.derivative.name for der in md.derivatives]
    # a state's scale: its value, or where that is 0 (v at rest) 1e-2 of its unit
    floor = 1e-2
    n = len(names)
    try:
        fmu.instantiate()
        if not three:
            fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setString([vr["shape_model"]], [shape_model])
        for k, v in (params or {}).items():
            set_real([vr[k]], [float(v)])
        set_real([vr["u"]], [float(u0)])
        fmu.exitInitializationMode()
        if not three:
            fmu.enterContinuousTimeMode()
        else:
            fmu.enterContinuousTimeMode()
        x, der = (c_double * n)(), (c_double * n)()
        fmu.getContinuousStates(x, n)
        x0 = np.array(x[:])
        get_der = fmu.getContinuousStateDerivatives if three else fmu.getDerivatives

        def f(xs, u):
            set_real([vr["u"]], [u])
            x[:] = list(xs)
            fmu.setContinuousStates(x, n)
            get_der(der, n)
            return np.array(der[:])

        A = np.zeros((n, n))
        for j in range(n):
            h = EPS3 * max(abs(x0[j]), floor)
            xp, xm = x0.copy(), x0.copy()
            xp[j] += h
            xm[j] -= h
            A[:, j] = (f(xp, u0) - f(xm, u0)) / (2.0 * h)
        hu = EPS3 * max(abs(u0), 100.0)
        B = (f(x0, u0 + hu) - f(x0, u0 - hu)) / (2.0 * hu)
        f(x0, u0)
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(d, ignore_errors=True)
    keep = [j for j in range(n) if np.any(A[:, j] != 0.0) or np.any(A[j, :] != 0.0) or B[j] != 0.0]
    return A[np.ix_(keep, keep)], B[keep].reshape(-1, 1), x0[keep], [names[j] for j in keep]


def plant_mm_per_V(A, B, names):
    """x1 (mm) per u (V) of the linearization: a python-control StateSpace."""
    C = np.zeros((1, len(names)))
    C[0, names.index("x1")] = 1e3
    return ct.ss(A, B, C, [[0.0]], inputs=["u"], outputs=["x1"], states=list(names))
