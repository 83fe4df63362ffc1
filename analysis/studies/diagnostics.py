"""Time-series diagnostics of a simulated motion, beside the exact Lyapunov exponent.

Each chosen coordinate is sampled on a uniform grid after a transient (the paper's Section 3:
every 0.0043 s, 10^5 samples after 1600 cycles); per coordinate: the embedding delay (first
minimum of the average mutual information), the embedding dimension (false nearest
neighbours), the correlation dimension D2 (Grassberger-Procaccia) and the largest exponent by
Wolf et al. and by Rosenstein et al. (:mod:`analysis.engine.timeseries`). The exact largest
exponent and the Kaplan-Yorke dimension of the variational spectrum stand beside them.
Reference values (e.g. a paper's) can be given per coordinate and are tabulated and drawn.
"""

from __future__ import annotations

import argparse
import contextlib
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..engine import timeseries as ts
from ..engine.lyapunov import LyapunovSpectrum, lyapunov_spectrum
from ..engine.model import Model
from ..engine.solver import DEFAULT, Solver
from ..engine.tables import COUNT, ERROR, ESTIMATE, EXACT, INTEGRATED, Column
from ..engine.workers import process_pool
from .base import Context, Study, StudyResult, Writer
from .options import count, positive_float, positive_int, solver_arguments, solver_of
from .plotting import log_ticks, new_figure, save
from .time_history import time_history


@dataclass(frozen=True)
class SeriesProtocol:
    """Sampling (the paper's: 0.0043 s, 10^5 samples after 1600 cycles) and estimator settings.

    Parameters
    ----------
    discard_periods, dt, samples
        Transient [forcing periods], sampling interval [s] and number of samples.
    max_lag
        Largest lag [samples] of the mutual information.
    max_dim, fnn_threshold
        Largest embedding dimension tried; false-nearest-neighbour fraction that is enough.
    d2_reference_points
        Reference points of the correlation sum.
    rosenstein_horizon_s
        How far Rosenstein's divergence curve is followed [s].
    """

    discard_periods: int = 1600
    dt: float = 0.0043
    samples: int = 100_000
    max_lag: int = 400
    max_dim: int = 10
    fnn_threshold: float = 0.01
    d2_reference_points: int = 5000
    rosenstein_horizon_s: float = 10.0


def diagnose(series: np.ndarray, protocol: Mapping[str, Any]) -> dict[str, Any]:
    """Delay (AMI), dimension (FNN), D2, Wolf and Rosenstein exponents of one series.

    D2, Wolf's and Rosenstein's estimates are each computed on their own: one that finds too
    little in the series (:class:`~analysis.engine.timeseries.TooLittleData`: no scaling
    region, no neighbour, a series shorter than the horizon) is left out, its reason recorded,
    and the others stand.

    Parameters
    ----------
    series : numpy.ndarray
        One coordinate's samples.
    protocol : mapping
        Sampling interval and estimator settings.

    Returns
    -------
    dict
        The numbers and the curves behind them (``d2``, ``wolf``, ``rosenstein``: None for an
        estimate that found nothing), ``dt``, ``estimates`` (those three names) and
        ``failures``: estimate -> why it found nothing.
    """
    p = SeriesProtocol(**protocol)
    ami = ts.mutual_information(series, p.max_lag)
    delay = ts.first_minimum(ami)
    fnn = ts.false_nearest_neighbours(series, delay, p.max_dim)
    dim = ts.embedding_dimension(fnn, p.fnn_threshold)
    estimates: dict[str, Callable[[], Any]] = {
        "d2": lambda: ts.correlation_dimension(series, dim, delay, n_reference=p.d2_reference_points),
        "wolf": lambda: ts.wolf_lyapunov(series, p.dt, dim, delay),
        "rosenstein": lambda: ts.rosenstein_lyapunov(
            series, p.dt, dim, delay, horizon=round(p.rosenstein_horizon_s / p.dt), n_reference=2000
        ),
    }
    result: dict[str, Any] = {"ami": ami, "delay": delay, "fnn": fnn, "dim": dim, "dt": p.dt}
    result.update(estimates=tuple(estimates), failures={})
    for name, estimate in estimates.items():
        try:
            result[name] = estimate()
        except ts.TooLittleData as error:  # the other estimates stand
            result[name] = None
            result["failures"][name] = error.reason  # not the API's remedy: the study's callers give samples
    return result


