"""Hyperelastic dielectric materials (eqs 17-20).

The shape solver needs only the nominal stresses of an ideal dielectric
elastomer at a given voltage, and their first derivatives. With the
nominal field E = Phi/H fixed (eq 16), the free energy of eq 17 becomes, after
the Legendre transform in D, the potential per unit reference volume

    W_Phi(l1, l2) = W_s(l1, l2) - (eps E^2 / 2) l1^2 l2^2,

whose derivatives are the stresses of eqs 18-19 with D = eps l1^2 l2^2 E
(eq 20). Divided by mu, with e = Phi*^2 = eps E^2/mu:

    s1/mu = w1 - e l1 l2^2,    s2/mu = w2 - e l2 l1^2,

where w = W_s/mu and w1, w2 are its partial derivatives. A material is thus
any :class:`Material` with ``w``, ``dw`` and ``d2w`` (dimensionless, divided by mu);
the electrostatic part is common to all ideal dielectrics and lives in
:func:`stresses`. Adding Gent or Yeoh means writing those three methods.
"""
from __future__ import annotations

import numpy as np

from .errors import NoPositiveRootError


class Material:
    """What a material provides beyond ``w``, ``dw`` and ``d2w``: the stresses alone, for the hot path."""

    def stresses_only(self, l1, l2, e):
        """(s1, s2)/mu at fixed voltage: the first two of :func:`stresses`."""
        w1, w2 = self.dw(l1, l2)
        return w1 - e * l1 * l2 * l2, w2 - e * l2 * l1 * l1


class NeoHookean(Material):
    """Neo-Hookean elastic energy, eq 17: w = (l1^2 + l2^2 + l1^-2 l2^-2 - 3)/2."""

    name = "neo-hookean"

    @staticmethod
    def w(l1, l2):
        """w = W_s/mu: floats or sympy symbols alike (tubular_dea_build/lumped.py differentiates it)."""
        return (l1 * l1 + l2 * l2 + 1 / (l1 * l1 * l2 * l2) - 3) / 2

    @staticmethod
    def dw(l1, l2):
        """(dw/dl1, dw/dl2): the mechanical parts of eqs 18 and 19."""
        j = 1.0 / (l1 * l1 * l2 * l2)
        return l1 - j / l1, l2 - j / l2

    @staticmethod
    def d2w(l1, l2):
        """(w11, w12, w22)."""
        j = 1.0 / (l1 * l1 * l2 * l2)
        return 1.0 + 3.0 * j / (l1 * l1), 2.0 * j / (l1 * l2), 1.0 + 3.0 * j / (l2 * l2)

    @staticmethod
    def stresses_only(l1, l2, e):
        """(s1, s2)/mu in few array operations (the chord iteration evaluates them thousands of times a second)."""
        p = l1 * l2
        j = 1.0 / (p * p)
        ep = e * p
        return l1 - j / l1 - ep * l2, l2 - j / l2 - ep * l1


NEO_HOOKEAN = NeoHookean()


def stresses(material, l1, l2, e):
    """Nominal stresses divided by mu and their derivatives at fixed voltage.

    Parameters
    ----------
    material : object with ``dw`` and ``d2w``
    l1, l2 : float or ndarray
        Longitudinal and hoop stretches (eqs 3-4).
    e : float
        Phi*^2 = eps Phi^2/(mu H^2).

    Returns
    -------
    s1, s2, s1_l1, s1_l2, s2_l1, s2_l2
        s1/mu and s2/mu (eqs 18-19 with eq 20) and their partial derivatives.
    """
    w1, w2 = material.dw(l1, l2)
    w11, w12, w22 = material.d2w(l1, l2)
    s1 = w1 - e * l1 * l2 * l2
    s2 = w2 - e * l2 * l1 * l1
    cross = w12 - 2.0 * e * l1 * l2
    return s1, s2, w11 - e * l2 * l2, cross, cross, w22 - e * l1 * l1


def potential(material, l1, l2, e):
    """W_Phi/mu = w - (e/2) l1^2 l2^2: the potential whose derivatives are s1, s2."""
    return material.w(l1, l2) - 0.5 * e * (l1 * l2) ** 2


def neo_hookean_eqs_18_20(l1, l2, D, mu, eps):
    """Eqs 18-20 as printed, in terms of the nominal charge density D.

    Returns (s1, s2, E) in Pa, Pa, V/m. Used to check :func:`stresses`.
    """
    j = 1.0 / (l1 * l1 * l2 * l2)
    s1 = mu * (l1 - j / l1) - D * D / eps * j / l1
    s2 = mu * (l2 - j / l2) - D * D / eps * j / l2
    E = D / eps * j
    return s1, s2, E


#: Newton on eq 24's quartic: at most this many iterations, done when a step is below QUARTIC_RTOL of the root.
QUARTIC_ITERATIONS = 60
QUARTIC_RTOL = 1e-15


def positive_quartic_root(A, B, C):
    """Positive root of eq 24, A l^4 - B l^3 - C = 0, for A > 0, B >= 0, C > 0.

    Newton from l_hi = B/A + (C/A)^(1/4), where f(l_hi) >= 0 and f is
    convex on [B/(2A), inf) which contains the root: the iterates decrease
    monotonically to it (no bracketing needed, no other root can be hit).
    Vectorized over arrays.
    """
    A = np.asarray(A, dtype=float)
    if np.any(A <= 0.0):
        raise NoPositiveRootError("A = 1 - (Phi* r/R)^2 <= 0: eq 24 has no positive root")
    lam = B / A + (C / A) ** 0.25
    for _ in range(QUARTIC_ITERATIONS):
        f = ((A * lam - B) * lam) * lam * lam - C
        df = (4.0 * A * lam - 3.0 * B) * lam * lam
        step = f / df
        lam = lam - step
        if np.all(np.abs(step) <= QUARTIC_RTOL * lam):
            break
    return lam
