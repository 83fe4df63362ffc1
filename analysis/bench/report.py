"""The ratios, the work-precision figure and the markdown summary (bench.md) of one bench run."""

from __future__ import annotations

import math
import os
import platform
from pathlib import Path
from typing import Any

import pandas as pd

from ..studies.plotting import new_figure, save
from .steps import FLOOR_VARIANTS, WINDOW, attribution_summary
from .work import LEVER_REPEATS, WORK_A, WORK_B

RATIO_WORKS = (WORK_A, WORK_B)


def ratios(table: pd.DataFrame) -> pd.DataFrame:
    """For each peer setting of (a) and (b), our fastest setting with equal or better error, and the speed ratio.

    The error is the one at t = 10 s (a (b) row carries that of its setting in (a)). A peer
    setting more accurate than every one of ours has no row.

    Parameters
    ----------
    table
        bench.csv's rows.

    Returns
    -------
    pandas.DataFrame
        work, peer (tool, method, setting), tool, its error and time, ours, our error and time,
        speedup (its time / ours).
    """
    rows = []
    for work in RATIO_WORKS:
        rows_of_work = table[(table["work"] == work) & table["error_t10"].notna()]
        ours = rows_of_work[rows_of_work["tool"] == "ours"]
        for peer in rows_of_work[rows_of_work["tool"] != "ours"].itertuples():
            better = ours[ours["error_t10"] <= peer.error_t10]
            if better.empty:
                continue
            best = better.loc[better["wall_s_median"].idxmin()]
            rows.append(
                {
                    "work": work,
                    "peer": f"{peer.tool} {peer.method} {peer.setting}",
                    "tool": f"{peer.tool} {peer.method}",
                    "peer_error": peer.error_t10,
                    "peer_s": peer.wall_s_median,
                    "ours": f"{best['method']} {best['setting']}",
                    "our_error": best["error_t10"],
                    "our_s": best["wall_s_median"],
                    "speedup": peer.wall_s_median / best["wall_s_median"],
                }
            )
    columns = ["work", "peer", "tool", "peer_error", "peer_s", "ours", "our_error", "our_s", "speedup"]
    return pd.DataFrame(rows, columns=columns)


def speedup_by_peer(ratio: pd.DataFrame) -> pd.DataFrame:
    """Per work and peer method: the smallest and largest speedup over its settings, and how many.

    Parameters
    ----------
    ratio
        bench_ratios.csv's rows (:func:`ratios`).

    Returns
    -------
    pandas.DataFrame
        Columns ``work``, ``tool`` (the peer's tool and method), ``settings`` (how many of its
        settings have a ratio), ``speedup_min`` and ``speedup_max``; in the order of ``ratio``.
    """
    if ratio.empty:
        return pd.DataFrame(columns=["work", "tool", "settings", "speedup_min", "speedup_max"])
    grouped = ratio.groupby(["work", "tool"], sort=False)["speedup"]
    return grouped.agg(settings="count", speedup_min="min", speedup_max="max").reset_index()


def work_precision_figure(table: pd.DataFrame, stem: Path) -> list[Path]:
    """Error at t = 10 s against wall time of (a), one line per tool and method.

    Log-log; rows with a zero or missing error are left out; a dashed line marks 1e-6.

    Parameters
    ----------
    table
        bench.csv's rows.
    stem
        The figure's path without suffix.

    Returns
    -------
    list of pathlib.Path
        The PNG and PDF written (:func:`analysis.studies.plotting.save`).
    """
    a = table[(table["work"] == WORK_A) & (table["error_t10"] > 0)]
    fig, grid = new_figure(1, 1, figsize=(8, 6))
    ax = grid[0, 0]
    for (tool, method), g in a.groupby(["tool", "method"], sort=False):
        g = g.sort_values("wall_s_median")
        ax.loglog(g["wall_s_median"], g["error_t10"], "o-", label=f"{tool}: {method}", ms=4)
    ax.axhline(1e-6, color="0.5", lw=0.8, ls="--")
    ax.set_xlabel("wall time for the 10 s trajectory [s] (median)")
    ax.set_ylabel("max error at t = 10 s")
    ax.set_title(
        f"Work-precision, half-car at f = 3.6 Hz ({platform.machine()}, {os.cpu_count()} cores, one used)", fontsize=10
    )
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save(fig, stem)


