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

Consecutive solves of a time integration differ by micrometres in x1 and
volts in phi, so :func:`chord` solves them with the Jacobian factorized at
an earlier point (:class:`Chord`, kept with the state as part of the warm
start): from the tangent predictor, each iteration is one residual and one
triangular solve. It runs while it contracts by CHORD_RATE an iteration, and
stops when the error left after its last correction is below NEWTON_TOL (the
correction itself, as :func:`newton` tests it, or its contraction bound, see
:class:`ChordBatch`); otherwise the caller falls back to Newton, which
factorizes again. The chord's solution satisfies the same equations to the same
tolerance; only the sensitivities are then those of the factorization's
point (``exact_sensitivities`` False), until :func:`refresh` makes them exact.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from functools import lru_cache, partial
from typing import NamedTuple

import numpy as np
from scipy.linalg import lu_factor, lu_solve
from scipy.linalg.lapack import dgetrs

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
#: Chord iterations: at most this many, each correction at most CHORD_RATE times the last.
CHORD_MAX_ITER = 5
CHORD_RATE = 0.1
#: Past this contraction the chord needs a third correction: factorize at the solution for the next solves.
CHORD_REFRESH_RATE = 3e-3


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
    chord: "Chord | None" = None  # the factorized Jacobian the next solves iterate with
    exact_sensitivities: bool = True  # dy, dt_dzeta, dt_de at this point (else at chord's point)
    y: np.ndarray | None = field(default=None, repr=False)  # (rho, theta, lam, t) stacked, when made so
    rate: float = 0.0  # the chord's last contraction |d_k|/|d_k-1| (0: converged at the first correction)

    @property
    def n(self) -> int:
        return len(self.rho) - 1

    @property
    def can_chord(self) -> bool:
        """A factorization of this state's size to iterate with (a resampled state has none yet)."""
        return self.chord is not None and self.chord.n == self.n

    def to_plain(self) -> dict:
        """Lists and floats only (JSON: an FMU state serialized in one process restores bit for bit in another,
        Python's float repr being exact; the chord's factorization is rebuilt from its point, to the bit)."""
        out = {}
        for f in fields(self):
            if f.name == "y":  # the fields' own arrays are its views
                continue
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                v = _plain_array(v)
            elif isinstance(v, (CollocationState, Chord)):
                v = v.to_plain()
            out[f.name] = v
        return out

    @classmethod
    def from_plain(cls, d: dict) -> "CollocationState":
        kw = {}
        for k, v in d.items():
            if isinstance(v, dict) and "array" in v:
                v = _array(v)
            elif isinstance(v, dict):
                v = Chord.from_plain(v) if k == "chord" else cls.from_plain(v)
            kw[k] = v
        return cls(**kw)


def _plain_array(a):
    return {"array": a.tolist(), "shape": list(a.shape)}


def _array(d):
    return np.array(d["array"], dtype=float).reshape(d["shape"])


class Chord:
    """The collocation Jacobian factorized at one point (rho, theta, lam at Phi*^2 = e).

    The factors are made on first use and kept; a state restored from
    :meth:`to_plain` rebuilds them from the point with the same operations,
    hence the same bits. Never changed once made (states share it).
    """

    __slots__ = ("rho", "theta", "lam", "e", "_lu")

    def __init__(self, rho, theta, lam, e, lu=None):
        self.rho, self.theta, self.lam, self.e = rho, theta, lam, float(e)
        self._lu = lu

    @property
    def n(self) -> int:
        return len(self.rho) - 1

    def factors(self, half, material):
        """(lu, piv) of the Jacobian at the point."""
        if self._lu is None:
            g = _hot_grid(self.n, half)
            J = g.template.copy()
            _update_jacobian(J, g.Dxi, g.wxi, self.lam, _jacobian_terms(material, self.e, self.rho, self.theta,
                                                                          self.lam))
            self._lu = lu_factor(J, check_finite=False)
        return self._lu

    def to_plain(self) -> dict:
        return {"rho": _plain_array(self.rho), "theta": _plain_array(self.theta), "lam": _plain_array(self.lam),
                "e": self.e}

    @classmethod
    def from_plain(cls, d: dict) -> "Chord":
        return cls(_array(d["rho"]), _array(d["theta"]), _array(d["lam"]), d["e"])

    def __deepcopy__(self, memo):  # immutable: states that share it may share it in copies too
        return self


