"""Run batches and studies past one process: executors by name, a Ray-backed
Executor, chunk sizes from the cost of one run, and a chunk mapper that
resubmits the chunks whose worker died.

* :func:`open_executor` -- a context manager that yields an executor for
  ``"process"`` (a local process pool that replaces itself when a worker dies),
  ``"none"`` (``None``: run in this process), ``"dask"`` (a Dask client's
  executor; without ``address`` a local cluster of worker processes on this
  machine) or ``"ray"`` (:class:`RayExecutor`; without ``address`` a local Ray
  instance). Whatever it started, it shuts down on exit.
* :class:`RayExecutor` -- a ``concurrent.futures.Executor`` whose calls are Ray
  tasks (``ObjectRef.future()``).
* :func:`chunk_size_for` -- runs per chunk so that the scheduling overhead of a
  chunk stays a small share of its compute time, from the cost of one run
  (steps x degrees of freedom).
* :func:`map_chunks` -- ``fn(*chunk)`` for every chunk on any executor, results
  in chunk order; a chunk whose worker died is resubmitted (a bounded number of
  times, then :class:`WorkerLost`); any other error of a chunk is raised as is.

Every executor here returns bit-identical results: a chunk computes the same
numbers wherever it runs.
"""

from __future__ import annotations

import copy
import dataclasses
import logging
import math
import os
import threading
from concurrent.futures import FIRST_COMPLETED, Executor, wait
from concurrent.futures.process import BrokenProcessPool, ProcessPoolExecutor
from concurrent.futures import BrokenExecutor
from contextlib import contextmanager

__all__ = ["EXECUTORS", "open_executor", "check_address", "is_loopback", "ProcessPool", "RayExecutor", "map_chunks",
           "chunk_size_for", "worker_count", "worker_died", "WorkerLost", "SECONDS_PER_STEP_DOF", "CHUNK_OVERHEAD_S",
           "DEFAULT_RETRIES"]

#: executor names understood by :func:`open_executor` (and the ``--executor`` flag)
EXECUTORS = ("process", "none", "dask", "ray")

#: resubmissions of one chunk after its worker died, before :class:`WorkerLost`
DEFAULT_RETRIES = 3

#: CPU seconds of one RK4 step per degree of freedom, a low estimate for the
#: compiled closed loop (FTNSM, the dearest controller, measured about 0.4 us
#: per step and joint on this project's 2-core machine); a low estimate errs
#: towards larger chunks, i.e. towards less overhead.
SECONDS_PER_STEP_DOF = 0.3e-6

#: scheduling cost of one chunk [s] (submit, serialise the chunk and its
#: reference grid, ship it, run the call, ship the result back), an upper
#: estimate per executor kind; see docs/scale-out.md for the measured values.
CHUNK_OVERHEAD_S = {"none": 0.0, "thread": 1e-3, "process": 0.01, "dask": 0.02, "ray": 0.02, "other": 0.02}


class WorkerLost(RuntimeError):
    """A chunk lost its worker more often than the retries allow."""


# ---------------------------------------------------------------------------------------
# which errors mean "the worker died" (not "the chunk failed")
# ---------------------------------------------------------------------------------------
#: exception class names (anywhere in the MRO) that report a lost worker rather
#: than an error of the chunk itself: concurrent.futures (a broken pool), Dask
#: (a task whose workers kept dying) and Ray (a crashed worker or node, a lost object)
_WORKER_DEATHS = frozenset({
    "BrokenExecutor", "BrokenProcessPool",
    "KilledWorker",
    "WorkerCrashedError", "NodeDiedError", "LocalRayletDiedError", "ObjectLostError", "OwnerDiedError",
    "ObjectReconstructionFailedError", "ObjectFetchTimedOutError",
})


def worker_died(exc: BaseException) -> bool:
    """True when ``exc`` (a chunk's error) says its worker process died rather
    than that the chunk's own code raised: such a chunk can be run again."""
    return any(c.__name__ in _WORKER_DEATHS for c in type(exc).__mro__)


# ---------------------------------------------------------------------------------------
# the chunk mapper
# ---------------------------------------------------------------------------------------
def _check_retries(retries):
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ValueError(f"retries must be a non-negative integer, got {retries!r}")
    return retries


