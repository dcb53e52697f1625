"""A host can always tell whether to retry or to stop, and model exchange never integrates a force it lacks.

Off the README's road (issue 30): a voltage ramp 0 -> 14 kV over 4 s passes
the Table 3 tube's pull-in (12.85 kV at 20.04 gf, paper-notes): past the limit
point no equilibrium exists and the disk runs to the end of the model's domain
(the surrogate's table, the end of the symmetric shape family). Before,
fmpy's simulate_fmu never returned on the native FMI 2 FMU (fmi2Terminated
false: the same step retried for ever) and model exchange integrated a
free fall with F_el = 0. Every run here is a subprocess with a timeout, as
a user's would be.
"""
import json
import subprocess
import sys

import pytest

from harness.fmus.catalog import FMU_PATHS
from harness.fmus.runner import CoSimFMU, StepDiscarded

ALL = ("fmi2", "fmi3", "native", "native_fmi3")
ME = ("fmi3", "native", "native_fmi3")  # pythonfmu's FMI 2.0 FMU has no model exchange

_RAMP = r"""
import json, sys
import numpy as np
from fmpy import simulate_fmu
path, mode = sys.argv[1], sys.argv[2]
sig = np.array([(0.0, 0.0), (4.0, 14000.0), (6.0, 14000.0)], dtype=[("time", float), ("u", float)])
msgs = []
kw = dict(input=sig, stop_time=6.0, output=["x1"], logger=lambda *a: msgs.append(a[-1].decode()))
if mode == "me":
    kw.update(fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-8, output_interval=1e-3)
elif mode == "cs":
    kw.update(fmi_type="CoSimulation", step_size=1e-3, output_interval=1e-3)
elif mode == "huge":  # one step of 1e308 s: more sub-steps than any budget; fmpy retried it for ever
    kw = dict(fmi_type="CoSimulation", step_size=1e308, output_interval=1e308, stop_time=1e308,
              start_values={"u": 2000.0}, output=["x1"], logger=kw["logger"])
elif mode == "nan":  # the input turns NaN at 0.5 s: fmpy retried the refused step for ever
    sig = np.array([(0.0, 0.0), (0.5, 0.0), (0.5, np.nan), (1.0, np.nan)], dtype=[("time", float), ("u", float)])
    kw.update(input=sig, stop_time=1.0, fmi_type="CoSimulation", step_size=1e-3, output_interval=1e-3)
else:  # one step of 1500 s at rest at 2 kV
    kw = dict(fmi_type="CoSimulation", step_size=1500.0, output_interval=1500.0, stop_time=1500.0,
              start_values={"u": 2000.0}, output=["x1"])
try:
    r = simulate_fmu(path, **kw)
    out = {"end": float(r["time"][-1]), "x1": float(r["x1"][-1])}
except Exception as e:
    out = {"raised": f"{type(e).__name__}: {e}"}
print(json.dumps({**out, "log": msgs[-3:]}))
"""


def _simulate(built_fmus, kind, mode):
    p = subprocess.run([sys.executable, "-c", _RAMP, str(FMU_PATHS[kind]), mode], capture_output=True, text=True,
                       timeout=240)
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("kind", ALL)
def test_fmpy_co_simulation_past_pull_in_ends_at_the_limit_point(built_fmus, kind):
    r = _simulate(built_fmus, kind, "cs")
    if "raised" in r:  # FMI 3: fmpy raises on doStep's Discard
        assert "status 2 (discard)" in r["raised"], r
    else:  # FMI 2: fmi2Terminated true, fmpy stops at the last good step
        assert 3.9 < r["end"] < 4.0 and r["x1"] < 1.3 * 0.08, r
    if kind != "fmi2":  # pythonfmu's FMI 2.0 wrapper logs nothing unless debug logging is on
        assert any("no smaller step avoids it" in m for m in r["log"]), r["log"]


@pytest.mark.parametrize("kind", ME)
def test_model_exchange_past_pull_in_stops_with_the_reason_instead_of_free_falling(built_fmus, kind):
    r = _simulate(built_fmus, kind, "me")
    assert "raised" in r and "CVode" in r["raised"], r  # no x1 = 1.63 m from a free fall
    assert any("outside the model's domain" in m for m in r["log"]), r["log"]


@pytest.mark.parametrize("kind", ALL)
def test_one_step_of_1500_s_at_rest_is_taken(built_fmus, kind):
    # at rest the sub-step is held by the method's stability (25-65 sub-steps a second): 1500 s is
    # 40 000-100 000 sub-steps, inside stepping.MAX_SUBSTEPS
    from harness.fmus.core import core_model

    r = _simulate(built_fmus, kind, "long")
    assert r.get("end") == 1500.0, r
    # still the static equilibrium it started from (drift of the long run: about 1e-8 m)
    assert r["x1"] == pytest.approx(core_model("surrogate").equilibrium(2000.0), abs=1e-7)


