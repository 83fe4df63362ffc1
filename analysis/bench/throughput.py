"""Throughput of the sweep engine: what a sweep point costs beyond its integration, and at scale.

Measured in the same run as the rest of the bench:

* (f) the per-point overhead of the sweep engine (pickling, worker calls, parts store, table
  assembly): a trivial point (one forcing period of the Duffing oscillator) through the
  engine on one worker, against the same points computed in a loop;
* (g) the chaos map: points per second on one worker, on two, and on a Dask LocalCluster of
  two workers (when ``distributed`` is installed), over the same points of the (f, alpha)
  plane with the paper's 1190 + 250 period protocol, and the standard 161 x 144 map's
  projected wall time on two workers (``halfcar bench --standard-map``: also measured in full);
* (h) the car that can leave the road beside the paper's: one 400 s run, and the Fig. 5 sweep
  (361 alphas x 1440 periods with lambda_1) on two workers; and Fig. 3's sweep at the dwell
  study's longest dwell, with settled orbits taken and with every period integrated.
"""

from __future__ import annotations

import math
import tempfile
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pandas as pd

from ..engine.integrate import poincare, run_segment
from ..engine.model import Model, load_model
from ..engine.solver import Solver
from ..engine.sweeps import Continuation, Sweep, linspace, run
from ..engine.workers import process_pool
from ..paper.constants import DWELLS, FIG3_RANGE, study_dwell
from ..studies.bifurcation import SETTLE, SWEEP_SOLVER, bifurcation
from ..studies.chaos_map import chaos_map
from ..studies.frequency_response import frequency_response, frequency_values

#: The standard chaos map: 161 frequencies (2 ... 6 Hz) x 144 phases (0 ... 357.5 degrees).
STANDARD_MAP = (161, 144)
STANDARD_MAP_POINTS = STANDARD_MAP[0] * STANDARD_MAP[1]


def trivial_point(model: Model, params: dict[str, float], protocol: Mapping[str, Any]) -> dict[str, Any]:
    """One forcing period from rest: the smallest real point (a worker-importable task).

    A :data:`~analysis.engine.sweeps.PointTask` for a model whose first two states are a
    coordinate and its velocity (the Duffing oscillator's ``x`` and ``x_dot``).

    Parameters
    ----------
    model
        The model.
    params
        The point's parameters by name.
    protocol
        The sweep's protocol (unused: the task has no settings).

    Returns
    -------
    dict
        ``x`` and ``x_dot``: arrays of the one strobe state's first two components, at t = T.
    """
    section = poincare(model, params, 1, 1)
    return {"x": section.y[:, 0], "x_dot": section.y[:, 1]}


def _timed(fn: Callable[[], Any]) -> tuple[float, Any]:
    start = time.perf_counter()
    result = fn()
    return time.perf_counter() - start, result


def bench_overhead(n_points: int = 4000) -> list[dict[str, Any]]:
    """(f) Milliseconds per point of the engine beyond the point's own work (one worker).

    The engine's wall time runs :func:`trivial_point` over ``n_points`` Duffing damping
    values (``c`` from 0.01 to 0.5) on a one-process pool started beforehand; the point's own
    work is the same points computed in a loop in this process.

    Parameters
    ----------
    n_points
        Sweep points.

    Returns
    -------
    list of dict
        One row of bench_throughput.csv: ``wall_s`` [s] through the engine, ``per_point_ms``,
        ``work_per_point_ms`` and ``overhead_per_point_ms`` (their difference) [ms].
    """
    model = load_model("duffing")
    sweep = Sweep("overhead", model, model.default_params(), {"c": linspace(0.01, 0.5, n_points)}, trivial_point, {})
    with process_pool(1) as pool:
        pool.submit(int, 1).result()  # the worker is up
        with tempfile.TemporaryDirectory() as work:
            engine, _ = _timed(lambda: run(sweep, workdir=work, executor=pool, progress=False))
    alone, _ = _timed(lambda: [trivial_point(model, {**sweep.base, **p}, {}) for p in sweep.points])
    return [
        {
            "work": "f: sweep engine overhead",
            "setting": f"{n_points} trivial Duffing points, 1 worker",
            "points": n_points,
            "wall_s": engine,
            "per_point_ms": 1e3 * engine / n_points,
            "work_per_point_ms": 1e3 * alone / n_points,
            "overhead_per_point_ms": 1e3 * (engine - alone) / n_points,
        }
    ]


def _map_sweep(
    model: Model, n_f: int, n_alpha: int, settle: float | None = SETTLE, solver: Solver = SWEEP_SOLVER
) -> Sweep:
    return chaos_map(
        model,
        None,
        "f",
        linspace(2.0, 6.0, n_f),
        "alpha",
        linspace(0.0, math.radians(357.5), n_alpha),
        solver=solver,
        settle=settle,
    )


