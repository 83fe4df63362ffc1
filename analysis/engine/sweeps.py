"""Parameter sweeps: a sweep is data, running it is a call that takes an executor.

Two kinds:

:class:`Sweep`
    independent points, the product of one or more parameter axes (a grid for
    two). Each point is one job on any ``concurrent.futures.Executor``: a
    process pool by default, or a Dask ``distributed`` client's
    ``get_executor()`` for a cluster. Results do not depend on the number of
    workers and come back in parameter order.
:class:`Continuation`
    branches that carry the state from point to point (the frequency response
    swept up and down). A branch is sequential by nature: each branch is one
    job, and the branches run in parallel.

Every finished point is written at once to a parts store
(``<workdir>/.parts/<name>-<hash>/``, one CSV per point, written atomically;
continuation steps also save the carried state). A run that is interrupted
(Ctrl-C) or killed resumes on the next call with the same sweep: finished
points are read back, not recomputed, and the final table is identical to an
uninterrupted run's. The store's name includes a hash of the sweep (model
code, parameters, values, protocol, task), of the package's version and of the
Python that computes a point (:func:`computing_source_hash`: the engine and the
task's own module, as the run loaded them), so a changed sweep never reuses
stale points, nor an edited estimator the points of the code before the edit;
a store left under another key is named in a warning. Independent points are stored by the main process as their
futures complete; continuation steps by the worker (resuming those needs the
workers to share the main process's filesystem, as a process pool does).

A point that fails (a diverging integration, a parameter out of range) is a
row with ``status = "failed"`` and the error message, and the sweep goes on.
"""

from __future__ import annotations

import concurrent.futures as cf
import functools
import hashlib
import itertools
import json
import logging
import os
import pickle
import shutil
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

import derivation

from .build import exclusive_lock
from .integrate import IntegrationError
from .model import Model, ParameterError
from .workers import WorkerLost, WorkerPool, is_broken_pool, process_pool

LOG = logging.getLogger("analysis.sweeps")

#: Errors that make a point fail (recorded as a row) rather than stop the sweep.
POINT_ERRORS = (IntegrationError, ParameterError, ValueError, ArithmeticError)

#: (model, params, protocol) -> rows: the task of one independent point.
#: (model, params, protocol) -> the point's rows: a DataFrame or a mapping of equal-length columns
PointTask = Callable[[Model, dict[str, float], Mapping[str, Any]], "pd.DataFrame | Mapping[str, Any]"]
#: (model, params, protocol, carried state or None) -> (rows, new carried state)
StepTask = Callable[[Model, dict[str, float], Mapping[str, Any], Any], tuple[pd.DataFrame, Any]]


def _fingerprint(task: Callable[..., Any], *parts: Any) -> str:
    """12 hex digits of the hash of ``parts``, the task's name and the code that computes it."""
    keyed = (derivation.__version__, computing_source_hash(task), _task_name(task), *parts)
    return hashlib.sha256(json.dumps(keyed, sort_keys=True, default=repr).encode()).hexdigest()[:12]


def computing_source_hash(task: Callable[..., Any]) -> str:
    """SHA-256 of the Python that computes a sweep's points: the engine's and the task's module.

    The files are those of ``analysis/engine`` and the task's own module, wherever it lives;
    the compiled C is keyed separately (:attr:`~analysis.engine.model.Model.code_hash`). They
    are read once per process, on first use, so that the key is the code this run computes
    with (its workers are forked from it): an edit during a run takes effect, and keys a new
    store, at the next run. Edits elsewhere (figures, options, the report) keep a store.

    Parameters
    ----------
    task
        The sweep's point or step task.

    Returns
    -------
    str
        64 hex digits.
    """
    return hashlib.sha256(f"{_engine_digest()}\0{_module_digest(task.__module__)}".encode()).hexdigest()


@functools.lru_cache(maxsize=1)
def _engine_digest() -> str:
    """SHA-256 over the engine package's Python files (names and contents), read once."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        if path.is_file() and not path.is_symlink():  # not an editor's lock file (a dangling link)
            digest.update(f"{path.relative_to(root).as_posix()}\0{_digest(path)}\0".encode())
    return digest.hexdigest()


@functools.cache
def _module_digest(module: str) -> str:
    """SHA-256 of a module's source file, read once ("" for a module without one)."""
    path = getattr(sys.modules.get(module), "__file__", None)
    return _digest(Path(path)) if path is not None and Path(path).is_file() else ""


