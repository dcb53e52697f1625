"""Sphinx directives that generate the FMU reference from the one variable table (issue 29, item 3).

``{fmu-variables}`` renders every variable of every FMU (:data:`tubular_dea_fmu.variables.VARIABLES`, plus
FMI 3.0's independent variable ``time``): name, causality, variability, type, unit, start, min/max,
description and which of the four FMUs has it. ``{fmu-dependencies}`` renders the direct dependencies of
the outputs and derivatives (:data:`tubular_dea_fmu.variables.DEPENDENCIES`). Nothing here is typed by
hand: a variable added to the table appears in the reference at the next build, and
``tests/test_docs.py`` checks the reference against the four built modelDescriptions.
"""
from __future__ import annotations

import math

from docutils import nodes
from sphinx.util.docutils import SphinxDirective

from tubular_dea_fmu.variables import DEPENDENCIES, VARIABLES

FMUS = ("TubularDEA.fmu", "TubularDEA_fmi3.fmu", "TubularDEA_native_fmi2.fmu", "TubularDEA_native_fmi3.fmu")
#: Model exchange only: the Python FMI 2.0 FMU (pythonfmu) is co-simulation only.
ME_FMUS = FMUS[1:]
#: FMI 3.0's independent variable, which the FMI 3.0 FMUs declare beside the table's.
TIME = ("time", "independent", "continuous", "real", "s", "", "", "", "Simulation time (FMI 3.0's independent variable)")


def _number(x) -> str:
    if x is None:
        return ""
    if isinstance(x, bool):
        return str(x).lower()
    if isinstance(x, float):
        return "INF" if x == math.inf else f"{x:.6g}"
    return str(x)


def fmus_of(var) -> tuple:
    """The FMUs whose modelDescription has this variable."""
    return ME_FMUS if var.me_only else FMUS


def rows():
    """(name, causality, variability, type, unit, start, min, max, description, FMUs) per variable."""
    out = []
    for v in VARIABLES:
        start = v.start if v.kind != "string" else f'"{v.start}"'
        out.append((v.name, v.causality, v.variability, v.kind, v.unit or "", _number(start), _number(v.min),
                    _number(v.max), v.description, ", ".join(fmus_of(v)) if v.me_only else "all four"))
    name, caus, var, kind, unit, start, low, high, desc = TIME
    out.append((name, caus, var, kind, unit, start, low, high, desc, ", ".join(f for f in FMUS if "fmi3" in f)))
    return out


def _entry(text: str):
    entry = nodes.entry()
    if text:
        entry += nodes.paragraph(text=text)
    return entry


class _Table(SphinxDirective):
    """A table built as docutils nodes (the pages are MyST: reST text parsed here would be read as markdown)."""

    has_content = False

    def _render(self, header, body, widths):
        table = nodes.table(classes=["fmu-reference"])
        group = nodes.tgroup(cols=len(header))
        table += group
        for w in widths:
            group += nodes.colspec(colwidth=w)
        head = nodes.thead()
        group += head
        row = nodes.row()
        for h in header:
            row += _entry(h)
        head += row
        tbody = nodes.tbody()
        group += tbody
        for cells in body:
            row = nodes.row()
            for c in cells:
                row += _entry(str(c))
            tbody += row
        return [table]


class FmuVariables(_Table):
    """The variable reference: every variable of every FMU."""

    def run(self):
        header = ("name", "causality", "variability", "type", "unit", "start", "min", "max", "description", "FMUs")
        return self._render(header, rows(), (12, 8, 8, 6, 6, 8, 6, 6, 30, 10))


class FmuDependencies(_Table):
    """The direct dependencies (ModelStructure) of each output and derivative."""

    def run(self):
        body = [(name, ", ".join(deps) or "(none)") for name, deps in DEPENDENCIES.items()]
        return self._render(("unknown", "depends directly on"), body, (20, 80))


def setup(app):
    app.add_directive("fmu-variables", FmuVariables)
    app.add_directive("fmu-dependencies", FmuDependencies)
    return {"parallel_read_safe": True, "parallel_write_safe": True, "version": "1"}
