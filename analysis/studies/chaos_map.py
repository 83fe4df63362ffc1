"""Chaos map: the largest Lyapunov exponent and the attractor's period over a plane of two parameters.

For each point of a grid of two parameters, from zero initial conditions: ``periods -
keep`` transient forcing periods, then ``keep`` periods over which the largest Lyapunov
exponent is averaged (one tangent vector on the same trajectory, re-orthonormalised every
period, its first :data:`~analysis.engine.settle.ALIGN_PERIODS` periods left out while it turns
into the flow; its standard error from 10 batch means), the strobe states are taken (for the
period) and the running max ``|x|`` of every coordinate is recorded. The period of the attractor
is that of :func:`analysis.engine.orbits.period_of`: the smallest n with y(k + n) = y(k) at the
section for every kept k, to 1e-3 of each state's largest ``|value|`` and at least the solver's
``atol`` (or a divisor of n that the
window is still converging to), or 0 ("none": quasi-periodic, chaotic or longer than half the
window); the motion is then labelled as in
:func:`analysis.engine.orbits.classify_motion` (chaotic only where lambda_1 exceeds three
standard errors). A point whose transient settles on a stable periodic orbit stops integrating
there, and its window is computed from the orbit (``settle``, :mod:`analysis.engine.settle`);
the column ``settled_at`` says after which period (0: every period integrated).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import numbers
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..engine.integrate import IntegrationError, nudged_start
from ..engine.model import Model
from ..engine.orbits import ORBIT_PERIOD, UNRESOLVED, classify_motion, period_of, same_orbit
from ..engine.settle import ALIGN_PERIODS, Window, check_settle, check_window, measure_window
from ..engine.solver import Solver
from ..engine.sweeps import Sweep, with_columns
from ..engine.tables import COMMON, INTEGRATED, Column
from .base import Context, Study, StudyResult, Writer, check_not_set
from .bifurcation import (
    SETTLE,
    SETTLED_AT,
    SWEEP_SOLVER,
    bifurcation_columns,
    settle_argument,
    sweep_values,
    warn_of_short_protocol,
)
from .options import positive_float, positive_int, solver_arguments, solver_of
from .plotting import label, new_figure, save

#: The period search: the longest period looked for (strobe points of the kept window / 2 at most).
MAX_PERIOD = 32
#: What a second start measures again (:func:`chaos_map`'s ``second_start``), each as ``<name>_second``
#: (and ``max_abs_<coordinate>_second``).
SECOND_RUN = ("lambda1", "lambda1_stderr", "orbit_period", "motion")
#: The second start's verdict: whether it ended elsewhere, how (:func:`start_difference`), and why its run failed.
SECOND_VERDICT = ("start_sensitive", "sensitive_reason", "message_second")
#: A second start's lambda_1 differs from the first's when they are this many combined standard errors apart.
SENSITIVE_ERRORS = 3.0


def chaos_map_point(model: Model, params: dict[str, float], protocol: Mapping[str, Any]) -> dict[str, Any]:
    """One point: lambda_1 with its standard error, the attractor's period, max ``|x|`` of each coordinate.

    Parameters
    ----------
    model : Model
        The model.
    params : dict of str to float
        The point's full parameters.
    protocol : mapping
        ``periods``, ``keep``, ``solver``, ``settle``, ``lambda1_align`` and ``second_start``
        (see :func:`chaos_map`).

    Returns
    -------
    dict
        One-row columns: lambda1, lambda1_stderr, orbit_period, motion, max_abs_<coordinate>,
        settled_at (the period after which the window came from a settled orbit; 0: integrated);
        with ``second_start``, also :func:`second_start_columns`.
    """
    measured = _measure(model, params, protocol, None)
    window = measured.pop("window")
    result: dict[str, Any] = {name: [value] for name, value in measured.items()}
    assert window.maxabs is not None  # max_per_period > 0
    for i, name in enumerate(model.coordinates):
        result[f"max_abs_{name}"] = [float(window.maxabs[i])]
    if protocol.get("second_start") is not None:
        result.update(_second_start(model, params, protocol, measured, window))
    return result


def _second_start(
    model: Model, params: dict[str, float], protocol: Mapping[str, Any], first: Mapping[str, Any], window: Window
) -> dict[str, list]:
    """The second start's columns: its run, and whether it ended elsewhere (a failed run does)."""
    try:
        second = _measure(model, params, protocol, nudged_start(model, float(protocol["second_start"])))
    except IntegrationError as error:  # the first run's results stand; the failure is said
        failed = {"lambda1": math.nan, "lambda1_stderr": math.nan, "orbit_period": 0, "motion": "failed"}
        columns = {f"{name}_second": [failed[name]] for name in SECOND_RUN}
        columns.update({f"max_abs_{c}_second": [math.nan] for c in model.coordinates})
        message = f"{type(error).__name__}: {error}"
        return {**columns, "start_sensitive": [True], "sensitive_reason": ["failed"], "message_second": [message]}
    other = second.pop("window")
    columns = {f"{name}_second": [second[name]] for name in SECOND_RUN}
    assert other.maxabs is not None  # max_per_period > 0
    columns.update({f"max_abs_{c}_second": [float(other.maxabs[i])] for i, c in enumerate(model.coordinates)})
    atol = float(protocol["solver"]["atol"])
    reason = start_difference({**first, "samples": window.samples}, {**second, "samples": other.samples}, atol=atol)
    return {**columns, "start_sensitive": [bool(reason)], "sensitive_reason": [reason], "message_second": [""]}


