"""Periodic branches in one parameter, with Floquet stability and bifurcations; sweep jumps labelled.

The branches come from :func:`analysis.engine.branches.periodic_branches` (shooting and
pseudo-arclength continuation seeded at the attractors). Given a frequency response of the
same parameter, its end states seed more branches, the sweep is drawn under the branches and
each of its jumps is labelled with the nearest located bifurcation.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..engine.branches import periodic_branches
from ..engine.continuation import SHOOTING, Branch, summary_columns, summary_rows
from ..engine.model import Model
from ..engine.orbits import ORBIT_PERIOD
from ..engine.tables import SOLVED, Column, find_table, read_sidecar, read_table
from .base import LOG, Context, Study, StudyResult, Writer, check_not_set
from .frequency_response import jump_table_columns, jump_value_columns, sweep_seeds
from .plotting import label, log_ticks, new_figure, panels, save, symbol

#: Bifurcation markers: colours kept out of the branches' palette (BRANCH_COLORS).
MARKERS = {"fold": ("o", "C1"), "period-doubling": ("s", "C3"), "neimark-sacker": ("^", "k")}
BRANCH_COLORS = ("C0", "C2", "C4", "C9", "C5", "C8", "C6", "C7")


def continuation_table(model: Model, branches: Sequence[tuple[str, Branch]]) -> pd.DataFrame:
    """Tidy rows: one per orbit and one per located bifurcation, with ``max |x|`` of every coordinate.

    Parameters
    ----------
    model : Model
        The model.
    branches : sequence of (str, Branch)
        Labelled branches.

    Returns
    -------
    pandas.DataFrame
        See :func:`analysis.engine.continuation.summary_rows`.
    """
    rows = []
    for name, branch in branches:
        rows += summary_rows(branch, name, model.coordinates, model.state_names)
    param = branches[0][1].param if branches else model.forcing_parameter or model.param_names[0]
    return pd.DataFrame(rows, columns=list(summary_columns(model, param, model.coordinates)))  # also when empty


def continuation_columns(model: Model, param: str) -> dict[str, Column]:
    """What the columns of the continuation table hold.

    Parameters
    ----------
    model : Model
        The model.
    param : str
        The continuation parameter.

    Returns
    -------
    dict of str to Column
        By column name.
    """
    return summary_columns(model, param, model.coordinates)


def labelled_jump_columns(model: Model, param: str) -> dict[str, Column]:
    """What the columns of the labelled jumps (:func:`label_jumps`) hold, beside the continuation table's.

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
    unit = model.parameter(param).unit or "1"
    return {
        **continuation_columns(model, param),
        **jump_value_columns(model, param),
        "coordinates": Column("-", "the coordinates that jump there (space-separated)", label="jumping"),
        f"bifurcation_{param}": Column(unit, f"{param} at the bifurcation", SOLVED, f"{param} at the bifurcation"),
        "bifurcation": Column("-", "the bifurcation nearest the jump, or none within the tolerance"),
    }


