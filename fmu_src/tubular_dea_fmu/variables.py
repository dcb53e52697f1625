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
from tubular_dea.dynamics import STATES as BASE_STATES
from tubular_dea.generated.lumped import DEPENDENCIES as GENERATED_DEPENDENCIES
from tubular_dea.dynamics import branch_states
from tubular_dea.params import BRANCHES, LOWER_BOUNDS, NUMERICS_RANGES, TABLE3, UPPER_BOUNDS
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
    "1/s": dict(s=-1),
    "Pa": dict(kg=1, m=-1, s=-2),
    "F/m": dict(kg=-1, m=-3, s=4, A=2),
    "F": dict(kg=-1, m=-2, s=4, A=2),
    "C": dict(s=1, A=1),
    "A": dict(A=1),
    "Ohm": dict(kg=1, m=2, s=-3, A=-2),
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
    min: float | None = None  # the modelDescription's min; min_strict: the value itself is refused too
    max: float | None = None
    min_strict: bool = False


#: The FMUs' continuous states: the core's (x1, v, phi) and two per viscoelastic branch, all three
#: declared (the number of states is fixed by the modelDescription); a branch that is off (visco_G = 0)
#: keeps its states where initialization put them (derivative 0).
STATE_SPECS = BASE_STATES + tuple(spec for n in range(1, len(BRANCHES) + 1) for spec in branch_states(n))


def _state_vars():
    """The continuous states' output variables, from the core's declaration (tubular_dea.dynamics.STATES)."""
    return tuple(Var(s.name, "real", "output", "continuous", None, s.unit, s.description) for s in STATE_SPECS)


def _derivative_vars():
    """Model exchange: the derivative of each declared state."""
    return tuple(Var(f"der_{s.name}", "real", "local", "continuous", None, s.derivative_unit,
                     f"Derivative of {s.name}", derivative_of=s.name, me_only=True) for s in STATE_SPECS)


def _physical(name, description):
    low, strict = LOWER_BOUNDS[name]
    # FMI's min is inclusive: a bound the value itself may not reach is said in the description too
    text = f"{description} (> {low:g}: {low:g} itself is refused)" if strict else f"{description} (>= {low:g})"
    return Var(name, "real", "parameter", "fixed", getattr(TABLE3, name), PARAMETER_UNITS[name], text,
               min=low, min_strict=strict, max=UPPER_BOUNDS.get(name))


def _numerics(name, start, description):
    low, high = NUMERICS_RANGES[name]
    return Var(name, "real", "parameter", "fixed", start, "1", description, min=low, max=high)


P = TABLE3
VARIABLES = (
    # inputs
    Var("u", "real", "input", "continuous", 0.0, "V", "Amplifier voltage command (the RC circuit's input, eq 31)"),
    Var("F_ext", "real", "input", "continuous", 0.0, "N",
        "External force on the bottom disk, positive downward (taps, disturbances)"),
    # outputs: the continuous states (declared in the core), then what is computed from them
    *_state_vars(),
    Var("F_el", "real", "output", "continuous", None, "N",
        "Axial force of the membrane's equilibrium network (with the voltage) on the bottom disk, upward (0 when "
        "slack); the disk sees max(0, F_el + F_visc)"),
    Var("F_visc", "real", "output", "continuous", None, "N",
        "Axial force of the viscoelastic branches on the bottom disk, upward (0 when every visco_G is 0 or the "
        "branches are relaxed; negative when they push, after a long hold at a larger stretch)"),
    Var("stretch", "real", "output", "continuous", None, "1", "End-to-end stretch x1/L"),
    Var("r_min", "real", "output", "continuous", None, "m",
        "Smallest radius of the tube (R for the cylinder model); computed only when read"),
    Var("C_mem", "real", "output", "continuous", None, "F",
        "Capacitance of the deformed membrane wall, (2 pi eps/(H R)) * integral of r^2 lambda1^2 dX over the "
        "shape of the shape model at (x1, phi) (cylinder: 2 pi eps R L (x1/L)^2/H)"),
    Var("Q_mem", "real", "output", "continuous", None, "C", "Charge on the membrane, C_mem * phi"),
    Var("I_amp", "real", "output", "continuous", None, "A",
        "Current drawn from the amplifier: (u - phi)/R_series with electrical_model = charge (the membrane's "
        "charging current plus its leakage); with rc and ideal the charging current dQ_mem/dt (ideal: at the "
        "voltage held over a step)"),
    Var("n_shape_solves", "integer", "output", "discrete", None, None,
        "Number of shape solves (eqs 21-24) so far: 0 when no effect needs the shape"),
    # physical parameters (Table 3 preset)
    _physical("R", "Undeformed tube radius (and the disks' radius)"),
    _physical("H", "Undeformed membrane thickness"),
    _physical("L", "Undeformed membrane length between the disks"),
    _physical("mu", "Shear modulus (neo-Hookean, eq 17): with viscoelastic branches the equilibrium (long-term) "
              "modulus"),
    _physical("eps", "Permittivity of the membrane"),
    _physical("m", "Moving mass: the load on the bottom disk"),
    _physical("c", "Lumped viscous damping of the disk (eq 30)"),
    _physical("tau", "RC time constant of the circuit (eq 31)"),
    _physical("g", "Gravitational acceleration"),
    _physical("R_series", "Series resistance from the amplifier to the membrane (electrical_model = charge); the "
              "default gives eq 31's tau at Table 3's 2 kV rest point"),
    _physical("R_leak", "Leakage resistance through the membrane (electrical_model = charge); INF, the default: "
              "no leakage"),
    *(v for n, (G, tau) in enumerate(BRANCHES, start=1) for v in (
        _physical(G, f"Modulus of viscoelastic (Maxwell) branch {n}, Wang et al. 2016; 0 switches it off"),
        _physical(tau, f"Relaxation time of viscoelastic branch {n}"))),
    # structural parameters
    Var("shape_model", "string", "parameter", "fixed", "surrogate", None,
        "Membrane spring: " + ", ".join(SHAPE_MODELS) + " (cylinder: eq 34, the paper's linearization; uniaxial: "
        "free uniaxial state; surrogate: table of exact solutions for L/R in [2, 20], the default; exact: full "
        "shape, eqs 21-24, solved at every call, in the Python FMUs only)"),
    Var("electrical_model", "string", "parameter", "fixed", "rc", None,
        "rc: tau dphi/dt = u - phi (eq 31); ideal: phi = u; charge: dQ_mem/dt = (u - phi)/R_series - phi/R_leak "
        "with Q_mem = C_mem phi (the membrane's charge through the series resistance)"),
    # initialization and numerics
    Var("init_equilibrium", "boolean", "parameter", "fixed", True, None,
        "Start at the static equilibrium for the initial inputs (else from x1_0, v_0, phi_0)"),
    Var("x1_0", "real", "parameter", "fixed", P.L, "m", "Initial x1 when init_equilibrium is false"),
    Var("v_0", "real", "parameter", "fixed", 0.0, "m/s", "Initial v when init_equilibrium is false"),
    Var("phi_0", "real", "parameter", "fixed", 0.0, "V", "Initial phi when init_equilibrium is false"),
    _numerics("cs_tolerance", 1e-8, "Co-simulation: relative tolerance of the internal Dormand-Prince 5(4) integration"),
    _numerics("shape_rtol", 1e-10, "Exact shape model: tolerance of the shape solver (Chebyshev coefficient tail)"),
    # model exchange derivatives
    *_derivative_vars(),
)

