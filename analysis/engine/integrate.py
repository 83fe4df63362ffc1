"""Integration of a compiled model: trajectories and Poincare sections.

The loop runs in C (``csrc/integrate.c``); Python only allocates the output arrays (once,
in NumPy) and reads the counters. How to integrate is one :class:`~analysis.engine.solver.Solver`
value (method, tolerances, events), passed as ``solver=``.

A state that stops being finite, a step size that collapses and an exhausted step budget
raise :class:`IntegrationError` naming the time and the state; whatever was sampled before
the failure travels with the exception.
"""

from __future__ import annotations

import contextlib
import functools
import math
import numbers
import os
import signal
import threading
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from .display import summary_html
from .model import Model
from .solver import ADAPTIVE, METHODS, Solver
from .tables import COMMON, INTEGRATED, STROBE_INDEX, Column, annotate

#: Budget of attempted steps per forcing period before a run is declared stuck.
MAX_STEPS_PER_PERIOD = 200_000
STATUS = {
    1: "the state stopped being finite",
    2: "the step size collapsed (below 10 ulp of t)",
    3: "the step budget was exhausted",
    4: "an integrator argument was out of range",
    5: "a state component left the bound of the solver (state_bound): the motion diverges",
    6: "more attempted steps within one forcing period than the solver allows (max_steps_per_period): the motion has stopped being resolvable",
}
#: The C core's status of a run a signal ended (``HC_SIGNALLED``).
SIGNALLED = 7
#: Python signal handlers that raise, for which a run in the main thread ends at its next step
#: (:func:`signals_that_end_a_run`): Ctrl-C's default; a client adds its own (the command line's
#: SIGTERM handler). A run leaves any other handler to run when the call returns, as before.
RAISING_HANDLERS: set[Any] = {signal.default_int_handler}
#: The integrator's speed levers (fields of ``hc_run``), all on by default. The benchmark switches
#: each off in turn (:func:`levers`) to measure what it gains; nothing else should change them.
LEVERS: dict[str, float] = {"land_on_rejection": 1, "restart_after_cut": 1, "roots_to_resolution": 1}


@contextlib.contextmanager
def levers(**settings: float) -> Iterator[None]:
    """Within the block, run the integrator with some levers changed (e.g. ``land_on_rejection=0``).

    Parameters
    ----------
    **settings
        Lever name -> value (see :data:`LEVERS`).

    Yields
    ------
    None
        The levers are restored when the block ends.
    """
    unknown = set(settings) - set(LEVERS)
    if unknown:
        raise ValueError(f"unknown levers {sorted(unknown)}; the levers are {sorted(LEVERS)}")
    saved = dict(LEVERS)
    LEVERS.update(settings)
    try:
        yield
    finally:
        LEVERS.clear()
        LEVERS.update(saved)


#: The memory a run may take for its samples unless ``HALFCAR_MEMORY_BUDGET`` says otherwise: 1 GiB.
DEFAULT_MEMORY_BUDGET = 2**30
_UNITS = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


class OutputTooLargeError(ValueError):
    """The samples asked for would take more memory than the budget (:func:`memory_budget`)."""


def memory_budget() -> int:
    """Bytes one run may allocate for its samples (or a spectrum's QR history): ``HALFCAR_MEMORY_BUDGET``, else 1 GiB.

    The budget stops a mistyped parameter or interval (``f = 1e6`` with the default sampling
    of 64 points per period, a ``dt`` of a nanosecond) from allocating tens of gigabytes and
    swapping the machine to a halt: the run is refused before anything is allocated.

    Returns
    -------
    int
        The budget in bytes. ``HALFCAR_MEMORY_BUDGET`` takes bytes or a number with a binary
        suffix (``512M``, ``8G``, ``8GiB``).
    """
    text = os.environ.get("HALFCAR_MEMORY_BUDGET", "").strip().upper().removesuffix("IB").removesuffix("B")
    if not text:
        return DEFAULT_MEMORY_BUDGET
    unit = text[-1] if text[-1] in _UNITS else ""
    try:
        value = float(text[: len(text) - len(unit)]) * _UNITS[unit]
    except ValueError:
        raise ValueError(
            f"HALFCAR_MEMORY_BUDGET={os.environ['HALFCAR_MEMORY_BUDGET']!r}: give bytes or a number with K, M or G"
        ) from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"HALFCAR_MEMORY_BUDGET={os.environ['HALFCAR_MEMORY_BUDGET']!r}: must be positive")
    return int(value)


