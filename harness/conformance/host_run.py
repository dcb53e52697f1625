"""One run of one FMU in one host, in this process: the child that :mod:`harness.conformance.hosts` starts afresh
for every run (``python -m harness.conformance.host_run HOST FMU``, prints ``{"x1": ...}``).

It imports only what a run needs (fmpy, or the host's own package), so that the hundreds of fresh
processes of ``harness hosts`` start fast.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

from ..constants import U_BIAS

STOP, STEP, STEP_AT = 0.2, 1e-3, 0.01
#: host -> (FMI version, interface, scenario, agreement tolerance in m)
HOSTS = {"fmpy FMI 2 CS": (2, "cs", "step", 1e-12), "fmpy FMI 2 ME": (2, "me", "step", 1e-7),
         "fmpy FMI 3 CS": (3, "cs", "step", 1e-12), "fmpy FMI 3 ME": (3, "me", "step", 1e-7),
         "libcosim FMI 2": (2, "libcosim", "hold", 1e-12),
         "ecos FMI 2": (2, "ecos", "hold", 1e-12), "ecos FMI 3": (3, "ecos", "hold", 1e-12)}
#: The structural parameter every run sets: not the default (the surrogate), so that it must reach the FMU.
SHAPE = "cylinder"


def one_run_here(host, fmu):
    """One run (in its own process): print {"x1": ...} and return normally."""
    version, interface, _, _ = HOSTS[host]
    if interface == "libcosim":  # lazy: libcosimpy and ecospy are optional (the test extra) and load native libraries
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave

        log_output_level(CosimLogLevel.ERROR)
        ex = CosimExecution.from_step_size(step_size=round(STEP * 1e9))
        idx = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(fmu), instance_name="dea"))
        vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
        obs = CosimObserver.create_last_value()
        ex.add_observer(obs)
        ex.real_initial_value(idx, vr["u"], U_BIAS)
        ex.string_initial_value(idx, vr["shape_model"], SHAPE)
        if not ex.simulate_until(round(STOP * 1e9)):
            raise RuntimeError("libcosim: simulate_until failed")
        x1 = obs.last_real_values(idx, [vr["x1"]])[0]
    elif interface == "ecos":
        from ecospy.EcosSimulation import EcosSimulation
        from ecospy.EcosSimulationStructure import EcosSimulationStructure

        with EcosSimulationStructure() as ss:
            ss.add_model("dea", str(fmu))
            ss.add_parameter_set("run", {"dea::shape_model": SHAPE, "dea::u": U_BIAS})
            with EcosSimulation(structure=ss, step_size=STEP) as sim:
                sim.init(parameter_set="run")
                sim.step_until(STOP)
                x1 = sim.get_real("dea::x1")
                sim.terminate()
    else:
        signal = np.array([(0.0, 0.0), (STEP_AT, 0.0), (STEP_AT, U_BIAS), (STOP, U_BIAS)],
                          dtype=[("time", float), ("u", float)])
        r = simulate_fmu(str(fmu), fmi_type="CoSimulation" if interface == "cs" else "ModelExchange", input=signal,
                         stop_time=STOP, output_interval=STEP, output=["x1"], start_values={"shape_model": SHAPE})
        x1 = float(r["x1"][-1])
    print(json.dumps({"x1": x1}))


if __name__ == "__main__":
    one_run_here(sys.argv[1], Path(sys.argv[2]))