def _digest(path: Path) -> str:
    """SHA-256 of one file's bytes ("" when it cannot be read)."""
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return ""


def _task_name(fn: Callable[..., Any]) -> str:
    return f"{fn.__module__}.{fn.__qualname__}"


@dataclass(frozen=True)
class Sweep:
    """Independent points: the product of ``axes`` (name -> values) over ``base`` parameters.

    Attributes
    ----------
    name : str
        The sweep's name (the parts store's and the progress bar's).
    model : Model
        The model.
    base : mapping of str to float
        The parameters that do not vary.
    axes : mapping of str to sequence of float
        Parameter name -> values; the points are their product, the last axis fastest.
    task : callable
        A :data:`PointTask`, importable by name (it runs in worker processes).
    protocol : mapping
        The task's settings, passed to it and hashed into the key.
    """

    name: str
    model: Model
    base: Mapping[str, float]
    axes: Mapping[str, Sequence[float]]
    task: PointTask
    protocol: Mapping[str, Any] = field(default_factory=dict)

    @property
    def points(self) -> list[dict[str, float]]:
        """The points in parameter order, each as name -> value."""
        names = list(self.axes)
        return [dict(zip(names, map(float, combo))) for combo in itertools.product(*self.axes.values())]

    def key(self) -> str:
        """A hash of everything that determines the results (model code, parameters, task, version, Python).

        Returns
        -------
        str
            12 hex digits; part of the parts store's name, so a changed sweep never resumes
            from stale points.
        """
        axes = {k: [float(v) for v in vs] for k, vs in self.axes.items()}
        return _fingerprint(self.task, self.name, self.model.code_hash, dict(self.base), axes, dict(self.protocol))


@dataclass(frozen=True)
class Continuation:
    """Branches (label -> values of ``param`` in visiting order) that carry the state along.

    Attributes
    ----------
    name : str
        The continuation's name.
    model : Model
        The model.
    base : mapping of str to float
        The parameters that do not vary.
    param : str
        The parameter that changes from step to step.
    branches : mapping of str to sequence of float
        Branch label -> values in visiting order (e.g. ``"up"`` and ``"down"``).
    step : callable
        A :data:`StepTask`, importable by name.
    protocol : mapping
        The step's settings.
    """

    name: str
    model: Model
    base: Mapping[str, float]
    param: str
    branches: Mapping[str, Sequence[float]]
    step: StepTask
    protocol: Mapping[str, Any] = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        """The number of steps over all branches."""
        return sum(len(v) for v in self.branches.values())

    def key(self) -> str:
        """A hash of everything that determines the results.

        Returns
        -------
        str
            12 hex digits.
        """
        branches = {k: [float(v) for v in vs] for k, vs in self.branches.items()}
        return _fingerprint(
            self.step, self.name, self.model.code_hash, dict(self.base), self.param, branches, dict(self.protocol)
        )


class CorruptPart(ValueError):
    """A part file that is truncated, empty or altered (its checksum does not match)."""


PART_MAGIC = b"halfcar-part-1\n"


def pack_part(payload: Any) -> bytes:
    """A part file's bytes: a header with the payload's length and SHA-256, then the pickle.

    Parameters
    ----------
    payload : object
        What the part holds (``{key: (frame, state)}``).

    Returns
    -------
    bytes
        The file's content.
    """
    body = pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL)
    return PART_MAGIC + f"{len(body)} {hashlib.sha256(body).hexdigest()}\n".encode() + body


def unpack_part(data: bytes, name: str = "part") -> Any:
    """The payload of a part file's bytes, or :class:`CorruptPart` saying what is wrong.

    Parameters
    ----------
    data : bytes
        The file's content.
    name : str, optional
        The file's name, for the message.

    Returns
    -------
    object
        The payload :func:`pack_part` packed.

    Raises
    ------
    CorruptPart
        When the file is empty, truncated, or its checksum does not match.
    """
    if not data.startswith(PART_MAGIC):
        raise CorruptPart(f"{name}: not a part file (empty or overwritten)")
    header, sep, body = data[len(PART_MAGIC) :].partition(b"\n")
    try:
        length_text, digest = header.decode().split()
        length = int(length_text)
    except (UnicodeDecodeError, ValueError):
        raise CorruptPart(f"{name}: damaged header") from None
    if not sep or len(body) != length:
        raise CorruptPart(f"{name}: truncated ({len(body)} of {length} bytes)")
    if hashlib.sha256(body).hexdigest() != digest:
        raise CorruptPart(f"{name}: checksum mismatch (the file was altered)")
    return pickle.loads(body)


