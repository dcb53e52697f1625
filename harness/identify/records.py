"""The measured records of ``harness identify``: CSV files read and checked before anything is simulated.

Two kinds, told apart by their header:

* a time record: ``time`` (s), ``u`` (V), and ``x1`` (m, the bottom disk's absolute position) or ``dx``
  (m, displacement from the first sample, as a laser gives it); ``F_ext`` (N) optional. Any sampling,
  uniform or not; time strictly increasing.
* a frequency record: ``frequency`` (Hz), ``gain`` (m/V), ``phase`` (deg): the small-signal response
  x1/u about the bias ``--bias``.

Every refusal is an :class:`IdentifyError` naming the file and, where there is one, the row (the
file's line number, the header being line 1).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

TIME_COLUMNS = ("time", "u")
FREQ_COLUMNS = ("frequency", "gain", "phase")


class IdentifyError(ValueError):
    """Bad input to ``harness identify`` (a record, an option, a parameter): exit status 2, nothing written."""


@dataclass
class Record:
    """One measured record.

    Attributes
    ----------
    path : Path
        The CSV file.
    kind : {"time", "freq"}
    columns : dict
        name -> numpy array: ``time``, ``u``, ``F_ext`` (zeros if absent) and ``x1`` or ``dx`` for a time
        record; ``frequency``, ``gain``, ``phase`` for a frequency record.
    output : str
        The measured column compared with the model: ``x1``, ``dx`` or ``response`` (frequency).
    """

    path: Path
    kind: str
    columns: dict = field(default_factory=dict)
    output: str = "x1"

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
        with open(path, newline="") as fh:
            lines = [row for row in csv.reader(fh) if row and any(c.strip() for c in row)]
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
    else:
        need, kind = TIME_COLUMNS, "time"
    missing = [c for c in need if c not in header]
    if kind == "time" and "x1" not in header and "dx" not in header:
        missing.append("x1 or dx")
    if missing:
        raise IdentifyError(f"{path}: missing column(s) {', '.join(missing)} (header: {', '.join(header)}); a time "
                            "record has time, u and x1 or dx (F_ext optional), a frequency record frequency, gain "
                            "and phase")
    if kind == "time" and "x1" in header and "dx" in header:
        raise IdentifyError(f"{path}: both x1 and dx given: say which one the record measures")
    data = _numbers(path, header, lines[1:])
    if len(data) == 0:
        raise IdentifyError(f"{path}: no samples below the header")
    cols = {h: data[:, j] for j, h in enumerate(header)}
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
        return Record(path, "freq", {c: cols[c] for c in FREQ_COLUMNS}, "response")
    output = "x1" if "x1" in cols else "dx"
    keep = {"time": cols["time"], "u": cols["u"], "F_ext": cols.get("F_ext", np.zeros(len(data))),
            output: cols[output]}
    return Record(path, "time", keep, output)


def read_records(paths, n_parameters) -> list:
    """Every record, each with more samples than fitted parameters (the noise is estimated from them)."""
    if not paths:
        raise IdentifyError("no record given: name one or more CSV files")
    records = [read_record(p) for p in paths]
    for r in records:
        if len(r) <= n_parameters:
            raise IdentifyError(f"{r.path}: {len(r)} sample(s) for {n_parameters} fitted parameter(s): a fit needs "
                                "more samples than parameters")
    return records
