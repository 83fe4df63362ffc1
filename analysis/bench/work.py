"""The work every tool does, how it is timed, and the rows it leaves.

(a) a 10 s trajectory from rest at the defaults (f = 3.6 Hz, alpha = pi/9), its error the
largest deviation of the state at t = 10 s from :func:`reference_state` (ours at rtol 1e-13);
(b) one 400 s run (1440 forcing periods, the unit of the paper's Figs. 4-5). The motion at the
defaults is chaotic, so the end state of (b) has no meaningful error: a (b) row carries the
error at t = 10 s of the same tool, method and setting, the accuracy that setting buys.

Every integrator, ours or a peer's, is a :class:`Method`: a function from (setting, end time)
to the end state, the ladder of settings (a) runs and those (b) runs. Tolerances are always
``rtol`` with ``atol = rtol * 1e-2``.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
import pandas as pd

from ..engine.integrate import run_segment
from ..engine.model import Model
from ..engine.solver import Solver

#: t of the error of (a)
T_ERROR = 10.0
#: The contact car's errors are measured at 1 s: it is chaotic from rest (lambda_1 about 1.7
#: 1/s at the paper's point), and by 10 s even rtol 1e-10 is about 1 (in the state's units) from a 1e-13 reference.
CONTACT_T_ERROR = 1.0
#: forcing periods of (b) and of the ensemble (the paper's 1440)
LONG_PERIODS = 1440
#: atol = ATOL_PER_RTOL * rtol for every tolerance-controlled method
ATOL_PER_RTOL = 1e-2
#: one setting is repeated until its runs have taken this long (at least once, at most ``repeats``)
REPEAT_BUDGET_S = 5.0

WORK_A = "a: 10 s trajectory"
WORK_B = "b: 400 s run"

COLUMNS = (
    "work",
    "tool",
    "method",
    "setting",
    "error_t10",
    "wall_s_median",
    "wall_s_spread",
    "repeats",
    "rhs_evaluations",
)


@dataclass
class Measurement:
    """Wall times of the repeats of one call, and the last call's result.

    Attributes
    ----------
    seconds : list of float
        The wall time of each run [s], in the order they ran (at least one).
    result : object
        What the last run returned.
    """

    seconds: list[float]
    result: Any

    @property
    def median(self) -> float:
        """The median wall time over the runs [s]."""
        return statistics.median(self.seconds)

    @property
    def spread(self) -> float:
        """The largest minus the smallest wall time of the runs [s] (0 for one run)."""
        return max(self.seconds) - min(self.seconds)


#: Timed 400 s runs per configuration of the levers table, taken round-robin over the
#: configurations (on a shared machine a slow spell of seconds otherwise lands on one of them).
LEVER_REPEATS = 5


def measure(fn: Callable[[], Any], repeats: int, budget_s: float = math.inf) -> Measurement:
    """Time ``fn()`` ``repeats`` times, or fewer once the runs so far took ``budget_s`` (at least once).

    Parameters
    ----------
    fn
        The work, without arguments.
    repeats
        Largest number of runs.
    budget_s
        Stop repeating once the runs so far took this long in total.

    Returns
    -------
    Measurement
        The wall time of every run and the last result.
    """
    times: list[float] = []
    result = None
    for _ in range(max(1, repeats)):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
        if sum(times) >= budget_s:
            break
    return Measurement(times, result)


def rtol_label(rtol: float) -> str:
    """The ``setting`` column's text of a relative tolerance.

    Parameters
    ----------
    rtol
        The relative tolerance.

    Returns
    -------
    str
        ``"rtol=1e-08"`` and the like (``%g``).
    """
    return f"rtol={rtol:g}"


@dataclass(frozen=True)
class Method:
    """One integrator of one tool, as (a) and (b) run it.

    ``run(setting, t_end)`` integrates from rest at the defaults from t = 0 to ``t_end`` and
    returns the end state and the number of RHS evaluations (NaN where the tool does not say).

    Attributes
    ----------
    tool : str
        Who computes it: ``"ours"`` or the peer's tool name.
    method : str
        The integration method.
    run : callable
        ``run(setting, t_end) -> (end state, RHS evaluations)``, ``t_end`` in s, the end state
        in the state units (m, rad, m/s, rad/s for the half-car).
    settings : tuple
        The settings (a) runs, a ladder (relative tolerances, or steps per period for RK4).
    long_settings : tuple
        The settings (b) runs (empty: none).
    label : callable
        A setting to the text of its rows' ``setting`` column (default :func:`rtol_label`).
    """

    tool: str
    method: str
    run: Callable[[Any, float], tuple[np.ndarray, float]]
    settings: tuple[Any, ...]
    long_settings: tuple[Any, ...]
    label: Callable[[Any], str] = rtol_label


def reference_state(model: Model, p: dict[str, float], t: float = T_ERROR) -> np.ndarray:
    """The state at ``t`` (default T_ERROR) from rest: ours, DOP853 at rtol 1e-13.

    Parameters
    ----------
    model
        The model.
    p
        Its parameters by name (``f`` [Hz] sets the forcing period).
    t
        When [s].

    Returns
    -------
    numpy.ndarray
        The state at ``t`` (:data:`T_ERROR`, 10 s, by default), in the state units, computed with
        ``rtol = 1e-13``, ``atol = 1e-15``: the truth the errors of (a) are measured against.
    """
    w = model.work(p)
    return run_segment(
        model, w, 0.0, np.zeros(model.n_state), t, Solver("dop853", 1e-13, 1e-15), period=model.forcing_period(p)
    ).y


def our_methods(
    model: Model, p: dict[str, float], *, rtols: Sequence[float], rk4_steps: Sequence[int], long_all: bool
) -> list[Method]:
    """Our DOP853 (switching surfaces located; also with ``Solver(singular=True)``) and Tsit5 over ``rtols``, and RK4.

    ``long_all``: (b) runs every setting (so that (b) has ours at each accuracy); otherwise only
    the default tolerance and 200 RK4 steps per period.

    Parameters
    ----------
    model
        The model; every method starts from rest at t = 0.
    p
        Its parameters by name (``f`` [Hz] sets the forcing period).
    rtols
        The ladder of the adaptive methods in (a) (``atol = rtol * ATOL_PER_RTOL``).
    rk4_steps
        The RK4 ladder of (a): fixed steps per forcing period.
    long_all
        Whether (b) runs every setting of the ladders, or only the defaults
        (:class:`~analysis.engine.solver.Solver`'s ``rtol`` and ``steps_per_period``) among them.

    Returns
    -------
    list of Method
        Our DOP853 (switching surfaces located), the same with the spring crossings' singular
        terms subtracted, Tsit5 (switching surfaces located) and our RK4, all reporting their
        RHS evaluations.
    """
    w = model.work(p)
    period = model.forcing_period(p)
    y0 = np.zeros(model.n_state)

    def adaptive(method: str, singular: bool = False) -> Callable[[float, float], tuple[np.ndarray, float]]:
        def run(rtol: float, t_end: float) -> tuple[np.ndarray, float]:
            solver = Solver(method, rtol, rtol * ATOL_PER_RTOL, singular=singular)
            seg = run_segment(model, w, 0.0, y0, t_end, solver, period=period)
            return seg.y, seg.n_rhs

        return run

    def rk4(steps: int, t_end: float) -> tuple[np.ndarray, float]:
        seg = run_segment(model, w, 0.0, y0, t_end, Solver("rk4", steps_per_period=steps), period=period)
        return seg.y, seg.n_rhs

    long_rtols = tuple(rtols) if long_all else tuple(r for r in rtols if r == Solver().rtol)
    long_steps = tuple(rk4_steps) if long_all else tuple(n for n in rk4_steps if n == Solver().steps_per_period)
    return [
        Method("ours", "DOP853 (events)", adaptive("dop853"), tuple(rtols), long_rtols),
        Method("ours", "DOP853 (events, singular terms)", adaptive("dop853", True), tuple(rtols), long_rtols),
        Method("ours", "Tsit5 (events)", adaptive("tsit5"), tuple(rtols), long_rtols),
        Method("ours", "RK4", rk4, tuple(rk4_steps), long_steps, label=lambda n: f"{n} steps/period"),
    ]


def result_row(
    work: str, tool: str, method: str, setting: str, m: Measurement, error: float, n_rhs: float
) -> dict[str, Any]:
    """One row of bench.csv.

    Parameters
    ----------
    work
        What is timed (``"a: 10 s trajectory"``, ...).
    tool
        Who computes it: ``"ours"`` or a peer.
    method
        The integration method.
    setting
        Its tolerance, step count or other setting, as text.
    m
        The timing: its median and spread [s] and how many repeats.
    error
        Max absolute state error at t = 10 s against the reference (state units; NaN: none).
    n_rhs
        RHS evaluations of one run (NaN where the tool does not say).

    Returns
    -------
    dict
        The row, in bench.csv's columns (:data:`COLUMNS`).
    """
    return {
        "work": work,
        "tool": tool,
        "method": method,
        "setting": setting,
        "error_t10": error,
        "wall_s_median": m.median,
        "wall_s_spread": m.spread,
        "repeats": len(m.seconds),
        "rhs_evaluations": n_rhs,
    }


def bench_methods(
    methods: Sequence[Method],
    ref: np.ndarray,
    *,
    period: float,
    repeats: int,
    log: Callable[[str], None],
) -> list[dict[str, Any]]:
    """(a) every method over its ladder, then (b) every method over its long settings.

    Each setting runs ``repeats`` times, or fewer once its runs have taken
    :data:`REPEAT_BUDGET_S` (at least once). A (b) row carries the error at t = 10 s of the
    same tool, method and setting in (a) (NaN if (a) did not run it).

    Parameters
    ----------
    methods
        The integrators, ours and the peers'.
    ref
        The reference state at t = 10 s (:func:`reference_state`).
    period
        The forcing period [s]; (b) runs :data:`LONG_PERIODS` of them.
    repeats
        Largest number of timed runs per setting.
    log
        Where progress goes.

    Returns
    -------
    list of dict
        Rows of bench.csv (:func:`result_row`): all (a) rows, then all (b) rows.
    """
    rows = []
    for m in methods:
        for setting in m.settings:
            log(f"  (a) {m.tool} {m.method} {m.label(setting)}")
            timing = measure(partial(m.run, setting, T_ERROR), repeats, REPEAT_BUDGET_S)
            y, n_rhs = timing.result
            error = float(np.abs(np.asarray(y) - ref).max())
            rows.append(result_row(WORK_A, m.tool, m.method, m.label(setting), timing, error, n_rhs))
    errors = {(r["tool"], r["method"], r["setting"]): r["error_t10"] for r in rows}
    for m in methods:
        for setting in m.long_settings:
            log(f"  (b) {m.tool} {m.method} {m.label(setting)}")
            timing = measure(partial(m.run, setting, LONG_PERIODS * period), repeats, REPEAT_BUDGET_S)
            error = errors.get((m.tool, m.method, m.label(setting)), math.nan)
            rows.append(result_row(WORK_B, m.tool, m.method, m.label(setting), timing, error, timing.result[1]))
    return rows


def frame(rows: Sequence[dict[str, Any]]) -> pd.DataFrame:
    """The rows as bench.csv's table (its columns in order, even when empty).

    Parameters
    ----------
    rows
        Rows of bench.csv (:func:`result_row`, :func:`~analysis.bench.ours.bench_derivation`, ...).

    Returns
    -------
    pandas.DataFrame
        One row per row, the columns :data:`COLUMNS` in order.
    """
    return pd.DataFrame(list(rows), columns=list(COLUMNS))
