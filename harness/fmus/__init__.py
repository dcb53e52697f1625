"""The FMUs: :mod:`~harness.fmus.catalog` (which FMU runs what, where they are, building them) and
:mod:`~harness.fmus.runner` (``CoSimFMU``: one FMU instance in co-simulation, stepped from Python)."""