class _HotGrid(NamedTuple):
    """What the chord iteration needs of a grid, made once per (n, half)."""

    m: int
    Dxi: np.ndarray
    wxi: np.ndarray
    tail: np.ndarray  # (3, m): tail @ values = the last three Chebyshev coefficients
    template: np.ndarray


@lru_cache(maxsize=32)
def _hot_grid(n, half):
    _, Dxi, wxi = grid(n, half)
    m = n + 1
    # cheb_coefficients is linear: the last rows of its matrix give the tail
    tail = np.column_stack([cheb_coefficients(unit) for unit in np.eye(m)])[-3:]
    return _HotGrid(m, Dxi, wxi, np.ascontiguousarray(tail), _jacobian_template(m, Dxi))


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


def _jacobian_terms(material, e, rho, theta, lam):
    """The quantities the Jacobian is made of: stresses and their derivatives, sin, cos, q = s2/s1."""
    s1, s2, s1l, s1r, s2l, s2r = stresses(material, lam, rho, e)
    return s1, s2, s1l, s1r, s2l, s2r, np.sin(theta), np.cos(theta), s2 / s1


def _residual(material, Dxi, wxi, zeta, e, rho, theta, lam, t):
    """Residual of the collocation equations, and the quantities the Jacobian reuses."""
    aux = s1, s2, s1l, s1r, s2l, s2r, sn, cs, q = _jacobian_terms(material, e, rho, theta, lam)
    r_rho = Dxi @ rho + lam * cs
    r_rho[0] = rho[0] - 1.0
    r_th = Dxi @ theta - q * sn
    r_th[-1] = theta[-1] - HALF_PI
    r_lam = s1 * sn - t
    r_z = wxi @ (lam * sn) - zeta
    res = np.concatenate((r_rho, r_th, r_lam, (r_z,)))
    return res, aux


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
    """Fill the state-dependent entries of J at the point where ``aux`` was evaluated.

    One assignment through the flat indices of those entries (made once per size,
    :func:`_jacobian_slots`): in this order, d r_rho/d theta and d lambda (rows 1..m-1),
    d r_theta/d rho, d theta and d lambda (rows m..2m-2, the diagonal of d/dxi plus the
    q term), d r_lambda/d rho, d theta, d lambda, and the row of r_z.
    """
    m = len(lam)
    slots = _jacobian_slots(m)
    ddiag = Dxi.diagonal()[:-1]
    s1, s2, s1l, s1r, s2l, s2r, sn, cs, q = aux
    q_l = (s2l - q * s1l) / s1
    q_r = (s2r - q * s1r) / s1
    sn_ = sn[:-1]
    J.flat[slots] = np.concatenate((
        -lam[1:] * sn[1:], cs[1:],
        -sn_ * q_r[:-1], ddiag - q[:-1] * cs[:-1], -sn_ * q_l[:-1],
        s1r * sn, s1 * cs, s1l * sn,
        wxi * lam * cs, wxi * sn))