class PartStore:
    """Finished points on disk: files of one or more points each, written atomically and checksummed.

    A part file holds ``{key: (frame, state)}`` for a batch of points (``state`` is what a
    continuation step carries to the next, else None). Every file carries its length and
    SHA-256; one that fails the check (truncated, empty, altered) is reported, moved aside
    as ``*.corrupt`` and its points count as not done, so they are computed again.

    Parameters
    ----------
    directory : pathlib.Path
        The store's directory (created when missing).
    log : callable, optional
        Called with a message for every damaged file found.
    """

    def __init__(self, directory: Path, log: Callable[[str], None] | None = None):
        self.directory = directory
        self.log = log or (lambda message: None)
        directory.mkdir(parents=True, exist_ok=True)
        self._points: dict[str, tuple[pd.DataFrame, Any]] | None = None

    def _load(self) -> dict[str, tuple[pd.DataFrame, Any]]:
        if self._points is None:
            self._points = {}
            for path in sorted(self.directory.glob("*.part")):
                try:
                    self._points.update(unpack_part(path.read_bytes(), path.name))
                except (CorruptPart, pickle.UnpicklingError, EOFError) as exc:
                    self.log(f"discarded a damaged part of the sweep, its points are computed again: {exc}")
                    os.replace(path, path.with_name(path.name + ".corrupt"))
        return self._points

    def done(self, key: str) -> bool:
        """Whether point ``key`` is stored.

        Parameters
        ----------
        key : str
            The point's key.

        Returns
        -------
        bool
            True when a valid part holds it.
        """
        return key in self._load()

    def keys(self) -> list[str]:
        """The keys of the stored points.

        Returns
        -------
        list of str
            Sorted.
        """
        return sorted(self._load())

    def count(self) -> int:
        """The number of points in the part files on disk now (read afresh: other processes write too).

        Returns
        -------
        int
            Points stored.
        """
        self._points = None
        return len(self._load())

    def write(self, points: Mapping[str, tuple[pd.DataFrame, Any]]) -> None:
        """Store finished points in one file (exactly: a resumed table is bit for bit the same).

        Parameters
        ----------
        points : mapping of str to (pandas.DataFrame, object)
            Key -> (the point's rows, the state it carries or None).
        """
        if not points:
            return
        first = min(points)
        path = self.directory / f"{first}.part"
        tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
        tmp.write_bytes(pack_part(dict(points)))
        os.replace(tmp, path)
        if self._points is not None:
            self._points.update(points)

    def read(self, key: str) -> pd.DataFrame:
        """The rows of a stored point.

        Parameters
        ----------
        key : str
            The point's key.

        Returns
        -------
        pandas.DataFrame
            As written.
        """
        return self._load()[key][0]

    def state(self, key: str) -> Any:
        """The carried state stored with a point.

        Parameters
        ----------
        key : str
            The point's key.

        Returns
        -------
        object or None
            What the step carried, or None.
        """
        return self._load()[key][1]

    def remove(self) -> None:
        """Delete the store's directory."""
        shutil.rmtree(self.directory, ignore_errors=True)


def failure_frame(columns: Mapping[str, Any], error: BaseException) -> pd.DataFrame:
    """The row that records a failed point.

    Parameters
    ----------
    columns : mapping
        The point's identifying columns (its parameter values).
    error : BaseException
        What went wrong.

    Returns
    -------
    pandas.DataFrame
        One row: the columns, ``status = "failed"`` and the error's type and message.
    """
    return pd.DataFrame([{**columns, "status": "failed", "message": f"{type(error).__name__}: {error}"}])


def _with_status(rows: pd.DataFrame | Mapping[str, Any], columns: Mapping[str, Any]) -> pd.DataFrame:
    """The point's identifying columns, then its rows (a frame or a mapping of columns), then status."""
    data: dict[str, Any] = (
        {str(name): rows[name] for name in rows} if isinstance(rows, Mapping) else {str(k): v for k, v in rows.items()}
    )
    n = len(next(iter(data.values()))) if data else 1
    full: dict[str, Any] = {name: np.full(n, value) for name, value in columns.items() if name not in data}
    full.update(data)
    full.setdefault("status", np.full(n, "ok", dtype=object))
    full.setdefault("message", np.full(n, "", dtype=object))
    return pd.DataFrame(full)