def memory_size(n_bytes: float) -> str:
    """A size for a message: in GiB from a quarter of one, in MiB below.

    Parameters
    ----------
    n_bytes : float
        The size in bytes.

    Returns
    -------
    str
        E.g. ``"1.5 GiB"`` or ``"12 MiB"``.
    """
    return f"{n_bytes / 2**30:.3g} GiB" if n_bytes >= 2**28 else f"{n_bytes / 2**20:.3g} MiB"


def check_samples(model: Model, n: int, dt: float, *, note: str = "", interval: bool = False) -> None:
    """Refuse ``n`` samples of the state (every ``dt`` s) when they would exceed :func:`memory_budget`.

    Parameters
    ----------
    model : Model
        The model (its number of states).
    n : int
        Samples asked for.
    dt : float
        Their interval [s].
    note : str, optional
        Appended to the message (e.g. where the interval came from).
    interval : bool, optional
        The caller chooses the interval (``sample_dt``, ``--dt``): the message says which one
        fits. Otherwise (strobe samples, one per forcing period) it asks for fewer samples.

    Raises
    ------
    OutputTooLargeError
        Saying how much memory they would take, the budget, and the sample interval that fits.
    """
    budget = memory_budget()
    size = float(n) * model.n_state * 8
    if size <= budget:
        return
    fits = max(2, budget // (model.n_state * 8))
    span = (n - 1) * dt
    remedy = (
        f"A sample interval (sample_dt, --dt) of at least {span / (fits - 1):.4g} s fits, or a shorter run"
        if interval
        else f"At most {fits:.4g} samples fit: a shorter run or fewer samples (--points, --periods)"
    )
    raise OutputTooLargeError(
        f"{model.name}: {n:.4g} samples of {model.n_state} states every {dt:.4g} s would take {memory_size(size)}, "
        f"above the memory budget of {memory_size(budget)} (HALFCAR_MEMORY_BUDGET; it keeps a mistyped parameter or "
        f"interval from exhausting the machine's memory). {remedy}; or raise HALFCAR_MEMORY_BUDGET{note}"
    )


#: The kinds of entries of a step log (``enum hc_step_kind`` of ``csrc/integrate.h``).
STEP_KINDS = ("accepted", "rejected", "overshot", "cut", "landed", "flipped")


class IntegrationError(RuntimeError):
    """An integration failed; ``t`` and ``state`` say where, ``partial`` keeps what was sampled.

    Parameters
    ----------
    message : str
        What failed, with the time and the state.
    t : float
        The time of the failure [s].
    state : dict of str to float
        The state there, by state name.
    status : int
        The C integrator's status code (a key of :data:`STATUS`).
    partial : object, optional
        What was sampled before the failure (a :class:`Trajectory` or :class:`Section`).
    """

    def __init__(self, message: str, *, t: float, state: dict[str, float], status: int, partial: Any = None):
        super().__init__(message)
        self.t = t
        self.state = state
        self.status = status
        self.partial = partial

    def __reduce__(self) -> tuple[Any, tuple[str]]:
        """Pickle with the keyword arguments (a worker process raises it into the main one)."""
        rebuild = functools.partial(
            IntegrationError, t=self.t, state=self.state, status=self.status, partial=self.partial
        )
        return rebuild, (str(self),)


class IntegrationInterrupted(KeyboardInterrupt):
    """A run ended by a signal whose handler (one of :data:`RAISING_HANDLERS`) did not raise.

    An interruption, not a failed integration: no sweep stores it as a failed point.

    Parameters
    ----------
    message : str
        The model and the time the run reached.
    """


@dataclass
class Grid:
    """Uniform time grid ``t0 + i dt``, ``i < n``.

    Attributes
    ----------
    t0 : float
        First time [s].
    dt : float
        Spacing [s].
    n : int
        Number of points.
    """

    t0: float
    dt: float
    n: int


@dataclass
class Tangent:
    """Tangent vectors carried through a run (in/out), with their QR bookkeeping.

    Attributes
    ----------
    phi : numpy.ndarray
        The tangent vectors as columns, shape ``(n_state, k)``, C order; updated in place.
    qr_t0 : float
        Time of the first re-orthonormalisation (modified Gram-Schmidt).
    qr_dt : float
        Interval between re-orthonormalisations (``inf``: never, e.g. for a monodromy matrix).
    log_r : numpy.ndarray
        Accumulated log of the diagonal of R, per vector.
    trace_integral : float
        Integral of trace J along the run (Liouville's check).
    history : numpy.ndarray
        Rows ``(t, log_r...)`` at each re-orthonormalisation, filled up to ``n_history``.
    n_history : int
        Rows of ``history`` in use.
    """

    phi: np.ndarray  # (n_state, k), C order
    qr_t0: float
    qr_dt: float
    log_r: np.ndarray = field(default_factory=lambda: np.zeros(0))
    trace_integral: float = 0.0
    history: np.ndarray = field(default_factory=lambda: np.zeros((0, 1)))
    n_history: int = 0

    @property
    def k(self) -> int:
        """The number of tangent vectors."""
        return int(self.phi.shape[1])


@dataclass
class Segment:
    """What one C call returns.

    Attributes
    ----------
    t : float
        The end time reached [s].
    y : numpy.ndarray
        The state there.
    h : float
        The last step size (to continue with).
    samples : numpy.ndarray
        The states on the sample grid, shape ``(grid.n, n_state)``.
    maxabs : numpy.ndarray
        ``max |y_i|`` over the max-grid, per state.
    n_accepted, n_rejected : int
        Accepted and rejected steps.
    n_tangent_rejected : int
        Of the rejected steps, those the tangent vectors' test rejected (``Solver.tangent_tol``).
    n_rhs : int
        Right-hand-side evaluations.
    n_events : int
        Switching-surface crossings located.
    n_jumps : int
        Saltation updates of the tangent vectors: crossings where the vector field jumps (a tyre
        damper's force at touch-down, in the contact models), with tangent vectors carried.
    steps : numpy.ndarray or None
        With ``step_log``: one row per attempted step, ``(t, h, kind, switch)`` (``kind`` indexes
        :data:`STEP_KINDS`, ``switch`` the crossed surface or -1); None otherwise.
    repeated : int
        With ``repeat``: the period m with which the samples repeated; the run then ended at
        the first accepted step end at or after that sample (``t`` at most ``t_end``). 0 otherwise.
    """

    t: float
    y: np.ndarray
    h: float
    samples: np.ndarray
    maxabs: np.ndarray
    n_accepted: int
    n_rejected: int
    n_rhs: int
    n_events: int
    n_jumps: int = 0
    n_tangent_rejected: int = 0
    #: with ``step_log``: one row per attempted step (t, h, kind index into STEP_KINDS, switch or -1)
    steps: np.ndarray | None = None
    #: with ``repeat``: the period with which the samples repeated (the run ended early), else 0
    repeated: int = 0


def run_segment(
    model: Model,
    w: np.ndarray,
    t0: float,
    y0: np.ndarray,
    t_end: float,
    solver: Solver,
    *,
    period: float,
    samples: Grid | None = None,
    maxgrid: Grid | None = None,
    tangent: Tangent | None = None,
    h: float = 0.0,
    step_log: int = 0,
    repeat: tuple[int, float] | None = None,
) -> Segment:
    """One call into the C integrator from ``(t0, y0)`` to ``t_end``.

    Parameters
    ----------
    model : Model
        The compiled model.
    w : numpy.ndarray
        Its work array (:meth:`Model.work <analysis.engine.model.Model.work>`).
    t0 : float
        Start time [s].
    y0 : numpy.ndarray
        Start state.
    t_end : float
        End time [s], greater than ``t0``.
    solver : Solver
        Integration settings.
    period : float
        The forcing period [s] (RK4's step is ``period / steps_per_period``; the step budget
        counts periods).
    samples : Grid, optional
        Sample the state on this grid (dense output).
    maxgrid : Grid, optional
        Take ``max |y_i|`` over this grid.
    tangent : Tangent, optional
        Tangent vectors to carry along (updated in place).
    h : float, optional
        Initial step size (0: chosen by the integrator).
    step_log : int, optional
        Record up to this many attempted steps (diagnostics; see :data:`STEP_KINDS`).
    repeat : (int, float), optional
        ``(max_period, tol)``: end at the first accepted step end from the sample at which the
        samples first repeat with a period m <= max_period: the last m equal the m before them
        to ``tol`` times each state's largest ``|value|`` over the last ``2 max_period + 1``
        samples, plus atol. Up to there the steps are those of a run without it.

    Returns
    -------
    Segment
        End state, samples, amplitudes and counters.

    Raises
    ------
    IntegrationError
        Naming the time and the state, with what was sampled before the failure.
    KeyboardInterrupt
        A signal ended the run (:func:`signals_that_end_a_run`; :class:`IntegrationInterrupted`).
    """
    _check_interval(t0, t_end)
    ffi, lib = model.ffi, model.lib
    y = np.array(model.state(y0, "y0"), dtype=np.float64)
    run = _new_run(ffi, solver, period, t_end - t0, h, repeat)
    keep: list[Any] = []  # buffers must outlive the call
    sample_array, maxabs = _attach_outputs(model, run, samples, maxgrid, keep)
    if tangent is not None:
        _attach_tangent(ffi, run, tangent, keep)
    log_array = _attach_step_log(ffi, run, step_log, keep)
    buf_y = ffi.from_buffer("double[]", y)
    status = lib.hc_integrate(run, ffi.from_buffer("double[]", w), float(t0), buf_y, float(t_end))
    if tangent is not None:
        tangent.trace_integral, tangent.n_history = run.trace_integral, run.n_history
    segment = _segment(run, y, sample_array, maxabs, log_array)  # a raising signal handler raises here
    _raise_on_failure(model, status, run, segment, solver, period)
    return segment


def _raise_on_failure(model: Model, status: int, run: Any, segment: Segment, solver: Solver, period: float) -> None:
    """Raise what a C run that ended with ``status`` means: nothing for 0, an interruption, or a failure."""
    if status == SIGNALLED:
        raise IntegrationInterrupted(f"{model.name}: stopped by a signal at t = {run.t:.9g} s")
    if status != 0:
        raise _failure(model, status, run, segment, solver, period)


def _check_interval(t0: float, t_end: float) -> None:
    """Refuse a run whose ends are not finite or whose end is not after its start."""
    if not (np.isfinite(t0) and np.isfinite(t_end)):
        raise ValueError(f"t0={t0!r} and t_end={t_end!r} must be finite")
    if not t_end > t0:
        raise ValueError(f"t_end={t_end!r} must be greater than t0={t0!r}")


def _attach_step_log(ffi: Any, run: Any, step_log: int, keep: list[Any]) -> np.ndarray | None:
    """The array the run logs up to ``step_log`` attempted steps into (None: no log)."""
    if step_log <= 0:
        return None
    log_array = np.zeros((int(step_log), 4), dtype=np.float64)
    keep.append(ffi.from_buffer("double[]", log_array))
    run.step_log, run.step_log_cap = keep[-1], int(step_log)
    return log_array


def _segment(
    run: Any, y: np.ndarray, sample_array: np.ndarray, maxabs: np.ndarray, log_array: np.ndarray | None
) -> Segment:
    """The :class:`Segment` of a finished run: its end, the filled part of its outputs, its counters."""
    return Segment(
        t=run.t,
        y=y,
        h=run.h,
        samples=sample_array[: run.n_samples],
        maxabs=maxabs,
        n_accepted=run.n_accepted,
        n_rejected=run.n_rejected,
        n_rhs=run.n_rhs,
        n_events=run.n_events,
        n_jumps=run.n_jumps,
        n_tangent_rejected=run.n_tangent_rejected,
        steps=log_array[: run.n_step_log] if log_array is not None else None,
        repeated=run.repeated,
    )


def _new_run(
    ffi: Any, solver: Solver, period: float, duration: float, h: float, repeat: tuple[int, float] | None = None
) -> Any:
    """The C run record with the solver's settings, the step budget of ``duration`` seconds and ``repeat``."""
    run = ffi.new("hc_run *")
    run.method = METHODS[solver.method]
    run.rtol, run.atol = solver.rtol, solver.atol
    run.events = int(solver.events and solver.method in ADAPTIVE)
    run.h_max = solver.max_step or 0.0
    run.h = period / solver.steps_per_period if solver.method == "rk4" else h
    run.max_steps = _step_budget(solver, period, duration)
    run.state_bound = solver.state_bound or 0.0
    run.period = period
    run.max_steps_per_period = solver.max_steps_per_period or 0
    run.subtract_singular = int(solver.singular)
    run.tangent_tol = solver.tangent_test
    run.stop_on_signal = signals_that_end_a_run()
    for name, value in LEVERS.items():
        setattr(run, name, value)
    if repeat is not None:
        run.repeat_max, run.repeat_tol = int(repeat[0]), float(repeat[1])
    return run


def signals_that_end_a_run() -> int:
    """The C core's signal watch for a run starting now (``hc_run.stop_on_signal``).

    Bit 0 for SIGINT and bit 1 for SIGTERM, each when the run is in the main thread (the only one
    Python runs its handlers in) and the signal's handler is one of :data:`RAISING_HANDLERS`: the
    run then ends at its next step and the handler's exception propagates from the call.

    Returns
    -------
    int
        The bits.
    """
    if threading.current_thread() is not threading.main_thread():
        return 0
    watched = ((1, signal.SIGINT), (2, signal.SIGTERM))
    return sum(bit for bit, sig in watched if signal.getsignal(sig) in RAISING_HANDLERS)


def _step_budget(solver: Solver, period: float, duration: float) -> int:
    """``solver.max_steps``, or ``MAX_STEPS_PER_PERIOD`` per forcing period (at least one period) plus 1000."""
    if solver.max_steps is not None:
        return solver.max_steps
    return int(MAX_STEPS_PER_PERIOD * max(1.0, duration / period)) + 1000


def _attach_outputs(
    model: Model, run: Any, samples: Grid | None, maxgrid: Grid | None, keep: list[Any]
) -> tuple[np.ndarray, np.ndarray]:
    """The sample and ``max |y_i|`` arrays, wired into ``run`` (their buffers appended to ``keep``)."""
    ffi = model.ffi
    if samples is not None and samples.n > 0:
        check_samples(model, samples.n, samples.dt)  # the memory budget, before allocating
    sample_array = np.zeros((samples.n if samples else 0, model.n_state), dtype=np.float64)
    if samples is not None and samples.n > 0:
        if not samples.dt > 0:
            raise ValueError(f"sample interval must be > 0, got {samples.dt!r}")
        run.sample_t0, run.sample_dt, run.sample_n = samples.t0, samples.dt, samples.n
        keep.append(ffi.from_buffer("double[]", sample_array))
        run.samples = keep[-1]
    maxabs = np.zeros(model.n_state, dtype=np.float64)
    keep.append(ffi.from_buffer("double[]", maxabs))
    run.maxabs = keep[-1]
    if maxgrid is not None and maxgrid.n > 0:
        run.max_t0, run.max_dt, run.max_n = maxgrid.t0, maxgrid.dt, maxgrid.n
    return sample_array, maxabs


def _attach_tangent(ffi: Any, run: Any, tangent: Tangent, keep: list[Any]) -> None:
    """Wire the tangent vectors, their log R and history into ``run`` (buffers appended to ``keep``)."""
    tangent.phi = np.ascontiguousarray(tangent.phi, dtype=np.float64)
    if tangent.log_r.shape != (tangent.k,):
        tangent.log_r = np.zeros(tangent.k)
    for array in (tangent.phi, tangent.log_r, tangent.history):
        keep.append(ffi.from_buffer("double[]", array))
    run.k = tangent.k
    run.phi, run.log_r, run.history = keep[-3], keep[-2], keep[-1]
    run.qr_t0, run.qr_dt = tangent.qr_t0, tangent.qr_dt
    run.trace_integral = tangent.trace_integral
    run.history_cap = tangent.history.shape[0]
    run.n_history = tangent.n_history


def _failure(model: Model, status: int, run: Any, segment: Segment, solver: Solver, period: float) -> IntegrationError:
    """The error of a C run that stopped with ``status``: the time, the reason and the last state."""
    state = dict(zip(model.state_names, segment.y.tolist()))
    shown = ", ".join(f"{k}={v:.6g}" for k, v in state.items())
    detail = STATUS.get(status, f"status {status}")
    if status == 3:
        detail += f" ({run.max_steps} steps)"
    elif status == 5:
        detail += (
            f" (|y| > {solver.state_bound:g} in the state's own unit; a model whose motion is really that large "
            "needs a larger Solver(state_bound=...))"
        )
    elif status == 6:
        detail += f" ({solver.max_steps_per_period} steps in one period of {period:.6g} s)"
    return IntegrationError(
        f"{model.name}: integration failed at t = {run.t:.9g} s: {detail}; last state {shown}",
        t=run.t,
        state=state,
        status=status,
        partial=segment,
    )


@dataclass
class Trajectory:
    """Uniform samples of one run.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times [s], shape ``(n,)``.
    y : numpy.ndarray
        States at those times, shape ``(n, n_state)``.
    t_end, y_end
        The time reached and the state there (also when it is not on the sample grid).
    stats : dict
        Step counts and the solver settings.
    state_descriptions : tuple of str
        What each state is (for the columns of :meth:`to_frame`).
    """

    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    t: np.ndarray
    y: np.ndarray
    t_end: float
    y_end: np.ndarray
    stats: dict[str, Any]
    state_descriptions: tuple[str, ...] = ()

    def to_frame(self) -> pd.DataFrame:
        """Tidy table: a column ``t`` and one column per state; units in ``frame.attrs["units"]``.

        Returns
        -------
        pandas.DataFrame
            One row per sample.
        """
        frame = pd.DataFrame(self.y, columns=list(self.state_names))
        frame.insert(0, "t", self.t)
        return annotate(frame, {"t": COMMON["t"], **_state_columns(self)})

    def __repr__(self) -> str:
        return (
            f"<Trajectory {len(self.t)} samples of {len(self.state_names)} states, t = {self.t[0]:.6g} ... {self.t[-1]:.6g} s>"
            if len(self.t)
            else "<Trajectory (no samples)>"
        )

    def _repr_html_(self) -> str:
        span = f"{self.t[0]:.6g} ... {self.t[-1]:.6g} s" if len(self.t) else "no samples"
        states = ", ".join(f"{n} [{u}]" for n, u in zip(self.state_names, self.state_units))
        steps = f"{self.stats.get('n_accepted', '?')} accepted, {self.stats.get('n_rejected', '?')} rejected"
        return summary_html(
            "Trajectory",
            [
                ("samples", len(self.t)),
                ("t", span),
                ("states", states),
                ("reached", f"t = {self.t_end:.6g} s"),
                ("steps", steps),
            ],
        )


@dataclass
class Section:
    """Stroboscopic (Poincare) samples ``y(t0 + k T)``.

    Attributes
    ----------
    index : numpy.ndarray
        The strobe indices ``k`` (integers), shape ``(n,)``.
    t : numpy.ndarray
        The strobe times ``t0 + k T`` [s].
    y : numpy.ndarray
        The states there, shape ``(n, n_state)``.
    period : float
        The forcing period ``T`` [s].
    state_descriptions : tuple of str
        What each state is (for the columns of :meth:`to_frame`).
    """

    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    index: np.ndarray
    t: np.ndarray
    y: np.ndarray
    period: float
    state_descriptions: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.index)

    def to_frame(self) -> pd.DataFrame:
        """Tidy table: the strobe index, its time and one column per state; units in ``attrs``.

        Returns
        -------
        pandas.DataFrame
            One row per strobe point; columns ``strobe_index`` (k), ``t`` and the states.
        """
        frame = pd.DataFrame(self.y, columns=list(self.state_names))
        frame.insert(0, "t", self.t)
        frame.insert(0, STROBE_INDEX, self.index)
        return annotate(frame, {STROBE_INDEX: COMMON[STROBE_INDEX], "t": COMMON["t"], **_state_columns(self)})

    def __repr__(self) -> str:
        if not len(self):
            return "<Section (no points)>"
        return f"<Section {len(self)} strobe points k = {self.index[0]} ... {self.index[-1]}, T = {self.period:.6g} s>"

    def _repr_html_(self) -> str:
        span = f"{self.index[0]} ... {self.index[-1]}" if len(self) else "no points"
        states = ", ".join(f"{n} [{u}]" for n, u in zip(self.state_names, self.state_units))
        return summary_html(
            "Section (Poincare, t = t0 + k T)",
            [("strobe points", len(self)), ("k", span), ("T", f"{self.period:.6g} s"), ("states", states)],
        )