def label_jumps(
    jumps: pd.DataFrame, table: pd.DataFrame, *, param: str = "f", tolerance: float = 0.02, unit: str = ""
) -> pd.DataFrame:
    """Each jump of a sweep with the nearest located bifurcation within ``tolerance`` (in ``unit``) of it.

    Parameters
    ----------
    jumps : pandas.DataFrame
        The jump table of a frequency response.
    table : pandas.DataFrame
        The continuation table.
    param : str, optional
        The swept parameter, whose ``<param>_before`` and ``<param>_after`` columns the jumps have.
    tolerance : float, optional
        Farthest bifurcation that explains a jump.
    unit : str, optional
        The parameter's unit, for the labels.

    Returns
    -------
    pandas.DataFrame
        One row per jump (sweep, the parameter on either side, coordinates) with the bifurcation
        that explains it (its value in ``bifurcation_<param>``), or "none within ..."; the sweeps
        in their order, each sweep's jumps in the order the sweep meets them.

    Raises
    ------
    ValueError
        When ``jumps`` has no ``<param>_before, <param>_after`` columns (:func:`jump_table_columns
        <analysis.studies.frequency_response.jump_table_columns>`).
    """
    before, after = jump_table_columns(jumps, param)
    at = f"bifurcation_{param}"
    bif = table[table["bifurcation"].fillna("") != ""]  # read back from CSV, an empty label is NaN
    rows = []
    for (sweep, v_before, v_after), group in jumps.groupby(["sweep", before, after], sort=False):
        lo, hi = sorted((float(v_before), float(v_after)))  # type: ignore[arg-type]
        near = bif[(bif["value"] >= lo - tolerance) & (bif["value"] <= hi + tolerance)]
        row = {"sweep": sweep, before: v_before, after: v_after, "coordinates": " ".join(group["coordinate"])}
        if near.empty:
            within = f"{tolerance:.2g} {unit}".strip()
            row.update(
                {
                    "bifurcation": f"none within {within} (non-periodic motion involved)",
                    at: math.nan,
                    "branch": "",
                }
            )
        else:
            mid = 0.5 * (lo + hi)
            best = near.iloc[int(np.argmin(np.abs(near["value"].to_numpy() - mid)))]
            row.update({"bifurcation": best["bifurcation"], at: best["value"], "branch": best["branch"]})
        rows.append(row)
    labelled = pd.DataFrame(rows)
    if labelled.empty:
        return labelled
    sweep_order = labelled["sweep"].map({name: i for i, name in enumerate(dict.fromkeys(labelled["sweep"]))})
    along_the_sweep = labelled[before] * np.sign(labelled[after] - labelled[before])
    return labelled.iloc[np.lexsort((along_the_sweep, sweep_order))].reset_index(drop=True)