def _warn_of_failed_second_starts(writer: Writer, table: pd.DataFrame) -> None:
    """Say how many second starts failed (their points keep the first run's results, flagged start-sensitive)."""
    failed = table[table["sensitive_reason"] == "failed"] if "sensitive_reason" in table else table.iloc[:0]
    if len(failed):
        writer.warn(
            f"{len(failed)} of {int((table['status'] == 'ok').sum())} second starts failed "
            f"(first: {failed['message_second'].iloc[0]}); "
            "those points keep the first start's results, flagged start_sensitive with sensitive_reason 'failed' "
            "(a smaller --second-start may stay within the model's range)"
        )


def second_start_columns(model: Model) -> list[str]:
    """The columns a second start adds to the map's table, in order.

    Parameters
    ----------
    model : Model
        The model (its coordinates' ``max_abs_<coordinate>_second``).

    Returns
    -------
    list of str
        The second run's :data:`SECOND_RUN` and amplitudes, then :data:`SECOND_VERDICT`.
    """
    amplitudes = [f"max_abs_{c}_second" for c in model.coordinates]
    return [*(f"{name}_second" for name in SECOND_RUN), *amplitudes, *SECOND_VERDICT]


def start_difference(first: Mapping[str, Any], second: Mapping[str, Any], *, atol: float = 0.0) -> str:
    """How two runs of one point ended on different attractors, as far as their windows tell ("" if not).

    They did when their periods differ (``"period"``; no period, 0, counts as a value, so a
    periodic orbit against a quasi-periodic or chaotic motion counts), when they are periodic
    with one period on two orbits (``"orbit"``;
    :func:`analysis.engine.orbits.same_orbit` is False: coexisting orbits of one period, as on
    the two branches of a hysteresis), or when their lambda_1 are more than
    :data:`SENSITIVE_ERRORS` combined standard errors apart (``"lambda1"``; never when either
    error is NaN, a window under 29 periods). Two chaotic labels that differ
    only in passing the 3-standard-error test are not flagged: the error itself is noisy, and
    near the threshold a label flips between runs on the same attractor.

    Parameters
    ----------
    first, second : mapping
        Each run's ``orbit_period``, ``lambda1``, ``lambda1_stderr`` and ``samples`` (its
        window's strobe states).
    atol : float, optional
        The absolute tolerance the states were integrated to (:func:`period_of`'s floor).

    Returns
    -------
    str
        ``"period"``, ``"orbit"``, ``"lambda1"``, or ``""`` when they agree.
    """
    period = int(first["orbit_period"])
    if period != int(second["orbit_period"]):
        return "period"
    if period > 0 and not same_orbit(first["samples"], second["samples"], period, atol=atol):
        return "orbit"
    apart = abs(float(first["lambda1"]) - float(second["lambda1"]))
    errors = math.hypot(float(first["lambda1_stderr"]), float(second["lambda1_stderr"]))
    return "lambda1" if apart > SENSITIVE_ERRORS * errors else ""


