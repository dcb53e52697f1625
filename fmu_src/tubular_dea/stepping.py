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
  sub-step's six stages together (:func:`tubular_dea.dormand_prince._stages_together`);
  the stages in turn, one force call each, stay the fallback and every other spring's path.

A step the physics cannot take raises (DomainError, ConvergenceError, or
StepInputError for a bad input) and leaves the state as it was. A stage that
falls outside the spring's domain (a sub-step grown past the trajectory, a
stage beyond the limit point) rejects its sub-step like a too large error;
only when the trajectory itself reaches the domain's edge, a sub-step of
:data:`~tubular_dea.dormand_prince.EDGE_SUBSTEP` still leaving it, is the DomainError raised: then no
smaller communication step can avoid it (the FMUs report it as terminal).
:meth:`Plant.snapshot` and :meth:`Plant.restore` save and restore everything
a step depends on, the spring's warm start included, so that a restored
plant replays its trajectory bit for bit.

The integrators themselves are ordinary functions in :mod:`tubular_dea.generated.integrators`, one per
count of integrated states, written from :func:`integrator_source` by ``python -m tubular_dea_build.generate``
(committed; ``tests/test_generated.py`` fails when they are stale): a traceback names their lines.
"""
from __future__ import annotations

import math
from typing import NamedTuple

# the tableau and the step-size control live in dormand_prince (the generated integrators import them from
# there); re-exported here, where the native build and the tests read them
from .dormand_prince import (ACCEPT_EXPONENT, DORMAND_PRINCE, EDGE_SUBSTEP, ERROR_FLOOR,  # noqa: F401
                             FIRST_SUBSTEP, LAST_SLACK, MAX_GROWTH, MAX_REJECTIONS, MAX_SHRINK, MAX_SUBSTEPS,
                             MIN_SUBSTEP, REJECT_EXPONENT, REJECT_SHRINK, SAFETY, STAGE_SWEEPS, STAGE_X_TOL,
                             VELOCITY_SCALE, ButcherTableau)
from .errors import StepInputError
from .generated import integrators as _generated
from .params import BRANCHES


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
    :data:`DORMAND_PRINCE` (:func:`integrator_source`, written into
    :mod:`tubular_dea.generated.integrators`): plain floats, the
    stages unrolled, no per-stage function call for phi, and the first
    stage reused (FSAL) when the state and the force input are those the
    last step ended with. With x1 and v only it is, operation for
    operation, the hand-unrolled stepper it replaced (the stored
    trajectories are unchanged to the bit).
    """
    charge = getattr(model, "phi_integrated", False)
    return integrator(len(y), charge)(model, y, phi0, h, u, F_ext, rtol, substep, fsal)


#: The most states an integrator integrates: x1, v, phi (the charge circuit) and two per viscoelastic branch.
MAX_INTEGRATED = 3 + 2 * len(BRANCHES)
#: The integrators generated (:mod:`tubular_dea.generated.integrators`): (n, charge) for every count of
#: integrated states up to :data:`MAX_INTEGRATED`, with and without the charge circuit (its phi among them).
#: The model has n = 2 + 2 b, or 3 + 2 b with the charge circuit (b branches on); the other counts serve a
#: model with states of its own (a subclass of DynamicModel that adds one).
INTEGRATOR_SHAPES = tuple((n, charge) for charge in (False, True) for n in range(3 if charge else 2,
                                                                                  MAX_INTEGRATED + 1))


def integrator_name(n: int, charge: bool = False) -> str:
    """The generated integrator's name: ``integrate_3``, ``integrate_charge_5``."""
    return f"integrate_charge_{n}" if charge else f"integrate_{n}"


def integrator(n: int, charge: bool = False):
    """The integrator of n states (:func:`integrate`'s body): the generated function of that (n, charge)."""
    try:
        return _generated.INTEGRATORS[n, charge]
    except KeyError:
        raise ValueError(f"no integrator of {n} states{' with the charge circuit' if charge else ''}: the "
                         f"generated ones (stepping.INTEGRATOR_SHAPES) integrate 2 to {MAX_INTEGRATED} states; "
                         "widen it and regenerate with python -m tubular_dea_build.generate") from None


def _lin(coefs, names):
    """'c1 * n1 + c2 * n2 ...' over the non-zero coefficients (None: zero), named as in this module."""
    return " + ".join(f"{c} * {n}" for c, n in zip(coefs, names) if c is not None)


def integrator_source(n: int, charge: bool = False, name: str | None = None) -> str:
    """The Python source of the integrator of n states (x1, v and n - 2 internal states), a function
    named ``name`` (default :func:`integrator_name`) whose globals are those
    :mod:`tubular_dea.generated.integrators` imports (``tubular_dea_build.generate.INTEGRATOR_GLOBALS``:
    math, the errors, :mod:`tubular_dea.dormand_prince`'s constants).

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
    tb = DORMAND_PRINCE
    a_names = [[f"({tb.a[i][j]!r})" if tb.a[i][j] != 0.0 else None for j in range(len(tb.a[i]))]
               for i in range(len(tb.a))]
    e_names = [f"({tb.e[j]!r})" if tb.e[j] != 0.0 else None for j in range(7)]
    ys = ", ".join(f"y{j}" for j in J)
    internal = n - (3 if charge else 2)
    what = ("x1, v, phi" if charge else "x1, v") + (f" and {internal} internal" if internal else "")
    L = [f"def {name or integrator_name(n, charge)}(model, y, phi0, h, u, F_ext, rtol, substep, fsal):",
         f'    """tubular_dea.stepping.integrate for {n} states ({what})."""',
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
    L.append("    k0_1 = y1")
    if n == 2:  # the exact shape's stage batch knows x1 and v only: with internal states the stages go in turn
        L.append("    stages = getattr(model.spring, 'stage_batch', None)  # the spring solves a sub-step's stages at once")
    L += ["    max_substeps = getattr(model.spring, 'max_substeps', MAX_SUBSTEPS)  # fewer where a force costs a solve",
          "    x_tol = STAGE_X_TOL * p.L",
          "    n_reject = n_sub = 0",
          "    while s < h:",
          "        last = s + hs >= h * (1.0 - LAST_SLACK)",
          "        proposed = hs",
          "        if last:",
          "            hs = h - s"]
    if n == 2:
        L.append("        out = None")
    L.append("        try:  # free in Python 3.11 when nothing is raised")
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
        ph = None if charge else "ph_end" if i >= 6 else f"u + d0 * exp(-(s + {tb.c[i - 2]!r} * hs) * inv_tau)"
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
    L.append("        if err <= 1.0 or hs <= MIN_SUBSTEP * max(1.0, h):")
    if n == 2:
        L += ["            if out is not None:",
              "                batch.commit()  # the end state becomes the solver's warm start"]
    L += ["            s = h if last else s + hs",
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
