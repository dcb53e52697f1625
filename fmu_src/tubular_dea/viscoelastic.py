"""Maxwell branches of a viscoelastic membrane (issue 26): the law, its lumping onto every shape model.

The elastic model (eqs 17-31) has one modulus and a fictitious damper; VHB relaxes over seconds to
minutes, and the paper's own experiments need two moduli (13.2 kPa quasi-static, Table 1; 76.5 kPa
dynamic, Table 3: ``docs/paper-notes.md``). The law here is that of Wang, Decker, Henann and Chester,
"Modeling of dielectric viscoelastomers with application to electromechanical instabilities",
J. Mech. Phys. Solids 95 (2016): an equilibrium network (here the neo-Hookean membrane of eq 17 with
mu = G_eq) in parallel with Maxwell branches n, each with an internal tensor A_n (the identity when
unstrained),

    dA_n/dt = (C^-1 - A_n) / tau_n,        sigma_n = G_n (F A_n F^T - tr(A_n C)/3 I) - p I,

C = F^T F. The parameters are ``visco_G1..3`` and ``visco_tau1..3`` (:data:`tubular_dea.params.BRANCHES`);
G_n = 0 switches branch n off: it has no states and the model is the elastic one, operation for
operation.

Cylinder kinematics (axial stretch lambda = x1/L, hoop 1, thickness 1/lambda by incompressibility):

* F = diag(lambda, 1, 1/lambda), C^-1 = diag(lambda^-2, 1, lambda^2). The evolution keeps A_n
  diagonal, A_n = diag(a1, a2, a3), and from rest a2 = 1 for ever:

      a1' = (lambda^-2 - a1) / tau_n,      a3' = (lambda^2 - a3) / tau_n.

* F A F^T = diag(lambda^2 a1, a2, a3 lambda^-2). Plane stress (sigma_33 = 0 through the wall) fixes
  the pressure, so sigma_11 = G_n (lambda^2 a1 - a3 lambda^-2); the axial force is sigma_11 on the
  current wall section 2 pi R H / lambda:

      F_n = 2 pi R H G_n (lambda a1 - a3 lambda^-3)  =  2 pi R H G_n d(psi)/d(lambda),

  with the branch's free energy per unit volume and G_n (the form of Wang et al.'s, with A_n for
  the inverse viscous stretch) psi(lambda, a) = (lambda^2 a1 + a3 lambda^-2 - ln(a1 a3) - 2)/2.
* Limits: unstrained (a1 = a3 = 1) it is 2 pi R H G_n (lambda - lambda^-3), eq 34's neo-Hookean
  cylinder at 0 V with mu = G_n; relaxed (a1 = lambda^-2, a3 = lambda^2) psi = 0 and F_n = 0. At a
  held stretch the law is linear: a(t) = a_inf + (a(0) - a_inf) exp(-t/tau_n), so
  F_n(t) = F_n(0) exp(-t/tau_n) (:func:`relax_held`).
* Passivity: d(psi)/d(a1) a1' = -(a1 lambda^2 - 1)^2 / (2 tau a1 lambda^2) <= 0, and the same for
  a3: at a held stretch the branch's energy only decreases.
* Creep under a held load is set by retardation times, not by the relaxation times: for one branch
  at small strain (a standard linear solid) tau_n (G_eq + G_n) / G_eq (:func:`retardation_time`).

The lumping onto the full shape (surrogate, exact) and the free uniaxial state. The branches'
internal tensors are really fields along the meridian; here each branch keeps the one (a1, a3) of
the cylinder kinematics of the end-to-end stretch lambda = x1/L, and its energy is scaled by the
shape model's own 0-V energy against the cylinder's:

    Psi_n = 2 pi R H L G_n rho(lambda) psi(lambda, a),   rho = W_s(lambda) / w_c(lambda),

W_s(lambda) = integral from 1 to lambda of t_s(l, 0) dl, t_s = F_el/(2 pi R H mu) the shape model's
dimensionless force at 0 V (it depends on lambda and L/R only), and w_c = (lambda - 1/lambda)^2/2 the
cylinder's (w_c' = lambda - lambda^-3). The branch's force is Psi_n's gradient:

    F_n = 2 pi R H G_n [rho(lambda) (lambda a1 - a3 lambda^-3) + rho'(lambda) psi(lambda, a)].

What is exact, for every shape model:

* the cylinder: rho = 1, Wang et al.'s law itself;
* fully relaxed (a = C^-1's entries): psi = 0 and d(psi)/d(lambda) = 0, so F_n = 0: the elastic
  model with mu = G_eq, the full shape's equilibrium included;
* unrelaxed at 0 V (a1 = a3 = 1): psi = w_c, so F_n = 2 pi R H G_n (rho w_c)' = 2 pi R H G_n t_s:
  at 0 V the neo-Hookean shape's force is proportional to mu, and the total is the elastic model's
  with mu = G_eq + sum G_n;
* passivity: rho > 0, so Psi_n decreases at a held stretch as psi does; with c = 0 the energy
  (kinetic, gravity, elastic and the branches' Psi_n) only decreases.

What is lumped: under voltage the shape of a tube whose stiffness is G_eq + sum G_n differs from
that of G_eq (the electrostatic part acts on a stiffer shape), and the true branches' fields would
follow it; here the branch force is that of the 0-V shape factor added to the elastic model's force
at the voltage. For the cylinder the electrostatic force does not depend on mu, so nothing is lost;
for the full shape the lumping shows unrelaxed under voltage, where the exact answer is the elastic
full shape at G_eq + sum G_n (every branch unstrained: the neo-Hookean membrane of that modulus). With
the VHB preset and 20.04 g (the surrogate, measured 2026-12-18) the lumped equilibrium's strain differs
from it by 4e-7 at 0 V (the table's k against its force), 0.16 % at 2 kV and 0.23 % at 4 kV for Table 3
(L/R = 9.8), 0.02 % at 2 kV and 5.5 % at 4 kV for Table 1 (L/R = 3.8); at 6 kV on Table 1 the
equilibrium network alone (e at G_eq: 5 times the unrelaxed one) goes slack where the unrelaxed tube
rests, and the lumped branches carry the load with the 0-V shape's force: the voltage's effect on the
unrelaxed short tube is then missed. Relaxed, every voltage is exact. The free uniaxial state's rho is
a closed form (W_u = lambda^2/2 + 1/lambda - 3/2: rho = lambda (lambda + 2)/(lambda + 1)^2).

A membrane carries no compression: the disk sees max(0, F_el + sum F_n) (a branch may push while the
network still pulls, after the tube was relaxed long and then shortened).

The preset :data:`VHB_4910` is Wang et al.'s fit (also used, labelled VHB 4910, in the FEniCS
examples of Stewart and Anand's coupled-theories course, example 08, with relative permittivity
4.8). Its short-time modulus, 78.78 kPa, is near the paper's dynamic 76.5 kPa (Table 3); its
long-term one, 15.36 kPa, near the 13.2 kPa the Table 1 strain needs with the full shape. Wang et
al.'s equilibrium network is Arruda-Boyce with locking stretch 5.99: at small strain about 1.02
times neo-Hookean, 3 % stiffer at stretch 2, so the neo-Hookean core stands in for it here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import BranchStateError, DomainError
from .generated import lumped as K
from .generated import branch_rates as _generated_rates
from .params import BRANCHES, Parameters
from .surrogate_table import interpolation_matrix


@dataclass(frozen=True)
class ViscoMaterial:
    """An equilibrium modulus and Maxwell branches (G_n in Pa, tau_n in s)."""

    G_eq: float
    branches: tuple  # ((G_n, tau_n), ...)
    locking_stretch: float | None = None  # of the equilibrium network (Arruda-Boyce), for reference
    eps_r: float | None = None  # relative permittivity, for reference

    @property
    def short_time_modulus(self) -> float:
        """G_eq + sum G_n, Pa: the unrelaxed modulus (every branch still strained as the network)."""
        return self.G_eq + sum(G for G, _ in self.branches)


#: VHB 4910 after Wang, Decker, Henann, Chester, J. Mech. Phys. Solids 95 (2016).
VHB_4910 = ViscoMaterial(G_eq=15.36e3, branches=((26.06e3, 0.6074), (26.53e3, 6.56), (10.83e3, 61.25)),
                         locking_stretch=5.99, eps_r=4.8)


def relaxed(lam: float) -> tuple:
    """(a1, a3) of a branch relaxed at stretch lam: C^-1's entries (its force is then 0; the generated
    kernel, :mod:`tubular_dea.generated.lumped`)."""
    return K.branch_relaxed(lam, 1.0)


def rates(lam: float, a1: float, a3: float, tau: float) -> tuple:
    """(da1/dt, da3/dt) of a branch at stretch lam (1/s): Wang et al.'s evolution on the cylinder."""
    return K.branch_cylinder(lam, a1, a3, 1.0, 0.0, 1.0 / tau)[1:]


