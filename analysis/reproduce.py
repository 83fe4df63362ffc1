"""Run the studies, write their tables (CSV + sidecar) and figures; reproduce the whole paper.

Every ``*_study`` function runs one study into ``out`` and returns a summary
(paths, run time, key numbers); :func:`reproduce_paper` runs them all with the
paper's protocols (Section 3, DESIGN.md section 5) into ``results/paper``.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import figures, report, studies
from .integrate import Solver
from .model import Model, load_model
from .sweeps import default_executor, linspace, run
from .tables import write_table

#: Fig. 4's damping set (Section 3): c_r2d fixed at 360 kg/s while c_r2u varies.
FIG4_PARAMS = {
    "A": 0.08,
    "f": 3.6,
    "alpha": math.pi / 9,
    "c_f2u": 500.0,
    "c_f2d": 500.0 / 1.39,
    "c_r2d": 360.0,
    "c_f1": 10.0,
    "c_r1": 10.0,
}
#: Figs. 6(a), 6(b): the enlarged alpha ranges (the paper: 0 < alpha < pi/3 and 1.6 pi < alpha < 2 pi).
FIG6_RANGES = ((0.0, math.pi / 3), (1.6 * math.pi, 2 * math.pi))
DWELLS = (50, 100, 200, 400)


def _seconds(start: float) -> float:
    return round(time.perf_counter() - start, 3)


def frequency_response_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path,
    *,
    f_start: float = 0.01,
    f_stop: float = 6.0,
    f_step: float = 0.01,
    dwell: studies.Dwell = studies.Dwell(),
    solver: Solver = studies.SWEEP_SOLVER,
    executor: cf.Executor | None = None,
    progress: bool = True,
    name: str = "frequency_response",
    figure: bool = True,
) -> dict[str, Any]:
    start = time.perf_counter()
    sweep = studies.frequency_response(
        model, params, f_start=f_start, f_stop=f_stop, f_step=f_step, dwell=dwell, solver=solver, name=name
    )
    raw = run(sweep, workdir=out, executor=executor, progress=progress)
    table, states = studies.split_response(raw)
    jumps = studies.detect_jumps(table)
    protocol = dict(sweep.protocol)
    paths = [
        write_table(table, out / f"{name}.csv", model=model, params=sweep.base, protocol=protocol),
        write_table(states, out / f"{name}_states.csv", model=model, params=sweep.base, protocol=protocol),
    ]
    rule = {"ratio": 1.4, "persistence": 1.3}
    paths.append(
        write_table(
            jumps, out / f"{name}_jumps.csv", model=model, params=sweep.base, protocol={**protocol, "jump_rule": rule}
        )
    )
    if figure:
        paths += figures.frequency_response_figure(table, jumps, out / "fig3_frequency_response")
    return {
        "name": name,
        "paths": [str(p) for p in paths],
        "seconds": _seconds(start),
        "table": table,
        "jumps": jumps,
        "states": states,
    }


def dwell_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path,
    *,
    dwells: Sequence[int] = DWELLS,
    measure_periods: int = 20,
    executor: cf.Executor | None = None,
    progress: bool = True,
    computed: Mapping[int, dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """The frequency response for several dwells (periods per step), to choose the default.

    ``computed`` maps a dwell to a :func:`frequency_response_study` result already run with
    that dwell (and ``measure_periods``), which is used instead of running it again.
    """
    start = time.perf_counter()
    tables, rows = {}, []
    for dwell in dwells:
        d = studies.Dwell(transient_periods=dwell - measure_periods, measure_periods=measure_periods)
        result = (computed or {}).get(dwell) or frequency_response_study(
            model,
            params,
            out / "dwell",
            dwell=d,
            executor=executor,
            progress=progress,
            name=f"frequency_response_dwell{dwell}",
            figure=False,
        )
        tables[dwell] = result["table"]
        jumps = result["jumps"].assign(dwell_periods=dwell)
        rows.append(jumps)
    summary = pd.concat(rows, ignore_index=True)
    paths = [
        write_table(
            summary,
            out / "dwell_jumps.csv",
            model=model,
            params=params,
            protocol={"dwells": list(dwells), "measure_periods": measure_periods},
        )
    ]
    paths += figures.dwell_figure(tables, out / "dwell_frequency_response")
    return {"name": "dwell", "paths": [str(p) for p in paths], "seconds": _seconds(start), "jumps": summary}


def bifurcation_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path,
    *,
    param: str,
    values: Sequence[float],
    periods: int = 1440,
    keep: int = 250,
    lyapunov: bool = True,
    solver: Solver = studies.SWEEP_SOLVER,
    executor: cf.Executor | None = None,
    progress: bool = True,
    name: str | None = None,
    figure_stem: str | None = None,
    title: str = "",
    xlim: tuple[float, float] | None = None,
) -> dict[str, Any]:
    start = time.perf_counter()
    sweep = studies.bifurcation(
        model, params, param, values, periods=periods, keep=keep, lyapunov=lyapunov, solver=solver, name=name
    )
    frame = run(sweep, workdir=out, executor=executor, progress=progress)
    section, per_value = studies.split_bifurcation(frame, param)
    table_name = sweep.name
    paths = [
        write_table(section, out / f"{table_name}.csv", model=model, params=sweep.base, protocol=sweep.protocol),
        write_table(
            per_value,
            out / f"lyapunov_{table_name.removeprefix('bifurcation_')}.csv",
            model=model,
            params=sweep.base,
            protocol=sweep.protocol,
        ),
    ]
    stem = out / (figure_stem or table_name)
    paths += figures.bifurcation_figure(section, per_value, stem, param=param, title=title, xlim=xlim)
    return {
        "name": table_name,
        "paths": [str(p) for p in paths],
        "seconds": _seconds(start),
        "section": section,
        "per_value": per_value,
    }


def time_history_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path,
    *,
    discard_periods: int = 1600,
    duration: float = 10.0,
    dt: float | None = None,
) -> dict[str, Any]:
    start = time.perf_counter()
    frame = studies.time_history(model, params, discard_periods=discard_periods, duration=duration, dt=dt)
    protocol = {
        "discard_periods": discard_periods,
        "duration_s": duration,
        "dt": float(frame["t"].diff().iloc[1]),
        "solver": Solver().as_dict(),
    }
    paths = [write_table(frame, out / "time_history.csv", model=model, params=params, protocol=protocol)]
    paths += figures.time_history_figure(
        frame, out / "fig7_time_history", title=f"Time histories after {discard_periods} cycles (Fig. 7)"
    )
    return {"name": "time_history", "paths": [str(p) for p in paths], "seconds": _seconds(start), "frame": frame}


def poincare_study(
    model: Model, params: Mapping[str, float] | None, out: Path, *, discard_periods: int = 1600, points: int = 4300
) -> dict[str, Any]:
    start = time.perf_counter()
    frame = studies.poincare_map(model, params, discard_periods=discard_periods, points=points)
    protocol = {"discard_periods": discard_periods, "points": points, "solver": Solver().as_dict()}
    paths = [write_table(frame, out / "poincare_map.csv", model=model, params=params, protocol=protocol)]
    paths += figures.poincare_map_figure(
        frame,
        out / "fig8_poincare_map",
        title=f"Poincare maps, {points} points after {discard_periods} cycles (Fig. 8)",
    )
    return {"name": "poincare_map", "paths": [str(p) for p in paths], "seconds": _seconds(start), "frame": frame}


def lyapunov_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path,
    *,
    n_transient_periods: int = 400,
    n_periods: int = 2000,
) -> dict[str, Any]:
    start = time.perf_counter()
    table, history, spectrum = studies.lyapunov_tables(
        model, params, n_transient_periods=n_transient_periods, n_periods=n_periods
    )
    protocol = dict(spectrum.protocol)
    paths = [
        write_table(table, out / "lyapunov_spectrum.csv", model=model, params=params, protocol=protocol),
        write_table(history, out / "lyapunov_history.csv", model=model, params=params, protocol=protocol),
    ]
    paths += figures.lyapunov_figure(history, table, out / "lyapunov_spectrum")
    return {"name": "lyapunov", "paths": [str(p) for p in paths], "seconds": _seconds(start), "spectrum": spectrum}


def timeseries_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path,
    *,
    protocol: studies.SeriesProtocol = studies.SeriesProtocol(),
    executor: cf.Executor | None = None,
) -> dict[str, Any]:
    """Section 3's table: D2 and the dominant exponent per coordinate, beside the exact spectrum."""
    start = time.perf_counter()
    series = studies.sample_series(model, params, protocol)
    coords = list(studies.COORDINATES)
    proto = asdict(protocol)
    pool = executor or cf.ProcessPoolExecutor(max_workers=min(len(coords), os.cpu_count() or 1))
    try:
        futures = {c: pool.submit(studies.timeseries_coordinate, series[c].to_numpy(), proto) for c in coords}
        results = {c: f.result() for c, f in futures.items()}
    finally:
        if executor is None:
            pool.shutdown()
    _, _, exact = studies.lyapunov_tables(model, params)
    table = studies.timeseries_table(results, exact)
    validity = studies.physical_validity(model, params, series)
    protocol_meta = {**proto, "exact_spectrum": exact.protocol}
    paths = [write_table(table, out / "timeseries_table.csv", model=model, params=params, protocol=protocol_meta)]
    supporting = {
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
                }
            )
            for c, r in results.items()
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
        ],
    }
    for name, frames in supporting.items():
        frame = pd.concat(frames, ignore_index=True)
        paths.append(write_table(frame, out / f"{name}.csv", model=model, params=params, protocol=protocol_meta))
    paths.append(
        write_table(validity, out / "physical_validity.csv", model=model, params=params, protocol=protocol_meta)
    )
    paths += figures.timeseries_figures(results, table, out)
    return {"name": "timeseries", "paths": [str(p) for p in paths], "seconds": _seconds(start), "table": table}