def sample_series(
    model: Model, params: Mapping[str, float] | None, protocol: SeriesProtocol, solver: Solver | None = None
) -> pd.DataFrame:
    """The sampled motion (``t`` and every state) the diagnostics are computed from.

    Parameters
    ----------
    model : Model
        The model.
    params : mapping of str to float or None
        Its parameters.
    protocol : SeriesProtocol
        Discarded periods, sampling interval, number of samples.
    solver : Solver or None
        How to integrate (default :data:`analysis.engine.solver.DEFAULT`).

    Returns
    -------
    pandas.DataFrame
        ``t`` and every state.
    """
    return time_history(
        model,
        params,
        discard_periods=protocol.discard_periods,
        duration=(protocol.samples - 1) * protocol.dt,
        dt=protocol.dt,
        solver=solver,
    )


def diagnostics_columns(reference_name: str = "reference") -> dict[str, Column]:
    """What the columns of the diagnostics table and its supporting curves hold.

    Parameters
    ----------
    reference_name : str, optional
        The reference columns' infix (see :func:`diagnostics_table`).

    Returns
    -------
    dict of str to Column
        By column name.
    """

    def per_row(description: str, label: str = "") -> Column:  # in the unit of the row's coordinate
        return Column("", description, ESTIMATE, label, unit_from="coordinate")

    return {
        "coordinate": Column("-", "the coordinate whose sampled series the row is about"),
        "delay_samples": Column(
            "1", "embedding delay: first minimum of the average mutual information", COUNT, "delay (samples)"
        ),
        "delay_s": Column("s", "the embedding delay in seconds", EXACT, "delay"),
        "embedding_dim": Column(
            "1", "embedding dimension: false nearest neighbours below the threshold", COUNT, "embedding dimension"
        ),
        f"d2_{reference_name}": Column(
            "1", f"correlation dimension D2 given by the {reference_name}", EXACT, f"D2, {reference_name}"
        ),
        "d2": Column(
            "1", "correlation dimension D2 (Grassberger-Procaccia): slope of log C(r) in the fit", ESTIMATE, "D2"
        ),
        "d2_error": Column("1", "standard error of the slope of D2's fit", ERROR, "D2 std. error"),
        "d2_fit_r_min": per_row("smallest radius r of D2's scaling region", "D2 fit from r"),
        "d2_fit_r_max": per_row("largest radius r of D2's scaling region", "D2 fit to r"),
        f"lambda_{reference_name}_bits": Column(
            "bit/s",
            f"largest Lyapunov exponent given by the {reference_name} (Wolf et al.)",
            EXACT,
            f"λ₁, {reference_name}",
        ),
        "lambda_wolf_bits": Column(
            "bit/s", "largest Lyapunov exponent of the series by Wolf et al.", ESTIMATE, "λ₁ Wolf"
        ),
        "wolf_replacements": Column(
            "1", "replacements of the neighbour in Wolf's algorithm", COUNT, "Wolf replacements"
        ),
        "lambda_rosenstein_bits": Column(
            "bit/s", "largest Lyapunov exponent of the series by Rosenstein et al.", ESTIMATE, "λ₁ Rosenstein"
        ),
        "lambda_exact_bits": Column(
            "bit/s",
            "largest Lyapunov exponent from the variational equations (the same for every coordinate)",
            INTEGRATED,
            "λ₁ exact",
        ),
        "lambda_exact_stderr_bits": Column("bit/s", "its standard error (batch means)", ERROR, "λ₁ exact std. error"),
        "kaplan_yorke": Column(
            "1", "Kaplan-Yorke dimension of the exact spectrum (of the flow)", INTEGRATED, "Kaplan-Yorke dimension"
        ),
        "status": Column("-", "ok, or partial: an estimate found nothing to fit, its columns are empty (see message)"),
        "message": Column("-", "each estimate that found nothing to fit, and why (empty when ok)"),
        "lag_samples": Column("1", "lag in samples", COUNT),
        "ami_nats": Column("nat", "average mutual information between the series and itself lagged", ESTIMATE),
        "r": per_row("radius: distance in the delay embedding (maximum norm)"),
        "correlation_sum": Column("1", "correlation sum C(r): fraction of point pairs closer than r", ESTIMATE),
        "local_slope": Column("1", "d log C / d log r between neighbouring radii", ESTIMATE),
        "in_fit": Column("-", "whether r lies in the fitted scaling region"),
        "reference_points": Column(
            "1", "reference points behind C(r) (fewer at the saturated radii, which are never fitted)", COUNT
        ),
        "evolution": Column("1", "evolution step of Wolf's algorithm", COUNT),
        "lambda_bits": Column("bit/s", "Wolf's running estimate after this many evolutions", ESTIMATE),
        "t": Column("s", "time since the pairs of nearest neighbours started", EXACT),
        "mean_log_divergence": Column(
            "1", "mean over reference points of ln d(t), d the neighbours' distance in the coordinate's unit", ESTIMATE
        ),
    }