def force(R: float, H: float, G: float, lam: float, a1: float, a3: float) -> float:
    """The branch's axial force on the cylinder, N: 2 pi R H G (lam a1 - a3 lam^-3)."""
    return K.branch_cylinder(lam, a1, a3, 1.0, K.branch_scale(R, H, G)[0], 0.0)[0]


def relax_held(lam: float, a1: float, a3: float, tau: float, t: float) -> tuple:
    """(a1, a3) after t seconds at the held stretch lam: the linear law's exact solution."""
    r1, r3 = relaxed(lam)
    decay = math.exp(-t / tau)
    return r1 + (a1 - r1) * decay, r3 + (a3 - r3) * decay


def retardation_time(G_eq: float, G: float, tau: float) -> float:
    """The creep time constant of one branch at small strain, s: tau (G_eq + G) / G_eq."""
    return tau * (G_eq + G) / G_eq


def psi(lam: float, a1: float, a3: float) -> float:
    """The branch's free energy per unit volume and G_n (dimensionless): 0 when relaxed, w_c unstrained."""
    return K.branch_energy(lam, a1, a3)[0]


def uniaxial_rho(lam: float) -> tuple:
    """(rho, rho') of the free uniaxial state: W_u/w_c = lambda (lambda + 2)/(lambda + 1)^2, 2/(lambda + 1)^3.

    W_u = integral from 1 to lambda of (l - l^-2) dl (the free uniaxial force at 0 V); below lambda = 1
    (a shortened, slack tube) the factor keeps its value at 1 (3/4) and slope 0.
    """
    if lam < 1.0:
        return 0.75, 0.0
    return K.uniaxial_rho(lam)[:2]


