"""Analyses of the model and the FMUs: :mod:`~harness.analysis.linearize` (``harness linearize``),
:mod:`~harness.analysis.freqresp` (``harness freqresp``), :mod:`~harness.analysis.curves`
(``harness curves``: the quasi-static curves and pull-in), :mod:`~harness.analysis.state_space` (the
whole model-exchange linearization) and :mod:`~harness.analysis.plants` (the plant models the analyses
and :mod:`harness.control` share)."""