#: The 400 s run's target [s] at error <= :data:`TARGET_ERROR` at t = 10 s, held against the
#: fastest of our settings in (b) that reaches that error.
TARGET_400S = 0.040
TARGET_ERROR = 1e-6
#: issue targets the throughput rows are held against: (work prefix, setting, column, target, unit)
THROUGHPUT_TARGETS = (
    ("h: 400 s run", "halfcar", "wall_s", TARGET_400S, "s"),
    ("h: Fig. 5 sweep", "halfcar", "wall_s", 12.0, "s"),
    ("g: chaos map", "2 workers (process pool)", "standard_map_projected_s", 600.0, "s"),
    ("g: chaos map", "the 161 x 144 map in full, 2 workers", "wall_s", 600.0, "s"),
)


def throughput_lines(throughput: pd.DataFrame, runs: pd.DataFrame | None = None) -> list[str]:
    """(f), (g), (h) as a table, and each measured number against its target.

    Parameters
    ----------
    throughput
        bench_throughput.csv's rows (:func:`analysis.bench.throughput.throughput_tables`).
    runs
        bench.csv's rows: their fastest (b) run of ours at error <= :data:`TARGET_ERROR` is held
        against :data:`TARGET_400S` (None: not).

    Returns
    -------
    list of str
        Markdown lines: the table of every row of ``throughput`` (none when it is empty), then
        the targets: the fastest (b) run's line, and one line per :data:`THROUGHPUT_TARGETS`
        entry that was measured (value, target, their ratio); empty when neither has a row.
    """
    lines = [] if throughput.empty else _throughput_table(throughput)
    targets = _fastest_at_error_lines(runs)
    for prefix, setting, column, target, unit in THROUGHPUT_TARGETS if not throughput.empty else ():
        row = throughput[throughput["work"].str.startswith(prefix) & (throughput["setting"] == setting)]
        if row.empty or column not in row or pd.isna(row[column].iloc[0]):
            continue
        value = float(row[column].iloc[0])
        targets.append(
            f"| {prefix[3:]} ({setting}) | {value:.3g} {unit} | {target:g} {unit} | **{value / target:.2f}** |"
        )
    if targets:
        lines += ["", "| target | measured | target value | measured / target |", "|---|---|---|---|", *targets]
    return lines


def _throughput_table(throughput: pd.DataFrame) -> list[str]:
    """(f), (g), (h): every row of bench_throughput.csv."""
    lines = [
        "",
        "(f) sweep engine overhead, (g) chaos-map throughput, (h) the contact model (each measured once,",
        "wall time; the standard map's time is projected from the measured points per second):",
        "",
        "| work | setting | points | wall s | per point [ms] | overhead per point [ms] | points per s "
        "| standard map projected [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in throughput.to_dict("records"):
        lines.append(
            f"| {r['work']} | {r['setting']} | {r['points']} | {_fmt(r['wall_s'])} | {_fmt(r.get('per_point_ms'))} "
            f"| {_fmt(r.get('overhead_per_point_ms'), 2)} | {_fmt(r.get('points_per_s'))} "
            f"| {_fmt(r.get('standard_map_projected_s'))} |"
        )
    return lines


def _fastest_at_error_lines(runs: pd.DataFrame | None) -> list[str]:
    """The target row of our fastest (b) setting whose error at t = 10 s is at most TARGET_ERROR."""
    if runs is None or runs.empty:
        return []
    ours = runs[(runs["work"] == WORK_B) & (runs["tool"] == "ours") & (runs["error_t10"] <= TARGET_ERROR)]
    if ours.empty:
        return []
    best = ours.loc[ours["wall_s_median"].idxmin()]
    value = float(best["wall_s_median"])
    return [
        f"| 400 s run at error <= {TARGET_ERROR:g} at 10 s (fastest in (b): {best['method']} {best['setting']}, "
        f"error {best['error_t10']:.2g}) | {value:.3g} s | {TARGET_400S:g} s | **{value / TARGET_400S:.2f}** |"
    ]


def _settle_lines(settle: pd.DataFrame) -> list[str]:
    """(g)'s accuracy: the settled map against the integrated one and both against the reference."""
    lines = [
        "",
        "(g) settled orbits taken against every period integrated, both against the protocol integrated at",
        "rtol 1e-10, over the points periodic with the same period in all three (largest difference;",
        "lambda_1 in 1/s, amplitudes relative):",
        "",
        "| quantity | points | settled - integrated | settled - reference | integrated - reference |",
        "|---|---|---|---|---|",
    ]
    for r in settle.to_dict("records"):
        lines.append(
            f"| {r['setting']} | {r['points']} | {_fmt(r['settled_vs_integrated_max'], 2)} "
            f"| {_fmt(r['settled_vs_reference_max'], 2)} | {_fmt(r['integrated_vs_reference_max'], 2)} |"
        )
    return lines


def _fmt(x: Any, digits: int = 3) -> str:
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}g}"


