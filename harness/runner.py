"""Kept for imports written against the flat harness (``tests/test_native_fmu.py``): the runner is
:mod:`harness.fmus.runner`."""
from .fmus.runner import CoSimFMU, InitializationRefused, StepDiscarded  # noqa: F401