def continuation_figure(
    model: Model,
    table: pd.DataFrame,
    sweep: pd.DataFrame | None,
    stem: Path,
    *,
    param: str,
    coordinates: Sequence[str],
    title: str = "",
    span: tuple[float, float] | None = None,
) -> list[Path]:
    """Branches (stable solid, unstable dashed; bifurcations marked) of each coordinate, over the sweep.

    Parameters
    ----------
    model : Model
        The model (for state names, units and symbols).
    table : pandas.DataFrame
        The continuation table.
    sweep : pandas.DataFrame or None
        A frequency response to draw underneath.
    stem : pathlib.Path
        The figure's path without suffix.
    param : str
        The continuation parameter.
    coordinates : sequence of str
        The coordinates to draw, one panel each.
    title : str, optional
        The figure's title.
    span : (float, float), optional
        The continuation's interval: the x range when neither a branch nor a sweep is drawn.

    Returns
    -------
    list of pathlib.Path
        The PNG and PDF written.
    """
    n = len(coordinates)
    if n <= 3:  # side by side, the key below them
        fig, grid = new_figure(1, n, figsize=(6.0 * n, 5.2), sharex=True, layout="constrained")
        axes = list(grid[0])
    else:
        fig, axes = panels(n, width=6.0, height=4.6, sharex=True, layout="constrained")
    table = table.assign(bifurcation=table["bifurcation"].fillna(""))  # read back from CSV, "" is NaN
    families = list(dict.fromkeys(branch_family(b) for b in table["branch"]))
    colors = {fam: BRANCH_COLORS[i % len(BRANCH_COLORS)] for i, fam in enumerate(families)}
    for ax, coord in zip(axes, coordinates):
        if sweep is not None:
            _draw_sweep(ax, sweep, coord, param)
        _draw_branches(ax, table, coord, colors)
        for fam in families:
            periods = table.loc[table["branch"].map(branch_family) == fam, ORBIT_PERIOD]
            ax.plot([], [], "-", color=colors[fam], lw=1.4, label=family_label(fam, int(periods.iloc[0])))
        for kind, (marker, color) in MARKERS.items():
            b = table[table["bifurcation"] == kind]
            if len(b):  # no key entry for a kind of bifurcation that is not there
                ax.plot(b["value"], b[coord], marker, color=color, ms=6.5, mfc="none", mew=1.6, label=kind, zorder=3)
        ax.set_yscale("log")
        log_ticks(ax)
        if span is not None and table.empty and sweep is None:
            ax.set_xlim(*span)
        ax.set_xlabel(label(param, model.parameter(param).unit))
        ax.set_ylabel(f"max |{symbol(coord)}| over the orbit [{model.unit(coord)}]")
        ax.grid(True, which="both", alpha=0.25)
    ax0 = axes[0]
    ax0.plot([], [], "-", color="0.3", lw=1.4, label="stable")
    ax0.plot([], [], "--", color="0.3", lw=0.9, label="unstable")
    handles, labels_ = ax0.get_legend_handles_labels()
    fig.legend(handles, labels_, loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle(title or "Periodic branches by continuation: stable solid, unstable dashed", fontsize=11)
    return save(fig, stem)


def _draw_sweep(ax: Any, sweep: pd.DataFrame, coord: str, param: str) -> None:
    """The frequency response's up and down sweeps of ``coord``, as grey dots under the branches."""
    ok = sweep[(sweep["status"] == "ok") & (sweep["coordinate"] == coord)]
    for name, color in (("up", "0.45"), ("down", "0.75")):
        g = ok[ok["sweep"] == name]
        ax.plot(g[param], g["max_abs"], ".", ms=2.5, color=color, label=f"sweep {name}", zorder=1)


def _draw_branches(ax: Any, table: pd.DataFrame, coord: str, colors: Mapping[str, Any]) -> None:
    """Each branch of ``coord``: solid between two stable orbits, dashed otherwise, in its family's colour."""
    for name in dict.fromkeys(table["branch"]):
        pts = table[(table["branch"] == name) & (table["bifurcation"] == "")]
        color = colors[branch_family(name)]
        stable = pts["stable"].to_numpy(dtype=bool)
        x, y = pts["value"].to_numpy(), pts[coord].to_numpy()
        for j in range(len(x) - 1):
            both = stable[j] and stable[j + 1]
            ax.plot(x[j : j + 2], y[j : j + 2], "-" if both else "--", color=color, lw=1.4 if both else 0.9, zorder=2)


def branch_family(name: str) -> str:
    """A branch's name without the direction it was continued in from its seed: ``P1-1+`` -> ``P1-1``.

    Parameters
    ----------
    name : str
        The branch name.

    Returns
    -------
    str
        The name of the branch both directions belong to.
    """
    return name[:-1] if name.endswith(("+", "-")) else name


def family_label(family: str, periods: int) -> str:
    """A legend entry for a branch (both directions): ``P2-from-P1-1+-PD1`` -> ``period 2, born at ...``.

    Parameters
    ----------
    family : str
        The name from :func:`branch_family`.
    periods : int
        Its period in forcing periods.

    Returns
    -------
    str
        The legend entry.
    """
    if "-from-" in family:
        parent_branch, _, doubling = family.split("-from-", 1)[1].rpartition("-PD")
        return f"period {periods}, born at period doubling {doubling} of {branch_family(parent_branch)}"
    number = family.split("-", 1)[1] if "-" in family else "1"
    return f"period {periods}, branch {number}"


def branch_label(name: str, periods: int) -> str:
    """A readable legend entry for a branch name such as ``P2-from-P1-1+-PD1+``.

    Parameters
    ----------
    name : str
        The branch name.
    periods : int
        Its period in forcing periods.

    Returns
    -------
    str
        The legend entry.
    """
    direction = "increasing" if name.endswith("+") else "decreasing"
    core = name[:-1]
    if "-from-" in core:
        parent = core.split("-from-", 1)[1]
        parent_branch, _, doubling = parent.rpartition("-PD")
        return f"period {periods}, born at period doubling {doubling} of {parent_branch} ({direction})"
    number = core.split("-", 1)[1] if "-" in core else "1"
    return f"period {periods}, branch {number} ({direction} from its seed)"


def _search_protocol(
    interval: tuple[str, float, float],
    seeds: Sequence[tuple[float, np.ndarray]],
    branches: Sequence[tuple[str, Branch]],
    *,
    seed_spacing: float,
    max_points: int,
    doubled: bool,
) -> dict[str, Any]:
    """The interval, how the branches were searched for and followed, and why each ended (the sidecar's)."""
    param, start, stop = interval
    return {
        "param": param,
        "start": start,
        "stop": stop,
        "shooting": SHOOTING.as_dict(),
        "newton_tol": 1e-9,
        "period_doubled_branches": doubled,
        "seed_spacing": seed_spacing,
        "max_points": max_points,
        "seeds": [v for v, _ in seeds],
        "end_reasons": {label_: b.end_reason for label_, b in branches},
    }


def continuation_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path | str,
    *,
    param: str,
    start: float,
    stop: float,
    coordinates: Sequence[str] | None = None,
    sweep: pd.DataFrame | None = None,
    jumps: pd.DataFrame | None = None,
    states: pd.DataFrame | None = None,
    name: str | None = None,
    title: str = "",
    seed_spacing: float = 0.1,
    max_points: int = 1500,
    period_doubled: bool = True,
    table_format: str = "csv",
) -> StudyResult:
    """Every periodic branch in ``[start, stop]`` with its stability and bifurcations.

    Parameters
    ----------
    model, params
        The model and the parameters held fixed.
    out
        Output directory.
    param, start, stop
        The continuation parameter and its interval.
    coordinates
        Coordinates drawn (default: the model's observed coordinates).
    sweep, jumps, states
        A frequency response of ``param`` (its table, jumps and end states): the end states
        every 0.1 seed more branches, the sweep is drawn under the branches and the jumps
        are labelled with the nearest bifurcation.
    name, title
        Table/figure stem (default ``continuation_<param>``) and figure title.
    seed_spacing
        The sweep's end states are taken every this much of ``param`` as seeds.
    max_points
        Orbits per branch before it ends.
    period_doubled
        Also follow the branches born at period doublings (one level).
    table_format
        ``"csv"`` or ``"parquet"``.

    Returns
    -------
    StudyResult
        Table ``continuation_<param>`` (and ``frequency_response_jumps_labelled`` given jumps).

    Raises
    ------
    ValueError
        Before any branch is computed, for ``jumps`` without the columns of ``param``.
    """
    chosen = model.select(coordinates)
    overlay = _overlay(sweep, jumps, param)  # a jump table without param's columns: refused before any branch
    stem = name or f"continuation_{param}"
    writer = Writer(stem, model, params, out, table_format)
    seeds = _seeds_within(states, model, seed_spacing, param, start, stop)
    branches = periodic_branches(
        model, params, param, start, stop, seeds=seeds, max_points=max_points, period_doubled=period_doubled
    )
    table = continuation_table(model, branches)
    if not branches:  # a result, not a failure: a chaotic car may reach no periodic orbit
        writer.warn(_no_branch(param, start, stop, len(seeds)))
    protocol = _search_protocol(
        (param, start, stop), seeds, branches, seed_spacing=seed_spacing, max_points=max_points, doubled=period_doubled
    )
    writer.table(stem, table, protocol, columns=continuation_columns(model, param))
    labelled = _labelled_jumps(writer, model, table, jumps if overlay is not None else None, param, protocol)
    writer.figure(
        continuation_figure(
            model, table, overlay, writer.out / stem, param=param, coordinates=chosen, title=title, span=(start, stop)
        )
    )
    return writer.result(table=table, labelled=labelled, branches=branches)


