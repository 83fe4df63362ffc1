"""Integration of a compiled model: trajectories and Poincare sections.

The loop runs in C (``csrc/integrate.c``); Python only allocates the output
arrays (once, in NumPy) and reads the counters. Two methods:

``"dop853"`` (default)
    Dormand-Prince 8(5,3) with step-size control on the state components and
    its 7th-order dense output, so samples at exact times (strobe times
    ``t0 + k T``, a uniform grid) cost no step-size cuts.
``"rk4"``
    classical fixed-step Runge-Kutta, the paper's method, with
    ``steps_per_period`` steps per forcing period; samples between steps come
    from cubic Hermite interpolation.

Defaults: ``rtol = 1e-8``, ``atol = 1e-10`` with the switching surfaces
located (``events=True``). ``halfcar convergence`` (README) shows why: there the
trajectory error at t = 10 s is 1e-7, a periodic Poincare section agrees with a
rtol = 1e-13 reference to 2e-9, and the chaotic section's distribution and the
largest Lyapunov exponent are at their statistical noise floor at every setting
from rtol = 1e-6 on.

A state that stops being finite, a step size that collapses and an exhausted
step budget raise :class:`IntegrationError` naming the time and the state;
whatever was sampled before the failure travels with the exception.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from .model import Model

DEFAULT_RTOL = 1e-8
DEFAULT_ATOL = 1e-10
DEFAULT_STEPS_PER_PERIOD = 200
#: Budget of attempted steps per forcing period before a run is declared stuck.
MAX_STEPS_PER_PERIOD = 200_000
METHODS = {"dop853": 0, "rk4": 1}
STATUS = {
    1: "the state stopped being finite",
    2: "the step size collapsed (below 10 ulp of t)",
    3: "the step budget was exhausted",
    4: "an integrator argument was out of range",
}


class IntegrationError(RuntimeError):
    """An integration failed; ``t`` and ``state`` say where, ``partial`` keeps what was sampled."""

    def __init__(self, message: str, *, t: float, state: dict[str, float], status: int, partial: Any = None):
        super().__init__(message)
        self.t = t
        self.state = state
        self.status = status
        self.partial = partial


@dataclass(frozen=True)
class Solver:
    """How to integrate: method and accuracy."""

    method: str = "dop853"
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD
    max_steps: int | None = None
    #: DOP853: locate the switching surfaces (damper branches, spring D = 0) and end steps on them.
    events: bool = True
    #: DOP853: largest step (None: no limit).
    max_step: float | None = None

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method={self.method!r}: use one of {', '.join(METHODS)}")
        if not (np.isfinite(self.rtol) and 1e-15 <= self.rtol < 1.0):
            raise ValueError(f"rtol={self.rtol!r}: must be in [1e-15, 1)")
        if not (np.isfinite(self.atol) and self.atol >= 0.0):
            raise ValueError(f"atol={self.atol!r}: must be finite and >= 0")
        if int(self.steps_per_period) != self.steps_per_period or self.steps_per_period < 1:
            raise ValueError(f"steps_per_period={self.steps_per_period!r}: must be a positive integer")
        if self.max_steps is not None and self.max_steps < 1:
            raise ValueError(f"max_steps={self.max_steps!r}: must be a positive integer or None")
        if self.max_step is not None and not (np.isfinite(self.max_step) and self.max_step > 0):
            raise ValueError(f"max_step={self.max_step!r}: must be finite and > 0, or None")

    def as_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "rtol": self.rtol,
            "atol": self.atol,
            "steps_per_period": self.steps_per_period,
            "max_steps": self.max_steps,
            "events": self.events,
            "max_step": self.max_step,
        }


@dataclass
class Grid:
    """Uniform time grid ``t0 + i dt``, ``i < n``."""

    t0: float
    dt: float
    n: int

    @property
    def times(self) -> np.ndarray:
        return self.t0 + self.dt * np.arange(self.n)


@dataclass
class Tangent:
    """Tangent vectors carried through a run (in/out), with their QR bookkeeping."""

    phi: np.ndarray  # (n_state, k), C order
    qr_t0: float
    qr_dt: float
    log_r: np.ndarray = field(default_factory=lambda: np.zeros(0))
    trace_integral: float = 0.0
    history: np.ndarray = field(default_factory=lambda: np.zeros((0, 1)))
    n_history: int = 0

    @property
    def k(self) -> int:
        return int(self.phi.shape[1])


@dataclass
class Segment:
    """What one C call returns."""

    t: float
    y: np.ndarray
    h: float
    samples: np.ndarray
    maxabs: np.ndarray
    n_accepted: int
    n_rejected: int
    n_rhs: int
    n_events: int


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
) -> Segment:
    """One call into the C integrator from ``(t0, y0)`` to ``t_end``."""
    if not (np.isfinite(t0) and np.isfinite(t_end)):
        raise ValueError(f"t0={t0!r} and t_end={t_end!r} must be finite")
    if not t_end > t0:
        raise ValueError(f"t_end={t_end!r} must be greater than t0={t0!r}")
    ffi, lib = model.ffi, model.lib
    n = model.n_state
    y = np.array(model.state(y0, "y0"), dtype=np.float64)
    run = ffi.new("hc_run *")
    run.method = METHODS[solver.method]
    run.rtol, run.atol = solver.rtol, solver.atol
    run.events = int(solver.events and solver.method == "dop853")
    run.h_max = solver.max_step or 0.0
    run.h = period / solver.steps_per_period if solver.method == "rk4" else h
    n_periods = max(1.0, (t_end - t0) / period)
    budget = solver.max_steps if solver.max_steps is not None else int(MAX_STEPS_PER_PERIOD * n_periods) + 1000
    run.max_steps = budget
    keep = []  # buffers must outlive the call
    sample_array = np.zeros((samples.n if samples else 0, n), dtype=np.float64)
    if samples is not None and samples.n > 0:
        if not samples.dt > 0:
            raise ValueError(f"sample interval must be > 0, got {samples.dt!r}")
        run.sample_t0, run.sample_dt, run.sample_n = samples.t0, samples.dt, samples.n
        buf = ffi.from_buffer("double[]", sample_array)
        keep.append(buf)
        run.samples = buf
    maxabs = np.zeros(n, dtype=np.float64)
    buf_max = ffi.from_buffer("double[]", maxabs)
    run.maxabs = buf_max
    if maxgrid is not None and maxgrid.n > 0:
        run.max_t0, run.max_dt, run.max_n = maxgrid.t0, maxgrid.dt, maxgrid.n
    if tangent is not None:
        phi = np.ascontiguousarray(tangent.phi, dtype=np.float64)
        tangent.phi = phi
        if tangent.log_r.shape != (tangent.k,):
            tangent.log_r = np.zeros(tangent.k)
        for array in (phi, tangent.log_r, tangent.history):
            keep.append(ffi.from_buffer("double[]", array))
        run.k = tangent.k
        run.phi, run.log_r, run.history = keep[-3], keep[-2], keep[-1]
        run.qr_t0, run.qr_dt = tangent.qr_t0, tangent.qr_dt
        run.trace_integral = tangent.trace_integral
        run.history_cap = tangent.history.shape[0]
        run.n_history = tangent.n_history
    buf_y = ffi.from_buffer("double[]", y)
    status = lib.hc_integrate(run, ffi.from_buffer("double[]", w), float(t0), buf_y, float(t_end))
    if tangent is not None:
        tangent.trace_integral = run.trace_integral
        tangent.n_history = run.n_history
    segment = Segment(
        t=run.t,
        y=y,
        h=run.h,
        samples=sample_array[: run.n_samples],
        maxabs=maxabs,
        n_accepted=run.n_accepted,
        n_rejected=run.n_rejected,
        n_rhs=run.n_rhs,
        n_events=run.n_events,
    )
    if status != 0:
        state = dict(zip(model.state_names, y.tolist()))
        shown = ", ".join(f"{k}={v:.6g}" for k, v in state.items())
        detail = STATUS.get(status, f"status {status}")
        if status == 3:
            detail += f" ({budget} steps)"
        raise IntegrationError(
            f"{model.name}: integration failed at t = {run.t:.9g} s: {detail}; last state {shown}",
            t=run.t,
            state=state,
            status=status,
            partial=segment,
        )
    return segment


@dataclass
class Trajectory:
    """Uniform samples of one run (``t`` shape (n,), ``y`` shape (n, n_state))."""

    state_names: tuple[str, ...]
    t: np.ndarray
    y: np.ndarray
    t_end: float
    y_end: np.ndarray
    stats: dict[str, Any]

    def to_frame(self) -> pd.DataFrame:
        frame = pd.DataFrame(self.y, columns=list(self.state_names))
        frame.insert(0, "t", self.t)
        return frame


def initial_state(model: Model, y0: Any) -> np.ndarray:
    return np.zeros(model.n_state) if y0 is None else model.state(y0, "y0")


def simulate(
    model: Model,
    params: Mapping[str, float] | None,
    t_end: float,
    *,
    y0: Any = None,
    t0: float = 0.0,
    method: str = "dop853",
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    sample_dt: float | None = None,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    max_steps: int | None = None,
) -> Trajectory:
    """Integrate from ``t0`` to ``t_end``, sampling every ``sample_dt`` (default: 64 per forcing period).

    Samples lie on ``t0 + i sample_dt`` up to ``t_end``; the final state is
    always in ``y_end``. Zero initial conditions unless ``y0`` is given.
    """
    solver = Solver(method, rtol, atol, steps_per_period, max_steps)
    p = model.params(params)
    w = model.work(p)
    period = model.forcing_period(p)
    dt = period / 64 if sample_dt is None else float(sample_dt)
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"sample_dt={sample_dt!r}: must be finite and > 0")
    if not t_end > t0:
        raise ValueError(f"t_end={t_end!r} must be greater than t0={t0!r}")
    n = int(np.floor((t_end - t0) / dt * (1 + 1e-12))) + 1
    seg = run_segment(model, w, t0, initial_state(model, y0), t_end, solver, period=period, samples=Grid(t0, dt, n))
    return Trajectory(
        model.state_names,
        t0 + dt * np.arange(len(seg.samples)),
        seg.samples,
        seg.t,
        seg.y,
        {"n_accepted": seg.n_accepted, "n_rejected": seg.n_rejected, "n_rhs": seg.n_rhs, **solver.as_dict()},
    )


def poincare(
    model: Model,
    params: Mapping[str, float] | None,
    n_periods: int,
    keep: int,
    *,
    y0: Any = None,
    t0: float = 0.0,
    method: str = "dop853",
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    max_steps: int | None = None,
) -> np.ndarray:
    """The last ``keep`` stroboscopic states ``y(t0 + k T)``, ``k = n_periods - keep + 1 .. n_periods``.

    Shape ``(keep, n_state)``. The paper's Figs. 4-5 use ``n_periods=1440`` (0..400 s
    at 3.6 Hz), ``keep=250`` and zero initial conditions.
    """
    solver = Solver(method, rtol, atol, steps_per_period, max_steps)
    n_periods, keep = _check_periods(n_periods, keep)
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
    return seg.samples


def _check_periods(n_periods: int, keep: int) -> tuple[int, int]:
    if int(n_periods) != n_periods or n_periods < 1:
        raise ValueError(f"n_periods={n_periods!r}: must be a positive integer")
    if int(keep) != keep or not 1 <= keep <= n_periods:
        raise ValueError(f"keep={keep!r}: must be an integer in 1..n_periods ({n_periods})")
    return int(n_periods), int(keep)
