"""pythonfmu's FMI 2.0 export library at process exit: the one fault the project can remove from its side.

Shipped inside the Python FMI 2.0 FMUs (the tubular DEA and the benchmark's
empty floor); no imports beyond the standard library.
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
    instance still alive holds its own reference, so nothing in use is freed). In a native host pythonfmu embeds and finalizes
    the interpreter itself, and nothing is done. The FMI 3.0 FMU ships a
    rebuilt library without the fault (fmu_src/pythonfmu3_export.py).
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