def bench_chaos_map(
    n_f: int = 24, n_alpha: int = 32, *, dask: bool = True, standard: tuple[int, int] | None = None
) -> list[dict[str, Any]]:
    """(g) Chaos-map points per second on 1 and 2 workers (and a Dask LocalCluster of 2).

    The half-car's chaos map (:func:`analysis.studies.chaos_map.chaos_map`, 1190 + 250
    periods with lambda_1, at :data:`~analysis.studies.bifurcation.SWEEP_SOLVER`, settled
    orbits taken at :data:`~analysis.studies.bifurcation.SETTLE`) over ``n_f`` frequencies in
    2 ... 6 Hz times ``n_alpha`` phases in 0 ... 357.5 degrees; each executor measured once,
    and two workers once more with every period integrated (``settle=None``). The default
    768 points are 3.3 % of the standard map. When this default was chosen, the projection
    from 48 points (6 x 8) moved by about 20 % between quiet runs of the same code, and the
    one from 768 points agreed within 4 % with that from the 1517 of ``halfcar paper``'s
    coarse map.

    Parameters
    ----------
    n_f
        Frequencies of the grid.
    n_alpha
        Phases of the grid.
    dask
        Also on a Dask LocalCluster of 2 single-threaded workers (a row saying so, with NaN
        times, when ``distributed`` is not installed).
    standard
        ``(n_f, n_alpha)`` of a map also run in full on two workers: (161, 144) is the
        standard map (23 minutes on the bench's 2-core machine); None: not run.

    Returns
    -------
    list of dict
        Rows of bench_throughput.csv, one per executor: ``points``, ``wall_s`` [s],
        ``points_per_s`` [1/s] and ``standard_map_projected_s`` [s], the 161 x 144 map's wall
        time at that rate (NaN on the row of the map run in full: its ``wall_s`` is measured).
    """
    model = load_model("halfcar")
    sweep = _map_sweep(model, n_f, n_alpha)
    n = len(sweep.points)
    rows = []
    for workers in (1, 2):
        seconds = _sweep_seconds(sweep, workers)
        rows.append(_map_row(f"{workers} worker{'s' if workers > 1 else ''} (process pool)", n, seconds))
    seconds = _sweep_seconds(_map_sweep(model, n_f, n_alpha, settle=None), 2)
    rows.append(_map_row("2 workers, every period integrated (settle=None)", n, seconds))
    if standard is not None:
        full = _map_sweep(model, *standard)
        seconds = _sweep_seconds(full, 2)
        row = _map_row(f"the {standard[0]} x {standard[1]} map in full, 2 workers", len(full.points), seconds)
        rows.append({**row, "standard_map_projected_s": math.nan})
    if dask:
        try:
            from distributed import Client, LocalCluster  # optional dependency
        except ImportError:
            rows.append(_map_row("Dask LocalCluster of 2: distributed not installed", n, math.nan))
        else:
            with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
                with Client(cluster) as client, tempfile.TemporaryDirectory() as work:
                    client.submit(int, 1).result()
                    seconds, _ = _timed(
                        lambda: run(sweep, workdir=work, executor=client.get_executor(), progress=False)
                    )
            rows.append(_map_row("Dask LocalCluster of 2 workers", n, seconds))
    return rows


def _map_row(setting: str, n: int, seconds: float) -> dict[str, Any]:
    return {
        "work": "g: chaos map (f, alpha), 1190 + 250 periods, lambda_1",
        "setting": setting,
        "points": n,
        "wall_s": seconds,
        "points_per_s": n / seconds if seconds > 0 else math.nan,
        "standard_map_projected_s": STANDARD_MAP_POINTS * seconds / n,
    }


def _long_run(model: Model) -> float:
    """Best of three 400 s runs (1440 periods from rest at the defaults) [s]."""
    p = model.default_params()
    w = model.work(p)
    period = model.forcing_period(p)
    y0 = np.zeros(model.n_state)
    return min(
        _timed(lambda: run_segment(model, w, 0.0, y0, 1440 * period, SWEEP_SOLVER, period=period))[0] for _ in range(3)
    )


def _sweep_seconds(sweep: Sweep | Continuation, workers: int) -> float:
    return _timed_sweep(sweep, workers)[0]


def _timed_sweep(sweep: Sweep | Continuation, workers: int) -> tuple[float, pd.DataFrame]:
    with process_pool(workers) as pool, tempfile.TemporaryDirectory() as work:
        pool.submit(int, 1).result()
        return _timed(lambda: run(sweep, workdir=work, executor=pool, progress=False))


#: The reference of :func:`settle_accuracy`: the protocol integrated in full at these tolerances.
REFERENCE_SOLVER = SWEEP_SOLVER.replace(rtol=1e-10, atol=1e-12)


