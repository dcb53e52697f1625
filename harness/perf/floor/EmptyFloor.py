"""The cost floor of a Python FMU: one input, one output, a do_step that does nothing (pythonfmu)."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from tubular_dea_fmu.host import release_export_library_at_exit

release_export_library_at_exit(__file__, "linux64", "EmptyFloor")  # as the tubular DEA FMU: a clean exit


class EmptyFloor(Fmi2Slave):
    description = "Empty FMU: the per-call floor of the pythonfmu wrapper"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous))
        self.register_variable(Real("y", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous))

    def do_step(self, current_time, step_size):
        return True