def run_point(
    task: PointTask, model: Model, params: dict[str, float], protocol: Mapping[str, Any], columns: dict[str, Any]
) -> pd.DataFrame:
    """One independent point, in a worker. Failures become a row.

    Parameters
    ----------
    task : callable
        The :data:`PointTask`.
    model : Model
        The model.
    params : dict of str to float
        The point's full parameters.
    protocol : mapping
        The task's settings.
    columns : dict
        The point's identifying columns, prepended to its rows.

    Returns
    -------
    pandas.DataFrame
        The task's rows with ``status`` and ``message``, or the failure row.
    """
    try:
        return _with_status(task(model, params, protocol), columns)
    except POINT_ERRORS as exc:
        return failure_frame(columns, exc)


def run_points(
    task: PointTask,
    model: Model,
    base: Mapping[str, float],
    points: Sequence[tuple[str, dict[str, float]]],
    protocol: Mapping[str, Any],
) -> dict[str, tuple[pd.DataFrame, None]]:
    """A batch of independent points, in one worker call: one pickling of the model and task.

    Parameters
    ----------
    task : callable
        The :data:`PointTask`.
    model : Model
        The model.
    base : mapping of str to float
        The parameters shared by the batch.
    points : sequence of (str, dict)
        Each point's key and its own parameter values (its identifying columns).
    protocol : mapping
        The task's settings.

    Returns
    -------
    dict of str to (pandas.DataFrame, None)
        Key -> the point's rows (or its failure row), ready for :meth:`PartStore.write`.
    """
    return {key: (run_point(task, model, {**base, **own}, protocol, own), None) for key, own in points}


def run_branch(
    step: StepTask,
    model: Model,
    base: dict[str, float],
    param: str,
    label: str,
    values: Sequence[float],
    protocol: Mapping[str, Any],
    directory: str,
) -> int:
    """One continuation branch, in a worker: every step is stored before the next starts.

    Parameters
    ----------
    step : callable
        The :data:`StepTask`.
    model : Model
        The model.
    base : dict of str to float
        The other parameters.
    param : str
        The parameter that changes.
    label : str
        The branch's label (its rows' ``sweep`` column).
    values : sequence of float
        The parameter's values in visiting order.
    protocol : mapping
        The step's settings.
    directory : str
        The parts store's directory (shared with the main process).

    Returns
    -------
    int
        The number of steps (finished before or now).
    """
    store = PartStore(Path(directory))
    carried = None
    for i, value in enumerate(values):
        key = f"{label}-{i:06d}"
        if store.done(key):
            carried = store.state(key)
            continue
        columns = {"sweep": label, param: float(value)}
        try:
            frame, carried = step(model, {**base, param: float(value)}, protocol, carried)
            frame = _with_status(frame, columns)
        except POINT_ERRORS as exc:
            frame, carried = failure_frame(columns, exc), None  # the next step starts afresh
        store.write({key: (frame, carried)})
    return len(values)


def default_executor(n_jobs: int) -> cf.Executor:
    """A process pool with no more workers than jobs or cores (:func:`analysis.engine.workers.process_pool`).

    Parameters
    ----------
    n_jobs : int
        The number of jobs to run.

    Returns
    -------
    WorkerPool
        The pool (the caller shuts it down).
    """
    return process_pool(None, n_jobs)


def _progress(total: int, desc: str, enabled: bool, initial: int = 0) -> Any:
    # ``initial``: the points restored from the parts store, so that the rate counts only the
    # points computed in this run.
    return tqdm(total=total, initial=initial, desc=desc, unit="pt", disable=None if enabled else True, leave=False)