def _labelled_jumps(
    writer: Writer, model: Model, table: pd.DataFrame, jumps: pd.DataFrame | None, param: str, protocol: dict[str, Any]
) -> pd.DataFrame | None:
    """The sweep's jumps labelled with the nearest bifurcation, written as ``frequency_response_jumps_labelled``."""
    if jumps is None:
        return None
    labelled = label_jumps(jumps, table, param=param, unit=model.parameter(param).unit)
    writer.table("frequency_response_jumps_labelled", labelled, protocol, columns=labelled_jump_columns(model, param))
    return labelled


def _no_branch(param: str, start: float, stop: float, n_seeds: int) -> str:
    """The warning of a search that found no branch: where it looked."""
    sources = f" and at {n_seeds} end states of a frequency response" if n_seeds else ""
    return (
        f"no periodic branch found in {param} = [{start:g}, {stop:g}]: branches start from the periodic orbits "
        f"that integration reaches at the interval's ends{sources}, so a branch no stable orbit leads to is "
        "not found (the table is empty)"
    )


def _overlay(sweep: pd.DataFrame | None, jumps: pd.DataFrame | None, param: str) -> pd.DataFrame | None:
    """The sweep drawn under the branches (None: none in ``param``), its jumps checked for ``param``'s columns."""
    overlay = sweep if sweep is not None and param in sweep else None
    if jumps is not None and overlay is not None:
        jump_table_columns(jumps, param)
    return overlay


