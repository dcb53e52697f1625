"""The plant models, in one place: what the analyses draw and the controllers are designed on (issue 38).

* :func:`paper_plant` -- the paper's eq 38, in mm/V;
* :func:`plant_from_linearization` -- eq 33 from eq 32's f1, f2, f3 and 1/RC;
* :func:`plant_mm_per_V` -- x1 per u of a model-exchange linearization over every state it has
  (:mod:`harness.analysis.state_space`).

They live under ``analysis`` because both :mod:`harness.analysis.freqresp` and :mod:`harness.control` use
them, and ``control`` already imports ``analysis``: here neither package imports the other back.
"""
from __future__ import annotations

import control as ct
import numpy as np


def paper_plant():
    """Eq 38: G(s) = 1.1/(s^3 + 16 s^2 + 900 s + 3000), in mm/V."""
    return ct.tf([1.1], [1.0, 16.0, 900.0, 3000.0])


def plant_from_linearization(lin, to_mm=True):
    """Eq 33 from f1, f2, f3, 1/RC (SI, m/V), as a transfer function in mm/V (or m/V)."""
    num, den = lin.transfer_function()
    scale = 1e3 if to_mm else 1.0
    return ct.tf([scale * c for c in num], den)


def plant_mm_per_V(A, B, names):
    """x1 (mm) per u (V) of the linearization: a python-control StateSpace."""
    C = np.zeros((1, len(names)))
    C[0, names.index("x1")] = 1e3
    return ct.ss(A, B, C, [[0.0]], inputs=["u"], outputs=["x1"], states=list(names))
