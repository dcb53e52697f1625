"""The measured records of ``harness identify``: CSV files read and checked before anything is simulated.

Three kinds, told apart by their header:

* a time record: ``time`` (s), ``u`` (V), and ``x1`` (m, the bottom disk's absolute position) or ``dx``
  (m, displacement from the first sample, as a laser gives it); ``F_ext`` (N) optional. Any sampling,
  uniform or not; time strictly increasing. Optional ``R``, ``H``, ``L``, ``m`` as a frequency record's.
* a frequency record: ``frequency`` (Hz), ``gain`` (m/V), ``phase`` (deg): the small-signal response
  x1/u about the bias ``--bias``. Optional ``R``, ``H``, ``L`` (m) and ``m`` (kg), constant over the rows:
  the tube the response was measured on, over the command's ``--geometry`` and ``--mass``.
* a static record (no ``time``, no ``frequency`` column): ``u`` (V), ``x1`` (m) or ``strain`` (1, x1/L - 1),
  ``sigma`` (the row's measurement uncertainty, in the unit of ``x1`` or ``strain``: a static point has no
  noise estimate of its own), ``F_ext`` (N) optional, and optional ``R``, ``H``, ``L`` (m), ``m`` (kg) per
  row, each row's tube and load over the command's. The model is the relaxed static equilibrium.

Every refusal is an :class:`IdentifyError` naming the file and, where there is one, the row (the
file's line number, the header being line 1).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tubular_dea.params import STRETCH_MAX, UNITS
from tubular_dea_fmu.variables import VARIABLES

TIME_COLUMNS = ("time", "u")
FREQ_COLUMNS = ("frequency", "gain", "phase")
STATIC_COLUMNS = ("u", "sigma")
#: Per-record (frequency) or per-row (static) geometry and load, over the command's --geometry and --mass.
OVERRIDES = ("R", "H", "L", "m")
#: The data columns' unit checks (:func:`check_units`), as the options' hints: a record sampled no faster than
#: every MS_INTERVAL s over at least MS_SPAN s is a record in milliseconds (1 kHz read as 1 Hz: the tube's
#: dynamics, tau and the mechanical period of 0.1-1 s, would span hundreds of samples; a record really this
#: slow is quasi-static, a static record); a voltage never above KV_MAX V is one in kilovolts (a few tens of
#: volts strain the tube by a few ppm).
MS_INTERVAL, MS_SPAN, KV_MAX = 0.5, 1000.0, 50.0


#: The FMU's real parameters by name (physical ones, initial states, numerics).
REAL_PARAMETERS = {v.name: v for v in VARIABLES if v.causality == "parameter" and v.kind == "real"}


class IdentifyError(ValueError):
    """Bad input to ``harness identify`` (a record, an option, a parameter): exit status 2, nothing written."""


def check_bounds(name, value, option):
    """Refuse a value outside the variable table's [min, max] (a strict min refused itself)."""
    v = REAL_PARAMETERS[name]
    unit = UNITS.get(name, v.unit or "")
    if not math.isfinite(value):
        raise IdentifyError(f"{option}: {name} = {value!r} is not finite")
    if v.min is not None and (value < v.min or (v.min_strict and value == v.min)):
        raise IdentifyError(f"{option}: {name} = {value:g} {unit} violates the FMU's bound {name} "
                            f"{'>' if v.min_strict else '>='} {v.min:g}")
    if v.max is not None and value > v.max:
        raise IdentifyError(f"{option}: {name} = {value:g} violates the FMU's bound {name} <= {v.max:g}")


