"""The Dormand-Prince 5(4) pair and its step-size control: the numbers every integrator of the model uses.

The one home of the tableau and of the step-size control's constants: :mod:`tubular_dea.stepping` (which
re-exports them), the integrators generated from it (:mod:`tubular_dea.generated.integrators`, written by
``python -m tubular_dea_build.generate`` from :func:`tubular_dea.stepping.integrator_source`) and the native
FMUs' C header (``tubular_dea_build.native``, through stepping's names) all take them from here. The names
with a leading underscore (the tableau's entries, :func:`_stages_together`) are the integrators' own, not an
API. A module of its own so that the generated integrators import their globals from it while stepping
imports them: no import cycle.
"""
from __future__ import annotations

from typing import NamedTuple


class ButcherTableau(NamedTuple):
    """An explicit embedded Runge-Kutta pair whose last stage is the solution (FSAL).

    ``a[i]`` are the coefficients of stage i + 2 on stages 1 .. i + 1 (the
    last row is ``b``, the 5th-order solution, evaluated as stage 7); ``c``
    the stages' times (c1 = 0 omitted); ``e`` the error estimate's weights
    on the 7 stages (b - b_hat). The one home of these numbers: the native
    FMUs' C header is generated from this (``tubular_dea_build.native``).
    """

    c: tuple
    a: tuple
    e: tuple


#: Dormand-Prince 5(4) (Hairer, Norsett, Wanner, Table II.5.2).
DORMAND_PRINCE = ButcherTableau(
    c=(1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0),
    a=((1 / 5,),
       (3 / 40, 9 / 40),
       (44 / 45, -56 / 15, 32 / 9),
       (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
       (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
       (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84)),
    e=(71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40),
)
_TB = DORMAND_PRINCE
# the names the stages below use (one home: DORMAND_PRINCE)
_C2, _C3, _C4, _C5 = _TB.c[:4]
_A21, = _TB.a[0]
_A31, _A32 = _TB.a[1]
_A41, _A42, _A43 = _TB.a[2]
_A51, _A52, _A53, _A54 = _TB.a[3]
_A61, _A62, _A63, _A64, _A65 = _TB.a[4]
_B1, _, _B3, _B4, _B5, _B6 = _TB.a[5]
_E1, _, _E3, _E4, _E5, _E6, _E7 = _TB.e

# Step-size control (Hairer, Norsett, Wanner II.4): h_new = h * SAFETY * err^exponent, bounded.
SAFETY = 0.9
ACCEPT_EXPONENT = -0.2  # -1/(q + 1), q = 4: the order of the embedded error estimate
REJECT_EXPONENT = -0.25  # a more cautious shrink after a rejection
MAX_GROWTH = 5.0  # after an accepted sub-step (also when the error is below ERROR_FLOOR)
MAX_SHRINK = 0.2  # after an accepted sub-step: never below this factor
REJECT_SHRINK = 0.1  # after a rejected sub-step: never below this factor
ERROR_FLOOR = 1e-10  # below it the error says nothing about the step size
MAX_REJECTIONS = 200  # in one communication step
MAX_SUBSTEPS = 200_000  # in one communication step: more is refused, never a hang. At rest the sub-step is
# held by the explicit method's stability (25-65 sub-steps a simulated second, Table 3): about 3000 s
FIRST_SUBSTEP = 1e-3  # s, when no sub-step size has been carried over yet
MIN_SUBSTEP = 1e-14  # relative to max(1 s, h): accepted whatever its error
# s: a stage outside the spring's domain in a sub-step no longer than this means the trajectory itself
# reaches the edge (the disk moves by about v * 1e-9 s, a nanometre at 1 m/s): the DomainError is raised.
# Longer sub-steps are rejected and shrunk by REJECT_SHRINK, as after a too large error.
EDGE_SUBSTEP = 1e-9
LAST_SLACK = 1e-12  # a sub-step that reaches within this fraction of the step's end is its last
VELOCITY_SCALE = 100.0  # 1/s: absolute velocity tolerance = tolerance * L * VELOCITY_SCALE (L per 10 ms)
STAGE_SWEEPS = 8  # solving a sub-step's stages together: at most this many sweeps, then one at a time
STAGE_X_TOL = 1e-13  # relative to L: the stages have settled when the last sweep moved them by less


def _stages_together(batch, acc, x, v, k1v, hs, ph, F_ext, x_tol):
    """The Dormand-Prince stages of one sub-step with all six forces solved together (``batch``).

    The stage states depend on the earlier stages' forces, so the forces are
    iterated: from the warm start's force at every stage, each sweep places
    the stages with the current forces and takes one chord iteration of all
    six shapes there (:class:`tubular_dea.collocation.ChordBatch`). Done when
    the shapes have converged and the stages moved by less than x_tol (m)
    in the last sweep: a stage moves by about hs^2/m times the change of the
    forces, so two or three sweeps settle both. Returns (xn, vn, k7v, ex,
    ev) as :func:`integrate` uses them, or None if the batch cannot converge
    (the caller takes the stages in turn).
    """
    F = [batch.force0] * 6
    prev = None
    for _ in range(STAGE_SWEEPS):
        v2 = v + hs * _A21 * k1v
        k2v = acc(F[0], v2, F_ext)
        v3 = v + hs * (_A31 * k1v + _A32 * k2v)
        k3v = acc(F[1], v3, F_ext)
        v4 = v + hs * (_A41 * k1v + _A42 * k2v + _A43 * k3v)
        k4v = acc(F[2], v4, F_ext)
        v5 = v + hs * (_A51 * k1v + _A52 * k2v + _A53 * k3v + _A54 * k4v)
        k5v = acc(F[3], v5, F_ext)
        v6 = v + hs * (_A61 * k1v + _A62 * k2v + _A63 * k3v + _A64 * k4v + _A65 * k5v)
        k6v = acc(F[4], v6, F_ext)
        vn = v + hs * (_B1 * k1v + _B3 * k3v + _B4 * k4v + _B5 * k5v + _B6 * k6v)
        k7v = acc(F[5], vn, F_ext)
        # positions (k_ix = v_i)
        xs = (x + hs * _A21 * v,
              x + hs * (_A31 * v + _A32 * v2),
              x + hs * (_A41 * v + _A42 * v2 + _A43 * v3),
              x + hs * (_A51 * v + _A52 * v2 + _A53 * v3 + _A54 * v4),
              x + hs * (_A61 * v + _A62 * v2 + _A63 * v3 + _A64 * v4 + _A65 * v5),
              x + hs * (_B1 * v + _B3 * v3 + _B4 * v4 + _B5 * v5 + _B6 * v6))
        if prev is not None and done and max(abs(a - b) for a, b in zip(xs, prev)) < x_tol:
            ex = hs * (_E1 * v + _E3 * v3 + _E4 * v4 + _E5 * v5 + _E6 * v6 + _E7 * vn)
            ev = hs * (_E1 * k1v + _E3 * k3v + _E4 * k4v + _E5 * k5v + _E6 * k6v + _E7 * k7v)
            return xs[5], vn, k7v, ex, ev
        done = batch.sweep(xs, ph)
        if done is None:
            return None
        F = batch.forces
        prev = xs
    return None
