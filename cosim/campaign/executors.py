"""Where a campaign's chunks run: a local process pool, a Dask `LocalCluster`, or a running Dask scheduler.

To the runner each is a `concurrent.futures.Executor` (the Dask client's own `get_executor()`), wrapped in a
`Pool` that also says which exceptions mean "the worker died while running this" (`lost`) and how many times
the runner may retry such a chunk (`retries`, so that a chunk is tried at most 1 + 2 times in all).

- `local` (the default): `LocalPool`, one worker process per slot, each fed by a thread of this process. A
  worker that dies (killed, out of memory, a crash inside JSBSim) fails only the chunk it was flying, with
  `WorkerLost`, and is restarted; the other workers go on. (A `ProcessPoolExecutor` cannot do this: one dead
  worker breaks the whole pool, and every chunk in flight with it.) The workers are numbered, so that on a
  fresh install their first chunks share the compile (`cosim.campaign.first_compile`).
- `dask`: a `LocalCluster` of `workers` single-threaded worker processes on 127.0.0.1, no dashboard, started
  with the scheduler settings a campaign needs: `allowed-failures = 0` (a chunk whose worker dies fails at once
  with `KilledWorker`, and the runner's own retries apply) and `worker-saturation = 1.0` (a worker holds only
  the chunk it flies, so a death implicates no queued chunk), and the workers' statistical profiler off (it
  samples the flying thread's stack every 10 ms, under the GIL: measured 7-25 % slower campaigns with it on).
- `dask=tcp://HOST:PORT`: a running scheduler (the user's cluster). It is reached within `CONNECT_TIMEOUT_S`
  or the run stops before anything flies. Its own `allowed-failures` is read: Dask retries lost chunks that
  many times itself, and the runner adds what is left of the budget of 2 (start the scheduler with
  `DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=0` and `..._WORKER_SATURATION=1.0` for the exact budget,
  and the workers with `DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False`).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import multiprocessing
import os
import pickle
import queue
import re
import signal
import socket
import sys
import threading
import traceback
from dataclasses import dataclass
from typing import Iterator

from cosim.errors import UsageError

MAX_RETRIES = 2
CONNECT_TIMEOUT_S = 10.0
_ADDRESS = re.compile(r"tcp://(?P<host>[A-Za-z0-9.\-]+|\[[0-9A-Fa-f:]+\]):(?P<port>\d{1,5})\Z")


class WorkerLost(RuntimeError):
    """The local worker process running a chunk died."""


@dataclass(frozen=True)
class Pool:
    executor: cf.Executor
    lost: tuple[type[BaseException], ...]
    retries: int
    description: str


def _worker_main(conn, rank: int | None, parent_pid: int) -> None:
    """A local worker: run `(fn, args)` calls from `conn` until told to stop; Ctrl-C is the parent's business,
    and it ends when the process `parent_pid` (the pool's) ends, by any path (`cosim.children`).
    `rank` numbers the pool's workers from 0 (None: a worker started again after one died), so that their
    first chunks share a fresh install's compile (`cosim.campaign.first_compile`). The first worker (rank 0)
    says on stderr when numba first compiles, the line `cosim fly` prints
    (`cosim.compiled.first_compile_announced`), and starts the background compile of the other kinds of
    flight (`cosim.precompile`): one line says so for all of them."""
    from cosim.campaign import first_compile
    from cosim.children import tie_to_parent

    tie_to_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    first_compile.rank = rank
    conn.send("ready")
    if rank != 0:
        _serve(conn)
        return
    from cosim import precompile
    from cosim.compiled import first_compile_announced  # numba, in the worker only

    with first_compile_announced(precompile.announcer(lambda notice: print(notice, file=sys.stderr, flush=True))):
        _serve(conn)


def _serve(conn) -> None:
    """`_worker_main`'s calls."""
    while True:
        call = conn.recv()
        if call is None:
            return
        fn, args = call
        try:
            reply = (True, fn(*args))
        except BaseException as exc:  # sent back to the caller's future, as a pool would
            reply = (False, exc)
        conn.send(_readable(reply))


def _readable(reply: tuple) -> tuple:
    """`reply` as the parent can read it: an exception that does not come back whole through pickle (say, one
    whose `__init__` takes other arguments than its `args`: it pickles, but unpickling it raises) is sent as
    a `RuntimeError` holding its traceback's text, so the parent never meets an unreadable reply."""
    ok, value = reply
    if ok:
        return reply
    try:
        pickle.loads(pickle.dumps(value))
    except Exception:
        return False, RuntimeError("".join(traceback.format_exception(value)))
    return reply


class LocalPool(cf.Executor):
    """`workers` local processes (spawned: no forked threads), each fed by one thread here. The constructor
    returns once every worker is up, as a cluster's workers are before the first chunk. Each worker ends with
    this process (`cosim.children`); the first ones are started by the thread that makes the pool (the main
    thread, in `cosim campaign` and `cosim paper`), one started again by its feeder thread, which lives until
    `shutdown`."""

    def __init__(self, workers: int):
        self._context = multiprocessing.get_context("spawn")
        self._calls: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._processes: set = set()
        self._closed = False
        started = [self._launch(rank=i) for i in range(workers)]
        self._threads = [threading.Thread(target=self._feed, args=(self._ready(*pair),), daemon=True,
                                          name=f"cosim-worker-{i}") for i, pair in enumerate(started)]
        for thread in self._threads:
            thread.start()

    def submit(self, fn, /, *args, **kwargs):
        if kwargs:
            raise TypeError("LocalPool.submit takes positional arguments only")
        if self._closed:
            raise RuntimeError("cannot schedule new futures after shutdown")
        future = cf.Future()
        self._calls.put((future, fn, args))
        return future

    def _launch(self, rank: int | None = None):
        parent, child = self._context.Pipe()
        process = self._context.Process(target=_worker_main, args=(child, rank, os.getpid()), daemon=True)
        process.start()
        child.close()
        with self._lock:
            self._processes.add(process)
        return process, parent

    @staticmethod
    def _ready(process, conn):
        """`(process, conn)` once the worker has said it is up."""
        if conn.recv() != "ready":
            raise RuntimeError(f"worker process {process.pid} did not start")
        return process, conn

    def _start(self):
        return self._ready(*self._launch())

    def _feed(self, started) -> None:
        process, conn = started
        while True:
            call = self._calls.get()
            if call is None or self._closed:
                break
            future, fn, args = call
            if not future.set_running_or_notify_cancel():
                continue
            if process is None:
                process, conn = self._start()
            try:
                conn.send((fn, args))
                ok, value = conn.recv()
            except (EOFError, OSError):
                process.join()
                with self._lock:
                    self._processes.discard(process)
                future.set_exception(WorkerLost(f"worker process {process.pid} died (exit code {process.exitcode})"))
                process = conn = None
                continue
            except BaseException as exc:  # a call that does not pickle, a reply that does not unpickle: the
                future.set_exception(exc)  # caller's error, never a future left waiting (the run would hang)
                continue
            (future.set_result if ok else future.set_exception)(value)
        if conn is not None:
            with contextlib.suppress(OSError):
                conn.send(None)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._closed = True
        if cancel_futures:
            with contextlib.suppress(queue.Empty):
                while True:
                    call = self._calls.get_nowait()
                    if call is not None:
                        call[0].cancel()
        for _ in self._threads:
            self._calls.put(None)
        if wait:
            for thread in self._threads:
                thread.join()
        with self._lock:
            processes = list(self._processes)
        for process in processes:
            if not wait:
                process.terminate()
            process.join(timeout=5)


def parse_executor(text: str) -> tuple[str, str | None]:
    """`local` -> ('local', None); `dask` -> ('dask', None); `dask=tcp://HOST:PORT` -> ('dask', address)."""
    kind, _, address = text.partition("=")
    if kind == "local" and not address:
        return "local", None
    if kind == "dask":
        if not address:
            return "dask", None
        if _ADDRESS.match(address) and 0 < int(_ADDRESS.match(address)["port"]) < 65536:
            return "dask", address
    raise UsageError(f"--executor takes local, dask or dask=tcp://HOST:PORT; got {text!r}")


def check_reachable(address: str) -> None:
    """A `UsageError` unless something accepts TCP connections at `address` within `CONNECT_TIMEOUT_S`."""
    match = _ADDRESS.match(address)
    host, port = match["host"].strip("[]"), int(match["port"])
    try:
        socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise UsageError(f"--executor dask={address}: no Dask scheduler reachable within "
                         f"{CONNECT_TIMEOUT_S:g} s ({exc.strerror or exc})")


@contextlib.contextmanager
def open_pool(kind: str, address: str | None, workers: int) -> Iterator[Pool]:
    """The pool `kind` names, closed on exit (the local processes and a LocalCluster stopped)."""
    if kind == "local":
        pool = LocalPool(workers)
        try:
            yield Pool(pool, (WorkerLost,), MAX_RETRIES, f"local, {workers} worker process(es)")
        finally:
            pool.shutdown(wait=False, cancel_futures=True)
        return
    import dask
    from distributed import Client, KilledWorker, LocalCluster

    if address is None:
        settings = {"distributed.scheduler.allowed-failures": 0, "distributed.scheduler.worker-saturation": 1.0,
                    "distributed.worker.profile.enabled": False}
        with dask.config.set(settings), _sigint_ignored_by_children():
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=None, silence_logs=logging.ERROR)
        with cluster, Client(cluster) as client:
            yield Pool(client.get_executor(pure=False), (KilledWorker,), MAX_RETRIES,
                       f"Dask LocalCluster, {workers} worker(s) at {cluster.scheduler_address}")
        return
    check_reachable(address)
    try:
        client = Client(address, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError) as exc:
        raise UsageError(f"--executor dask={address}: no Dask scheduler answered within "
                         f"{CONNECT_TIMEOUT_S:g} s ({exc})")
    for name in ("distributed", "distributed.client"):
        # a lost scheduler is the runner's to report, in one line; the client goes on trying to reconnect (and
        # logging it) after the runner has stopped, so the levels stay down for the rest of the process
        logging.getLogger(name).setLevel(logging.CRITICAL)
    with client:
        allowed = int(client.run_on_scheduler(_allowed_failures))
        n_workers = len(client.scheduler_info()["workers"])
        yield Pool(client.get_executor(pure=False), (KilledWorker,), max(0, MAX_RETRIES - allowed),
                   f"Dask scheduler {address}, {n_workers} worker(s)"
                   + (f"; it retries a lost chunk {allowed} time(s) itself" if allowed else ""))


@contextlib.contextmanager
def _sigint_ignored_by_children():
    """Ignore SIGINT while the cluster's worker processes are started: they inherit it (Python leaves an ignored
    SIGINT ignored), so a Ctrl-C reaches this process alone, which stops the run and closes the cluster."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _allowed_failures(dask_scheduler) -> int:
    return dask_scheduler.allowed_failures
