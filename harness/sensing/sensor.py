"""The capacitance sensor: what a self-sensing DEA drive measures, and how badly (issue 28, item 3).

A self-sensing drive measures no position: it superimposes a small probe on the high voltage, measures
the current, and estimates the membrane's capacitance (and its series and leakage resistances) from the
two, window by window. Gisby, O'Brien and Anderson (Appl. Phys. Lett. 102, 193703, 2013) estimate it
from the ripple of the switching drive; Rizzello, Naso, York and Seelecke (Smart Mater. Struct. 25,
035034, 2016) by recursive identification from a superimposed high-frequency sine, and close a position
loop on a static map from it. This project has no copy of either paper to check figures against, so the
sensor here is stated at the **order of magnitude** such estimators report: a new estimate every few
milliseconds (a probe period or a few), and a resolution of the order of 1e-4 to 1e-3 of the capacitance.

The model (:class:`CapacitanceSensor`): every ``1/rate_Hz`` seconds (500 Hz: one estimate every 2 ms,
every second sample of the paper's 1 ms loop) it reads the FMU's ``C_mem`` plus white Gaussian noise of
``noise_F`` RMS (0.2 pF: 4.2e-4 of the 471 pF of Table 3's tube at 2 kV), and holds it until the next
estimate. For the cylinder at 2 kV, dC/dx1 = 2 C/x1 = 11.5 pF/mm, so one estimate alone is worth 17 um
of position RMS: eight times the laser's 2 um, which is why a model-based observer is worth having
(:mod:`harness.sensing.observer`). With the estimate the drive also knows the membrane's voltage phi
(the same measurement's voltage channel, kilovolts to a volt: its effect on the position estimate, through
dC/dphi, is below 1e-3 of the capacitance noise's), read here without noise. Not modelled: the probe's
own force on the membrane, the estimator's delay within its window, drifts of eps with temperature.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: The laser's noise of the paper's experiments (m RMS), the scenes' ``sensor.noise`` default there.
LASER_NOISE_M = 2e-6
#: The capacitance estimate's noise (F RMS) and rate (Hz): see the module docstring for why.
CAPACITANCE_NOISE_F = 0.2e-12
CAPACITANCE_RATE_HZ = 500.0
#: The largest capacitance noise a scene takes (F RMS): twice the tube's whole capacitance. A larger value
#: is a unit mistake (0.2 for 0.2 pF), not a sensor.
CAPACITANCE_NOISE_MAX_F = 1e-9


@dataclass(frozen=True)
class CapacitanceSensor:
    """White noise of ``noise_F`` (F RMS) on C_mem, a new estimate every ``1/rate_Hz`` s, held between."""

    noise_F: float = CAPACITANCE_NOISE_F
    rate_Hz: float = CAPACITANCE_RATE_HZ

    def every(self, ts):
        """Loop samples of period ``ts`` per estimate (at least 1: the sensor is not faster than the loop)."""
        return max(1, int(round(1.0 / (self.rate_Hz * ts))))

    def divides(self, ts):
        """Whether the loop's samples of period ``ts`` hold a whole number (>= 1) of them per estimate."""
        ratio = 1.0 / (self.rate_Hz * ts)
        return ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) <= 1e-9 * ratio

    def noise(self, n, seed):
        """The noise of ``n`` estimates (F), a list of plain floats (the loop's hot path)."""
        rng = np.random.default_rng(seed)
        return (rng.normal(0.0, self.noise_F, n) if self.noise_F > 0 else np.zeros(n)).tolist()

    def describe(self):
        return f"capacitance sensor, {self.noise_F * 1e12:.3g} pF RMS at {self.rate_Hz:g} Hz"
