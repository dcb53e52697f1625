"""Parameter files: the FMU's start values in a TOML file's ``[start_values]`` table (issue 27).

``harness identify --out FILE.toml`` writes one; ``harness scene`` (``[plant] parameters = "FILE.toml"``),
``harness design --params FILE.toml`` and ``harness montecarlo --params FILE.toml`` read it, and an fmpy
user passes the same table as ``simulate_fmu(fmu, start_values=...)``. Every name must be a parameter of
the FMU's variable table, reals finite and within its min/max (the FMU refuses the rest at initialization
too; here the file is named).
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

from tubular_dea.params import INFINITE_MEANS_NONE
from tubular_dea_fmu.variables import VARIABLES

_PARAMETERS = {v.name: v for v in VARIABLES if v.causality == "parameter"}


def read_parameter_file(path) -> dict:
    """The ``[start_values]`` of a parameter file, checked; ValueError names the file and the key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the parameter file: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    values = data.get("start_values")
    if not isinstance(values, dict) or not values:
        raise ValueError(f"{path}: no [start_values] table (the FMU's start values, as harness identify writes)")
    return check_parameters(values, str(path), "start_values.")


def check_parameters(values, where, prefix="") -> dict:
    """Start values by name checked against the FMU's parameters (a parameter file's table, ``--param``'s
    assignments); ValueError names ``where`` and the key. A parameter whose infinity means "none"
    (R_leak: no leakage) takes ``inf`` or the string ``"none"``."""
    out = {}
    for name, value in values.items():
        var = _PARAMETERS.get(name)
        if var is None:
            raise ValueError(f"{where}: {prefix}{name}: not a parameter of the FMU")
        if var.kind == "real":
            if name in INFINITE_MEANS_NONE and (value == "none" or value == math.inf):
                out[name] = math.inf
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{where}: {prefix}{name} = {value!r}: expected a finite number"
                                 + (' or "none"' if name in INFINITE_MEANS_NONE else ""))
            low, high = var.min, var.max
            if (low is not None and (value < low or (var.min_strict and value == low))) or \
                    (high is not None and value > high):
                raise ValueError(f"{where}: {prefix}{name} = {value!r} is outside the FMU's range "
                                 f"({'>' if var.min_strict else '>='} {low}{'' if high is None else f', <= {high}'})")
            out[name] = float(value)
        elif var.kind == "string":
            if not isinstance(value, str):
                raise ValueError(f"{where}: {prefix}{name} = {value!r}: expected a string")
            out[name] = value
        elif var.kind == "boolean":
            if not isinstance(value, bool):
                raise ValueError(f"{where}: {prefix}{name} = {value!r}: expected true or false")
            out[name] = value
        else:
            out[name] = value
    return out
