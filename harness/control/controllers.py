"""Controllers of section 4, designed and discretized with python-control.

Units: the paper's plant (eq 38) and controllers act in millimetres and
volts. Its DC gain 1.1/3000 = 3.7e-4 mm/V is of the order of the model's
own (2.4e-4 mm/V for the cylinder at 2 kV, ``docs/paper-notes.md``);
read in m/V it would be 1000 times too large. So every controller here maps
a tracking error in mm to a voltage in V, and the closed-loop runner
converts the FMU's metres.

* :func:`pid_eq40` -- the parallel PID of eq 40, Kp + Ki/s + Kd N s/(s + N).
* :func:`hinf_mixsyn` -- mixed-sensitivity H-infinity synthesis (eqs 41-42)
  with :func:`control.mixsyn` (slycot) and its balanced reduction
  (:func:`control.balred`, as MATLAB's balred in the paper).
* :func:`paper_K_eq43`, :func:`paper_Kr_eq44` -- the printed controllers.
* :func:`pid_for_spec` -- a PI(D) tuned on a given plant to the paper's
  specification (step settling within 2 s, no overshoot).
* :class:`DiscreteController` -- the discretized controller stepped by the
  loop, with output saturation and, for the PID, anti-windup.

The plants they are designed on (eq 38, eq 33) are :mod:`harness.analysis.plants`.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import control as ct
import numpy as np
import slycot

TS = 1e-3  # s, the paper's sample time (section 5)

# Performance gains of sections 4.1 and 4.2 (the paper multiplies its controllers by them).
PID_GAIN = {"slow": 1.43e-5, "fast": 2e-4}
HINF_GAIN = {"slow": 7e-5, "fast": 5e-4}


def weights_eq41_42():
    """(Ws, Wks) of eqs 41-42."""
    Ws = ct.tf([0.2, 6.283], [1.0, 0.0006283])
    Wks = ct.tf([0.0012, 0.001508], [0.0001, 6.283])
    return Ws, Wks


def pid_eq40(kp=2623.0, ki=7764.0, kd=-196.0, n=9.18):
    """Eq 40 as a parallel PID with a first-order derivative filter: (kp, ki, kd, n)."""
    return PIDGains(kp, ki, kd, n)


@dataclass(frozen=True)
class PIDGains:
    kp: float
    ki: float
    kd: float
    n: float

    def tf(self):
        s = ct.tf("s")
        return self.kp + self.ki / s + self.kd * self.n * s / (s + self.n)

    def scaled(self, k):
        return PIDGains(self.kp * k, self.ki * k, self.kd * k, self.n)


def paper_K_eq43():
    return ct.tf([68.07, 4.278e6, 6.849e7, 3.849e9, 1.283e10],
                 [1.0, 317.8, 6927.0, 2.951e5, 2.001e6, 1257.0])


def paper_Kr_eq44():
    return ct.tf([-34.99, 1.39e4, 4.911e4], [1.0, 7.657, 0.004811])


def paper_dG_bound():
    """Section 4.2's bound on the additive uncertainty, dG_b(s) = 0.063/(s^2 + 54 s + 900) (mm/V)."""
    return ct.tf([0.063], [1.0, 54.0, 900.0])


#: Section 4.2's printed ||K/(1 + K G)||inf of eq 43's controller on eq 38.
PAPER_M_INF = 2778.86


def hinf_mixsyn(G, suboptimality=0.005, order=2):
    """Mixed-sensitivity synthesis with the weights of eqs 41-42, then balanced reduction.

    At the optimal gamma the central controller has a pole running off to
    about -3.7e7 rad/s (it tends to an improper one). As in any gamma
    bisection (MATLAB's hinfsyn stops within a tolerance), the controller is
    computed at a slightly suboptimal gamma, ``(1 + suboptimality) gamma_opt``
    (slycot sb10fd), which keeps all poles at physical frequencies.

    Returns (K, K_reduced, gamma_opt, gamma_used).
    """
    Ws, Wks = weights_eq41_42()
    with warnings.catch_warnings():  # python-control's own augw calls its deprecated connect(): not ours to fix
        warnings.filterwarnings("ignore", message=r"connect\(\) is deprecated", category=FutureWarning)
        _, _, info = ct.mixsyn(G, w1=Ws, w2=Wks)
        P = ct.augw(G, Ws, Wks)
    gamma_opt = float(info[0])
    gamma = gamma_opt * (1.0 + suboptimality)
    # A generous workspace: slycot's automatic size for sb10fd can fall short and overrun the heap.
    Ak, Bk, Ck, Dk = slycot.sb10fd(P.nstates, P.ninputs, P.noutputs, 1, 1, gamma, P.A, P.B, P.C, P.D,
                                   ldwork=200_000)[:4]
    K = ct.ss(Ak, Bk, Ck, Dk)
    Kr = ct.balred(K, order)
    return K, Kr, gamma_opt, gamma