def with_material(params: Parameters, material: ViscoMaterial) -> Parameters:
    """``params`` with a material's equilibrium modulus as mu and its branches (the geometry, mass,
    permittivity, damping and circuit kept): e.g. ``with_material(TABLE1, VHB_4910)``."""
    if len(material.branches) > len(BRANCHES):
        raise ValueError(f"the model has {len(BRANCHES)} branches, the material {len(material.branches)}")
    values = {"mu": material.G_eq}
    for (G_name, tau_name), (G, tau) in zip(BRANCHES, material.branches):
        values[G_name], values[tau_name] = G, tau
    for G_name, _ in BRANCHES[len(material.branches):]:
        values[G_name] = 0.0
    return params.with_(**values)


def material_parameters(material: ViscoMaterial) -> dict:
    """The FMU start values of a material: mu and visco_G1..3, visco_tau1..3 (the branches it lacks off),
    e.g. for fmpy: ``simulate_fmu(fmu, start_values=material_parameters(VHB_4910))``."""
    p = with_material(Parameters(), material)
    return {"mu": p.mu, **{name: getattr(p, name) for pair in BRANCHES for name in pair}}


#: Materials by name (scenes' ``plant.material``, ``harness design --material``).
MATERIALS = {"vhb4910": VHB_4910}


def material(name: str) -> ViscoMaterial:
    try:
        return MATERIALS[name.lower().replace("-", "").replace("_", "").replace(" ", "")]
    except KeyError:
        raise ValueError(f"unknown material {name!r}; choose one of {sorted(MATERIALS)}") from None


# -- the shape models' energy factor rho(lambda) = W_s / w_c ---------------------------------------------
# The full shape's force at 0 V is not analytic at lambda = 1: near the undeformed tube the disks' boundary
# layers make t_s = 3 (lambda - 1)(1 + alpha sqrt(lambda - 1) + ...), k_s = t_s/t_c = 3/4 + c sqrt(lambda - 1)
# (tubular_dea.shape_factor). In x = sqrt(lambda - 1)/u_max it is smooth, so both tabulated shape models
# (exact, surrogate) give rho from their k nodes on Lobatto points of x (rho_from_k, rho_cubic): one
# mechanism, the native surrogate's sums the same.


def cylinder_rho(lam: float) -> tuple:
    """(rho, rho') of the cylinder: (1, 0), Wang et al.'s law itself."""
    return 1.0, 0.0


def energy_factor(spring):
    """The function lambda -> (rho, rho') of a spring (module docstring): closed forms for the cylinder
    and the free uniaxial state, else the spring's own ``energy_factor()`` (the exact shape's and the
    surrogate's: :func:`rho_cubic` over their 0-V shape factor's nodes)."""
    name = getattr(spring, "name", None)
    if name == "cylinder":
        return cylinder_rho
    if name == "uniaxial":
        return uniaxial_rho
    own = getattr(spring, "energy_factor", None)
    if own is None:
        raise TypeError(f"{type(spring).__name__} has no energy factor for the viscoelastic branches")
    return own()  # the exact shape's and the surrogate's: rho_cubic over their 0-V shape factor's nodes