def diagnostics_table(
    results: Mapping[str, dict[str, Any]],
    exact: LyapunovSpectrum,
    reference: Mapping[str, Mapping[str, float]] | None = None,
    reference_name: str = "reference",
) -> pd.DataFrame:
    """One row per coordinate: delay, dimension, D2, Wolf and Rosenstein exponents, the exact one.

    ``reference`` maps a coordinate to ``{"d2": ..., "lambda_bits": ...}``; those values appear
    as columns ``d2_<reference_name>`` and ``lambda_<reference_name>_bits``.

    Parameters
    ----------
    results : mapping of str to dict
        Coordinate -> :func:`diagnose`'s result.
    exact : LyapunovSpectrum
        The exact spectrum at the same point.
    reference : mapping, optional
        Published values per coordinate.
    reference_name : str, optional
        Their columns' infix.

    Returns
    -------
    pandas.DataFrame
        The table.
    """
    nan = math.nan
    rows = []
    for coord, r in results.items():
        ref = (reference or {}).get(coord, {})
        d2, wolf, ros = r["d2"], r["wolf"], r["rosenstein"]
        row: dict[str, Any] = {
            "coordinate": coord,
            "delay_samples": r["delay"],
            "delay_s": r["delay"] * r["dt"],
            "embedding_dim": r["dim"],
        }
        if reference is not None:
            row[f"d2_{reference_name}"] = ref.get("d2", nan)
        row.update(
            {"d2": d2.d2, "d2_error": d2.error, "d2_fit_r_min": d2.fit_range[0], "d2_fit_r_max": d2.fit_range[1]}
            if d2 is not None
            else dict.fromkeys(("d2", "d2_error", "d2_fit_r_min", "d2_fit_r_max"), nan)
        )
        if reference is not None:
            row[f"lambda_{reference_name}_bits"] = ref.get("lambda_bits", nan)
        row.update(
            {
                "lambda_wolf_bits": wolf.bits_per_second if wolf is not None else nan,
                "wolf_replacements": wolf.replacements if wolf is not None else pd.NA,
                "lambda_rosenstein_bits": ros.bits_per_second if ros is not None else nan,
                "lambda_exact_bits": float(exact.bits_per_second[0]),
                "lambda_exact_stderr_bits": float(exact.stderr_bits[0]),
                "kaplan_yorke": exact.kaplan_yorke,
                "status": "partial" if r["failures"] else "ok",
                "message": "; ".join(f"{name}: {why}" for name, why in r["failures"].items()),
            }
        )
        rows.append(row)
    table = pd.DataFrame(rows)
    table["wolf_replacements"] = table["wolf_replacements"].astype("Int64")
    return table


#: The columns of each supporting table of :func:`supporting_tables`.
SUPPORT_COLUMNS = {
    "timeseries_ami": ("coordinate", "lag_samples", "ami_nats"),
    "timeseries_correlation_sum": ("coordinate", "r", "correlation_sum", "local_slope", "in_fit", "reference_points"),
    "timeseries_wolf": ("coordinate", "evolution", "lambda_bits"),
    "timeseries_rosenstein": ("coordinate", "t", "mean_log_divergence"),
}


