"""The full Lyapunov spectrum from the variational equations, with its convergence."""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..engine.lyapunov import SPECTRUM_COLUMNS, LyapunovSpectrum, history_columns, lyapunov_spectrum
from ..engine.model import Model
from ..engine.orbits import protocol_shortfalls
from ..engine.solver import DEFAULT, DEFAULT_TANGENT_TOL, Solver
from ..engine.tables import INTEGRATED, Column
from .base import Context, Study, StudyResult, Writer
from .options import count, fraction_below_one, positive_int, solver_arguments, solver_of
from .plotting import new_figure, save

#: The spectrum table's columns.
COLUMNS = {
    **SPECTRUM_COLUMNS,
    "mean_trace": Column(
        "1/s",
        "time average of trace J along the orbit (the sum of the full spectrum, by Liouville)",
        INTEGRATED,
        "mean trace J",
    ),
    "kaplan_yorke": Column(
        "1",
        "Kaplan-Yorke dimension of the attractor of the flow (the time direction's zero included)",
        INTEGRATED,
        "Kaplan-Yorke dimension",
    ),
}


def spectrum_tables(spectrum: LyapunovSpectrum) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The spectrum as a tidy table (with the mean of trace J and the Kaplan-Yorke dimension) and its history.

    Parameters
    ----------
    spectrum : LyapunovSpectrum
        The spectrum.

    Returns
    -------
    table : pandas.DataFrame
        One row per exponent.
    history : pandas.DataFrame
        The running estimates.
    """
    table = spectrum.to_frame()
    table["mean_trace"] = spectrum.mean_trace
    table["kaplan_yorke"] = spectrum.kaplan_yorke
    return table, spectrum.history


def spectrum_figure(
    history: pd.DataFrame, table: pd.DataFrame, stem: Path, *, t_start: float, title: str = ""
) -> list[Path]:
    """Running averages of the exponents against time, the leading ones enlarged, and the spectrum.

    The running averages start far from their limits (the first re-orthonormalisations); the
    axes are set by the second half of the averaging, where the estimates have settled, so that
    the spread of the converged exponents (and the sign of the largest) can be seen.

    Parameters
    ----------
    history : pandas.DataFrame
        The running estimates.
    table : pandas.DataFrame
        The spectrum table.
    t_start : float
        The time the averaging starts [s]: the x axis is the averaging time ``t - t_start``, so
        that the first estimate, one re-orthonormalisation interval in, is on its log scale.
    stem : pathlib.Path
        The figure's path without suffix.
    title : str, optional
        The figure's title.

    Returns
    -------
    list of pathlib.Path
        The PNG and PDF written.
    """
    fig, grid = new_figure(1, 3, figsize=(15, 4.8), gridspec_kw={"width_ratios": [2.0, 1.4, 1.0]})
    ax, zoom, ax2 = grid[0]
    t = (history["t"] - t_start).to_numpy()
    columns = [c for c in history.columns if c.startswith("lambda_")]
    settled = history[t >= 0.5 * t[-1]] if len(t) else history
    lam, err = table["nats_per_s"].to_numpy(dtype=float), table["stderr_nats_per_s"].fillna(0.0).to_numpy(dtype=float)
    marker = "o" if len(t) < 10 else ""  # a history of a few re-orthonormalisations is a few points
    for j, col in enumerate(columns):
        ax.plot(
            t,
            history[col],
            marker=marker,
            ms=3,
            lw=0.9,
            color=f"C{j % 10}",
            label=rf"$\lambda_{{{j + 1}}}$ = {lam[j]:+.3f}",
        )
    lo, hi = float(settled[columns].min().min()), float(settled[columns].max().max())
    ax.set_ylim(lo - 0.12 * (hi - lo), hi + 0.12 * (hi - lo))
    ax.axhline(0, color="0.4", lw=0.7)
    ax.set_xscale("log")
    ax.set_xlabel("averaging time [s] (the first estimates lie off the axis)")
    ax.set_ylabel("running average [1/s]")
    ax.legend(ncol=2, fontsize=8, loc="center right")  # the gap between the leading and the fast exponents
    ax.grid(True, which="both", alpha=0.25)
    ax.set_title("(a) all exponents, axes set by the settled estimates", fontsize=10)
    leading = [j for j in range(len(columns)) if j < 2]
    for j in leading:
        zoom.plot(t, history[columns[j]], marker=marker, ms=3, lw=0.9, color=f"C{j}", label=rf"$\lambda_{{{j + 1}}}$")
        zoom.axhspan(lam[j] - 3 * err[j], lam[j] + 3 * err[j], color=f"C{j}", alpha=0.15, lw=0)
    if leading:
        values = settled[[columns[j] for j in leading]].to_numpy()
        top, bottom = max(float(values.max()), 0.0), min(float(values.min()), 0.0)
        zoom.set_ylim(bottom - 0.25 * (top - bottom), top + 0.25 * (top - bottom))
    zoom.axhline(0, color="0.2", lw=0.9)
    zoom.set_xscale("log")
    zoom.set_xlabel("averaging time [s]")
    zoom.set_ylabel("running average [1/s]")
    zoom.legend(fontsize=8, loc="lower right", title="bands: final value ±3 s.e.", title_fontsize=8)
    zoom.grid(True, which="both", alpha=0.25)
    zoom.set_title("(b) the largest two, enlarged", fontsize=10)
    _spectrum_panel(ax2, table["index"].to_numpy(), lam, err)
    fig.suptitle(title or "Lyapunov spectrum from the variational equations", fontsize=11)
    fig.tight_layout()
    return save(fig, stem)


def _spectrum_panel(ax: Any, index: np.ndarray, lam: np.ndarray, err: np.ndarray) -> None:
    """Panel (c): each exponent against its index, with +-3 standard errors and its value written beside it."""
    ax.errorbar(index, lam, yerr=3 * err, fmt="o", ms=4, capsize=2)
    for i, v in zip(index, lam):
        ax.annotate(f"{v:+.3f}", (i, v), xytext=(5, 0), textcoords="offset points", fontsize=7, va="center")
    ax.axhline(0, color="0.4", lw=0.7)
    ax.set_xlabel("i")
    ax.set_ylabel(r"$\lambda_i$ [1/s]")
    ax.set_xlim(0.5, len(lam) + 1.2)
    ax.set_xticks(range(1, len(lam) + 1))  # the index is an integer (a 2-state model got 1.5, 2.5)
    ax.grid(True, alpha=0.25)
    ax.set_title("(c) the spectrum (bars ±3 s.e.)", fontsize=10)


#: A full spectrum's sum may miss the mean trace of J by this fraction of its size before it is said.
LIOUVILLE_TOLERANCE = 1e-2


def liouville_residual(spectrum: LyapunovSpectrum, solver: Solver, tolerance: float = LIOUVILLE_TOLERANCE) -> str:
    """What is wrong when a full spectrum's sum misses the mean trace of J ("" when it does not).

    Liouville: the exponents of the whole spectrum sum to the time average of trace J along
    the orbit, exactly (``log |det Phi|`` is its integral); a miss is integration error of
    the tangent vectors, and the fast exponents are off by about as much.

    Parameters
    ----------
    spectrum : LyapunovSpectrum
        The spectrum (a partial one, fewer exponents than states, is not tested).
    solver : Solver
        What it was integrated with (for the remedy: a smaller tangent-vector bound for the
        adaptive methods, more steps for RK4).
    tolerance : float, optional
        The miss allowed, relative to ``max(|mean trace|, sum of |exponents|)``.

    Returns
    -------
    str
        The warning, with the sum, the trace and the remedy.
    """
    exponents = np.asarray(spectrum.exponents, dtype=float)
    if len(exponents) < spectrum.n_state:
        return ""
    total, trace = float(exponents.sum()), float(spectrum.mean_trace)
    size = max(abs(trace), float(np.abs(exponents).sum()))
    if abs(total - trace) <= tolerance * size:
        return ""
    return (
        f"the exponents sum to {total:.4g} 1/s, not to the mean trace of J along the orbit, {trace:.4g} 1/s "
        f"(Liouville: an exact identity), by {100 * abs(total - trace) / size:.1f} %: the tangent vectors were "
        "integrated less accurately than the state, and the fast exponents are off by about as much; " + _remedy(solver)
    )


def _remedy(solver: Solver) -> str:
    """How to integrate the tangent vectors more accurately with ``solver``'s method."""
    if solver.method == "rk4":
        return f"give more --steps-per-period (now {solver.steps_per_period})"
    if solver.tangent_test > 0:
        return f"use a smaller --tangent-tol (now {solver.tangent_test:g})"
    return "give --tangent-tol, e.g. 0.001"


