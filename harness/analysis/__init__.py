"""Analyses of the model and the FMUs: :mod:`~harness.analysis.linearize` (``harness linearize``),
:mod:`~harness.analysis.freqresp` (``harness freqresp``) and :mod:`~harness.analysis.curves`
(``harness curves``: the quasi-static curves and pull-in)."""