def small_gain(K, G, dG_bound=None):
    """Section 4.2: ||M||inf with M = K/(1 + K G), against 1/||dG_b||inf.

    Returns dict(M_inf, dG_inf, margin, robustly_stable).
    """
    dG_bound = dG_bound if dG_bound is not None else paper_dG_bound()
    M = ct.feedback(K, G)
    m_inf = float(ct.norm(M, "inf"))
    d_inf = float(ct.norm(dG_bound, "inf"))
    stable = bool(np.all(np.real(ct.feedback(K * G, 1).poles()) < 0))
    return dict(M_inf=m_inf, dG_inf=d_inf, bound=1.0 / d_inf, robustly_stable=stable and m_inf * d_inf < 1.0)


class DesignError(RuntimeError):
    """A controller design cannot meet its specification on the plant it is given."""


def pid_for_spec(G, settling=2.0, n_filter=None):
    """A PI controller with its zero on the electrical pole, gain chosen for settling < ``settling`` s, no overshoot.

    G is eq 33 (mm/V): the mechanical resonance and the RC pole. K(s) =
    kp (1 + a/s) cancels the RC pole s = -a; the loop is then an integrator
    times the mechanical part, whose crossover is put at 2.5/settling ...
    5/settling rad/s, far below the resonance: first-order-like, no
    overshoot. The smallest gain meeting the settling time (2 % band) with
    a margin is returned as PIDGains (kd = 0).
    """
    real_poles = [p for p in G.poles() if abs(p.imag) < 1e-9]
    a = -float(max(np.real(real_poles)))  # the RC pole (slowest real pole)
    dc_mech = float(ct.dcgain(G)) * a  # G(0) a: DC gain of the part without the RC pole
    for target in np.linspace(3.0, 8.0, 26):  # closed-loop time constant ~ settling/target
        kp = target / (settling * dc_mech)
        gains = PIDGains(kp, kp * a, 0.0, n_filter or 10.0)
        cl = ct.feedback(gains.tf() * G, 1)
        info = ct.step_info(cl, SettlingTimeThreshold=0.02)
        if info["SettlingTime"] < 0.8 * settling and info["Overshoot"] < 0.5:
            return gains
    poles = ", ".join(f"{complex(p):.4g}" for p in G.poles())
    raise DesignError(f"no PI gain met the specification (settling within {settling:g} s, no overshoot) on this "
                      f"plant (poles {poles} 1/s)")


def _first_order(tf):
    """(a, b, c, d) of a discrete first-order (or static) SISO system."""
    A, B, Cm, D = (np.asarray(m, dtype=float) for m in ct.ssdata(ct.ss(tf)))
    if A.size == 0:
        return 0.0, 0.0, 0.0, float(D.item()) if D.size else 0.0
    return float(A.item()), float(B.item()), float(Cm.item()), float(D.item())


class DiscreteController:
    """A controller discretized with python-control (Tustin), stepped once per sample.

    u = bias + gain * K(e), clipped to [u_min, u_max]. For a PID, anti-windup
    by conditional integration: the integrator holds while the output is
    saturated and the error would drive it further.
    """

    def __init__(self, name, K=None, pid: PIDGains | None = None, gain=1.0, ts=TS, bias=0.0,
                 u_min=-math.inf, u_max=math.inf):
        self.name, self.gain, self.ts = name, gain, ts
        self.bias, self.u_min, self.u_max = bias, u_min, u_max
        self.pid = pid.scaled(gain) if pid is not None else None
        if self.pid is not None:
            p = self.pid
            # Tustin integral, Tustin-discretized derivative filter (python-control c2d).
            dI = ct.c2d(ct.tf([p.ki], [1.0, 0.0]), ts, method="tustin")
            dD = ct.c2d(ct.tf([p.kd * p.n, 0.0], [1.0, p.n]), ts, method="tustin")
            # first-order recurrences x+ = a x + b e, y = c x + d e (scalars: the loop's hot path)
            self._I = _first_order(dI)
            self._D = _first_order(dD)
            self.sys = ct.c2d(p.tf(), ts, method="tustin")
        else:
            self.sys = ct.ss(ct.c2d(ct.ss(K) * gain, ts, method="tustin"))
            self._abcd = [np.asarray(m, dtype=float) for m in ct.ssdata(self.sys)]
        self.reset()

    def reset(self):
        if self.pid is not None:
            self._xi = 0.0
            self._xd = 0.0
        else:
            self._x = np.zeros(self.sys.nstates)
        self.saturated = False

    def __call__(self, e):
        """One sample: error e (mm) -> command u (V)."""
        if self.pid is not None:
            ai, bi, ci, di = self._I
            ad, bd, cd, dd = self._D
            v = self.bias + self.pid.kp * e + (ci * self._xi + di * e) + (cd * self._xd + dd * e)
            u = min(self.u_max, max(self.u_min, v))
            self.saturated = u != v
            if not (self.saturated and (v - u) * e > 0):
                self._xi = ai * self._xi + bi * e
            self._xd = ad * self._xd + bd * e
            return u
        A, B, Cm, D = self._abcd
        x = self._x
        v = self.bias + float(Cm[0] @ x) + D[0, 0] * e
        self._x = A @ x + B[:, 0] * e
        u = min(self.u_max, max(self.u_min, v))
        self.saturated = u != v
        return u
