"""A Kalman filter on the FMU's own linearization, with the capacitance as the measured output (issue 28).

The plant is the FMU's model exchange differenced at the loop's operating point over every state
(:func:`harness.analysis.state_space.linearize_model_exchange_full`: eq 32's x1, v, phi, the charge
circuit's couplings, the viscoelastic branches' states), with the inputs u (known: the controller's
command) and F_ext (unknown: the taps), and the output row dC_mem/d(states). Discretized with zero-order
hold at the loop's period ``ts``; the sensor's estimate comes every ``N = every`` samples.

Noise model (the design's choices, each a physical quantity):

* measurement: the sensor's ``noise_F`` RMS per estimate (:mod:`harness.sensing.sensor`);
* process: a white force on the disk standing for the taps, of intensity q = J^2 nu (N^2 s), J = 0.02 N
  x 10 ms the paper's tap's impulse and nu = 1/s the most frequent taps of its experiments (the 1 Hz
  sine's, 6, 7 and 8 s): the power of such a train of impulses;
* the model's own error (``q_bias``, :data:`BIAS_FORCE_Q`): an extra state F_bias, a random-walk force on
  the disk, so that a filter designed on a nominal model that is not the plant (its load, modulus,
  damping known to some per cent) takes its DC position from the measurement, not from its model. It
  also means the filter cannot run on its model alone: without a useful sensor its error grows.

The filter is the steady-state one of "predict N samples, then correct": the a priori covariance P of the
system sampled every N samples (A_N = A_d^N, Q_N = sum_k A_d^k Q_d A_d^k'), from python-control's
:func:`control.dlqe` in scaled units (0.1 mm, 1 cm/s, 10 V, C in pF), and the correction gain
M = P C'(C P C' + R)^-1. Between estimates it predicts with the applied u. Its RMS error on a linear plant
with no taps (the sensor's noise alone) is :meth:`KalmanObserver.noise_rms`, a discrete Lyapunov
equation of the error's dynamics; an unknown force's part is :meth:`KalmanObserver.force_error` (the taps,
and :meth:`KalmanObserver.quadratic_force`, the electrostatic force's curvature the linearization misses).
"""
from __future__ import annotations

import math

import control as ct
import numpy as np
from scipy.linalg import expm, solve_discrete_lyapunov

from ..analysis.state_space import linearize_model_exchange_full
from ..fmus.catalog import model_exchange_twin

#: The paper's tap (0.02 N for 10 ms: N s) and the most frequent taps of its experiments (1/s).
TAP_IMPULSE = 0.02 * 0.01
TAP_RATE = 1.0
#: The intensity (N^2/s) of the random-walk force the filter adds to its model: a force error of sigma =
#: 0.01 N (half of 10 % of the 20 g load's weight, or a 10 % modulus error over 1 mm of stroke at 94 N/m)
#: changing over T = 10 s (the operating point's drift), sigma^2/T. Without it the filter's DC estimate is
#: its model's (a 10 % mass and modulus error put it 140 um off); with it the measurement fixes the DC.
BIAS_FORCE_Q = 0.01 ** 2 / 10.0
#: Scales of the states for the Riccati equation (m, m/s, V; the branches' dimensionless strains).
_SCALES = {"x1": 1e-4, "v": 1e-2, "phi": 10.0}


def _zoh(A, B, ts):
    """(A_d, B_d) of x' = A x + B w, w held over ts."""
    n, m = B.shape
    E = expm(np.block([[A, B], [np.zeros((m, n + m))]]) * ts)
    return E[:n, :n], E[:n, n:]


def _process_covariance(A, G, q, ts):
    """Q_d = int_0^ts e^(A s) G q G' e^(A' s) ds (Van Loan), for white noises of intensities q (a matrix)."""
    n = A.shape[0]
    F = expm(np.block([[-A, G @ q @ G.T], [np.zeros((n, n)), A.T]]) * ts)
    return F[n:, n:].T @ F[:n, n:]


