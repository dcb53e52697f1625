"""Time stepping of the lumped model (eqs 29-31): the plant as a co-simulation step needs it.

:class:`Plant` holds the states (x1, v, phi) of a :class:`~tubular_dea.dynamics.DynamicModel`
and advances them over a step h with the inputs u and F_ext held (zero-order
hold, as in co-simulation):

* the RC circuit, tau dphi/dt = u - phi (eq 31), is linear and is integrated
  exactly: phi(t + s) = u + (phi(t) - u) exp(-s/tau), so any tau is stable,
  however small against the step; with the ideal source phi = u;
* the mechanics (eqs 29-30), driven by that exact phi(t), by an adaptive
  Dormand-Prince 5(4) method (:func:`integrate`) with step-size control on a
  mixed absolute/relative error (tolerance ``tolerance``), as many sub-steps
  as the step needs; the last accepted sub-step size is carried over to the
  next step, and the last stage is reused as the next step's first while
  the state and the force input are unchanged (FSAL). A spring that can
  solve several shapes at once (the exact shape, ``stage_batch``) gets a
  sub-step's six stages together (:func:`_stages_together`); the stages in
  turn, one force call each, stay the fallback and every other spring's path.

A step the physics cannot take raises (DomainError, ConvergenceError, or
StepInputError for a bad input) and leaves the state as it was. A stage that
falls outside the spring's domain (a sub-step grown past the trajectory, a
stage beyond the limit point) rejects its sub-step like a too large error;
only when the trajectory itself reaches the domain's edge, a sub-step of
:data:`EDGE_SUBSTEP` still leaving it, is the DomainError raised: then no
smaller communication step can avoid it (the FMUs report it as terminal).
:meth:`Plant.snapshot` and :meth:`Plant.restore` save and restore everything
a step depends on, the spring's warm start included, so that a restored
plant replays its trajectory bit for bit.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from .errors import ContactError, ConvergenceError, DomainError, StepInputError  # noqa: F401 -- DomainError: the generated integrator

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


class PlantState(NamedTuple):
    """Everything a step depends on: restoring it replays the trajectory bit for bit."""

    y: tuple  # the integrated states (x1, v, internal states), DynamicModel.integrated_states
    phi: float
    substep: float | None  # carried-over sub-step size
    fsal: tuple | None  # (y, membrane voltage, F_ext, derivatives of y[1:]) at the end of the last step
    warm_start: object  # the spring's (None for the closed forms)

    def to_plain(self):
        """Lists, floats and None only (JSON); the warm start through its own ``to_plain``."""
        fsal = None if self.fsal is None else [list(self.fsal[0]), self.fsal[1], self.fsal[2], list(self.fsal[3])]
        warm = self.warm_start.to_plain() if self.warm_start is not None else None
        return [list(self.y), self.phi, self.substep, fsal, warm]

    @classmethod
    def from_plain(cls, plain, warm_from_plain):
        y, phi, substep, fsal, warm = plain
        if fsal is not None:  # tuples again: the FSAL test compares the state tuple itself
            fsal = (tuple(fsal[0]), fsal[1], fsal[2], tuple(fsal[3]))
        return cls(tuple(y), phi, substep, fsal, warm_from_plain(warm) if warm is not None else None)


class Plant:
    """States of a :class:`~tubular_dea.dynamics.DynamicModel` and their time stepping.

    The states are the model's, in its declared order (``model.state_names``:
    x1, v, phi, then any internal states); :func:`integrate` advances those
    it integrates (``model.integrated_states``) and the RC circuit's phi.

    Parameters
    ----------
    model : DynamicModel
    x1, v, phi : float
        Initial states: position (m), velocity (m/s), membrane voltage (V).
    tolerance : float
        Relative tolerance of the Dormand-Prince 5(4) integration of the mechanics.
    internal : tuple of float
        Initial states of the viscoelastic branches (a1, a3 of each branch on), default the model's
        rest values (relaxed at x1). With the charge circuit phi is integrated too: it is ``y[2]``.
    """

    def __init__(self, model, x1: float, v: float = 0.0, phi: float = 0.0, tolerance: float = 1e-8,
                 internal=None):
        self.model = model
        self._charge = getattr(model, "phi_integrated", False)  # the charge circuit: phi is y[2]
        z = model.internal_rest(x1) if internal is None else internal
        self.y = (x1, v, phi, *z) if self._charge else (x1, v, *z)
        self._phi = phi
        self.tolerance = tolerance
        self._substep = None
        self._fsal = None
        self._integrate = integrator(len(self.y), self._charge)  # generated for the model's states

    @property
    def phi(self) -> float:
        return self.y[2] if self._charge else self._phi

    @phi.setter
    def phi(self, value):
        if self._charge:
            self.y = (self.y[0], self.y[1], value, *self.y[3:])
        else:
            self._phi = value

    @property
    def x1(self) -> float:
        return self.y[0]

    @x1.setter
    def x1(self, value):
        self.y = (value, *self.y[1:])

    @property
    def v(self) -> float:
        return self.y[1]

    @v.setter
    def v(self, value):
        self.y = (self.y[0], value, *self.y[2:])

    @property
    def states(self) -> tuple:
        """All states in the model's declared order (x1, v, phi, internal states)."""
        if self._charge:
            return self.y
        return (self.y[0], self.y[1], self._phi, *self.y[2:])

    @states.setter
    def states(self, values):
        if self._charge:
            self.y = tuple(values)
            return
        x1, v, phi, *z = values
        self.y, self._phi = (x1, v, *z), phi

    def derivatives(self, u: float, F_ext: float = 0.0, F_el: float | None = None):
        """The states' time derivatives in their declared order (eqs 29-31); see DynamicModel.rhs."""
        return self.model.derivatives(self.states, u, F_ext, F_el)

    def step(self, h: float, u: float, F_ext: float = 0.0) -> None:
        """Advance the states by h (s) with u (V) and F_ext (N) held.

        Raises StepInputError (non-finite input, h not finite and > 0),
        DomainError (ContactError when the bottom disk would reach the top
        disk, x1 <= 0) or ConvergenceError; the state is then unchanged.
        """
        if not (math.isfinite(u) and math.isfinite(F_ext)):
            raise StepInputError(f"non-finite input: u = {u!r}, F_ext = {F_ext!r}")
        if not (math.isfinite(h) and h > 0.0):
            raise StepInputError(f"communication step must be finite and > 0, got {h!r}")
        spring = self.model.spring
        warm = spring.warm_start() if spring.has_warm_start else None
        try:  # the integrator also refuses a non-finite end state and x1 <= 0 (ContactError)
            y, phi, substep, fsal = self._integrate(self.model, self.y, self._phi, h, u, F_ext, self.tolerance,
                                                    self._substep, self._fsal)
        except BaseException:
            if spring.has_warm_start:  # a rejected step leaves no trace, in the solver's warm start neither
                spring.set_warm_start(warm)
            raise
        self.y, self._phi, self._substep, self._fsal = y, phi, substep, fsal

    def snapshot(self) -> PlantState:
        return PlantState(self.y, self._phi, self._substep, self._fsal, self.model.spring.warm_start())

    def restore(self, state: PlantState) -> None:
        self.y, self._phi, self._substep, self._fsal, warm = state
        self.model.spring.set_warm_start(warm)