def map_chunks(executor, fn, chunks, *, retries: int = DEFAULT_RETRIES, on_result=None) -> list:
    """Return ``[fn(*chunk) for chunk in chunks]``, computed on ``executor``.

    ``chunks``: a sequence of argument tuples. ``executor``: ``None`` (here, in
    order) or any ``concurrent.futures.Executor`` (all chunks are submitted at
    once). Results come back in chunk order whatever the order they finish in.
    A chunk whose worker died (:func:`worker_died`) is submitted again, at most
    ``retries`` times, then :class:`WorkerLost` is raised; a chunk that raises
    anything else stops the map with that error (the chunks still pending are
    cancelled). A process pool breaks as a whole when one of its workers dies:
    pass a :class:`ProcessPool` (it starts a fresh pool) rather than a plain
    ``ProcessPoolExecutor``. ``on_result(index, result)`` is called as each
    chunk finishes (in finishing order), e.g. to save it or report progress.
    """
    retries = _check_retries(retries)
    if on_result is not None and not callable(on_result):
        raise TypeError(f"on_result must be callable or None, got {type(on_result).__name__}")
    args = []
    for i, c in enumerate(chunks):
        if not isinstance(c, tuple):
            raise TypeError(f"chunks[{i}] must be a tuple of arguments for fn, got {type(c).__name__}")
        args.append(c)
    n = len(args)
    if executor is None:
        out = []
        for i, a in enumerate(args):
            r = fn(*a)
            if on_result is not None:
                on_result(i, r)
            out.append(r)
        return out
    if not hasattr(executor, "submit"):
        raise TypeError(f"executor must be a concurrent.futures.Executor or None, got {type(executor).__name__}")

    results = [None] * n
    lost = [0] * n
    pending = {}

    def submit(i):
        try:
            fut = executor.submit(fn, *args[i])
        except BrokenExecutor as exc:
            raise WorkerLost(f"the executor broke when a worker died ({exc}); a plain ProcessPoolExecutor "
                             "cannot take new work after that: use fixedtime.executors.ProcessPool, which "
                             "starts a fresh pool, or a Dask or Ray executor") from exc
        pending[fut] = i

    try:
        for i in range(n):
            submit(i)
        while pending:
            finished, _ = wait(tuple(pending), return_when=FIRST_COMPLETED)
            for fut in sorted(finished, key=pending.__getitem__):
                i = pending.pop(fut)
                exc = fut.exception()
                if exc is None:
                    results[i] = fut.result()
                    if on_result is not None:
                        on_result(i, results[i])
                elif worker_died(exc):
                    lost[i] += 1
                    if lost[i] > retries:
                        raise WorkerLost(f"chunk {i} of {n} lost its worker {lost[i]} times "
                                         f"(last: {type(exc).__name__}: {exc}); gave up after {retries} "
                                         "resubmissions") from exc
                    submit(i)
                else:
                    raise exc
    except BaseException:
        for fut in pending:
            fut.cancel()
        raise
    return results


# ---------------------------------------------------------------------------------------
# chunk sizes
# ---------------------------------------------------------------------------------------
def _kind(executor) -> str:
    if executor is None:
        return "none"
    if isinstance(executor, RayExecutor):
        return "ray"
    mod = type(executor).__module__ or ""
    if mod.startswith("distributed"):
        return "dask"
    if isinstance(executor, (ProcessPool, ProcessPoolExecutor)):
        return "process"
    if type(executor).__name__ == "ThreadPoolExecutor":
        return "thread"
    return "other"


def worker_count(executor) -> int:
    """How many chunks ``executor`` runs at once (1 for ``None``; the number of
    worker threads of a Dask cluster, the CPUs of a Ray cluster)."""
    kind = _kind(executor)
    if kind == "none":
        return 1
    if kind == "dask":
        try:
            return max(1, int(sum(executor._client.nthreads().values())))
        except Exception:  # noqa: BLE001 - a client that cannot say: assume one
            return 1
    if kind == "ray":
        return executor.workers
    n = getattr(executor, "_max_workers", None)
    return int(n) if isinstance(n, int) and n > 0 else (os.cpu_count() or 1)