def supporting_tables(results: Mapping[str, dict[str, Any]]) -> dict[str, pd.DataFrame]:
    """The curves behind the table: AMI, correlation sums, Wolf's running estimate, Rosenstein's divergence.

    Parameters
    ----------
    results : mapping of str to dict
        Coordinate -> :func:`diagnose`'s result.

    Returns
    -------
    dict of str to pandas.DataFrame
        Table stem -> tidy table, each of :data:`SUPPORT_COLUMNS` (with no rows for an estimate that
        found nothing for any coordinate: a run into the same directory replaces every file).
    """
    frames = {
        "timeseries_ami": [
            pd.DataFrame({"coordinate": c, "lag_samples": np.arange(len(r["ami"])), "ami_nats": r["ami"]})
            for c, r in results.items()
        ],
        "timeseries_correlation_sum": [
            pd.DataFrame(
                {
                    "coordinate": c,
                    "r": r["d2"].radii,
                    "correlation_sum": r["d2"].correlation_sum,
                    "local_slope": r["d2"].local_slopes,
                    "in_fit": (r["d2"].radii >= r["d2"].fit_range[0]) & (r["d2"].radii <= r["d2"].fit_range[1]),
                    "reference_points": r["d2"].reference_points,
                }
            )
            for c, r in results.items()
            if r["d2"] is not None
        ],
        "timeseries_wolf": [
            pd.DataFrame(
                {
                    "coordinate": c,
                    "evolution": np.arange(1, len(r["wolf"].history) + 1),
                    "lambda_bits": r["wolf"].history,
                }
            )
            for c, r in results.items()
            if r["wolf"] is not None
        ],
        "timeseries_rosenstein": [
            pd.DataFrame(
                {
                    "coordinate": c,
                    "t": r["rosenstein"].times,
                    "mean_log_divergence": r["rosenstein"].mean_log_divergence,
                }
            )
            for c, r in results.items()
            if r["rosenstein"] is not None
        ],
    }
    return {
        name: pd.concat(parts, ignore_index=True) if parts else pd.DataFrame({c: [] for c in SUPPORT_COLUMNS[name]})
        for name, parts in frames.items()
    }


def _reference_value(table: pd.DataFrame, coord: str, column: str) -> float | None:
    if column not in table:
        return None
    value = table.loc[table["coordinate"] == coord, column]
    return float(value.iloc[0]) if len(value) and np.isfinite(value.iloc[0]) else None


def diagnostics_figures(
    results: Mapping[str, dict[str, Any]],
    table: pd.DataFrame,
    out: Path,
    dt: float,
    reference_name: str = "reference",
    units: Mapping[str, str] | None = None,
) -> list[Path]:
    """Correlation sums with the fitted region, AMI, Wolf's and Rosenstein's estimates.

    Parameters
    ----------
    results : mapping of str to dict
        Coordinate -> :func:`diagnose`'s result.
    table : pandas.DataFrame
        :func:`diagnostics_table`'s result.
    out : pathlib.Path
        Output directory.
    dt : float
        Sampling interval [s].
    reference_name : str, optional
        The reference columns' infix.
    units : mapping of str to str, optional
        Each coordinate's unit (the unit of the radius r of its correlation sum).

    Returns
    -------
    list of pathlib.Path
        The PNG and PDF written.
    """
    return [
        *_correlation_sums_figure(results, table, out, reference_name, units),
        *_mutual_information_figure(results, out, dt),
        *_lyapunov_estimates_figure(results, table, out, reference_name),
    ]