def _state_columns(result: Trajectory | Section) -> dict[str, Column]:
    texts = result.state_descriptions or result.state_names
    return {
        name: Column(unit, f"state: {text}", INTEGRATED)
        for name, unit, text in zip(result.state_names, result.state_units, texts)
    }


def initial_state(model: Model, y0: Any) -> np.ndarray:
    """``y0`` validated, or the zero state (the static equilibrium) when None.

    Parameters
    ----------
    model : Model
        The model.
    y0 : array_like, mapping or None
        An initial state (sequence in state order, or mapping by state name), or None.

    Returns
    -------
    numpy.ndarray
        The state, shape ``(n_state,)``.
    """
    return np.zeros(model.n_state) if y0 is None else model.state(y0, "y0")


def random_direction(n: int, seed: int) -> np.ndarray:
    """A unit vector of ``n`` components, normally distributed from a generator seeded with ``seed``.

    Parameters
    ----------
    n : int
        Its components.
    seed : int
        The generator's seed: the same seed, the same vector.

    Returns
    -------
    numpy.ndarray
        The vector, shape ``(n,)``, of Euclidean norm 1.
    """
    direction = np.random.default_rng(seed).normal(size=n)
    return direction / np.linalg.norm(direction)


def nudged_start(model: Model, size: float) -> np.ndarray:
    """Rest displaced by ``size`` along one fixed direction: a second start for the same point.

    The direction is :func:`random_direction` with seed 0, so every point of a sweep, and every
    run of it, gets the same one; its components are in the states' own units (metres beside
    metres per second), as the zero state's are.

    Parameters
    ----------
    model : Model
        The model.
    size : float
        The displacement's Euclidean norm (> 0 and finite).

    Returns
    -------
    numpy.ndarray
        The state, shape ``(n_state,)``.

    Raises
    ------
    ValueError
        Naming ``size`` when it is not a positive finite number.
    """
    if isinstance(size, bool) or not (isinstance(size, numbers.Real) and math.isfinite(size) and size > 0):
        raise ValueError(f"size={size!r} must be a positive finite displacement of the start")
    return float(size) * random_direction(model.n_state, 0)


