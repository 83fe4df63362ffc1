"""Where the steps go: every attempted step of a run attributed to the switching surface it is nearest.

The integrator's step log (:data:`~analysis.engine.integrate.STEP_KINDS`) records each attempted
step and each crossing of a switching surface (a step cut at a damper's branch, or landed on a
spring's zero crossing). A step is attributed to the surface whose crossing lies nearest to the
step's interval, when that distance is at most :data:`WINDOW` median accepted steps; the steps
left are "away from any crossing". Each crossing then owns the approach to it and the departure
from it: the shortened steps and the rejected ones that a smooth vector field would not need.

What a surface costs is its *excess*: its steps minus those the same stretch of time would take
at the step density away from any crossing (accepted steps per second there, and rejected steps
per accepted one). A surface whose crossings cost nothing (a damper's branch, cut exactly) has
an excess near zero whatever the window; the window only decides which surface a step between
two near crossings is charged to. The totals do not depend on it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..engine.integrate import STEP_KINDS, initial_state, run_segment
from ..engine.model import Model, load_model
from ..engine.solver import Solver
from .work import ATOL_PER_RTOL, rtol_label

#: a step within this many median accepted steps of a crossing belongs to that crossing
WINDOW = 2.0
#: kinds of attempted steps that advance the solution (the rest are redone)
ADVANCING = ("accepted", "cut", "landed")
#: kinds that end on a crossing of the step's switching surface
CROSSING = ("cut", "landed")
AWAY = "away from any crossing"


def step_attribution(
    model: Model, p: dict[str, float], solver: Solver, *, transient_periods: int = 100, periods: int = 100
) -> pd.DataFrame:
    """Accepted and rejected steps per forcing period, by the switching surface they are nearest.

    From rest, ``transient_periods`` forcing periods are integrated first; the next ``periods``
    are logged step by step.

    Parameters
    ----------
    model
        The model (its switching surfaces are named in its manifest).
    p
        Its parameters by name.
    solver
        The integration settings (DOP853 with events: the other methods keep no crossings).
    transient_periods, periods
        Forcing periods before the logged window, and in it (both at least 1).

    Returns
    -------
    pandas.DataFrame
        One row per switching surface, then one for the steps away from any crossing:
        ``surface``, ``kind`` (its kind in the manifest), ``crossings_per_period``,
        ``time_share`` (of the window, covered by its accepted steps), ``accepted_per_period``
        and ``rejected_per_period`` (attempted steps redone: rejected by the error test,
        overshooting a landing, or a branch flip in place), their excess over the step density
        away from any crossing (``excess_accepted_per_period``, ``excess_rejected_per_period``;
        zero for the row away from any crossing) and ``attempted_share`` (of all attempted
        steps in the window).

    Raises
    ------
    ValueError
        When ``transient_periods`` or ``periods`` is below 1.
    """
    if transient_periods < 1 or periods < 1:
        raise ValueError(f"transient_periods={transient_periods!r} and periods={periods!r}: both must be >= 1")
    steps = _logged_steps(model, p, solver, transient_periods, periods)
    surfaces = [s["name"] for s in model.entry.get("switches", [])]
    owner = _nearest_crossing(steps, len(surfaces))
    kinds = [s.get("kind", "") for s in model.entry.get("switches", [])]
    names = np.array(STEP_KINDS)[steps[:, 2].astype(int)]
    advancing, crossing = np.isin(names, ADVANCING), np.isin(names, CROSSING)
    away = owner == -1
    away_time = float(np.sum(steps[away & advancing, 1]))
    # accepted steps per second away from any crossing (none away: all steps are excess)
    density = np.sum(away & advancing) / away_time if away_time > 0 else 0.0
    rejected_per_accepted = np.sum(away & ~advancing) / max(1, np.sum(away & advancing))
    period = model.forcing_period(p)
    rows = []
    for index, (surface, kind) in enumerate([*zip(surfaces, kinds, strict=True), (AWAY, "")]):
        mine = owner == (index if index < len(surfaces) else -1)
        accepted, rejected = np.sum(mine & advancing), np.sum(mine & ~advancing)
        expected = density * np.sum(steps[mine & advancing, 1])
        rows.append(
            {
                "surface": surface,
                "kind": kind,
                "crossings_per_period": float(np.sum(crossing & (steps[:, 3] == index))) / periods,
                "time_share": float(np.sum(steps[mine & advancing, 1])) / (periods * period),
                "accepted_per_period": float(accepted) / periods,
                "rejected_per_period": float(rejected) / periods,
                "excess_accepted_per_period": float(accepted - expected) / periods,
                "excess_rejected_per_period": float(rejected - rejected_per_accepted * expected) / periods,
                "attempted_share": float(accepted + rejected) / len(steps),
            }
        )
    return pd.DataFrame(rows)


def _logged_steps(model: Model, p: dict[str, float], solver: Solver, transient: int, periods: int) -> np.ndarray:
    """The step log (t, h, kind, switch) of ``periods`` forcing periods after ``transient`` from rest."""
    w, period = model.work(p), model.forcing_period(p)
    first = run_segment(model, w, 0.0, initial_state(model, None), transient * period, solver, period=period)
    budget = (solver.max_steps_per_period or 20_000) * periods
    seg = run_segment(
        model, w, first.t, first.y, (transient + periods) * period, solver, period=period, h=first.h, step_log=budget
    )
    assert seg.steps is not None
    return seg.steps


def _nearest_crossing(steps: np.ndarray, n_surfaces: int) -> np.ndarray:
    """Per step, the surface whose crossing is nearest its interval (within WINDOW median steps), else -1."""
    names = np.array(STEP_KINDS)[steps[:, 2].astype(int)]
    at_crossing = np.isin(names, CROSSING) & (steps[:, 3] >= 0) & (steps[:, 3] < n_surfaces)
    owner = np.full(len(steps), -1)
    if not at_crossing.any():
        return owner
    times = steps[at_crossing, 0] + steps[at_crossing, 1]
    which = steps[at_crossing, 3].astype(int)
    order = np.argsort(times)
    times, which = times[order], which[order]
    h_median = float(np.median(steps[names == "accepted", 1])) if (names == "accepted").any() else np.inf
    start, end = steps[:, 0], steps[:, 0] + steps[:, 1]
    distance = np.full(len(steps), np.inf)
    for tc, surface in zip(times, which, strict=True):
        d = np.maximum(0.0, np.maximum(start - tc, tc - end))
        closer = d < distance
        distance[closer], owner[closer] = d[closer], surface
    owner[distance > WINDOW * h_median] = -1
    return owner


def attribution_table(
    model: Model,
    p: dict[str, float],
    rtols: tuple[float, ...] = (1e-7, 1e-8),
    singular_rtols: tuple[float, ...] = (1e-7,),
) -> pd.DataFrame:
    """bench_steps.csv: :func:`step_attribution` at each tolerance (``atol = rtol * 1e-2``), one block each.

    Parameters
    ----------
    model
        The model.
    p
        Its parameters by name.
    rtols
        The tolerances of the default solver.
    singular_rtols
        The tolerances with ``Solver(singular=True)`` (the spring crossings' singular terms
        subtracted), setting ``rtol=... singular``.

    Returns
    -------
    pandas.DataFrame
        The attribution rows with a ``setting`` column first.
    """
    runs = [(rtol_label(r), Solver("dop853", r, r * ATOL_PER_RTOL)) for r in rtols]
    runs += [
        (f"{rtol_label(r)} singular", Solver("dop853", r, r * ATOL_PER_RTOL, singular=True)) for r in singular_rtols
    ]
    blocks = []
    for setting, solver in runs:
        block = step_attribution(model, p, solver)
        blocks.append(block.assign(setting=setting)[["setting", *block.columns]])
    return pd.concat(blocks, ignore_index=True)


#: the variants of :func:`smooth_floor`: (name, singular terms, every frozen exponent set to 1)
FLOOR_VARIANTS = (
    ("the model's exponents", False, False),
    ("the model's exponents, singular terms", True, False),
    ("every spring exponent 1 (linear: smooth)", False, True),
)


def smooth_floor(model: Model, p: dict[str, float], rtol: float = 1e-7, duration: float = 400.0) -> pd.DataFrame:
    """bench_floor.csv: what the run costs with smooth springs, the floor that better crossings approach.

    The run of ``duration`` seconds from rest, on the build with the exponents as parameters
    (``unfreeze=True``, the same code for every variant), with the model's exponents and with every
    frozen parameter (the spring exponents n of ``sgn(D)|D|^n``) set to 1, which makes each
    spring linear and the vector field smooth at its zero crossing; the dampers' branches stay.
    Its steps and RHS evaluations are what the non-smooth flow would cost if its crossings cost
    nothing (its motion differs, so the floor is an estimate of the step density, not of a run).

    Parameters
    ----------
    model
        The model (its frozen parameters are its exponents).
    p
        Its parameters by name.
    rtol
        DOP853's tolerance (``atol = rtol * 1e-2``), events on.
    duration
        Seconds integrated from rest.

    Returns
    -------
    pandas.DataFrame
        One row per :data:`FLOOR_VARIANTS`: ``variant``, ``setting``, ``run_accepted_per_period``,
        ``run_rejected_per_period`` and ``rhs_evaluations``.
    """
    unfrozen = load_model(model.name, unfreeze=True)
    exponents = [name for name, info in model.parameters.items() if info.frozen is not None]
    rows = []
    for variant, singular, linear in FLOOR_VARIANTS:
        q = unfrozen.params({**p, **dict.fromkeys(exponents if linear else [], 1.0)})
        period = unfrozen.forcing_period(q)
        solver = Solver("dop853", rtol, rtol * ATOL_PER_RTOL, singular=singular)
        seg = run_segment(
            unfrozen, unfrozen.work(q), 0.0, initial_state(unfrozen, None), duration, solver, period=period
        )
        periods = duration / period
        rows.append(
            {
                "variant": variant,
                "setting": rtol_label(rtol),
                "run_accepted_per_period": seg.n_accepted / periods,
                "run_rejected_per_period": seg.n_rejected / periods,
                "rhs_evaluations": seg.n_rhs,
            }
        )
    return pd.DataFrame(rows)


def attribution_summary(table: pd.DataFrame) -> dict[str, float]:
    """Totals of an attribution table: the steps per period the crossings add, and all steps.

    Parameters
    ----------
    table
        :func:`step_attribution`'s rows.

    Returns
    -------
    dict
        ``excess_accepted`` and ``excess_rejected`` (per forcing period, summed over the
        surfaces), ``accepted`` and ``rejected`` (per forcing period, all steps) and
        ``excess_share`` (the crossings' excess as a share of all attempted steps).
    """
    excess = float(table["excess_accepted_per_period"].sum() + table["excess_rejected_per_period"].sum())
    attempted = float(table["accepted_per_period"].sum() + table["rejected_per_period"].sum())
    return {
        "excess_accepted": float(table["excess_accepted_per_period"].sum()),
        "excess_rejected": float(table["excess_rejected_per_period"].sum()),
        "accepted": float(table["accepted_per_period"].sum()),
        "rejected": float(table["rejected_per_period"].sum()),
        "excess_share": excess / attempted,
    }