def _seeds_within(
    states: pd.DataFrame | None, model: Model, spacing: float, param: str, start: float, stop: float
) -> list[tuple[float, np.ndarray]]:
    """The frequency response's end states every ``spacing`` of ``param`` in [start, stop], as seeds."""
    seeds = sweep_seeds(states, model, spacing, param=param) if states is not None and param in states else []
    return [(v, y) for v, y in seeds if start <= v <= stop]


#: The tables of a frequency response that :func:`stored_response` reads, by the keyword of
#: :func:`continuation_study` they are passed as.
STORED_RESPONSE = {
    "sweep": "frequency_response",
    "jumps": "frequency_response_jumps",
    "states": "frequency_response_states",
}


def stored_response(
    out: Path, model: Model, params: Mapping[str, float] | None, param: str
) -> dict[str, pd.DataFrame | None]:
    """A frequency response of ``param`` in ``out`` (the command line's: it seeds and underlies the
    branches), when its sidecar says it is of this model with these parameters (``param`` aside).

    Parameters
    ----------
    out : pathlib.Path
        The output directory.
    model : Model
        The model continued.
    params : mapping of str to float or None
        Its parameters.
    param : str
        The continuation parameter (the response swept it: its value there may differ).

    Returns
    -------
    dict
        :data:`STORED_RESPONSE`'s keys to the tables, or to None (none there, or another model's
        or other parameters', which is said in a warning of logger ``analysis.studies``).
    """
    found = {key: find_table(out / stem) for key, stem in STORED_RESPONSE.items()}
    if found["sweep"] is None:
        return dict.fromkeys(STORED_RESPONSE)
    try:
        mismatch = _other_run(read_sidecar(found["sweep"]), model, params, param)
    except (OSError, ValueError) as exc:  # no sidecar, or not JSON: nothing says what it was run with
        mismatch = f"its sidecar cannot be read ({type(exc).__name__}), so nothing says what it was run with"
    if mismatch:
        LOG.warning(
            f"the frequency response in {out} is not used (seeds, sweep drawn, jumps labelled): "
            f"{mismatch}; run frequency-response with this model and these parameters into --out first"
        )
        return dict.fromkeys(STORED_RESPONSE)
    return {key: read_table(path) if path is not None else None for key, path in found.items()}


def _other_run(stored: Mapping[str, Any], model: Model, params: Mapping[str, float] | None, param: str) -> str:
    """How a stored table's sidecar differs from a run of ``model`` at ``params`` (``param`` aside): "" if not."""
    if stored.get("model") != model.name or stored.get("spec_sha256") != model.spec_hash:
        return f"it is of model {stored.get('model')!r}" + (
            " (another spec)" if stored.get("model") == model.name else ""
        )
    now, then = model.params(params), stored.get("parameters", {})
    differ = [
        f"{name} = {then.get(name)!r} there, {value!r} here"
        for name, value in now.items()
        if name != param
        and not (isinstance(then.get(name), float | int) and math.isclose(then[name], value, rel_tol=1e-12))
    ]
    return f"its parameters differ ({'; '.join(differ[:3])}{'; ...' if len(differ) > 3 else ''})" if differ else ""


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--param", default=None, help="continuation parameter (default: the model's forcing frequency)")
    p.add_argument(
        "--start", type=float, default=None, help="lower end, in --param's unit (default: the spec's sweep range)"
    )
    p.add_argument(
        "--stop", type=float, default=None, help="upper end, in --param's unit (default: the spec's sweep range)"
    )


def _run(args: argparse.Namespace, ctx: Context) -> StudyResult:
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
    if not start < stop:
        raise ValueError(f"--start {start:g}, --stop {stop:g}: need --start < --stop")
    stored = stored_response(ctx.out, ctx.model, ctx.params, param)
    return continuation_study(
        ctx.model,
        ctx.params,
        ctx.out,
        param=param,
        start=start,
        stop=stop,
        coordinates=ctx.coordinates,
        table_format=ctx.table_format,
        sweep=stored["sweep"],
        jumps=stored["jumps"],
        states=stored["states"],
    )


STUDY = Study(
    "continuation",
    "periodic branches by shooting and pseudo-arclength continuation, with Floquet stability and bifurcations",
    _arguments,
    _run,
    example="halfcar continuation --param f --start 0.5 --stop 6",
)