def integrate(model, y, phi0, h, u, F_ext, rtol, substep=None, fsal=None):
    """One step of h: exact RC circuit, adaptive Dormand-Prince 5(4) for the mechanical states.

    ``y`` is the tuple of the states the method integrates, in the model's
    declared order (:attr:`DynamicModel.integrated_states`: x1, v, then any
    internal states); the RC circuit's phi is integrated exactly beside
    them. Returns (y, phi, substep, fsal) at the end; raises what the spring
    raises, or ConvergenceError after MAX_REJECTIONS rejected sub-steps or
    when the step would need more than MAX_SUBSTEPS (the spring's
    ``max_substeps`` where it has one). The sub-step size carried
    to the next step is the one error control proposed, not a last sub-step
    the communication point cut short (a 5e-324 s step carries nothing of itself).

    The body is generated for the model's number of states from
    :data:`DORMAND_PRINCE` (:func:`integrator_source`): plain floats, the
    stages unrolled, no per-stage function call for phi, and the first
    stage reused (FSAL) when the state and the force input are those the
    last step ended with. With x1 and v only it is, operation for
    operation, the hand-unrolled stepper it replaced (the stored
    trajectories are unchanged to the bit).
    """
    charge = getattr(model, "phi_integrated", False)
    return integrator(len(y), charge)(model, y, phi0, h, u, F_ext, rtol, substep, fsal)


_INTEGRATORS = {}


def integrator(n: int, charge: bool = False):
    """The integrator of n states (:func:`integrate`'s body), generated once per (n, charge)."""
    fn = _INTEGRATORS.get((n, charge))
    if fn is None:
        fn = _INTEGRATORS[n, charge] = _compile(n, charge)
    return fn


def _lin(coefs, names):
    """'c1 * n1 + c2 * n2 ...' over the non-zero coefficients (None: zero), named as in this module."""
    return " + ".join(f"{c} * {n}" for c, n in zip(coefs, names) if c is not None)