PHYSICAL = ("R", "H", "L", "mu", "eps", "m", "c", "tau", "g", "R_series", "R_leak", *(n for b in BRANCHES for n in b))

#: Direct dependencies of each output and derivative on the states and inputs (ModelStructure): taken from
#: the lumped model's expressions (tubular_dea_build/lumped.py, their free symbols; the generated module's
#: DEPENDENCIES), so that the modelDescription cannot drift from the equations. electrical_model is a
#: structural parameter: with ``ideal`` phi follows u, so phi, F_el and r_min list u too (the union over the
#: electrical models); x1, v and stretch never depend on an input directly, so a host sees no algebraic loop
#: when it feeds x1 back to u. n_shape_solves is a counter: no dependency.
DEPENDENCIES = {**GENERATED_DEPENDENCIES, "n_shape_solves": ()}
INPUTS = tuple(v.name for v in VARIABLES if v.causality == "input")
STATES = tuple(s.name for s in STATE_SPECS)
COMPUTED = ("phi_out", "F_el", "F_visc", "stretch", "r_min", "C_mem", "Q_mem", "I_amp", "n_shape_solves")  # outputs computed when read
PARAMETERS = tuple(v.name for v in VARIABLES if v.causality == "parameter")
#: The largest x1 a model-exchange importer may set, in lengths L: beyond it the tube is no tube.
X1_MAX_IN_L = 100.0
#: The largest branch state (a1, a3) a model-exchange importer may set: relaxed at the largest stretch
#: (6: params.STRETCH_MAX) a3 is 36; beyond 1e3 a state is no deformation of the tube.
BRANCH_STATE_MAX = 1e3
#: Co-simulation: the host's communication point must be the FMU's time (the end of its last step, or of the
#: state set) within this, in s, or this fraction of the time past 1 s: a host that adds its steps up and one
#: that multiplies them differ by far less; NaN, -1 or 1e300 at t = 0 is refused (issue 37, item 3).
COMMUNICATION_POINT_TOL = 1e-9


def xml_real(x) -> str:
    """A real as the modelDescription writes it (xs:double: INF and -INF, not Python's inf)."""
    x = float(x)
    return "INF" if x == float("inf") else "-INF" if x == -float("inf") else repr(x)


def state_nominals(L):
    """The states' nominal values for a tube of length L (tubular_dea.dynamics.STATES: x1 in L, v in L per
    0.1 s, phi 1 kV): model exchange, an integrator's absolute tolerances scale with them."""
    return [s.nominal_in_L * L + s.nominal_abs for s in STATE_SPECS]


SURROGATE_TABLE = "surrogate_table.npz"  # in the FMU's resources, built by build_fmu.py
VERSION = __version__

DEFAULT_EXPERIMENT = dict(start_time=0.0, stop_time=2.0, step_size=1e-3, tolerance=1e-8)

DESCRIPTION = (
    "Dielectric elastomer tubular actuator: a hanging mass on a neo-Hookean tube driven through an "
    "RC circuit (physics-lumped model, eqs 27-31 made consistent). SI units."
)


