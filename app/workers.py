"""A pool of long-lived solver processes, so that CPU-bound solves never run on the event loop.

Each worker is a process started with 'spawn' (or 'forkserver'): a fresh interpreter that
imports the core once and keeps its cache of built NLPs for the life of the process, so a
repeated request shape does not pay the build again. The pool

- admits at most ``size + queue_size`` jobs at once and refuses more (:class:`PoolBusyError`, the
  service's 503 with Retry-After);
- hands each admitted job to the next idle worker over a pipe; a thread of the pool waits for
  the answer, so the event loop only awaits a future;
- kills and replaces a worker that has not answered within the job's timeout
  (:class:`WorkerTimeoutError`) and replaces a worker that died (:class:`WorkerDiedError`);
  the job that was running gets the error, the next job gets a fresh worker.

Jobs are module-level functions (picklable by reference) with picklable arguments; the
service's one job is :func:`app.progress.plan_job_with_progress` around
:func:`app.convert.plan_job` (the fault tests bring their own, in ``tests/app/worker_jobs.py``).
A job may call :func:`report_progress` while it runs: the payload goes over the same pipe ahead
of the answer, and the pool hands it to the caller's ``on_progress`` (the service logs it).
"""

from __future__ import annotations

import asyncio
import contextlib
import ctypes
import logging
import multiprocessing as mp
import os
import queue
import signal
import threading
import time
import traceback
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

log = logging.getLogger("mmplan.workers")

OnProgress = Callable[[dict[str, Any]], None]


WORKER_NICENESS = 5
SOLVER_THREADS = "1"

# The pipe of the job running in this process (set in a worker only): report_progress's way out.
_job_conn: Any = None


class PoolError(Exception):
    """A job the pool could not run or finish; the subclasses say why."""


class PoolBusyError(PoolError):
    """Every worker is busy and the queue is full."""


class PoolClosedError(PoolError):
    """The pool was shut down."""


class WorkerTimeoutError(PoolError):
    """The worker did not answer in time; it was killed and replaced."""

    def __init__(self, timeout_s: float, pid: int | None) -> None:
        super().__init__(f"solver worker (pid {pid}) gave no answer within {timeout_s:.1f} s; "
                         "it was killed and replaced")
        self.timeout_s = timeout_s
        self.pid = pid


class WorkerDiedError(PoolError):
    """The worker process exited while running the job; it was replaced."""

    def __init__(self, pid: int | None, exitcode: int | None) -> None:
        how = (f"killed by signal {signal.Signals(-exitcode).name}"
               if exitcode is not None and exitcode < 0 and -exitcode in signal.valid_signals()
               else f"exit code {exitcode}")
        super().__init__(f"solver worker (pid {pid}) died while solving ({how}); "
                         "it was replaced")
        self.pid = pid
        self.exitcode = exitcode


class JobFailedError(PoolError):
    """The job raised inside the worker; ``remote_traceback`` is its traceback text."""

    def __init__(self, summary: str, remote_traceback: str) -> None:
        super().__init__(summary)
        self.remote_traceback = remote_traceback


def _warm_up() -> None:
    """Pay the core's imports (CasADi, Pinocchio) when the worker starts, not on a request."""
    with contextlib.suppress(Exception):
        import solver.solve  # noqa: F401


def report_progress(payload: dict[str, Any]) -> None:
    """Send ``payload`` (picklable, small) to the pool ahead of the running job's answer; a
    no-op outside a worker (a job called directly, the CLI)."""
    if _job_conn is None:
        return
    with contextlib.suppress(Exception):  # progress is best effort, the answer is not
        _job_conn.send(("progress", payload))


def _release_free_memory() -> Callable[[], None]:
    """glibc's ``malloc_trim(0)`` (a no-op elsewhere): between jobs a worker hands the heap's
    free pages back to the OS. Without it a worker's RSS kept what its largest jobs and the
    NLPs its cache had evicted once took (bench/SERVICE.md, "Memory")."""
    try:
        libc = ctypes.CDLL("libc.so.6")
        trim = libc.malloc_trim
    except (OSError, AttributeError):
        return lambda: None

    def release() -> None:
        trim(0)

    return release


