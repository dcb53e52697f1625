"""Small helpers shared by the harness commands (one place for each): the output folder, file names, CSV,
strict JSON, plots; and the constants of :mod:`harness.constants`.

The FMU catalog (which FMU runs what, where the FMUs are) is :mod:`harness.fmus.catalog`, the physics
core's model :mod:`harness.fmus.core`.
"""
from __future__ import annotations

import csv
import math
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .constants import GF, U_BIAS, U_MAX, U_MIN  # noqa: F401 -- re-exported

#: Where the commands write (relative to the working directory).
OUT = Path("out")


def safe_name(name: str) -> str:
    """A file name from a scene's, controller's or experiment's name: letters, digits and ``._-`` kept, the
    rest ``_`` (the one sanitizer of the harness's output files)."""
    return "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in name)


class OutputError(OSError):
    """An output folder or file that cannot be written (named, with the reason): exit status 2."""


def check_writable(folder, option="the output folder") -> None:
    """Refuse, before any work, a folder the command could not write to: its nearest existing ancestor must be
    a folder in which a file can be created (tried, then removed: permission bits say nothing for root, a
    read-only mount or a file in the way does). Nothing is created when the check passes.

    Raises
    ------
    OutputError
        Naming ``option``, the folder and the reason.
    """
    folder = Path(folder)
    probe = folder
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(f"{option} {folder}: cannot be written: {probe} is a file, not a folder")
    try:
        fd, name = tempfile.mkstemp(prefix=".write-check-", dir=probe)
    except OSError as exc:
        raise OutputError(f"{option} {folder}: cannot be written: {exc.strerror or exc} ({probe})") from None
    os.close(fd)
    os.unlink(name)


_UMASK = os.umask(0o022)
os.umask(_UMASK)


@contextmanager
def atomic_path(path: Path):
    """A temporary file beside ``path`` to write to; renamed onto ``path`` (os.replace) only if the block
    completes, so a reader never sees half a file and a failure leaves the old file, if any, as it was."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp's 0600 would make the result private
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text(path: Path, text: str) -> Path:
    """Write a text file atomically (:func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_csv(path: Path, header, rows) -> Path:
    """Write a CSV atomically (:func:`atomic_path`)."""
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return Path(path)


def json_ready(value):
    """A value made ready for strict JSON (``json.dumps(..., allow_nan=False)``), the one cleaner of the
    commands' ``--json`` outputs.

    Parameters
    ----------
    value
        A nest of dicts, lists, tuples, floats, ints, strings, bools, None, numpy arrays and numpy scalars.

    Returns
    -------
    object
        The same nest with dict keys as ``str``, tuples and arrays as lists, numpy scalars as Python
        numbers, and every NaN or infinity as None (JSON has neither). Finite floats keep their value, so
        ``json.dumps`` writes them as before. A key ``str`` changes is only a bool's or None's (``True``
        where json would write ``true``): no output has one.
    """
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, float):
        return float(value) if math.isfinite(value) else None
    if hasattr(value, "tolist") and not isinstance(value, str):  # numpy arrays and scalars, without numpy here
        return json_ready(value.tolist())
    return value


def pyplot():
    """matplotlib.pyplot with a non-interactive backend (no screen here)."""
    import matplotlib  # lazy: heavy, and only the commands that plot need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
