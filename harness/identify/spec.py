"""What ``harness identify`` fits: the parameters' names, start values, fixed values and bounds, checked.

The names and bounds are the FMU's own (:data:`tubular_dea_fmu.variables.VARIABLES`: its real parameters,
each with ``min`` / ``max`` and whether the min itself is refused), so a value the FMU would refuse is
refused here first, naming the parameter.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from difflib import get_close_matches

from tubular_dea import SHAPE_MODELS
from tubular_dea.params import PRESETS, TABLE3, unit_hints
from tubular_dea.viscoelastic import material, material_parameters
from tubular_dea_fmu.variables import PHYSICAL

from .records import REAL_PARAMETERS, IdentifyError, check_bounds

#: What --fit may name: the physical parameters (initial states and tolerances are no property of a tube).
FITTABLE = PHYSICAL
DEFAULT_FIT = ("mu", "c", "tau")


def _known(name, allowed, option):
    if name in allowed:
        return
    close = get_close_matches(name, list(allowed), n=3)
    hint = f"; did you mean {', '.join(close)}?" if close else f"; the FMU's: {', '.join(allowed)}"
    raise IdentifyError(f"{option}: {name!r} is not a real parameter of the FMU{hint}")


def _assignments(items, option):
    out = {}
    for item in items or ():
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep:
            raise IdentifyError(f"{option} {item!r}: expected NAME=VALUE")
        _known(name, REAL_PARAMETERS, option)
        try:
            value = float(text)
        except ValueError:
            raise IdentifyError(f"{option} {name}: {text!r} is not a number") from None
        check_bounds(name, value, f"{option} {name}")
        out[name] = value
    return out


def geometry(text):
    """``table1`` / ``table3`` (the preset's R, H, L and its mu as start) or ``R,H,L`` in m."""
    if text is None:
        return {}
    if text.lower() in PRESETS:
        p = PRESETS[text.lower()]
        return {"R": p.R, "H": p.H, "L": p.L, "mu": p.mu}
    parts = text.split(",")
    try:
        R, H, L = (float(x) for x in parts)
    except ValueError:
        raise IdentifyError(f"--geometry {text!r}: expected table1, table3 or R,H,L (three numbers in m)") from None
    values = {"R": R, "H": H, "L": L}
    for name, value in values.items():
        check_bounds(name, value, "--geometry")
    return values


@dataclass
class Problem:
    """The fit's set-up: what is free, where it starts, what is held.

    Attributes
    ----------
    fit : tuple of str
        The free parameters, in the order of the estimates.
    start : dict
        Start value of each free parameter.
    fixed : dict
        Every other FMU start value set (shape_model and the physical parameters).
    shape_model : str
    bias : float or None
        Bias voltage of the frequency records (V).
    """

    fit: tuple
    start: dict
    fixed: dict
    shape_model: str
    bias: float | None = None

    def values(self, free=None) -> dict:
        """The FMU start values with the free parameters at ``free`` (default: their start)."""
        out = dict(self.fixed)
        out.update(zip(self.fit, free) if free is not None else self.start.items())
        return out


def problem(fit="mu,c,tau", fix=(), start=(), geometry_text=None, mass=None, shape_model="surrogate",
            material_name=None, bias=None) -> Problem:
    """Check the options and build the :class:`Problem` (IdentifyError names the option and the parameter)."""
    if shape_model not in SHAPE_MODELS:
        raise IdentifyError(f"--shape-model {shape_model!r}: choose one of {', '.join(SHAPE_MODELS)}")
    names = tuple(n.strip() for n in (fit or "").split(",") if n.strip())
    if not names:
        raise IdentifyError("--fit: name at least one parameter")
    for n in names:
        _known(n, REAL_PARAMETERS, "--fit")
        if n not in FITTABLE:
            raise IdentifyError(f"--fit: {n} is an initial state or a tolerance, not a property of the tube; fit "
                                f"one of {', '.join(FITTABLE)}")
    if len(set(names)) != len(names):
        raise IdentifyError(f"--fit: a parameter is named twice in {','.join(names)}")
    values = {n: getattr(TABLE3, n) for n in PHYSICAL}
    values.update(geometry(geometry_text))
    if material_name is not None:  # after the geometry: the material's mu wins over the preset's
        try:
            values.update(material_parameters(material(material_name)))
        except ValueError as exc:
            raise IdentifyError(f"--material: {exc}") from None
    if mass is not None:
        check_bounds("m", mass, "--mass")
        values["m"] = mass
    fixes, starts = _assignments(fix, "--fix"), _assignments(start, "--start")
    for n in fixes:
        if n in names:
            raise IdentifyError(f"--fix {n}: {n} is also in --fit (a parameter is either fitted or fixed)")
    for n in starts:
        if n not in names:
            raise IdentifyError(f"--start {n}: {n} is not fitted (--fit {','.join(names)}); --fix sets a held value")
    values.update(fixes)
    values.update(starts)
    for n in names:
        if values[n] <= 0.0:  # fitted in log scale
            raise IdentifyError(f"--start {n}: the start must be > 0 (the fit is in log scale), got {values[n]:g}")
    given = {k: v for k, v in {**geometry(geometry_text), **({"m": mass} if mass is not None else {}), **fixes,
                               **starts}.items()}
    hints = unit_hints(given)  # a tube in millimetres or a load in grams: refused, not fitted in metres
    if hints:
        raise IdentifyError("; ".join(hints) + " (--geometry, --mass, --fix and --start take SI units)")
    if bias is not None and not (math.isfinite(bias) and bias >= 0.0):
        raise IdentifyError(f"--bias {bias!r}: expected a finite voltage >= 0 V")
    fixed = {"shape_model": shape_model, **{k: v for k, v in values.items() if k not in names}}
    return Problem(names, {n: values[n] for n in names}, fixed, shape_model, bias)
