"""Running a sweep's chunks on Dask distributed: the only module that imports dask.

By default an embedded ``LocalCluster`` (worker processes, one per core, one thread each)
is started and closed; ``scheduler="tcp://HOST:PORT"`` connects to an existing cluster
instead. Each task is one chunk; the task function writes its own output (a part file
named by the chunk, atomically) and returns a small record, so no per-sample data goes
through the scheduler. A task lost with its worker is rerun by the scheduler elsewhere;
as the rerun overwrites the same file, every chunk ends up written exactly once.

With ``log_path`` (the sweep's ``DIR/worker.log``), distributed's records of WARNING and
above go to that file instead of the terminal: this process's (scheduler, nannies, client)
and, on the embedded cluster, everything each worker process prints on stderr (a failed
task's traceback included). A stop request (:mod:`atbmw_tool.stop`) is checked between
chunks.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import time
from pathlib import Path
from typing import Callable, Iterator, NamedTuple

from .. import stop
from ..errors import AtbmwError, DataError, NumericalFailure

__all__ = ["dask_client", "run_chunks", "ChunkRun", "chunk_reporter", "CONNECT_TIMEOUT",
           "default_workers"]

#: Seconds to wait for an external scheduler before giving up.
CONNECT_TIMEOUT = 4.0

#: Seconds between two progress events of a running chunk (they go through the scheduler).
PROGRESS_EVERY_S = 0.25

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
                timeout: float = CONNECT_TIMEOUT, log_path=None) -> Iterator:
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
    log_path : path, optional
        File for distributed's WARNING-and-above records (and the embedded workers'
        stderr) instead of the terminal.

    Yields
    ------
    distributed.Client

    Examples
    --------
    >>> with dask_client(workers=1) as client:  # doctest: +SKIP
    ...     client.submit(abs, -1).result()
    1
    """
    if workers is not None and scheduler is not None:
        raise DataError("give --workers or --scheduler, not both", field="--workers",
                        hint="the workers of an external cluster are started with `dask worker`")
    if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
        raise DataError(f"--workers must be at least 1, got {workers}", field="--workers")
    with _logs_to(log_path):
        if scheduler is not None:
            with _external_client(scheduler, timeout) as client:
                yield client
            return
        with _local_client(int(workers) if workers is not None else default_workers(),
                           log_path) as client:
            yield client


@contextlib.contextmanager
def _external_client(scheduler: str, timeout: float) -> Iterator:
    from distributed import Client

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


@contextlib.contextmanager
def _local_client(n: int, log_path) -> Iterator:
    from distributed import Client, LocalCluster

    # One thread per worker for every pool (BLAS, OpenMP, numba): the workers are the parallelism.
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=None,
                           silence_logs=logging.WARNING if log_path else logging.ERROR,
                           host="127.0.0.1", env=dict(_SINGLE_THREAD))
    try:
        client = Client(cluster, set_as_default=False)
        try:
            if log_path is not None:
                client.register_plugin(_worker_log_plugin(str(Path(log_path).resolve())))
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


@contextlib.contextmanager
def _logs_to(log_path) -> Iterator[None]:
    """distributed's records of WARNING and above, and its Python warnings, into ``log_path``.

    Other warnings raised meanwhile go on to the caller (the CLI prints them).
    """
    if log_path is None:
        yield
        return
    import gc
    import warnings

    import distributed  # noqa: F401 - configures the "distributed" logger and its stderr handler

    logger = logging.getLogger("distributed")
    terminal = [h for h in logger.handlers if type(h) is logging.StreamHandler]
    handler = _QuietFileHandler(log_path, encoding="utf-8")
    _reserve(handler.stream.fileno(), LOG_RESERVE)
    handler.setLevel(logging.WARNING)
    handler.setFormatter(logging.Formatter(_LOG_FORMAT))
    for h in terminal:
        logger.removeHandler(h)
    logger.addHandler(handler)
    caught: list = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                yield
            finally:
                gc.collect()  # a socket the cluster left unclosed warns now, into the log
    finally:
        ours = [w for w in caught if not _from_dask(w)]
        for w in caught:
            if _from_dask(w):
                logger.warning("%s:%s: %s: %s", w.filename, w.lineno, w.category.__name__, w.message)
        logger.removeHandler(handler)
        with contextlib.suppress(OSError):
            handler.close()
        for h in terminal:
            logger.addHandler(h)
        for w in ours:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def _from_dask(w) -> bool:
    """A warning of the cluster machinery (distributed, tornado, an unclosed socket)."""
    path = str(w.filename).replace(os.sep, "/")
    return (issubclass(w.category, ResourceWarning)
            or any(f"/{pkg}/" in path for pkg in ("distributed", "tornado", "dask")))


#: Bytes of disk set aside for the workers' log when the sweep starts, so that a sweep
#: that fills the disk can still write the worker's report of the failure.
LOG_RESERVE = 64 * 1024


def _reserve(fd: int, nbytes: int) -> None:
    """Allocate ``nbytes`` for the file ``fd`` beyond its end, its size unchanged (Linux only).

    Appends then land in blocks already allocated, so they succeed on a full disk. Best
    effort: elsewhere, or when the disk is already full, nothing is reserved.
    """
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fallocate = libc.fallocate
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        return
    fallocate.argtypes = (ctypes.c_int, ctypes.c_int, ctypes.c_int64, ctypes.c_int64)
    fallocate(fd, 1, 0, nbytes)  # mode 1: FALLOC_FL_KEEP_SIZE


class _QuietFileHandler(logging.FileHandler):
    """A log file whose write errors (a full disk) lose the record silently, never on stderr."""

    def handleError(self, record):
        pass


