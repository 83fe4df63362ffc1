"""Poincare maps: strobe states ``y(kT)`` after a transient, each coordinate against its velocity."""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..engine.integrate import poincare
from ..engine.model import Model
from ..engine.orbits import period_of
from ..engine.solver import DEFAULT, Solver
from .base import Context, Study, StudyResult, Writer
from .options import count, positive_int, solver_arguments, solver_of
from .plotting import label, letters, marker_size, panels, save


def poincare_map(
    model: Model,
    params: Mapping[str, float] | None,
    *,
    discard_periods: int = 1600,
    points: int = 4300,
    solver: Solver | None = None,
) -> pd.DataFrame:
    """``points`` strobe states after ``discard_periods`` cycles from rest.

    Parameters
    ----------
    model, params
        The model and its parameters.
    discard_periods
        Forcing periods discarded.
    points
        Strobe points kept (at least 1).
    solver
        How to integrate (default :data:`analysis.engine.solver.DEFAULT`).

    Returns
    -------
    pandas.DataFrame
        The strobe index, its time and every state.
    """
    if int(points) != points or points < 1:
        raise ValueError(f"points={points!r}: must be a positive integer")
    if int(discard_periods) != discard_periods or discard_periods < 0:
        raise ValueError(f"discard_periods={discard_periods!r}: must be an integer >= 0")
    section = poincare(model, params, discard_periods + points, points, solver=solver)
    return section.to_frame().drop(columns="t")


def poincare_map_figure(
    model: Model, frame: pd.DataFrame, stem: Path, *, coordinates: Sequence[str], atol: float = 0.0, title: str = ""
) -> list[Path]:
    """Each chosen coordinate against its velocity at the strobe times.

    Parameters
    ----------
    model : Model
        The model (for state names, units and symbols).
    frame : pandas.DataFrame
        The section table.
    stem : pathlib.Path
        The figure's path without suffix.
    coordinates : sequence of str
        The coordinates to draw, one panel each.
    atol : float, optional
        The absolute tolerance the section was integrated to (the floor of its period,
        :func:`~analysis.engine.orbits.period_of`).
    title : str, optional
        The figure's title.

    Returns
    -------
    list of pathlib.Path
        The PNG and PDF written.
    """
    fig, axes = panels(len(coordinates), width=5.0, height=4.0)
    period = period_of(frame[list(model.state_names)].to_numpy(), atol=atol) if len(frame) else 0
    orbit = f": a period-{period} orbit ({period} point{'s' if period > 1 else ''} to plotting resolution)"
    for ax, coord, letter in zip(axes, coordinates, letters(len(coordinates))):
        velocity = model.state_names[model.state_names.index(coord) + len(model.coordinates)]
        # 4300 points (the default --points) fill a panel at the smallest markers; an orbit's few points are dots that can be seen
        size = 12.0 if period else marker_size(len(frame), dense=0.8, crowd=4300)
        ax.scatter(frame[coord], frame[velocity], s=size, color="k", linewidths=0, rasterized=True)
        if period:
            _frame_orbit(ax, frame[coord].to_numpy(), frame[velocity].to_numpy())
        ax.set_xlabel(label(coord, model.unit(coord)))
        ax.set_ylabel(label(velocity, model.unit(velocity)))
        ax.set_title(f"({letter}) {len(frame)} points{orbit if period else ''}", fontsize=10)
        ax.grid(True, alpha=0.25)
    fig.suptitle(title or "Poincare maps (t = kT)", fontsize=11)
    fig.tight_layout()
    return save(fig, stem)


def _frame_orbit(ax: Any, x: np.ndarray, y: np.ndarray) -> None:
    """Axes around a periodic section's few points: at least 2 % of each value wide, no offset labels.

    Otherwise the points of a period-1 orbit, equal to the integration error, fill the panel
    like an attractor's cloud under tick labels such as ``1e-9 - 6.2145e-4``.
    """
    for values, set_lim in ((x, ax.set_xlim), (y, ax.set_ylim)):
        centre = (values.max() + values.min()) / 2
        half = max(np.ptp(values), 0.02 * np.abs(values).max(), 1e-12)
        set_lim(centre - half, centre + half)
    ax.ticklabel_format(useOffset=False)
    ax.locator_params(nbins=4)  # the full-precision labels are long


def poincare_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path | str,
    *,
    discard_periods: int = 1600,
    points: int = 4300,
    solver: Solver | None = None,
    coordinates: Sequence[str] | None = None,
    figure_stem: str = "poincare_map",
    title: str = "",
    table_format: str = "csv",
) -> StudyResult:
    """Write ``poincare_map.csv`` and the maps of the chosen coordinates.

    Parameters
    ----------
    model, params, discard_periods, points, solver
        As for :func:`poincare_map`.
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
        Table ``poincare_map``.
    """
    solver = Solver.of(solver)
    chosen = model.select(coordinates)
    writer = Writer("poincare_map", model, params, out, table_format)
    frame = poincare_map(model, params, discard_periods=discard_periods, points=points, solver=solver)
    protocol = {"discard_periods": discard_periods, "points": points, "solver": solver.as_dict()}
    writer.table("poincare_map", frame, protocol)
    title = title or f"Poincare maps, {points} points after {discard_periods} cycles"
    stem = writer.out / figure_stem
    writer.figure(poincare_map_figure(model, frame, stem, coordinates=chosen, atol=solver.atol, title=title))
    return writer.result(frame=frame)


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--discard", type=count, default=1600, help="forcing cycles discarded (default 1600)")
    p.add_argument("--points", type=positive_int, default=4300, help="strobe points kept (default 4300)")
    solver_arguments(p, DEFAULT)


def _run(args: argparse.Namespace, ctx: Context) -> StudyResult:
    return poincare_study(
        ctx.model,
        ctx.params,
        ctx.out,
        discard_periods=args.discard,
        points=args.points,
        coordinates=ctx.coordinates,
        solver=solver_of(args, DEFAULT),
        table_format=ctx.table_format,
    )


STUDY = Study(
    "poincare",
    "Poincare maps: each coordinate against its velocity at t = kT",
    _arguments,
    _run,
    example="halfcar poincare --discard 1600 --points 4300",
)
