"""Performance: :mod:`~harness.perf.bench` (``harness bench``; the empty floor FMU's source in ``floor/``),
:mod:`~harness.perf.bench_shape` (``harness bench-shape``) and :mod:`~harness.perf.scene_bench`
(``harness scene-bench``)."""