def settle_accuracy(n_f: int = 6, n_alpha: int = 8) -> pd.DataFrame:
    """(g) What taking settled orbits changes: the chaos map's points with and without it, and a reference.

    The grid of :func:`bench_chaos_map` three times on two workers: settled orbits taken (the
    default), every period integrated, and every period integrated at
    :data:`REFERENCE_SOLVER`. Compared over the points whose period (not 0) is the same in all
    three.

    Parameters
    ----------
    n_f, n_alpha
        The grid.

    Returns
    -------
    pandas.DataFrame
        bench_settle.csv: one row per measured column (lambda_1 in 1/s, each ``max_abs_<c>``
        relative to its value): ``points`` compared, and the largest difference of the settled
        map from the integrated one, of the settled map from the reference, and of the
        integrated map from the reference.
    """
    model = load_model("halfcar")
    settled = _timed_sweep(_map_sweep(model, n_f, n_alpha), 2)[1]
    full = _timed_sweep(_map_sweep(model, n_f, n_alpha, settle=None), 2)[1]
    reference = _timed_sweep(_map_sweep(model, n_f, n_alpha, settle=None, solver=REFERENCE_SOLVER), 2)[1]
    period = settled["orbit_period"]
    same = (period > 0) & (period == full["orbit_period"]) & (period == reference["orbit_period"])
    rows = []
    for column in ["lambda1", *(f"max_abs_{c}" for c in model.coordinates)]:
        scale = 1.0 if column == "lambda1" else reference[column][same].abs()
        a, b, ref = (t[column][same] for t in (settled, full, reference))
        rows.append(
            {
                "work": "g: chaos map, settled orbits against every period integrated",
                "setting": column if column == "lambda1" else f"{column} (relative)",
                "points": int(same.sum()),
                "settled_vs_integrated_max": float((abs(a - b) / scale).max()),
                "settled_vs_reference_max": float((abs(a - ref) / scale).max()),
                "integrated_vs_reference_max": float((abs(b - ref) / scale).max()),
            }
        )
    return pd.DataFrame(rows)


def bench_contact(*, fig5: bool = True) -> list[dict[str, Any]]:
    """(h) The car that can leave the road beside the paper's: a 400 s run and the Fig. 5 sweep.

    For ``halfcar`` and ``halfcar_contact`` at their defaults, at
    :data:`~analysis.studies.bifurcation.SWEEP_SOLVER`: the best of three 1440-period runs
    from rest, and the Fig. 5 sweep (361 alphas x 1440 periods, lambda_1) on two workers,
    measured once.

    Parameters
    ----------
    fig5
        Also the Fig. 5 sweeps (False: the 400 s runs only).

    Returns
    -------
    list of dict
        Rows of bench_throughput.csv: per model ``points`` and ``wall_s`` [s] of each work.
    """
    rows = []
    for name in ("halfcar", "halfcar_contact"):
        model = load_model(name)
        rows.append({"work": "h: 400 s run, rtol 1e-7", "setting": name, "points": 1, "wall_s": _long_run(model)})
        for settle in (SETTLE, None) if fig5 else ():
            sweep = bifurcation(
                model, None, "alpha", linspace(0.0, 2 * math.pi, 361), solver=SWEEP_SOLVER, settle=settle
            )
            rows.append(
                {
                    "work": "h: Fig. 5 sweep (361 x 1440 periods, lambda_1), 2 workers",
                    "setting": name if settle else f"{name}, every period integrated (settle=None)",
                    "points": 361,
                    "wall_s": _sweep_seconds(sweep, 2),
                }
            )
    return rows


def bench_long_dwell() -> list[dict[str, Any]]:
    """(h) Fig. 3's sweep (up and down, two workers) at the dwell study's longest dwell, settled orbits taken and not.

    Returns
    -------
    list of dict
        Rows of bench_throughput.csv: ``points`` (frequency steps) and ``wall_s`` [s] of each.
    """
    model = load_model("halfcar")
    values = frequency_values(*FIG3_RANGE)
    dwell = study_dwell(DWELLS[-1])
    work = f"h: Fig. 3 sweep ({len(values)} frequencies up and down, {DWELLS[-1]} periods a step), 2 workers"
    rows = []
    for settle in (SETTLE, None):
        sweep = frequency_response(model, None, values, dwell=dwell, settle=settle)
        setting = "halfcar" if settle else "halfcar, every period integrated (settle=None)"
        rows.append({"work": work, "setting": setting, "points": 2 * len(values), "wall_s": _sweep_seconds(sweep, 2)})
    return rows


def throughput_tables(*, quick: bool = False, standard_map: bool = False) -> pd.DataFrame:
    """(f), (g) and (h) as one table (``quick``: tiny sizes, a smoke test; ``standard_map``: the full map too).

    Parameters
    ----------
    quick
        200 overhead points instead of 4000, a 2 x 2 chaos map without Dask instead of
        24 x 32 with it, and no Fig. 5 or Fig. 3 sweeps.
    standard_map
        Also run the standard 161 x 144 chaos map in full on two workers (with ``quick``: a
        3 x 2 map).

    Returns
    -------
    pandas.DataFrame
        bench_throughput.csv: the rows of :func:`bench_overhead`, :func:`bench_chaos_map`,
        :func:`bench_contact` and :func:`bench_long_dwell`, in that order.
    """
    rows = bench_overhead(200 if quick else 4000)
    standard = ((3, 2) if quick else STANDARD_MAP) if standard_map else None
    rows += bench_chaos_map(2, 2, dask=not quick, standard=standard) if quick else bench_chaos_map(standard=standard)
    rows += bench_contact(fig5=not quick)
    rows += [] if quick else bench_long_dwell()
    return pd.DataFrame(rows)