def chunk_size_for(runs: int, steps: int, dof: int, *, workers: int = 1, overhead_s: float = 0.02,
                   max_share: float = 0.05, target_share: float = 0.01, chunks_per_worker: int = 4) -> int:
    """Runs per chunk for a batch of ``runs`` runs of ``steps`` RK4 steps on a
    ``dof``-joint arm, on ``workers`` workers that each pay ``overhead_s`` per chunk.

    One run costs about ``steps * dof * SECONDS_PER_STEP_DOF`` seconds. The chunk
    is large enough that ``overhead_s`` is at most ``max_share`` of its compute
    time (a hard floor), aims at ``target_share``, and is otherwise kept small
    enough that every worker gets ``chunks_per_worker`` chunks (so the last
    chunks do not leave workers idle). Never more than ``runs``.
    """
    for name, v, lo in (("runs", runs, 1), ("steps", steps, 1), ("dof", dof, 1), ("workers", workers, 1),
                        ("chunks_per_worker", chunks_per_worker, 1)):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
    for name, v in (("overhead_s", overhead_s), ("max_share", max_share), ("target_share", target_share)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
    if not 0 < max_share < 1 or not 0 < target_share <= max_share:
        raise ValueError(f"need 0 < target_share <= max_share < 1, got target_share={target_share}, "
                         f"max_share={max_share}")
    run_cost = steps * dof * SECONDS_PER_STEP_DOF
    floor = math.ceil(overhead_s / (max_share * run_cost)) if overhead_s > 0 else 1
    aim = math.ceil(overhead_s / (target_share * run_cost)) if overhead_s > 0 else 1
    spread = math.ceil(runs / (workers * chunks_per_worker))
    size = max(floor, min(aim, spread), 1)
    return int(min(size, runs))


def auto_chunk_size(executor, runs: int, steps: int, dof: int) -> int:
    """:func:`chunk_size_for` with the worker count and per-chunk overhead of ``executor``."""
    return chunk_size_for(runs, steps, dof, workers=worker_count(executor),
                          overhead_s=CHUNK_OVERHEAD_S[_kind(executor)] or 1e-3)


# ---------------------------------------------------------------------------------------
# executors
# ---------------------------------------------------------------------------------------
def _positive_int_or_none(name, v):
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise ValueError(f"{name} must be a positive integer or None, got {v!r}")
    return v


#: the most worker processes (or local-cluster workers) one executor starts: far above any
#: machine's cores, low enough that a typo is an error rather than a fork bomb or an overflow
MAX_WORKERS = 4096


def _worker_count(name, v):
    v = _positive_int_or_none(name, v)
    if v is not None and v > MAX_WORKERS:
        raise ValueError(f"{name} must be at most {MAX_WORKERS} (this machine has {os.cpu_count()} CPUs), got {v}")
    return v


class ProcessPool(Executor):
    """A process pool (spawned processes) that starts a fresh pool when a worker
    died and broke the old one, so :func:`map_chunks` can resubmit the chunks it
    lost. ``respawns`` counts the fresh pools."""

    def __init__(self, max_workers: int | None = None, *, initializer=None, initargs=(), threads=None):
        import multiprocessing

        from ._workers import _die_with_parent

        self._max_workers = _worker_count("max_workers", max_workers) or (os.cpu_count() or 1)
        self._ctx = multiprocessing.get_context("spawn")
        # the package's one worker-lifetime rule: workers die with this process (fixedtime._workers);
        # a caller's own initializer runs after it
        self._init = (_die_with_parent, (os.getpid(), threads, initializer, tuple(initargs)))
        self._lock = threading.Lock()
        self._closed = False
        self.respawns = 0
        self._pool = self._new()

    def _new(self):
        return ProcessPoolExecutor(self._max_workers, mp_context=self._ctx, initializer=self._init[0],
                                   initargs=self._init[1])

    def submit(self, fn, /, *args, **kwargs):
        with self._lock:
            if self._closed:
                raise RuntimeError("cannot submit to a ProcessPool after shutdown")
            try:
                return self._pool.submit(fn, *args, **kwargs)
            except BrokenProcessPool:
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = self._new()
                self.respawns += 1
                return self._pool.submit(fn, *args, **kwargs)

    def shutdown(self, wait=True, *, cancel_futures=False):
        with self._lock:
            self._closed = True
            pool = self._pool
        pool.shutdown(wait=wait, cancel_futures=cancel_futures)

    def terminate(self):
        """Cancel what is pending and end the workers now, without waiting for them."""
        from ._workers import _terminate

        with self._lock:
            self._closed = True
            pool = self._pool
        _terminate(pool)


def _writable(obj):
    """``obj`` with read-only numpy arrays (inside dicts, lists, tuples and
    dataclasses) replaced by writable copies; everything else as it is."""
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj if obj.flags.writeable else obj.copy()
    if type(obj) is dict:
        return {k: _writable(v) for k, v in obj.items()}
    if type(obj) in (list, tuple):
        return type(obj)(_writable(v) for v in obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        new = None
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            w = _writable(v)
            if w is not v:
                new = copy.copy(obj) if new is None else new
                object.__setattr__(new, f.name, w)
        return obj if new is None else new
    return obj


def _ray_call(fn, args, kwargs):
    """Body of every Ray task of a :class:`RayExecutor`. Ray hands numpy arguments
    over as read-only views of its object store; they are copied to writable ones
    first (cheap next to a chunk's work), so that a task may fill or modify the
    arrays it is given as a local call would."""
    return fn(*_writable(args), **_writable(kwargs))


class RayExecutor(Executor):
    """A ``concurrent.futures.Executor`` on the Ray cluster this process is
    connected to (``ray.init`` first): ``submit`` starts a Ray task of
    ``num_cpus`` CPUs and returns its ``ObjectRef.future()``.

    ``max_retries``: Ray's own re-executions of a task whose worker died (0:
    leave it to :func:`map_chunks`, which resubmits; Ray's default is 3).
    """

    def __init__(self, *, num_cpus: float = 1, max_retries: int = 3):
        import ray

        if not ray.is_initialized():
            raise RuntimeError("RayExecutor needs a Ray connection: call ray.init(...) first, "
                               "or use fixedtime.executors.open_executor('ray')")
        if isinstance(num_cpus, bool) or not isinstance(num_cpus, (int, float)) or not num_cpus > 0:
            raise ValueError(f"num_cpus must be a positive number, got {num_cpus!r}")
        if isinstance(max_retries, bool) or not isinstance(max_retries, int) or max_retries < -1:
            raise ValueError(f"max_retries must be an integer >= -1 (-1: retry forever), got {max_retries!r}")
        self._ray = ray
        self._remote = ray.remote(num_cpus=num_cpus, max_retries=max_retries)(_ray_call)
        self._num_cpus = num_cpus
        self._refs = {}
        self._lock = threading.Lock()
        self._closed = False

    @property
    def workers(self) -> int:
        """Tasks the cluster runs at once (its CPUs / ``num_cpus``)."""
        cpus = self._ray.cluster_resources().get("CPU", 1)
        return max(1, int(cpus // self._num_cpus))

    def submit(self, fn, /, *args, **kwargs):
        with self._lock:
            if self._closed:
                raise RuntimeError("cannot submit to a RayExecutor after shutdown")
            ref = self._remote.remote(fn, args, kwargs)
            fut = ref.future()
            self._refs[id(fut)] = ref
        fut.add_done_callback(self._forget)
        return fut

    def _forget(self, fut):
        with self._lock:
            self._refs.pop(id(fut), None)

    def shutdown(self, wait=True, *, cancel_futures=False):
        with self._lock:
            self._closed = True
            refs = list(self._refs.values())
        if cancel_futures:
            for ref in refs:
                self._ray.cancel(ref, force=False)
        elif wait and refs:
            self._ray.wait(refs, num_returns=len(refs))


def _require(module, extra):
    try:
        return __import__(module)
    except ImportError as exc:
        raise ImportError(f"the {extra} executor needs the '{module}' package: "
                          f"pip install 'fixedtime[{extra}]'") from exc


# ---------------------------------------------------------------------------------------
# cluster addresses
# ---------------------------------------------------------------------------------------
class _CancelledRace(logging.Filter):
    """Drops what a Dask client, its local cluster and their event loop log about the
    teardown of an interrupted run: once the process has been told to stop (SIGTERM, see
    fixedtime._workers.STOPPING), every record; before it, the errors of a result delivered
    to a future that an interruption (Ctrl-C, an error) has cancelled. The race is expected
    when a run stops, and its traceback is not the command's output. Every other record
    passes."""

    def filter(self, record):
        from concurrent.futures import CancelledError, InvalidStateError

        from ._workers import STOPPING

        if STOPPING.is_set():
            return False
        exc = record.exc_info[1] if record.exc_info else None
        return not (isinstance(exc, (InvalidStateError, CancelledError))
                    or type(exc).__name__ == "FutureCancelledError")


class _SchedulerGone(logging.Filter):
    """In a worker of a local Dask cluster this process started: drops the worker's report
    that a heartbeat could not reach the scheduler. That scheduler lives in this process and
    closes only when the run ends (or this process is stopped: SIGTERM, Ctrl-C), so the report
    is the race of a worker's periodic heartbeat with that close: a traceback on stderr after
    the command's last line, not its output. Every other record of the worker passes."""

    def filter(self, record):
        return not str(record.msg).startswith("Failed to communicate with scheduler during heartbeat")


def _quiet_heartbeat_plugin():
    """A Dask worker plugin that installs :class:`_SchedulerGone` on the worker's logger (made
    here, as Dask is an optional dependency; Dask pickles it by value)."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class QuietHeartbeat(WorkerPlugin):
        name = "fixedtime-scheduler-gone"

        def setup(self, worker):
            log = logging.getLogger("distributed.worker")
            if not any(isinstance(f, _SchedulerGone) for f in log.filters):
                log.addFilter(_SchedulerGone())

    return QuietHeartbeat()


#: the port a bare host name means, per executor (Dask's scheduler, Ray's GCS)
DEFAULT_PORTS = {"dask": 8786, "ray": 6379}
#: how long a cluster's port may take to accept a connection before the address is reported [s]
CONNECT_TIMEOUT_S = 10.0
_LOOPBACK_NAMES = ("localhost", "ip6-localhost", "ip6-loopback")


#: the ports a client may connect to (0 asks the system for a free port to listen on,
#: which only a server may do: ``fixedtime explore --port 0``)
PORT_RANGE = "1..65535"


def connect_port(text):
    """The port number in ``text`` when it is one a client can connect to (PORT_RANGE),
    else None."""
    text = str(text)
    return int(text) if text.isdigit() and 1 <= int(text) <= 65535 else None


def check_address(kind: str, address: str, *, flag: str = "address"):
    """Parse a cluster address of executor ``kind`` ("dask" or "ray") and return
    ``(host, port)``, or None for an address this module does not contact itself
    (Ray's ``auto``, Dask's ``inproc://``). Dask: ``tcp://HOST:PORT``, ``tls://HOST:PORT``
    or ``HOST[:PORT]``; Ray: ``ray://HOST:PORT`` (client), ``HOST[:PORT]`` or ``auto``.
    A port that is not a number in PORT_RANGE is a ValueError naming ``flag``."""
    if kind not in DEFAULT_PORTS:
        raise ValueError(f"kind must be one of {', '.join(DEFAULT_PORTS)}, got {kind!r}")
    if not isinstance(address, str) or not address.strip():
        raise ValueError(f"{flag} must be a non-empty address, got {address!r}")
    text = address.strip()
    if kind == "ray" and text in ("auto", "local"):
        return None
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "", text
    allowed = ("tcp", "tls") if kind == "dask" else ("ray",)
    if kind == "dask" and scheme in ("inproc", "ucx", "ws", "wss"):
        return None
    if scheme and scheme not in allowed:
        raise ValueError(f"{flag} {address!r}: unknown scheme {scheme + '://'!r}; a {kind} address is "
                         + ("tcp://HOST:PORT" if kind == "dask" else "ray://HOST:PORT, HOST:PORT or auto"))
    hostport = rest.split("/", 1)[0]
    if hostport.startswith("["):  # [IPv6]:port
        host, _, tail = hostport[1:].partition("]")
        port_text = tail[1:] if tail.startswith(":") else ("" if not tail else None)
    elif hostport.count(":") == 1:
        host, port_text = hostport.split(":")
    else:
        host, port_text = hostport, ""
    if not host or port_text is None:
        raise ValueError(f"{flag} {address!r}: no host name or address before the port")
    if port_text == "":
        return host, DEFAULT_PORTS[kind]
    port = connect_port(port_text)
    if port is None:
        raise ValueError(f"{flag} {address!r}: the port {port_text!r} is not a number in {PORT_RANGE}")
    return host, port


def is_loopback(host: str) -> bool:
    """Whether ``host`` names this machine's loopback interface (127.x.x.x, ::1, localhost)."""
    import ipaddress

    if host.lower() in _LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _reach(kind, address, flag="address", timeout=CONNECT_TIMEOUT_S):
    """Fail at once, naming the address, when nothing listens there (a refused
    connection would otherwise wait out the client's own connect timeout)."""
    import socket

    where = check_address(kind, address, flag=flag)
    if where is None:
        return None
    host, port = where
    what = "Dask scheduler" if kind == "dask" else "Ray cluster"
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except ConnectionRefusedError:
        raise ConnectionError(f"{flag} {address!r}: connection refused at {host}:{port}; no {what} listens "
                              "there (start it first, or check the host and port)") from None
    except socket.gaierror as exc:
        raise ConnectionError(f"{flag} {address!r}: unknown host {host!r} ({exc.strerror or exc})") from None
    except (TimeoutError, socket.timeout):
        raise ConnectionError(f"{flag} {address!r}: no answer from {host}:{port} within {timeout:g} s "
                              f"(is the {what} up, and the port open?)") from None
    except OSError as exc:
        raise ConnectionError(f"{flag} {address!r}: cannot connect to {host}:{port} "
                              f"({exc.strerror or exc})") from None
    return where


def _python_sigterm():
    """A function that puts back this process's SIGTERM handler: ``ray.init`` installs
    Ray's own (it prints a stack dump and exits with 15), which would bypass the clean-up
    the command line does on SIGTERM."""
    import signal

    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    before = signal.getsignal(signal.SIGTERM)

    def restore():
        if before is not None:
            signal.signal(signal.SIGTERM, before)

    return restore


@contextmanager
def open_executor(name: str = "process", *, workers: int | None = None, address: str | None = None):
    """Yield the executor named ``name`` (one of :data:`EXECUTORS`) and shut down
    whatever it started on exit.

    ``"none"`` yields ``None`` (run in this process). ``"process"``: a
    :class:`ProcessPool` of ``workers`` processes (default: the CPU count).
    ``"dask"``: with ``address`` (``tcp://host:8786``) the executor of a client
    of that scheduler; without, of a new local cluster of ``workers`` worker
    processes with one thread each, listening on 127.0.0.1. ``"ray"``: with
    ``address`` (``ray://host:10001`` or ``auto``) a :class:`RayExecutor` on that
    cluster; without, on a new local Ray instance of ``workers`` CPUs (a Ray
    connection this process already has is used as it is and left open).
    """
    if name not in EXECUTORS:
        raise ValueError(f"executor must be one of {'|'.join(EXECUTORS)}, got {name!r}")
    workers = _worker_count("workers", workers)
    if address is not None:
        if not isinstance(address, str) or not address.strip():
            raise ValueError(f"address must be a non-empty string, got {address!r}")
        if name not in ("dask", "ray"):
            raise ValueError(f"an address is only used by the dask and ray executors, not by {name!r}")
        where = _reach(name, address)  # a bad port or a closed one: an error now, naming the address
    if name == "none":
        yield None
    elif name == "process":
        pool = ProcessPool(workers)
        try:
            yield pool
        except BaseException:  # Ctrl-C, SIGTERM (turned into an exception by the CLI), an error
            pool.terminate()
            raise
        else:
            pool.shutdown(wait=True, cancel_futures=True)
    elif name == "dask":
        _require("distributed", "dask")
        from distributed import Client, LocalCluster

        cluster = None
        if address is None:
            # silence_logs: the workers' warnings (a task cancelled by a Ctrl-C or SIGTERM, a worker
            # killed at close) are not the command's output; their errors still are
            cluster = LocalCluster(n_workers=workers or (os.cpu_count() or 1), threads_per_worker=1,
                                   processes=True, host="127.0.0.1", dashboard_address=None,
                                   silence_logs=logging.ERROR)
            client = Client(cluster)
            client.register_plugin(_quiet_heartbeat_plugin())
        else:
            client = Client(address)
        quiet = _CancelledRace()
        noisy = [logging.getLogger(name) for name in ("tornado.application", "distributed", "distributed.scheduler",
                                                      "distributed.client", "distributed.core",
                                                      "distributed.comm", "distributed.worker", "distributed.nanny")]
        for log in noisy:
            log.addFilter(quiet)
        try:
            # pure=False: every submission is a new task, so a resubmitted chunk runs again
            with client.get_executor(pure=False) as ex:
                yield ex
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
            for log in noisy:
                log.removeFilter(quiet)
    else:
        ray = _require("ray", "ray")
        started = False
        keep = _python_sigterm()
        if not ray.is_initialized():
            if address is None:
                ray.init(num_cpus=workers or (os.cpu_count() or 1), include_dashboard=False,
                         log_to_driver=False, _node_ip_address="127.0.0.1")
            elif where is not None and is_loopback(where[0]) and not address.startswith("ray://"):
                # Ray would otherwise announce this node by its interface address and reach the
                # cluster there: a loopback address given stays loopback
                ray.init(address=address, log_to_driver=False, _node_ip_address="127.0.0.1")
            else:
                ray.init(address=address, log_to_driver=False)
            started = True
            keep()
        try:
            yield RayExecutor()
        finally:
            if started:
                ray.shutdown()
