"""FMI 3.0 adapter (pythonfmu3): model exchange and co-simulation in one FMU.

Thin: the variables come from ``tubular_dea_fmu.variables.VARIABLES``, the numerics from
``tubular_dea_fmu.instance.TubularDEAModel``. Model exchange exposes the states x1, v, phi
and their derivatives; the importer integrates.

The call sequence is ``tubular_dea_fmu/calls.py``'s table, the native FMUs' own: every FMI call that reaches
Python asks ``TubularDEAModel.check_call`` first, and a refusal raises, which the rebuilt wrapper
(``tubular_dea_build/pythonfmu3_patch.py``) answers with fmi3Error, the instance usable (a getter's values
NaN, 0, false, "": patch 7). What reaches Python is decided by pythonfmu3 0.3.4's ``cppfmu/fmi_functions.cpp``
and ``pythonfmu/PySlaveInstance.cpp`` (shipped in its package):

* to Python: fmi3Enter/ExitInitializationMode, Terminate, DoStep, Get/Set Float64, Int32, Int64, UInt64,
  Boolean and String (``get_float64`` ...: one check a call), Get/SetFMUState, and model exchange's
  SetTime, Set/GetContinuousStates, GetContinuousStateDerivatives, GetNominalsOfContinuousStates,
  GetNumberOfContinuousStates, GetNumberOfEventIndicators, GetEventIndicators, UpdateDiscreteStates;
* the interface: told by the rebuilt wrapper (patch 8: ``interface`` among the constructor's arguments);
* the wrapper's own answer, in every phase and on either interface: fmi3SetDebugLogging,
  fmi3Enter/ExitConfigurationMode, fmi3EnterEventMode, fmi3EnterStepMode, fmi3EnterContinuousTimeMode and
  fmi3CompletedIntegratorStep (OK), fmi3Reset (a new Python object: a new instance, phase instantiated),
  fmi3FreeFMUState and the state's (de)serialization (static methods of the class: no instance to ask),
  fmi3GetDirectionalDerivative and fmi3GetOutputDerivatives (Error: not supported); fmi3Get/SetFloat32,
  Int8, UInt8, Int16, UInt16, UInt32, Binary, Clock, GetAdjointDerivative, the variable dependencies, the
  clocks' intervals and shifts, EvaluateDiscreteStates and ActivateModelPartition throw out of the C
  function (NOT_IMPLEMENTED): the host process aborts.
"""
from tubular_dea_fmu.host import require_packages

require_packages("TubularDEA_fmi3.fmu")

from pythonfmu3 import (
    Boolean,
    Fmi3Causality,
    Fmi3Slave,
    Fmi3Status,
    Fmi3StepResult,
    Fmi3Variability,
    Float64,
    Int32,
    String,
)
from pythonfmu3.default_experiment import DefaultExperiment
from pythonfmu3.enums import Fmi3Initial
from pythonfmu3.modelexchange import ModelExchange
from pythonfmu3.unit import Unit

from tubular_dea_fmu.calls import BOTH
from tubular_dea_fmu.instance import StepRejected, TubularDEAModel
from tubular_dea_fmu.variables import (DEFAULT_EXPERIMENT, DEPENDENCIES, DESCRIPTION, STATES, UNITS, VARIABLES, VERSION,
                                     state_nominals)

_KINDS = {"real": Float64, "string": String, "boolean": Boolean, "integer": Int32}
_OUT_GETTERS = {"phi": "phi_out"}


