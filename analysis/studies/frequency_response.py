"""Frequency response: ``max |x|`` of each coordinate as the forcing frequency is swept up and down.

The forcing-frequency parameter (``f`` for the half-car; any parameter with ``--param``) is
stepped over an interval, up and down; each step starts from the previous step's end state
(a :class:`~analysis.engine.sweeps.Continuation`, the two sweeps run in parallel). The
forcing phase is continuous across steps: each dwell is a whole number of periods, so the
forcing is back at phase zero when the frequency changes and the next step restarts its
clock there. The amplitude is ``max |x|`` over the measured part of the dwell, on a grid of
``samples_per_period`` points per period from the dense output. Jumps are amplitude ratios
above 1.4 between neighbouring steps that persist one step further out (:func:`detect_jumps`).

As in the sweeps, a step whose transient settles on a stable periodic orbit (to ``settle`` of
each state's amplitude at the start of the measured periods, :mod:`analysis.engine.settle`)
takes the measured periods from that orbit instead of integrating the rest of the dwell; the
column ``settled_at`` says where (0: every period integrated). A step near a jump, whose
transient has not died out by the start of the measured periods, cannot pass that test and is
integrated in full, so the dwell still decides what the sweep finds there.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..engine.model import Model
from ..engine.settle import check_settle, check_window, measure_window
from ..engine.solver import Solver
from ..engine.sweeps import Continuation, with_columns
from ..engine.tables import COUNT, EXACT, INTEGRATED, Column
from .base import LOG, Context, Study, StudyResult, Writer, check_not_set
from .bifurcation import SETTLE, SETTLED_AT, SETTLED_AT_COLUMN, SWEEP_SOLVER, check_sweep_ends, settle_argument
from .options import non_negative_float, positive_float, positive_int, solver_arguments, solver_of
from .plotting import label, letters, log_ticks, new_figure, panels, save, symbol

#: The jump rule of :func:`detect_jumps`.
JUMP_RULE = {"ratio": 1.4, "persistence": 1.3}


@dataclass(frozen=True)
class Dwell:
    """How long each frequency step lasts: periods, bounded in seconds at low frequency.

    Parameters
    ----------
    transient_periods
        Forcing periods integrated before measuring.
    measure_periods
        Forcing periods over which ``max |x|`` is taken.
    floor_frequency
        Below this forcing frequency (1/period, in Hz), where a response is quasi-static and
        a period-counted dwell would cost thousands of seconds, the dwell lasts as many
        seconds as at ``floor_frequency`` (at least one period each). None (the default): no
        bound, every step gets its periods. A floor is a property of one model's protocol, not
        of the engine: the paper's uses 1 Hz for the half-car's quasi-static end (0.01 Hz),
        and 1 Hz would cut every step of a model forced below it (Ueda's oscillator, at 0.16 Hz).
    samples_per_period
        Grid points per period on which ``max |x|`` is taken.
    """

    transient_periods: int = 80
    measure_periods: int = 20
    floor_frequency: float | None = None
    samples_per_period: int = 64

    def __post_init__(self) -> None:
        if int(self.transient_periods) != self.transient_periods or self.transient_periods < 0:
            raise ValueError(f"transient_periods={self.transient_periods!r}: must be an integer >= 0")
        if int(self.measure_periods) != self.measure_periods or self.measure_periods < 1:
            raise ValueError(f"measure_periods={self.measure_periods!r}: must be an integer >= 1")
        if self.floor_frequency is not None and not (math.isfinite(self.floor_frequency) and self.floor_frequency >= 0):
            raise ValueError(f"floor_frequency={self.floor_frequency!r}: must be >= 0 Hz or None")

    def periods(self, period: float) -> tuple[int, int]:
        """Transient and measured periods at forcing period ``period`` [s].

        Parameters
        ----------
        period : float
            The forcing period [s].

        Returns
        -------
        tuple of int
            (transient, measured) periods.
        """
        floor = self.floor_frequency or 0.0
        scale = min(1.0, 1.0 / (period * floor)) if floor > 0 else 1.0
        transient = max(1, math.floor(self.transient_periods * scale))
        measure = max(1, math.floor(self.measure_periods * scale))
        return transient, measure


def frequency_response_step(
    model: Model, params: dict[str, float], protocol: Mapping[str, Any], carried: Any
) -> tuple[pd.DataFrame, Any]:
    """One frequency: dwell from the carried state; ``max |x|`` and strobe spread over the measured periods.

    Parameters
    ----------
    model : Model
        The model.
    params : dict of str to float
        The step's full parameters.
    protocol : mapping
        The dwell, the solver settings and ``settle`` (None: every period integrated).
    carried : object
        The state carried from the previous step (None: start at rest).

    Returns
    -------
    rows : pandas.DataFrame
        One row per coordinate.
    carried : object
        The end state, for the next step.
    """
    dwell = Dwell(**protocol["dwell"])
    period = model.forcing_period(params)
    n_tr, n_meas = dwell.periods(period)
    y = None if carried is None else np.array(carried["y"], dtype=float)
    window = measure_window(
        model,
        params,
        Solver(**protocol["solver"]),
        periods=n_tr + n_meas,
        keep=n_meas,
        y0=y,
        h=0.0 if carried is None else float(carried["h"]) * 0.5,
        lyapunov=False,
        max_per_period=dwell.samples_per_period,
        settle=protocol.get("settle"),
    )
    coords = model.coordinates
    strobe = np.vstack([window.start, window.samples])  # the measured periods' strobe times, both ends
    spread = strobe.max(axis=0) - strobe.min(axis=0)
    frame = pd.DataFrame(
        {
            "coordinate": list(coords),
            "max_abs": np.asarray(window.maxabs)[: len(coords)],  # max_per_period > 0: amplitudes
            "strobe_spread": spread[: len(coords)],
            "transient_periods": n_tr,
            "measure_periods": n_meas,
            SETTLED_AT: window.orbit.start if window.orbit is not None else 0,
        }
    )
    for name, value in zip(model.state_names, window.end):  # the attractor reached (split off by split_response)
        frame[f"end_{name}"] = value
    return frame, {"y": window.end.tolist(), "h": window.h}


#: The measured columns of a step's rows (:func:`frequency_response_step`), after ``coordinate``.
STEP_COLUMNS = ("max_abs", "strobe_spread", "transient_periods", "measure_periods", SETTLED_AT)


def frequency_values(start: float, stop: float, step: float) -> tuple[float, ...]:
    """``start, start + step, ...`` up to ``stop`` (rounded to 10 decimals), for ``start < stop``.

    Parameters
    ----------
    start : float
        First frequency.
    stop : float
        Last frequency.
    step : float
        Spacing.

    Returns
    -------
    tuple of float
        The values.
    """
    if not (math.isfinite(start) and math.isfinite(stop) and stop > start and step > 0):
        raise ValueError(f"--start {start}, --stop {stop}, --step {step}: need finite start < stop and step > 0")
    n = math.floor((stop - start) / step + 1e-6) + 1  # never beyond stop (by more than 1e-6 of a step)
    if n < 2:
        raise ValueError(
            f"--step {step}: wider than the range --start {start} .. --stop {stop}, which it would cut to one"
        )
    return tuple(round(start + i * step, 10) for i in range(n))


def frequency_response(
    model: Model,
    base: Mapping[str, float] | None,
    values: Sequence[float],
    *,
    param: str | None = None,
    dwell: Dwell = Dwell(),
    solver: Solver = SWEEP_SOLVER,
    settle: float | None = SETTLE,
    name: str = "frequency_response",
    protocol: Mapping[str, Any] | None = None,
) -> Continuation:
    """The up and down sweeps over ``values`` of ``param`` as one continuation (two branches).

    Parameters
    ----------
    model, base
        The model and the parameters held fixed.
    values
        The frequencies, ascending.
    param
        The swept parameter (default: the model's forcing-frequency parameter).
    dwell, solver
        How long each step lasts; how to integrate.
    settle
        Take the measured periods from a stable periodic orbit the transient settles on to this
        distance (relative to each state's amplitude) instead of integrating the rest (None:
        integrate every period; see :mod:`analysis.engine.settle`).
    name
        The sweep's name.
    protocol
        Extra protocol entries recorded with the sweep (e.g. the range it came from).

    Returns
    -------
    Continuation
        Branches ``up`` and ``down``.
    """
    param = param or model.forcing_parameter
    if param is None:
        raise ValueError(f"model {model.name!r} has no single forcing-frequency parameter: give param=")
    model.parameter(param)
    for v in values:  # every step's dwell, before the sweep runs: one error, not one per step
        at = model.params({**(base or {}), param: v})
        n_tr, n_meas = dwell.periods(model.forcing_period(at))
        check_window(model, at, n_tr + n_meas, n_meas, settle)
    full = {"dwell": asdict(dwell), "solver": solver.as_dict(), "settle": check_settle(settle), **(protocol or {})}
    branches = {"up": tuple(values), "down": tuple(reversed(values))}
    return Continuation(name, model, model.params(base), param, branches, frequency_response_step, full)


def split_response(table: pd.DataFrame, param: str = "f") -> tuple[pd.DataFrame, pd.DataFrame]:
    """The sweep's rows -> (the tidy response table, one end state per sweep step).

    Parameters
    ----------
    table : pandas.DataFrame
        The continuation's table.
    param : str, optional
        The swept parameter.

    Returns
    -------
    response : pandas.DataFrame
        ``sweep, param, coordinate, max_abs, ...``.
    states : pandas.DataFrame
        One end state per step.
    """
    ends = [c for c in table.columns if c.startswith("end_")]
    response = table.drop(columns=ends)
    states = table.drop_duplicates(["sweep", param])[["sweep", param, "status", *ends]].rename(
        columns=lambda c: c.removeprefix("end_")
    )
    return response, states.reset_index(drop=True)


def sweep_seeds(
    states: pd.DataFrame, model: Model, spacing: float = 0.1, param: str = "f"
) -> list[tuple[float, np.ndarray]]:
    """End states of the sweeps every ``spacing`` in ``param``: the attractors the sweeps visited.

    Parameters
    ----------
    states : pandas.DataFrame
        :func:`split_response`'s end states.
    model : Model
        The model.
    spacing : float, optional
        Spacing of the seeds in the parameter.
    param : str, optional
        The swept parameter.

    Returns
    -------
    list of (float, numpy.ndarray)
        Parameter value and state.
    """
    ok = states[states["status"] == "ok"]
    names = list(model.state_names)
    picked = ok[np.isclose((ok[param] / spacing) - np.round(ok[param] / spacing), 0.0, atol=1e-6)]
    return [(float(r[param]), r[names].to_numpy(dtype=float)) for _, r in picked.iterrows()]


def detect_jumps(
    table: pd.DataFrame, *, ratio: float = 1.4, persistence: float = 1.3, param: str = "f"
) -> pd.DataFrame:
    """Jumps in the frequency response, scale-free.

    A jump between consecutive steps i and i+1 is an amplitude ratio above ``ratio`` that
    persists: the amplitudes one step further out on either side (i-1 and i+2) still differ
    by more than ``persistence`` in the same direction. Chaotic bands, whose amplitude
    fluctuates from step to step without settling, do not count.

    Parameters
    ----------
    table
        The response table (``sweep``, ``param``, ``coordinate``, ``max_abs``, ``status``).
    ratio, persistence
        The thresholds of the rule.
    param
        The swept parameter's column.

    Returns
    -------
    pandas.DataFrame
        One row per jump: ``sweep, coordinate, <param>_before, <param>_after, amplitude_before,
        amplitude_after`` (:func:`jump_columns`).
    """
    value_before, value_after = jump_columns(param)
    rows = []
    ok = table[table["status"] == "ok"]
    for (sweep, coord), group in ok.groupby(["sweep", "coordinate"], sort=False):
        amp = np.log(np.maximum(group["max_abs"].to_numpy(dtype=float), 1e-300))
        f = group[param].to_numpy()
        for i in range(len(amp) - 1):
            step = amp[i + 1] - amp[i]
            if abs(step) <= math.log(ratio):
                continue
            before, after = amp[max(i - 1, 0)], amp[min(i + 2, len(amp) - 1)]
            if np.sign(after - before) != np.sign(step) or abs(after - before) <= math.log(persistence):
                continue
            rows.append(
                {
                    "sweep": sweep,
                    "coordinate": coord,
                    value_before: f[i],
                    value_after: f[i + 1],
                    "amplitude_before": math.exp(amp[i]),
                    "amplitude_after": math.exp(amp[i + 1]),
                }
            )
    return pd.DataFrame(
        rows, columns=["sweep", "coordinate", value_before, value_after, "amplitude_before", "amplitude_after"]
    )


def jump_columns(param: str) -> tuple[str, str]:
    """The jump table's columns of the swept parameter on either side of a jump: ``<param>_before, <param>_after``.

    Parameters
    ----------
    param : str
        The swept parameter (``f`` for the paper: ``f_before, f_after``).

    Returns
    -------
    tuple of str
        The two column names.

    Raises
    ------
    ValueError
        For a parameter named ``amplitude``, whose names would be those of the amplitude columns.
    """
    if param == "amplitude":
        raise ValueError("param='amplitude': its jump columns would be the amplitude_before/_after of max_abs")
    return f"{param}_before", f"{param}_after"


def jump_table_columns(jumps: pd.DataFrame, param: str) -> tuple[str, str]:
    """The columns of ``param`` in a jump table read back from disk, checked to be there.

    Parameters
    ----------
    jumps : pandas.DataFrame
        A jump table (``frequency_response_jumps``).
    param : str
        The parameter the jumps should be in.

    Returns
    -------
    tuple of str
        ``<param>_before, <param>_after`` (:func:`jump_columns`).

    Raises
    ------
    ValueError
        When the table lacks them (a sweep in another parameter, or a table written before the
        columns were named after the parameter), naming the columns it has.
    """
    before, after = jump_columns(param)
    if not {before, after} <= set(jumps.columns):
        raise ValueError(
            f"the jump table has no columns {before}/{after} of the parameter {param!r}; its columns are "
            f"{', '.join(map(str, jumps.columns))} (re-run the frequency response in {param!r} to write one)"
        )
    return before, after


def jump_value_columns(model: Model, param: str) -> dict[str, Column]:
    """The jump table's two columns of the swept parameter (:func:`jump_columns`), described.

    Parameters
    ----------
    model : Model
        The model (the parameter's unit).
    param : str
        The swept parameter.

    Returns
    -------
    dict of str to Column
        ``<param>_before`` and ``<param>_after``.
    """
    unit = model.parameter(param).unit or "1"
    before, after = jump_columns(param)
    return {
        before: Column(unit, f"{param} on the near side of the jump (the step before it)", EXACT, f"{param} before"),
        after: Column(unit, f"{param} on the far side of the jump (the step after it)", EXACT, f"{param} after"),
    }


def response_columns(model: Model, param: str) -> dict[str, Column]:
    """What the columns of the response, end-state and jump tables hold (states and parameters are the model's).

    Parameters
    ----------
    model : Model
        The model.
    param : str
        The swept parameter.

    Returns
    -------
    dict of str to Column
        By column name.
    """
    before, after = jump_columns(param)

    def per_row(description: str, label: str = "") -> Column:  # in the unit of the row's coordinate
        return Column("", description, INTEGRATED, label, unit_from="coordinate")

    return {
        "coordinate": Column("-", "the coordinate of the row (a state of the model)"),
        "max_abs": per_row(
            "max |coordinate| over the measured periods (dense output, samples_per_period points a period)", "max |x|"
        ),
        "strobe_spread": per_row(
            "max - min of the coordinate at the strobe times t = kT that begin and end the measured periods (0: period-1)"
        ),
        "transient_periods": Column("1", "forcing periods integrated at this step before measuring", COUNT),
        "measure_periods": Column("1", "forcing periods over which max |x| is taken", COUNT),
        SETTLED_AT: SETTLED_AT_COLUMN,
        **jump_value_columns(model, param),
        "amplitude_before": per_row(f"max_abs at {before}", "max |x| before"),
        "amplitude_after": per_row(f"max_abs at {after}", "max |x| after"),
        "dwell_periods": Column("1", "forcing periods per frequency step (transient and measured)", COUNT),
    }


SWEEP_STYLE = {"up": ("-", "C0"), "down": ("--", "C3")}


def frequency_response_figure(
    model: Model,
    table: pd.DataFrame,
    jumps: pd.DataFrame,
    stem: Path,
    *,
    coordinates: Sequence[str],
    param: str = "f",
    title: str = "",
) -> list[Path]:
    """``max |x|`` of each chosen coordinate against the frequency, swept up (solid) and down (dashed).

    Parameters
    ----------
    model : Model
        The model (for state names, units and symbols).
    table : pandas.DataFrame
        The response table.
    jumps : pandas.DataFrame
        Its jumps (marked).
    stem : pathlib.Path
        The figure's path without suffix.
    coordinates : sequence of str
        The coordinates to draw, one panel each.
    param : str, optional
        The swept parameter.
    title : str, optional
        The figure's title.

    Returns
    -------
    list of pathlib.Path
        The PNG and PDF written.
    """
    fig, axes = panels(len(coordinates), width=5.5, height=3.7, sharex=True)
    ok = table[table["status"] == "ok"]
    for ax, coord, letter in zip(axes, coordinates, letters(len(coordinates))):
        for sweep, (style, color) in SWEEP_STYLE.items():
            g = ok[(ok["sweep"] == sweep) & (ok["coordinate"] == coord)]
            ax.plot(g[param], g["max_abs"], style, color=color, lw=1.1, label=f"{param} swept {sweep}")
            marks = jumps[(jumps["sweep"] == sweep) & (jumps["coordinate"] == coord)]
            for i, mid in enumerate(_jump_midpoints(marks, param)):
                ax.axvline(
                    mid,
                    color=color,
                    lw=0.6,
                    alpha=0.4,
                    label=f"jump ({sweep} sweep)" if i == 0 else None,
                )
        ax.set_yscale("log")
        log_ticks(ax)
        ax.set_ylabel(f"max |{symbol(coord)}| [{model.unit(coord)}]")
        ax.set_title(f"({letter}) max |{symbol(coord)}(t)|", fontsize=10)
        ax.grid(True, which="both", alpha=0.25)
        if ax.get_subplotspec().is_last_row():
            ax.set_xlabel(label(param, model.parameter(param).unit))
    entries: dict[str, Any] = {}  # the key of every panel's lines, in the first panel
    for ax in axes:
        for handle, text in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(text, handle)
    axes[0].legend(list(entries.values()), list(entries), loc="best", fontsize=7)
    fig.suptitle(title or f"Frequency response: {param} swept up and down; thin lines mark detected jumps", fontsize=11)
    fig.tight_layout()
    return save(fig, stem)


def _jump_midpoints(jumps: pd.DataFrame, param: str) -> list[float]:
    """Where to mark each jump: halfway between the steps it lies between."""
    before, after = jump_columns(param)
    return (0.5 * (jumps[before] + jumps[after])).tolist()


def dwell_figure(
    model: Model, tables: Mapping[int, pd.DataFrame], stem: Path, *, coordinate: str, param: str = "f"
) -> list[Path]:
    """The frequency response of one coordinate for several dwells (periods per step), stacked.

    Parameters
    ----------
    model : Model
        The model (for state names, units and symbols).
    tables : mapping of int to pandas.DataFrame
        Dwell -> response table.
    stem : pathlib.Path
        The figure's path without suffix.
    coordinate : str
        The coordinate.
    param : str, optional
        The swept parameter.

    Returns
    -------
    list of pathlib.Path
        The PNG and PDF written.
    """
    fig, grid = new_figure(len(tables), 1, figsize=(10, 0.8 + 2.3 * len(tables)), sharex=True, sharey=True)
    axes = grid[:, 0]
    for ax, (dwell, table) in zip(axes, sorted(tables.items())):
        ok = table[(table["status"] == "ok") & (table["coordinate"] == coordinate)]
        jumps = detect_jumps(ok, param=param, **JUMP_RULE)
        for sweep, (style, color) in SWEEP_STYLE.items():
            g = ok[ok["sweep"] == sweep]
            ax.plot(g[param], g["max_abs"], style, color=color, lw=1.0, label=f"swept {sweep}")
            for i, mid in enumerate(_jump_midpoints(jumps[jumps["sweep"] == sweep], param)):
                ax.axvline(mid, color=color, lw=0.6, alpha=0.4, label=f"jump ({sweep} sweep)" if i == 0 else None)
        ax.set_yscale("log")
        ax.set_ylabel(f"max |{symbol(coordinate)}| [{model.unit(coordinate)}]")
        ax.set_title(f"{dwell} forcing periods per step", loc="left", fontsize=9)
        ax.grid(True, which="both", alpha=0.25)
    log_ticks(axes[0])
    axes[0].legend(fontsize=8, loc="upper right", ncol=2)
    fig.suptitle(
        f"max |{coordinate}| for dwells of {min(tables)}-{max(tables)} periods per step; thin lines: detected jumps",
        fontsize=11,
    )
    axes[-1].set_xlabel(label(param, model.parameter(param).unit))
    fig.tight_layout()
    return save(fig, stem)


def bounded_dwell_note(table: pd.DataFrame, dwell: Dwell, param: str) -> str:
    """Which steps the floor frequency shortened, and to how many periods ("" if none).

    Parameters
    ----------
    table : pandas.DataFrame
        The response table (its ``transient_periods`` and ``measure_periods`` columns).
    dwell : Dwell
        The dwell asked for.
    param : str
        The swept parameter.

    Returns
    -------
    str
        The note, naming the range of ``param`` bounded and the fewest periods a step got.
    """
    ok = table[table["status"] == "ok"] if "status" in table else table
    if ok.empty or "measure_periods" not in ok:
        return ""
    short = ok[(ok["transient_periods"] < dwell.transient_periods) | (ok["measure_periods"] < dwell.measure_periods)]
    if short.empty:
        return ""
    least = short.loc[short["measure_periods"].idxmin()]
    return (
        f"below the floor frequency of {dwell.floor_frequency:g} Hz (1/period) a step lasts as long as one there, not "
        f"{dwell.transient_periods} + {dwell.measure_periods} periods: {short[param].nunique()} values of {param} "
        f"({short[param].min():g} to {short[param].max():g}), down to {int(least['transient_periods'])} + "
        f"{int(least['measure_periods'])} at {param} = {least[param]:g} (--floor-frequency 0: no bound)"
    )


def frequency_response_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path | str,
    *,
    values: Sequence[float],
    param: str | None = None,
    dwell: Dwell = Dwell(),
    solver: Solver = SWEEP_SOLVER,
    settle: float | None = SETTLE,
    coordinates: Sequence[str] | None = None,
    executor: Any = None,
    progress: bool = True,
    name: str = "frequency_response",
    figure_stem: str | None = "frequency_response",
    title: str = "",
    protocol: Mapping[str, Any] | None = None,
    table_format: str = "csv",
) -> StudyResult:
    """Sweep the forcing frequency up and down; write the response, its end states and its jumps.

    Parameters
    ----------
    model, params
        The model and the parameters held fixed.
    out
        Output directory.
    values
        The frequencies (ascending), e.g. from :func:`frequency_values`.
    param
        The swept parameter (default: the model's forcing-frequency parameter).
    dwell, solver, settle
        The protocol of each step (:func:`frequency_response`).
    coordinates
        Coordinates tabulated and drawn (default: the model's observed coordinates).
    executor, progress
        Where the two sweeps run; whether to show progress.
    name, figure_stem, title
        Table name, figure file stem (None: no figure) and title.
    protocol
        Extra protocol entries for the sidecars.
    table_format
        ``"csv"`` or ``"parquet"``.

    Returns
    -------
    StudyResult
        Tables ``<name>`` (tidy: sweep, frequency, coordinate, max_abs, ...), ``<name>_states``
        (the end state of every step) and ``<name>_jumps``.
    """
    chosen = model.select(coordinates)
    sweep = frequency_response(
        model, params, values, param=param, dwell=dwell, solver=solver, settle=settle, name=name, protocol=protocol
    )
    jump_columns(sweep.param)  # refused before the sweep runs
    writer = Writer(name, model, sweep.base, out, table_format)
    raw = writer.run(sweep, executor=executor, progress=progress)
    ends = [f"end_{n}" for n in model.state_names]
    raw = with_columns(raw, ["sweep", sweep.param, "coordinate", *STEP_COLUMNS, *ends])
    table, states = split_response(raw, sweep.param)
    table = table[table["coordinate"].isin(chosen) | (table["status"] != "ok")].reset_index(drop=True)
    jumps = detect_jumps(table, param=sweep.param, **JUMP_RULE)
    coarse = coarse_jumps_note(jumps, sweep.param)
    if coarse:
        writer.warn(coarse)
    bounded = bounded_dwell_note(table, dwell, sweep.param)
    if bounded:
        LOG.info(f"{name}: {bounded}")
    columns = response_columns(model, sweep.param)
    note: dict[str, Any] = {"bounded_dwell": bounded} if bounded else {}  # which steps did not get the dwell
    writer.table(name, table, sweep.protocol, columns=columns, **note)
    writer.table(f"{name}_states", states, sweep.protocol, columns=columns, **note)
    writer.table(f"{name}_jumps", jumps, {**sweep.protocol, "jump_rule": JUMP_RULE}, columns=columns, **note)
    if figure_stem:
        writer.figure(
            frequency_response_figure(
                model, table, jumps, writer.out / figure_stem, coordinates=chosen, param=sweep.param, title=title
            )
        )
    return writer.result(table=table, jumps=jumps, states=states, param=sweep.param)


def coarse_jumps_note(jumps: pd.DataFrame, param: str, ratio: float = JUMP_RULE["ratio"]) -> str:
    """Which jumps lie at steps too coarse for the jump rule ("" when none).

    The rule (:func:`detect_jumps`) calls a change of the amplitude by ``ratio`` from one step to
    the next a jump, which presumes steps fine enough that a smooth response changes by less: at a
    step where ``param`` changes by more than ``sqrt(ratio) - 1`` of itself (18 %), a response that
    grows as the parameter's square (a resonance flank, an amplitude proportional to a forcing
    amplitude, squared) changes by ``ratio`` without a jump.

    Parameters
    ----------
    jumps : pandas.DataFrame
        :func:`detect_jumps`' table.
    param : str
        The swept parameter.
    ratio : float, optional
        The rule's amplitude ratio.

    Returns
    -------
    str
        The warning, with how many jumps and the remedy.
    """
    before, after = jump_columns(param)
    a, b = jumps[before].to_numpy(dtype=float), jumps[after].to_numpy(dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        relative = np.abs(b - a) / np.minimum(np.abs(a), np.abs(b))
    coarse = ~(relative <= math.sqrt(ratio) - 1.0)  # a step from or to 0 is infinitely coarse
    if not coarse.any():
        return ""
    return (
        f"{int(coarse.sum())} of the {len(jumps)} jumps lie at steps where {param} changes by more than "
        f"{100 * (math.sqrt(ratio) - 1):.0f} % of itself, over which a smooth response can change by the rule's "
        f"{ratio:g}x: check them against both sweeps, or sweep in finer steps"
    )


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--param", default=None, help="the swept parameter (default: the model's forcing frequency, f for the half-car)"
    )
    p.add_argument(
        "--start",
        type=float,
        default=None,
        help="first frequency, in --param's unit (Hz for f; default: the spec's sweep range)",
    )
    p.add_argument(
        "--stop", type=float, default=None, help="last frequency, in --param's unit (default: the spec's sweep range)"
    )
    p.add_argument(
        "--step", type=positive_float, default=0.01, help="frequency step, in the parameter's unit (default 0.01)"
    )
    p.add_argument("--dwell", type=positive_int, default=100, help="forcing periods per step (default 100)")
    p.add_argument("--measure", type=positive_int, default=20, help="of which the last are measured (default 20)")
    p.add_argument(
        "--floor-frequency",
        type=non_negative_float,
        default=0.0,
        metavar="HZ",
        help="below this forcing frequency (1/period) each step lasts as many seconds as there (default 0: no "
        "bound, every step gets --dwell periods; the paper's protocol uses 1)",
    )
    settle_argument(p)
    solver_arguments(p, SWEEP_SOLVER)


def _run(args: argparse.Namespace, ctx: Context) -> StudyResult:
    if not 1 <= args.measure < args.dwell:
        raise ValueError(f"--measure {args.measure} must be at least 1 and less than --dwell {args.dwell}")
    param = args.param or ctx.model.forcing_parameter
    if param is None:
        raise ValueError(f"model {ctx.model.name!r} has no single forcing-frequency parameter: give --param")
    check_not_set(args.set, [param])
    start, stop = args.start, args.stop
    if start is None or stop is None:
        declared = ctx.model.sweep_range(param)
        if declared is None:
            raise ValueError(f"give --start and --stop: model {ctx.model.name!r} declares no sweep range for {param!r}")
        start = declared[0] if start is None else start
        stop = declared[1] if stop is None else stop
    dwell = Dwell(args.dwell - args.measure, args.measure, args.floor_frequency or None)
    values = frequency_values(start, stop, args.step)
    check_sweep_ends(ctx.model, param, values)
    return frequency_response_study(
        ctx.model,
        ctx.params,
        ctx.out,
        values=values,
        param=param,
        dwell=dwell,
        settle=args.settle or None,
        coordinates=ctx.coordinates,
        executor=ctx.executor,
        progress=ctx.progress,
        protocol={"f_start": start, "f_stop": stop, "f_step": args.step},
        solver=solver_of(args, SWEEP_SOLVER),
        table_format=ctx.table_format,
    )


STUDY = Study(
    "frequency-response",
    "frequency response: max |x| with the forcing frequency swept up and down, and its jumps",
    _arguments,
    _run,
    example="halfcar frequency-response --start 3 --stop 5 --step 0.02 --coordinate x_b --coordinate theta",
    parallel=True,
    print_tables=("frequency_response_jumps",),
)