def markdown_summary(
    table: pd.DataFrame,
    ratio: pd.DataFrame,
    ensemble: pd.DataFrame | None,
    throughput: pd.DataFrame,
    cost: pd.DataFrame,
    levers: pd.DataFrame | None,
    protocol: dict[str, Any],
    *,
    steps: pd.DataFrame | None = None,
    settle: pd.DataFrame | None = None,
    floor: pd.DataFrame | None = None,
) -> str:
    """bench.md: every table of the run, the ratios measured in it, and the load it ran under.

    Parameters
    ----------
    table
        bench.csv's rows.
    ratio
        bench_ratios.csv's rows (:func:`ratios`).
    ensemble
        bench_ensemble.csv's rows (None or empty: no ensemble section).
    throughput
        bench_throughput.csv's rows.
    cost
        bench_rhs_cost.csv's rows.
    levers
        bench_levers.csv's rows (None: no levers section).
    protocol
        The tables' sidecar protocol: ``machine``, ``cpus``, ``python``, ``load_average``
        (``start`` and ``end``, 1, 5 and 15 min) and ``seconds`` the whole bench took.
    steps
        bench_steps.csv's rows (:func:`~analysis.bench.steps.attribution_table`; None: no
        section).
    settle
        bench_settle.csv's rows (:func:`~analysis.bench.throughput.settle_accuracy`; None or
        empty: no section).
    floor
        bench_floor.csv's rows (:func:`~analysis.bench.steps.smooth_floor`; None: no section).

    Returns
    -------
    str
        The markdown text, ending in a newline.
    """
    lines = _run_lines(table, protocol) + _ratio_lines(ratio)
    if ensemble is not None and not ensemble.empty:
        lines += _ensemble_lines(ensemble)
    lines += throughput_lines(throughput, table)
    if settle is not None and not settle.empty:
        lines += _settle_lines(settle)
    lines += _cost_lines(cost)
    if levers is not None:
        lines += _lever_lines(levers)
    if steps is not None:
        lines += _step_lines(steps)
    if floor is not None:
        lines += _floor_lines(floor, table)
    lines += ["", f"The whole bench took {protocol['seconds']:.0f} s."]
    return "\n".join(lines) + "\n"


