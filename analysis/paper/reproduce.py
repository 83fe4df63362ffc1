"""Reproduce the whole paper: every study with the paper's protocols, then the report.

:func:`reproduce_paper` is one client of the studies: it passes the half-car, the paper's
parameters and ranges (:mod:`analysis.paper.constants`), the coordinates the paper shows and
its figure names, and adds what only the paper needs (the dwell study behind our choice of
dwell, the physical validity of the chaotic motion, the report).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from ..engine.model import Model, load_model
from ..engine.sweeps import linspace
from ..engine.workers import gather, process_pool, run_beside
from ..studies.base import StudyResult, Writer
from ..studies.bifurcation import bifurcation_study
from ..studies.chaos_map import chaos_map_study
from ..studies.convergence import convergence_study
from ..studies.diagnostics import diagnostics_study
from ..studies.frequency_response import (
    dwell_figure,
    frequency_response_study,
    frequency_values,
    response_columns,
)
from . import constants as C
from .contact import reproduce_contact
from .document import check_in_browser
from .protocols import chaotic_point_studies, continuation_over_figure3, figure3, figure5
from .report import build_report
from .validity import physical_validity

#: The titles of the half-car's Fig. 3 and of its continuation.
FIG3_TITLE = "Frequency response (Fig. 3): thin lines mark detected jumps"
CONTINUATION_TITLE = "Periodic branches by continuation: stable solid, unstable dashed; over the sweeps of Fig. 3"


def dwell_study(
    model: Model,
    params: Mapping[str, float],
    out: Path,
    *,
    dwells: Sequence[int] = C.DWELLS,
    executor: Any = None,
    progress: bool = True,
    computed: Mapping[int, StudyResult] | None = None,
) -> StudyResult:
    """Fig. 3's response for several dwells (periods per step), to justify the default dwell.

    ``computed`` maps a dwell to a frequency response already run with it, used instead of
    running it again.

    Parameters
    ----------
    model : Model
        The paper's model.
    params : mapping of str to float
        Its parameters.
    out : pathlib.Path
        Output directory.
    dwells : sequence of int, optional
        Periods per step.
    executor : concurrent.futures.Executor, optional
        Where the sweeps run.
    progress : bool, optional
        Show progress bars.
    computed : mapping of int to StudyResult, optional
        Responses already run, by dwell.

    Returns
    -------
    StudyResult
        ``dwell_jumps`` and the comparison figure.
    """
    writer = Writer("dwell", model, params, out)
    measure = C.FIG3_DWELL.measure_periods
    start, stop, step = C.FIG3_RANGE
    tables, rows = {}, []
    for dwell in dwells:
        result = (computed or {}).get(dwell) or frequency_response_study(
            model,
            params,
            out / "dwell",
            values=frequency_values(start, stop, step),
            param="f",
            dwell=C.study_dwell(dwell),
            coordinates=C.COORDINATES,
            executor=executor,
            progress=progress,
            name=f"frequency_response_dwell{dwell}",
            figure_stem=None,
            protocol={"f_start": start, "f_stop": stop, "f_step": step},
        )
        tables[dwell] = result.tables[result.name]
        rows.append(result.data["jumps"].assign(dwell_periods=dwell))
    summary = pd.concat(rows, ignore_index=True)
    columns = response_columns(model, "f")
    writer.table("dwell_jumps", summary, {"dwells": list(dwells), "measure_periods": measure}, columns=columns)
    writer.figure(dwell_figure(model, tables, out / "dwell_frequency_response", coordinate="x_b"))
    return writer.result(jumps=summary)


def bifurcation_figures(
    model: Model, base: Mapping[str, float], out: Path, *, executor: Any, progress: bool, fig6_step_deg: float
) -> list[StudyResult]:
    """Figs. 4, 5 and 6(a)-(b): theta at the section against c_r2u and alpha, with lambda_1.

    Parameters
    ----------
    model : Model
        The paper's model.
    base : mapping of str to float
        Its parameters.
    out : pathlib.Path
        Output directory.
    executor : concurrent.futures.Executor
        Where the points run.
    progress : bool
        Show progress bars.
    fig6_step_deg : float
        Fig. 6's alpha step [degrees].

    Returns
    -------
    list of StudyResult
        One per figure.
    """
    common = {
        "periods": C.SECTION_PERIODS,
        "keep": C.SECTION_KEEP,
        "coordinates": (C.SECTION_COORDINATE,),
        "executor": executor,
        "progress": progress,
    }
    lo, hi, num = C.FIG4_RANGE
    results = [
        bifurcation_study(
            model,
            C.FIG4_PARAMS,
            out,
            param="c_r2u",
            values=linspace(lo, hi, num),
            figure_stem="fig4_bifurcation_c_r2u",
            title=r"Fig. 4: $\theta$ at the Poincare section vs $c_{r2u}$ ($c_{r2d}$ = 360 kg/s)",
            **common,
        )
    ]
    fig5_title = r"Fig. 5: $\theta$ at the Poincare section vs $\alpha$ (1 degree steps)"
    results.append(figure5(model, base, out, executor=executor, progress=progress, title=fig5_title))
    for letter, (a, b) in zip("ab", C.FIG6_RANGES):
        n = round(math.degrees(b - a) / fig6_step_deg) + 1
        results.append(
            bifurcation_study(
                model,
                base,
                out,
                param="alpha",
                values=linspace(a, b, n),
                degrees=True,
                name=f"bifurcation_alpha_fig6{letter}",
                figure_stem=f"fig6{letter}_bifurcation_alpha",
                title=rf"Fig. 6({letter}): enlargement, $\alpha$ in {fig6_step_deg} degree steps",
                **common,
            )
        )
    return results


def coarse_chaos_map(
    model: Model, base: Mapping[str, float], out: Path, *, executor: Any, progress: bool
) -> StudyResult:
    """The coarse chaos map of the (f, alpha) plane, with Fig. 5's line and Fig. 7's point marked.

    Parameters
    ----------
    model : Model
        The half-car.
    base : mapping
        Its parameters.
    out : pathlib.Path
        Output directory.
    executor, progress
        Where the points run; whether to show progress.

    Returns
    -------
    StudyResult
        The map's table and figure.
    """
    (f_lo, f_hi, f_num), (a_lo, a_hi, a_num) = C.CHAOS_MAP_COARSE
    return chaos_map_study(
        model,
        base,
        out,
        x="f",
        x_values=linspace(f_lo, f_hi, f_num),
        y="alpha",
        y_values=linspace(a_lo, a_hi, a_num),
        periods=C.SECTION_PERIODS,
        keep=C.SECTION_KEEP,
        y_degrees=True,
        marks=(
            {"x": C.CHAOTIC_POINT["f"], "label": "Fig. 5: alpha swept at f = 3.6 Hz"},
            {"x": C.CHAOTIC_POINT["f"], "y": C.CHAOTIC_POINT["alpha"], "label": "Fig. 7: f = 3.6 Hz, alpha = pi/9"},
        ),
        executor=executor,
        progress=progress,
        title="Chaos map of the paper's half-car: lambda_1 over (f, alpha); numbers: the period of a periodic attractor",
    )


def section3_table(model: Model, base: Mapping[str, float], out: Path, *, executor: Any) -> StudyResult:
    """Section 3's table (D2 and Wolf exponents per coordinate) and the physical validity of the motion.

    Parameters
    ----------
    model : Model
        The paper's model.
    base : mapping of str to float
        Its parameters.
    out : pathlib.Path
        Output directory.
    executor : concurrent.futures.Executor
        Where the coordinates' diagnostics run.

    Returns
    -------
    StudyResult
        The time-series tables, with the paper's columns, and ``physical_validity``.
    """
    result = diagnostics_study(
        model,
        base,
        out,
        protocol=C.SERIES,
        coordinates=C.COORDINATES,
        reference=C.PAPER_TIMESERIES,
        reference_name="paper",
        executor=executor,
    )
    validity = physical_validity(model, base, result.data["series"])
    writer = Writer("physical_validity", model, base, out)
    writer.table("physical_validity", validity, result.data["protocol_meta"])
    result.paths += writer.paths
    result.tables["physical_validity"] = validity
    return result


def _all_studies(
    model: Model, base: dict[str, float], out: Path, pool: Any, progress: bool, fig6_step_deg: float
) -> list[StudyResult]:
    """Every study: the sweeps on the pool, and beside them, as jobs of the same pool, the studies of one run.

    The sweeps are Figs. 3-6, the Section 3 table, the chaos map and the contact model's; the
    studies of one run (one core each) start as soon as what they need exists (Fig. 3 for the
    continuation), so that both cores stay busy while they run.
    """
    fig3 = figure3(model, base, out, executor=pool, progress=progress, title=FIG3_TITLE)
    single_runs = _single_run_studies(model, base, out, pool, fig3=fig3)
    default_dwell = C.FIG3_DWELL.transient_periods + C.FIG3_DWELL.measure_periods
    results = [
        fig3,
        dwell_study(model, base, out, executor=pool, progress=progress, computed={default_dwell: fig3}),
    ]
    results += bifurcation_figures(model, base, out, executor=pool, progress=progress, fig6_step_deg=fig6_step_deg)
    results.append(section3_table(model, base, out, executor=pool))
    results.append(coarse_chaos_map(model, base, out, executor=pool, progress=progress))
    bilateral = {r.name: r for r in results}
    results += reproduce_contact(out, bilateral, executor=pool, progress=progress)
    continuation, chaotic, convergence = gather(single_runs)
    return [*results, continuation, *chaotic, convergence]


def _single_run_studies(model: Model, base: dict[str, float], out: Path, pool: Any, *, fig3: StudyResult) -> list[Any]:
    """The studies of one orbit or one run, as jobs of ``pool``: continuation over Fig. 3's sweeps,
    Figs. 7-8 and the spectrum, the ladder (futures of a StudyResult, a list of them, a StudyResult)."""
    titles = (
        f"Time histories after {C.DISCARD_PERIODS} cycles (Fig. 7)",
        f"Poincare maps, {C.FIG8_POINTS} points after {C.DISCARD_PERIODS} cycles (Fig. 8)",
    )
    return [
        run_beside(pool, continuation_over_figure3, model, base, out, fig3, title=CONTINUATION_TITLE),
        run_beside(pool, chaotic_point_studies, model, base, out, titles=titles),
        run_beside(
            pool, convergence_study, model, base, out, periodic=C.PERIODIC_CASE, coordinate=C.SECTION_COORDINATE
        ),
    ]


def reproduce_paper(
    out: Path | str = "results/paper",
    *,
    workers: int | None = None,
    progress: bool = True,
    fig6_step_deg: float = C.FIG6_STEP_DEG,
    browser_check: bool = True,
) -> dict[str, Any]:
    """Every figure and table of the paper with its protocol, then the report.

    Parameters
    ----------
    out
        Output directory.
    workers
        Worker processes of the sweeps and of the studies of one run beside them (default: all cores).
    progress
        Show progress bars.
    fig6_step_deg
        The step of Fig. 6's enlargements [degrees].
    browser_check
        Open the report in headless Chromium (when installed) and count broken images.

    Returns
    -------
    dict
        The run summary written to ``run.json``: each study's time, files, sweep points and failed points
        (with the first failure's message), and the report.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model = load_model(C.MODEL)
    base = model.default_params()
    started = time.perf_counter()
    summary: dict[str, Any] = {"model": model.name, "code_sha256": model.code_hash, "studies": {}}
    with process_pool(workers) as pool:
        results = _all_studies(model, base, out, pool, progress, fig6_step_deg)
    for r in results:
        failed, points = r.failed_points
        summary["studies"][r.name] = {
            "seconds": r.seconds,
            "paths": [str(p) for p in r.paths],
            "points": points,
            "failed_points": failed,
            "unit": r.failed_unit,
            "first_error": next((s["first_error"] for s in r.sweeps if s["failed"]), ""),
        }
    summary["seconds"] = round(time.perf_counter() - started, 3)
    (out / "run.json").write_text(json.dumps(summary, indent=2) + "\n")
    page, md = build_report(out)
    summary["report"] = {
        "html": str(page),
        "markdown": str(md),
        "browser_check": check_in_browser(page, out / "report_screenshot.png") if browser_check else None,
    }
    (out / "run.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
