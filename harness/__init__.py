"""Harness around the tubular DEA model: quasi-static curves, FMU experiments, benchmarks.

Run ``python -m harness --help`` (or ``tubular-dea --help``) for the commands.
"""
