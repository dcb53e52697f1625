"""Studies built on the scenes and loops: :mod:`~harness.studies.demo` (``harness demo``),
:mod:`~harness.studies.experiments` (the paper's closed loops and the large strokes),
:mod:`~harness.studies.accuracy` (``harness accuracy``), :mod:`~harness.studies.montecarlo`
(``harness montecarlo``, settings in ``montecarlo.toml``), :mod:`~harness.studies.exact_scenes`
(the exact shape's speed scenes), :mod:`~harness.studies.sweep` (the sweeps on dask.distributed) and
:mod:`~harness.studies.viscoelastic_study` (``harness viscoelastic``: the VHB preset against the paper's
quasi-static and dynamic experiments), :mod:`~harness.studies.capacitance_study` (``harness capacitance``)
and :mod:`~harness.studies.self_sensing_study` (the paper's loops on the capacitance). A study named after
what it studies carries ``_study``: the core's :mod:`tubular_dea.viscoelastic` is the model, this the study."""
