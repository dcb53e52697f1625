"""Parameter sets of the tubular actuator, in SI units.

Two presets follow the paper's two setups:

* :data:`TABLE3` -- the dynamic experiments of section 3.3: Table 3
  geometry (R = 8.2 mm, H = 0.52 mm, L = 80 mm), mu = 76 500 Pa,
  eps = 5.6234e-11 F/m, a load of 20.04 g.
* :data:`TABLE1` -- the quasi-static validation of section 2.3: Table 1
  geometry (R = 20.66 mm, H = 1 mm, L = 78 mm) and the same 20.04 g load.

The paper prints no shear modulus for Table 1. It reports the strain the
20.04 gf load produced (3.846 %, 78 mm to 81 mm); the shear modulus is the
paper's own calibration input, so the preset takes the value for which the
full shape equations (eqs 21-24) give that strain at 0 V: 13 209 Pa
(``tubular_dea.shape.calibrate_mu`` recomputes it). The uniform
cylinder approximation would need 10.4 kPa (see ``docs/paper-notes.md``).

Damping and the RC time constant are not printed as physical values either.
The fit of eqs 38-39 gives the damping rate -f2 = c/m = 12.4962 1/s and
1/RC = 3.5038 1/s; the presets take c = 12.4962 * m and tau = 1/3.5038 s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from .generated import lumped as K

#: Standard gravity, m/s^2.
G0 = 9.80665

#: Supported aspect ratios L/R of the shape solver (outside, the boundary
#: layers either fill the tube or need more collocation points than allowed).
#: Every shape model is held to it: below, the tube is a ring between its disks,
#: which none of the approximations (eq 34, the free uniaxial state) describe.
ASPECT_RATIO_RANGE = (0.1, 40.0)

#: Largest wall thickness against the radius, H/R. The model is a membrane
#: (eqs 7-20): plane stress, no bending, and a wall thin enough that the field
#: is Phi/H across it (eq 16, the parallel-plate capacitor of appendix A). The
#: cylindrical capacitor's field differs from Phi/H by about H/(2R) at the
#: wall's mid-surface: 10 % at H/R = 0.2, the bound. Table 3 has H/R = 0.063,
#: Table 1 0.048.
H_OVER_R_MAX = 0.2

#: Largest stretch x1/L an initial state may have. VHB's polymer chains lock near a stretch of 6 (the
#: Arruda-Boyce locking stretch of Wang et al., J. Mech. Phys. Solids 95, 2016: 5.99); a neo-Hookean
#: membrane says nothing beyond it, and an equilibrium there is a unit mistake (a load in grams: stretch
#: 96) sooner than an experiment. The cylinder at 99 % of its voltage limit rests at 5.18.
STRETCH_MAX = 6.0

#: SI unit of each physical parameter.
UNITS = {"R": "m", "H": "m", "L": "m", "mu": "Pa", "eps": "F/m", "m": "kg", "c": "N.s/m", "tau": "s",
         "g": "m/s2", "R_series": "Ohm", "R_leak": "Ohm", "visco_G1": "Pa", "visco_tau1": "s",
         "visco_G2": "Pa", "visco_tau2": "s", "visco_G3": "Pa", "visco_tau3": "s"}

#: The viscoelastic (Maxwell) branches' parameters, (G_n, tau_n) for n = 1, 2, 3
#: (:mod:`tubular_dea.viscoelastic`); G_n = 0, the default, switches branch n off.
BRANCHES = (("visco_G1", "visco_tau1"), ("visco_G2", "visco_tau2"), ("visco_G3", "visco_tau3"))

#: Lower bound of each physical parameter, (bound, strict): c, g and the branches' moduli may be 0, the
#: others (the relaxation times too) must be > 0.
#: The FMUs' variable table carries them as ``min`` (tubular_dea_fmu.variables), the native FMUs' check
#: is generated from it.
LOWER_BOUNDS = {n: (0.0, n not in ("c", "g", *(G for G, _ in BRANCHES))) for n in UNITS}

#: Upper bound of the moduli, Pa (the bound itself allowed): 1 GPa, far above any elastomer's shear modulus
#: (VHB 4910 about 50 kPa, the stiffest silicones about 1 MPa); above it a value is a unit mistake sooner
#: than a material, and a co-simulation step at 1e12 Pa answered OK with a wrong trajectory (issue 37).
MODULUS_MAX = 1e9
UPPER_BOUNDS = {n: MODULUS_MAX for n in ("mu", *(G for G, _ in BRANCHES))}

#: Parameters whose +inf is a value, not an error: R_leak = inf (the default) is no leakage at all.
INFINITE_MEANS_NONE = ("R_leak",)

#: Ranges of the numerical parameters: the stepper's relative tolerance (below 1e-14 the error estimate
#: is rounding; above 1e-2 the sub-steps say nothing) and the exact shape solver's (its Chebyshev tail
#: cannot go below 1e-14; above 1e-4 the force is no longer worth a solve).
NUMERICS_RANGES = {"cs_tolerance": (1e-14, 1e-2), "shape_rtol": (1e-14, 1e-4)}

#: Values that look like another unit, for the hint a refusal gives: name -> (below, above), each None
#: or (bound in SI, what the value then looks like, factor from it to SI). A tubular DEA's radius and
#: length are below 0.5 m and 2 m, its wall below 20 mm, its load below 10 kg; elastomers' shear moduli
#: are above 1 kPa; permittivities below 1e-9 F/m (relative permittivity below 100).
UNIT_HINTS = {
    "R": (None, (0.5, "millimetres", 1e-3)),
    "H": (None, (0.02, "millimetres", 1e-3)),
    "L": (None, (2.0, "millimetres", 1e-3)),
    "mu": ((1e3, "kilopascals", 1e3), None),
    "eps": (None, (1e-9, "a relative permittivity", 8.8541878128e-12)),
    "m": (None, (10.0, "grams", 1e-3)),
}


def unit_hints(values) -> list:
    """The likely unit mistakes in a mapping name -> value (SI expected), as sentences.

    >>> unit_hints({"R": 8.2})
    ['R = 8.2 m: the FMU takes SI units; 8.2 looks like millimetres (R = 0.0082 m)']
    """
    out = []
    for name, (low, high) in UNIT_HINTS.items():
        v = values.get(name)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v <= 0.0:
            continue
        for bound, what, factor in [b for b in (low,) if b and v < b[0]] + [b for b in (high,) if b and v > b[0]]:
            out.append(f"{name} = {v:g} {UNITS[name]}: the FMU takes SI units; {v:g} looks like {what} "
                       f"({name} = {v * factor:.6g} {UNITS[name]})")
    return out


@dataclass(frozen=True)
class Parameters:
    """Physical parameters of the actuator (SI units).

    Parameters
    ----------
    R : float
        Undeformed tube radius, m (also the disks' radius).
    H : float
        Undeformed membrane thickness, m.
    L : float
        Undeformed membrane length between the disks, m.
    mu : float
        Shear modulus, Pa (neo-Hookean, eq 17).
    eps : float
        Permittivity of the membrane, F/m.
    m : float
        Moving mass: the load hung at the bottom disk, kg.
    c : float
        Lumped viscous damping of the disk, N s/m (eq 30; c >= 0).
    tau : float
        RC time constant of the electrical circuit, s (eq 31).
    g : float
        Gravitational acceleration, m/s^2 (may be 0, not negative).
    visco_G1, visco_G2, visco_G3 : float
        Moduli of the viscoelastic Maxwell branches, Pa (>= 0; 0, the default, switches the branch
        off). ``mu`` is then the equilibrium (long-term) modulus (:mod:`tubular_dea.viscoelastic`).
    visco_tau1, visco_tau2, visco_tau3 : float
        Their relaxation times, s (> 0); the defaults are Wang et al.'s for VHB 4910.
    R_series : float
        The charge circuit's series resistance from the amplifier, Ohm (> 0;
        ``electrical_model = "charge"``, :mod:`tubular_dea.dynamics`). The default, 607.8 MOhm, is
        the paper's tau over the membrane's differential capacitance at the 2 kV rest point of
        Table 3 (full shape, 20.04 g: 469.56 pF), so that the circuit's own time constant there is
        eq 31's. It lumps the amplifier's bandwidth, not a resistor.
    R_leak : float
        Leakage resistance through the membrane, Ohm (> 0; ``inf``, the default: no leakage).
    """

    R: float = 8.2e-3
    H: float = 0.52e-3
    L: float = 80e-3
    mu: float = 76500.0
    eps: float = 5.6234e-11
    m: float = 20.04e-3
    c: float = 12.4962 * 20.04e-3
    tau: float = 1.0 / 3.5038
    g: float = G0
    visco_G1: float = 0.0
    visco_tau1: float = 0.6074
    visco_G2: float = 0.0
    visco_tau2: float = 6.56
    visco_G3: float = 0.0
    visco_tau3: float = 61.25
    R_series: float = 6.0781e8
    R_leak: float = math.inf

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"parameter {f.name} must be a real number, got {value!r}")
            also = " (or inf: none)" if f.name in INFINITE_MEANS_NONE else ""
            if not math.isfinite(value) and not (value == math.inf and also):
                raise ValueError(f"parameter {f.name} must be finite{also}, got {value!r}")
            low, strict = LOWER_BOUNDS[f.name]
            if value < low or (strict and value == low):
                raise ValueError(f"parameter {f.name} must be {'>' if strict else '>='} {low:g}{also}, got {value!r} "
                                 f"{UNITS[f.name]}")
            if value > UPPER_BOUNDS.get(f.name, math.inf):
                raise ValueError(f"parameter {f.name} = {value:g} {UNITS[f.name]} is above {UPPER_BOUNDS[f.name]:g} "
                                 f"{UNITS[f.name]}, far above any elastomer (VHB 4910: about 50 kPa): the model "
                                 f"takes SI units, Pa")
            object.__setattr__(self, f.name, float(value))
        if self.H > H_OVER_R_MAX * self.R:
            raise ValueError(f"H/R = {self.H / self.R:.4g} (H = {self.H:g} m, R = {self.R:g} m) is above "
                             f"{H_OVER_R_MAX}: the membrane model needs a wall thin against its radius "
                             "(the field Phi/H of eq 16 is then 10 % off)")

    # Derived scales -------------------------------------------------------
    @property
    def force_scale(self) -> float:
        """2 pi R H mu, N: the axial force per unit nominal stress s1/mu (eq 15; the generated kernel's)."""
        return K.scales(self.R, self.H, self.L, self.mu, self.eps)[0]

    @property
    def capacitance_scale(self) -> float:
        """2 pi eps R L / H, F: the undeformed tube's capacitance (C_mem = this times c, c = lambda^2 for the
        uniform cylinder; :mod:`tubular_dea.capacitance`)."""
        return K.scales(self.R, self.H, self.L, self.mu, self.eps)[3]

    @property
    def voltage_scale(self) -> float:
        """H sqrt(mu/eps), V: the voltage at which Phi* = 1 (section 2.1)."""
        return K.scales(self.R, self.H, self.L, self.mu, self.eps)[2]

    @property
    def weight(self) -> float:
        """m g, N: the load's weight."""
        return self.m * self.g

    @property
    def branches(self) -> tuple:
        """((n, G_n, tau_n), ...) of the branches that are on (G_n > 0), n from 1."""
        return tuple((n + 1, getattr(self, G), getattr(self, t)) for n, (G, t) in enumerate(BRANCHES)
                     if getattr(self, G) > 0.0)

    @property
    def short_time_modulus(self) -> float:
        """mu + sum of G_n, Pa: the unrelaxed modulus (every branch strained as the equilibrium network)."""
        return self.mu + sum(G for _, G, _ in self.branches)

    @property
    def k_e(self) -> float:
        """eps/(mu H^2), 1/V^2: Phi*^2 = k_e phi^2 (the generated scales', as every kernel computes e)."""
        return K.scales(self.R, self.H, self.L, self.mu, self.eps)[1]

    def e(self, phi: float) -> float:
        """Phi*^2 = eps Phi^2 / (mu H^2), the dimensionless electrostatic loading: k_e phi^2 (the generated
        scales' k_e, as every kernel computes it)."""
        return self.k_e * (phi * phi)

    def check_aspect_ratio(self) -> None:
        """Raise ValueError if L/R is outside what the shape solver supports."""
        lo, hi = ASPECT_RATIO_RANGE
        ratio = self.L / self.R
        if not lo <= ratio <= hi:
            raise ValueError(f"aspect ratio L/R = {ratio:.4g} (L = {self.L:g} m, R = {self.R:g} m) is outside "
                             f"the model's range [{lo}, {hi}]")

    def with_(self, **changes) -> "Parameters":
        """A copy with some values changed (validated again)."""
        return replace(self, **changes)


#: Section 3.3 setup (Table 3 geometry, mu = 76500 Pa, 20.04 g).
TABLE3 = Parameters()

#: Section 2.3 setup (Table 1 geometry); mu calibrated to the 3.846 % strain.
TABLE1 = Parameters(R=20.66e-3, H=1.0e-3, L=78e-3, mu=13209.0)

PRESETS = {"table3": TABLE3, "table1": TABLE1}


def preset(name: str) -> Parameters:
    """Return the preset called *name* (``"table1"`` or ``"table3"``)."""
    try:
        return PRESETS[name.lower()]
    except KeyError:
        raise ValueError(f"unknown preset {name!r}; choose one of {sorted(PRESETS)}") from None