@dataclass
class Record:
    """One measured record.

    Attributes
    ----------
    path : Path
        The CSV file.
    kind : {"time", "freq", "static"}
    columns : dict
        name -> numpy array: ``time``, ``u``, ``F_ext`` (zeros if absent) and ``x1`` or ``dx`` for a time
        record; ``frequency``, ``gain``, ``phase`` for a frequency record; ``u``, ``F_ext``, ``sigma`` and
        ``x1`` or ``strain`` for a static record; and the ``overrides`` given.
    output : str
        The measured column compared with the model: ``x1``, ``dx``, ``strain`` or ``response`` (frequency).
    overrides : tuple of str
        The geometry and load columns the record gives (of ``R``, ``H``, ``L``, ``m``).
    """

    path: Path
    kind: str
    columns: dict = field(default_factory=dict)
    output: str = "x1"
    overrides: tuple = ()

    def row_values(self, values, i=0) -> dict:
        """``values`` (FMU start values) with row ``i``'s geometry and load, where the record gives them."""
        if not self.overrides:
            return values
        return {**values, **{n: float(self.columns[n][i]) for n in self.overrides}}

    @property
    def residual_count(self) -> int:
        return 2 * len(self) if self.kind == "freq" else len(self)

    @property
    def name(self) -> str:
        return self.path.name

    def __len__(self):
        return len(next(iter(self.columns.values())))


def _numbers(path, header, rows):
    """The rows as a float array; the first non-numeric or non-finite cell is refused by row and column."""
    data = np.empty((len(rows), len(header)))
    for i, row in enumerate(rows):
        line = i + 2  # the header is line 1
        if len(row) != len(header):
            raise IdentifyError(f"{path}: row {line} has {len(row)} values, the header {len(header)}")
        for j, cell in enumerate(row):
            try:
                value = float(cell)
            except ValueError:
                raise IdentifyError(f"{path}: row {line}, column {header[j]!r}: {cell.strip()!r} is not a "
                                    "number") from None
            if not math.isfinite(value):
                raise IdentifyError(f"{path}: row {line}, column {header[j]!r}: {cell.strip()} is not finite")
            data[i, j] = value
    return data


def _delimiter(text):
    """The header line's delimiter: a comma, or a semicolon (Excel's in decimal-comma locales) or a tab when the
    header has no comma but one of them."""
    header = next((line for line in text.splitlines() if line.strip()), "")
    if "," not in header:
        for d in (";", "\t"):
            if d in header:
                return d
    return ","


