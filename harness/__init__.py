"""Harness around the tubular DEA model: quasi-static curves, FMU experiments, benchmarks.

Run ``python -m harness --help`` for the commands.
"""
import sys
from pathlib import Path

_SRC = Path(__file__).resolve().parents[1] / "fmu_src"
if _SRC.is_dir() and str(_SRC) not in sys.path:
    sys.path.insert(0, str(_SRC))
