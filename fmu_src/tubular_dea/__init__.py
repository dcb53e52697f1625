"""Physics core of the tubular dielectric elastomer actuator.

Pure numpy/scipy; no FMI import. Modules, one concept each:

* :mod:`~tubular_dea.params` -- parameters in SI units and the paper's presets;
* :mod:`~tubular_dea.material` -- hyperelastic dielectric stresses (eqs 17-20);
* :mod:`~tubular_dea.shape` -- the shape boundary value problem (eqs 21-26);
* :mod:`~tubular_dea.springs` -- F_el(x1, phi) for each shape model;
* :mod:`~tubular_dea.surrogate` -- the tabulated exact spring;
* :mod:`~tubular_dea.dynamics` -- the lumped model and its linearization (eqs 27-37);
* :mod:`~tubular_dea.errors` -- the limits of the model's domain.
"""
from .dynamics import DynamicModel, Linearization, analytic_linearization
from .errors import (
    ConvergenceError,
    DomainError,
    NoPositiveRootError,
    PullInError,
    ShapeFamilyEndError,
    SlackMembraneError,
)
from .params import TABLE1, TABLE3, Parameters, preset
from .shape import ShapeSolution, ShapeSolver
from .springs import CylinderSpring, ExactSpring, UniaxialSpring, make_spring
from .surrogate import SurrogateSpring  # eager: an FMU's unzip folder may be gone when a later instance needs it

__version__ = "0.1.0"

__all__ = [
    "ConvergenceError", "CylinderSpring", "DomainError", "DynamicModel", "ExactSpring",
    "Linearization", "NoPositiveRootError", "Parameters", "PullInError", "ShapeFamilyEndError",
    "ShapeSolution", "ShapeSolver", "SlackMembraneError", "SurrogateSpring", "TABLE1", "TABLE3", "UniaxialSpring",
    "analytic_linearization", "make_spring", "preset",
]
