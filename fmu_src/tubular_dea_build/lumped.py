"""The lumped model's formulas written once, as sympy expressions (issue 38, item 1).

Every formula of the lumped model that both languages evaluate lives here, and only here: the
membrane's force in the closed-form shape models (eq 34's uniform cylinder and the free uniaxial state),
their capacitance, the viscoelastic branches' energy factor of the free uniaxial state, the branch law
(its force and rates), eq 30's acceleration and the circuits' rates (eq 31 and the charge circuit). Their
partial derivatives are taken here by sympy, never typed. :mod:`tubular_dea_build.codegen` prints each
kernel twice, operation for operation the same: as Python (``tubular_dea/generated/lumped.py``, imported
by the core) and as C99 (``dea_lumped.h``, generated into the native FMUs' ``sources/``).

The material enters through its strain-energy density alone: :attr:`tubular_dea.material.Material.w`
(neo-Hookean: eq 17 divided by mu), written so that it takes floats and sympy symbols alike. The nominal
stresses at fixed voltage are its gradient plus the ideal dielectric's part (eqs 18-20 after the
Legendre transform in D, :mod:`tubular_dea.material`):

    s1/mu = dw/dl1 - e l1 l2^2,    s2/mu = dw/dl2 - e l2 l1^2,    e = eps Phi^2/(mu H^2).

* The uniform cylinder (r = R, theta = 90 deg: l2 = 1, l1 = lambda = x1/L) carries the axial force
  F = 2 pi R H mu s1(lambda, 1): eq 34, ``(1 - e) lambda - lambda^-3`` for neo-Hookean.
* The free uniaxial state (s2 = 0) has, for neo-Hookean, l2^2 = [lambda^2 (1 - e lambda^2)]^(-1/2);
  the generator checks that s2 vanishes there (a law without such a closed form needs its own solve).
* Capacitance (tubular_dea/capacitance.py): C = 2 pi eps R L lambda^2 l2^2/H for a uniform wall.
* The branches (tubular_dea/viscoelastic.py, Wang et al. 2016): psi = (lambda^2 a1 + a3 lambda^-2 -
  ln(a1 a3) - 2)/2, F_n = coef d(rho psi)/dlambda, a1' = (lambda^-2 - a1)/tau, a3' = (lambda^2 - a3)/tau;
  the free uniaxial state's rho = W_u/w_c with W_u the integral of its 0-V force (taken here by sympy).

Where a formula has a domain (1 - e > 0, 1 - e lambda^2 > 0, a positive differential capacitance), the
kernel returns the quantity whose sign decides it; the callers (hand-written, in both languages) refuse
with their messages.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from tubular_dea.material import NEO_HOOKEAN

# -- symbols (all real; positive where the physics says so, which lets sympy simplify powers) ----------
x1, v, phi, u, F_ext = sp.symbols("x1 v phi u F_ext", real=True)
lam, e, l1, l2 = sp.symbols("lam e l1 l2", positive=True)
a1, a3 = sp.symbols("a1 a3", positive=True)
inv_L, k_e, fs, k_c = sp.symbols("inv_L k_e fs k_c", positive=True)
g, c, inv_m, inv_tau, inv_rs, inv_leak, coef = sp.symbols("g c inv_m inv_tau inv_rs inv_leak coef", real=True)
F_el, C_m, C_x1, C_phi = sp.symbols("F_el C C_x1 C_phi", real=True)
rho, drho, d2rho = sp.symbols("rho drho d2rho", real=True)
d0, t_, dphi_ = sp.symbols("d0 t dphi", real=True)
R_, H_, L_, mu_, eps_, G_ = sp.symbols("R H L mu eps G", positive=True)
A_, B_, Cq_ = sp.symbols("A B C", positive=True)


#: What each kernel argument is, in SI units (printed into every generated kernel's docstring).
ARGUMENT_DOCS = {
    "x1": "x1 (m): the bottom disk below the top disk", "phi": "phi (V): the membrane voltage",
    "u": "u (V): the amplifier's voltage", "v": "v (m/s): the disk's velocity", "F_ext": "F_ext (N): the external force",
    "lam": "lam: the stretch x1/L", "e": "e = Phi*^2 = k_e phi^2", "inv_L": "inv_L (1/m): 1/L",
    "k_e": "k_e (1/V^2): eps/(mu H^2)", "fs": "fs (N): 2 pi R H mu", "k_c": "k_c (F): 2 pi eps R L/H",
    "g": "g (m/s^2)", "c": "c (kg/s): damping", "inv_m": "inv_m (1/kg): 1/m", "inv_tau": "inv_tau (1/s): 1/tau",
    "inv_rs": "inv_rs (1/Ohm): 1/R_series", "inv_leak": "inv_leak (1/Ohm): 1/R_leak (0: none)",
    "coef": "coef (N): a branch's 2 pi R H G_n", "a1": "a1, a3: a branch's internal variables",
    "rho": "rho, drho, d2rho: the shape model's energy factor and its derivatives in lam",
    "F_el": "F_el (N): the force the disk sees", "C": "C (F), C_x1 (F/m), C_phi (F/V): the capacitance and gradient",
    "F_x1": "F_x1 (N/m), F_phi (N/V): the spring's gradient", "on": "on: 1 where the disk sees a force, else 0",
    "d0": "d0 (V): phi - u at the start", "t": "t (s)", "dphi": "dphi (V/s): dphi/dt",
    "R": "R, H, L (m), mu, G (Pa), eps (F/m): the tube's parameters", "A": "A, B, C: eq 24's coefficients",
    "visco_a1_1": "visco_a<1|3>_<n>, coef<n> (N), inv_tau<n> (1/s): branch n's states and constants (0: off)",
}


def argument_doc(names) -> str:
    """The docs of these argument names, each said once (the first of a group stands for it)."""
    out = []
    for n in names:
        key = n if n in ARGUMENT_DOCS else {"a3": "a1", "drho": "rho", "d2rho": "rho", "C_x1": "C", "C_phi": "C",
                                            "F_phi": "F_x1", "H": "R", "mu": "R", "eps": "R", "G": "R", "B": "A"}.get(
            n, "visco_a1_1" if n.startswith(("visco_", "coef", "inv_tau")) else n)
        doc = ARGUMENT_DOCS.get(key)
        if doc and doc not in out:
            out.append(doc)
    return "; ".join(out)


@dataclass(frozen=True)
class Kernel:
    """One generated function: its name, arguments, intermediate steps and named outputs.

    ``steps`` are (symbol, expression) pairs evaluated in order (e.g. lambda = x1/L); ``outputs`` are
    expressions of the arguments and the steps. :func:`total` differentiates through the steps.
    """

    name: str
    doc: str
    args: tuple
    steps: tuple  # ((symbol, expression), ...)
    outputs: tuple  # ((name, expression), ...)
    entries: tuple = ()  # a Jacobian's or gradient's (row, column) of each output, by name
    guard: str | None = None  # an output that must be > 0 for the others to exist (computed first)


@dataclass(frozen=True)
class Closure:
    """A hot-path form of a kernel for Python: ``make_<name>(*constants, refuse)`` returns a function of the
    other arguments with the constants bound (closure cells, no attribute lookups), returning ``returns``;
    where the output ``guard`` is not > 0 it returns ``refuse(*arguments)`` (the caller's refusal, which
    raises), and each output in ``clip`` is clipped at 0 (a membrane carries no compression)."""

    kernel: str
    name: str
    constants: tuple
    returns: tuple
    guard: str | None = None
    clip: tuple = ()


def total(expr, var, steps):
    """d(expr)/d(var) through the intermediate steps (the chain rule, applied by sympy)."""
    dsteps = {}  # forward mode over the steps: each step's derivative in var
    for sym, ex in steps:
        dsteps[sym] = sp.diff(ex, var) + sum((sp.diff(ex, s) * ds for s, ds in dsteps.items()), sp.Integer(0))
    return sp.diff(expr, var) + sum((sp.diff(expr, s) * ds for s, ds in dsteps.items()), sp.Integer(0))


def stresses(material, a, b, ee):
    """(s1, s2)/mu of an ideal dielectric elastomer at fixed voltage: the material's w differentiated."""
    w = material.w(a, b)
    return sp.diff(w, a) - ee * a * b * b, sp.diff(w, b) - ee * b * a * a


