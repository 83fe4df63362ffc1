"""Convergence evidence: the paper's quantities at successively tighter tolerances.

The paper says its step size "was verified to ensure no such results were
generated as a result of time discretization". This study shows it for ours:
for DOP853 at a ladder of tolerances (also with the spring crossings' singular terms
subtracted, ``Solver(singular=True)``: method ``dop853 singular``), for Tsit5 at a ladder
of tolerances and for RK4 at a ladder of steps per period,

* ``err_t10``: the trajectory error at t = 10 s against a reference run
  (DOP853, rtol 1e-13) from the same zero initial state;
* ``section_mean``, ``section_std``, ``wasserstein_section``: the chaotic Poincare
  section (by default the last 250 of 1440 periods) of one coordinate. Pointwise it
  cannot converge (the orbit is chaotic, errors grow like exp(lambda t)); its
  distribution must, so we give the Wasserstein-1 distance of the coordinate at the
  section to the reference's, and ``wasserstein_floor``: the same distance
  between two reference runs whose initial states differ by 1e-9, the level a
  converged result cannot beat;
* ``periodic_max_diff``: the pointwise difference of a *periodic* section (at
  parameters given as ``periodic``, e.g. a smaller forcing amplitude), which must converge;
* ``lambda1`` and its standard error: the largest Lyapunov exponent.

The "chaotic section" is in the model's section coordinate by default.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..engine.integrate import Grid, OutputTooLargeError, Segment, check_periods, initial_state, run_segment
from ..engine.lyapunov import check_protocol, lyapunov_spectrum
from ..engine.model import Model
from ..engine.solver import Solver
from ..engine.tables import COUNT, ERROR, ESTIMATE, EXACT, INTEGRATED, Column
from .base import Context, Study, StudyResult, Writer, parse_assignments
from .options import positive_int
from .plotting import log_ticks, new_figure, save

DOP853_RTOLS = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
#: the rungs of DOP853 with the singular terms subtracted (its error control weakens below 1e-7)
SINGULAR_RTOLS = (1e-6, 1e-7, 1e-8, 1e-9)
#: the rungs of Tsit5 (its lower order costs most at tight tolerances)
TSIT5_RTOLS = (1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
RK4_STEPS = (100, 200, 400, 800, 1600)
REFERENCE = Solver("dop853", 1e-13, 1e-15)


def _wasserstein(a: np.ndarray, b: np.ndarray) -> float:
    """The 1-D Wasserstein distance of two samples (scipy.stats, about 0.3 s to import: loaded when used)."""
    from scipy.stats import wasserstein_distance

    return float(wasserstein_distance(a, b))


def convergence_columns(model: Model, coordinate: str) -> dict[str, Column]:
    """What the ladder's columns hold (see the module docstring).

    Parameters
    ----------
    model : Model
        The model.
    coordinate : str
        The section's coordinate.

    Returns
    -------
    dict of str to Column
        By column name.
    """
    unit = model.unit(coordinate)
    mixed = "state units"  # a maximum over the state components, each in its own unit
    return {
        "method": Column(
            "-", "the integrator (dop853, dop853 singular: with Solver(singular=True), tsit5, rk4) or the reference"
        ),
        "rtol": Column("1", "relative tolerance of DOP853 or Tsit5 (atol = rtol / 100)", EXACT),
        "steps_per_period": Column("1", "RK4 steps per forcing period", COUNT, "RK4 steps per period"),
        "wall_s_section": Column("s", "wall time of one section run", ERROR, "wall time of a section run"),
        "rhs_evaluations_section": Column("1", "right-hand-side evaluations of one section run", COUNT),
        "err_t10": Column(mixed, "max |y - y_ref| over the states at t = 10 s (from rest)", ERROR, "error at t = 10 s"),
        "section_mean": Column(unit, f"mean of {coordinate} at the chaotic section", INTEGRATED),
        "section_std": Column(unit, f"standard deviation of {coordinate} at the chaotic section", INTEGRATED),
        "wasserstein_section": Column(
            unit, f"Wasserstein-1 distance of {coordinate} at the section to the reference's", ERROR, "section distance"
        ),
        "wasserstein_floor": Column(
            unit, "the same distance between two reference runs started 1e-9 apart", ERROR, "distance floor"
        ),
        "periodic_max_diff": Column(
            mixed,
            "max pointwise difference of the periodic section to the reference's",
            ERROR,
            "periodic section error",
        ),
        "lambda1": Column("1/s", "largest Lyapunov exponent", ESTIMATE, "λ₁"),
        "lambda1_stderr": Column("1/s", "its standard error (batch means)", ERROR, "λ₁ std. error"),
    }


def _section(
    model: Model, p: Mapping[str, float], solver: Solver, n_periods: int, keep: int, y0: Any = None
) -> tuple[Segment, float]:
    w = model.work(p)
    period = model.forcing_period(p)
    grid = Grid((n_periods - keep + 1) * period, period, keep)
    start = time.perf_counter()
    seg = run_segment(model, w, 0.0, initial_state(model, y0), n_periods * period, solver, period=period, samples=grid)
    return seg, time.perf_counter() - start


def convergence_ladder(
    model: Model,
    params: Mapping[str, float] | None = None,
    *,
    rtols: Sequence[float] = DOP853_RTOLS,
    rk4_steps: Sequence[int] = RK4_STEPS,
    singular_rtols: Sequence[float] = SINGULAR_RTOLS,
    tsit5_rtols: Sequence[float] = TSIT5_RTOLS,
    n_periods: int = 1440,
    keep: int = 250,
    periodic: Mapping[str, float] | None = None,
    lyapunov_periods: int = 1000,
    coordinate: str | None = None,
) -> pd.DataFrame:
    """The ladder: one row per DOP853 and Tsit5 tolerance and RK4 step count, and one for the reference.

    Parameters
    ----------
    model, params
        The model and the (chaotic) parameters.
    rtols, rk4_steps
        DOP853 tolerances (atol = rtol / 100) and RK4 steps per forcing period.
    singular_rtols
        DOP853 tolerances with ``singular=True`` (lambda_1 carries a tangent vector, so its
        rungs integrate as without the terms).
    tsit5_rtols
        Tsit5 tolerances (atol = rtol / 100).
    n_periods, keep
        The section protocol: strobe states of the last ``keep`` of ``n_periods`` periods.
    periodic
        Parameter changes that make the motion periodic (None: no periodic column).
    lyapunov_periods
        Averaging periods of lambda_1 (after 200 transient periods).
    coordinate
        The section's coordinate (default: the model's section coordinate).

    Returns
    -------
    pandas.DataFrame
        The ladder (see the module docstring for the columns).
    """
    p = model.params(params)
    periodic_p = model.params(p, **periodic) if periodic is not None else None
    column = model.state_names.index(coordinate or model.section_coordinate)
    _check_ladder(model, n_periods, keep, lyapunov_periods)  # before any work
    ref = _references(model, p, periodic_p, column, n_periods, keep)
    settings = [Solver("dop853", r, r * 1e-2) for r in rtols]
    settings += [Solver("dop853", r, r * 1e-2, singular=True) for r in singular_rtols]
    settings += [Solver("tsit5", r, r * 1e-2) for r in tsit5_rtols]
    settings += [Solver("rk4", steps_per_period=n) for n in rk4_steps]
    rows = [_rung(model, p, periodic_p, solver, ref, column, n_periods, keep, lyapunov_periods) for solver in settings]
    lam = lyapunov_spectrum(
        model, p, n_transient_periods=200, n_periods=lyapunov_periods, n_exponents=1, solver=REFERENCE
    )
    section = ref["section"][:, column]
    rows.append(
        {
            "method": "reference dop853",
            "rtol": REFERENCE.rtol,
            "steps_per_period": np.nan,
            "wall_s_section": np.nan,
            "rhs_evaluations_section": np.nan,
            "err_t10": 0.0,
            "section_mean": float(section.mean()),
            "section_std": float(section.std()),
            "wasserstein_section": 0.0,
            "wasserstein_floor": ref["floor"],
            "periodic_max_diff": 0.0 if periodic_p is not None else math.nan,
            "lambda1": lam.largest,
            "lambda1_stderr": float(lam.stderr[0]),
        }
    )
    return pd.DataFrame(rows)


def _check_ladder(model: Model, n_periods: int, keep: int, lyapunov_periods: int) -> None:
    """Refuse the ladder's protocol before its references run, naming its own arguments (and options)."""
    try:
        check_periods(n_periods, keep)
    except ValueError as error:
        raise ValueError(
            f"n_periods={n_periods!r} (--section-periods), keep={keep!r} (--keep): keep must be an integer in "
            f"1..n_periods ({error})"
        ) from None
    if int(lyapunov_periods) != lyapunov_periods or lyapunov_periods < 1:
        raise ValueError(f"lyapunov_periods={lyapunov_periods!r} (--lyapunov-periods): must be a positive integer")
    try:
        check_protocol(model, n_transient_periods=200, n_periods=lyapunov_periods, n_exponents=1)
    except OutputTooLargeError as error:
        raise OutputTooLargeError(
            f"lyapunov_periods={lyapunov_periods} (--lyapunov-periods): lambda_1's running estimates would not fit "
            f"in memory; the spectrum says: {error}"
        ) from None


