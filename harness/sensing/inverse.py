"""The static inverse of the capacitance: the position whose equilibrium has the measured C_mem (issue 28).

Built from the FMU's own static equilibria: the FMU is initialized at its equilibrium for a grid of
voltages u and of external forces F_ext on the disk, and each point gives (phi, x1, C_mem). Why both:

* the full shape's capacitance depends on x1 **and** phi (at a fixed x1 the voltage bulges the wall:
  the surrogate's C at 83.5 mm is 465 pF at 0 V and 492 pF at 6 kV), so an inverse along the
  equilibria of one load only, C_eq(u) -> x1_eq(u), would be wrong off that curve, where a loop spends
  its transients (a tap moves x1 at an unchanged phi). The force sweep at each voltage gives the
  row x1(C) at that phi; the voltage is the second coordinate.
* for the cylinder and the free uniaxial state C depends on x1 only; every row is then the same
  function, and the table reproduces the closed form (cylinder: x1 = L sqrt(C H/(2 pi eps R L)),
  tested).

Each row (one voltage) is a cubic spline of x1 in C through its equilibria (not-a-knot; a polynomial of
degree 4 left 3 um near 10 kV, where the surrogate's rows bend), extended linearly past its ends; across
the rows, cubic Lagrange interpolation in phi (the four nearest rows) at a fixed distance from each row's
middle capacitance: x1(C, phi) = sum_i w_i(phi) x1_i(C_i + C - sum_j w_j(phi) C_j), C_i the middle of
row i. At a fixed C itself the neighbours' rows would be read past their ends near 10 kV, where the
equilibrium's C rises by 30 pF per kV and a row spans +-20 pF (that cost 7 um). A query costs a few microseconds
(the loop calls it at the sensor's rate). Past the tabulated equilibria the rows extend linearly and without
bound (a capacitance of a unit mistake read as metres); ``x_range`` is the table's x1, at which the loop
holds its estimate and counts it (:class:`harness.sensing.SelfSensing`, the run's ``estimates_clipped``).
"""
from __future__ import annotations

import math
import shutil
from bisect import bisect_right
from dataclasses import dataclass

import numpy as np
from fmpy import extract
from fmpy.fmi1 import FMICallException
from scipy.interpolate import CubicSpline

from ..common import U_MAX, U_MIN
from ..fmus.runner import CoSimFMU

#: The table's voltages (V) and forces on the disk (N): the amplifier's range, and about +-1.6 mm of
#: stroke about each equilibrium of Table 3's tube (its stiffness at 2 kV is 94 N/m).
VOLTAGES = tuple(np.linspace(U_MIN, U_MAX, 41))
FORCES = tuple(np.linspace(-0.15, 0.15, 13))
MIN_POINTS = 5  # equilibria a row needs


class InverseError(ValueError):
    """The FMU gives no capacitance, or too few equilibria for a row of the table."""


@dataclass
class StaticInverse:
    """x1(C, phi) from the FMU's equilibria (module docstring). ``rows``: per voltage (phi, the spline's
    breakpoints in C, its pieces' coefficients, the ends' values and slopes); ``phi``: the rows' voltages
    (uniform); ``points``: the equilibria tabulated."""

    phi: np.ndarray
    rows: list
    points: int
    x_range: tuple = (-math.inf, math.inf)  #: the tabulated equilibria's x1 (m): past it the loop clips

    @classmethod
    def from_fmu(cls, fmu_path, params=None, voltages=VOLTAGES, forces=FORCES):
        """Initialize the co-simulation FMU at each (u, F_ext) and tabulate; ``params``: its start values
        (the shape model among them). Points without an equilibrium (past pull-in) are left out."""
        unzip = extract(str(fmu_path))
        rows, n_points, x_lo, x_hi = [], 0, math.inf, -math.inf
        try:
            for u in voltages:
                pts = []
                for F in forces:
                    try:
                        with CoSimFMU(fmu_path, params, {"u": float(u), "F_ext": float(F)}, unzipdir=unzip) as f:
                            pts.append(f.get("phi", "x1", "C_mem"))
                    except FMICallException:
                        continue
                pts = np.array(pts)
                if len(pts) and not np.all(np.isfinite(pts[:, 2]) & (pts[:, 2] > 0)):
                    raise InverseError(f"{fmu_path}: C_mem is not a positive number at the equilibria for u = "
                                       f"{u:g} V (shape model {params.get('shape_model') if params else None}): "
                                       "this FMU or shape model gives no capacitance")
                if len(pts) < MIN_POINTS:
                    if rows:  # past pull-in: the table ends below this voltage
                        break
                    raise InverseError(f"{fmu_path}: {len(pts)} equilibria at u = {u:g} V, too few for the "
                                       "static inverse's first row")
                pts = pts[np.argsort(pts[:, 2])]
                phi, x1, C = pts[:, 0].mean(), pts[:, 1], pts[:, 2]
                spline = CubicSpline(C, x1)
                n_points += len(pts)
                x_lo, x_hi = min(x_lo, float(x1.min())), max(x_hi, float(x1.max()))
                ends = [(float(spline(c)), float(spline(c, 1))) for c in (C[0], C[-1])]
                rows.append((float(phi), C.tolist(), spline.c.T.tolist(), ends, 0.5 * float(C[0] + C[-1])))
        finally:
            shutil.rmtree(unzip, ignore_errors=True)
        return cls(np.array([r[0] for r in rows]), rows, n_points, (x_lo, x_hi))

    @staticmethod
    def _row(row, C):
        _, knots, pieces, ((x_lo, s_lo), (x_hi, s_hi)), _ = row
        if C <= knots[0]:
            return x_lo + s_lo * (C - knots[0])
        if C >= knots[-1]:
            return x_hi + s_hi * (C - knots[-1])
        i = bisect_right(knots, C) - 1
        a, b, c, d = pieces[i]
        z = C - knots[i]
        return ((a * z + b) * z + c) * z + d  # plain floats: the loop's hot path

    def __call__(self, C, phi):
        """The position x1 (m) whose equilibrium at the membrane voltage ``phi`` has capacitance ``C``."""
        rows, p = self.rows, self.phi
        n = len(rows)
        if n == 1:
            return self._row(rows[0], C)
        h = (p[-1] - p[0]) / (n - 1)
        s = min(max((phi - p[0]) / h, 0.0), n - 1.0)  # held at the table's voltages past its ends
        j = min(max(int(math.floor(s)) - 1, 0), max(n - 4, 0))
        idx = range(j, min(j + 4, n))
        weights = []
        for i in idx:  # Lagrange weights on the uniform rows
            w = 1.0
            for k in idx:
                if k != i:
                    w *= (s - k) / (i - k)
            weights.append(w)
        shift = C - sum(w * rows[i][4] for w, i in zip(weights, idx))
        return sum(w * self._row(rows[i], rows[i][4] + shift) for w, i in zip(weights, idx))
