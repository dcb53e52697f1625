"""Closed-form states of the tube: the uniform cylinder and the free uniaxial state.

Both are limits of the full shape (eqs 21-24), dimensionless (t = F/(2 pi R H mu),
e = Phi*^2): the uniform cylinder (r = R, theta = 90 deg) is the
approximation behind eq 34; the free uniaxial state (hoop stress s2 = 0) is
what the middle of a long tube approaches, and it has the pull-in limit
point that the cylinder lacks. They give the shape solver its starting
values and the tests their limit cases.
"""
from __future__ import annotations

import math

from .errors import NoPositiveRootError
from .generated import lumped as K
from .material import positive_quartic_root


def cylinder_stretch_dimensionless(t, e):
    """Stretch of the uniform cylinder (r = R, theta = 90 deg) under t: eq 24 at rho = 1."""
    return float(positive_quartic_root(1.0 - e, t, 1.0))


def uniaxial_force_dimensionless(lam, e):
    """t of the free uniaxial state (s2 = 0) at stretch lam, neo-Hookean, and rho = r/R there.

    s2 = 0 gives rho^4 = 1/(lam^2 (1 - e lam^2)); then t = s1(lam, rho) (the generated kernel,
    :mod:`tubular_dea.generated.lumped`). Raises NoPositiveRootError where 1 - e lam^2 <= 0.
    """
    a, t, _, l2 = K.uniaxial_t(lam, e)
    if not a > 0.0:
        raise NoPositiveRootError("1 - Phi*^2 lambda1^2 <= 0: no free uniaxial state")
    return t, l2


#: k(1) of the free uniaxial state, and of the full shape at every aspect ratio (tubular_dea.shape_factor):
#: the small-strain modulus of the incompressible neo-Hookean membrane in uniaxial tension, 3 mu, over
#: the cylinder's 4 mu. (The cylinder, its hoop stretch held at 1 everywhere, has k = 1.)
SHAPE_FACTOR_AT_REST = 0.75


def uniaxial_shape_factor(lam):
    """The free uniaxial state's 0-V shape factor k_u = t_u(lam, 0)/(lam - lam^-3), a plain float.

    At e = 0, s2 = 0 gives rho^2 = 1/lam, so t_u = lam - lam^-2 = (lam - 1)(lam^2 + lam + 1)/lam^2;
    with lam - lam^-3 = (lam - 1)(lam + 1)(lam^2 + 1)/lam^3 the common factor lam - 1 cancels:

        k_u = lam (lam^2 + lam + 1) / ((lam + 1)(lam^2 + 1)),

    smooth through lam = 1, where k_u = 3/4 (:data:`SHAPE_FACTOR_AT_REST`; the series is
    3/4 + 3 (lam - 1)/8 - 5 (lam - 1)^2/16 + ...). Below lam = 1 the membrane is slack (t_u = 0), and k_u(1)
    is returned: the constant continuation.
    """
    if lam <= 1.0:
        return SHAPE_FACTOR_AT_REST
    return K.uniaxial_shape_factor(lam)[0]


#: The free uniaxial state's largest force is searched below UNIAXIAL_LAM_HI / sqrt(e) (where
#: 1 - e lambda^2 > 0), or below UNIAXIAL_LAM_FREE when e is under UNIAXIAL_E_FREE (no voltage to speak of).
UNIAXIAL_LAM_HI = 0.999999
UNIAXIAL_E_FREE = 1e-12
UNIAXIAL_LAM_FREE = 50.0


def uniaxial_limit(e):
    """Largest force of the free uniaxial state at Phi*^2 = e: (t_max, stretch at it)."""
    from scipy.optimize import minimize_scalar

    lam_hi = UNIAXIAL_LAM_HI * K.uniaxial_edge(e)[0] if e > UNIAXIAL_E_FREE else UNIAXIAL_LAM_FREE
    res = minimize_scalar(lambda l: -uniaxial_force_dimensionless(l, e)[0],
                          bounds=(1.0, lam_hi), method="bounded", options={"xatol": 1e-10})
    return -res.fun, res.x


def uniaxial_pull_in_e(t):
    """Phi*^2 at which the free uniaxial state's largest force equals t (starting estimate)."""
    from scipy.optimize import brentq

    if uniaxial_limit(1e-9)[0] <= t:
        return 1e-9
    return brentq(lambda e: uniaxial_limit(e)[0] - t, 1e-9, 0.999)