def _references(
    model: Model, p: dict[str, float], periodic_p: dict[str, float] | None, column: int, n_periods: int, keep: int
) -> dict[str, Any]:
    """The reference solver's state at t = 10 s, its sections (chaotic, periodic) and the Wasserstein floor.

    The floor is the distance between the reference's chaotic section and that of a second
    reference run started 1e-9 away: no rung can be told apart from the reference below it.
    """
    period = model.forcing_period(p)
    t10 = run_segment(model, model.work(p), 0.0, initial_state(model, None), 10.0, REFERENCE, period=period).y
    section = _section(model, p, REFERENCE, n_periods, keep)[0].samples
    shifted = np.full(model.n_state, 1e-9)
    floor_section = _section(model, p, REFERENCE, n_periods, keep, y0=shifted)[0].samples
    periodic = _section(model, periodic_p, REFERENCE, n_periods, keep)[0].samples if periodic_p else None
    floor = float(_wasserstein(section[:, column], floor_section[:, column]))
    return {"t10": t10, "section": section, "periodic": periodic, "floor": floor}


def _rung(
    model: Model,
    p: dict[str, float],
    periodic_p: dict[str, float] | None,
    solver: Solver,
    ref: Mapping[str, Any],
    column: int,
    n_periods: int,
    keep: int,
    lyapunov_periods: int,
) -> dict[str, Any]:
    """One row of the ladder: ``solver``'s error at 10 s, its sections against the reference's, lambda_1."""
    period = model.forcing_period(p)
    seg10 = run_segment(model, model.work(p), 0.0, initial_state(model, None), 10.0, solver, period=period)
    section, seconds = _section(model, p, solver, n_periods, keep)
    periodic_diff = math.nan
    if periodic_p is not None:
        periodic_section = _section(model, periodic_p, solver, n_periods, keep)[0].samples
        periodic_diff = float(np.abs(periodic_section - ref["periodic"]).max())
    spectrum = lyapunov_spectrum(
        model, p, n_transient_periods=200, n_periods=lyapunov_periods, n_exponents=1, solver=solver
    )
    th = section.samples[:, column]
    return {
        "method": f"{solver.method} singular" if solver.singular else solver.method,
        "rtol": solver.rtol if solver.method != "rk4" else np.nan,
        "steps_per_period": solver.steps_per_period if solver.method == "rk4" else np.nan,
        "wall_s_section": seconds,
        "rhs_evaluations_section": section.n_rhs,
        "err_t10": float(np.abs(seg10.y - ref["t10"]).max()),
        "section_mean": float(th.mean()),
        "section_std": float(th.std()),
        "wasserstein_section": float(_wasserstein(th, ref["section"][:, column])),
        "wasserstein_floor": ref["floor"],
        "periodic_max_diff": periodic_diff,
        "lambda1": spectrum.largest,
        "lambda1_stderr": float(spectrum.stderr[0]),
    }


