"""Issue 37: the Python FMI 2.0 FMU's Warnings, Discards and Errors reach the host with debug logging off, as the
native FMUs' do (pythonfmu's wrapper forwards nothing unless the host turned debug logging on)."""
from __future__ import annotations

import math

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from harness.fmus.runner import CoSimFMU


def _instance(fmu_path, messages, logging_on):
    md = read_model_description(str(fmu_path))
    unzip = extract(str(fmu_path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="tube")
    # the harness's callbacks: kept alive for the process (fmpy's logger proxy keeps a pointer to them)
    fmu.instantiate(loggingOn=logging_on, callbacks=CoSimFMU._fmi2_callbacks(
        lambda env, name, status, category, message: messages.append((int(status), message.decode()))))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return fmu, vr, unzip


@pytest.mark.parametrize("logging_on", [False, True])
def test_a_discard_and_a_refusal_reach_the_host_with_debug_logging_off(built_fmus, logging_on):
    import shutil

    fmu_path = built_fmus[0]
    messages = []
    fmu, vr, unzip = _instance(fmu_path, messages, logging_on)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.setReal([vr["u"]], [math.nan])  # a non-finite input: Discard, no smaller step avoids it
        fmu.doStep(0.0, 1e-3)
    except Exception:  # fmpy raises on the Discard; the message is what is checked
        pass
    finally:
        fmu.freeInstance()
    discards = [m for s, m in messages if s == 2]
    assert discards and "non-finite input: u = nan" in discards[-1], messages
    messages.clear()
    fmu, vr, _ = _instance(fmu_path, messages, logging_on)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["mu"]], [76.5])
        fmu.exitInitializationMode()
    except Exception:
        pass
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzip, ignore_errors=True)
    errors = [m for s, m in messages if s == 3]
    assert any("looks like kilopascals" in m for m in errors), messages
    if not logging_on:  # what is below a Warning stays behind, as the host asked
        assert all(s >= 1 for s, _ in messages), messages
