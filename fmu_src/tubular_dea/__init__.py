"""Physics core of the tubular dielectric elastomer actuator.

Pure numpy/scipy; no FMI import. Modules, one concept each:

* :mod:`~tubular_dea.params` -- parameters in SI units and the paper's presets;
* :mod:`~tubular_dea.material` -- hyperelastic dielectric stresses (eqs 17-20);
* :mod:`~tubular_dea.shape` -- the shape boundary value problem (eqs 21-26), over
  :mod:`~tubular_dea.chebyshev` and :mod:`~tubular_dea.collocation`, with
  :mod:`~tubular_dea.force_control`, :mod:`~tubular_dea.pull_in` and
  :mod:`~tubular_dea.closed_form`;
* :mod:`~tubular_dea.springs` -- F_el(x1, phi) for the closed forms and the exact shape;
* :mod:`~tubular_dea.shape_factor` -- the 0-V shape factor k_s(lambda) of each spring (the viscoelastic
  branches' force on the shape models);
* :mod:`~tubular_dea.surrogate` -- the tabulated exact spring;
* :mod:`~tubular_dea.models` -- the registry of shape and electrical models;
* :mod:`~tubular_dea.dynamics` -- the lumped model and its linearization (eqs 27-37);
* :mod:`~tubular_dea.stepping` -- the plant's states and their time stepping, with
  :mod:`~tubular_dea.dormand_prince` (the tableau and the step-size control);
* :mod:`~tubular_dea.viscoelastic` -- the Maxwell branches (Wang et al. 2016) and their lumping;
* :mod:`~tubular_dea.capacitance` -- the deformed membrane's capacitance, every shape model;
* :mod:`~tubular_dea.errors` -- the limits of the model's domain;
* :mod:`~tubular_dea.generated` -- Python source generated from the core's text generators (the integrators,
  the branches' rates): ``python -m tubular_dea_build.generate`` writes it, never edit it.
"""
from .dynamics import DynamicModel, Linearization, analytic_linearization
from .errors import (
    ContactError,
    ConvergenceError,
    DomainError,
    NoPositiveRootError,
    PullInError,
    ShapeFamilyEndError,
    SlackMembraneError,
    StepInputError,
)
from .models import ELECTRICAL_MODELS, SHAPE_MODELS, make_spring
from .params import TABLE1, TABLE3, Parameters, preset
from .shape import ShapeSolution, ShapeSolver
from .springs import CylinderSpring, ExactSpring, UniaxialSpring
from .stepping import Plant, PlantState
from .surrogate import SurrogateSpring

__version__ = "0.1.0"

__all__ = [
    "ContactError", "ConvergenceError", "CylinderSpring", "DomainError", "DynamicModel", "ELECTRICAL_MODELS", "ExactSpring",
    "Linearization", "NoPositiveRootError", "Parameters", "Plant", "PlantState", "PullInError", "SHAPE_MODELS",
    "ShapeFamilyEndError", "ShapeSolution", "ShapeSolver", "SlackMembraneError", "StepInputError",
    "SurrogateSpring", "TABLE1", "TABLE3", "UniaxialSpring", "analytic_linearization", "make_spring", "preset",
]