def cylinder_t(material=NEO_HOOKEAN):
    """t = F/(2 pi R H mu) of the uniform cylinder (eq 34): s1 at l2 = 1."""
    return sp.simplify(stresses(material, l1, l2, e)[0].subs(l2, 1).subs(l1, lam))


def uniaxial_l2sq():
    """l2^2 of the neo-Hookean free uniaxial state: s2 = 0 solved, [lambda^2 (1 - e lambda^2)]^(-1/2)."""
    return 1 / sp.sqrt(lam * lam * (1 - e * lam * lam))


def uniaxial_t(material=NEO_HOOKEAN):
    """t of the free uniaxial state: s1 at the l2 where s2 = 0 (checked symbolically)."""
    s1, s2 = stresses(material, l1, l2, e)
    r2 = uniaxial_l2sq()
    if sp.simplify(s2.subs(l2, sp.sqrt(r2)).subs(l1, lam)) != 0:
        raise ValueError(f"{material.name}: s2 does not vanish at the free uniaxial state's closed form")
    return s1.subs(l2, sp.sqrt(r2)).subs(l1, lam)


def uniaxial_rho_expr(material=NEO_HOOKEAN):
    """rho = W_u/w_c of the free uniaxial state: W_u = integral from 1 to lambda of t_u(l, 0) dl,
    w_c = (lambda - 1/lambda)^2/2 (tubular_dea.viscoelastic)."""
    ll = sp.Symbol("ll", positive=True)
    W = sp.integrate(uniaxial_t(material).subs(e, 0).subs(lam, ll), (ll, 1, lam))
    return sp.factor(sp.simplify(W / ((lam - 1 / lam) ** 2 / 2)))