class KalmanObserver:
    """The position from the capacitance through the FMU's linearization (module docstring).

    The loop calls :meth:`correct` with each new estimate, :meth:`position` for the x1 the controller
    sees, and :meth:`predict` with the command it applies over the next sample.
    """

    def __init__(self, lin, noise_F, every, ts, q_force=TAP_IMPULSE ** 2 * TAP_RATE, q_bias=BIAS_FORCE_Q):
        if "C_mem" not in lin.outputs:
            raise ValueError("the linearization has no C_mem row")
        self.names, self.ts, self.every, self.q_bias = list(lin.names), ts, every, q_bias
        self.ix = self.names.index("x1")
        self.x_op, self.u0 = float(lin.x0[self.ix]), lin.u0
        row = lin.outputs.index("C_mem")
        self.C_op = float(lin.y0[row])
        self.Cy = lin.Cy[row].copy()
        self.Dy = float(lin.Dy[row, 0])  # C_mem's direct dependence on u (the ideal circuit's phi = u)
        # what the linear theory of its error needs: the disk's mass, the DC gain x1/u (m/V), and the
        # electrostatic force's curvature in phi (F_el ~ phi^2 at a fixed x1: d2a/dphi2 = f3/phi0)
        iv = self.names.index("v")
        self.mass = 1.0 / float(lin.B[iv, 1])
        self.dc_gain = float(-np.linalg.solve(lin.A, lin.B[:, 0])[self.ix])
        if "phi" in self.names:
            ip = self.names.index("phi")
            self.f3, self.phi0 = float(lin.A[iv, ip]), float(lin.x0[ip])
        else:
            self.f3, self.phi0 = float(lin.B[iv, 0]), lin.u0
        A, B, G, q = lin.A, lin.B, lin.B[:, 1:2], np.array([[q_force]])
        if q_bias > 0.0:  # a constant force the model misses, a random walk: the plant's own force balance
            n = len(self.names)
            A = np.block([[A, B[:, 1:2]], [np.zeros((1, n + 1))]])
            B = np.vstack([B, np.zeros((1, B.shape[1]))])
            G = np.block([[G, np.zeros((n, 1))], [np.zeros((1, 1)), np.ones((1, 1))]])
            q = np.diag([q_force, q_bias])
            self.names.append("F_bias")
            self.Cy = np.append(self.Cy, 0.0)
        self.Ad, Bd = _zoh(A, B, ts)
        self.Bu, self.BF = Bd[:, 0].copy(), Bd[:, 1].copy()
        self.R = noise_F ** 2
        Qd = _process_covariance(A, G, q, ts)
        AN, QN = np.eye(len(self.names)), np.zeros_like(Qd)
        for _ in range(every):
            QN = self.Ad @ QN @ self.Ad.T + Qd
            AN = self.Ad @ AN
        self.AN = AN
        S = np.diag([_SCALES.get(nm, 1e-3) for nm in self.names])  # x = S z; C in pF
        Si = np.linalg.inv(S)
        Cz = (self.Cy @ S * 1e12).reshape(1, -1)
        _, Pz, _ = ct.dlqe(Si @ AN @ S, np.eye(len(S)), Cz, Si @ QN @ Si.T, [[max(self.R, 1e-300) * 1e24]])
        Pz = np.asarray(Pz)
        Mz = Pz @ Cz.T / (Cz @ Pz @ Cz.T + self.R * 1e24)
        self.M = (S @ Mz).ravel() * 1e12  # per F
        self.P_prior = S @ Pz @ S.T
        self._Ad, self._Bu, self._M, self._Cy = (a.tolist() for a in (self.Ad, self.Bu, self.M, self.Cy))
        self.reset()

    @classmethod
    def from_fmu(cls, fmu_path, u0, params, noise_F, every, ts, q_bias=BIAS_FORCE_Q):
        """Linearize the FMU (its model-exchange twin, :func:`harness.fmus.catalog.model_exchange_twin`) at the
        equilibrium for u0 with ``params`` (its shape model among them) and design the filter."""
        params = dict(params)
        shape = params.pop("shape_model", "surrogate")
        lin = linearize_model_exchange_full(model_exchange_twin(fmu_path), u0, shape, params, outputs=("C_mem",),
                                            inputs=("u", "F_ext"))
        return cls(lin, noise_F, every, ts, q_bias=q_bias)

    # -- the loop's calls (plain floats: the hot path) ----------------------------------------------------
    def reset(self):
        self.x = [0.0] * len(self.names)  # deviation from the operating point
        self._du = 0.0  # the command held since the last prediction, about u0

    def correct(self, C_measured):
        x = self.x
        innovation = C_measured - self.C_op - self.Dy * self._du - sum(c * xi for c, xi in zip(self._Cy, x))
        self.x = [xi + m * innovation for xi, m in zip(x, self._M)]

    def position(self):
        return self.x_op + self.x[self.ix]

    def predict(self, u):
        du, x = u - self.u0, self.x
        self._du = du
        self.x = [sum(a * xj for a, xj in zip(row, x)) + b * du for row, b in zip(self._Ad, self._Bu)]

    # -- its error, from the linear theory --------------------------------------------------------------
    def _error_maps(self):
        """(the correction's error map I - M C, the prediction's A_d)."""
        return np.eye(len(self.names)) - np.outer(self.M, self.Cy), self.Ad

    def noise_rms(self):
        """The RMS error of x1 (m) over every loop sample that the sensor's noise alone leaves, on the linear
        plant without process noise: the corrected error's covariance S solves S = K A_N S A_N' K' + M R M'
        (K = I - M C), and j samples after a correction it is A_d^j S A_d^j'."""
        K, Ad = self._error_maps()
        S = solve_discrete_lyapunov(K @ self.AN, self.R * np.outer(self.M, self.M))
        total, Aj = 0.0, np.eye(len(self.names))
        for _ in range(self.every):
            total += (Aj @ S @ Aj.T)[self.ix, self.ix]
            Aj = Ad @ Aj
        return math.sqrt(total / self.every)

    def quadratic_force(self, dphi):
        """The force (N) the linearization misses for a membrane voltage dphi (V) off the operating point: the
        electrostatic force's second-order term, m f3 dphi^2/(2 phi0) (exact for the cylinder, whose F_el is
        quadratic in phi at a fixed x1)."""
        return self.mass * self.f3 * dphi * dphi / (2.0 * self.phi0)

    def force_error(self, F):
        """The x1 error (m) per loop sample that an unknown force sequence ``F`` (N, one per sample, held)
        leaves on the linear plant without noise, the sensor correcting every ``every`` samples."""
        K, Ad = self._error_maps()
        e, out = np.zeros(len(self.names)), np.empty(len(F))
        for k, f in enumerate(F):
            if k % self.every == 0:
                e = K @ e
            out[k] = e[self.ix]
            e = Ad @ e + self.BF * f
        return out
