"""Running a sweep's chunks on Dask distributed: the only module that imports dask.

By default an embedded ``LocalCluster`` (worker processes, one per core, one thread each)
is started and closed; ``scheduler="tcp://HOST:PORT"`` connects to an existing cluster
instead. Each task is one chunk; the task function writes its own output (a part file
named by the chunk, atomically) and returns a small record, so no per-sample data goes
through the scheduler. A task lost with its worker is rerun by the scheduler elsewhere;
as the rerun overwrites the same file, every chunk ends up written exactly once.
"""

from __future__ import annotations

import contextlib
import os
import re
import time
from typing import Callable, Iterator

from ..errors import DataError, NumericalFailure

__all__ = ["dask_client", "run_chunks", "CONNECT_TIMEOUT", "default_workers"]

#: Seconds to wait for an external scheduler before giving up.
CONNECT_TIMEOUT = 4.0

_SINGLE_THREAD = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                  "MKL_NUM_THREADS": "1"}

_ADDRESS_RE = re.compile(r"^(tcp|tls|inproc|ucx)://[^\s:/]+(:\d{1,5})?/?$")


def default_workers() -> int:
    """One worker per usable core.

    Examples
    --------
    >>> default_workers() >= 1
    True
    """
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _check_address(address: str) -> str:
    if not _ADDRESS_RE.match(address.strip()):
        raise DataError(f"scheduler address must look like tcp://HOST:PORT, got {address!r}",
                        field="--scheduler", hint="e.g. --scheduler tcp://127.0.0.1:8786")
    return address.strip()


@contextlib.contextmanager
def dask_client(*, workers: int | None = None, scheduler: str | None = None,
                timeout: float = CONNECT_TIMEOUT) -> Iterator:
    """A ``distributed.Client``: on an embedded LocalCluster, or connected to ``scheduler``.

    Parameters
    ----------
    workers : int, optional
        Worker processes of the embedded cluster (default: one per core). Not with
        ``scheduler``.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running ``dask scheduler``.
    timeout : float
        Seconds to wait for the scheduler; an unreachable one raises a ``DataError``.

    Yields
    ------
    distributed.Client

    Examples
    --------
    >>> with dask_client(workers=1) as client:  # doctest: +SKIP
    ...     client.submit(abs, -1).result()
    1
    """
    import logging

    from distributed import Client, LocalCluster

    if workers is not None and scheduler is not None:
        raise DataError("give --workers or --scheduler, not both", field="--workers",
                        hint="the workers of an external cluster are started with `dask worker`")
    if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
        raise DataError(f"--workers must be at least 1, got {workers}", field="--workers")
    if scheduler is not None:
        address = _check_address(scheduler)
        try:
            client = Client(address, timeout=f"{timeout}s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            reason = " ".join(str(exc).split())[:160] or type(exc).__name__
            raise DataError(f"cannot reach the Dask scheduler at {address} within {timeout:g} s "
                            f"({reason})", field="--scheduler",
                            hint="start it with `dask scheduler` and `dask worker ADDRESS`, or "
                                 "drop --scheduler to run on this machine") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = int(workers) if workers is not None else default_workers()
    # One thread per worker for every pool (BLAS, OpenMP, numba): the workers are the parallelism.
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR,
                           host="127.0.0.1", env=dict(_SINGLE_THREAD))
    try:
        client = Client(cluster, set_as_default=False)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def run_chunks(client, task: Callable, job, chunks, *, progress=None, name: str = "sweep",
               retries: int = 0) -> list[dict]:
    """Submit ``task(job, chunk_id, start, stop)`` for every chunk and wait for all.

    Parameters
    ----------
    client : distributed.Client
    task : callable
        An importable function (the workers import it by name); it writes its own output
        and returns a small dict with at least ``"n"`` (plants done).
    job : object
        Shared, picklable input; scattered to the workers once.
    chunks : sequence of (chunk_id, start, stop)
    progress : callable(done, total, elapsed), optional
        Called with plants done after each chunk.
    name : str
        Prefix of the task keys (distinct per sweep, so reruns never alias).
    retries : int
        Extra attempts of a task that raised (a lost worker is handled by the scheduler).

    Returns
    -------
    list of dict
        The tasks' records, by chunk.

    Examples
    --------
    >>> run_chunks  # doctest: +ELLIPSIS
    <function run_chunks at ...>
    """
    from distributed import as_completed

    chunks = list(chunks)
    total = sum(b - a for _, a, b in chunks)
    t0 = time.perf_counter()
    if progress is not None:
        progress(0, total, 0.0)
    if not chunks:
        return []
    shared = client.scatter(job, broadcast=True, hash=False)
    futures = [client.submit(task, shared, cid, a, b, key=f"{name}-{cid}", pure=False,
                             retries=retries) for cid, a, b in chunks]
    done, records = 0, []
    try:
        with client.as_current():
            completed = as_completed(futures)
        for fut in completed:
            try:
                rec = fut.result()
            except (DataError, NumericalFailure):
                raise
            except Exception as exc:  # a worker-side failure: one line, not a remote traceback
                raise NumericalFailure(f"a sweep task failed: {type(exc).__name__}: "
                                       f"{' '.join(str(exc).split())[:200]}") from None
            records.append(rec)
            done += int(rec["n"])
            if progress is not None:
                progress(done, total, time.perf_counter() - t0)
    except BaseException:
        client.cancel(futures, force=True)
        raise
    return sorted(records, key=lambda r: r["chunk"])
