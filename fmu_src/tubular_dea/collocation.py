"""Chebyshev collocation of the shape equations (eqs 21-24) on the half tube, and Newton on it.

Unknowns (dimensionless: lengths / R, stresses / mu): rho = r/R, theta and
lambda1 at the N + 1 Chebyshev points of xi in [0, L/(2R)], and the tension
t = F/(2 pi R H mu). Equations at the nodes::

    d rho/d xi + lambda1 cos(theta) = 0      (eq 21; rho = 1 at the disk instead)
    d theta/d xi - (s2/s1) sin(theta) = 0    (eq 22; theta = pi/2 in the middle instead)
    s1(lambda1, rho) sin(theta) - t = 0      (eq 15: the force balance, eq 24 for neo-Hookean)

and, for the prescribed end position, int lambda1 sin(theta) d xi = zeta
(eq 21 for z, with zeta = x1/(2R)). :func:`newton` solves them and returns
the sensitivities dt/dzeta, dt/de by the implicit function theorem; the
shape solver (:mod:`tubular_dea.shape`) drives it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import partial

import numpy as np
from scipy.linalg import lu_factor, lu_solve

from .chebyshev import cheb_coefficients, cheb_interpolate, chebyshev, grid
from .errors import NoPositiveRootError, SlackMembraneError
from .material import stresses

HALF_PI = 0.5 * math.pi
#: Newton converges when its correction is below this (relative to max(1, |t|)).
NEWTON_TOL = 1e-12
#: Line search: at most this many halvings; admissible fields stay inside these bounds.
MAX_HALVINGS = 12
MIN_STRETCH = 0.05
THETA_MARGIN = 1e-3


class NewtonFailure(Exception):
    """Newton did not converge (internal: the solver retries, or names the limit that was met)."""

    def __init__(self, msg, t=None):
        super().__init__(msg)
        self.t = t


@dataclass
class CollocationState:
    """Nodal unknowns on the half tube (dimensionless), reusable as a warm start."""

    rho: np.ndarray
    theta: np.ndarray
    lam: np.ndarray
    t: float
    zeta: float  # half length z(L/2)/R
    e: float
    dt_dzeta: float = float("nan")
    dt_de: float = float("nan")
    dy: np.ndarray | None = None  # d(rho, theta, lam, t)/d(zeta, e), shape (3n+4, 2)
    iterations: int = 0
    error: float = float("nan")
    compact: "CollocationState | None" = None  # a smaller resampling to keep as the warm start

    @property
    def n(self) -> int:
        return len(self.rho) - 1

    def to_plain(self) -> dict:
        """Lists and floats only (JSON: an FMU state serialized in one process restores bit for bit in another,
        Python's float repr being exact)."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                v = {"array": v.tolist(), "shape": list(v.shape)}
            elif isinstance(v, CollocationState):
                v = v.to_plain()
            out[f.name] = v
        return out

    @classmethod
    def from_plain(cls, d: dict) -> "CollocationState":
        kw = {}
        for k, v in d.items():
            if isinstance(v, dict) and "array" in v:
                v = np.array(v["array"], dtype=float).reshape(v["shape"])
            elif isinstance(v, dict):
                v = cls.from_plain(v)
            kw[k] = v
        return cls(**kw)


def guess(half, material, zeta, e, n):
    """Cold start: the uniform cylinder at the mean stretch."""
    lam_bar = zeta / half
    lam = np.full(n + 1, lam_bar)
    rho = np.ones(n + 1)
    theta = np.full(n + 1, HALF_PI)
    s1 = stresses(material, lam_bar, 1.0, e)[0]
    return CollocationState(rho, theta, lam, float(s1), zeta, e)


def resample(st, n_new):
    """The state interpolated onto n_new + 1 points (no sensitivities)."""
    t_new, _, _ = chebyshev(n_new)
    return CollocationState(
        cheb_interpolate(st.rho, t_new),
        cheb_interpolate(st.theta, t_new),
        cheb_interpolate(st.lam, t_new),
        st.t,
        st.zeta,
        st.e,
    )


def predict(st, zeta, e):
    """First-order predictor along the solution's tangent (Euler step of the continuation)."""
    if st.dy is None:
        return st
    m = st.n + 1
    y = np.concatenate((st.rho, st.theta, st.lam, (st.t,)))
    y = y + st.dy @ np.array([zeta - st.zeta, e - st.e])
    if y[0:m].min() <= MIN_STRETCH or y[2 * m:3 * m].min() <= MIN_STRETCH:
        return st
    th = y[m:2 * m]
    if th.min() <= THETA_MARGIN or th.max() >= math.pi - THETA_MARGIN:
        return st
    return CollocationState(y[0:m], th, y[2 * m:3 * m], float(y[3 * m]), zeta, e)


def _residual(material, Dxi, wxi, zeta, e, rho, theta, lam, t):
    """Residual of the collocation equations, and the quantities the Jacobian reuses."""
    s1, s2, s1l, s1r, s2l, s2r = stresses(material, lam, rho, e)
    sn, cs = np.sin(theta), np.cos(theta)
    q = s2 / s1
    r_rho = Dxi @ rho + lam * cs
    r_rho[0] = rho[0] - 1.0
    r_th = Dxi @ theta - q * sn
    r_th[-1] = theta[-1] - HALF_PI
    r_lam = s1 * sn - t
    r_z = wxi @ (lam * sn) - zeta
    res = np.concatenate((r_rho, r_th, r_lam, (r_z,)))
    return res, (s1, s2, s1l, s1r, s2l, s2r, sn, cs, q)


def _jacobian_template(m, Dxi):
    """The Jacobian's constant entries (differentiation matrices, boundary rows, -1 for t)."""
    J = np.zeros((3 * m + 1, 3 * m + 1))
    J[0:m, 0:m] = Dxi
    J[m:2 * m, m:2 * m] = Dxi
    J[0, :] = 0.0
    J[0, 0] = 1.0
    J[2 * m - 1, :] = 0.0
    J[2 * m - 1, 2 * m - 1] = 1.0
    J[2 * m:3 * m, 3 * m] = -1.0
    return J


def _update_jacobian(J, Dxi, wxi, lam, aux):
    """Fill the state-dependent entries of J at the point where ``aux`` was evaluated."""
    m = len(lam)
    idx = np.arange(m)
    s1, s2, s1l, s1r, s2l, s2r, sn, cs, q = aux
    q_l = (s2l - q * s1l) / s1
    q_r = (s2r - q * s1r) / s1
    # d r_rho
    J[idx[1:], m + idx[1:]] = -lam[1:] * sn[1:]
    J[idx[1:], 2 * m + idx[1:]] = cs[1:]
    # d r_theta (rows m .. 2m-2); diagonal of Dxi plus the q term
    rows = m + idx[:-1]
    J[rows, idx[:-1]] = -sn[:-1] * q_r[:-1]
    J[rows, m + idx[:-1]] = Dxi[idx[:-1], idx[:-1]] - q[:-1] * cs[:-1]
    J[rows, 2 * m + idx[:-1]] = -sn[:-1] * q_l[:-1]
    # d r_lambda
    rows = 2 * m + idx
    J[rows, idx] = s1r * sn
    J[rows, m + idx] = s1 * cs
    J[rows, 2 * m + idx] = s1l * sn
    # d r_z
    J[3 * m, m:2 * m] = wxi * lam * cs
    J[3 * m, 2 * m:3 * m] = wxi * sn


def _damped_step(residual, lu, x, delta, dmax, norm):
    """Largest step 2^-k delta that keeps the fields admissible and passes Deuflhard's test.

    Affine-invariant monotonicity test: the simplified Newton correction
    must shrink. Residual norms would be dominated by the differentiation-matrix rows.
    """
    rho, theta, lam, t = x
    m = len(rho)
    step = 1.0
    for _ in range(MAX_HALVINGS):
        rho_n = rho + step * delta[0:m]
        th_n = theta + step * delta[m:2 * m]
        lam_n = lam + step * delta[2 * m:3 * m]
        t_n = t + step * delta[3 * m]
        ok = (
            rho_n.min() > MIN_STRETCH
            and lam_n.min() > MIN_STRETCH
            and th_n.min() > THETA_MARGIN
            and th_n.max() < math.pi - THETA_MARGIN
        )
        if ok:
            res_n, aux_n = residual(rho_n, th_n, lam_n, t_n)
            dbar = np.max(np.abs(lu_solve(lu, -res_n, check_finite=False)))
            if np.isfinite(dbar) and (dbar <= (1.0 - 0.25 * step) * dmax or dmax < 1e-9):
                return (rho_n, th_n, lam_n, t_n), res_n, aux_n
        step *= 0.5
    raise NewtonFailure(f"no decrease of the residual (|res| = {norm:.3e})", t)


def _sensitivities(lu, rho, lam, e, q, sn, s1):
    """d(rho, theta, lam, t)/d(zeta, e) by the implicit function theorem, J dy = -dR."""
    m = len(rho)
    rhs = np.zeros((3 * m + 1, 2))
    rhs[3 * m, 0] = 1.0  # d r_z / d zeta = -1  ->  rhs = +1
    # d/de: s1_e = -lam rho^2, s2_e = -rho lam^2
    s1e = -lam * rho * rho
    s2e = -rho * lam * lam
    q_e = (s2e - q * s1e) / s1
    d_e = np.concatenate((np.zeros(m), -q_e * sn, s1e * sn, (0.0,)))
    d_e[2 * m - 1] = 0.0
    rhs[:, 1] = -d_e
    return lu_solve(lu, rhs, check_finite=False)


def newton(half, material, zeta, e, start, max_iter=30):
    """Newton on the collocation equations at fixed end position zeta = x1/(2R).

    Raises NewtonFailure if it does not converge, SlackMembraneError if the
    converged tension is not positive, NoPositiveRootError if A = 1 - e rho^2 <= 0.
    """
    n = start.n
    _, Dxi, wxi = grid(n, half)
    m = n + 1
    x = (start.rho.copy(), start.theta.copy(), start.lam.copy(), start.t)
    residual = partial(_residual, material, Dxi, wxi, zeta, e)
    J = _jacobian_template(m, Dxi)
    res, aux = residual(*x)
    norm = np.max(np.abs(res))
    for it in range(1, max_iter + 1):
        x_j, aux_j = x, aux  # the point the Jacobian is built at
        _update_jacobian(J, Dxi, wxi, x_j[2], aux_j)
        try:
            lu = lu_factor(J, check_finite=False)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise NewtonFailure(f"singular Jacobian: {exc}", x[3]) from None
        delta = lu_solve(lu, -res, check_finite=False)
        if not np.all(np.isfinite(delta)):
            raise NewtonFailure("singular Jacobian", x[3])
        dmax = np.max(np.abs(delta))
        x, res, aux = _damped_step(residual, lu, x, delta, dmax, norm)
        norm = np.max(np.abs(res))
        if dmax < NEWTON_TOL * max(1.0, abs(x[3])):
            break
    else:
        raise NewtonFailure(f"no convergence in {max_iter} iterations (|res| = {norm:.3e})", x[3])
    rho, theta, lam, t = x
    if t <= 0.0:
        raise SlackMembraneError(
            f"at x1/L = {zeta / half:.6g} the membrane would need a compressive axial force "
            f"(t = {t:.3e} of 2 pi R H mu): it goes slack"
        )
    if np.max(e * rho * rho) >= 1.0:
        raise NoPositiveRootError("A = 1 - (Phi* r/R)^2 <= 0 inside the tube: eq 24 has no positive root")
    # Sensitivities where the last Jacobian was factorized (x_j, within NEWTON_TOL of x):
    # the factorization and every field from the same iterate.
    sens = _sensitivities(lu, x_j[0], x_j[2], e, aux_j[8], aux_j[6], aux_j[0])
    error = max(
        np.max(np.abs(cheb_coefficients(rho)[-3:])),
        np.max(np.abs(cheb_coefficients(theta)[-3:])),
    )
    return CollocationState(
        rho, theta, lam, float(t), zeta, e,
        dt_dzeta=float(sens[3 * m, 0]), dt_de=float(sens[3 * m, 1]), dy=sens,
        iterations=it, error=float(error),
    )