def spectrum_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path | str,
    *,
    n_transient_periods: int = 400,
    n_periods: int = 2000,
    solver: Solver | None = None,
    figure_stem: str = "lyapunov_spectrum",
    title: str = "",
    table_format: str = "csv",
) -> StudyResult:
    """Write ``lyapunov_spectrum.csv``, ``lyapunov_history.csv`` and the convergence figure.

    Parameters
    ----------
    model, params
        The model and its parameters.
    out
        Output directory.
    n_transient_periods, n_periods
        Transient and averaging periods (see :func:`analysis.engine.lyapunov.lyapunov_spectrum`).
    solver
        How to integrate (default :data:`analysis.engine.solver.DEFAULT`).
    figure_stem, title
        Figure file stem and title.
    table_format
        ``"csv"`` or ``"parquet"``.

    Returns
    -------
    StudyResult
        Tables ``lyapunov_spectrum`` and ``lyapunov_history``; ``data["spectrum"]`` the result object.
    """
    writer = Writer("lyapunov", model, params, out, table_format)
    period = model.forcing_period(params)
    short = protocol_shortfalls(
        model, model.params(params), transient_s=n_transient_periods * period, window_s=n_periods * period
    )
    if short:
        remedy = " and ".join(
            option
            for option, phrase in (("--transient", "the transient"), ("--periods", "the measured window"))
            if any(s.startswith(phrase) for s in short)
        )
        writer.warn(
            f"the exponents rest on too little physical time ({'; '.join(short)}, tau being the slowest decay "
            f"time of the linearisation at rest): they may describe the transient, not the attractor; use more {remedy}"
        )
    spectrum = lyapunov_spectrum(
        model, params, n_transient_periods=n_transient_periods, n_periods=n_periods, solver=solver
    )
    residual = liouville_residual(spectrum, Solver.of(solver))
    if residual:
        writer.warn(residual)
    table, history = spectrum_tables(spectrum)
    writer.table("lyapunov_spectrum", table, spectrum.protocol, columns=COLUMNS)
    writer.table("lyapunov_history", history, spectrum.protocol, columns=history_columns(len(spectrum.exponents)))
    writer.figure(spectrum_figure(history, table, writer.out / figure_stem, t_start=spectrum.t_start, title=title))
    return writer.result(spectrum=spectrum)


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--transient", type=count, default=400, help="transient forcing periods (default 400)")
    p.add_argument("--periods", type=positive_int, default=2000, help="averaging forcing periods (default 2000)")
    p.add_argument(
        "--tangent-tol",
        type=fraction_below_one,
        default=None,
        help="reject a step whose error estimate of a tangent vector exceeds this fraction of its norm, in "
        "[0, 1), for dop853 and tsit5 (default: the method's, "
        + ", ".join(f"{tol:g} {method}" for method, tol in DEFAULT_TANGENT_TOL.items() if method != "rk4")
        + "; 0: the state's error test alone)",
    )
    solver_arguments(p, DEFAULT)


def _run(args: argparse.Namespace, ctx: Context) -> StudyResult:
    if args.method == "rk4" and args.tangent_tol is not None:
        raise ValueError("--tangent-tol does not apply to --method rk4: rk4 takes fixed steps: give --steps-per-period")
    return spectrum_study(
        ctx.model,
        ctx.params,
        ctx.out,
        n_transient_periods=args.transient,
        n_periods=args.periods,
        solver=solver_of(args, DEFAULT).replace(tangent_tol=args.tangent_tol),
        table_format=ctx.table_format,
    )


STUDY = Study(
    "lyapunov",
    "the full Lyapunov spectrum from the variational equations",
    _arguments,
    _run,
    example="halfcar lyapunov --set alpha=0.349 --transient 400 --periods 2000",
    coordinates=False,
    print_tables=("lyapunov_spectrum",),
)
