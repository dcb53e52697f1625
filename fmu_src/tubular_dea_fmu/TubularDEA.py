"""FMI 2.0 co-simulation adapter (pythonfmu) over :mod:`tubular_dea_fmu.instance`.

Thin: the variables come from ``tubular_dea_fmu.variables.VARIABLES``, the numerics from
``tubular_dea_fmu.instance.TubularDEAModel``. pythonfmu has no unit attributes, so
:meth:`TubularDEA.to_xml` adds UnitDefinitions, the ``unit`` of every Real
and the InitialUnknowns of the ModelStructure.

The call sequence is ``tubular_dea_fmu/calls.py``'s table, the native FMUs' own: every FMI call that reaches
Python asks ``TubularDEAModel.check_call`` first. What reaches Python is decided by pythonfmu 0.7.0's export
library (``src/pythonfmu/fmi2.cpp`` and ``PySlaveInstance.cpp`` of NTNU-IHB/PythonFMU; the package ships no
sources to rebuild):

* to Python: fmi2SetupExperiment, Enter/ExitInitializationMode, Terminate, DoStep, Get/Set Real, Integer,
  Boolean and String (``get_real`` ...: one check a call, before the variables' getters), Get/SetFMUstate;
* the wrapper's own answer, in every phase: fmi2SetDebugLogging (OK), fmi2Reset (a new Python object: a new
  instance, phase instantiated), fmi2FreeFMUstate and the state's (de)serialization (static methods of the
  class: no instance to ask), fmi2GetRealStatus (the last successful time) and fmi2GetBooleanStatus
  (fmi2Terminated), fmi2GetStatus, fmi2CancelStep, fmi2GetDirectionalDerivative and the input and output
  derivatives (Error: not supported), fmi2GetIntegerStatus and fmi2GetStringStatus (Discard);
* the interface: the library has the co-simulation functions only and does not tell Python the fmuType
  (an fmi2ModelExchange instantiation is accepted): the instance is a co-simulation one;
* the status: any Python exception becomes fmi2Fatal (and the wrapper crashes later), so a refusal is
  logged as an Error and the call answers OK (doStep: Discard; a getter after a refused initialization:
  NaN, 0, false, "").
"""
import math
import sys
from xml.etree.ElementTree import Element, SubElement

from tubular_dea_fmu.host import release_export_library_at_exit, require_packages

require_packages("TubularDEA.fmu")
release_export_library_at_exit(__file__, "linux64", "TubularDEA")

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from tubular_dea_fmu.calls import CS
from tubular_dea_fmu.instance import StepRejected, TubularDEAModel
from tubular_dea_fmu.variables import (DEFAULT_EXPERIMENT, DEPENDENCIES, DESCRIPTION, INPUTS, UNITS, VARIABLES, VERSION)


_BOUNDS = {v.name: (v.min, v.max) for v in VARIABLES}


def _set_bounds(element, name):
    """The variable table's min and max (the parameters' bounds) on a Real's element."""
    low, high = _BOUNDS.get(name, (None, None))
    if element is not None and low is not None:
        element.set("min", repr(low))
    if element is not None and high is not None:
        element.set("max", repr(high))


#: pythonfmu releases whose export library's logger layout :func:`_debug_flag` was checked against.
_LOGGER_LAYOUT_CHECKED = ("0.7.0",)


def _debug_flag(kwargs, instance_name):
    """The address of the debug-logging flag of pythonfmu's C++ logger, or None where it cannot be found safely.

    pythonfmu 0.7.0's export library forwards a logged message to the host only when the host turned debug
    logging on (``PyLogger::log`` tests its ``debugLogging_``), so a Discard's or an Error's reason is lost
    with fmpy's defaults. It passes the logger's address to the slave (``kwargs["logger"]``): a vtable
    pointer, the bool flag at +8, the instance's name (a std::string: data pointer at +16, size at +24).
    The layout is trusted only for a checked release and when the name read there is this instance's.
    """
    import ctypes

    from pythonfmu import __version__

    import sys

    address = kwargs.get("logger")
    # the layout is libstdc++'s (Linux): MSVC's std::string keeps its size at +16 and its capacity at +24
    if (__version__ not in _LOGGER_LAYOUT_CHECKED or sys.platform != "linux" or not isinstance(address, int)
            or address < 65536):
        return None
    name = instance_name.encode()
    data = ctypes.c_void_p.from_address(address + 16).value
    if ctypes.c_size_t.from_address(address + 24).value != len(name) or not data or data < 65536:
        return None
    if ctypes.string_at(data, len(name)) != name or ctypes.c_ubyte.from_address(address + 8).value > 1:
        return None
    return ctypes.c_ubyte.from_address(address + 8)