@lru_cache(maxsize=32)
def _jacobian_slots(m):
    """Flat indices of the Jacobian's state-dependent entries (see :func:`_update_jacobian`)."""
    n = 3 * m + 1
    idx = np.arange(m)
    a, b = idx[1:], idx[:-1]
    rows = (a, a, m + b, m + b, m + b, 2 * m + idx, 2 * m + idx, 2 * m + idx,
            np.full(m, 3 * m), np.full(m, 3 * m))
    cols = (m + a, 2 * m + a, b, m + b, 2 * m + b, idx, m + idx, 2 * m + idx, m + idx, 2 * m + idx)
    return np.concatenate([r * n + c for r, c in zip(rows, cols)])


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
    rhs = np.zeros((3 * m + 1, 2), order="F")
    rhs[3 * m, 0] = 1.0  # d r_z / d zeta = -1  ->  rhs = +1
    # d/de: s1_e = -lam rho^2, s2_e = -rho lam^2; rhs = -dR/de (rows of r_theta but its last, of r_lambda)
    s1e = -lam * rho * rho
    s2e = -rho * lam * lam
    rhs[m:2 * m - 1, 1] = ((s2e - q * s1e) / s1 * sn)[:-1]
    rhs[2 * m:3 * m, 1] = -s1e * sn
    return dgetrs(lu[0], lu[1], rhs)[0]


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
        iterations=it, error=float(error), chord=Chord(x_j[0], x_j[1], x_j[2], e, lu),
    )


def _chord_residual(g, material, zeta, e, Y):
    """The residual of :func:`_residual` at k points at once, lean; and the Chebyshev tails of rho and theta.

    Y is (3m + 1, k), a column of stacked unknowns (rho, theta, lam, t) per
    point (each field a contiguous block, so every operation runs over
    contiguous memory); zeta and e are (k,). The chord iteration's only
    function evaluation: no stress derivatives, both derivatives d/dxi in one
    product, results written in place. Numpy's cost per call, not per
    element, dominates at these sizes, so k points cost little more than one.
    """
    m = g.m
    k = Y.shape[1]
    rho, theta, lam = Y[0:m], Y[m:2 * m], Y[2 * m:3 * m]
    s1, s2 = material.stresses_only(lam, rho, e)
    sn, cs = np.sin(theta), np.cos(theta)
    fields = Y[0:2 * m].reshape(2, m, k)
    d = g.Dxi @ fields  # (2, m, k): d/dxi of rho and theta
    res = np.empty((3 * m + 1, k))
    r = res[0:m]
    np.multiply(lam, cs, out=r)
    r += d[0]
    r[0] = rho[0] - 1.0
    r = res[m:2 * m]
    np.divide(s2, s1, out=r)
    r *= sn
    np.subtract(d[1], r, out=r)
    r[-1] = theta[-1] - HALF_PI
    r = res[2 * m:3 * m]
    np.multiply(s1, sn, out=r)
    r -= Y[3 * m]
    np.subtract(g.wxi @ (lam * sn), zeta, out=res[3 * m])
    return res, g.tail @ fields


