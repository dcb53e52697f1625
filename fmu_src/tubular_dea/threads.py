"""One BLAS thread: the single place that says how the project limits BLAS threads, and why.

The shape solver's matrices are small (124 x 124 with the default nodes):
a second OpenBLAS thread only spins while it waits, and on a busy 2-core
machine it costs two to three times the time (a warm exact solve took 4.2 ms
on two threads against 1.9 ms on one; two worker processes with two threads
each made a column of the surrogate's table 10 to 15 times slower). So every
path that solves shapes runs its linear algebra on one thread:

* :class:`OneBlasThread` -- a reusable context for a hot path (the FMUs'
  steps): it finds the loaded BLAS libraries once and sets their thread
  counts directly, about 4 us a use, where ``threadpoolctl.threadpool_limits``
  costs about 35 us (it looks the libraries up again each time);
* :func:`one_blas_thread` -- a context for a whole computation (a sweep's
  task, a continuation), and :func:`limit_process` for a worker process's
  initializer.

scipy's own BLAS is loaded first, so that the limit reaches it too. Without
threadpoolctl (a host's Python that lacks it) they do nothing.
"""
from __future__ import annotations

import contextlib


def _blas_controllers():
    try:
        import scipy.linalg  # noqa: F401 -- loads scipy's BLAS, so that the limit reaches it too
        from threadpoolctl import ThreadpoolController
    except ImportError:
        return []
    return [c for c in ThreadpoolController().lib_controllers if c.user_api == "blas"]


class OneBlasThread:
    """A reusable context that runs the enclosed linear algebra on one BLAS thread, and puts the counts back."""

    def __init__(self):
        self._libs = _blas_controllers()
        self._saved = []

    def __enter__(self):
        self._saved = [c.get_num_threads() for c in self._libs]
        for c in self._libs:
            c.set_num_threads(1)
        return self

    def __exit__(self, *exc):
        for c, n in zip(self._libs, self._saved):
            c.set_num_threads(n)
        return False


def one_blas_thread():
    """A context: the enclosed computation on one BLAS thread (a fresh :class:`OneBlasThread`)."""
    return OneBlasThread() if _blas_controllers() else contextlib.nullcontext()


def limit_process():
    """Limit this process's BLAS to one thread for good (a worker process's initializer)."""
    OneBlasThread().__enter__()
