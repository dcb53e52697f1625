"""What the Python FMUs need from their host, checked and arranged before anything else runs.

Shipped inside the Python FMUs (and the benchmark's empty floor); no imports
beyond the standard library, so that it runs where numpy is missing.
"""
from __future__ import annotations

import atexit
import ctypes
import sys
from pathlib import Path

_REGISTERED: set = set()


def release_export_library_at_exit(module_file: str, platform: str, model_identifier: str) -> None:
    """Release pythonfmu's interpreter keeper at the host interpreter's exit, before C++ tears it down.

    pythonfmu 0.7's export library (FMI 2.0; its package ships no sources to
    rebuild) holds the embedded interpreter's keeper in a global
    ``std::shared_ptr``: at process exit C++ destroys it, then the library's
    ``__attribute__((destructor))`` assigns to it again and releases the freed
    control block a second time (glibc aborts: "corrupted double-linked
    list", exit code 134). In a Python host (``sys.orig_argv`` is set: the
    host started the interpreter) this calls the library's own exported
    release, ``finalizePythonInterpreter``, from ``atexit``, while the
    interpreter is whole: both later releases then find the keeper empty (an
    instance still alive holds its own reference, so nothing in use is
    freed). In a native host pythonfmu embeds and finalizes the interpreter
    itself, and nothing is done. The FMI 3.0 FMU ships a rebuilt library
    without the fault (tubular_dea_build/pythonfmu3_patch.py).
    """
    lib = Path(module_file).resolve().parent.parent / "binaries" / platform / f"{model_identifier}.so"
    if not getattr(sys, "orig_argv", None) or not lib.exists() or str(lib) in _REGISTERED:
        return
    _REGISTERED.add(str(lib))

    def release():
        try:
            ctypes.CDLL(str(lib)).finalizePythonInterpreter()
        except (OSError, AttributeError):  # another export library: nothing to release
            pass

    atexit.register(release)


def require_packages(fmu_name: str, packages=("numpy", "scipy")) -> None:
    """Fail the import (so instantiation fails, with this message in the host's log) when a package is missing.

    Without it the first line that needs numpy fails deep inside the core, with a message that names
    neither the FMU nor the cure.
    """
    import importlib

    missing = []
    for p in packages:
        try:
            importlib.import_module(p)
        except ImportError:  # absent, or present but broken for this Python
            missing.append(p)
    if missing:
        raise ImportError(f"{fmu_name}: the host's Python {sys.version.split()[0]} ({sys.prefix}) lacks "
                          f"{', '.join(missing)}; install the FMU's resources/requirements.txt into it, e.g. "
                          f"`pythonfmu deploy -f {fmu_name}` (or pip install {' '.join(missing)}), or use the native "
                          f"FMU, which needs no Python")