def convergence_figure(frame: pd.DataFrame, stem: Path, *, coordinate: str, unit: str = "") -> list[Path]:
    """Error at t = 10 s against cost, the section's distance against its floor, lambda_1 per setting.

    Parameters
    ----------
    frame : pandas.DataFrame
        The ladder's table.
    stem : pathlib.Path
        The figure's path without suffix.
    coordinate : str
        The section coordinate.
    unit : str, optional
        Its unit.

    Returns
    -------
    list of pathlib.Path
        The PNG and PDF written.
    """
    fig, grid = new_figure(1, 3, figsize=(15, 4.2))
    cost, dist, lam = grid[0]
    rows = frame[frame["method"] != "reference dop853"]
    names = [_setting(r) for r in rows.to_dict("records")]
    for method, marker in (("dop853", "o-"), ("dop853 singular", "^-"), ("tsit5", "d-"), ("rk4", "s-")):
        part = rows[rows["method"] == method]
        if part.empty:
            continue
        cost.loglog(part["wall_s_section"], part["err_t10"].clip(lower=1e-16), marker, label=method.upper(), ms=4)
    log_ticks(cost, "x")
    cost.set_xlabel("wall time of one section run [s]")
    cost.set_ylabel("max error at t = 10 s")
    cost.legend(fontsize=8)
    x = np.arange(len(rows))
    dist.semilogy(x, rows["wasserstein_section"].clip(lower=1e-16), "o", color="k")
    dist.axhline(float(frame["wasserstein_floor"].iloc[0]), color="C3", lw=1, label="floor (reference vs 1e-9 shift)")
    log_ticks(dist)
    dist.set_ylabel(f"Wasserstein distance of {coordinate}" + (f" [{unit}]" if unit else ""))
    dist.legend(fontsize=8)
    lam.errorbar(x, rows["lambda1"], yerr=rows["lambda1_stderr"].fillna(0.0), fmt="o", ms=4)
    ref = frame[frame["method"] == "reference dop853"]
    if len(ref):
        lam.axhline(float(ref["lambda1"].iloc[0]), color="C3", lw=1, label="reference")
        lam.legend(fontsize=8)
    lam.set_ylabel(r"$\lambda_1$ [1/s]")
    for ax in (dist, lam):
        ax.set_xticks(x, names, rotation=60, fontsize=7)
    for ax in (cost, dist, lam):
        ax.grid(True, which="both", alpha=0.25)
    fig.suptitle("Convergence ladder: pointwise error, the chaotic section's distribution, lambda_1", fontsize=11)
    fig.tight_layout()
    return save(fig, stem)


