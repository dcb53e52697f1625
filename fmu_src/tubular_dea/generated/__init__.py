"""Python source generated from the core's own text generators: ordinary modules, so that a traceback in them
names a file and a line a reader can open (they were ``exec``'d strings before, issue 38).

* :mod:`~tubular_dea.generated.integrators`: the Dormand-Prince integrators of :mod:`tubular_dea.stepping`,
  one per count of integrated states (``integrate_3``, ``integrate_charge_5``, ...), from
  :func:`tubular_dea.stepping.integrator_source`; ``stepping.integrator(n, charge)`` looks them up;
* :mod:`~tubular_dea.generated.branch_rates`: the factories of the viscoelastic branches' rates
  (``make_rates_cylinder_2``, ...), from :func:`tubular_dea_build.codegen.branch_rates_source` (its formulas
  the kernels'); ``viscoelastic.rates_function`` calls the model's with its constants, which become the closure's;
* :mod:`~tubular_dea.generated.lumped`: every formula of the lumped model and its derivatives, from the sympy
  expressions of tubular_dea_build/lumped.py (codegen.py prints the same kernels into the native FMUs'
  dea_lumped.h): plain functions, and closures for the hot paths.

Do not edit them: ``python -m tubular_dea_build.generate`` writes them (:mod:`tubular_dea_build.generate`
lists every generated file and its producer; the FMU build runs it first). They are committed, so that the
core imports from a fresh clone or an installed wheel without a build step; ``tests/test_generated.py``
fails when one is stale (its text on disk differs from what the producers give now), naming the file and
the command.
"""
