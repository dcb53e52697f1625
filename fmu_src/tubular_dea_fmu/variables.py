"""The one declarative table of the FMUs' variables, and what is declared beside it.

:data:`VARIABLES` (name, type, causality, variability, start, unit, limits,
description) feeds every FMU: both Python adapters register exactly these,
and the native FMUs' modelDescriptions and C header (``dea_variables.h``)
are generated from them (:mod:`tubular_dea_build.native`). Also here: the
units, the direct dependencies (ModelStructure), the continuous states and
their nominals, the default experiment.
"""
from __future__ import annotations

from dataclasses import dataclass

from tubular_dea import SHAPE_MODELS, __version__
from tubular_dea.params import TABLE3
from tubular_dea.params import UNITS as PARAMETER_UNITS

UNITS = {
    # name: SI base-unit exponents (kg, m, s, A)
    "m": dict(m=1),
    "m/s": dict(m=1, s=-1),
    "m/s2": dict(m=1, s=-2),
    "kg": dict(kg=1),
    "s": dict(s=1),
    "N": dict(kg=1, m=1, s=-2),
    "N.s/m": dict(kg=1, s=-1),
    "V": dict(kg=1, m=2, s=-3, A=-1),
    "V/s": dict(kg=1, m=2, s=-4, A=-1),
    "Pa": dict(kg=1, m=-1, s=-2),
    "F/m": dict(kg=-1, m=-3, s=4, A=2),
    "1": dict(),
}


@dataclass(frozen=True)
class Var:
    """One FMU variable. ``kind`` is real, string, boolean or integer."""

    name: str
    kind: str
    causality: str  # parameter, input, output, local
    variability: str  # fixed, continuous, discrete
    start: object
    unit: str | None
    description: str
    derivative_of: str | None = None  # model exchange: the state this is the derivative of
    me_only: bool = False


P = TABLE3
VARIABLES = (
    # inputs
    Var("u", "real", "input", "continuous", 0.0, "V", "Amplifier voltage command (the RC circuit's input, eq 31)"),
    Var("F_ext", "real", "input", "continuous", 0.0, "N",
        "External force on the bottom disk, positive downward (taps, disturbances)"),
    # outputs (x1, v, phi are the continuous states)
    Var("x1", "real", "output", "continuous", None, "m",
        "Position of the bottom disk below the top disk (z(L)); state"),
    Var("v", "real", "output", "continuous", None, "m/s", "Velocity of the bottom disk, positive downward; state"),
    Var("phi", "real", "output", "continuous", None, "V",
        "Voltage across the membrane; state with electrical_model = rc, equal to u with ideal"),
    Var("F_el", "real", "output", "continuous", None, "N",
        "Axial force of the membrane on the bottom disk, upward (0 when the membrane is slack)"),
    Var("stretch", "real", "output", "continuous", None, "1", "End-to-end stretch x1/L"),
    Var("r_min", "real", "output", "continuous", None, "m",
        "Smallest radius of the tube (R for the cylinder model); computed only when read"),
    Var("n_shape_solves", "integer", "output", "discrete", None, None,
        "Number of shape solves (eqs 21-24) so far: 0 when no effect needs the shape"),
    # physical parameters (Table 3 preset)
    Var("R", "real", "parameter", "fixed", P.R, PARAMETER_UNITS["R"], "Undeformed tube radius (and the disks' radius)"),
    Var("H", "real", "parameter", "fixed", P.H, PARAMETER_UNITS["H"], "Undeformed membrane thickness"),
    Var("L", "real", "parameter", "fixed", P.L, PARAMETER_UNITS["L"], "Undeformed membrane length between the disks"),
    Var("mu", "real", "parameter", "fixed", P.mu, PARAMETER_UNITS["mu"], "Shear modulus (neo-Hookean, eq 17)"),
    Var("eps", "real", "parameter", "fixed", P.eps, PARAMETER_UNITS["eps"], "Permittivity of the membrane"),
    Var("m", "real", "parameter", "fixed", P.m, PARAMETER_UNITS["m"], "Moving mass: the load on the bottom disk"),
    Var("c", "real", "parameter", "fixed", P.c, PARAMETER_UNITS["c"], "Lumped viscous damping of the disk (eq 30)"),
    Var("tau", "real", "parameter", "fixed", P.tau, PARAMETER_UNITS["tau"], "RC time constant of the circuit (eq 31)"),
    Var("g", "real", "parameter", "fixed", P.g, PARAMETER_UNITS["g"], "Gravitational acceleration"),
    # structural parameters
    Var("shape_model", "string", "parameter", "fixed", "surrogate", None,
        "Membrane spring: " + ", ".join(SHAPE_MODELS) + " (cylinder: eq 34, the paper's linearization; uniaxial: "
        "free uniaxial state; surrogate: table of exact solutions for L/R in [2, 20], the default; exact: full "
        "shape, eqs 21-24, solved at every call)"),
    Var("electrical_model", "string", "parameter", "fixed", "rc", None,
        "rc: tau dphi/dt = u - phi; ideal: phi = u"),
    # initialization and numerics
    Var("init_equilibrium", "boolean", "parameter", "fixed", True, None,
        "Start at the static equilibrium for the initial inputs (else from x1_0, v_0, phi_0)"),
    Var("x1_0", "real", "parameter", "fixed", P.L, "m", "Initial x1 when init_equilibrium is false"),
    Var("v_0", "real", "parameter", "fixed", 0.0, "m/s", "Initial v when init_equilibrium is false"),
    Var("phi_0", "real", "parameter", "fixed", 0.0, "V", "Initial phi when init_equilibrium is false"),
    Var("cs_tolerance", "real", "parameter", "fixed", 1e-8, "1",
        "Co-simulation: relative tolerance of the internal Dormand-Prince 5(4) integration"),
    Var("shape_rtol", "real", "parameter", "fixed", 1e-10, "1",
        "Exact shape model: tolerance of the shape solver (Chebyshev coefficient tail)"),
    # model exchange derivatives
    Var("der_x1", "real", "local", "continuous", None, "m/s", "Derivative of x1", derivative_of="x1", me_only=True),
    Var("der_v", "real", "local", "continuous", None, "m/s2", "Derivative of v", derivative_of="v", me_only=True),
    Var("der_phi", "real", "local", "continuous", None, "V/s", "Derivative of phi", derivative_of="phi", me_only=True),
)

