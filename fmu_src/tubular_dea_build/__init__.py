"""Build-time tools: they make the FMUs from ``tubular_dea`` and ``tubular_dea_fmu``, and ship in none.

* :mod:`~tubular_dea_build.fmus` -- builds and validates the four FMUs (``python build_fmu.py``,
  ``tubular-dea fmus``, ``python -m tubular_dea_build``); caches the surrogate's table;
* :mod:`~tubular_dea_build.native` -- generates the native FMUs' C header and modelDescriptions from
  the variable table and the core's constants, and compiles them;
* :mod:`~tubular_dea_build.pythonfmu3_patch` -- rebuilds pythonfmu3's export library with the project's
  fixes.
"""