_KINDS = {"real": Real, "string": String, "boolean": Boolean, "integer": Integer}
_OUT_GETTERS = {"phi": "phi_out"}


class TubularDEA(Fmi2Slave):
    author = "tubular-dea project"
    description = DESCRIPTION
    license = "MIT"
    version = VERSION

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # Warnings and above reach the host always, as the native FMU's: the C++ flag held on, and what is
        # below a Warning dropped here unless the host asked for debug logging (log)
        self._flag = _debug_flag(kwargs, self.instance_name)
        self._host_debug = bool(self._flag.value) if self._flag is not None else True
        self.model = TubularDEAModel(CS)  # the library's only interface (the module's docstring)
        self.model.resources = self.resources
        self.model.report = lambda message: self.log(message, Fmi2Status.error)
        self._told_stderr = False
        self.default_experiment = DefaultExperiment(**DEFAULT_EXPERIMENT)
        self._units = {}
        for var in VARIABLES:
            if var.me_only:
                continue
            self._register(var)

    def log(self, msg, status=Fmi2Status.ok, category=None, debug=None):
        """pythonfmu's log, with a Warning, Discard, Error or Fatal forwarded to the host whether or not it
        turned debug logging on (:func:`_debug_flag`); an OK message only if it did."""
        if self._flag is not None:
            if not self._flag.value:  # the host's fmi2SetDebugLogging(false) since: its choice for what is below
                self._host_debug = False
                self._flag.value = 1
            if status < Fmi2Status.warning and not self._host_debug:
                return
        super().log(msg, status, category)

    def _register(self, var):
        model = self.model
        attr = _OUT_GETTERS.get(var.name, var.name)
        getter = model.getter(attr)
        kw = dict(
            causality=getattr(Fmi2Causality, var.causality),
            variability=getattr(Fmi2Variability, var.variability),
            description=var.description,
            getter=getter,
        )
        if var.causality in ("parameter", "input"):
            kw["setter"] = lambda value, n=var.name: self._set(n, value)
        if var.causality == "parameter":
            kw["initial"] = Fmi2Initial.exact
        self.register_variable(_KINDS[var.kind](var.name, **kw))
        if var.unit:
            self._units[var.name] = var.unit

    def _set(self, name, value):
        # pythonfmu's FMI 2.0 wrapper turns a raised exception into fmi2Fatal and then crashes: a refused
        # set is logged as an Error, and nothing changes
        why = self.model.set_variable(name, value)
        if why:
            self.log(why, Fmi2Status.error)

    # -- FMI calls: each asks the table first (calls.py; what the wrapper answers itself: the docstring) -------
    def _refused(self, call):
        """True (the refusal logged as an Error: the wrapper has no fmi2Error) when ``call`` is refused now."""
        why = self.model.check_call(call)
        if why is None:
            return False
        self.log(why, Fmi2Status.error)
        return True

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._refused("fmi2SetupExperiment")

    def enter_initialization_mode(self):
        if not self._refused("fmi2EnterInitializationMode"):
            self.model.enter_initialization()

    def terminate(self):
        if not self._refused("fmi2Terminate"):
            self.model.terminate()

    def get_real(self, vrs):  # the hot path: the OK path one set lookup (TubularDEAModel.allowed)
        if "fmi2GetReal" in self.model.allowed:
            return Fmi2Slave.get_real(self, vrs)
        self._refused("fmi2GetReal")  # after a refused initialization: no values
        return [math.nan] * len(vrs)

    def get_integer(self, vrs):
        return [0] * len(vrs) if self._refused("fmi2GetInteger") else super().get_integer(vrs)

    def get_boolean(self, vrs):
        return [False] * len(vrs) if self._refused("fmi2GetBoolean") else super().get_boolean(vrs)

    def get_string(self, vrs):
        return [""] * len(vrs) if self._refused("fmi2GetString") else super().get_string(vrs)

    def set_real(self, vrs, values):
        if "fmi2SetReal" in self.model.allowed or not self._refused("fmi2SetReal"):
            Fmi2Slave.set_real(self, vrs, values)

    def set_integer(self, vrs, values):
        if not self._refused("fmi2SetInteger"):
            super().set_integer(vrs, values)

    def set_boolean(self, vrs, values):
        if not self._refused("fmi2SetBoolean"):
            super().set_boolean(vrs, values)

    def set_string(self, vrs, values):
        if not self._refused("fmi2SetString"):
            super().set_string(vrs, values)

    def exit_initialization_mode(self):
        if self._refused("fmi2ExitInitializationMode"):
            return
        error = self.model.try_initialize()
        for note in self.model.notes:
            self.log(note, Fmi2Status.ok)
        for warning in self.model.warnings:
            self.log(warning, Fmi2Status.warning)
        if error:
            self.log(error, Fmi2Status.error)
            # pythonfmu's FMI 2.0 wrapper cannot return fmi2Error here and forwards no message unless the host
            # turned debug logging on: the reason also goes to the host's stderr, and the outputs are NaN
            print(f"TubularDEA.fmu ({self.instance_name}): {error}; every doStep is refused", file=sys.stderr)

    def do_step(self, current_time, step_size):
        why = None if "fmi2DoStep" in self.model.allowed else self.model.check_call("fmi2DoStep")
        if why is not None:  # after a refused initialization the message carries its reason (calls.refusal)
            self.log(why, Fmi2Status.error)
            return False  # fmi2Discard: pythonfmu's only answer short of fmi2Fatal
        try:
            self.model.step(current_time, step_size)
        except StepRejected as exc:
            # pythonfmu can only return fmi2Discard (False) short of fmi2Fatal, and answers fmi2Terminated
            # true after it: the host stops. Its logger is silent unless debug logging is on, so the reason
            # of a stop the physics asks for also goes to the host's stderr (once).
            self.log(str(exc), Fmi2Status.error if exc.error else Fmi2Status.discard)
            if exc.terminal and not exc.error and not self._told_stderr:
                self._told_stderr = True
                print(f"TubularDEA.fmu ({self.instance_name}): {exc}", file=sys.stderr)
            return False
        return True

    def _get_fmu_state(self):
        if self._refused("fmi2GetFMUstate"):
            return None  # the wrapper hands it on with OK; setFMUstate refuses it
        return {"model": self.model.get_state()}

    def _set_fmu_state(self, state):
        if self._refused("fmi2SetFMUstate"):
            return
        why = self.model.set_state(state.get("model") if isinstance(state, dict) else None)
        if why:
            self.log(why, Fmi2Status.error)

    # -- model description -----------------------------------------------------------
    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        # UnitDefinitions follow CoSimulation in the FMI 2.0 schema.
        units = Element("UnitDefinitions")
        for name in sorted(set(self._units.values())):
            u = SubElement(units, "Unit", name=name)
            SubElement(u, "BaseUnit", {k: str(e) for k, e in UNITS[name].items()})
        cs_index = list(root).index(root.find("CoSimulation"))
        root.insert(cs_index + 1, units)
        index = {}
        for i, sv in enumerate(root.find("ModelVariables"), start=1):
            index[sv.get("name")] = i
            unit = self._units.get(sv.get("name"))
            if unit:
                sv.find("Real").set("unit", unit)
            _set_bounds(sv.find("Real"), sv.get("name"))
            if sv.find("Real") is not None and sv.find("Real").get("start") == "inf":  # xs:double spells it INF
                sv.find("Real").set("start", "INF")
        structure = root.find("ModelStructure")
        by_index = {i: n for n, i in index.items()}
        for unknown in structure.find("Outputs"):  # co-simulation: only inputs count as direct dependencies
            deps = [index[d] for d in DEPENDENCIES[by_index[int(unknown.get("index"))]] if d in INPUTS]
            unknown.set("dependencies", " ".join(map(str, deps)))
        outputs = [v.name for v in VARIABLES if v.causality == "output"]
        init = SubElement(structure, "InitialUnknowns")
        for name in outputs:
            SubElement(init, "Unknown", index=str(index[name]))
        return root