def _measure(model: Model, params: dict[str, float], protocol: Mapping[str, Any], y0: Any) -> dict[str, Any]:
    """The protocol's window from ``y0`` (None: rest), its lambda_1, period and label."""
    n, keep = int(protocol["periods"]), int(protocol["keep"])
    window = measure_window(
        model,
        params,
        Solver(**protocol["solver"]),
        periods=n,
        keep=keep,
        y0=y0,
        max_per_period=16,
        settle=protocol.get("settle"),
        max_period=MAX_PERIOD,
    )
    lam, stderr = window.lambda1(model.forcing_period(params), align=int(protocol["lambda1_align"]))
    orbit = period_of(window.samples, max_period=min(MAX_PERIOD, keep // 2), atol=float(protocol["solver"]["atol"]))
    return {
        "window": window,
        "lambda1": lam,
        "lambda1_stderr": stderr,
        "orbit_period": orbit,
        "motion": classify_motion(orbit, lam, stderr),
        SETTLED_AT: window.orbit.start if window.orbit is not None else 0,
    }


def chaos_map_columns(model: Model, x: str, second_start: float | None = None) -> dict[str, Column]:
    """What the chaos map's measured columns hold (its two parameters and ``orbit_period`` are known already).

    Parameters
    ----------
    model : Model
        The model.
    x : str
        One of its two parameters.
    second_start : float, optional
        The second start's displacement, if the map has one (:func:`second_start_columns`).

    Returns
    -------
    dict of str to Column
        By column name.
    """
    known = bifurcation_columns(model, x)
    columns = {name: known[name] for name in ("lambda1", "lambda1_stderr", "motion", SETTLED_AT)}
    for c in model.coordinates:
        columns[f"max_abs_{c}"] = Column(
            model.unit(c), f"max |{c}| over the kept window (16 samples a forcing period)", INTEGRATED, f"max |{c}|"
        )
    if second_start is not None:
        columns.update(_second_start_descriptions(model, known, columns, second_start))
    return columns


def _second_start_descriptions(
    model: Model, known: Mapping[str, Column], first: Mapping[str, Column], second_start: float
) -> dict[str, Column]:
    """What the second start's columns hold: the first run's columns, from the displaced start."""
    state = ", ".join(f"{n} = {v:.3g}" for n, v in zip(model.state_names, nudged_start(model, second_start)))
    start = f"from rest displaced by {second_start:g} (Euclidean norm, fixed direction: {state})"
    columns = {
        "lambda1_second": dataclasses.replace(known["lambda1"], description=f"lambda1 {start}", label="λ₁, 2nd"),
        "lambda1_stderr_second": dataclasses.replace(
            known["lambda1_stderr"], description="standard error of lambda1_second", label="λ₁ std. error, 2nd"
        ),
        "orbit_period_second": dataclasses.replace(
            COMMON[ORBIT_PERIOD], description=f"orbit_period {start} (0 also when its run failed)", label="period, 2nd"
        ),
        "motion_second": dataclasses.replace(
            known["motion"], description=f"motion {start} (failed: its run failed)", label="motion, 2nd"
        ),
    }
    for c in model.coordinates:
        column = first[f"max_abs_{c}"]
        columns[f"max_abs_{c}_second"] = dataclasses.replace(
            column, description=f"{column.description}, {start}", label=f"max |{c}|, 2nd"
        )
    columns["start_sensitive"] = Column("-", "whether the second start ends elsewhere (sensitive_reason says how)")
    columns["sensitive_reason"] = Column(
        "-",
        "period (another orbit_period, 0 for none), orbit (another orbit of the same period), lambda1 (more than "
        f"{SENSITIVE_ERRORS:g} combined standard errors apart), failed (message_second), or empty: the same",
    )
    columns["message_second"] = Column("-", "why the second start's run failed (empty: it did not)")
    return columns


def chaos_map(
    model: Model,
    base: Mapping[str, float] | None,
    x: str,
    x_values: Sequence[float],
    y: str,
    y_values: Sequence[float],
    *,
    periods: int = 1440,
    keep: int = 250,
    solver: Solver = SWEEP_SOLVER,
    settle: float | None = SETTLE,
    second_start: float | None = None,
    name: str | None = None,
) -> Sweep:
    """The grid ``x_values x y_values`` as a sweep (data; :func:`analysis.engine.sweeps.run` runs it).

    Parameters
    ----------
    model, base
        The model and the parameters held fixed.
    x, x_values, y, y_values
        The two parameters and their values (in their own units).
    periods, keep
        Forcing periods per point, and how many of the last are measured (lambda_1, period, max ``|x|``).
    solver
        How to integrate.
    settle
        Take a stable periodic orbit the transient settles on to this relative distance instead
        of integrating the rest (None: integrate every period; see :mod:`analysis.engine.settle`).
    second_start
        Measure every point a second time from rest displaced by this norm
        (:func:`analysis.engine.integrate.nudged_start`) and flag the points where it ends
        elsewhere (``start_sensitive``, :func:`start_sensitive`): coexisting attractors, or a
        long chaotic transient. It doubles the cost; None (the default) runs each point once.
    name
        The sweep's name (default ``chaos_map_<x>_<y>``).

    Returns
    -------
    Sweep
        One point per pair, ``y`` varying fastest.
    """
    model.parameter(x)
    model.parameter(y)
    if x == y:
        raise ValueError(f"the two parameters of a chaos map must differ, got {x!r} twice")
    if not 2 <= keep <= periods:
        raise ValueError(f"keep={keep} (--keep) must be in 2..periods (--periods, {periods})")
    check_window(model, model.params(base), periods, keep, settle)
    protocol = {
        "periods": int(periods),
        "keep": int(keep),
        "solver": solver.as_dict(),
        "max_period": MAX_PERIOD,
        "settle": check_settle(settle),
        "lambda1_align": ALIGN_PERIODS,
        "second_start": check_second_start(second_start),
    }
    axes = {x: tuple(map(float, x_values)), y: tuple(map(float, y_values))}
    return Sweep(name or f"chaos_map_{x}_{y}", model, model.params(base), axes, chaos_map_point, protocol)


def check_second_start(second_start: float | None) -> float | None:
    """``second_start`` as a float, or None; a ValueError naming it when it is not a positive finite number.

    Parameters
    ----------
    second_start : float or None
        The second start's displacement (:func:`chaos_map`).

    Returns
    -------
    float or None
        The displacement.

    Raises
    ------
    ValueError
        When it is not a positive finite number (a bool or a string neither, as for the
        package's other parameters), naming ``second_start`` and what is allowed.
    """
    if second_start is None:
        return None
    allowed = "a positive finite displacement of the start, or None for one start"
    if not isinstance(second_start, numbers.Real) or isinstance(second_start, bool):
        raise ValueError(f"second_start={second_start!r} must be a number: {allowed}")
    if not (math.isfinite(second_start) and second_start > 0):
        raise ValueError(f"second_start={second_start!r} must be {allowed}")
    return float(second_start)


def second_start_size(text: str) -> float:
    """``--second-start``'s value: a positive number; the error says that omitting the option gives one start.

    Parameters
    ----------
    text : str
        The option's value as given.

    Returns
    -------
    float
        The displacement.

    Raises
    ------
    argparse.ArgumentTypeError
        When it is not a positive finite number.
    """
    try:
        return positive_float(text)
    except argparse.ArgumentTypeError as error:
        raise argparse.ArgumentTypeError(
            f"{error} (omit --second-start to measure each point from rest only)"
        ) from None


def _cell_width(values: np.ndarray) -> float:
    """The typical width of a cell around sorted centres; for one value, 2 % of it (1 at zero)."""
    if len(values) > 1:
        return float(np.median(np.diff(values)))
    return 0.02 * abs(float(values[0])) or 1.0


def _edges(values: np.ndarray) -> np.ndarray:
    """Cell edges around sorted cell centres."""
    if len(values) == 1:
        half = 0.5 * _cell_width(values)
        return np.array([values[0] - half, values[0] + half])
    mid = 0.5 * (values[1:] + values[:-1])
    return np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])