class TubularDEA(Fmi3Slave, ModelExchange):
    author = "tubular-dea project"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = DESCRIPTION
        self.license = "MIT"
        self.version = VERSION
        # the interface (patch 8 of the rebuilt wrapper); None (the phase alone checked) from another wrapper
        interface = kwargs.get("interface")
        self.model = TubularDEAModel(interface if interface in BOTH else None)
        self.model.resources = self.resources
        self.model.report = lambda message: self.log(message, Fmi3Status.error)
        self.time = 0.0
        self.default_experiment = DefaultExperiment(**DEFAULT_EXPERIMENT)
        self.register_units([Unit(name, **exps) for name, exps in UNITS.items()
                             if any(v.unit == name for v in VARIABLES)])
        # FMI 3.0 requires the independent variable.
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, unit="s",
                                       description="Simulation time", getter=lambda: self.time))
        vr = {}
        for var in VARIABLES:
            vr[var.name] = len(self.vars)
            self._register(var, vr)

    def _register(self, var, vr):
        model = self.model
        attr = _OUT_GETTERS.get(var.name, var.name)
        kw = dict(
            causality=getattr(Fmi3Causality, var.causality),
            variability=getattr(Fmi3Variability, var.variability),
            description=var.description,
        )
        if var.derivative_of:
            i = STATES.index(var.derivative_of)
            kw["getter"] = lambda i=i: self._derivatives()[i]
            kw["derivative"] = vr[var.derivative_of]
        elif var.causality == "output":
            kw["getter"] = model.getter(attr)
            if var.name in STATES:  # pythonfmu3 needs a setter here; states are set by set_continuous_states
                kw["setter"] = lambda value, n=var.name: self._refuse(
                    f"{n} is an output: it cannot be set (in model exchange, set the states with "
                    f"fmi3SetContinuousStates); refused, nothing changed")
        else:
            kw["getter"] = model.getter(attr)
            kw["setter"] = lambda value, n=var.name: self._refuse(model.set_variable(n, value))
        if var.causality == "parameter":
            kw["initial"] = Fmi3Initial.exact
        if var.unit and var.kind == "real":
            kw["unit"] = var.unit
        self.register_variable(_KINDS[var.kind](var.name, **kw))

    def to_xml(self, model_options=dict()):
        """pythonfmu3's description, with the dependencies of outputs and derivatives (value references
        of states and inputs, tubular_dea_fmu.variables.DEPENDENCIES): no false direct feedthrough from u to x1."""
        root = super().to_xml(model_options)
        vr = {v.name: v.value_reference for v in self.vars.values()}
        name = {r: n for n, r in vr.items()}
        for el in root.find("ModelStructure"):
            if el.tag in ("Output", "ContinuousStateDerivative"):
                el.set("dependencies", " ".join(str(vr[d]) for d in DEPENDENCIES[name[int(el.get("valueReference"))]]))
        bounds = {v.name: (v.min, v.max) for v in VARIABLES}
        for el in root.find("ModelVariables"):  # the table's min and max: the parameters' bounds
            low, high = bounds.get(el.get("name"), (None, None))
            if low is not None:
                el.set("min", repr(low))
            if high is not None:
                el.set("max", repr(high))
            if el.get("start") == "inf":  # xs:double spells it INF
                el.set("start", "INF")
        return root

    @staticmethod
    def _refuse(why):
        """A refused call: raised, which the rebuilt wrapper (tubular_dea_build/pythonfmu3_patch.py) answers with
        fmi3Error, the instance usable."""
        if why:
            raise ValueError(why)

    # -- FMI calls: each asks the table first (calls.py; what the wrapper answers itself: the docstring) -------
    def _check(self, call):
        """Raise the refusal (fmi3Error through the rebuilt wrapper) when ``call`` is refused now."""
        why = self.model.check_call(call)
        if why is not None:
            raise ValueError(why)

    def enter_initialization_mode(self):
        self._check("fmi3EnterInitializationMode")
        self.model.enter_initialization()

    def terminate(self):
        self._check("fmi3Terminate")
        self.model.terminate()

    def get_float64(self, vrs):  # the hot path: the OK path one set lookup (TubularDEAModel.allowed)
        if "fmi3GetFloat64" not in self.model.allowed:
            self._check("fmi3GetFloat64")  # after a refused initialization: Error, the values NaN (patch 7)
        return Fmi3Slave.get_float64(self, vrs)

    def get_int32(self, vrs):
        self._check("fmi3GetInt32")
        return super().get_int32(vrs)

    def get_int64(self, vrs):
        self._check("fmi3GetInt64")
        return super().get_int64(vrs)

    def get_uint64(self, vrs):
        self._check("fmi3GetUInt64")
        return super().get_uint64(vrs)

    def get_boolean(self, vrs):
        self._check("fmi3GetBoolean")
        return super().get_boolean(vrs)

    def get_string(self, vrs):
        self._check("fmi3GetString")
        return super().get_string(vrs)

    def set_float64(self, vrs, values):
        if "fmi3SetFloat64" not in self.model.allowed:
            self._check("fmi3SetFloat64")
        Fmi3Slave.set_float64(self, vrs, values)

    def set_int32(self, vrs, values):
        self._check("fmi3SetInt32")
        super().set_int32(vrs, values)

    def set_int64(self, vrs, values):
        self._check("fmi3SetInt64")
        super().set_int64(vrs, values)

    def set_uint64(self, vrs, values):
        self._check("fmi3SetUInt64")
        super().set_uint64(vrs, values)

    def set_boolean(self, vrs, values):
        self._check("fmi3SetBoolean")
        super().set_boolean(vrs, values)

    def set_string(self, vrs, values):
        self._check("fmi3SetString")
        super().set_string(vrs, values)

    def exit_initialization_mode(self):
        self._check("fmi3ExitInitializationMode")
        error = self.model.try_initialize()
        for note in self.model.notes:
            self.log(note, Fmi3Status.ok)
        for warning in self.model.warnings:
            self.log(warning, Fmi3Status.warning)
        if error:
            self.log(error, Fmi3Status.error)
            self._refuse(error)

    def do_step(self, current_time, step_size):
        why = None if "fmi3DoStep" in self.model.allowed else self.model.check_call("fmi3DoStep")
        if why is not None:
            self.log(why, Fmi3Status.error)
            return Fmi3StepResult(status=Fmi3Status.error)
        try:
            self.model.step(current_time, step_size)
        except StepRejected as exc:
            if exc.error:
                self.log(str(exc), Fmi3Status.error)
                return Fmi3StepResult(status=Fmi3Status.error)
            self.log(str(exc), Fmi3Status.discard)
            return Fmi3StepResult(status=Fmi3Status.discard, terminateSimulation=exc.terminal)
        return Fmi3StepResult()

    # model exchange
    def set_time(self, time):
        self._check("fmi3SetTime")
        self.time = time
        self.model.time = time

    def set_continuous_states(self, values):
        self._check("fmi3SetContinuousStates")
        self._refuse(self.model.set_states(values))

    def get_continuous_states(self):
        self._check("fmi3GetContinuousStates")
        return super().get_continuous_states()

    def get_number_of_continuous_states(self):
        self._check("fmi3GetNumberOfContinuousStates")
        return super().get_number_of_continuous_states()

    def get_number_of_event_indicators(self):
        self._check("fmi3GetNumberOfEventIndicators")
        return super().get_number_of_event_indicators()

    def get_event_indicators(self):
        self._check("fmi3GetEventIndicators")
        return super().get_event_indicators()

    def update_discrete_states(self):
        self._check("fmi3UpdateDiscreteStates")
        return super().update_discrete_states()

    def _derivatives(self):
        """The derivatives, or raised (Error for a getter, Discard with NaN for the array: the rebuilt
        wrapper, tubular_dea_build/pythonfmu3_patch.py) where the state is outside the model's domain."""
        model = self.model
        model.domain_message = None
        der = model.derivatives()
        if model.domain_message:
            raise ValueError(model.domain_message)
        return der

    def get_continuous_state_derivatives(self):
        self._check("fmi3GetContinuousStateDerivatives")  # Error, the array NaN (patch 6)
        return self._derivatives()

    def get_nominals_of_continuous_states(self, size):
        self._check("fmi3GetNominalsOfContinuousStates")
        return state_nominals(self.model.L)[:size]

    def _get_fmu_state(self):
        self._check("fmi3GetFMUState")
        return {"model": self.model.get_state(), "time": self.time}

    def _set_fmu_state(self, state):
        self._check("fmi3SetFMUState")
        if not isinstance(state, dict) or "time" not in state:
            self._refuse("setFMUState: not a state of this FMU: refused")
        self._refuse(self.model.set_state(state["model"]))
        self.time = state["time"]
