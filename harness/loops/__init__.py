"""Closed loops and their metrics: :mod:`~harness.loops.closed_loop` (a Python controller between
co-simulation steps) and :mod:`~harness.loops.metrics` (RMS, step response, the one run record)."""