def acceleration_expr(F):
    """Eq 30 made consistent: dv/dt = g + (F_ext - F - c v)/m, F the force the disk sees (the kernels' and the
    model's one expression)."""
    return g + (F_ext - F - c * v) * inv_m


def branch_rates_expr(a_1, a_3, it):
    """A branch's rates: dA_n/dt = (C^-1 - A_n)/tau_n on the cylinder kinematics (Wang et al. 2016)."""
    r1, r3 = branch_kinematics()
    return (r1 - a_1) * it, (r3 - a_3) * it


def charge_expr(voltage, table):
    """The charge circuit's dphi/dt: dQ/dt = (u - phi)/R_s - phi/R_leak, Q = C(x1, phi) phi, solved for
    dphi/dt with dx1/dt = v (tubular_dea.dynamics); ``table``: the chain rule's (C's partials)."""
    Q = C_m * voltage
    dQ = series_expr() - phi * inv_leak
    return (dQ - derivative(Q, x1, table) * v) / derivative(Q, phi, table)


def series_expr():
    """The current through the series resistance (the amplifier's), A: (u - phi)/R_s."""
    return (u - phi) * inv_rs


def rc_expr():
    """Eq 31: tau dphi/dt = u - phi."""
    return (u - phi) * inv_tau


def psi_expr():
    """The branch's free energy per unit volume and G_n (dimensionless)."""
    return (lam * lam * a1 + a3 / (lam * lam) - sp.log(a1 * a3) - 2) / 2


CLOSURES = (
    Closure("cylinder_force", "cylinder_force", ("inv_L", "k_e", "fs"), ("F",), guard="A", clip=("F",)),
    Closure("uniaxial_force", "uniaxial_force", ("inv_L", "k_e", "fs"), ("F",), guard="a", clip=("F",)),
    Closure("cylinder_force", "cylinder_force_gradient", ("inv_L", "k_e", "fs"), ("F", "F_x1", "F_phi"),
            guard="A", clip=("F",)),
    Closure("uniaxial_force", "uniaxial_force_gradient", ("inv_L", "k_e", "fs"), ("F", "F_x1", "F_phi"),
            guard="a", clip=("F",)),
    Closure("acceleration", "acceleration", ("g", "c", "inv_m"), ("dv",)),
    Closure("charge_rate", "charge_rate", ("inv_rs", "inv_leak"), ("dphi",), guard="D"),
    Closure("cylinder_capacitance", "cylinder_capacitance", ("inv_L", "k_c"), ("C", "C_x1", "C_phi")),
    Closure("uniaxial_capacitance", "uniaxial_capacitance", ("inv_L", "k_e", "k_c"), ("C", "C_x1", "C_phi"),
            guard="a"),
)


