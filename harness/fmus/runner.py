"""Low-level co-simulation runner on fmpy's FMU2Slave / FMU3Slave.

One class, :class:`CoSimFMU`, opens either FMU, sets parameters, and steps
it with inputs set between steps: the loop a Python controller needs.

>>> fmu = CoSimFMU("dist/TubularDEA.fmu", {"shape_model": "cylinder"})
>>> fmu.set(u=2000.0); fmu.step(1e-3); fmu.get("x1")
"""
from __future__ import annotations

import shutil
from ctypes import byref, c_bool, c_double, c_uint

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

DISCARD, ERROR = 2, 3
# FMI 2 callback structs handed to fmpy's native logger proxy. The proxy (fmpy 0.3.32) keeps ONE global
# pointer, to the logger of the last addLoggerProxy call, for every FMU that logs through it (fmpy's default
# callbacks too): a callback freed while that pointer stays is a segfault at the next message of any FMU,
# which is what simulate_fmu(logger=...) leaves behind. So the harness never passes logger= to simulate_fmu
# (tests/test_outputs.py checks its sources), and the callbacks it hands to the proxy live as long as the process.
_KEEP_ALIVE = []


class StepDiscarded(RuntimeError):
    """doStep answered Discard (2) or Error (3); the FMU's last logged message is the reason.

    ``terminal``: the FMU asked to stop (FMI 2 fmi2Terminated, FMI 3 terminateSimulation): no smaller step
    avoids the Discard (the trajectory leaves the model's domain). False: a smaller step may go through.
    """

    def __init__(self, status, time, reason="", terminal=False):
        super().__init__(f"doStep at t = {time:.9g} s returned status {status}" + (f": {reason}" if reason else ""))
        self.status = status
        self.time = time
        self.reason = reason
        self.terminal = terminal


class _Variables(dict):
    """The model description's variables by name; an unknown name is a KeyError that names the close ones."""

    def __init__(self, variables, path):
        super().__init__(variables)
        self.path = path

    def __missing__(self, name):
        from difflib import get_close_matches

        close = get_close_matches(str(name), list(self), n=3)
        raise KeyError(f"{name!r} is not a variable of {self.path}" + (f"; did you mean {', '.join(close)}?" if close
                                                                       else f"; its variables: {', '.join(self)}"))


class InitializationRefused(FMICallException):
    """The FMU refused its parameters or initial inputs: fmpy's FMICallException, with the FMU's logged reason."""

    def __init__(self, exc, reason):
        super().__init__(exc.function, exc.status)
        self.args = (f"{self.args[0]} {reason}",)
        self.reason = reason


