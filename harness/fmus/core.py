"""The physics core for a shape model: the same model as the FMUs, without an FMU (references and designs)."""
from __future__ import annotations

from tubular_dea import TABLE3, DynamicModel
from tubular_dea_build.fmus import surrogate_table


def core_model(shape_model="cylinder", params=None, electrical_model="rc"):
    """The physics core's DynamicModel for a shape model; the surrogate reads the table build_fmu.py made."""
    kwargs = {"path": surrogate_table()} if shape_model == "surrogate" else {}
    return DynamicModel(params or TABLE3, shape_model, electrical_model, **kwargs)