def chaos_map_figure(
    model: Model,
    table: pd.DataFrame,
    stem: Path,
    *,
    x: str,
    y: str,
    x_degrees: bool = False,
    y_degrees: bool = False,
    marks: Sequence[Mapping[str, Any]] = (),
    title: str = "",
    second_start: float | None = None,
) -> list[Path]:
    """lambda_1 as a colour map (diverging, centred on zero), the periods written in.

    Parameters
    ----------
    model : Model
        The model (for units).
    table : pandas.DataFrame
        The map's table (its ``start_sensitive`` points, if any, carry a triangle in a corner).
    stem : pathlib.Path
        Where to save (``.png`` and ``.pdf``).
    x, y : str
        The two parameters.
    x_degrees, y_degrees : bool
        Draw that axis in degrees.
    marks : sequence of mapping
        Drawn on top: ``{"x": value}`` or ``{"y": value}`` for a line, both for a point, with a
        ``"label"`` (values in the parameters' own units).
    title : str
        The figure's title.
    second_start : float, optional
        The map's second start, named in the legend of its flagged points.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    from matplotlib.colors import TwoSlopeNorm

    xs = np.sort(table[x].unique())
    ys = np.sort(table[y].unique())
    sx = 180 / math.pi if x_degrees else 1.0
    sy = 180 / math.pi if y_degrees else 1.0
    lam, orbit = (_on_grid(table, x, y, xs, ys, column) for column in ("lambda1", "orbit_period"))
    finite = lam[np.isfinite(lam)]
    bound = float(np.quantile(np.abs(finite), 0.99)) if finite.size else 1.0
    bound = bound if bound > 0 else 1.0
    fig, axes = new_figure(1, 1, figsize=(11, 7.5), layout="constrained")
    ax = axes[0, 0]
    mesh = ax.pcolormesh(
        _edges(xs * sx),
        _edges(ys * sy),
        np.ma.masked_invalid(lam),
        cmap="RdBu_r",
        norm=TwoSlopeNorm(vcenter=0.0, vmin=-bound, vmax=bound),
        shading="flat",
        rasterized=True,
    )
    unresolved = _hatch_unresolved(ax, table, x, y, xs, ys, sx, sy)
    failed = table[table["status"] != "ok"]
    if len(failed):
        ax.plot(failed[x] * sx, failed[y] * sy, "x", color="k", ms=3, label="failed point")
    flagged = _draw_second_start(ax, table, x, y, xs * sx, ys * sy, sx, sy, second_start)
    fig.colorbar(mesh, ax=ax, label=r"$\lambda_1$ [1/s] (red: > 0, blue: < 0; chaotic: > 3 standard errors)")
    _label_periods(ax, xs * sx, ys * sy, orbit)
    _draw_marks(ax, marks, sx, sy)
    if marks or len(failed) or len(flagged) or unresolved:
        ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    for axis, name, values, degrees in ((ax.xaxis, x, xs * sx, x_degrees), (ax.yaxis, y, ys * sy, y_degrees)):
        _label_axis(axis, model, name, values, degrees)
    ax.set_title(
        title or f"Largest Lyapunov exponent over ({x}, {y}); numbers: the period of a periodic attractor",
        fontsize=11,
    )
    return save(fig, stem)


def _hatch_unresolved(
    ax: Any, table: pd.DataFrame, x: str, y: str, xs: np.ndarray, ys: np.ndarray, sx: float, sy: float
) -> int:
    """Hatch the cells labelled neither periodic nor chaotic (a red one is then chaotic); how many there are."""
    marked = table.assign(_unresolved=(table["motion"] == UNRESOLVED).astype(float)) if "motion" in table else None
    grid = _on_grid(marked, x, y, xs, ys, "_unresolved") if marked is not None else np.zeros((len(ys), len(xs)))
    count = int(np.nansum(grid))
    if count:
        cells = np.ma.masked_where(~(grid > 0), grid)
        ax.pcolor(
            _edges(xs * sx), _edges(ys * sy), cells, hatch="///", facecolor="none", edgecolor="0.3", lw=0.0,
            label=f"hatched: {UNRESOLVED} (no period; " r"$\lambda_1$ not 3 standard errors above 0)",
        )  # fmt: skip
    return count


def _label_axis(axis: Any, model: Model, name: str, values: np.ndarray, degrees: bool) -> None:
    """The parameter's symbol and unit; an axis of one value carries that value as its one tick."""
    if len(values) == 1:
        axis.set_ticks(values)
    axis.set_label_text(label(name, "deg" if degrees else model.parameter(name).unit))