def kernels(material=NEO_HOOKEAN) -> tuple:
    """The lumped model's kernels (generated into both languages)."""
    t_c, t_u, r2 = cylinder_t(material), uniaxial_t(material), uniaxial_l2sq()
    dims = ((lam, x1 * inv_L), (e, k_e * phi * phi))  # the dimensionless stretch and Phi*^2
    stretch = ((lam, x1 * inv_L),)
    rho_u = uniaxial_rho_expr(material)
    psi = psi_expr()
    # the branch's force: coef d(rho(lambda) psi)/dlambda, rho and its derivatives given by the shape model
    rho_f = sp.Function("rho")(lam)
    Fn_lam = sp.diff(rho_f * psi, lam)
    sub_rho = {sp.Derivative(rho_f, (lam, 2)): d2rho, sp.Derivative(rho_f, lam): drho, rho_f: rho}
    Fn = coef * Fn_lam.subs(sub_rho)
    Fn_cyl = coef * sp.diff(psi, lam)
    da1, da3 = branch_rates_expr(a1, a3, inv_tau)

    def branch_outputs(F, _):  # the force and the rates (their derivatives: jacobian_kernel)
        return (("F", F), ("da1", da1), ("da3", da3))

    F_c, F_u = fs * t_c, fs * t_u
    C_c, C_u = k_c * lam * lam, k_c * lam * lam * r2
    acc = acceleration_expr(F_el)
    D = C_m + phi * C_phi
    charge = charge_expr(phi, rules("charge"))
    return (
        Kernel("cylinder_force", "Eq 34: the uniform cylinder's axial force (unclipped), N, and its gradient; "
               "A = 1 - Phi*^2 must be > 0 (eq 24's positive root).",
               (x1, phi, inv_L, k_e, fs), dims,
               (("A", 1 - e), ("F", F_c), ("F_x1", total(F_c, x1, dims)), ("F_phi", total(F_c, phi, dims))), guard="A"),
        Kernel("uniaxial_force", "The free uniaxial state's axial force (unclipped), N, its gradient and l2^2; "
               "a = 1 - Phi*^2 lambda^2 must be > 0.",
               (x1, phi, inv_L, k_e, fs), dims,
               (("a", 1 - e * lam * lam), ("F", F_u), ("F_x1", total(F_u, x1, dims)),
                ("F_phi", total(F_u, phi, dims)), ("l2sq", r2)), guard="a"),
        Kernel("cylinder_t", "Eq 34 dimensionless: t = F/(2 pi R H mu) at stretch lam and e = Phi*^2.",
               (lam, e), (), (("t", t_c),)),
        Kernel("uniaxial_t", "The free uniaxial state dimensionless: a = 1 - e lam^2 (> 0), t, l2^2 and l2 = r/R.",
               (lam, e), (), (("a", 1 - e * lam * lam), ("t", t_u), ("l2sq", r2), ("l2", sp.sqrt(r2))), guard="a"),
        Kernel("uniaxial_radius", "The free uniaxial state's radius R l2, m (the tube's r_min below R); a > 0.",
               (x1, phi, inv_L, k_e, R_), dims, (("a", 1 - e * lam * lam), ("r", R_ * sp.sqrt(r2))), guard="a"),
        Kernel("uniaxial_edge", "The stretch where the free uniaxial state ends at e = Phi*^2 > 0: 1 - e lam^2 = 0.",
               (e,), (), (("lam", sp.solve(1 - e * lam * lam, lam)[0]),)),
        Kernel("scales", "The scales the lumped model is written in: the force scale 2 pi R H mu (N), k_e = "
               "eps/(mu H^2) (1/V^2: e = k_e phi^2), the voltage scale H sqrt(mu/eps) (V: e = 1) and the undeformed "
               "tube's capacitance 2 pi eps R L/H (F).", (R_, H_, L_, mu_, eps_), (),
               (("fs", 2 * sp.pi * R_ * H_ * mu_), ("k_e", eps_ / (mu_ * H_ * H_)),
                ("voltage_scale", H_ * sp.sqrt(mu_ / eps_)), ("k_c", 2 * sp.pi * eps_ * R_ * L_ / H_))),
        Kernel("quartic", "Eq 24's quartic A l^4 - B l^3 - C and its derivative in l: Newton's step "
               "(tubular_dea.material.positive_quartic_root; arithmetic only, so numpy arrays pass too).",
               (A_, B_, Cq_, lam), (),
               (("f", A_ * lam ** 4 - B_ * lam ** 3 - Cq_), ("df", sp.diff(A_ * lam ** 4 - B_ * lam ** 3, lam)))),
        Kernel("quartic_start", "Newton's start on eq 24's quartic from above: B/A + (C/A)^(1/4).", (A_, B_, Cq_), (),
               (("start", B_ / A_ + (Cq_ / A_) ** sp.Rational(1, 4)),)),
        Kernel("branch_scale", "A branch's force scale 2 pi R H G_n, N.", (R_, H_, G_), (),
               (("coef", 2 * sp.pi * R_ * H_ * G_),)),
        Kernel("cylinder_capacitance", "C of the uniform cylinder, F, and its gradient (dC/dphi = 0: the wall follows lambda alone).",
               (x1, phi, inv_L, k_c), stretch, (("C", C_c), ("C_x1", total(C_c, x1, stretch)), ("C_phi", sp.Integer(0)))),
        Kernel("uniaxial_capacitance", "C of the free uniaxial state, F, its gradient; a = 1 - Phi*^2 lambda^2 > 0.",
               (x1, phi, inv_L, k_e, k_c), dims,
               (("a", 1 - e * lam * lam), ("C", C_u), ("C_x1", total(C_u, x1, dims)),
                ("C_phi", total(C_u, phi, dims))), guard="a"),
        Kernel("uniaxial_rho", "The free uniaxial state's energy factor W_u/w_c and its first two derivatives "
               "(lam >= 1).", (lam,), (),
               (("rho", rho_u), ("drho", sp.diff(rho_u, lam)), ("d2rho", sp.diff(rho_u, lam, 2)))),
        Kernel("branch", "One Maxwell branch on a shape model with energy factor (rho, rho'): its force F_n, N, "
               "and the rates of a1, a3 (their derivatives: the Jacobian kernels).",
               (x1, a1, a3, inv_L, coef, inv_tau, rho, drho), stretch, branch_outputs(Fn, None)),
        Kernel("branch_cylinder", "One Maxwell branch on the cylinder (rho = 1): Wang et al.'s law itself.",
               (x1, a1, a3, inv_L, coef, inv_tau), stretch, branch_outputs(Fn_cyl, None)),
        Kernel("acceleration", "Eq 30 made consistent: dv/dt = g + (F_ext - F - c v)/m, F the force the disk sees.",
               (F_el, v, F_ext, g, c, inv_m), (), (("dv", acc),)),
        Kernel("charge_rate", "The charge circuit's dphi/dt: [(u - phi)/R_s - phi/R_leak - phi C_x1 v]/D, "
               "D = C + phi dC/dphi (> 0).",
               (phi, v, u, C_m, C_x1, C_phi, inv_rs, inv_leak), (), (("D", D), ("dphi", charge)), guard="D"),
        Kernel("rc_rate", "Eq 31: dphi/dt = (u - phi)/tau.", (phi, u, inv_tau), (), (("dphi", rc_expr()),)),
        Kernel("rc_exact", "Eq 31 integrated exactly over t from phi = u + d0 at a held u: u + d0 exp(-t/tau).",
               (u, d0, t_, inv_tau), (), (("phi", u + d0 * sp.exp(-t_ * inv_tau)),)),
        Kernel("membrane_current", "The membrane's charging current dQ/dt, A, Q = C phi: (C + phi dC/dphi) dphi/dt + "
               "phi (dC/dx1) v (the motional current), and Q's gradient.",
               (phi, v, dphi_, C_m, C_x1, C_phi), (),
               (("I", (C_m + phi * C_phi) * dphi_ + phi * C_x1 * v), ("Q", C_m * phi), ("Q_x1", phi * C_x1),
                ("Q_phi", C_m + phi * C_phi))),
        Kernel("series_current", "The current through the series resistance, A: (u - phi)/R_series.",
               (phi, u, inv_rs), (), (("I", series_expr()),)),
        Kernel("uniaxial_shape_factor", "The free uniaxial state's 0-V shape factor k_u = t_u(lam, 0)/(lam - lam^-3) "
               "(lam > 1; the factor lam - 1 cancelled).", (lam,), (),
               (("k", sp.factor(sp.cancel(t_u.subs(e, 0) / (lam - 1 / lam ** 3)))),)),
        Kernel("branch_energy", "psi: the branch's free energy per unit volume and G_n (0 relaxed, w_c unstrained).",
               (lam, a1, a3), (), (("psi", psi),)),
        Kernel("branch_relaxed", "(a1, a3) of a branch relaxed at x1: C^-1's axial and thickness entries.",
               (x1, inv_L), stretch, tuple(zip(("a1", "a3"), branch_kinematics()))),
    )


