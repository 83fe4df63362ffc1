"""Time histories: the motion after a transient, sampled on a uniform grid."""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..engine.integrate import Grid, check_samples, run_segment
from ..engine.model import Model
from ..engine.solver import DEFAULT, Solver
from ..engine.tables import COMMON, annotate, model_columns
from .base import Context, Study, StudyResult, Writer
from .options import count, positive_float, solver_arguments, solver_of
from .plotting import label, new_figure, save


def time_history(
    model: Model,
    params: Mapping[str, float] | None,
    *,
    discard_periods: int = 1600,
    duration: float = 10.0,
    dt: float | None = None,
    solver: Solver | None = None,
) -> pd.DataFrame:
    """The motion after ``discard_periods`` cycles from rest, sampled every ``dt``.

    Parameters
    ----------
    model, params
        The model and its parameters.
    discard_periods
        Forcing periods integrated from zero initial conditions and discarded.
    duration
        Seconds recorded after the transient.
    dt
        Sampling interval [s] (default: a fiftieth of the forcing period).
    solver
        How to integrate (default :data:`analysis.engine.solver.DEFAULT`).

    Returns
    -------
    pandas.DataFrame
        Columns ``t`` and every state; units and descriptions in ``attrs``.
    """
    solver = Solver.of(solver)
    if int(discard_periods) != discard_periods or discard_periods < 0:
        raise ValueError(f"discard_periods={discard_periods!r}: must be an integer >= 0")
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration={duration!r}: must be a positive number of seconds")
    p = model.params(params)
    w = model.work(p)
    period = model.forcing_period(p)
    step = period / 50 if dt is None else float(dt)
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"dt={dt!r}: the sampling interval must be a positive number of seconds")
    if step > duration:
        raise ValueError(
            f"dt={step!r} (--dt): the sampling interval exceeds duration={duration!r} s (--duration): one sample"
        )
    n = math.floor(duration / step + 1e-9) + 1
    check_samples(model, n, step, interval=True)  # before the transient is integrated
    t0 = discard_periods * period
    y, h = np.zeros(model.n_state), 0.0
    if t0 > 0:
        seg = run_segment(model, w, 0.0, y, t0, solver, period=period)
        y, h = seg.y, seg.h
    end = t0 + (n - 1) * step if n > 1 else t0 + step
    seg2 = run_segment(model, w, t0, y, end, solver, period=period, samples=Grid(t0, step, n), h=h)
    frame = pd.DataFrame(seg2.samples[:n], columns=list(model.state_names))
    frame.insert(0, "t", t0 + step * np.arange(len(frame)))
    return annotate(frame, {"t": COMMON["t"], **model_columns(model)})


def time_history_figure(
    model: Model, frame: pd.DataFrame, stem: Path, *, coordinates: Sequence[str], title: str = ""
) -> list[Path]:
    """Each chosen coordinate against time, stacked.

    Parameters
    ----------
    model : Model
        The model (for state names, units and symbols).
    frame : pandas.DataFrame
        The trajectory table.
    stem : pathlib.Path
        The figure's path without suffix.
    coordinates : sequence of str
        The coordinates to draw, one panel each.
    title : str, optional
        The figure's title.

    Returns
    -------
    list of pathlib.Path
        The PNG and PDF written.
    """
    fig, grid = new_figure(len(coordinates), 1, figsize=(10, 2.0 * len(coordinates) + 0.8), sharex=True)
    axes = grid[:, 0]
    for ax, coord in zip(axes, coordinates):
        ax.plot(frame["t"], frame[coord], lw=0.8, color="k")
        ax.set_ylabel(label(coord, model.unit(coord)))
        ax.grid(True, alpha=0.25)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(title or "Time histories", fontsize=11)
    fig.tight_layout()
    return save(fig, stem)


def time_history_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path | str,
    *,
    discard_periods: int = 1600,
    duration: float = 10.0,
    dt: float | None = None,
    solver: Solver | None = None,
    coordinates: Sequence[str] | None = None,
    figure_stem: str = "time_history",
    title: str = "",
    table_format: str = "csv",
) -> StudyResult:
    """Write ``time_history.csv`` (t and every state) and the figure of the chosen coordinates.

    Parameters
    ----------
    model, params, discard_periods, duration, dt, solver
        As for :func:`time_history`.
    out
        Output directory.
    coordinates
        Coordinates drawn (default: the model's observed coordinates).
    figure_stem, title
        Figure file stem and title.
    table_format
        ``"csv"`` or ``"parquet"``.

    Returns
    -------
    StudyResult
        Table ``time_history``.
    """
    solver = Solver.of(solver)
    chosen = model.select(coordinates)
    writer = Writer("time_history", model, params, out, table_format)
    frame = time_history(model, params, discard_periods=discard_periods, duration=duration, dt=dt, solver=solver)
    protocol = {
        "discard_periods": discard_periods,
        "duration_s": duration,
        "dt": float(frame["t"].iloc[1] - frame["t"].iloc[0]),  # at least two samples
        "solver": solver.as_dict(),
    }
    writer.table("time_history", frame, protocol)
    title = title or f"Time histories after {discard_periods} cycles"
    writer.figure(time_history_figure(model, frame, writer.out / figure_stem, coordinates=chosen, title=title))
    return writer.result(frame=frame)


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--discard", type=count, default=1600, help="forcing cycles discarded (default 1600)")
    p.add_argument("--duration", type=positive_float, default=10.0, help="seconds recorded (default 10 s)")
    p.add_argument(
        "--dt", type=positive_float, default=None, help="sampling interval in s (default: forcing period / 50)"
    )
    solver_arguments(p, DEFAULT)


def _run(args: argparse.Namespace, ctx: Context) -> StudyResult:
    return time_history_study(
        ctx.model,
        ctx.params,
        ctx.out,
        discard_periods=args.discard,
        duration=args.duration,
        dt=args.dt,
        coordinates=ctx.coordinates,
        solver=solver_of(args, DEFAULT),
        table_format=ctx.table_format,
    )


STUDY = Study(
    "time-history",
    "time histories after a transient",
    _arguments,
    _run,
    example="halfcar time-history --set f=3.6 --discard 1600 --duration 10",
)