def _draw_second_start(
    ax: Any, table: pd.DataFrame, x: str, y: str, xs: np.ndarray, ys: np.ndarray, sx: float, sy: float, size: Any
) -> pd.DataFrame:
    """A triangle in the upper right corner of each cell where the second start ended elsewhere (beside
    the period written at the centre); the flagged rows."""
    if "start_sensitive" not in table:
        return table[:0]
    flagged = table[table["start_sensitive"].fillna(False).astype(bool)]
    if len(flagged):
        dx, dy = _cell_width(xs), _cell_width(ys)
        where = f"displaced by {size:g} " if size is not None else ""
        ax.plot(
            flagged[x] * sx + 0.3 * dx, flagged[y] * sy + 0.3 * dy, "^", color="k", ms=5,
            label=f"a start {where}ends elsewhere (sensitive_reason)",
        )  # fmt: skip
    return flagged


def _on_grid(table: pd.DataFrame, x: str, y: str, xs: np.ndarray, ys: np.ndarray, column: str) -> np.ndarray:
    """``column`` as a (len(ys), len(xs)) array over the grid, NaN where a point is missing."""
    grid = table.pivot_table(index=y, columns=x, values=column, aggfunc="first").reindex(index=ys, columns=xs)
    return grid.to_numpy(dtype=float)