class ChordBatch:
    """Chord (frozen-Jacobian) Newton at k points at once, from one warm start's factorization and tangent.

    Each :meth:`sweep` is one chord iteration for every point: one batched
    residual and one triangular solve with k right-hand sides. The points
    may move between sweeps (a time integrator's stages, while their forces
    settle): the fields move with them along the tangent. It stops when the
    error left after the last correction d_k is below NEWTON_TOL (relative
    to max(1, |t|)) in the largest entry over all points, as in
    :func:`newton`: |d_k| itself, or, from the second correction on, the
    contraction bound theta/(1 - theta) |d_k| with theta = |d_k|/|d_k-1| the
    rate just observed (the simplified Newton test of Hairer and Wanner,
    IV.8). It fails when a correction contracts by less than CHORD_RATE,
    after CHORD_MAX_ITER sweeps, and when a converged point is not one
    :func:`newton` would accept without more (t <= 0, A <= 0, the Chebyshev
    tail above rtol): the caller then solves with Newton.
    """

    def __init__(self, half, material, start, rtol):
        self.g = _hot_grid(start.n, half)
        self.material = material
        self.lu, self.piv = start.chord.factors(half, material)
        self.start, self.rtol = start, rtol
        self.tol = NEWTON_TOL * max(1.0, abs(start.t))
        self.Y = None  # (3m + 1, k)
        self.P = None  # (2, k): zeta, e
        self.last = None
        self.rate = 0.0
        self.sweeps = 0
        self.error = 0.0

    def sweep(self, zeta, e):
        """One chord iteration at the points (zeta, e), arrays of shape (k,). Returns True when converged,
        False to go on, None when the chord does not serve (see the class)."""
        st, m = self.start, self.g.m
        P = np.array((zeta, e))
        if self.Y is None:
            y0 = st.y if st.y is not None else np.concatenate((st.rho, st.theta, st.lam, (st.t,)))
            y0 = y0[:, None]
            Y = np.repeat(y0, len(zeta), axis=1) if st.dy is None else st.dy @ (P - ((st.zeta,), (st.e,))) + y0
        else:
            Y = self.Y if st.dy is None else st.dy @ (P - self.P) + self.Y
        res, tail = _chord_residual(self.g, self.material, zeta, e, Y)
        d, _ = dgetrs(self.lu, self.piv, res)
        Y -= d
        self.Y, self.P = Y, P
        self.sweeps += 1
        dmax = float(np.abs(d).max())
        done = dmax < self.tol
        if not done:
            if self.last is not None:
                theta = dmax / self.last
                if not theta <= CHORD_RATE:  # slow, diverging or NaN
                    return None
                self.rate = theta
                done = theta * dmax < (1.0 - theta) * self.tol
            elif not dmax < math.inf:
                return None
            self.last = dmax
        if not done:
            return False if self.sweeps < CHORD_MAX_ITER else None
        # The tails at the last residual's points, one correction (< NEWTON_TOL) away: they change by less.
        self.error = float(np.abs(tail).max())
        if not (Y[3 * m].min() > 0.0 and (e * Y[0:m].max(axis=0) ** 2).max() < 1.0 and self.error <= self.rtol):
            return None
        return True

    @property
    def t(self):
        """The tensions t = F/(2 pi R H mu) of the points, after the last sweep."""
        return self.Y[3 * self.g.m]

    def state(self, i):
        """The converged state of point i (its sensitivities those of the factorization's point)."""
        st, m = self.start, self.g.m
        y = self.Y[:, i].copy()
        zeta, e = self.P[:, i]
        return CollocationState(y[0:m], y[m:2 * m], y[2 * m:3 * m], float(y[3 * m]), float(zeta), float(e),
                                st.dt_dzeta, st.dt_de, st.dy, self.sweeps, self.error, None, st.chord, False, y,
                                self.rate)


def chord(half, material, zeta, e, start, rtol):
    """The state at (zeta, e) by chord iterations from ``start`` (:class:`ChordBatch`), or None if they do not serve."""
    if not start.can_chord:
        return None
    batch = ChordBatch(half, material, start, rtol)
    z, ee = np.array((zeta,)), np.array((e,))
    while True:
        done = batch.sweep(z, ee)
        if done:
            return batch.state(0)
        if done is None:
            return None


def refresh(half, material, st):
    """``st`` with its sensitivities exact: the Jacobian factorized at st, which becomes its chord."""
    if st.exact_sensitivities:
        return st
    g = _hot_grid(st.n, half)
    m = g.m
    aux = _jacobian_terms(material, st.e, st.rho, st.theta, st.lam)
    J = g.template.copy()
    _update_jacobian(J, g.Dxi, g.wxi, st.lam, aux)
    lu = lu_factor(J, check_finite=False)
    sens = _sensitivities(lu, st.rho, st.lam, st.e, aux[8], aux[6], aux[0])
    return CollocationState(st.rho, st.theta, st.lam, st.t, st.zeta, st.e, dt_dzeta=float(sens[3 * m, 0]),
                            dt_de=float(sens[3 * m, 1]), dy=sens, iterations=st.iterations, error=st.error,
                            chord=Chord(st.rho, st.theta, st.lam, st.e, lu))

