"""The FMUs against the standard and their own records: :mod:`~harness.conformance.hosts` (``harness hosts``:
every FMU in fmpy, libcosim and ecos), :mod:`~harness.conformance.fuzz` (``harness fuzz``: the stateful
fuzzer of the FMI call sequence) and :mod:`~harness.conformance.regress` (``harness regress``: the stored
trajectories)."""