def _draw_marks(ax: Any, marks: Sequence[Mapping[str, Any]], sx: float, sy: float) -> None:
    """A point for a mark with x and y, a dashed line for one with x or y only (axes scaled by sx, sy)."""
    for mark in marks:
        if "x" in mark and "y" in mark:
            ax.plot(mark["x"] * sx, mark["y"] * sy, "*", color="gold", mec="k", ms=16, label=mark.get("label"))
        elif "x" in mark:
            ax.axvline(mark["x"] * sx, color="k", lw=1.2, ls="--", label=mark.get("label"))
        elif "y" in mark:
            ax.axhline(mark["y"] * sy, color="k", lw=1.2, ls="--", label=mark.get("label"))


def _label_periods(ax: Any, xs: np.ndarray, ys: np.ndarray, orbit: np.ndarray, max_labels: int = 60) -> None:
    """Mark the periodic points: on a coarse grid every periodic cell carries its period; on a
    fine one the regions of periods 1 ... 8 are outlined and labelled where they are large."""
    if orbit.size <= 2500:
        fontsize = 7 if orbit.size <= 900 else 5
        for i, j in np.argwhere(orbit > 0):
            ax.text(xs[j], ys[i], str(int(orbit[i, j])), ha="center", va="center", fontsize=fontsize, color="k")
        return
    for p in (p for p in range(1, 9) if np.any(orbit == p)):
        ax.contour(xs, ys, (orbit == p).astype(float), levels=[0.5], colors="k", linewidths=0.5)
    placed = 0
    for i, j in np.random.default_rng(0).permutation(np.argwhere(orbit > 0)):
        p = int(orbit[i, j])
        block = orbit[max(i - 2, 0) : i + 3, max(j - 2, 0) : j + 3]
        if placed >= max_labels:
            break
        if block.size == 25 and np.all(block == p):
            ax.text(xs[j], ys[i], str(p), ha="center", va="center", fontsize=7, color="k")
            placed += 1