def simulate(
    model: Model,
    params: Mapping[str, float] | None,
    t_end: float,
    *,
    y0: Any = None,
    t0: float = 0.0,
    sample_dt: float | None = None,
    solver: Solver | None = None,
) -> Trajectory:
    """Integrate from ``t0`` to ``t_end`` and sample on a uniform grid.

    Parameters
    ----------
    model
        The compiled model.
    params
        Parameters (None: the defaults).
    t_end
        End time [s], greater than ``t0``.
    y0
        Initial state (None: zero, the static equilibrium).
    t0
        Start time [s].
    sample_dt
        Sampling interval [s] (default: 64 samples per forcing period). Samples lie on
        ``t0 + i sample_dt`` up to ``t_end``; more than :func:`memory_budget` allows are
        refused before anything is allocated (:class:`OutputTooLargeError`).
    solver
        How to integrate (default :data:`analysis.engine.solver.DEFAULT`).

    Returns
    -------
    Trajectory
        The samples, the final state (always, in ``y_end``) and the step counts.
    """
    solver = Solver.of(solver)
    p = model.params(params)
    w = model.work(p)
    period = model.forcing_period(p)
    dt = period / 64 if sample_dt is None else float(sample_dt)
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"sample_dt={sample_dt!r}: must be finite and > 0")
    _check_interval(t0, t_end)
    n = int(np.floor((t_end - t0) / dt * (1 + 1e-12))) + 1
    default = f" (the default sample_dt is T/64 = {dt:.4g} s at T = {period:.4g} s)" if sample_dt is None else ""
    check_samples(model, n, dt, note=default, interval=True)
    seg = run_segment(model, w, t0, initial_state(model, y0), t_end, solver, period=period, samples=Grid(t0, dt, n))
    return Trajectory(
        model.state_names,
        model.state_units,
        t0 + dt * np.arange(len(seg.samples)),
        seg.samples,
        seg.t,
        seg.y,
        {"n_accepted": seg.n_accepted, "n_rejected": seg.n_rejected, "n_rhs": seg.n_rhs, **solver.as_dict()},
        model.state_descriptions,
    )