@pytest.mark.parametrize("kind", ALL)
@pytest.mark.parametrize("mode", ["huge", "nan"])
def test_fmpy_ends_on_a_step_it_would_retry_for_ever(built_fmus, kind, mode):
    # fmpy (0.3.32) retries a Discard at the same time and step while fmi2Terminated is false: a step that
    # is too long is retryable once, then the same call again is asked to stop; a NaN input is terminal
    from harness.fmus.core import core_model

    r = _simulate(built_fmus, kind, mode)
    if mode == "huge" and r.get("end") == 1e308:
        # also an answer: where the table makes the rest state's acceleration exactly 0.0 (it is built through
        # LAPACK: on some kernels it does), the error estimate is 0 and the sub-steps grow to the whole step
        assert r["x1"] == pytest.approx(core_model("surrogate").equilibrium(2000.0), abs=1e-7), r
        return
    if "raised" in r:  # FMI 3: fmpy raises on doStep's Discard
        assert "status 2 (discard)" in r["raised"], r
    else:
        assert r["end"] == (0.0 if mode == "huge" else 0.5), r
    if kind != "fmi2":
        assert any(("needs more than" in m or "same step" in m) if mode == "huge" else "non-finite input" in m
                   for m in r["log"]), r["log"]


@pytest.mark.parametrize("kind", ALL)
def test_a_discard_says_whether_a_smaller_step_can_avoid_it(built_fmus, kind):
    cases = [(-1.0, 0.0, False),  # a bad step size: the host's to mend
             (1e308, 0.0, False),  # too many sub-steps: a smaller step goes through
             (1e-3, 25000.0, True),  # the ideal source puts 25 kV on the tube: A <= 0 at once
             (1e-3, float("nan"), True)]  # a non-finite input: no step size avoids it
    for h, u, terminal in cases:
        with CoSimFMU(FMU_PATHS[kind], {"shape_model": "cylinder", "electrical_model": "ideal"}, {"u": 0.0}) as f:
            x = f.get("x1", "v")
            f.set(u=u)
            with pytest.raises(StepDiscarded) as err:
                f.step(h)
            assert f.get("x1", "v") == x  # the last good state kept
            if kind == "fmi2":  # pythonfmu's FMI 2.0 wrapper answers fmi2Terminated true after any Discard
                assert err.value.terminal
            else:
                assert err.value.terminal == terminal, (h, u, err.value.reason)
                assert err.value.reason, "the FMU's logged reason travels with the exception"
            if not terminal:  # the very same call again cannot succeed: the host is asked to stop
                with pytest.raises(StepDiscarded) as again:
                    f.step(h)
                assert again.value.terminal and "same step" in again.value.reason, again.value.reason
                assert f.get("x1", "v") == x


@pytest.mark.parametrize("kind", ("fmi3", "native", "native_fmi3"))
def test_a_refused_initialization_raises_with_the_fmus_reason(built_fmus, kind):
    from harness.fmus.runner import InitializationRefused

    with pytest.raises(InitializationRefused, match="status 3 .*initialization failed: .*L/R"):
        CoSimFMU(FMU_PATHS[kind], {"R": 8.2}, {"u": 0.0})


_ME_RAMP = r"""
import json, sys
import numpy as np
from fmpy import simulate_fmu
sig = np.array([(0.0, 0.0), (4.0, 10000.0), (6.0, 10000.0)], dtype=[("time", float), ("u", float)])
r = simulate_fmu(sys.argv[1], fmi_type="ModelExchange", solver="CVode", input=sig, stop_time=6.0, output=["x1"])
print(json.dumps([float(r["time"][-1]), float(r["x1"][-1])]))
"""


def test_model_exchange_below_pull_in_runs_a_ramp_to_the_end_in_every_fmu(built_fmus):
    # fmpy's defaults (relative tolerance 1e-4, 500 output points): the Python FMI 3.0 FMU stopped at t = 0.07 s
    # ("the error test failed repeatedly") while it declared pythonfmu3's nominals, 1 for every state (CVode's
    # absolute tolerance on the membrane voltage: 1e-4 V); it now declares the native FMUs' (L, 10 L/s, 1 kV)
    ends = {}
    for kind in ME:
        p = subprocess.run([sys.executable, "-c", _ME_RAMP, str(FMU_PATHS[kind])], capture_output=True, text=True,
                           timeout=240)
        assert p.returncode == 0, (kind, p.stderr[-1500:])
        ends[kind] = json.loads(p.stdout.strip().splitlines()[-1])
    assert all(t == 6.0 for t, _ in ends.values()), ends
    x = [x1 for _, x1 in ends.values()]
    assert max(x) - min(x) < 1e-7, ends  # CVode at rtol 1e-4 against one another