def _run_lines(table: pd.DataFrame, protocol: dict[str, Any]) -> list[str]:
    """The machine, its load, and every row of bench.csv."""
    load = protocol["load_average"]
    lines = [
        f"Machine: {protocol['machine']}, {protocol['cpus']} cores (one used, two for the ensemble), "
        f"Python {protocol['python']}. Load average (1, 5, 15 min) at the start "
        f"{', '.join(f'{x:.2f}' for x in load['start'])}, at the end {', '.join(f'{x:.2f}' for x in load['end'])}.",
        "Every ratio below is measured in this run.",
        "",
        "| work | tool | method | setting | error at 10 s | wall s (median) | spread | repeats | RHS evaluations |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in table.itertuples():
        lines.append(
            f"| {r.work} | {r.tool} | {r.method} | {r.setting} | {_fmt(r.error_t10, 2)} | {_fmt(r.wall_s_median)} "
            f"| {_fmt(r.wall_s_spread, 2)} | {r.repeats} | {_fmt(r.rhs_evaluations, 3)} |"
        )
    return lines


def _ratio_lines(ratio: pd.DataFrame) -> list[str]:
    """Our speedup at equal or better error: by peer, then each peer setting."""
    lines = [
        "",
        "(b) rows carry the error at t = 10 s of the same setting: the 400 s end state of the chaotic",
        "motion at the defaults has no meaningful error.",
        "",
        "Our speedup at equal or better error at t = 10 s, by peer (smallest and largest over its settings):",
        "",
        "| work | peer | settings | speedup |",
        "|---|---|---|---|",
    ]
    for r in speedup_by_peer(ratio).itertuples():
        span = f"{r.speedup_min:.1f}x" if r.settings == 1 else f"{r.speedup_min:.1f}x - {r.speedup_max:.1f}x"
        lines.append(f"| {r.work} | {r.tool} | {r.settings} | **{span}** |")
    lines += [
        "",
        "Speed at equal or better error, each peer setting:",
        "",
        "| work | peer | its error | its time [s] | ours | our error | our time [s] | speedup |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in ratio.itertuples():
        lines.append(
            f"| {r.work} | {r.peer} | {_fmt(r.peer_error, 2)} | {_fmt(r.peer_s)} | {r.ours} | {_fmt(r.our_error, 2)} "
            f"| {_fmt(r.our_s)} | **{r.speedup:.1f}x** |"
        )
    return lines


def _ensemble_lines(ensemble: pd.DataFrame) -> list[str]:
    """(e): one row per tool, and what its agreement check means."""
    first = ensemble.iloc[0]
    lines = [
        "",
        f"(e) Ensemble: {first['alphas']} alphas x {first['periods']} periods from rest, the last {first['keep']} "
        f"strobe states kept, no Lyapunov exponent, {first['setting']} for every tool, on two cores (measured once; "
        "worker start and JIT compilation included in the wall time, compilation also apart):",
        "",
        "| tool | method | how | wall s | of which compile | CPU s | cores used | wall / ours (same tolerance) "
        "| period-1 alphas (ours) | agree there | max rel. difference, last state | over the window "
        "| disagree at [deg] | our drift there | same period |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in ensemble.itertuples():
        lines.append(
            f"| {r.tool} | {r.method} | {r.how} | {r.wall_s:.1f} | {r.compile_s:.1f} | {r.cpu_s:.1f} "
            f"| {r.cores_used:.2f} | **{r.wall_vs_ours:.2f}** | {r.period1_alphas} | {r.agree_at_period1} "
            f"| {_fmt(r.max_rel_diff_last, 2)} | {_fmt(r.max_rel_diff_window, 2)} | {r.disagree_deg} "
            f"| {_fmt(r.our_drift_at_disagree, 2)} | {r.same_period_n} of {r.alphas} |"
        )
    lines += [
        "",
        "Wall / ours: each row's wall time over the first row of ours, which integrates every period as the",
        "peers do (a peer's value is our speedup over it); the second row of ours takes settled periodic",
        "orbits (`--settle`, the sweeps' default), so its value below 1 is that option's own gain.",
        "Agreement: the last strobe state within 1e-3 of each coordinate's largest value (the resolution",
        "of the period detection) at the alphas where our section is period-1.",
        "Over the whole kept window the difference is larger: periodic orbits attract slowly, and each",
        "tool's integration error starts a slightly different approach to the same orbit. Our drift",
        "there: how far our own section still moved in its last period (relative, as above; the",
        f"largest at those alphas). Its median over all our period-1 alphas is "
        f"{_fmt(first['our_drift_median_period1'], 2)}.",
    ]
    return lines


def _cost_lines(cost: pd.DataFrame) -> list[str]:
    """The RHS cost, generated against hand-written."""
    lines = [
        "",
        "Cost of one RHS evaluation (same loop, same flags):",
        "",
        "| RHS | ns per call (best of 5) | max rel. difference |",
        "|---|---|---|",
    ]
    return lines + [f"| {r.rhs} | {r.ns_per_call_best:.1f} | {r.max_rel_difference:.1e} |" for r in cost.itertuples()]


def _lever_lines(levers: pd.DataFrame) -> list[str]:
    """Each speed lever switched off in turn."""
    lines = [
        "",
        f"Levers (400 s run at the default tolerance, best of {LEVER_REPEATS} taken round-robin; slowdown against the same model with all on):",
        "",
        "| model | configuration | wall s | slowdown | error (at t s) | RHS evaluations |",
        "|---|---|---|---|---|---|",
    ]
    return lines + [
        f"| {r.model} | {r.lever} | {r.wall_s_best:.3f} | {r.slowdown_vs_default:.2f}x | {r.error:.1e} (at {r.error_at_s:g}) | {r.rhs_evaluations:.3g} |"
        for r in levers.itertuples()
    ]


def _floor_lines(floor: pd.DataFrame, table: pd.DataFrame) -> list[str]:
    """The smooth floor: the 400 s run's steps with linear springs beside the model's exponents, and
    what its evaluations would take at the cost per evaluation of our (b) run at that tolerance."""
    setting = floor["setting"].iloc[0]
    lines = [
        "",
        f"The smooth floor: the 400 s run from rest at {setting} (DOP853, events on) on the build with the "
        "exponents as parameters, with the model's exponents and with every spring linear (exponent 1: no "
        "singularity at a zero crossing, though the steps still land on it; the dampers' branches stay):",
        "",
        "| variant | accepted / period | redone / period | RHS evaluations |",
        "|---|---|---|---|",
    ]
    for r in floor.itertuples():
        lines.append(
            f"| {r.variant} | {r.run_accepted_per_period:.1f} | {r.run_rejected_per_period:.1f} | {r.rhs_evaluations:.3g} |"
        )
    n = floor.set_index("variant")["rhs_evaluations"]
    plain, singular, smooth = (float(n[name]) for name, _, _ in FLOOR_VARIANTS)
    lines += [
        "",
        f"- The spring crossings cost {plain / smooth:.2f}x the linear car's evaluations ({singular / smooth:.2f}x with the singular terms).",
    ]
    ours = table[
        table["work"].str.startswith("b:")
        & (table["tool"] == "ours")
        & (table["method"] == "DOP853 (events, singular terms)")
        & (table["setting"] == setting)
    ]
    if len(ours) == 1:
        row = ours.iloc[0]
        per_evaluation = float(row["wall_s_median"]) / float(row["rhs_evaluations"])
        lines.append(
            f"- At the cost per evaluation of our (b) run with the singular terms at {setting} "
            f"({1e9 * per_evaluation:.0f} ns, the build with frozen exponents: {1e3 * float(row['wall_s_median']):.0f} ms), "
            f"the linear car's evaluations would take {1e3 * per_evaluation * smooth:.0f} ms: about what a "
            "400 s run could cost if its spring crossings cost nothing."
        )
    else:
        lines.append(
            f"- No (b) run with the singular terms at {setting} in this bench (--quick): no time for the floor."
        )
    return lines


def _step_lines(steps: pd.DataFrame) -> list[str]:
    """Where the steps go, per tolerance: each surface's steps and their excess, then the totals."""
    lines = [
        "",
        f"Where the steps go (step log of 100 forcing periods after 100 from rest; a step is charged to the "
        f"surface whose crossing is nearest, within {WINDOW:g} median steps; excess: beyond the step density "
        "away from any crossing):",
        "",
        "| setting | surface | crossings / period | accepted / period | rejected / period | excess accepted "
        "| excess rejected | share of attempted steps |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in steps.itertuples():
        lines.append(
            f"| {r.setting} | {r.surface} | {r.crossings_per_period:.2f} | {r.accepted_per_period:.1f} "
            f"| {r.rejected_per_period:.1f} | {r.excess_accepted_per_period:.1f} | {r.excess_rejected_per_period:.1f} "
            f"| {r.attempted_share:.0%} |"
        )
    lines.append("")
    for setting, block in steps.groupby("setting", sort=False):
        total = attribution_summary(block)
        lines.append(
            f"- {setting}: the crossings add {total['excess_accepted']:.1f} accepted and "
            f"{total['excess_rejected']:.1f} rejected steps per period to {total['accepted']:.1f} and "
            f"{total['rejected']:.1f}: {total['excess_share']:.0%} of all attempted steps."
        )
    return lines