def poincare(
    model: Model,
    params: Mapping[str, float] | None,
    n_periods: int,
    keep: int,
    *,
    y0: Any = None,
    t0: float = 0.0,
    solver: Solver | None = None,
) -> Section:
    """The last ``keep`` stroboscopic states ``y(t0 + k T)``, ``k = n_periods - keep + 1 .. n_periods``.

    Parameters
    ----------
    model
        The compiled model.
    params
        Parameters (None: the defaults).
    n_periods
        Forcing periods to integrate.
    keep
        How many of the last strobe states to return (1 ... ``n_periods``).
    y0
        Initial state (None: zero).
    t0
        Start time [s].
    solver
        How to integrate (default :data:`analysis.engine.solver.DEFAULT`).

    Returns
    -------
    Section
        Strobe indices, times and states. The paper's Figs. 4-5 use ``n_periods=1440``
        (0 ... 400 s at 3.6 Hz), ``keep=250`` and zero initial conditions.
    """
    solver = Solver.of(solver)
    n_periods, keep = check_periods(n_periods, keep)
    p = model.params(params)
    w = model.work(p)
    period = model.forcing_period(p)
    first = n_periods - keep + 1
    grid = Grid(t0 + first * period, period, keep)
    seg = run_segment(
        model, w, t0, initial_state(model, y0), t0 + n_periods * period, solver, period=period, samples=grid
    )
    if len(seg.samples) != keep:  # pragma: no cover - guarded by the C grid logic
        raise RuntimeError(f"expected {keep} strobe samples, got {len(seg.samples)}")
    index = np.arange(first, n_periods + 1)
    return Section(
        model.state_names, model.state_units, index, t0 + index * period, seg.samples, period, model.state_descriptions
    )


def check_periods(n_periods: int, keep: int) -> tuple[int, int]:
    """``(n_periods, keep)`` as integers, after refusing a section protocol that cannot be run.

    Parameters
    ----------
    n_periods
        Forcing periods to integrate (a positive integer).
    keep
        Strobe states kept of the last periods (an integer in ``1 .. n_periods``).

    Returns
    -------
    tuple of int
        ``n_periods`` and ``keep``.

    Raises
    ------
    ValueError
        Naming the value out of range and what is allowed.
    """
    if int(n_periods) != n_periods or n_periods < 1:
        raise ValueError(f"n_periods={n_periods!r}: must be a positive integer")
    if int(keep) != keep or not 1 <= keep <= n_periods:
        raise ValueError(f"keep={keep!r}: must be an integer in 1..n_periods ({n_periods})")
    return int(n_periods), int(keep)
