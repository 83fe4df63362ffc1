"""Worker processes: the one factory of process pools, whose workers never outlive the run.

Every process pool of the package comes from :func:`process_pool` (the sweeps' default, the
``halfcar`` command's ``--workers``, the paper's reproduction, the time-series diagnostics).
Its workers

- die with the main process, also when it is killed with SIGKILL: on Linux the kernel sends
  them SIGKILL when their parent dies (``prctl(PR_SET_PDEATHSIG)``, set in the initializer);
  elsewhere, and as a second line where the parent is a fork server, a daemon thread in each
  worker polls the main process every :data:`WATCH_INTERVAL` seconds and exits when it is gone;
- ignore SIGINT: Ctrl-C reaches the whole process group, and the main process alone decides
  what to keep (the finished points) and then ends the workers (:meth:`WorkerPool.terminate`),
  instead of every worker printing a ``KeyboardInterrupt`` traceback;
- are ended at once when the ``with`` block of the pool is left by an exception (an interrupt,
  SIGTERM, an error): a plain pool would wait for every running task to finish first.

A worker that dies during a sweep (killed, out of memory) breaks the pool:
:class:`WorkerLost` says so, and that the finished points are kept and the same command resumes.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import ctypes.util
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

#: Seconds between two looks of a worker's watcher thread at the main process.
WATCH_INTERVAL = 0.5
#: ``prctl`` option: the signal a process receives when its parent dies (``<linux/prctl.h>``).
PR_SET_PDEATHSIG = 1


class WorkerLost(RuntimeError):
    """A worker process died during a sweep (killed by a signal or by the out-of-memory killer)."""


def _set_parent_death_signal() -> bool:
    """Ask the kernel to SIGKILL this process when its parent dies (Linux); True if it took."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return int(libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - a foreign process took the pid
        return False
    return True


def _watch(main_pid: int, parent_pid: int) -> None:
    while True:
        time.sleep(WATCH_INTERVAL)
        if os.getppid() != parent_pid or not _alive(main_pid):
            os._exit(1)


def worker_init(main_pid: int) -> None:
    """Initializer of every pool worker: die with the main process, leave Ctrl-C to it.

    Parameters
    ----------
    main_pid : int
        The process that created the pool.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()
    if parent == main_pid:
        _set_parent_death_signal()
    if not _alive(main_pid) or os.getppid() != parent:  # the parent died before prctl took
        os._exit(1)
    threading.Thread(target=_watch, args=(main_pid, parent), name="halfcar-parent-watch", daemon=True).start()


def _start_method() -> Any:
    """Fork on Linux (the default there up to Python 3.13; from 3.14 it is forkserver): the workers
    start from the main process's state, the models it loaded and the settings it was given, as
    the jobs beside the sweeps and the tests that shrink the paper's protocols expect. Elsewhere
    the platform's default (spawn on macOS, where fork is unsafe)."""
    return multiprocessing.get_context("fork") if sys.platform.startswith("linux") else None


class WorkerPool(cf.ProcessPoolExecutor):
    """A process pool whose workers die with the main process and end when its block fails.

    Parameters
    ----------
    max_workers : int
        The number of worker processes.
    """

    def __init__(self, max_workers: int):
        super().__init__(
            max_workers=max_workers, mp_context=_start_method(), initializer=worker_init, initargs=(os.getpid(),)
        )
        self.workers = max_workers

    def terminate(self) -> None:
        """End the workers now (SIGKILL) and drop the queued tasks; running tasks are lost."""
        processes = list((getattr(self, "_processes", None) or {}).values())
        self.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            if process.is_alive():
                process.kill()
        for process in processes:
            process.join(timeout=5)

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is not None:
            self.terminate()
        else:
            self.shutdown(wait=True)


def check_workers(workers: int | None) -> int | None:
    """``workers`` validated: a positive integer, or None for all cores.

    Parameters
    ----------
    workers : int or None
        The requested number of worker processes.

    Returns
    -------
    int or None
        ``workers``.

    Raises
    ------
    ValueError
        For zero, a negative number or a non-integer.
    """
    if workers is None:
        return None
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ValueError(f"workers={workers!r}: the number of worker processes must be a positive integer")
    return int(workers)


def process_pool(workers: int | None = None, n_jobs: int | None = None) -> WorkerPool:
    """The process pool of every sweep: ``workers`` processes (default: all cores), no more than jobs.

    Parameters
    ----------
    workers : int, optional
        Worker processes (None: one per core).
    n_jobs : int, optional
        The number of jobs it will run, when known: no more workers are started.

    Returns
    -------
    WorkerPool
        The pool (use it as a context manager, or shut it down).
    """
    n = check_workers(workers) or os.cpu_count() or 1
    if n_jobs is not None:
        n = max(1, min(n, int(n_jobs)))
    return WorkerPool(n)


def is_broken_pool(exc: BaseException) -> bool:
    """Whether ``exc`` says that a worker process died (a broken process pool).

    Parameters
    ----------
    exc : BaseException
        An exception raised by a future or an executor.

    Returns
    -------
    bool
        True for :class:`concurrent.futures.process.BrokenProcessPool`.
    """
    return isinstance(exc, cf.process.BrokenProcessPool)


def run_beside(executor: cf.Executor | None, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> cf.Future:
    """``fn(*args, **kwargs)`` as a job of ``executor``, beside whatever else it runs (None: now, here).

    Parameters
    ----------
    executor : concurrent.futures.Executor or None
        Where the job runs: a process pool needs ``fn`` and its arguments picklable.
    fn : callable
        The job.
    *args, **kwargs
        Its arguments.

    Returns
    -------
    concurrent.futures.Future
        Its result (already set when ``executor`` is None).
    """
    if executor is not None:
        return executor.submit(_job, fn, args, kwargs)
    done: cf.Future = cf.Future()
    try:
        done.set_result(fn(*args, **kwargs))
    except Exception as exc:  # the caller's gather raises it, as a pool's future would
        done.set_exception(exc)
    return done


def _job(fn: Callable[..., Any], args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
    """Run a job in a worker; an exception that cannot be pickled back comes back as a RuntimeError
    with its type and message (else unpickling it would break the pool and every other job)."""
    try:
        return fn(*args, **kwargs)
    except Exception as exc:
        if _picklable(exc):
            raise
        message = f"{type(exc).__name__}: {exc}"
    raise RuntimeError(message)  # outside the handler: no context to pickle (tblib, with Dask, would)


def _picklable(exc: BaseException) -> bool:
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:
        return False
    return True


def gather(futures: Sequence[cf.Future]) -> list[Any]:
    """The results of ``futures`` in order, once every one has finished (a failed one raises then).

    Waiting for all before raising keeps what the others write: no job is abandoned half-way
    because an earlier one failed (within these futures: when the caller's pool is shut down
    on an error elsewhere, its unfinished jobs end with it). A worker that died is a
    :class:`WorkerLost`.

    Parameters
    ----------
    futures : sequence of concurrent.futures.Future
        The jobs.

    Returns
    -------
    list
        Their results, in the order of ``futures``.
    """
    cf.wait(futures)
    try:
        return [f.result() for f in futures]
    except cf.process.BrokenProcessPool as exc:
        raise WorkerLost(
            "a worker process died while running a study (killed by a signal, or by the out-of-memory killer); "
            "the studies that finished have written their files; the same command runs it again, its sweeps resuming "
            "from their stored points"
        ) from exc
