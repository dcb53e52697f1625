"""Sweeps on dask.distributed: the same command on a laptop and on a cluster.

:func:`run` maps a function over cases and returns the results in the
cases' order:

* ``scheduler=None``: a ``LocalCluster`` on this machine, one process per
  core with one thread each (the FMUs hold the GIL; BLAS is limited to one
  thread inside each task as well);
* ``scheduler="tcp://HOST:PORT"``: an existing cluster (``dask scheduler``
  on one machine, ``dask worker tcp://HOST:PORT`` on each); unreachable
  within ``CONNECT_TIMEOUT`` seconds is a clear :class:`SweepError`;
* ``scheduler="serial"``: in this process, one case after the other (the
  reference the distributed runs are compared with, row for row).

The FMUs are built once, on the client: their bytes are scattered to every
worker once and written to a per-worker cache there (keyed by their
SHA-256), so a task builds nothing and a remote worker needs no checkout.
A worker that dies has its tasks run again by Dask's scheduler (its
``allowed-failures``), not by code here. A progress bar (tqdm) runs on the
client.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
from pathlib import Path

from tqdm import tqdm

from tubular_dea.threads import one_blas_thread

CONNECT_TIMEOUT = 5.0  # s


class SweepError(RuntimeError):
    """The sweep cannot run: the scheduler is unreachable, or a case kept failing."""


def _blobs(files):
    """{name: (sha256, file name, bytes)} of the files a task needs."""
    out = {}
    for name, path in (files or {}).items():
        data = Path(path).read_bytes()
        out[name] = (hashlib.sha256(data).hexdigest(), Path(path).name, data)
    return out


def _materialize(blobs):
    """The files of ``blobs`` on this worker's disk (their own names), written once per content: {name: Path}."""
    root = Path(tempfile.gettempdir()) / f"tubular_dea_sweep_{os.getuid()}"
    paths = {}
    for name, (sha, fname, data) in blobs.items():
        path = root / sha / fname
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.part")
            tmp.write_bytes(data)
            tmp.replace(path)  # atomic: concurrent workers on one machine write the same bytes
        paths[name] = path
    return paths


def _task(fn, case, blobs):
    """One case on a worker: the shipped files materialized, then as :func:`_run_serial`."""
    return _run_serial(fn, case, _materialize(blobs))


def client_for(scheduler=None, workers=None):
    """A ``distributed.Client`` for ``scheduler`` (None: a new LocalCluster of ``workers`` processes)."""
    from distributed import Client, LocalCluster  # lazy: dask.distributed is heavy, and "serial" needs none

    if scheduler is None:
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=40)
        return Client(cluster)
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError) as exc:
        raise SweepError(f"cannot reach the Dask scheduler at {scheduler} within {CONNECT_TIMEOUT:g} s: {exc}") \
            from None


def run(fn, cases, scheduler=None, files=None, desc="sweep", workers=None, retries=1, client=None):
    """[fn(case, paths) for case in cases], on ``scheduler`` (see the module), in the cases' order.

    ``fn`` must be importable by the workers (a module-level function of
    this package); ``files`` maps names to the files it needs (the FMUs),
    handed to it as ``paths``. ``retries``: Dask runs a case that raised
    again up to this many times; a worker's death is the scheduler's to
    recover. ``client``: an existing ``distributed.Client`` to use.
    """
    cases = list(cases)
    if scheduler == "serial":
        paths = {k: Path(v) for k, v in (files or {}).items()}
        return [_run_serial(fn, case, paths) for case in tqdm(cases, desc=desc, leave=False)]
    own = client is None
    client = client or client_for(scheduler, workers)
    try:
        from distributed import as_completed  # lazy, as in client_for

        blobs = client.scatter(_blobs(files), broadcast=True)
        futures = client.map(_task, [fn] * len(cases), cases, blobs=blobs, pure=False, retries=retries)
        index = {f.key: i for i, f in enumerate(futures)}
        out = [None] * len(cases)
        for fut in tqdm(as_completed(futures), total=len(futures), desc=desc, leave=False):
            out[index[fut.key]] = fut.result()
        return out
    finally:
        if own:
            cluster = getattr(client, "cluster", None)
            client.close()
            if cluster is not None:
                cluster.close()


def _run_serial(fn, case, paths):
    """fn(case, paths) with BLAS on one thread and python-control's per-run notes silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with one_blas_thread():
            return fn(case, paths)
