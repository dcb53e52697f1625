"""What ships inside the FMUs, besides the physics core ``tubular_dea``.

* :mod:`~tubular_dea_fmu.variables` -- the one table of the FMUs' variables (every FMU is made from it);
* :mod:`~tubular_dea_fmu.calls` -- the one table of the FMI call sequence (which call on which interface
  in which phase: the native FMUs' C is generated from it, the Python instance asks it);
* :mod:`~tubular_dea_fmu.instance` -- one Python FMU instance, FMI-independent;
* ``TubularDEA.py``, ``TubularDEA_fmi3.py`` -- the pythonfmu and pythonfmu3 adapters (the FMUs' model
  scripts, copied to the root of their resources);
* :mod:`~tubular_dea_fmu.host` -- what the Python FMUs check in their host before anything else runs;
* ``native/`` -- the C99 sources of the native FMUs (model, surrogate, shared glue, FMI 2.0 and 3.0),
  shipped in their ``sources/``.

The build that makes the FMUs from these is ``tubular_dea_build`` (build time only). This package's
``__init__`` imports nothing: ``host`` must run where numpy is missing.
"""
from pathlib import Path

#: The native FMUs' C sources.
NATIVE = Path(__file__).resolve().parent / "native"
