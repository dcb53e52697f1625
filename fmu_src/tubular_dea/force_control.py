"""The force-controlled shape problem: the load F given, the end position sought (section 2).

Solved through the displacement-controlled problem of
:class:`tubular_dea.shape.ShapeSolver` (dimensionless: zeta = x1/(2R),
t = F/(2 pi R H mu), e = Phi*^2). The tension t(zeta) at fixed voltage
rises to a maximum, the limit point (pull-in), and falls beyond it; the
physical root is the one on the rising branch, and a load above the
maximum has no equilibrium (PullInError).
"""
from __future__ import annotations

from .closed_form import cylinder_stretch_dimensionless
from .errors import ConvergenceError, NoPositiveRootError, PullInError, ShapeFamilyEndError, SlackMembraneError

MAX_ITER = 100  # safeguarded Newton on zeta, and the fold's secant search
FOLD_SCAN = 0.02  # step (of the half length) when scanning upwards for the fold
FOLD_SCAN_END = 3.0  # no fold is sought beyond stretch 3


def _try(solver, zeta, e, taut):
    """('slack' | 'end' | 'ok', state): the displacement-controlled solve at zeta.

    Above a taut state a shape that needs too many points is the end of the
    family; below any, it is the singular shape just above the slack end.
    """
    try:
        return "ok", solver.solve_zeta(zeta, e)
    except SlackMembraneError:
        return "slack", None
    except ConvergenceError:
        return ("end" if taut else "slack"), None
    except ShapeFamilyEndError:
        return "end", None


def force_state(solver, t_target, e, warm):
    """Stable root of t(zeta) = t_target.

    Newton on zeta inside a bracket [lo, hi]: lo is on the rising branch
    below the root, hi beyond it (t > target, or past the fold where
    dt/dzeta <= 0 or the shape family ends). Starting from the uniform
    cylinder's stretch, a lower bound, the iteration climbs the rising
    branch, so it finds the physical (stable) root, never the one on
    the falling branch.
    """
    if e >= 1.0:
        raise NoPositiveRootError("A = 1 - (Phi* r/R)^2 <= 0 at the disks: eq 24 has no positive root")
    half = solver.half
    lam_c = cylinder_stretch_dimensionless(t_target, e)
    last = solver.last
    if warm and last is not None and abs(last.e - e) < 0.05 and abs(last.t - t_target) < 0.5 * t_target:
        zeta = last.zeta  # a nearby solution: start from it
    else:
        zeta = half * lam_c
    lo, hi = half * min(1.0, lam_c), None
    taut = False  # a taut shape has been found on the way up
    for _ in range(MAX_ITER):
        kind, st = _try(solver, zeta, e, taut)
        if kind == "slack":  # move up
            lo = zeta
            zeta = 0.5 * (zeta + hi) if hi is not None else zeta + 0.01 * half
            continue
        taut = taut or kind == "ok"
        if st is None or st.dt_dzeta <= 0.0:
            # Past the fold: is the load above the largest force?
            top = fold(solver, lo, zeta, e)
            if top.t < t_target * (1.0 - 1e-12):
                fs = solver.p.force_scale
                raise PullInError(
                    f"load {t_target * fs:.6g} N exceeds the largest axial force {top.t * fs:.6g} N "
                    f"the membrane carries at this voltage (limit point at x1/L = {top.zeta / half:.6g})"
                )
            hi = top.zeta
            if top.t - t_target <= 1e-12 * t_target:
                return top
            zeta = 0.5 * (lo + hi)
            continue
        g = st.t - t_target
        if abs(g) <= 1e-13 * t_target:
            return st
        if g < 0:
            lo = max(lo, zeta)
        else:
            hi = zeta if hi is None else min(hi, zeta)
        z_new = zeta - g / st.dt_dzeta
        if not (z_new > lo and (hi is None or z_new < hi)):
            z_new = 0.5 * (lo + hi) if hi is not None else zeta + 2.0 * (zeta - lo) + 1e-3
        if abs(z_new - zeta) <= 1e-14 * zeta or (hi is not None and hi - lo <= 1e-14 * hi):
            return st
        zeta = z_new
    raise ConvergenceError(f"force-controlled solve did not converge (t = {t_target:.6g}, e = {e:.6g})")