def read_record(path) -> Record:
    """Read and check one CSV record (see the module's docstring for the columns).

    Raises
    ------
    IdentifyError
        Unreadable file, missing columns, non-numeric or non-finite values, time or frequency not strictly
        increasing, a gain not > 0, a frequency not > 0.
    """
    path = Path(path)
    try:
        # utf-8-sig: Excel's "CSV UTF-8" starts with a BOM, which would otherwise be the first column's name
        with open(path, newline="", encoding="utf-8-sig") as fh:
            text = fh.read()
        delimiter = _delimiter(text)
        lines = [row for row in csv.reader(text.splitlines(), delimiter=delimiter)
                 if row and any(c.strip() for c in row)]
        if delimiter == ";":  # a semicolon-separated file is a decimal-comma locale's: 0,5 is 0.5
            lines = lines[:1] + [[c.replace(",", ".") for c in row] for row in lines[1:]]
    except OSError as exc:
        raise IdentifyError(f"{path}: cannot read the record: {exc.strerror}") from None
    except (csv.Error, UnicodeDecodeError) as exc:
        raise IdentifyError(f"{path}: not a CSV file: {exc}") from None
    if not lines:
        raise IdentifyError(f"{path}: empty file (expected a header and samples)")
    header = [h.strip() for h in lines[0]]
    if len(set(header)) != len(header):
        raise IdentifyError(f"{path}: a column is named twice in the header {header}")
    if "frequency" in header:
        need, kind = FREQ_COLUMNS, "freq"
    elif "time" not in header and ("strain" in header or "sigma" in header):
        need, kind = STATIC_COLUMNS, "static"
    else:
        need, kind = TIME_COLUMNS, "time"
    missing = [c for c in need if c not in header]
    if kind == "time" and "x1" not in header and "dx" not in header:
        missing.append("x1 or dx")
    if kind == "static" and "x1" not in header and "strain" not in header:
        missing.append("x1 or strain")
    if missing:
        raise IdentifyError(f"{path}: missing column(s) {', '.join(missing)} (header: {', '.join(header)}); a time "
                            "record has time, u and x1 or dx (F_ext optional), a frequency record frequency, gain "
                            "and phase, a static record u, x1 or strain, and sigma (F_ext, R, H, L, m optional)")
    if kind == "time" and "x1" in header and "dx" in header:
        raise IdentifyError(f"{path}: both x1 and dx given: say which one the record measures")
    if kind == "static" and "x1" in header and "strain" in header:
        raise IdentifyError(f"{path}: both x1 and strain given: say which one the record measures")
    data = _numbers(path, header, lines[1:])
    if len(data) == 0:
        raise IdentifyError(f"{path}: no samples below the header")
    cols = {h: data[:, j] for j, h in enumerate(header)}
    overrides = tuple(n for n in OVERRIDES if n in cols)
    _check_overrides(path, cols, overrides, constant=(kind != "static"))
    if kind == "static":
        return _static(path, cols, overrides)
    axis = "time" if kind == "time" else "frequency"
    steps = np.diff(cols[axis])
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0))
        raise IdentifyError(f"{path}: row {k + 3}: {axis} {float(cols[axis][k + 1])!r} does not increase (row "
                            f"{k + 2}: {float(cols[axis][k])!r})")
    if kind == "freq":
        for name in ("frequency", "gain"):
            bad = np.flatnonzero(cols[name] <= 0.0)
            if bad.size:
                raise IdentifyError(f"{path}: row {bad[0] + 2}: {name} must be > 0, got {float(cols[name][bad[0]])!r}")
        return Record(path, "freq", {c: cols[c] for c in (*FREQ_COLUMNS, *overrides)}, "response", overrides)
    output = "x1" if "x1" in cols else "dx"
    keep = {"time": cols["time"], "u": cols["u"], "F_ext": cols.get("F_ext", np.zeros(len(data))),
            output: cols[output], **{n: cols[n] for n in overrides}}
    return Record(path, "time", keep, output, overrides)


def _check_overrides(path, cols, overrides, constant):
    """The geometry and load columns: within the FMU's bounds (row named); a frequency record's constant."""
    for n in overrides:
        col = cols[n]
        for i, value in enumerate(col):
            try:
                check_bounds(n, float(value), f"column {n!r}")
            except IdentifyError as exc:
                raise IdentifyError(f"{path}: row {i + 2}, {exc}") from None
        if constant and np.any(col != col[0]):
            k = int(np.argmax(col != col[0]))
            raise IdentifyError(f"{path}: row {k + 2}, column {n!r}: {float(col[k])!r} differs from row 2's "
                                f"{float(col[0])!r} (a time or frequency record is one tube: its {n} is constant)")


def _static(path, cols, overrides) -> Record:
    output = "x1" if "x1" in cols else "strain"
    bad = np.flatnonzero(cols["sigma"] <= 0.0)
    if bad.size:
        raise IdentifyError(f"{path}: row {bad[0] + 2}, column 'sigma': the measurement uncertainty must be > 0, got "
                            f"{float(cols['sigma'][bad[0]])!r}")
    if output == "x1":
        bad = np.flatnonzero(cols["x1"] <= 0.0)
        if bad.size:
            raise IdentifyError(f"{path}: row {bad[0] + 2}, column 'x1': the tube's length must be > 0 m, got "
                                f"{float(cols['x1'][bad[0]])!r}")
    elif np.any(cols["strain"] <= -1.0):
        k = int(np.argmax(cols["strain"] <= -1.0))
        raise IdentifyError(f"{path}: row {k + 2}, column 'strain': {float(cols['strain'][k])!r} is not > -1 "
                            "(strain is x1/L - 1, a fraction, not %)")
    keep = {"u": cols["u"], "F_ext": cols.get("F_ext", np.zeros(len(cols["u"]))), output: cols[output],
            "sigma": cols["sigma"], **{n: cols[n] for n in overrides}}
    return Record(path, "static", keep, output, overrides)