def _worker_main(conn: Any, warm: bool) -> None:
    global _job_conn
    # The server handles Ctrl-C and stops the pool; a worker must not die of the terminal's
    # SIGINT in the middle of a solve.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # Solves yield the CPU to the HTTP process: /health and admission stay quick even when
    # every core is busy solving.
    with contextlib.suppress(OSError):
        os.nice(WORKER_NICENESS)
    if warm:
        _warm_up()
    _job_conn = conn
    release = _release_free_memory()
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        fn, args = msg
        try:
            reply = ("ok", fn(*args))
        except BaseException as exc:  # noqa: BLE001 - everything goes back to the caller
            reply = ("error", f"{type(exc).__name__}: {exc}", traceback.format_exc())
        try:
            conn.send(reply)
        except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable result
            conn.send(("error", f"could not send the result back: {exc!r}",
                       traceback.format_exc()))
        del reply, msg, fn, args  # the job's data, before the heap is trimmed
        release()


class _Worker:
    def __init__(self, ctx: Any, index: int, warm: bool) -> None:
        parent, child = ctx.Pipe(duplex=True)
        self.process = ctx.Process(target=_worker_main, args=(child, warm),
                                   name=f"mmplan-solver-{index}", daemon=True)
        self.process.start()
        child.close()
        self.conn = parent
        self.index = index
        self.started = time.monotonic()

    @property
    def pid(self) -> int | None:
        return self.process.pid

    def alive(self) -> bool:
        return self.process.is_alive()

    def stop(self, timeout_s: float = 2.0) -> None:
        with contextlib.suppress(Exception):
            if self.alive():
                self.conn.send(None)
        self.process.join(timeout_s)
        self.kill()

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(5.0)
        with contextlib.suppress(Exception):
            self.conn.close()