def run(
    sweep: Sweep | Continuation,
    *,
    workdir: Path | str,
    executor: cf.Executor | None = None,
    progress: bool = True,
    keep_parts: bool = False,
) -> pd.DataFrame:
    """Run (or resume) ``sweep``; return its table in parameter order.

    Parameters
    ----------
    sweep
        The sweep (independent points) or continuation (branches carrying the state).
    workdir
        Directory whose ``.parts/`` keeps every finished point until the table is complete.
    executor
        Where the points run (default: a process pool over all cores, shut down at the end).
    progress
        Show a progress bar.
    keep_parts
        Keep the parts store after the table is assembled.

    Returns
    -------
    pandas.DataFrame
        One block of rows per point, in parameter order, with ``status`` and ``message``.
    """
    workdir = Path(workdir)
    with exclusive_lock(workdir / LOCK_NAME, what=f"the output directory {workdir}", log=LOG.warning):
        store = PartStore(parts_directory(sweep, workdir), log=LOG.warning)
        _warn_of_other_stores(sweep.name, store.directory)
        try:
            if isinstance(sweep, Sweep):
                frame, keys = _run_independent(sweep, store, executor, progress)
            else:
                frame, keys = _run_continuation(sweep, store, executor, progress)
        except BaseException as exc:
            if is_broken_pool(exc):
                raise WorkerLost(
                    f"{sweep.name}: a worker process died (killed by a signal, or by the out-of-memory killer); "
                    f"the {store.count()} finished points are kept in {store.directory} and the same command "
                    "resumes from them"
                ) from exc
            raise
        frame.attrs["sweep"] = summarize(sweep.name, [store.read(k) for k in keys])
        failed = frame.attrs["sweep"]
        if failed["failed"]:
            LOG.warning(
                f"{sweep.name}: {failed['failed']} of {failed['points']} points failed "
                f"(first: {failed['first_error']}); their rows say why"
            )
        if not keep_parts:
            store.remove()
    return frame


def _warn_of_other_stores(name: str, directory: Path) -> None:
    """Say where stores of a sweep of the same name lie under other keys (they are not resumed)."""
    others = sorted(d.name for d in directory.parent.glob(f"{name}-*") if d.is_dir() and d != directory)
    if others:
        LOG.warning(
            f"{name}: {len(others)} store(s) of a sweep of this name under another key (other code, parameters, "
            f"values or protocol) are not resumed: {', '.join(others)} in {directory.parent}; delete them to free "
            "the space"
        )


def parts_directory(sweep: Sweep | Continuation, workdir: Path | str) -> Path:
    """Where :func:`run` keeps ``sweep``'s finished points under ``workdir``.

    Parameters
    ----------
    sweep
        The sweep.
    workdir
        Its working directory.

    Returns
    -------
    pathlib.Path
        ``<workdir>/.parts/<name>-<key>``.
    """
    return Path(workdir) / ".parts" / f"{sweep.name}-{sweep.key()}"


#: The lock file of an output directory: one sweep (one ``halfcar`` command) writes into it at a time.
LOCK_NAME = ".halfcar.lock"


def summarize(name: str, frames: Sequence[pd.DataFrame]) -> dict[str, Any]:
    """How many of a sweep's points failed, from their rows.

    Parameters
    ----------
    name : str
        The sweep's name.
    frames : sequence of pandas.DataFrame
        Each point's rows (with ``status`` and ``message``).

    Returns
    -------
    dict
        ``name``, ``points``, ``failed`` and ``first_error`` (the first failed point's message).
    """
    failed = [f for f in frames if (f["status"] != "ok").any()]
    first = str(failed[0]["message"].iloc[0]) if failed else ""
    return {"name": name, "points": len(frames), "failed": len(failed), "first_error": first}


def with_columns(frame: pd.DataFrame, columns: Sequence[str]) -> pd.DataFrame:
    """``frame`` with ``columns`` first, missing ones added empty (NaN): a sweep whose every point failed.

    Parameters
    ----------
    frame : pandas.DataFrame
        A sweep's table.
    columns : sequence of str
        The columns its ok rows have, in order.

    Returns
    -------
    pandas.DataFrame
        Those columns, then the others (``status``, ``message``); ``attrs`` kept.
    """
    rest = [c for c in frame.columns if c not in columns]
    out = frame.reindex(columns=[*columns, *rest])
    out.attrs.update(frame.attrs)
    return out


#: Points per worker call: enough to amortise the call (the model and task are pickled once per
#: batch), few enough that an interrupted run loses little and the workers stay balanced.
MAX_BATCH = 32