def _correlation_sums_figure(
    results: Mapping[str, dict[str, Any]],
    table: pd.DataFrame,
    out: Path,
    reference_name: str,
    units: Mapping[str, str] | None,
) -> list[Path]:
    """C(r) and its local slopes per coordinate, the fitted region in red, the reference D2 dashed."""
    coords = [c for c, r in results.items() if r["d2"] is not None]
    if not coords:  # the figure still replaces an earlier run's
        fig, grid = new_figure(1, 1, figsize=(6, 3))
        grid[0, 0].text(0.5, 0.5, "no estimate of D2: see the table's message", ha="center", va="center")
        grid[0, 0].set_axis_off()
        return save(fig, out / "timeseries_correlation_sums")
    fig, axes = new_figure(2, len(coords), figsize=(3.6 * len(coords), 6.5), sharex="col")
    for k, coord in enumerate(coords):
        d2 = results[coord]["d2"]
        fit = (d2.radii >= d2.fit_range[0]) & (d2.radii <= d2.fit_range[1])
        ax, ax2 = axes[0, k], axes[1, k]
        ax.loglog(d2.radii, d2.correlation_sum, ".-", color="k", ms=3, lw=0.8)
        ax.loglog(d2.radii[fit], d2.correlation_sum[fit], "o", color="C3", ms=4)
        ax.set_title(f"{coord}: m = {d2.dim}, delay = {d2.delay}", fontsize=10)
        ax.grid(True, which="both", alpha=0.25)
        ax2.semilogx(d2.radii, d2.local_slopes, ".-", color="k", ms=3, lw=0.8)
        ax2.axvspan(*d2.fit_range, color="C3", alpha=0.15)
        ax2.axhline(d2.d2, color="C3", lw=1, label=f"D2 = {d2.d2:.2f} +- {d2.error:.2f}")
        ref = _reference_value(table, coord, f"d2_{reference_name}")
        if ref is not None:
            ax2.axhline(ref, color="C0", lw=1, ls="--", label=f"{reference_name} {ref:.2f}")
        ax2.set_ylim(0, max(6.0, d2.d2 + 1))
        unit = (units or {}).get(coord, "the unit of the series")
        ax2.set_xlabel(f"r [{unit}] (max-norm distance in the embedding)", fontsize=9)
        ax2.legend(fontsize=8)
        ax2.grid(True, which="both", alpha=0.25)
    axes[0, 0].set_ylabel("C(r)")
    axes[1, 0].set_ylabel("d log C / d log r")
    fig.suptitle("Grassberger-Procaccia correlation sums; red: the fitted scaling region", fontsize=11)
    fig.tight_layout()
    return save(fig, out / "timeseries_correlation_sums")


def _mutual_information_figure(results: Mapping[str, dict[str, Any]], out: Path, dt: float) -> list[Path]:
    """The average mutual information against the lag, the chosen delay marked."""
    coords = list(results)
    fig, grid = new_figure(1, 1, figsize=(8, 4.5))
    ax = grid[0, 0]
    for coord in coords:
        ami, delay = results[coord]["ami"], results[coord]["delay"]
        line = ax.plot(np.arange(len(ami)), ami, lw=1, label=f"{coord} (delay {delay})")[0]
        ax.plot(delay, ami[delay], "o", color=line.get_color())
    ax.set_xlabel(f"lag [samples of {dt:g} s]")
    ax.set_ylabel("average mutual information [nats]")
    ax.set_yscale("log")
    log_ticks(ax)
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.25)
    ax.set_title("Average mutual information; dots: the first minimum, the embedding delay", fontsize=11)
    fig.tight_layout()
    return save(fig, out / "timeseries_mutual_information")