_LOG_FORMAT = "%(asctime)s %(process)d %(name)s %(levelname)s %(message)s"


def _worker_log_plugin(path: str):
    """A WorkerPlugin that sends the worker process's stderr to ``path`` (run in each worker)."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class WorkerLog(WorkerPlugin):
        name = "atbmw-worker-log"

        def __init__(self, log: str):
            self.log = log

        def setup(self, worker):
            _redirect_stderr(self.log)

    return WorkerLog(path)


def _redirect_stderr(path: str) -> None:
    """This process's stderr (file descriptor 2) appended to ``path``; distributed at WARNING+."""
    import sys

    sys.stderr.flush()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        os.dup2(fd, 2)
    finally:
        os.close(fd)
    logging.getLogger("distributed").setLevel(logging.WARNING)


def chunk_reporter(topic: str | None, chunk: int):
    """``report(done)``, the plants of ``chunk`` done so far, for the driver's progress.

    Inside a Dask worker, each call (at most one per :data:`PROGRESS_EVERY_S`) is an event on
    ``topic`` that :func:`run_chunks` adds to the finished chunks' count, so progress moves
    within a chunk, in plants. None without a topic or outside a worker.

    Examples
    --------
    >>> chunk_reporter("sweep-progress", 0) is None  # not in a worker
    True
    """
    if topic is None:
        return None
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return None
    last = [-PROGRESS_EVERY_S]

    def report(done: float) -> None:
        now = time.monotonic()
        if now - last[0] >= PROGRESS_EVERY_S:
            last[0] = now
            worker.log_event(topic, {"chunk": int(chunk), "done": float(done)})

    return report


class _Tally:
    """Plants done: finished chunks plus the running chunks' events (thread-safe)."""

    def __init__(self, progress, total, t0):
        import threading

        self.progress, self.total, self.t0 = progress, total, t0
        self.done, self.partial, self.finished = 0, {}, set()
        self.lock = threading.Lock()

    def event(self, event) -> None:
        msg = event[1]
        with self.lock:
            if msg["chunk"] in self.finished:
                return
            self.partial[msg["chunk"]] = msg["done"]
            done = self.done + sum(self.partial.values())
        self.progress(done, self.total, time.perf_counter() - self.t0)

    def chunk_done(self, rec) -> None:
        with self.lock:
            self.finished.add(rec["chunk"])
            self.partial.pop(rec["chunk"], None)
            self.done += int(rec["n"])
            done = self.done + sum(self.partial.values())
        self.progress(done, self.total, time.perf_counter() - self.t0)


class ChunkRun(NamedTuple):
    """How the tasks of one sweep are named, retried and followed.

    Attributes
    ----------
    name : str
        Prefix of the task keys (distinct per sweep, so reruns never alias).
    retries : int
        Extra attempts of a task that raised (a lost worker is handled by the scheduler).
    log_path : path, optional
        The workers' log, named in the error of a failed task.
    progress_topic : str, optional
        The topic of the tasks' :func:`chunk_reporter` events: with a ``progress`` callback,
        the count moves within a chunk (plants done so far), not only when a chunk ends.
    """

    name: str = "sweep"
    retries: int = 0
    log_path: object = None
    progress_topic: str | None = None


def run_chunks(client, task: Callable, job, chunks, *, progress=None,
               run: ChunkRun = ChunkRun()) -> list[dict]:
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
        Called with plants done after each chunk (and within one, by ``run.progress_topic``).
    run : ChunkRun
        The tasks' key prefix, retries, the workers' log and the progress topic.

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

    name, retries, log_path, progress_topic = run
    stop.check("sweep")
    chunks = list(chunks)
    total = sum(b - a for _, a, b in chunks)
    t0 = time.perf_counter()
    if progress is not None:
        progress(0, total, 0.0)
    if not chunks:
        return []
    tally = _Tally(progress, total, t0) if progress is not None else None
    if tally is not None and progress_topic is not None:
        client.subscribe_topic(progress_topic, tally.event)
    shared = client.scatter(job, broadcast=True, hash=False)
    futures = [client.submit(task, shared, cid, a, b, key=f"{name}-{cid}", pure=False,
                             retries=retries) for cid, a, b in chunks]
    records = []
    try:
        with client.as_current():
            completed = as_completed(futures)
        for fut in completed:
            try:
                rec = fut.result()
            except (DataError, NumericalFailure):
                raise
            except Exception as exc:  # a worker-side failure: one line, not a remote traceback
                raise _task_failure(exc, log_path) from None
            stop.check("sweep")
            records.append(rec)
            if tally is not None:
                tally.chunk_done(rec)
    except BaseException:
        client.cancel(futures, force=True)
        raise
    finally:
        if tally is not None and progress_topic is not None:
            client.unsubscribe_topic(progress_topic)
    return sorted(records, key=lambda r: r["chunk"])


def _task_failure(exc: Exception, log_path) -> AtbmwError:
    """The one-line error of a task that raised on a worker (its traceback is in the log)."""
    text = f"a sweep task failed: {type(exc).__name__}: {' '.join(str(exc).split())[:200]}"
    log = f"the workers' report is in {log_path}" if log_path is not None else None
    if isinstance(exc, OSError):  # a full disk, a lost mount: the complete parts stay
        import errno

        fix = "free disk space" if exc.errno == errno.ENOSPC else "fix the cause"
        return AtbmwError(text, hint="; ".join(filter(None, [
            f"{fix}, then rerun with --resume", log])))
    return NumericalFailure(text, hint=log)
