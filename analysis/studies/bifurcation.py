"""Bifurcation diagrams: a coordinate at the Poincare section against a parameter, with lambda_1.

For every value of the parameter the model is integrated from zero initial conditions for
``periods`` forcing periods and the last ``keep`` strobe states are kept (the paper's Figs.
4-6: 1440 and 250). The largest Lyapunov exponent of the same kept window rides along (one
tangent vector on the same trajectory; its first ten periods, in which the vector turns into
the flow, are left out: :data:`analysis.engine.settle.ALIGN_PERIODS`), and the motion of each value is classified as
period-n, chaotic (lambda_1 above three standard errors) or unresolved.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..engine.model import Model
from ..engine.orbits import CHAOTIC, ORBIT_PERIOD, UNRESOLVED, classify_motion, period_of, protocol_shortfalls
from ..engine.settle import ALIGN_PERIODS, CANDIDATE, check_settle, check_window, measure_window, stderr_shortfall
from ..engine.solver import Solver
from ..engine.sweeps import Sweep, linspace, with_columns
from ..engine.tables import COUNT, ERROR, ESTIMATE, EXACT, INTEGRATED, STROBE_INDEX, Column
from .base import Context, Study, StudyResult, Writer, check_not_set
from .options import distance_or_zero, positive_int, solver_arguments, solver_of
from .plotting import label, marker_size, new_figure, robust_limits, save

#: Tolerances of the sweep studies: ten times tighter than the paper's 1e-6; the convergence
#: ladder puts their statistics at the noise floor and periodic points within 1e-7.
SWEEP_SOLVER = Solver("dop853", 1e-7, 1e-9)
#: The sweeps take a stable periodic orbit the transient has settled on to this distance, relative
#: to each state's largest value, instead of integrating the rest (:mod:`analysis.engine.settle`;
#: the bench's ``bench_settle.csv`` measures what it changes).
SETTLE = 1e-6
#: The column that says where a point's window came from (0: integrated; else the period it settled at).
SETTLED_AT = "settled_at"
#: What it holds (in the bifurcation, chaos-map and frequency-response tables).
SETTLED_AT_COLUMN = Column(
    "1",
    "the forcing period after which the measured periods were computed from the stable periodic orbit the run "
    "had settled on (0: every period integrated)",
    COUNT,
)


def bifurcation_columns(model: Model, param: str) -> dict[str, Column]:
    """What the columns of the bifurcation tables hold (the states and ``strobe_index`` are the engine's).

    Parameters
    ----------
    model : Model
        The model.
    param : str
        The parameter varied.

    Returns
    -------
    dict of str to Column
        By column name.
    """
    info = model.parameter(param)
    return {
        "param": Column("-", "the parameter varied"),
        "value": Column(info.unit or "1", f"the value of {param} ({info.description})", EXACT, param),
        # a conversion of an exact value: 12 digits print the degrees that were asked for
        "value_deg": Column("deg", f"the value of {param} in degrees", 12, param),
        "lambda1": Column(
            "1/s",
            f"largest Lyapunov exponent over the kept strobe window after its first {ALIGN_PERIODS} periods (at "
            "most half the window), in which the tangent vector (renormalised every period) turns into the flow",
            ESTIMATE,
            "λ₁",
        ),
        "lambda1_stderr": Column(
            "1/s", "standard error of lambda1 (batch means over 10 blocks)", ERROR, "λ₁ std. error"
        ),
        "section_spread": Column(
            "state units",
            "largest max - min over the kept strobe states, over every state component (each in its own unit)",
            INTEGRATED,
        ),
        "motion": Column(
            "-", "period-<n>; chaotic (lambda1 above three standard errors); quasi-periodic or long period; or failed"
        ),
        SETTLED_AT: SETTLED_AT_COLUMN,
    }


def bifurcation_point(model: Model, params: dict[str, float], protocol: Mapping[str, Any]) -> pd.DataFrame:
    """One value: strobe states of the last ``keep`` of ``periods`` periods (zero start), with lambda_1.

    Parameters
    ----------
    model : Model
        The model.
    params : dict of str to float
        The point's full parameters.
    protocol : mapping
        ``periods``, ``keep``, ``lyapunov``, ``lambda1_align`` (the window's periods lambda_1
        leaves out: :data:`~analysis.engine.settle.ALIGN_PERIODS`), ``settle`` and the solver settings.

    Returns
    -------
    pandas.DataFrame
        One row per kept strobe point, with the point's lambda_1.
    """
    n, keep = int(protocol["periods"]), int(protocol["keep"])
    lyapunov = bool(protocol.get("lyapunov", True))
    window = measure_window(
        model,
        params,
        Solver(**protocol["solver"]),
        periods=n,
        keep=keep,
        y0=protocol.get("y0"),
        lyapunov=lyapunov,
        settle=protocol.get("settle"),
    )
    frame = pd.DataFrame(window.samples, columns=list(model.state_names))
    frame.insert(0, STROBE_INDEX, np.arange(n - keep + 1, n + 1))
    frame[SETTLED_AT] = window.orbit.start if window.orbit is not None else 0
    if lyapunov:
        period = model.forcing_period(params)
        frame["lambda1"], frame["lambda1_stderr"] = window.lambda1(period, align=int(protocol["lambda1_align"]))
    return frame


def bifurcation(
    model: Model,
    base: Mapping[str, float] | None,
    param: str,
    values: Sequence[float],
    *,
    periods: int = 1440,
    keep: int = 250,
    lyapunov: bool = True,
    solver: Solver = SWEEP_SOLVER,
    settle: float | None = SETTLE,
    name: str | None = None,
) -> Sweep:
    """A bifurcation diagram over ``param`` as a sweep (data; :func:`analysis.engine.sweeps.run` runs it).

    Parameters
    ----------
    model, base
        The model and the parameters held fixed (None: defaults).
    param
        The parameter varied.
    values
        Its values (in the parameter's own unit).
    periods, keep
        Forcing periods per value, and how many of the last strobe states are kept.
    lyapunov
        Also compute lambda_1 over the kept window.
    solver
        How to integrate.
    settle
        Take a stable periodic orbit the transient settles on to this relative distance instead
        of integrating the rest (None: integrate every period; see :mod:`analysis.engine.settle`).
    name
        The sweep's name (default ``bifurcation_<param>``).

    Returns
    -------
    Sweep
        One point per value.
    """
    model.parameter(param)
    if not 1 <= keep <= periods:
        raise ValueError(f"keep={keep} (--keep) must be in 1..periods (--periods, {periods})")
    check_window(model, model.params(base), periods, keep, settle)
    protocol = {
        "periods": int(periods),
        "keep": int(keep),
        "lyapunov": bool(lyapunov),
        "lambda1_align": ALIGN_PERIODS if lyapunov else None,
        "solver": solver.as_dict(),
        "y0": None,
        "settle": check_settle(settle),
    }
    return Sweep(
        name or f"bifurcation_{param}",
        model,
        model.params(base),
        {param: tuple(map(float, values))},
        bifurcation_point,
        protocol,
    )


def short_protocol(
    model: Model, base: Mapping[str, float], points: Sequence[Mapping[str, float]], *, periods: int, keep: int
) -> str:
    """Why the protocol is too short in physical time for lambda_1 and the motion labels ("" if it is not).

    The rule (:data:`analysis.engine.orbits.PROTOCOL_RULE`): the discarded transient,
    ``(periods - keep) T``, must last at least 5 relaxation times of the linearisation at rest
    (:func:`~analysis.engine.orbits.relaxation_time`) and the kept window, ``keep T``, at
    least one; otherwise lambda_1 measures the transient from rest (``--set f=1e6`` made every
    value "chaotic" with lambda_1 = 1320 1/s over 1.4 ms). Checked at every point.

    Parameters
    ----------
    model : Model
        The model.
    base : mapping of str to float
        The fixed parameters.
    points : sequence of mapping of str to float
        The swept parameters' values at each point of the sweep.
    periods, keep : int
        Forcing periods per point, and how many are kept.

    Returns
    -------
    str
        The warning, naming the first point that falls short and how many do.
    """
    short: list[tuple[Mapping[str, float], list[str]]] = []
    for point in points:
        try:
            p = model.params(base, **{name: float(v) for name, v in point.items()})
        except ValueError:
            continue  # the point fails and says why
        period = model.forcing_period(p)
        found = protocol_shortfalls(model, p, transient_s=(periods - keep) * period, window_s=keep * period)
        if found:
            short.append((point, found))
    if not short:
        return ""
    point, found = short[0]
    where = ", ".join(f"{name} = {float(v):g}" for name, v in point.items())
    return (
        f"lambda_1 and the motion labels of {len(short)} of {len(points)} points rest on too little physical time "
        f"(at {where}: {'; '.join(found)}, tau being the slowest decay time of the linearisation at "
        "rest): they describe the transient from rest, not the attractor; use more --periods"
    )


def warn_of_short_protocol(
    writer: Writer,
    model: Model,
    base: Mapping[str, float],
    points: Sequence[Mapping[str, float]],
    periods: int,
    keep: int,
    lyapunov: bool = True,
) -> None:
    """Warn, before a sweep that may take hours, of :func:`short_protocol` and of a window with no lambda_1 error.

    Parameters
    ----------
    writer : Writer
        The study's writer (the warnings go into its sidecars).
    model, base, points, periods, keep
        As in :func:`short_protocol`.
    lyapunov : bool, optional
        Whether lambda_1 is computed (else its standard error is not missed).
    """
    short = short_protocol(model, base, points, periods=periods, keep=keep)
    if short:
        writer.warn(short)
    no_error = stderr_shortfall(keep) if lyapunov else ""
    if no_error:
        writer.warn(no_error)


def split_bifurcation(frame: pd.DataFrame, param: str, *, atol: float = 0.0) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The sweep's rows -> (section table ``param, value, strobe_index, states``, per-value lambda_1 table).

    Parameters
    ----------
    frame : pandas.DataFrame
        The sweep's table.
    param : str
        The swept parameter.
    atol : float, optional
        The sweep's absolute tolerance, the finest difference of strobe states
        :func:`~analysis.engine.orbits.period_of` resolves.

    Returns
    -------
    section : pandas.DataFrame
        ``param, value, strobe_index`` and the states.
    per_value : pandas.DataFrame
        One row per value: lambda_1, where the window came from (``settled_at``), the orbit's
        period, motion label, status.
    """
    extra = (param, STROBE_INDEX, "lambda1", "lambda1_stderr", SETTLED_AT, "status", "message")
    states = [c for c in frame.columns if c not in extra]
    section = frame[[param, STROBE_INDEX, *states, "status", "message"]].rename(columns={param: "value"})
    section.insert(0, "param", param)
    section[STROBE_INDEX] = section[STROBE_INDEX].astype("Int64")
    lam_cols = [c for c in ("lambda1", "lambda1_stderr", SETTLED_AT) if c in frame]
    by_value = frame.groupby(param, sort=False, dropna=False)  # a NaN value is a (failed) row too
    per_value = by_value.agg({**{c: "first" for c in lam_cols}, "status": "first", "message": "first"})
    per_value = per_value.reset_index().rename(columns={param: "value"})
    per_value.insert(0, "param", param)
    grouped = by_value[states]
    spread = grouped.max() - grouped.min()
    per_value["section_spread"] = spread.max(axis=1).to_numpy()
    orbit_periods = by_value[states].apply(lambda g: period_of(g.to_numpy(), atol=atol))
    per_value[ORBIT_PERIOD] = orbit_periods.to_numpy()
    if "lambda1" in per_value:
        per_value["motion"] = [
            classify_motion(int(n), lam, se) if status == "ok" else "failed"
            for n, lam, se, status in zip(
                per_value[ORBIT_PERIOD], per_value["lambda1"], per_value["lambda1_stderr"], per_value["status"]
            )
        ]
    return section.reset_index(drop=True), per_value


def _section_panels(axes: Any, model: Model, section: pd.DataFrame, coordinates: Sequence[str], scale: float) -> None:
    """One panel per coordinate: its section points against the value (times ``scale``), failed values in red."""
    ok = section[section["status"] == "ok"]
    x = ok["value"].to_numpy(dtype=float) * scale
    failed = section[section["status"] != "ok"]["value"].to_numpy(dtype=float) * scale
    size = marker_size(len(ok))
    for ax, coord in zip(axes, coordinates):
        y = ok[coord].to_numpy(dtype=float)
        ax.scatter(x, y, s=size, color="k", alpha=0.5 if size < 2 else 0.8, rasterized=True, linewidths=0)
        ax.set_ylabel(label(coord, model.unit(coord)) + " at t = kT")
        _mark_outliers(ax, x, y, ok["value"].to_numpy(), model.unit(coord))
        for v in failed:
            ax.axvline(v, color="C3", lw=0.6)
        ax.grid(True, alpha=0.25)


def bifurcation_figure(
    model: Model,
    section: pd.DataFrame,
    per_value: pd.DataFrame,
    stem: Path,
    *,
    param: str,
    coordinates: Sequence[str],
    degrees: bool = False,
    xlim: tuple[float, float] | None = None,
    title: str = "",
) -> list[Path]:
    """Each chosen coordinate at the Poincare section against the parameter; lambda_1 below them.

    Parameters
    ----------
    model : Model
        The model (for state names, units and symbols).
    section : pandas.DataFrame
        The section table of :func:`split_bifurcation`.
    per_value : pandas.DataFrame
        Its per-value table.
    stem : pathlib.Path
        The figure's path without suffix.
    param : str
        The swept parameter.
    coordinates : sequence of str
        The coordinates to draw, one panel each.
    degrees : bool, optional
        Label the axis in degrees (for an angle).
    xlim : tuple of float, optional
        The parameter axis's range.
    title : str, optional
        The figure's title.

    Returns
    -------
    list of pathlib.Path
        The PNG and PDF written.
    """
    n = len(coordinates)
    has_lambda = "lambda1" in per_value
    ratios = [3.0] * n + ([1.3] if has_lambda else [])
    fig, grid = new_figure(
        len(ratios),
        1,
        figsize=(10, 1.6 + 1.65 * sum(ratios)),
        sharex=True,
        gridspec_kw={"height_ratios": ratios, "hspace": 0.06},
    )
    axes = grid[:, 0]
    scale = 180.0 / math.pi if degrees else 1.0
    ok = section[section["status"] == "ok"]
    _section_panels(axes, model, section, coordinates, scale)
    if len(ok):
        k = ok[STROBE_INDEX].to_numpy()
        axes[0].text(  # right-aligned: the axis' offset text ("1e-10") takes the top left corner
            1.0,
            1.01,
            f"at t = kT: the state once every forcing period T, k = {k.min()} ... {k.max()} periods from rest",
            transform=axes[0].transAxes,
            ha="right",
            va="bottom",
            fontsize=8,
        )
    if has_lambda:
        _lambda_panel(axes[-1], per_value, scale)
    unit = "deg" if degrees else model.parameter(param).unit
    axes[-1].set_xlabel(label(param, unit))
    if xlim is not None:
        axes[0].set_xlim(*xlim)
    axes[0].set_title(title or f"Poincare section against {param}", fontsize=11, pad=16)
    return save(fig, stem)


def _mark_outliers(ax: Any, x: np.ndarray, y: np.ndarray, groups: np.ndarray, unit: str) -> None:
    """Limit the axis to the bulk of the diagram; points beyond it are marked at the edge and counted."""
    lo, hi = robust_limits(y, groups)
    low, high = y < lo, y > hi
    if not (low.any() or high.any()):
        return
    ax.set_ylim(lo, hi)
    for mask, edge, marker in ((low, lo, "v"), (high, hi, "^")):
        if mask.any():
            xs = np.unique(x[mask])
            ax.scatter(xs, np.full(len(xs), edge), marker=marker, s=40, color="C3", clip_on=False, zorder=4)
    far, n_far = y[low | high], len(np.unique(x[low | high]))
    reach = f"{far.min():.3g}" if far.min() == far.max() or not high.any() else f"{far.min():.3g} ... {far.max():.3g}"
    text = f"{n_far} value{'s' if n_far > 1 else ''} off the axis, its points at {reach} {unit}"
    ax.scatter([], [], marker="v", s=40, color="C3", label=text.replace("its", "their") if n_far > 1 else text)
    ax.legend(loc="lower right", fontsize=8)


#: Colours of the motion labels in the lambda_1 panel.
MOTION_STYLE = {
    "periodic": ("C0", "periodic (a period found)"),
    CHAOTIC: ("C3", "chaotic: λ₁ above 3 standard errors"),
    UNRESOLVED: ("0.55", "neither: no period found, λ₁ not above 3 standard errors"),
}


def _lambda_panel(ax: Any, per_value: pd.DataFrame, scale: float) -> None:
    """lambda_1 of each value with +-3 standard errors, coloured by the motion (the rule of classify_motion)."""
    good = per_value[per_value["status"] == "ok"]
    xv = good["value"].to_numpy(dtype=float) * scale
    lam = good["lambda1"].to_numpy(dtype=float)
    err = 3 * good["lambda1_stderr"].fillna(0.0).to_numpy(dtype=float)
    kinds = [
        "periodic" if str(m).startswith("period-") else (str(m) if m in (CHAOTIC, UNRESOLVED) else UNRESOLVED)
        for m in good.get("motion", pd.Series([UNRESOLVED] * len(good)))
    ]
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.plot(xv, lam, "-", color="0.75", lw=0.7, zorder=1)
    size = 2.5 if len(xv) > 100 else 4.5
    for kind, (color, text) in MOTION_STYLE.items():
        sel = np.array([k == kind for k in kinds], dtype=bool)
        if sel.any():
            ax.errorbar(
                xv[sel], lam[sel], yerr=err[sel], fmt="o", ms=size, color=color, ecolor=color,
                elinewidth=0.6, capsize=0, label=text, zorder=3,
            )  # fmt: skip
    ax.set_ylabel(r"$\lambda_1$ [1/s]")
    if np.isfinite(lam).any():  # room above the bars for the key
        top, bottom = max(float(np.nanmax(lam + err)), 0.0), min(float(np.nanmin(lam - err)), 0.0)
        span = (top - bottom) or 1.0  # one value of lambda_1 = 0 without error bars
        ax.set_ylim(bottom - 0.05 * span, top + 0.55 * span)
        ax.legend(loc="upper left", fontsize=7, ncol=3, title="bars: ±3 standard errors", title_fontsize=7)
    ax.grid(True, alpha=0.25)


def _insert_degrees(table: pd.DataFrame) -> None:
    """Insert ``value_deg`` (the angle ``value`` in degrees, to 1e-9 degrees) after ``value``, in place.

    The sweep's values in rad are rounded to 12 significant digits
    (:func:`~analysis.engine.sweeps.linspace`), at most 4e-10 degrees off up to 2 pi: 9 decimals
    give back a grid of whole degrees exactly (90, not 89.9999999997).
    """
    degrees = np.round(np.degrees(table["value"].to_numpy(float)), 9)
    table.insert(list(table.columns).index("value") + 1, "value_deg", degrees)


def _write_tables(
    writer: Writer, model: Model, sweep: Sweep, frame: pd.DataFrame, param: str, *, lyapunov: bool, degrees: bool
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Split a bifurcation sweep's rows into its section and per-value tables, and write both."""
    lam = ["lambda1", "lambda1_stderr"] if lyapunov else []
    frame = with_columns(frame, [param, STROBE_INDEX, *model.state_names, *lam])
    section, per_value = split_bifurcation(frame, param, atol=float(sweep.protocol["solver"]["atol"]))
    if degrees:
        for table in (section, per_value):
            _insert_degrees(table)
    columns = bifurcation_columns(model, param)
    writer.table(sweep.name, section, sweep.protocol, columns=columns)
    writer.table(f"lyapunov_{sweep.name.removeprefix('bifurcation_')}", per_value, sweep.protocol, columns=columns)
    return section, per_value


def bifurcation_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path | str,
    *,
    param: str,
    values: Sequence[float],
    periods: int = 1440,
    keep: int = 250,
    lyapunov: bool = True,
    coordinates: Sequence[str] | None = None,
    degrees: bool = False,
    solver: Solver = SWEEP_SOLVER,
    settle: float | None = SETTLE,
    executor: Any = None,
    progress: bool = True,
    name: str | None = None,
    figure_stem: str | None = None,
    title: str = "",
    xlim: tuple[float, float] | None = None,
    table_format: str = "csv",
) -> StudyResult:
    """Run a bifurcation sweep; write ``<name>.csv``, ``lyapunov_<param>.csv`` and the diagram.

    Parameters
    ----------
    model, params
        The model and the parameters held fixed.
    out
        Output directory.
    param, values
        The parameter varied and its values (in its own unit).
    periods, keep, lyapunov, solver, settle
        The protocol (see :func:`bifurcation`).
    coordinates
        The coordinates drawn at the section (default: the model's section coordinate).
    degrees
        Draw the parameter axis in degrees (for an angle); the tables get a column ``value_deg``.
    executor, progress
        Where the points run; whether to show a progress bar.
    name, figure_stem, title, xlim
        Table and figure names, the figure's title and x range.
    table_format
        ``"csv"`` or ``"parquet"``.

    Returns
    -------
    StudyResult
        Tables ``section`` and ``per_value`` (by their file stems).
    """
    sweep = bifurcation(
        model,
        params,
        param,
        values,
        periods=periods,
        keep=keep,
        lyapunov=lyapunov,
        solver=solver,
        settle=settle,
        name=name,
    )
    writer = Writer(sweep.name, model, sweep.base, out, table_format)
    warn_of_short_protocol(writer, model, sweep.base, [{param: v} for v in values], periods, keep, lyapunov)
    frame = writer.run(sweep, executor=executor, progress=progress)
    section, per_value = _write_tables(writer, model, sweep, frame, param, lyapunov=lyapunov, degrees=degrees)
    chosen = model.select(coordinates) if coordinates else (model.section_coordinate,)
    path = writer.out / (figure_stem or sweep.name)
    writer.figure(
        bifurcation_figure(
            model, section, per_value, path, param=param, coordinates=chosen, degrees=degrees, xlim=xlim, title=title
        )
    )
    return writer.result(section=section, per_value=per_value)


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--param", required=True, help="the parameter varied, e.g. c_r2u or alpha (required; `halfcar info` lists them)"
    )
    p.add_argument(
        "--start",
        type=float,
        help="first value, in --param's unit or in degrees with --degrees (default: the spec's sweep range)",
    )
    p.add_argument(
        "--stop",
        type=float,
        help="last value, in --param's unit or in degrees with --degrees (default: the spec's sweep range)",
    )
    p.add_argument("--num", type=positive_int, default=101, help="number of values, both ends included (default 101)")
    p.add_argument(
        "--degrees",
        action="store_true",
        help="--start/--stop are in degrees, for an angle in rad (default: in --param's own unit)",
    )
    p.add_argument("--periods", type=positive_int, default=1440, help="forcing periods per value (default 1440)")
    p.add_argument("--keep", type=positive_int, default=250, help="last strobe points kept per value (default 250)")
    p.add_argument(
        "--no-lyapunov",
        action="store_true",
        help="skip the largest Lyapunov exponent (default: computed over the kept periods)",
    )
    settle_argument(p)
    solver_arguments(p, SWEEP_SOLVER)


def settle_argument(p: argparse.ArgumentParser) -> None:
    """``--settle``: the sweeps' distance for taking a settled periodic orbit (0: integrate every period).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The study's parser.
    """
    p.add_argument(
        "--settle",
        type=distance_or_zero(CANDIDATE),
        default=SETTLE,
        help=(
            "take a stable periodic orbit the transient settles on to this distance, relative to each state's "
            f"amplitude, instead of integrating the rest; 0 integrates every period (default {SETTLE:g})"
        ),
    )


def sweep_values(
    model: Model,
    param: str,
    start: float | None,
    stop: float | None,
    num: int,
    degrees: bool,
    *,
    flags: tuple[str, str, str, str] = ("--start", "--stop", "--degrees", "--num"),
) -> tuple[float, ...]:
    """The values of a sweep over ``param``: the given interval, or the spec's declared one.

    Parameters
    ----------
    model : Model
        The model.
    param : str
        The parameter.
    start : float or None
        First value (None: the spec's sweep range).
    stop : float or None
        Last value (None: the spec's).
    num : int
        Number of values.
    degrees : bool
        ``start`` and ``stop`` are in degrees (converted to radians); only for a parameter in rad.
    flags : tuple of str, optional
        The command line's names of ``start``, ``stop``, ``degrees`` and ``num``, for the errors.

    Returns
    -------
    tuple of float
        The values.

    Raises
    ------
    ValueError
        With ``degrees`` for a parameter that is not an angle in rad, without ``start`` or
        ``stop`` where the spec declares no range, or for a range that is not one (several
        values of one point, or one value of two ends).
    ParameterError
        When an end of the range is a value the parameter does not allow.
    """
    unit = model.parameter(param).unit
    if degrees and unit != "rad":
        raise ValueError(f"{flags[2]}: {param} is in {unit or 'no unit'}, not an angle in rad")
    declared = model.sweep_range(param)
    if num == 1 and (start is None) != (stop is None):  # one value: the end given
        start = stop = start if start is not None else stop
    if start is None or stop is None:
        if declared is None:
            raise ValueError(
                f"give {flags[0]} and {flags[1]}: model {model.name!r} declares no sweep range for {param!r}"
            )
        scale = 180.0 / math.pi if degrees else 1.0
        start = declared[0] * scale if start is None else start
        stop = declared[1] * scale if stop is None else stop
    factor = math.pi / 180 if degrees else 1.0
    values = linspace(start * factor, stop * factor, num)
    if len(set(values)) != num or (num == 1 and start != stop):
        raise ValueError(
            f"{flags[0]} {start:g}, {flags[1]} {stop:g}, {flags[3]} {num}: several values need two different "
            "ends, and one value one end"
        )
    check_sweep_ends(model, param, values)
    return values


def check_sweep_ends(model: Model, param: str, values: Sequence[float]) -> None:
    """Refuse a sweep whose first or last value the parameter does not allow (frozen, out of range) up front.

    Parameters
    ----------
    model : Model
        The model.
    param : str
        The swept parameter.
    values : sequence of float
        Its values, in order (a range: its ends bound the rest).

    Raises
    ------
    ParameterError
        Naming the parameter, the value and what is allowed (rather than every point failing).
    """
    for value in (values[0], values[-1]) if len(values) else ():
        model.params(None, **{param: value})


def _run(args: argparse.Namespace, ctx: Context) -> StudyResult:
    check_not_set(args.set, [args.param])
    values = sweep_values(ctx.model, args.param, args.start, args.stop, args.num, args.degrees)
    return bifurcation_study(
        ctx.model,
        ctx.params,
        ctx.out,
        param=args.param,
        values=values,
        periods=args.periods,
        keep=args.keep,
        lyapunov=not args.no_lyapunov,
        settle=args.settle or None,
        coordinates=ctx.coordinates,
        degrees=args.degrees,
        executor=ctx.executor,
        progress=ctx.progress,
        solver=solver_of(args, SWEEP_SOLVER),
        table_format=ctx.table_format,
    )


STUDY = Study(
    "bifurcation",
    "bifurcation diagram: a coordinate at the Poincare section against a parameter, with lambda_1",
    _arguments,
    _run,
    example="halfcar bifurcation --param alpha --start 0 --stop 360 --num 361 --degrees",
    parallel=True,
)