def _lyapunov_estimates_figure(
    results: Mapping[str, dict[str, Any]], table: pd.DataFrame, out: Path, reference_name: str
) -> list[Path]:
    """Wolf's running estimates beside the exact lambda_1 and the references; Rosenstein's curves and fits."""
    coords = list(results)
    fig, grid = new_figure(1, 2, figsize=(13, 5.6))
    ax, ax2 = grid[0]
    exact = float(table["lambda_exact_bits"].iloc[0])
    shown = [exact]
    references = 0
    for k, coord in enumerate(coords):
        wolf, color = results[coord]["wolf"], f"C{k % 10}"
        if wolf is not None:
            history = np.asarray(wolf.history, dtype=float)
            label = f"{coord}: {wolf.bits_per_second:.2f} bits/s"
            ax.plot(np.arange(1, len(history) + 1), history, lw=0.9, color=color, label=label)
            shown += list(history[len(history) // 2 :])  # the settled half sets the axis, not the first evolutions
        ref = _reference_value(table, coord, f"lambda_{reference_name}_bits")
        if ref is not None:
            ax.axhline(ref, color=color, ls=":", lw=1.2)
            ax.annotate(
                f"{reference_name} {coord} {ref:g}",
                (1.0, ref),
                xycoords=("axes fraction", "data"),
                xytext=(3, 0),
                textcoords="offset points",
                va="center",
                fontsize=7,
                color=color,
            )
            shown.append(ref)
            references += 1
        ros = results[coord]["rosenstein"]
        if ros is not None:
            label = f"{coord}: {ros.bits_per_second:.2f} bits/s"
            ax2.plot(ros.times, ros.mean_log_divergence, lw=0.9, color=color, label=label)
            ax2.axvspan(*ros.fit_range, color=color, alpha=0.06)
    ax.axhline(exact, color="k", lw=1.5, label=f"exact λ₁ = {exact:.2f} bits/s")
    ax.set_xscale("log")
    positive = np.array([v for v in shown if np.isfinite(v) and v > 0])
    if positive.size:  # a log axis: the estimates and the paper's values spread over a factor 20
        ax.set_yscale("log")
        ax.set_ylim(positive.min() / 1.8, positive.max() * 1.6)
        log_ticks(ax)
    ax.set_xlabel("evolutions")
    ax.set_ylabel("running estimate [bits/s]")
    dotted = f" (dotted: {reference_name} values)" if references else ""
    ax.set_title(f"Wolf et al.: running estimates{dotted}", fontsize=10)
    below = {"loc": "upper center", "bbox_to_anchor": (0.5, -0.13), "ncol": 3, "fontsize": 8, "frameon": False}
    ax.legend(**below)
    ax.grid(True, which="both", alpha=0.25)
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("mean ln d(t)")
    ax2.set_title("Rosenstein et al.: mean log divergence (shaded: fits)", fontsize=10)
    if ax2.lines:
        ax2.legend(**below)
    else:
        ax2.text(0.5, 0.5, "no estimate: see the table's message", ha="center", transform=ax2.transAxes)
    ax2.grid(True, alpha=0.25)
    fig.tight_layout()
    return save(fig, out / "timeseries_lyapunov")


def diagnostics_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path | str,
    *,
    protocol: SeriesProtocol = SeriesProtocol(),
    solver: Solver | None = None,
    coordinates: Sequence[str] | None = None,
    reference: Mapping[str, Mapping[str, float]] | None = None,
    reference_name: str = "reference",
    executor: Any = None,
    table_format: str = "csv",
) -> StudyResult:
    """Write ``timeseries_table.csv`` (one row per coordinate), its supporting curves and figures.

    Parameters
    ----------
    model, params
        The model and its parameters.
    out
        Output directory.
    protocol
        Sampling and estimator settings.
    solver
        How the sampled motion and the exact spectrum are integrated (default
        :data:`analysis.engine.solver.DEFAULT`).
    coordinates
        Coordinates analysed (default: the model's observed coordinates).
    reference, reference_name
        Values to compare with, per coordinate (see :func:`diagnostics_table`).
    executor
        Where the per-coordinate diagnostics run (default: a process pool).
    table_format
        ``"csv"`` or ``"parquet"``.

    Returns
    -------
    StudyResult
        Tables ``timeseries_table`` and the supporting ones; ``data["series"]`` is the sampled
        motion and ``data["exact"]`` the exact spectrum.
    """
    chosen = model.select(coordinates)
    writer = Writer("timeseries", model, params, out, table_format)
    for warning in sampling_warnings(protocol, model.forcing_period(params)):
        writer.warn(warning)
    series = sample_series(model, params, protocol, solver)
    proto = asdict(protocol)
    with contextlib.nullcontext(executor) if executor is not None else process_pool(None, len(chosen)) as pool:
        futures = {c: pool.submit(diagnose, series[c].to_numpy(), proto) for c in chosen}
        results = {c: f.result() for c, f in futures.items()}
    _warn_of_failures(writer, results, protocol)
    exact = lyapunov_spectrum(model, params, solver=solver)
    table = diagnostics_table(results, exact, reference, reference_name)
    meta = {**proto, "solver": Solver.of(solver).as_dict(), "exact_spectrum": exact.protocol}
    columns = diagnostics_columns(reference_name)
    writer.table("timeseries_table", table, meta, columns=columns)
    for name, frame in supporting_tables(results).items():
        writer.table(name, frame, meta, columns=columns)
    units = {c: model.unit(c) for c in chosen}
    writer.figure(diagnostics_figures(results, table, writer.out, protocol.dt, reference_name, units))
    return writer.result(table=table, series=series, exact=exact, protocol_meta=meta)


#: Fewest forcing periods a series should span, and fewest samples a period, before the study warns.
MIN_PERIODS_SPANNED, MIN_SAMPLES_PER_PERIOD = 100, 8


def sampling_warnings(protocol: SeriesProtocol, period: float) -> list[str]:
    """What is wrong with the sampling for a motion of forcing period ``period`` (the defaults are
    the paper's half-car's: 0.0043 s, 65 samples a period at 3.6 Hz, 10^5 samples, 1548 periods).

    Parameters
    ----------
    protocol : SeriesProtocol
        The sampling interval and number of samples.
    period : float
        The model's forcing period [s].

    Returns
    -------
    list of str
        The warnings: a series spanning fewer than :data:`MIN_PERIODS_SPANNED` forcing periods,
        or sampled fewer than :data:`MIN_SAMPLES_PER_PERIOD` times a period; each with its remedy.
    """
    warnings = []
    spanned = (protocol.samples - 1) * protocol.dt / period
    if spanned < MIN_PERIODS_SPANNED:
        warnings.append(
            f"the series spans {spanned:.3g} forcing periods ({protocol.samples} samples every {protocol.dt:g} s, "
            f"period {period:.4g} s): the dimensions and exponents of an attractor need many; give a larger --dt "
            f"or more --samples (at least {MIN_PERIODS_SPANNED} periods)"
        )
    per_period = period / protocol.dt
    if per_period < MIN_SAMPLES_PER_PERIOD:
        warnings.append(
            f"{per_period:.3g} samples a forcing period (--dt {protocol.dt:g} s, period {period:.4g} s): the delays "
            f"and neighbours resolve little of the motion; give --dt <= {period / MIN_SAMPLES_PER_PERIOD:.3g} s"
        )
    return warnings


def _warn_of_failures(writer: Writer, results: Mapping[str, dict[str, Any]], protocol: SeriesProtocol) -> None:
    """Warn of each estimate that found too little, with the command line's remedy (a longer series), and
    record them as the study's failed estimates."""
    failures = [(c, name, why) for c, r in results.items() for name, why in r["failures"].items()]
    for coordinate, name, why in failures:
        writer.warn(f"{coordinate}: {name} found nothing: {why}; take more samples (--samples, now {protocol.samples})")
    if failures:
        coordinate, name, why = failures[0]
        attempted = sum(len(r["estimates"]) for r in results.values())
        writer.record_failures("timeseries", attempted, len(failures), f"{coordinate} {name}: {why}", "estimates")


#: The fewest samples of Rosenstein's horizon the command accepts (its fit needs a linear region within it).
ROSENSTEIN_MIN_SAMPLES = 10


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--discard", type=count, default=1600, help="forcing cycles discarded (default 1600)")
    p.add_argument("--dt", type=positive_float, default=0.0043, help="sampling interval in s (default 0.0043 s)")
    p.add_argument("--samples", type=positive_int, default=100_000, help="samples per series (default 100000)")
    solver_arguments(p, DEFAULT)


def _run(args: argparse.Namespace, ctx: Context) -> StudyResult:
    if not (math.isfinite(args.dt) and args.dt > 0):
        raise ValueError(f"--dt {args.dt}: the sampling interval must be a positive number of seconds")
    if args.samples < 1000:
        raise ValueError(f"--samples {args.samples}: the estimators need at least 1000 samples")
    protocol = SeriesProtocol(discard_periods=args.discard, dt=args.dt, samples=args.samples)
    if round(protocol.rosenstein_horizon_s / args.dt) < ROSENSTEIN_MIN_SAMPLES:
        raise ValueError(
            f"--dt {args.dt}: Rosenstein's {protocol.rosenstein_horizon_s:g} s horizon needs at least "
            f"{ROSENSTEIN_MIN_SAMPLES} samples to fit its linear region: give --dt <= "
            f"{protocol.rosenstein_horizon_s / ROSENSTEIN_MIN_SAMPLES:g} s"
        )
    return diagnostics_study(
        ctx.model,
        ctx.params,
        ctx.out,
        protocol=protocol,
        solver=solver_of(args, DEFAULT),
        coordinates=ctx.coordinates,
        executor=ctx.executor,
        table_format=ctx.table_format,
    )


STUDY = Study(
    "timeseries",
    "time-series diagnostics per coordinate (delay, dimension, D2, Wolf and Rosenstein exponents) beside the exact one",
    _arguments,
    _run,
    example="halfcar timeseries --samples 20000 --coordinate theta",
    parallel=True,
    print_tables=("timeseries_table",),
)
