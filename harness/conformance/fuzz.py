"""A stateful fuzzer of the FMI call sequence: every FMU, random calls, each example in its own process.

``python -m harness fuzz --minutes N [--fmu KIND ...]`` runs hypothesis'
:class:`~hypothesis.stateful.RuleBasedStateMachine` of the co-simulation
calls (instantiate, set parameters, initialize, set inputs, doStep with any h,
get/set/serialize FMU state, terminate, reset, free, and misuse: unknown value
references, type mismatches, outputs set, fixed parameters set after
initialization, calls in the wrong state) and prints counts per category.
The test suite runs a short profile (``tests/test_fuzz.py``).

Each example is a program of calls run by a fresh child process
(``python -m harness.conformance.fuzz --child FMU``, the program on stdin), so that a
crash is a failure of that example, never the end of the run. The child
records each call's status and the outputs after it; the parent checks:

* no crash and no hang (the child finishes within ``CALL_TIMEOUT_S`` per call);
* no Fatal (pythonfmu's FMI 2.0 wrapper answers its own misuse checks with
  Fatal and crashes later: that FMU is not fuzzed with them,
  :data:`MISUSE_BY_KIND`);
* no NaN or inf in an output after an OK step;
* a Discarded step leaves x1, v, phi bit for bit, and the next step gives
  exactly what it gives from a state restored to before the rejected one;
* a refused call (Error) or a call in the wrong state changes nothing that
  can be read back;
* a call that ``tubular_dea_fmu/calls.py``'s table refuses in the program's
  phase (doStep, a set, terminate after terminate) is not answered OK (the
  table the native FMUs' C is generated from and the Python FMUs ask).
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from collections import Counter

from fmpy.fmi1 import FMICallException

from tubular_dea_fmu.calls import CS, allowed

from ..fmus.catalog import FMU_PATHS, FUZZ_NAMES, NATIVE_SHAPES, ROOT
from ..fmus.runner import CoSimFMU, StepDiscarded

CALL_TIMEOUT_S = 20.0
#: The fuzzer's names of the four FMUs -> the catalog's kinds.
KINDS = FUZZ_NAMES
MISUSE = ("get_unknown", "get_wrong_type", "set_output")
#: The misuse each FMU kind is fuzzed with. pythonfmu's FMI 2.0 wrapper (0.7; its package ships no
#: sources to fix) answers these with fmi2Fatal and then crashes on a later call or at exit: not fuzzed
#: there, a known limit (docs/limits.md); the native FMUs and the Python FMI 3.0 FMU answer Error.
MISUSE_BY_KIND = {"python_fmi2": (), "python_fmi3": MISUSE, "native_fmi2": MISUSE, "native_fmi3": MISUSE}
OUTPUTS = ("x1", "v", "phi", "F_el", "stretch", "C_mem", "I_amp")
STEPS = (1e-3, 1e-3, 2.5e-4, 0.02, 5e-324, 1e-12, 0.0, -1e-3, math.nan, math.inf, 10.0, 1e4, 1e308)
INPUT_VALUES = (0.0, 2000.0, 6000.0, 11000.0, 13360.0, 25000.0, -3000.0, math.nan, math.inf, 1e308)
FORCES = (0.0, 0.01, -0.5, 5.0, -50.0, math.nan)
PARAMETERS = {"m": (0.02004, 0.05, 0.0, -1.0, math.nan), "L": (0.08, 0.12, 0.0, math.nan),
              "tau": (0.2854, 1e-6, 0.0), "c": (0.25, 0.0, 5.0), "cs_tolerance": (1e-8, 1e-12, 1.0),
              "shape_model": ("cylinder", "uniaxial", "surrogate"), "electrical_model": ("rc", "ideal", "charge"),
              "R_series": (6.0781e8, 1e3, 0.0), "R_leak": (math.inf, 1e9, 0.0),
              "init_equilibrium": (True, False), "x1_0": (0.0826, 0.0, 0.2)}
#: The shape models every FMU has (the native ones have no exact solver).
NATIVE_SHAPES_ONLY = NATIVE_SHAPES
#: FMI version -> the program's operations -> the FMI call each makes (calls.RULES' names): the table says
#: whether it may answer OK in the program's phase (a String parameter's set has the Real one's row)
OP_CALLS = {2: {"step": "fmi2DoStep", "input": "fmi2SetReal", "param": "fmi2SetReal", "terminate": "fmi2Terminate",
                "get_state": "fmi2GetFMUstate", "set_state": "fmi2SetFMUstate"},
            3: {"step": "fmi3DoStep", "input": "fmi3SetFloat64", "param": "fmi3SetFloat64",
                "terminate": "fmi3Terminate", "get_state": "fmi3GetFMUState", "set_state": "fmi3SetFMUState"}}


# -- the child: one program against one FMU -------------------------------------------------------
class _Child:
    def __init__(self, path):
        self.path = path
        self.cls = CoSimFMU
        self.f = None
        self.saved = None
        self.dead = False  # after Fatal nothing more is called

    def _status(self, fn, *args):
        try:
            return 0, fn(*args)
        except FMICallException as exc:
            return int(exc.status), None
        except Exception as exc:  # noqa: BLE001 -- fmpy's own checks (e.g. a type it refuses to convert)
            return -1, repr(exc)

    def _outputs(self):
        try:
            return self.f.get(*OUTPUTS)
        except FMICallException:
            return None

    def open(self, params):
        try:
            self.f = self.cls(self.path, params, {"u": 0.0})
            return 0
        except FMICallException as exc:
            self.f = None
            return int(exc.status)

    def run(self, program):
        log = []
        for op in program:
            if self.dead:
                break
            rec = {"op": op[0]}
            if op[0] == "open":
                rec["status"] = self.open(op[1])
            elif self.f is None:
                continue
            else:
                rec.update(self.call(op))
            log.append(rec)
            if rec.get("status") == 4:
                self.dead = True
        if self.f is not None and not self.dead:
            self._status(self.f.fmu.terminate)
            self._status(self.f.fmu.freeInstance)
        return log

    def call(self, op):
        f, kind = self.f, op[0]
        before = self._outputs()
        rec = {"before": before}
        if kind == "input":
            rec["status"], _ = self._status(lambda: f.set(**{op[1]: op[2]}))
        elif kind == "param":  # a fixed parameter after initialization: must be refused, nothing changes
            rec["status"], _ = self._status(lambda: f.set(**{op[1]: op[2]}))
            rec["stretch_after"] = self._status(lambda: f.get("stretch"))[1]
        elif kind == "step":
            rec.update(self.step(op[1]))
        elif kind == "get_state":
            s, saved = self._status(f.get_state)
            if s == 0:
                if self.saved is not None:
                    f.free_state(self.saved)
                self.saved = saved
            rec["status"] = s
        elif kind == "set_state" and self.saved is not None:
            rec["status"], _ = self._status(f.set_state, self.saved)
        elif kind == "serialize" and self.saved is not None:
            s, data = self._status(f.serialize_state, self.saved)
            if s == 0:
                s, back = self._status(f.deserialize_state, data)
                if s == 0:
                    s, _ = self._status(f.set_state, back)
            rec["status"] = s
        elif kind == "terminate":
            rec["status"], _ = self._status(f.fmu.terminate)
        elif kind == "get_unknown":
            rec["status"], _ = self._status(lambda: (f.fmu.getFloat64 if f.fmi3 else f.fmu.getReal)([987654]))
        elif kind == "get_wrong_type":
            vr = [f._vr("n_shape_solves")]
            rec["status"], _ = self._status(lambda: (f.fmu.getFloat64 if f.fmi3 else f.fmu.getReal)(vr))
        elif kind == "set_output":
            vr = [f._vr("x1")]
            rec["status"], _ = self._status(lambda: (f.fmu.setFloat64 if f.fmi3 else f.fmu.setReal)(vr, [0.5]))
        else:
            rec["status"] = None
        rec["after"] = self._outputs()
        return rec

    def step(self, h):
        """doStep by h; after a Discard, the next 1 ms step against the same step from the restored state."""
        f = self.f
        s, pre = self._status(f.get_state)
        try:
            f.step(h)
            out = {"status": 0}
        except StepDiscarded as exc:
            out = {"status": int(exc.status)}
        if out["status"] == 2 and s == 0:
            out["after_discard"] = self._outputs()
            t = f.time
            try:
                f.step(1e-3)
                out["next"] = self._outputs()
            except StepDiscarded as exc:
                out["next"] = ["discard", int(exc.status)]
            f.set_state(pre)
            f.time = t
            try:
                f.step(1e-3)
                out["next_from_restored"] = self._outputs()
            except StepDiscarded as exc:
                out["next_from_restored"] = ["discard", int(exc.status)]
            f.set_state(pre)  # the program goes on from the Discard, as if the check had not run
            f.time = t
        if s == 0:
            f.free_state(pre)
        return out


def child_main(path):
    program = json.loads(sys.stdin.read())  # NaN and Infinity are JSON's extensions, read back as floats
    log = _Child(path).run(program)
    print("FUZZ-RESULT " + json.dumps(log))


# -- the parent: programs, runs, checks ------------------------------------------------------------
def run_program(kind, program, timeout=None):
    """Run a program in a fresh process: (log, problems)."""
    # TUBULAR_DEA_FUZZ_FMU: another build of this kind's FMU (the sanitized one, tests/test_sanitizers.py)
    path = os.environ.get("TUBULAR_DEA_FUZZ_FMU") or FMU_PATHS[KINDS[kind]]
    n_calls = max(1, len(program))
    try:
        p = subprocess.run([sys.executable, "-m", "harness.conformance.fuzz", "--child", str(path)], input=json.dumps(program),
                           capture_output=True, text=True, cwd=ROOT, timeout=timeout or CALL_TIMEOUT_S * n_calls)
    except subprocess.TimeoutExpired:
        return None, [("hang", f"no answer within {CALL_TIMEOUT_S * n_calls:.0f} s")]
    line = next((ln for ln in p.stdout.splitlines() if ln.startswith("FUZZ-RESULT ")), None)
    if p.returncode != 0 or line is None:
        return None, [("crash", f"exit status {p.returncode}: {p.stderr[-600:]}")]
    log = json.loads(line[len("FUZZ-RESULT "):])
    return log, check(kind, program, log)


def _same(a, b):
    """Equal to the bit, NaN equal to NaN (outputs read before and after a call)."""
    if a is None or b is None or isinstance(a, str) or isinstance(b, str):
        return a == b
    return len(a) == len(b) and all(x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x)
                                              and math.isnan(y)) for x, y in zip(a, b))


def _finite(values):
    return values is not None and all(isinstance(v, float) and math.isfinite(v) for v in values)


def check(kind, program, log):
    problems = []
    calls = OP_CALLS[3 if kind.endswith("fmi3") else 2]
    phase = "running"  # after open (a refused initialization leaves no instance: nothing more is called)
    for rec in log:
        op, status = rec["op"], rec.get("status")
        call = calls.get(op)
        # pythonfmu's FMI 2.0 wrapper cannot answer Error: its refusals other than doStep's answer OK (logged)
        if call and status == 0 and not allowed(call, CS, phase) and not (kind == "python_fmi2" and op != "step"):
            problems.append(("call the table refuses accepted", f"{op} ({call}) in the {phase} phase answered OK"))
        if op == "terminate" and status == 0:
            phase = "terminated"
        if status == 4:
            problems.append(("fatal", f"{op} answered Fatal"))
        if status == -1:
            problems.append(("host error", f"{op}: {rec}"))
        if op == "step":
            if status == 0 and rec.get("after") is not None and not _finite(rec["after"]):
                problems.append(("nan after ok", f"outputs {rec['after']} after an OK step"))
            if status == 2:
                if not _same(rec.get("after"), rec.get("before")) and rec.get("before") is not None:
                    problems.append(("discard moved the state", f"{rec['before']} -> {rec['after']}"))
                if "next" in rec and not _same(rec["next"], rec["next_from_restored"]):
                    problems.append(("discard left a trace", f"next step {rec['next']} against "
                                     f"{rec['next_from_restored']} from the restored state"))
        if op in ("param", "set_output", "get_unknown", "get_wrong_type") and rec.get("before") is not None:
            if not _same(rec.get("after"), rec.get("before")):
                problems.append(("refused call changed something", f"{op}: {rec['before']} -> {rec['after']}"))
        if op in ("param", "set_output", "get_unknown", "get_wrong_type") and status == 0 and \
                kind != "python_fmi2":
            problems.append(("misuse accepted", f"{op} answered OK"))
    return problems


def machine(kind, tally):
    """The RuleBasedStateMachine class for one FMU kind; tally counts (category, status) over examples."""
    # lazy: hypothesis is the test extra's, not a dependency of the installed harness
    from hypothesis import strategies as st
    from hypothesis.stateful import RuleBasedStateMachine, initialize, precondition, rule

    shapes = NATIVE_SHAPES_ONLY

    class FmiCalls(RuleBasedStateMachine):
        @initialize(params=st.fixed_dictionaries({}, optional={
            name: st.sampled_from([v for v in values if name != "shape_model" or v in shapes])
            for name, values in PARAMETERS.items()}))
        def open(self, params):
            self.program = [["open", params]]

        @rule(name=st.sampled_from(["u", "F_ext"]), data=st.data())
        def set_input(self, name, data):
            self.program.append(["input", name, data.draw(st.sampled_from(INPUT_VALUES if name == "u" else FORCES))])

        @rule(h=st.sampled_from(STEPS), n=st.integers(1, 5))
        def step(self, h, n):
            self.program += [["step", h]] * n

        @rule()
        def get_state(self):
            self.program.append(["get_state"])

        @rule()
        def set_state(self):
            self.program.append(["set_state"])

        @rule()
        def serialize(self):
            self.program.append(["serialize"])

        @rule(name=st.sampled_from(["L", "m", "electrical_model"]), data=st.data())
        def fixed_parameter_after_initialization(self, name, data):
            self.program.append(["param", name, data.draw(st.sampled_from(PARAMETERS[name]))])

        @precondition(lambda self: bool(MISUSE_BY_KIND[kind]))
        @rule(data=st.data())
        def misuse(self, data):
            self.program.append([data.draw(st.sampled_from(MISUSE_BY_KIND[kind] or MISUSE))])

        @precondition(lambda self: len(self.program) > 3)
        @rule()
        def terminate_then_use(self):
            self.program += [["terminate"], ["input", "u", 1000.0], ["step", 1e-3], ["param", "L", 0.12]]

        def teardown(self):
            self.program.append(["step", 1e-3])  # whatever came before, the instance is still there to step
            log, problems = run_program(kind, self.program)
            for rec in log or []:
                tally[(rec["op"], rec.get("status"))] += 1
            for category, _ in problems:
                tally[("PROBLEM", category)] += 1
            assert not problems, (problems, self.program)

    return FmiCalls


def fuzz(kind, max_examples=20, seed=0, deadline_s=None, tally=None):
    """Run the machine for one FMU kind; returns the tally. Raises on the first failing example."""
    from hypothesis import HealthCheck, settings  # lazy, as in machine()
    from hypothesis.stateful import run_state_machine_as_test

    tally = Counter() if tally is None else tally
    cls = machine(kind, tally)
    run_state_machine_as_test(cls, settings=settings(max_examples=max_examples, stateful_step_count=12,
                                                     deadline=None, derandomize=seed is not None,
                                                     suppress_health_check=list(HealthCheck),
                                                     database=None))
    return tally


def run(minutes=5.0, kinds=None):
    """The long profile: each FMU kind in turn for an equal share of the minutes; prints counts."""
    kinds = kinds or list(KINDS)
    end = time.monotonic() + 60.0 * minutes
    totals = {}
    for i, kind in enumerate(kinds):
        tally = Counter()
        share = (end - time.monotonic()) / (len(kinds) - i)
        t0, examples, failed = time.monotonic(), 0, None
        while time.monotonic() - t0 < share and failed is None:
            try:
                fuzz(kind, max_examples=3, seed=None, tally=tally)
            except AssertionError as exc:
                failed = str(exc)[:2000]
            examples += 3
        totals[kind] = tally
        print(f"{kind}: about {examples} examples in {time.monotonic() - t0:.0f} s"
              + (f"; FAILED: {failed}" if failed else "; no problem"))
        for (op, status), n in sorted(tally.items(), key=lambda kv: (str(kv[0][0]), str(kv[0][1]))):
            print(f"   {op:16s} {str(status):>26s} {n:7d}")
    return totals


if __name__ == "__main__":
    if sys.argv[1:2] == ["--child"]:
        child_main(sys.argv[2])