#: The variants of the generated rates (:mod:`tubular_dea.generated.branch_rates`), for 1 .. len(BRANCHES)
#: branches each: the cylinder's (rho = 1), the tabulated shapes' (CubicRho, inline) and any other factor's.
RATES_KINDS = ("cylinder", "cubic", "factor")
#: The constants a rates factory binds, after inv_L, g, c, inv_m and (coef_j, inv_tau_j) of each branch
RATES_CONSTANTS = ("log", "factor", "refuse")
RATES_CUBIC_CONSTANTS = ("rho1", "lam_max", "sqrt", "inv_u", "nm1", "n_last", "X", "CC", "scale")


def rates_factory_name(n_branches: int, kind: str) -> str:
    """The generated factory's name: ``make_rates_cylinder_2``, ``make_rates_cubic_3``, ``make_rates_factor_1``."""
    return f"make_rates_{kind}_{n_branches}"


def refuse_branch_states(branches, z):
    """Raise BranchStateError naming each branch of ``branches`` ((n, coef, 1/tau), ...) whose states in ``z``
    (a1, a3 per branch) are not both positive (A_n must stay positive definite); nothing if all are."""
    bad = [(n, z[2 * j], z[2 * j + 1]) for j, (n, _, _) in enumerate(branches)
           if not (z[2 * j] > 0.0 and z[2 * j + 1] > 0.0)]
    if bad:
        raise BranchStateError("; ".join(f"branch {n}: a1 = {a1!r}, a3 = {a3!r}" for n, a1, a3 in bad)
                               + ": A_n must stay positive definite")


def rates_function(model):
    """The generated rates of a DynamicModel with branches (its ``rates``: dv/dt, then da1/dt, da3/dt of
    each branch that is on), from the factory of its variant in :mod:`tubular_dea.generated.branch_rates`
    with the model's constants; a branch state that is not positive raises BranchStateError."""
    def refuse(z):
        refuse_branch_states(model.branches, z)

    ns = {"inv_L": 1.0 / model.p.L, "g": model.p.g, "c": model.p.c, "inv_m": 1.0 / model.p.m,
          "log": math.log, "factor": model.branch_factor, "refuse": refuse}
    for j, (_, coef, inv_tau) in enumerate(model.branches, start=1):
        ns[f"coef{j}"], ns[f"inv_tau{j}"] = coef, inv_tau
    f = model.branch_factor
    kind = "cylinder" if f is cylinder_rho else "cubic" if isinstance(f, CubicRho) else "factor"
    if kind == "cubic":
        ns.update(rho1=f.rho1, lam_max=f.lam_max, sqrt=math.sqrt, inv_u=f.inv_u, nm1=f.nm1, n_last=f.n, X=f.x,
                  CC=f.c, scale=f.scale)
    make = _generated_rates.FACTORIES.get((len(model.branches), kind))
    if make is None:
        raise ValueError(f"no generated rates of {len(model.branches)} branches ({kind}): regenerate with "
                         "python -m tubular_dea_build.generate")
    return make(**ns)


# -- the surrogate's energy factor: from its table's 0-V shape factor k (both languages) ---------------------
#: Gauss-Legendre points of Q(s) = integral from 0 to 1 of g(s w) w^3 dw (the native FMUs' header has them)
RHO_QUAD = 32


def rho_quadrature():
    """(w, weights) of RHO_QUAD Gauss-Legendre points on [0, 1]."""
    import numpy as np

    w, c = np.polynomial.legendre.leggauss(RHO_QUAD)
    return 0.5 * (w + 1.0), 0.5 * c


def rho_from_k(k_at, u_max, x):
    """rho = W_s/w_c at the points x of x = sqrt(lambda - 1)/u_max in [0, 1], from the 0-V shape factor k.

    ``k_at(xs)`` gives k at an array of x. With s = u_max x and lambda = 1 + s^2, t_s = k t_c and
    t_c = s^2 (lambda + 1)(lambda^2 + 1)/lambda^3, so g = t_s/s^2 = k (lambda + 1)(lambda^2 + 1)/lambda^3,
    Q(s) = sum over the Gauss points of g(s w) w^3 (W_s = 2 s^4 Q) and, with w_c = s^4 (s^2 + 2)^2 /
    (2 (1 + s^2)^2), rho = 4 Q (1 + s^2)^2/(s^2 + 2)^2 (at s = 0, rho = k(1)). The native surrogate
    computes the same sums (dea_surrogate.c).
    """
    import numpy as np

    w, c = rho_quadrature()
    x = np.asarray(x, dtype=float)
    xs = (x[:, None] * w[None, :]).ravel()
    lam = 1.0 + (u_max * xs) ** 2
    g = np.asarray(k_at(xs)) * (lam + 1.0) * (lam * lam + 1.0) / (lam * lam * lam)
    Q = (g.reshape(len(x), len(w)) * (w ** 3 * c)[None, :]).sum(axis=1)
    q = 1.0 + (u_max * x) ** 2
    return 4.0 * Q * q * q / ((q + 1.0) ** 2)