# -- the model by name: its states' rates and its outputs as expressions (items 1-2 of issue 38) ------------
# The states of eqs 29-31 and the branches (tubular_dea.dynamics.STATES, branch_states); the spring's force
# F_el, its capacitance C and r_min, and the branches' energy factor rho are the shape model's functions: here
# symbols with derivative rules (:data:`RULES`), their partials supplied by the caller (the closed forms' from
# the kernels above, the surrogate's from its table). The membrane voltage is phi (rc, charge) or u (ideal).
# ``on`` is 1 when the disk sees a force (the total max(0, F_el + sum F_n) is positive: the clip's
# derivative), else 0.
N_BRANCHES = 3
ELECTRICAL = ("rc", "ideal", "charge")
BRANCH = tuple((sp.Symbol(f"visco_a1_{b}", positive=True), sp.Symbol(f"visco_a3_{b}", positive=True),
                sp.Symbol(f"coef{b}", real=True), sp.Symbol(f"inv_tau{b}", real=True))
               for b in range(1, N_BRANCHES + 1))
STATE_SYMBOLS = (x1, v, phi) + tuple(s for a, b, _, _ in BRANCH for s in (a, b))
INPUT_SYMBOLS = (u, F_ext)
on, F_x1, F_phi, r_min = sp.symbols("on F_x1 F_phi r_min", real=True)