def continuation_study(
    model: Model,
    params: Mapping[str, float] | None,
    out: Path,
    *,
    param: str = "f",
    start: float = 0.5,
    stop: float = 6.0,
    sweep: pd.DataFrame | None = None,
    jumps: pd.DataFrame | None = None,
    states: pd.DataFrame | None = None,
) -> dict[str, Any]:
    """Every periodic branch in [start, stop] with its stability and bifurcations; the jumps labelled.

    Branches start from the attractors at both ends and, given the sweep's end ``states``, from
    the attractors the sweeps visited (every 0.1 Hz)."""
    start_time = time.perf_counter()
    seeds = studies.sweep_seeds(states, model) if states is not None and param == "f" else []
    seeds = [(v, y) for v, y in seeds if start <= v <= stop]
    branches = studies.periodic_branches(model, params, param, start, stop, seeds=seeds)
    table = studies.continuation_table(model, branches)
    protocol = {
        "param": param,
        "start": start,
        "stop": stop,
        "shooting": "DOP853 rtol 1e-11",
        "newton_tol": 1e-9,
        "period_doubled_branches": True,
        "end_reasons": {label: b.end_reason for label, b in branches},
    }
    paths = [write_table(table, out / f"continuation_{param}.csv", model=model, params=params, protocol=protocol)]
    labelled = None
    if jumps is not None and param == "f":
        labelled = studies.label_jumps(jumps, table)
        paths.append(
            write_table(
                labelled, out / "frequency_response_jumps_labelled.csv", model=model, params=params, protocol=protocol
            )
        )
    paths += figures.continuation_figure(
        table, sweep if param == "f" else None, out / f"continuation_{param}", param=param
    )
    return {
        "name": f"continuation_{param}",
        "paths": [str(p) for p in paths],
        "seconds": _seconds(start_time),
        "table": table,
        "labelled": labelled,
    }