class WorkerPool:
    """``size`` solver processes and room for ``queue_size`` waiting jobs."""

    def __init__(self, size: int, queue_size: int, start_method: str = "spawn",
                 warm: bool = True) -> None:
        if size < 1:
            raise ValueError("a pool needs at least one worker")
        self.size = size
        self.queue_size = queue_size
        self.capacity = size + queue_size
        self._ctx = mp.get_context(start_method)
        self._warm = warm
        self._lock = threading.Lock()
        self._inflight = 0
        self._running = 0
        self._idle: queue.Queue[_Worker] = queue.Queue()
        self._workers: list[_Worker] = []
        self._next_index = 0
        self._closed = True
        self._executor: ThreadPoolExecutor | None = None
        self.replaced = 0

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> WorkerPool:
        with self._lock:
            if not self._closed:
                return self
            self._closed = False
            self._executor = ThreadPoolExecutor(max_workers=self.capacity,
                                                thread_name_prefix="mmplan-pool")
            # One BLAS/OpenMP thread per worker (the pool runs about one worker per core): a
            # second thread gave no speed-up (1.9 s for a 1600-sample plan either way) but
            # doubled the CPU time, taking the other worker's core. Set here, in the parent,
            # because a spawned worker inherits the environment and its imports (NumPy,
            # Pinocchio) start their thread pools before any of its own code runs.
            for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
                os.environ.setdefault(var, SOLVER_THREADS)
            for _ in range(self.size):
                worker = self._spawn()
                self._idle.put(worker)
        log.info("event=pool_started workers=%d queue_size=%d start_method=%s pids=%s",
                 self.size, self.queue_size, self._ctx.get_start_method(),
                 ",".join(str(p) for p in self.pids()))
        return self

    def stop(self) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
            workers = list(self._workers)
            self._workers.clear()
        for worker in workers:
            worker.stop()
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
        log.info("event=pool_stopped")

    def __enter__(self) -> WorkerPool:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _spawn(self) -> _Worker:
        worker = _Worker(self._ctx, self._next_index, self._warm)
        self._next_index += 1
        self._workers.append(worker)
        return worker

    def _replace(self, worker: _Worker) -> _Worker | None:
        worker.kill()
        with self._lock:
            if worker in self._workers:
                self._workers.remove(worker)
            if self._closed:
                return None
            self.replaced += 1
            new = self._spawn()
        log.warning("event=worker_replaced old_pid=%s exitcode=%s new_pid=%s", worker.pid,
                    worker.process.exitcode, new.pid)
        return new

    # ------------------------------------------------------------------ state

    def pids(self) -> list[int]:
        with self._lock:
            return [w.pid for w in self._workers if w.pid is not None]

    def stats(self) -> dict[str, int]:
        with self._lock:
            alive = sum(1 for w in self._workers if w.alive())
            return {"workers": self.size, "workers_alive": alive, "busy": self._running,
                    "queued": self._inflight - self._running, "capacity": self.capacity}

    # ------------------------------------------------------------------ jobs

    async def run(self, fn: Callable[..., Any], *args: Any, timeout_s: float,
                  on_progress: OnProgress | None = None) -> Any:
        """Run ``fn(*args)`` in a worker; raises PoolBusyError at once when the pool is full.

        ``on_progress(payload)`` hears, on a pool thread, of each :func:`report_progress` the
        job makes (its exceptions are logged and ignored)."""
        self._admit()
        assert self._executor is not None
        loop = asyncio.get_running_loop()
        try:
            fut = loop.run_in_executor(self._executor, self._execute, fn, args, timeout_s,
                                       on_progress)
        except BaseException:
            self._release()
            raise
        return await fut

    def run_sync(self, fn: Callable[..., Any], *args: Any, timeout_s: float,
                 on_progress: OnProgress | None = None) -> Any:
        """The blocking form of :meth:`run` (for the CLI and tests)."""
        self._admit()
        return self._execute(fn, args, timeout_s, on_progress)

    def _admit(self) -> None:
        with self._lock:
            if self._closed:
                raise PoolClosedError("the solver pool is not running")
            if self._inflight >= self.capacity:
                raise PoolBusyError(f"all {self.size} solver workers are busy and "
                               f"{self.queue_size} requests are waiting")
            self._inflight += 1

    def _release(self) -> None:
        with self._lock:
            self._inflight -= 1

    def _take_idle(self) -> _Worker:
        while True:
            if self._closed:
                raise PoolClosedError("the solver pool was stopped")
            try:
                return self._idle.get(timeout=0.5)
            except queue.Empty:
                continue

    def _execute(self, fn: Callable[..., Any], args: tuple[Any, ...], timeout_s: float,
                 on_progress: OnProgress | None = None) -> Any:
        try:
            worker = self._take_idle()
            with self._lock:
                self._running += 1
            try:
                reply = self._on_worker(worker, fn, args, timeout_s, on_progress)
            finally:
                with self._lock:
                    self._running -= 1
        finally:
            self._release()
        if reply[0] == "ok":
            return reply[1]
        raise JobFailedError(reply[1], reply[2])

    def _give_back(self, worker: _Worker | None) -> None:
        if worker is not None and not self._closed:
            self._idle.put(worker)

    def _on_worker(self, worker: _Worker, fn: Callable[..., Any], args: tuple[Any, ...],
                   timeout_s: float, on_progress: OnProgress | None = None
                   ) -> tuple[Any, ...]:
        """Run one job on ``worker``, which this call owns until it gives it (or its
        replacement) back to the idle queue."""
        try:
            if not worker.alive():  # died while idle
                worker = self._replace_or_raise(worker)
            try:
                worker.conn.send((fn, args))
            except (BrokenPipeError, EOFError, OSError):
                worker = self._replace_or_raise(worker)
                worker.conn.send((fn, args))
            reply = self._answer(worker, time.monotonic() + timeout_s, timeout_s, on_progress)
        except (WorkerTimeoutError, WorkerDiedError, PoolClosedError):
            raise
        except BaseException:
            # Anything else (an unpicklable job, a broken replacement): never leak a worker.
            self._give_back(self._replace(worker))
            raise
        self._give_back(worker)
        return reply

    def _answer(self, worker: _Worker, deadline: float, timeout_s: float,
                on_progress: OnProgress | None) -> tuple[Any, ...]:
        """The job's answer from ``worker`` by ``deadline`` (``time.monotonic()``), handing
        the progress reports that come first to ``on_progress``; the worker is replaced when
        it dies or misses the deadline."""
        pid = worker.pid
        while True:
            if not worker.conn.poll(max(deadline - time.monotonic(), 0.0)):
                self._give_back(self._replace(worker))
                raise WorkerTimeoutError(timeout_s, pid)
            try:
                reply = worker.conn.recv()
            except (EOFError, OSError):
                worker.process.join(2.0)
                exitcode = worker.process.exitcode
                self._give_back(self._replace(worker))
                raise WorkerDiedError(pid, exitcode) from None
            if reply[0] != "progress":
                return reply
            if on_progress is not None:
                try:
                    on_progress(reply[1])
                except Exception:  # a logging failure must not lose the answer
                    log.exception("event=progress_handler_failed pid=%s", pid)

    def _replace_or_raise(self, worker: _Worker) -> _Worker:
        new = self._replace(worker)
        if new is None:
            raise PoolClosedError("the solver pool was stopped")
        return new