def chaos_map_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path | str,
    *,
    x: str,
    x_values: Sequence[float],
    y: str,
    y_values: Sequence[float],
    periods: int = 1440,
    keep: int = 250,
    solver: Solver = SWEEP_SOLVER,
    settle: float | None = SETTLE,
    second_start: float | None = None,
    x_degrees: bool = False,
    y_degrees: bool = False,
    marks: Sequence[Mapping[str, Any]] = (),
    executor: Any = None,
    progress: bool = True,
    name: str | None = None,
    figure_stem: str | None = None,
    title: str = "",
    table_format: str = "csv",
) -> StudyResult:
    """Run the chaos map over ``x`` and ``y``; write ``chaos_map_<x>_<y>.csv`` and its figure.

    Parameters
    ----------
    model, params
        The model and the parameters held fixed.
    out
        Output directory.
    x, x_values, y, y_values
        The two parameters and their values (in their own units).
    periods, keep, solver, settle, second_start
        The protocol (see :func:`chaos_map`).
    x_degrees, y_degrees
        Draw that axis in degrees (for an angle).
    marks
        Lines and points to mark on the figure (see :func:`chaos_map_figure`).
    executor, progress
        Where the points run; whether to show a progress bar.
    name, figure_stem, title
        Table and figure names and the figure's title.
    table_format
        ``"csv"`` or ``"parquet"``.

    Returns
    -------
    StudyResult
        Table ``chaos_map_<x>_<y>``: ``x``, ``y``, lambda1, lambda1_stderr, orbit_period (0:
        none), motion, max_abs_<coordinate> for every coordinate, settled_at (with
        ``second_start``: :func:`second_start_columns`), status, message.
    """
    protocol: dict[str, Any] = {"periods": periods, "keep": keep, "solver": solver, "settle": settle}
    sweep = chaos_map(model, params, x, x_values, y, y_values, **protocol, second_start=second_start, name=name)
    writer = Writer(sweep.name, model, sweep.base, out, table_format)
    grid = [{x: xv, y: yv} for xv in x_values for yv in y_values]
    warn_of_short_protocol(writer, model, sweep.base, grid, periods, keep)
    table = writer.run(sweep, executor=executor, progress=progress)
    table = with_columns(table, [x, y, *_measured(model, second_start)])  # every point failed: only its rows
    if second_start is not None:
        _warn_of_failed_second_starts(writer, table)
    writer.table(sweep.name, table, sweep.protocol, columns=chaos_map_columns(model, x, second_start))
    path = writer.out / (figure_stem or sweep.name)
    writer.figure(
        chaos_map_figure(
            model,
            table,
            path,
            x=x,
            y=y,
            x_degrees=x_degrees,
            y_degrees=y_degrees,
            marks=marks,
            title=title,
            second_start=second_start,
        )
    )
    return writer.result(table=table, **_counts(table))


def _counts(table: pd.DataFrame) -> dict[str, Any]:
    """The study's counts: of each motion label, and of the points a second start flagged (if any)."""
    counts: dict[str, Any] = {"motion_counts": table["motion"].value_counts().to_dict() if "motion" in table else {}}
    if "start_sensitive" in table:
        counts["start_sensitive"] = int(table["start_sensitive"].fillna(False).astype(bool).sum())
    return counts


