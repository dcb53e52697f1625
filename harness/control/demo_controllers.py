"""The demo's controllers for one operating point: the paper's printed ones and those designed on the model.

:func:`design` linearizes the physics core at the operating point (the
paper's bias u0 = 2 kV, :data:`harness.common.U_BIAS`) and returns a factory
of the discrete controllers, by name (:data:`CONTROLLER_NAMES`), for a
reference speed ("slow" or "fast": the paper's performance gains differ);
:func:`controllers_for` adds the two-degree-of-freedom and scheduled ones
(:data:`FF_NAMES`, :data:`SCHEDULE_NAMES`). (``harness design``, a design
from any FMU at any voltage, is :mod:`harness.control.design`.)
"""
from __future__ import annotations

import control as ct

from tubular_dea import TABLE3

from ..analysis.linearize import linearize_co_simulation
from ..analysis.plants import paper_plant, plant_from_linearization
from ..common import U_BIAS, U_MAX, U_MIN
from ..fmus.core import core_model
from . import controllers as C
from . import feedforward, schedule

#: The demo's controllers (see harness.studies.experiments for what each is).
CONTROLLER_NAMES = ("PID eq40", "PID eq40 x perf", "Hinf eq44", "Hinf eq44 x perf", "Hinf FMU", "PI spec FMU")
#: Two-degree-of-freedom variants (issue 17): a feedforward from the FMU's own model plus eq 40 / Hinf FMU.
FF_NAMES = ("PID eq40 + FF", "Hinf FMU + FF")
#: Large strokes (issue 17): the PI tuned to the specification at 2 kV, and the one scheduled over voltages.
SCHEDULE_NAMES = ("PI spec 2 kV (fixed)", "PI spec scheduled")
ALL_CONTROLLERS = CONTROLLER_NAMES + FF_NAMES + SCHEDULE_NAMES


def controllers_for(make, speed, info, fmu_path, params=None, names=None, bias=U_BIAS):
    """{name: controller} for ``names`` (default: the six of CONTROLLER_NAMES). The FF_NAMES ones are built
    from the FMU at ``fmu_path`` (its static equilibria) and ``info``'s linearization, the SCHEDULE_NAMES
    ones from the FMU's shape model at several voltages, biased at ``bias`` (the run's initial voltage)."""
    names = list(names or CONTROLLER_NAMES)
    out = {k: v for k, v in make(speed).items() if k in names}
    if any(n in FF_NAMES for n in names):
        out.update({k: v for k, v in feedforward.for_design(fmu_path, info, params).items() if k in names})
    if any(n in SCHEDULE_NAMES for n in names):
        out.update(schedule.controllers(fmu_path, params, bias))
    return {n: out[n] for n in names}


def design(shape_model="cylinder", params=TABLE3, fmu=None):
    """Controllers for the operating point; returns (controllers dict factory, info dict).

    ``fmu``: linearize that FMU itself at the operating point (pulse responses through its
    co-simulation interface, as ``python -m harness design`` does: the demo's designs), else the
    physics core (the same to 1e-7).
    """
    if fmu is not None:
        lin, x0, _ = linearize_co_simulation(fmu, U_BIAS, shape_model=shape_model)
        x_op = float(x0[0])
    else:
        dm = core_model(shape_model, params)
        x_op = dm.equilibrium(U_BIAS)
        lin = dm.jacobian(x_op, U_BIAS)
    G_fmu = plant_from_linearization(lin)  # mm/V
    G_paper = paper_plant()
    _, K_red, g_opt, g_used = C.hinf_mixsyn(G_fmu)
    pi_spec = C.pid_for_spec(G_fmu)
    info = dict(x_op_m=x_op, linearization=lin.as_dict(), gamma_opt_fmu=g_opt, gamma_fmu=g_used,
                pi_spec=pi_spec.__dict__, G_fmu_dc_mm_per_V=float(ct.dcgain(G_fmu)),
                G_paper_dc_mm_per_V=float(ct.dcgain(G_paper)))

    def make(speed):
        kw = dict(bias=U_BIAS, u_min=U_MIN, u_max=U_MAX)
        specs = {
            "PID eq40": dict(pid=C.pid_eq40()),
            "PID eq40 x perf": dict(pid=C.pid_eq40(), gain=C.PID_GAIN[speed]),
            "Hinf eq44": dict(K=C.paper_Kr_eq44()),
            "Hinf eq44 x perf": dict(K=C.paper_Kr_eq44(), gain=C.HINF_GAIN[speed]),
            "Hinf FMU": dict(K=K_red),
            "PI spec FMU": dict(pid=pi_spec),
        }
        return {name: C.DiscreteController(name, **specs[name], **kw) for name in CONTROLLER_NAMES}

    return make, info
