"""The registry of the model's choices: shape models (springs) and electrical models.

One place for the names every layer uses (the FMUs' variable table, the
scenes, the harness's command line):

* shape models, from cheapest to exact: ``cylinder`` (eq 34, the paper's
  linearization), ``uniaxial`` (free uniaxial state), ``surrogate`` (a
  table of exact solutions, :mod:`tubular_dea.surrogate`), ``exact`` (the
  full shape of eqs 21-24 at every call);
* electrical models: ``rc`` (tau dphi/dt = u - phi, eq 31), ``ideal`` (phi = u) and ``charge`` (the
  membrane's charge through a series resistance, with its stretch-dependent capacitance and any
  leakage, :mod:`tubular_dea.dynamics`).
"""
from __future__ import annotations

from .params import Parameters
from .springs import CylinderSpring, ExactSpring, UniaxialSpring
from .surrogate import SurrogateSpring

SPRINGS = {"cylinder": CylinderSpring, "uniaxial": UniaxialSpring, "surrogate": SurrogateSpring,
           "exact": ExactSpring}
SHAPE_MODELS = tuple(SPRINGS)
ELECTRICAL_MODELS = ("rc", "ideal", "charge")


def make_spring(shape_model: str, params: Parameters, **kwargs):
    """The spring F_el(x1, phi) for *shape_model* (one of :data:`SHAPE_MODELS`)."""
    try:
        cls = SPRINGS[shape_model]
    except KeyError:
        raise ValueError(f"unknown shape_model {shape_model!r}; choose one of {list(SHAPE_MODELS)}") from None
    return cls(params, **kwargs)