def read_records(paths, n_parameters) -> list:
    """Every record, each time or frequency record with more samples than fitted parameters (its noise is
    estimated from them); a static record states its uncertainty (``sigma``) and may have one row, the
    residuals of all records together must outnumber the parameters."""
    if not paths:
        raise IdentifyError("no record given: name one or more CSV files")
    records = [read_record(p) for p in paths]
    for r in records:
        if r.kind != "static" and len(r) <= n_parameters:
            raise IdentifyError(f"{r.path}: {len(r)} sample(s) for {n_parameters} fitted parameter(s): a fit needs "
                                "more samples than parameters")
    total = sum(r.residual_count for r in records)
    if total <= n_parameters:
        raise IdentifyError(f"{records[0].path}: {total} residual(s) in all the records for {n_parameters} fitted "
                            "parameter(s): a fit needs more residuals than parameters")
    return records


def check_units(records, values):
    """Refuse data columns that look like another unit, with the hint, as the options are refused: a time in
    milliseconds (:data:`MS_INTERVAL`, :data:`MS_SPAN`), a voltage in kilovolts (:data:`KV_MAX`), a position
    in millimetres (x1 above STRETCH_MAX times the tube's length L, the record's own or ``values``'; dx above
    L, a stretch change beyond any short of pull-in), a strain in percent (above STRETCH_MAX - 1).

    Raises
    ------
    IdentifyError
        Naming the file, the column, the value and the likely unit.
    """
    for r in records:
        c = r.columns
        if r.kind == "time" and len(r) > 1:
            dt, span = float(np.median(np.diff(c["time"]))), float(c["time"][-1] - c["time"][0])
            if dt >= MS_INTERVAL and span >= MS_SPAN:
                raise IdentifyError(f"{r.path}: column 'time': sampled every {dt:g} s over {span:g} s: the records "
                                    f"take seconds; this looks like milliseconds (every {dt * 1e-3:g} s over "
                                    f"{span * 1e-3:g} s); a record really this slow is quasi-static: give it as a "
                                    "static record")
        if r.kind in ("time", "static"):
            top = float(np.max(np.abs(c["u"])))
            if 0.0 < top <= KV_MAX:
                raise IdentifyError(f"{r.path}: column 'u': the largest |u| is {top:g} V: the records take volts; "
                                    f"{top:g} looks like kilovolts (u = {top * 1e3:g} V)")
        L = c["L"] if "L" in c else np.full(len(r), float(values["L"]))
        if r.output in ("x1", "dx"):
            bound = STRETCH_MAX * L if r.output == "x1" else L
            bad = np.flatnonzero(np.abs(c[r.output]) > bound)
            if bad.size:
                i, v = int(bad[0]), float(c[r.output][bad[0]])
                what = f"{STRETCH_MAX:g} times the tube's length" if r.output == "x1" else "the tube's length"
                raise IdentifyError(f"{r.path}: row {i + 2}, column {r.output!r}: {v:g} m is more than {what} L = "
                                    f"{float(L[i]):g} m: the records take metres; {v:g} looks like millimetres "
                                    f"({r.output} = {v * 1e-3:g} m)")
        if r.output == "strain":
            bad = np.flatnonzero(c["strain"] > STRETCH_MAX - 1.0)
            if bad.size:
                v = float(c["strain"][bad[0]])
                raise IdentifyError(f"{r.path}: row {bad[0] + 2}, column 'strain': {v:g} is a stretch beyond "
                                    f"{STRETCH_MAX:g}: strain is x1/L - 1, a fraction; {v:g} looks like percent "
                                    f"(strain = {v * 1e-2:g})")


def check_fitted(records, fit):
    """A record's own geometry or load is held for it: refuse one that is also fitted."""
    for r in records:
        both = [n for n in r.overrides if n in fit]
        if both:
            raise IdentifyError(f"{r.path}: column {both[0]!r} holds {both[0]} for this record, but --fit names "
                                f"{both[0]}: fit it from records without the column, or drop --fit {both[0]}")