def _measured(model: Model, second_start: float | None) -> list[str]:
    """The measured columns of the map's table, in order."""
    coordinates = [f"max_abs_{c}" for c in model.coordinates]
    second = second_start_columns(model) if second_start is not None else []
    return ["lambda1", "lambda1_stderr", "orbit_period", "motion", *coordinates, SETTLED_AT, *second]


def _arguments(p: argparse.ArgumentParser) -> None:
    for axis, default in (("x", "f"), ("y", "alpha")):
        p.add_argument(f"--{axis}", default=default, help=f"the {axis}-axis parameter (default {default})")
        p.add_argument(f"--{axis}-start", type=float, help="first value (default: the spec's sweep range)")
        p.add_argument(f"--{axis}-stop", type=float, help="last value (default: the spec's sweep range)")
        p.add_argument(
            f"--{axis}-num", type=positive_int, default=41, help="number of values, both ends included (default 41)"
        )
        p.add_argument(f"--{axis}-degrees", action="store_true", help="its start/stop are in degrees (an angle in rad)")
    p.add_argument("--periods", type=positive_int, default=1440, help="forcing periods per point (default 1440)")
    p.add_argument(
        "--keep",
        type=positive_int,
        default=250,
        help="of which the last are measured (default 250; lambda_1's standard error needs at least 29)",
    )
    settle_argument(p)
    p.add_argument(
        "--second-start",
        type=second_start_size,
        default=None,
        metavar="SIZE",
        help=(
            "measure every point again from rest displaced by SIZE (the Euclidean norm of the state's displacement, "
            "in the states' own units, along one fixed pseudo-random direction) and flag the points where it ends "
            "elsewhere (start_sensitive; sensitive_reason: another period, another orbit of the same period, "
            "lambda_1 more than 3 combined standard errors apart, or a failed run); doubles the cost "
            "(default: one start)"
        ),
    )
    solver_arguments(p, SWEEP_SOLVER)


def _run(args: argparse.Namespace, ctx: Context) -> StudyResult:
    check_not_set(args.set, [args.x, args.y])
    for axis in ("x", "y"):
        name = getattr(args, axis)
        if name not in ctx.model.param_names:
            raise ValueError(
                f"--{axis} {name}: model {ctx.model.name!r} has no parameter {name!r} (--x and --y default to the "
                f"half-car's f and alpha); its parameters: {', '.join(ctx.model.param_names)}"
            )
    xs, ys = (
        sweep_values(
            ctx.model,
            getattr(args, axis),
            getattr(args, f"{axis}_start"),
            getattr(args, f"{axis}_stop"),
            getattr(args, f"{axis}_num"),
            getattr(args, f"{axis}_degrees"),
            flags=(f"--{axis}-start", f"--{axis}-stop", f"--{axis}-degrees", f"--{axis}-num"),
        )
        for axis in ("x", "y")
    )
    return chaos_map_study(
        ctx.model,
        ctx.params,
        ctx.out,
        x=args.x,
        x_values=xs,
        y=args.y,
        y_values=ys,
        periods=args.periods,
        keep=args.keep,
        settle=args.settle or None,
        second_start=args.second_start,
        x_degrees=args.x_degrees,
        y_degrees=args.y_degrees,
        executor=ctx.executor,
        progress=ctx.progress,
        solver=solver_of(args, SWEEP_SOLVER),
        table_format=ctx.table_format,
    )


STUDY = Study(
    "chaos-map",
    "chaos map: lambda_1 and the attractor's period over a grid of two parameters",
    _arguments,
    _run,
    example="halfcar chaos-map --x f --x-start 2 --x-stop 6 --x-num 161 --y alpha --y-start 0 --y-stop 357.5 --y-num 144 --y-degrees",
    coordinates=False,
    parallel=True,
)
