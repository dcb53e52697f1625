"""Chebyshev-Gauss-Lobatto collocation on an interval: nodes, differentiation, quadrature.

The shape solver (:mod:`tubular_dea.shape`) discretizes the half tube
[0, L/2] with these points; the coefficient tail of an interpolant is its
error estimate (the fields are analytic, so the coefficients decay
geometrically).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.fft import dct


@lru_cache(maxsize=32)
def chebyshev(n: int):
    """Nodes t_j = cos(pi j/n), differentiation matrix and Clenshaw-Curtis weights on [-1, 1]."""
    j = np.arange(n + 1)
    t = np.cos(np.pi * j / n)
    c = np.where((j == 0) | (j == n), 2.0, 1.0) * (-1.0) ** j
    dt = t[:, None] - t[None, :]
    D = np.outer(c, 1.0 / c) / (dt + np.eye(n + 1))
    D -= np.diag(D.sum(axis=1))
    theta = np.pi * j / n
    w = np.zeros(n + 1)
    v = np.ones(n - 1)
    inner = theta[1:-1]
    if n % 2 == 0:
        w[0] = w[n] = 1.0 / (n * n - 1)
        for k in range(1, n // 2):
            v -= 2.0 * np.cos(2 * k * inner) / (4 * k * k - 1)
        v -= np.cos(n * inner) / (n * n - 1)
    else:
        w[0] = w[n] = 1.0 / (n * n)
        for k in range(1, (n - 1) // 2 + 1):
            v -= 2.0 * np.cos(2 * k * inner) / (4 * k * k - 1)
    w[1:-1] = 2.0 * v / n
    t.setflags(write=False)
    D.setflags(write=False)
    w.setflags(write=False)
    return t, D, w


def cheb_coefficients(values):
    """Chebyshev coefficients of the interpolant through values at t_j = cos(pi j/n)."""
    n = len(values) - 1
    a = dct(values, type=1) / n
    a[0] *= 0.5
    a[-1] *= 0.5
    return a


def cheb_interpolate(values, t_new):
    """Evaluate the Chebyshev interpolant of nodal values at points t_new in [-1, 1]."""
    return np.polynomial.chebyshev.chebval(t_new, cheb_coefficients(values))


@lru_cache(maxsize=32)
def grid(n: int, half_length: float):
    """Nodes xi in [0, half_length] (xi_0 = 0 at the disk), d/dxi and quadrature weights."""
    t, D, w = chebyshev(n)
    xi = 0.5 * half_length * (1.0 - t)  # xi_0 = 0 (disk), xi_n = half length (middle)
    Dxi = (-2.0 / half_length) * D
    wxi = 0.5 * half_length * w
    return xi, np.ascontiguousarray(Dxi), wxi