def reproduce_paper(
    out: Path | str = "results/paper", *, workers: int | None = None, progress: bool = True, fig6_step_deg: float = 0.25
) -> dict[str, Any]:
    """Every figure and table of the paper with its exact protocol; returns the run summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model = load_model("halfcar")
    base = model.default_params()
    started = time.perf_counter()
    summary: dict[str, Any] = {"model": model.name, "code_sha256": model.code_hash, "studies": {}}
    with cf.ProcessPoolExecutor(max_workers=workers) if workers else default_executor(os.cpu_count() or 1) as pool:
        fig3 = frequency_response_study(model, base, out, executor=pool, progress=progress)
        default = studies.Dwell()
        results = [
            fig3,
            dwell_study(
                model,
                base,
                out,
                executor=pool,
                progress=progress,
                measure_periods=default.measure_periods,
                computed={default.transient_periods + default.measure_periods: fig3},
            ),
            bifurcation_study(
                model,
                FIG4_PARAMS,
                out,
                param="c_r2u",
                values=linspace(0.0, 3000.0, 151),
                executor=pool,
                progress=progress,
                figure_stem="fig4_bifurcation_c_r2u",
                title=r"Fig. 4: $\theta$ at the Poincare section vs $c_{r2u}$ ($c_{r2d}$ = 360 kg/s)",
            ),
            bifurcation_study(
                model,
                base,
                out,
                param="alpha",
                values=linspace(0.0, 2 * math.pi, 361),
                executor=pool,
                progress=progress,
                figure_stem="fig5_bifurcation_alpha",
                title=r"Fig. 5: $\theta$ at the Poincare section vs $\alpha$ (1 degree steps)",
            ),
        ]
        for letter, (a, b) in zip("ab", FIG6_RANGES):
            n = round(math.degrees(b - a) / fig6_step_deg) + 1
            results.append(
                bifurcation_study(
                    model,
                    base,
                    out,
                    param="alpha",
                    values=linspace(a, b, n),
                    executor=pool,
                    progress=progress,
                    name=f"bifurcation_alpha_fig6{letter}",
                    figure_stem=f"fig6{letter}_bifurcation_alpha",
                    title=rf"Fig. 6({letter}): enlargement, $\alpha$ in {fig6_step_deg} degree steps",
                )
            )
        results.append(timeseries_study(model, base, out, executor=pool))
    response = results[0]
    results.append(
        continuation_study(
            model, base, out, sweep=response["table"], jumps=response["jumps"], states=response["states"]
        )
    )
    results += [
        time_history_study(model, base, out),
        poincare_study(model, base, out),
        lyapunov_study(model, base, out),
        convergence_study(model, base, out),
    ]
    for r in results:
        summary["studies"][r["name"]] = {"seconds": r["seconds"], "paths": r["paths"]}
    summary["seconds"] = _seconds(started)
    (out / "run.json").write_text(json.dumps(summary, indent=2) + "\n")
    page, md = report.build_report(out)
    summary["report"] = {
        "html": str(page),
        "markdown": str(md),
        "browser_check": report.check_in_browser(page, out / "report_screenshot.png"),
    }
    (out / "run.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def convergence_study(model: Model, params: Mapping[str, float] | None, out: Path) -> dict[str, Any]:
    """The tolerance ladder of ``halfcar convergence`` (the paper's "step size was verified")."""
    from .convergence import convergence_study as ladder
    from .convergence import protocol

    start = time.perf_counter()
    frame = ladder(model, params)
    paths = [write_table(frame, out / "convergence.csv", model=model, params=params, protocol=protocol())]
    return {"name": "convergence", "paths": [str(p) for p in paths], "seconds": _seconds(start), "table": frame}