def batch_size(n_todo: int, workers: int) -> int:
    """Points per worker call: about eight calls per worker, at most :data:`MAX_BATCH`.

    Parameters
    ----------
    n_todo : int
        Points still to compute.
    workers : int
        Worker processes.

    Returns
    -------
    int
        Points per batch, at least 1.
    """
    return max(1, min(MAX_BATCH, n_todo // (8 * max(1, workers))))


def _workers(executor: cf.Executor) -> int:
    return int(getattr(executor, "_max_workers", 0) or os.cpu_count() or 1)


def _close(pool: cf.Executor, *, own: bool, failed: bool) -> None:
    """Shut down a pool this module made (a caller's pool is the caller's): at once when the run failed."""
    if not own:
        return
    if failed and isinstance(pool, WorkerPool):
        pool.terminate()
    else:
        pool.shutdown(wait=not failed, cancel_futures=True)


def _run_independent(
    sweep: Sweep, store: PartStore, executor: cf.Executor | None, progress: bool
) -> tuple[pd.DataFrame, list[str]]:
    points = sweep.points
    base = sweep.model.params(sweep.base)
    keys = [f"{i:06d}" for i in range(len(points))]
    todo = [i for i, k in enumerate(keys) if not store.done(k)]
    if len(todo) < len(points):
        LOG.info(f"{sweep.name}: resumed: {len(points) - len(todo)} of {len(points)} points from {store.directory}")
    bar = _progress(len(points), sweep.name, progress, initial=len(points) - len(todo))
    if todo:
        pool = executor or default_executor(len(todo))
        size = batch_size(len(todo), _workers(pool))
        batches = [[(keys[i], points[i]) for i in todo[j : j + size]] for j in range(0, len(todo), size)]
        futures: list[cf.Future[dict[str, tuple[pd.DataFrame, None]]]] = []
        try:
            futures = [
                pool.submit(run_points, sweep.task, sweep.model, base, batch, sweep.protocol) for batch in batches
            ]
            for fut in cf.as_completed(futures):
                done = fut.result()
                store.write(done)
                bar.update(len(done))
        except BaseException:
            for fut in futures:
                fut.cancel()
            _close(pool, own=executor is None, failed=True)
            raise
        _close(pool, own=executor is None, failed=False)
    bar.close()
    return pd.concat([store.read(k) for k in keys], ignore_index=True), keys


def _run_continuation(
    sweep: Continuation, store: PartStore, executor: cf.Executor | None, progress: bool
) -> tuple[pd.DataFrame, list[str]]:
    base = sweep.model.params(sweep.base)
    if store.count():
        LOG.info(f"{sweep.name}: resumed: {store.count()} of {sweep.n_points} steps from {store.directory}")
    bar = _progress(sweep.n_points, sweep.name, progress, initial=store.count())
    pool = executor or default_executor(len(sweep.branches))
    futures = [
        pool.submit(
            run_branch,
            sweep.step,
            sweep.model,
            base,
            sweep.param,
            label,
            list(values),
            sweep.protocol,
            str(store.directory),
        )
        for label, values in sweep.branches.items()
    ]
    try:
        pending: set[cf.Future[int]] = set(futures)
        while pending:
            _, pending = cf.wait(pending, timeout=0.5)
            bar.n = store.count()
            bar.refresh()
        for fut in futures:
            fut.result()
    except BaseException:
        for fut in futures:
            fut.cancel()
        _close(pool, own=executor is None, failed=True)
        raise
    finally:
        bar.close()
    _close(pool, own=executor is None, failed=False)
    store.count()  # read afresh what the workers wrote
    keys = [f"{label}-{i:06d}" for label, values in sweep.branches.items() for i in range(len(values))]
    return pd.concat([store.read(k) for k in keys], ignore_index=True), keys


def linspace(start: float, stop: float, num: int) -> tuple[float, ...]:
    """``num`` equally spaced values including both ends, rounded to 12 significant digits.

    Parameters
    ----------
    start, stop : float
        The ends.
    num : int
        The number of values, at least 1.

    Returns
    -------
    tuple of float
        The values (rounded, so that ``0.1 * 3`` prints as ``0.3`` in tables and keys).
    """
    if int(num) != num or num < 1:
        raise ValueError(f"num={num!r}: must be a positive integer")
    if not (np.isfinite(start) and np.isfinite(stop)):
        raise ValueError(f"start={start!r}, stop={stop!r}: the ends of a sweep must be finite numbers")
    return tuple(float(f"{v:.12g}") for v in np.linspace(start, stop, int(num)))