class CoSimFMU:
    """An FMU instance in co-simulation mode (FMI 2.0 or 3.0), ready to step."""

    def __init__(self, path, parameters=None, inputs=None, start_time=0.0, instance_name="dea",
                 logger=None, unzipdir=None):
        self.path = str(path)
        self.md = read_model_description(self.path)
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self._own_dir = unzipdir is None
        self.unzipdir = unzipdir or extract(self.path)
        self.vars = _Variables({v.name: v for v in self.md.modelVariables}, self.path)
        cls = FMU3Slave if self.fmi3 else FMU2Slave
        self.fmu = cls(guid=self.md.guid, unzipDirectory=self.unzipdir,
                       modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance_name)
        self.messages = []

        def log(*args):
            # fmpy passes (env, instance, status, category, message) for FMI 2 and
            # (env, status, category, message) for FMI 3
            msg = args[-1].decode(errors="replace") if isinstance(args[-1], bytes) else str(args[-1])
            self.messages.append((int(args[-3]), msg))
            if logger:
                logger(msg)

        self._log = log
        self._buffers = None  # the hot path's, bound once initialized
        if self.fmi3:
            self.fmu.instantiate(loggingOn=True, logMessage=log)
        else:
            self.fmu.instantiate(loggingOn=True, callbacks=self._fmi2_callbacks(log))
        self.time = start_time
        if not self.fmi3:
            self.fmu.setupExperiment(startTime=start_time)
        try:
            self.fmu.enterInitializationMode()
            self.set(**(parameters or {}))
            self.set(**(inputs or {}))
            self.fmu.exitInitializationMode()
        except Exception as exc:  # a refused initialization: free the instance, then report with the FMU's reason
            self.fmu.freeInstance()
            if self._own_dir:
                shutil.rmtree(self.unzipdir, ignore_errors=True)
            reasons = [m for status, m in self.messages if status >= DISCARD]
            if reasons and isinstance(exc, FMICallException):
                raise InitializationRefused(exc, reasons[-1]) from None
            raise
        self._bind_hot_path()

    def _bind_hot_path(self):
        """The closed loop's calls (set Reals, doStep, get Reals) straight on the FMU's C functions.

        fmpy's wrappers build ctypes arrays and check logging on every call (about 3 us each, as much as
        the native FMU's whole step): here the arguments of each call are made once per tuple of names
        (FMI 3's get/set take the number of values again, its doStep four outputs). Statuses are checked
        as fmpy would (Warning passes, Discard and Error raise)."""
        dll, self._c = self.fmu.dll, self.fmu.component
        prefix = "fmi3" if self.fmi3 else "fmi2"
        self._raw_set = getattr(dll, prefix + ("SetFloat64" if self.fmi3 else "SetReal"))
        self._raw_get = getattr(dll, prefix + ("GetFloat64" if self.fmi3 else "GetReal"))
        self._raw_step = getattr(dll, prefix + "DoStep")
        # after (instance, time, h): noSetFMUStatePriorToCurrentPoint, and FMI 3's four outputs
        self._step_tail = ((True, byref(c_bool()), byref(c_bool()), byref(c_bool()), byref(c_double()))
                           if self.fmi3 else (True,))
        self._buffers = {}

    def _buffer(self, names):
        """(arguments of the get/set call, values buffer) for a tuple of Real names; False if one is not Real
        or the hot path is not bound yet."""
        b = self._buffers.get(names) if self._buffers is not None else False
        if b is None:
            if any(self.vars[n].type not in ("Real", "Float64") for n in names):
                b = False
            else:
                n = len(names)
                vr, buf = (c_uint * n)(*[self._vr(x) for x in names]), (c_double * n)()
                b = ((self._c, vr, n, buf, n) if self.fmi3 else (self._c, vr, n, buf), buf)
            self._buffers[names] = b
        return b

    def _check(self, status, what):
        if status > 1:
            raise FMICallException(what, status)

    @staticmethod
    def _fmi2_callbacks(log):
        from ctypes import byref

        from fmpy import calloc, free
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )
        from fmpy.logging import addLoggerProxy

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(cb))  # formats the variadic FMI 2 message
        # The native proxy keeps pointers into these ctypes objects beyond the instance's
        # life; freeing them corrupted the heap (seen as an abort at process exit).
        _KEEP_ALIVE.append(cb)
        return cb

    # -- values ------------------------------------------------------------------
    def _vr(self, name):
        return self.vars[name].valueReference

    def set(self, **values):
        b = self._buffer(tuple(values))
        if b:
            args, buf = b
            buf[:] = list(values.values())
            self._check(self._raw_set(*args), "set")
            return
        for name, value in values.items():
            v = self.vars[name]
            vr = [v.valueReference]
            if v.type in ("Real", "Float64"):
                (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(vr, [float(value)])
            elif v.type == "String":
                self.fmu.setString(vr, [str(value)])
            elif v.type == "Boolean":
                if not isinstance(value, (bool, int)):  # bool("no") would be True
                    raise TypeError(f"{name} is a Boolean: give True or False, not {value!r}")
                self.fmu.setBoolean(vr, [bool(value)])
            else:
                (self.fmu.setInt32 if self.fmi3 else self.fmu.setInteger)(vr, [int(value)])

    def get(self, *names):
        """Real outputs by name (an Integer such as n_shape_solves is returned as a float)."""
        b = self._buffer(names)
        if b:
            args, buf = b
            self._check(self._raw_get(*args), "get")
            return buf[0] if len(buf) == 1 else buf[:]
        if any(self.vars[n].type not in ("Real", "Float64") for n in names):
            vals = [float(self.get_int(n)) if self.vars[n].type in ("Integer", "Int32") else self.get(n)
                    for n in names]
            return vals[0] if len(names) == 1 else vals
        vrs = [self._vr(n) for n in names]
        vals = (self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)(vrs)
        return vals[0] if len(names) == 1 else list(vals)

    def get_int(self, name):
        vr = [self._vr(name)]
        return int((self.fmu.getInt32 if self.fmi3 else self.fmu.getInteger)(vr)[0])

    # -- stepping ------------------------------------------------------------------
    def step(self, h):
        """doStep from the current time by h; raises StepDiscarded on Discard or Error."""
        status = self._raw_step(self._c, self.time, h, *self._step_tail)
        if status > 1:
            raise self._discarded(status)
        self.time += h

    def _discarded(self, status):
        """The StepDiscarded of a failed doStep: the FMU's reason, and whether it asked to stop."""
        reasons = [m for st, m in self.messages if st >= DISCARD]
        if self.fmi3:
            terminal = bool(self._step_tail[2]._obj.value)  # doStep's terminateSimulation
        else:
            from fmpy.fmi2 import fmi2Terminated

            try:
                terminal = bool(self.fmu.getBooleanStatus(fmi2Terminated))
            except FMICallException:
                terminal = False
        return StepDiscarded(status, self.time, reasons[-1] if reasons else "", terminal)

    def advance(self, h, u, F_ext):
        """The closed loop's sample in one call: set u and F_ext, doStep by h, return x1 (plain float)."""
        b = self._buffers
        set_args, buf = b.get(("u", "F_ext")) or self._buffer(("u", "F_ext"))
        get_args, out = b.get(("x1",)) or self._buffer(("x1",))
        buf[0] = u
        buf[1] = F_ext
        self._check(self._raw_set(*set_args), "set")
        status = self._raw_step(self._c, self.time, h, *self._step_tail)
        if status > 1:
            raise self._discarded(status)
        self.time += h
        self._check(self._raw_get(*get_args), "get")
        return out[0]

    def get_state(self):
        state = self.fmu.getFMUState() if self.fmi3 else self.fmu.getFMUstate()
        return state, self.time

    def set_state(self, saved):
        state, t = saved
        (self.fmu.setFMUState if self.fmi3 else self.fmu.setFMUstate)(state)
        self.time = t

    def serialize_state(self, saved) -> bytes:
        """An FMU state from get_state as bytes (the FMU's own serialization) with its time."""
        import struct

        state, t = saved
        data = self.fmu.serializeFMUState(state) if self.fmi3 else self.fmu.serializeFMUstate(state)
        return struct.pack("<d", t) + data

    def deserialize_state(self, data: bytes):
        """The inverse of serialize_state, in this instance (another process's state included)."""
        import struct

        (t,) = struct.unpack("<d", data[:8])
        state = self.fmu.deserializeFMUState(data[8:]) if self.fmi3 else self.fmu.deSerializeFMUstate(data[8:])
        return state, t

    def free_state(self, saved):
        (self.fmu.freeFMUState if self.fmi3 else self.fmu.freeFMUstate)(saved[0])

    def close(self):
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
            if self._own_dir:
                shutil.rmtree(self.unzipdir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
