"""Maxwell branches of a viscoelastic membrane on the cylinder kinematics (groundwork of issue 26).

The elastic model (eqs 17-31) has one modulus and a fictitious damper; VHB relaxes over seconds to
minutes, and the paper's own experiments need two moduli (13.2 kPa quasi-static, Table 1; 76.5 kPa
dynamic, Table 3: ``docs/paper-notes.md``). The law here is that of Wang, Decker, Henann and Chester,
"Modeling of dielectric viscoelastomers with application to electromechanical instabilities",
J. Mech. Phys. Solids 95 (2016): an equilibrium network in parallel with Maxwell branches n, each
with an internal tensor A_n (the identity when unstrained),

    dA_n/dt = (C^-1 - A_n) / tau_n,        sigma_n = G_n (F A_n F^T - tr(A_n C)/3 I) - p I,

C = F^T F. This module has the branch law on the uniform cylinder's kinematics and its closed
forms; it is not yet a state of the FMUs (issue 26 wires it in).

Derivation (cylinder: axial stretch lambda = x1/L, hoop 1, thickness 1/lambda by incompressibility):

* F = diag(lambda, 1, 1/lambda), C^-1 = diag(lambda^-2, 1, lambda^2). The evolution keeps A_n
  diagonal, A_n = diag(a1, a2, a3), and from rest a2 = 1 for ever:

      a1' = (lambda^-2 - a1) / tau_n,      a3' = (lambda^2 - a3) / tau_n.

* F A F^T = diag(lambda^2 a1, a2, a3 lambda^-2). Plane stress (sigma_33 = 0 through the wall) fixes
  the pressure, so sigma_11 = G_n (lambda^2 a1 - a3 lambda^-2); the axial force is sigma_11 on the
  current wall section 2 pi R H / lambda:

      F_n = 2 pi R H G_n (lambda a1 - a3 lambda^-3).

* Limits: unstrained (a1 = a3 = 1) it is 2 pi R H G_n (lambda - lambda^-3), eq 34's neo-Hookean
  cylinder at 0 V with mu = G_n; relaxed (a1 = lambda^-2, a3 = lambda^2) it is 0. At a held stretch
  the law is linear: a(t) = a_inf + (a(0) - a_inf) exp(-t/tau_n), so F_n(t) = F_n(0) exp(-t/tau_n)
  (:func:`relax_held`: also the exact update of a step over which the stretch is held, stable for a
  tau_n however small against the step, as the RC circuit's).
* Creep under a held load is set by retardation times, not by the relaxation times: for one branch
  at small strain (a standard linear solid) tau_n (G_eq + G_n) / G_eq (:func:`retardation_time`).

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
    """(a1, a3) of a branch relaxed at stretch lam: C^-1's entries (its force is then 0)."""
    return lam ** -2, lam * lam


def rates(lam: float, a1: float, a3: float, tau: float) -> tuple:
    """(da1/dt, da3/dt) of a branch at stretch lam (1/s): Wang et al.'s evolution on the cylinder."""
    return (lam ** -2 - a1) / tau, (lam * lam - a3) / tau


def force(R: float, H: float, G: float, lam: float, a1: float, a3: float) -> float:
    """The branch's axial force on the cylinder, N: 2 pi R H G (lam a1 - a3 lam^-3)."""
    return 2.0 * math.pi * R * H * G * (lam * a1 - a3 / lam ** 3)


def relax_held(lam: float, a1: float, a3: float, tau: float, t: float) -> tuple:
    """(a1, a3) after t seconds at the held stretch lam: the linear law's exact solution."""
    r1, r3 = relaxed(lam)
    decay = math.exp(-t / tau)
    return r1 + (a1 - r1) * decay, r3 + (a3 - r3) * decay


def retardation_time(G_eq: float, G: float, tau: float) -> float:
    """The creep time constant of one branch at small strain, s: tau (G_eq + G) / G_eq."""
    return tau * (G_eq + G) / G_eq
