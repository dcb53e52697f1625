"""FMI 3.0 adapter (pythonfmu3): model exchange and co-simulation in one FMU.

Thin: the variables come from ``tubular_dea_fmu.variables.VARIABLES``, the numerics from
``tubular_dea_fmu.instance.TubularDEAModel``. Model exchange exposes the states x1, v, phi
and their derivatives; the importer integrates.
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
        self.model = TubularDEAModel()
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

    # -- FMI calls ---------------------------------------------------------------------
    def enter_initialization_mode(self):
        self.model.enter_initialization()

    def terminate(self):
        self.model.terminate()

    def exit_initialization_mode(self):
        error = self.model.try_initialize()
        for note in self.model.notes:
            self.log(note, Fmi3Status.ok)
        for warning in self.model.warnings:
            self.log(warning, Fmi3Status.warning)
        if error:
            self.log(error, Fmi3Status.error)
            self._refuse(error)

    def do_step(self, current_time, step_size):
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
        self.time = time
        self.model.time = time

    def set_continuous_states(self, values):
        self._refuse(self.model.set_states(values))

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
        return self._derivatives()

    def get_nominals_of_continuous_states(self, size):
        return state_nominals(self.model.L)[:size]

    def _get_fmu_state(self):
        return {"model": self.model.get_state(), "time": self.time}

    def _set_fmu_state(self, state):
        if not isinstance(state, dict) or "time" not in state:
            self._refuse("setFMUState: not a state of this FMU: refused")
        self._refuse(self.model.set_state(state["model"]))
        self.time = state["time"]