class CubicRho:
    """(rho, rho') from a not-a-knot cubic of rho over x = sqrt(lambda - 1)/u_max on a uniform grid of [0, 1]
    (lambda in [1, 1 + u_max^2]: the hot path finds its piece by arithmetic, and the generated rates
    inline it); above that, ``beyond`` (another energy factor, e.g. the exact shape's), or a DomainError."""

    def __init__(self, x, rho, u_max, beyond=None):
        import numpy as np
        from scipy.interpolate import CubicSpline

        spline = CubicSpline(np.asarray(x, dtype=float), np.asarray(rho, dtype=float))
        self.x = spline.x.tolist()
        self.c = np.asarray(spline.c.T).tolist()
        self.n = len(self.x) - 2
        self.nm1 = float(len(self.x) - 1)
        self.u_max = u_max
        self.lam_max = 1.0 + u_max * u_max
        self.inv_u = 1.0 / u_max
        self.scale = 1.0 / (2.0 * u_max * u_max)  # d(lambda)/dx = 2 u_max^2 x
        self.rho1 = float(rho[0])
        self.beyond = beyond

    def _beyond(self, lam):
        if self.beyond is None:
            raise DomainError(f"stretch {lam:.6g} is above {self.lam_max:g}, where the branches' energy "
                              "factor is tabulated")
        return self.beyond

    def _piece(self, lam):
        """(x, x - x_i, the piece's coefficients) of lambda in (1, lam_max]."""
        x = math.sqrt(lam - 1.0) * self.inv_u
        i = int(x * self.nm1)
        if i > self.n:
            i = self.n
        return x, x - self.x[i], self.c[i]

    def __call__(self, lam):
        if lam <= 1.0:
            return self.rho1, 0.0
        if lam > self.lam_max:
            return self._beyond(lam)(lam)
        x, d, (c0, c1, c2, c3) = self._piece(lam)
        return ((c0 * d + c1) * d + c2) * d + c3, ((3.0 * c0 * d + 2.0 * c1) * d + c2) * self.scale / x

    def curvature(self, lam):
        """rho'' = (rho_xx x - rho_x) scale^2/x^3 (the native dea_surrogate_rho's); 0 at and below 1."""
        if lam <= 1.0:
            return 0.0
        if lam > self.lam_max:
            return self._beyond(lam).curvature(lam)
        x, d, (c0, c1, c2, _) = self._piece(lam)
        rx, rxx = (3.0 * c0 * d + 2.0 * c1) * d + c2, 6.0 * c0 * d + 2.0 * c1
        return (rxx * x - rx) * self.scale * self.scale / (x * x * x)


class LazyRho:
    """An energy factor built at its first use (``make()``): the exact shape's above the surrogate's table,
    which costs 0.2-0.3 s of solves that most runs never need."""

    def __init__(self, make):
        self._make, self._rho = make, None

    def _get(self):
        if self._rho is None:
            self._rho = self._make()
        return self._rho

    def __call__(self, lam):
        return self._get()(lam)

    def curvature(self, lam):
        return self._get().curvature(lam)


def rho_cubic(nodes, u_max, samples, beyond=None) -> CubicRho:
    """The energy factor of a shape model from its 0-V shape factor's nodes (k at the Lobatto points of
    x = sqrt(lambda - 1)/u_max): :func:`rho_from_k` on ``samples`` uniform points of x, a not-a-knot cubic
    (:class:`CubicRho`)."""
    import numpy as np

    nodes = np.asarray(nodes, dtype=float)
    x = np.linspace(0.0, 1.0, samples)  # uniform: the hot path indexes its piece
    return CubicRho(x, rho_from_k(lambda xs: interpolation_matrix(len(nodes), xs) @ nodes, u_max, x), u_max, beyond)


def curvature(factor, lam: float) -> float:
    """rho''(lambda) of an energy factor (the linearization's dF_n/dx1 needs it): 0 for the cylinder, the
    free uniaxial state's -6/(lambda + 1)^4, the tabulated ones' from their cubic (by their own
    ``curvature``)."""
    if factor is cylinder_rho:
        return 0.0
    if factor is uniaxial_rho:
        return 0.0 if lam < 1.0 else K.uniaxial_rho(lam)[2]
    return factor.curvature(lam)