def _voltage(electrical):
    return u if electrical == "ideal" else phi


def rules(electrical) -> dict:
    """symbol -> {argument: its partial derivative}: what depends on what (the chain rule's table)."""
    P = _voltage(electrical)
    return {lam: {x1: inv_L}, rho: {lam: drho}, drho: {lam: d2rho}, F_el: {x1: F_x1, P: F_phi},
            C_m: {x1: C_x1, P: C_phi}, r_min: {x1: sp.Symbol("r_min_x1"), P: sp.Symbol("r_min_phi")}}


def derivative(ex, var, table):
    """d(ex)/d(var): partial derivatives, then the chain rule through every symbol of ``table``."""
    d = sp.diff(ex, var)
    for s, parts in table.items():
        if s != var and ex.has(s):
            ds = sum((p * (sp.Integer(1) if w == var else derivative(w, var, table)) for w, p in parts.items()),
                     sp.Integer(0))
            if ds != 0:
                d += sp.diff(ex, s) * ds
    return d


def branch_kinematics():
    """C^-1's axial and thickness entries for the cylinder kinematics F = diag(lambda, 1, 1/lambda): what a
    relaxed branch's A_n equals, and what dA_n/dt = (C^-1 - A_n)/tau drives it to (Wang et al. 2016)."""
    Fd = sp.diag(lam, 1, 1 / lam)
    Ci = (Fd.T * Fd).inv()
    return Ci[0, 0], Ci[2, 2]


def model(electrical):
    """(rates, outputs): the states' rates and the outputs by name, expressions of the states, the inputs,
    lam (= x1/L), the parameters and the shape model's symbols, for one electrical model."""
    P = _voltage(electrical)
    table = rules(electrical)
    rates = {"x1": v}
    F_n = []
    for a, b, cf, it in BRANCH:  # the branch force: coef d(rho psi)/dlambda at the branch's own states
        F_n.append(cf * derivative(rho * psi_expr().subs({a1: a, a3: b}), lam, table))
        rates[a.name], rates[b.name] = branch_rates_expr(a, b, it)
    F_visc = sum(F_n, sp.Integer(0))
    rates["v"] = acceleration_expr(on * (F_el + F_visc))
    Q = C_m * P
    if electrical == "rc":
        rates["phi"] = rc_expr()
    elif electrical == "ideal":
        rates["phi"] = sp.Integer(0)  # phi is u: no state of its own
    else:  # dQ/dt = (u - phi)/R_s - phi/R_leak solved for dphi/dt (tubular_dea.dynamics)
        rates["phi"] = charge_expr(phi, table)
    dP = sp.Integer(0) if electrical == "ideal" else rates["phi"]  # the ideal source's u is held over a step
    outputs = {"phi": P, "F_el": F_el, "F_visc": F_visc, "stretch": lam, "C_mem": C_m, "Q_mem": Q,
               "r_min": r_min,
               "I_amp": series_expr() if electrical == "charge" else derivative(Q, x1, table) * v + derivative(Q, P, table) * dP}
    return {n: rates[n] for n in [s.name for s in STATE_SYMBOLS]}, outputs