def classify(solver, z, e, rise=None):
    """Kind of end position z: 'rise' (rising branch), 'beyond' the fold, or 'slack'; and the state.

    A shape that needs more Chebyshev points than allowed is singular:
    below a known rising state that is the slack end, above it the end
    of the family. Once a rising state is known (the solver's warm start is
    next to z) a failed Newton solve is taken as the end without the
    continuation's walk towards it, which would cost twenty solves to say the same.
    """
    try:
        st = solver.solve_zeta(z, e, walk=rise is None)
    except SlackMembraneError:
        return "slack", None
    except ConvergenceError:
        return ("beyond" if rise is not None and z > rise.zeta else "slack"), None
    except ShapeFamilyEndError:
        return "beyond", None
    return ("rise" if st.dt_dzeta > 0.0 else "beyond"), st


def _bracket(solver, z_a, z_b, e):
    """(rise, beyond, z_beyond, z_slack) from the two ends, scanning upwards until beyond the fold."""
    rise = beyond = None
    z_beyond = None
    z_slack = solver.half  # below: compression for sure
    for z in (z_a, z_b):
        kind, st = classify(solver, z, e, rise)
        if kind == "rise":
            rise = st if rise is None or st.zeta > rise.zeta else rise
        elif kind == "beyond":
            if z_beyond is None or z < z_beyond:
                z_beyond, beyond = z, st
        else:
            z_slack = max(z_slack, z)
    z = max(z_a, z_b)
    while z_beyond is None:  # both ends rise or are slack: look further up
        z += FOLD_SCAN * solver.half
        if z > FOLD_SCAN_END * solver.half:
            raise ConvergenceError(f"no limit point below x1/L = {FOLD_SCAN_END} at Phi*^2 = {e:.6g}")
        kind, st = classify(solver, z, e, rise)
        if kind == "beyond":
            z_beyond, beyond = z, st
        elif kind == "rise":
            rise = st
    return rise, beyond, z_beyond, z_slack


def fold(solver, z_a, z_b, e):
    """The state of largest t(zeta) (the limit point) for zeta near [z_a, z_b].

    Each trial end position is rising (dt/dzeta > 0), beyond the fold
    (dt/dzeta <= 0, or no shape: the family has ended) or slack. The
    bracket [rising, beyond] is narrowed by secant steps on
    dt/dzeta = 0 where both ends have a derivative, by bisection
    elsewhere; slack points move the search up (at small loads the
    rising branch is short and lies just above the slack end).
    """
    rise, beyond, z_beyond, z_slack = _bracket(solver, z_a, z_b, e)
    for _ in range(MAX_ITER):
        if rise is None:
            z = 0.5 * (z_slack + z_beyond)
        elif beyond is not None:
            da, db = rise.dt_dzeta, beyond.dt_dzeta
            z = beyond.zeta - db * (beyond.zeta - rise.zeta) / (db - da)
            width = beyond.zeta - rise.zeta
            if not (rise.zeta + 0.01 * width < z < beyond.zeta - 0.01 * width):
                z = 0.5 * (rise.zeta + beyond.zeta)
        else:
            z = 0.5 * (rise.zeta + z_beyond)
        kind, st = classify(solver, z, e, rise)
        if kind == "rise":
            rise = st
        elif kind == "beyond":
            z_beyond, beyond = z, st
        else:
            z_slack = z
        if rise is not None:
            if z_beyond - rise.zeta < 1e-12 * z_beyond or abs(rise.dt_dzeta) < 1e-13:
                break
            if beyond is not None and abs(beyond.dt_dzeta) < 1e-13:
                break
        elif z_beyond - z_slack < 1e-12 * z_beyond:
            raise SlackMembraneError(f"no taut rising branch at Phi*^2 = {e:.6g}")
    if rise is None:
        raise SlackMembraneError(f"no taut rising branch at Phi*^2 = {e:.6g}")
    return rise if (beyond is None or rise.t >= beyond.t) else beyond