PHYSICAL = ("R", "H", "L", "mu", "eps", "m", "c", "tau", "g")

#: Direct dependencies of each output and derivative on the states and inputs (ModelStructure).
#: electrical_model is a structural parameter: with ``ideal`` phi follows u, so phi, F_el and r_min
#: list u too (conservative for ``rc``); x1, v and stretch never depend on an input directly, so a
#: host sees no algebraic loop when it feeds x1 back to u.
DEPENDENCIES = {
    "x1": ("x1",), "v": ("v",), "phi": ("phi", "u"), "F_el": ("x1", "phi", "u"), "stretch": ("x1",),
    "r_min": ("x1", "phi", "u"), "n_shape_solves": (),
    "der_x1": ("v",), "der_v": ("x1", "v", "phi", "u", "F_ext"), "der_phi": ("phi", "u"),
}
INPUTS = tuple(v.name for v in VARIABLES if v.causality == "input")
STATES = ("x1", "v", "phi")
COMPUTED = ("phi_out", "F_el", "stretch", "r_min", "n_shape_solves")  # outputs computed when read
PARAMETERS = tuple(v.name for v in VARIABLES if v.causality == "parameter")
#: The largest x1 a model-exchange importer may set, in lengths L: beyond it the tube is no tube.
X1_MAX_IN_L = 100.0
#: Nominal values of the states (model exchange: an integrator's absolute tolerances scale with them):
#: x1 in L, v in L per 0.1 s, phi in V. pythonfmu3's default, 1 for all three, asked CVode for 1e-4 V
#: on a membrane at kilovolts.
NOMINAL_V_IN_L, NOMINAL_PHI = 10.0, 1000.0


def state_nominals(L):
    """Nominal x1 (m), v (m/s), phi (V) for a tube of length L."""
    return [L, NOMINAL_V_IN_L * L, NOMINAL_PHI]
SURROGATE_TABLE = "surrogate_table.npz"  # in the FMU's resources, built by build_fmu.py
VERSION = __version__

DEFAULT_EXPERIMENT = dict(start_time=0.0, stop_time=2.0, step_size=1e-3, tolerance=1e-8)

DESCRIPTION = (
    "Dielectric elastomer tubular actuator: a hanging mass on a neo-Hookean tube driven through an "
    "RC circuit (physics-lumped model, eqs 27-31 made consistent). SI units."
)