def integrator_source(n: int, charge: bool = False) -> str:
    """The Python source of the integrator of n states (x1, v and n - 2 internal states).

    State j at stage i is ``y{j}_{i}``, its derivative ``k{j}_{i}``; x1's
    derivative is v (eq 29); the others are the model's: eq 30's
    acceleration alone for n = 2, ``model.rates`` otherwise. With ``charge`` (the charge circuit) y2
    is phi, integrated with the rest: each stage's force is at its own y2, ``rates`` takes u after
    F_ext, and the FSAL key is u (the rates depend on it directly) instead of the membrane voltage.
    """
    if n < (3 if charge else 2):
        raise ValueError("the integrated states are x1, v (phi with the charge circuit) and any internal states")
    J = range(n)
    # the tableau's numbers as literals (constants to the byte code, not globals looked up at every stage)
    a_names = [[f"({_TB.a[i][j]!r})" if _TB.a[i][j] != 0.0 else None for j in range(len(_TB.a[i]))]
               for i in range(len(_TB.a))]
    e_names = [f"({_TB.e[j]!r})" if _TB.e[j] != 0.0 else None for j in range(7)]
    ys = ", ".join(f"y{j}" for j in J)
    L = ["def _integrate(model, y, phi0, h, u, F_ext, rtol, substep, fsal):",
         f"    {ys}, = y",
         "    p = model.p",
         "    force = model.spring.force",
         "    acc = model.acceleration" if n == 2 else "    rates = model.rates",
         "    exp = math.exp",
         "    phi_m = model.membrane_voltage",
         "    phi_start = phi_m(phi0, u)",
         "    d0 = phi_start - u",
         "    inv_tau = 1.0 / p.tau",
         "    atol0 = rtol * p.L",
         "    atol1 = rtol * p.L * VELOCITY_SCALE"]
    if n > 2:
        L.append("    ia = model.internal_atol")
    for j in range(2, n):  # the native stepper's operations: rtol * L * in_L, then + rtol * abs where abs != 0
        L += [f"    atol{j} = rtol * p.L * ia[{j - 2}][0]",
              f"    if ia[{j - 2}][1] != 0.0:",
              f"        atol{j} += rtol * ia[{j - 2}][1]"]
    L += ["    s = 0.0",
          "    hs = substep if substep is not None else min(h, FIRST_SUBSTEP)  # the loop cuts it to h",
          f"    if fsal is not None and fsal[0] == y and fsal[1] == {'u' if charge else 'phi_start'} and fsal[2] == F_ext:",
          f"        {', '.join(f'k{j}_1' for j in range(1, n))}, = fsal[3]",
          "    else:"]

    def rhs(i, ph, indent):
        st = ", ".join(f"y{j}_{i}" if i != 1 else f"y{j}" for j in J)
        yi = (lambda j: f"y{j}_{i}") if i != 1 else (lambda j: f"y{j}")
        if n == 2:
            return [f"{indent}k1_{i} = acc(force({yi(0)}, {ph}), {yi(1)}, F_ext)"]
        if charge:
            return [f"{indent}{', '.join(f'k{j}_{i}' for j in range(1, n))}, = rates(force({yi(0)}, {yi(2)}), {st}, "
                    "F_ext, u)"]
        return [f"{indent}{', '.join(f'k{j}_{i}' for j in range(1, n))}, = rates(force({yi(0)}, {ph}), {st}, F_ext)"]

    L += rhs(1, "u + d0", "        ")
    L += ["    k0_1 = y1",
          # the exact shape's stage batch knows x1 and v only: with internal states the stages go in turn
          "    stages = getattr(model.spring, 'stage_batch', None)  # the spring solves a sub-step's stages at once"
          if n == 2 else "    stages = None",
          "    max_substeps = getattr(model.spring, 'max_substeps', MAX_SUBSTEPS)  # fewer where a force costs a solve",
          "    x_tol = STAGE_X_TOL * p.L",
          "    n_reject = n_sub = 0",
          "    while s < h:",
          "        last = s + hs >= h * (1.0 - LAST_SLACK)",
          "        proposed = hs",
          "        if last:",
          "            hs = h - s",
          "        out = None",
          "        try:  # free in Python 3.11 when nothing is raised"]
    if n == 2:
        L += ["            if stages is not None:",
          "                batch = stages()  # None when the solver has no factorization to iterate with yet",
          "                if batch is not None:",
          "                    ph_end = u + d0 * exp(-(s + hs) * inv_tau)",
          "                    ph = (u + d0 * exp(-(s + _C2 * hs) * inv_tau), u + d0 * exp(-(s + _C3 * hs) * inv_tau),",
          "                          u + d0 * exp(-(s + _C4 * hs) * inv_tau), u + d0 * exp(-(s + _C5 * hs) * inv_tau),",
          "                          ph_end, ph_end)",
          "                    out = _stages_together(batch, acc, y0, y1, k1_1, hs, ph, F_ext, x_tol)",
          "            if out is not None:",
          "                y0_7, y1_7, k1_7, e0, e1 = out",
          "                k0_7 = y1_7",
          "            else:"]
        ind = "                "
    else:
        ind = "            "
    for i in range(2, 8):  # stages 2..7 (7: the solution, FSAL)
        row = a_names[i - 2]
        if i == 6 and not charge:
            L.append(f"{ind}ph_end = u + d0 * exp(-(s + hs) * inv_tau)")
        for j in J:
            ks = [f"k{j}_{m + 1}" for m in range(len(row))]
            if i == 2:
                L.append(f"{ind}y{j}_2 = y{j} + hs * {row[0]} * k{j}_1")
            else:
                L.append(f"{ind}y{j}_{i} = y{j} + hs * ({_lin(row, ks)})")
        L.append(f"{ind}k0_{i} = y1_{i}")
        ph = None if charge else "ph_end" if i >= 6 else f"u + d0 * exp(-(s + {_TB.c[i - 2]!r} * hs) * inv_tau)"
        L += rhs(i, ph, ind)
    for j in J:
        L.append(f"{ind}e{j} = hs * ({_lin(e_names, [f'k{j}_{m + 1}' for m in range(7)])})")
    L += ["        except DomainError:",
          "            if hs <= EDGE_SUBSTEP:  # the trajectory itself reaches the domain's edge",
          "                raise",
          "            n_reject += 1  # a stage overshot into where the spring has no force: a smaller sub-step",
          "            if n_reject > MAX_REJECTIONS:",
          "                raise ConvergenceError('internal integration: too many rejected sub-steps') from None",
          "            hs *= REJECT_SHRINK",
          "            continue"]
    for j in J:
        L.append(f"        sc{j} = atol{j} + rtol * max(abs(y{j}), abs(y{j}_7))")
    L.append(f"        err = math.sqrt({1.0 / n!r} * ({' + '.join(f'(e{j} / sc{j}) ** 2' for j in J)}))")
    L += ["        if err <= 1.0 or hs <= MIN_SUBSTEP * max(1.0, h):",
          "            if out is not None:",
          "                batch.commit()  # the end state becomes the solver's warm start",
          "            s = h if last else s + hs",
          f"            {ys} = {', '.join(f'y{j}_7' for j in J)}",
          f"            {', '.join(f'k{j}_1' for j in J)} = {', '.join(f'k{j}_7' for j in J)}  # FSAL",
          "            fac = SAFETY * err ** ACCEPT_EXPONENT if err > ERROR_FLOOR else MAX_GROWTH",
          "            hs = hs * min(MAX_GROWTH, max(MAX_SHRINK, fac))",
          "            substep = hs if hs >= proposed or not last else proposed",
          "            n_sub += 1",
          "            if n_sub >= max_substeps and s < h:",
          "                raise ConvergenceError(f'a communication step of {h:.6g} s needs more than {max_substeps} '",
          "                                       'internal sub-steps: take shorter steps')",
          "        else:",
          "            n_reject += 1",
          "            if n_reject > MAX_REJECTIONS:",
          "                raise ConvergenceError('internal integration: too many rejected sub-steps')",
          "            hs *= max(REJECT_SHRINK, SAFETY * err ** REJECT_EXPONENT)",
          f"    if not ({' and '.join(f'math.isfinite(y{j})' for j in J)}):",
          "        raise ConvergenceError(f'the step by {h:.3g} s gave a non-finite state')",
          "    if y0 <= 0.0:",
          "        raise ContactError(f'the step by {h:.3g} s would take the bottom disk to x1 = {y0:.6g} m, '",
          "                           'through the top disk (x1 <= 0): the model has no contact')",
          "    phi = y2" if charge else "    phi = u + d0 * exp(-h * inv_tau)",
          "    # k_7 is the derivative at the new state for this membrane voltage and F_ext: reusable while",
          "    # none of them changes (with the ideal source the membrane voltage is the next step's u).",
          f"    y = ({ys},)",
          f"    return y, phi, substep, (y, {'u' if charge else 'phi_m(phi, u)'}, F_ext, "
          f"({', '.join(f'k{j}_1' for j in range(1, n))},))"]
    return "\n".join(L) + "\n"


def _compile(n, charge=False):
    namespace = dict(globals())
    exec(compile(integrator_source(n, charge), f"<tubular_dea.stepping integrator of {n} states>", "exec"), namespace)
    return namespace["_integrate"]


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