def _setting(row: Mapping[str, Any]) -> str:
    """A rung's tick label: RK4 steps per period, or the method (DOP853 S: with the singular terms) and rtol."""
    if row["method"] == "rk4":
        return f"RK4 {int(row['steps_per_period'])}/T"
    prefix = {"dop853 singular": "DOP853 S", "tsit5": "TSIT5"}.get(row["method"], "DOP853")
    return f"{prefix} {row['rtol']:.0e}"


def protocol(
    n_periods: int = 1440,
    keep: int = 250,
    lyapunov_periods: int = 1000,
    periodic: Mapping[str, float] | None = None,
    coordinate: str | None = None,
) -> dict[str, Any]:
    """The ladder's protocol, for the sidecar.

    Parameters
    ----------
    n_periods : int, optional
        Periods of the section runs.
    keep : int, optional
        Section points kept.
    lyapunov_periods : int, optional
        Periods of the exponent estimates.
    periodic : mapping of str to float, optional
        Parameter overrides for the periodic case.
    coordinate : str, optional
        The section coordinate.

    Returns
    -------
    dict
        The protocol.
    """
    return {
        "reference": REFERENCE.as_dict(),
        "section_periods": n_periods,
        "section_keep": keep,
        "section_coordinate": coordinate,
        "periodic_case": dict(periodic) if periodic is not None else None,
        "lyapunov_transient_periods": 200,
        "lyapunov_periods": lyapunov_periods,
        "t_error": 10.0,
    }


def convergence_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path | str,
    *,
    periodic: Mapping[str, float] | None = None,
    coordinate: str | None = None,
    table_format: str = "csv",
    **ladder: Any,
) -> StudyResult:
    """Write ``convergence.csv``: the ladder of :func:`convergence_ladder`.

    Parameters
    ----------
    model, params
        The model and the (chaotic) parameters.
    out
        Output directory.
    periodic, coordinate, **ladder
        Passed to :func:`convergence_ladder`.
    table_format
        ``"csv"`` or ``"parquet"``.

    Returns
    -------
    StudyResult
        Table ``convergence``.
    """
    coordinate = coordinate or model.section_coordinate
    writer = Writer("convergence", model, params, out, table_format)
    frame = convergence_ladder(model, params, periodic=periodic, coordinate=coordinate, **ladder)
    keys = ("n_periods", "keep", "lyapunov_periods")
    writer.table(
        "convergence",
        frame,
        protocol(**{k: ladder[k] for k in keys if k in ladder}, periodic=periodic, coordinate=coordinate),
        columns=convergence_columns(model, coordinate),
    )
    writer.figure(
        convergence_figure(frame, writer.out / "convergence", coordinate=coordinate, unit=model.unit(coordinate))
    )
    return writer.result(table=frame)


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--section-periods", type=positive_int, default=1440, help="forcing periods of each section (default 1440)"
    )
    p.add_argument("--keep", type=positive_int, default=250, help="strobe points kept of each section (default 250)")
    p.add_argument(
        "--lyapunov-periods", type=positive_int, default=1000, help="averaging periods of lambda_1 (default 1000)"
    )
    p.add_argument(
        "--periodic",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="parameter changes that make the motion periodic, for the pointwise column (repeatable; default: none)",
    )


def _run(args: argparse.Namespace, ctx: Context) -> StudyResult:
    periodic = parse_assignments(args.periodic, option="--periodic") if args.periodic else None
    coordinate = ctx.coordinates[0] if ctx.coordinates else None
    return convergence_study(
        ctx.model,
        ctx.params,
        ctx.out,
        periodic=periodic,
        coordinate=coordinate,
        n_periods=args.section_periods,
        keep=args.keep,
        lyapunov_periods=args.lyapunov_periods,
        table_format=ctx.table_format,
    )


STUDY = Study(
    "convergence",
    "the convergence ladder: errors, the chaotic section's distribution and lambda_1 at tighter tolerances",
    _arguments,
    _run,
    example="halfcar convergence --periodic A=0.02",
    print_tables=("convergence",),
)