def _depends(ex, table) -> set:
    """The states and inputs ex depends on, through the chain rule's table."""
    out = set()
    for s in ex.free_symbols:
        out.add(s)
        if s in table:
            out |= _depends(sp.Add(*table[s].keys()), table)
    return out & set(STATE_SYMBOLS + INPUT_SYMBOLS)


def dependencies() -> dict:
    """Each output's and derivative's direct dependencies on the states and inputs (the modelDescription's
    ModelStructure), from the expressions' free symbols over every electrical model (electrical_model is a
    structural parameter: the union is what every configuration may need)."""
    names = [s.name for s in STATE_SYMBOLS + INPUT_SYMBOLS]
    deps = {s.name: {s.name} for s in STATE_SYMBOLS}  # a state's output is the state itself
    for el in ELECTRICAL:
        table = rules(el)
        rates, outputs = model(el)
        for n, ex in [*outputs.items(), *((f"der_{s}", r) for s, r in rates.items())]:
            deps.setdefault(n, set()).update(x.name for x in _depends(ex, table))
    return {n: tuple(x for x in names if x in d) for n, d in deps.items()}


def _nonzero_entries(prefix, exprs, electrical, skip=()):
    table = rules(electrical)
    outs = []
    for row, ex in exprs.items():
        if row in skip:
            continue
        for col in STATE_SYMBOLS + INPUT_SYMBOLS:
            d = derivative(ex, col, table)
            if d != 0:
                outs.append((f"{prefix}_{row}_{col.name}", d, (row, col.name)))
    return outs


def _kernel_of(name, doc, entries):
    outs = [(n, d) for n, d, _ in entries]
    args = sorted(set().union(*(d.free_symbols for _, d in outs)) - {lam}, key=lambda s: s.name)
    if x1 not in args and any(d.has(lam) for _, d in outs):
        args.append(x1)
    if any(d.has(lam) for _, d in outs) and inv_L not in args:
        args.append(inv_L)
    steps = ((lam, x1 * inv_L),) if any(d.has(lam) for _, d in outs) else ()
    return Kernel(name, doc, tuple(sorted(args, key=lambda s: s.name)), steps, tuple(outs),
                  tuple(rc for _, _, rc in entries))


def jacobian_kernel(electrical) -> Kernel:
    """The model's Jacobian d(rates)/d(states, u, F_ext) for one electrical model, its non-zero entries as
    outputs named J_<row>_<column> (the charge circuit's phi row is left out: it needs the capacitance's
    second derivatives, which only the shape model has; the callers difference the rate for it)."""
    rates, _ = model(electrical)
    outs = _nonzero_entries("J", rates, electrical, skip=("phi",) if electrical == "charge" else ())
    return _kernel_of(f"jacobian_{electrical}", f"The Jacobian's non-zero entries, electrical model {electrical} "
                      "(eqs 29-31 and the branches differentiated; on: 1 where the disk sees a force).", outs)


def all_kernels() -> tuple:
    """Every kernel: the formulas, then each electrical model's Jacobian and outputs' gradients."""
    return kernels() + tuple(jacobian_kernel(el) for el in ELECTRICAL) + tuple(
        output_gradient_kernel(el) for el in ELECTRICAL)


#: The outputs whose gradients the generated kernels give (their rows' order).
GRADIENT_OUTPUTS = ("F_el", "F_visc", "stretch", "C_mem", "Q_mem")


def output_gradient_kernel(electrical) -> Kernel:
    """The outputs' gradients d(output)/d(states, u, F_ext) (F_el, F_visc, stretch, C_mem, Q_mem), entries
    G_<output>_<column>; F_visc's whatever the total force (the branches' own)."""
    _, outputs = model(electrical)
    outs = _nonzero_entries("G", {n: outputs[n] for n in GRADIENT_OUTPUTS},
                            electrical)
    return _kernel_of(f"output_gradient_{electrical}", f"The outputs' gradients, electrical model {electrical}.",
                      outs)
