"""Command line: ``halfcar <study> [--set NAME=VALUE ...] [--out DIR]`` (also ``python -m analysis``).

One subcommand per study; each writes tidy CSV tables with JSON sidecars and
PNG + PDF figures into ``--out``. ``halfcar paper`` runs them all with the
paper's protocols. Sweeps run on a process pool (``--workers``) or on a Dask
cluster (``--dask ADDRESS``, optional dependency), resume after an
interruption, and record failed points as rows.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from .model import builtin_models, load_model


def parse_assignments(items: Sequence[str]) -> dict[str, float]:
    """``["f=3.0", "c_r2u=800"]`` -> ``{"f": 3.0, "c_r2u": 800.0}``, or a clear error."""
    result: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise SystemExit(f"--set expects NAME=VALUE, got {item!r}")
        try:
            result[name.strip()] = float(value)
        except ValueError:
            raise SystemExit(f"--set {name}: {value!r} is not a number") from None
    return result


def _executor(args: argparse.Namespace) -> Any:
    """A process pool of --workers, or a Dask cluster's executor with --dask ADDRESS."""
    if getattr(args, "dask", None):
        try:
            from distributed import Client
        except ImportError:
            raise SystemExit("--dask needs the optional dependency: pip install 'halfcar-chaos[dask]'") from None
        return Client(args.dask).get_executor()
    return cf.ProcessPoolExecutor(max_workers=getattr(args, "workers", None) or os.cpu_count() or 1)


def _study_setup(args: argparse.Namespace) -> tuple[Any, dict[str, float], Path]:
    model = load_model(args.model)
    params = model.params(parse_assignments(args.set))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    return model, params, out


def _report(result: dict[str, Any]) -> int:
    for path in result["paths"]:
        print(f"wrote {path}")
    print(f"{result['name']}: {result['seconds']:.1f} s")
    return 0


def cmd_build(args: argparse.Namespace) -> int:
    """Compile the built-in models (or load them from the cache) and say how long it took."""
    names = args.models or builtin_models()
    for name in names:
        start = time.perf_counter()
        model = load_model(name)
        native = model.native
        what = "compiled" if native.compiled else "loaded from cache"
        print(f"{name:<14s} {what:<18s} {time.perf_counter() - start:6.2f} s  {native.path}")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    """Parameters, states and derived quantities of a model."""
    model = load_model(args.model)
    p = model.params(parse_assignments(args.set))
    print(f"{model.name}: {model.title}")
    print(f"  generated-code sha256 {model.code_hash}")
    print("  states: " + ", ".join(f"{n} [{u}]" for n, u in zip(model.state_names, model.state_units)))
    print("  parameters:")
    for name, info in model.parameters.items():
        frozen = "  (frozen)" if info.frozen is not None else ""
        print(f"    {name:<8s} = {p[name]:<12.6g} {info.unit:<8s} {info.description}{frozen}")
    print("  derived:")
    for name, value in model.derived(p).items():
        print(f"    {name:<16s} = {value:.6g}")
    return 0


def cmd_convergence(args: argparse.Namespace) -> int:
    """Poincare section and largest exponent at successively tighter tolerances (and RK4 step counts)."""
    from .convergence import convergence_study, protocol
    from .tables import write_table

    model, params, out = _study_setup(args)
    frame = convergence_study(model, params)
    path = write_table(frame, out / "convergence.csv", model=model, params=params, protocol=protocol())
    with pd.option_context("display.width", 200, "display.max_columns", 20, "display.float_format", "{:.3g}".format):
        print(frame.to_string(index=False))
    print(f"wrote {path}")
    return 0


def cmd_frequency_response(args: argparse.Namespace) -> int:
    """Fig. 3: max |x| against f, swept up and down."""
    from .reproduce import frequency_response_study
    from .studies import Dwell

    if not 1 <= args.measure < args.dwell:
        raise SystemExit(f"--measure {args.measure} must be at least 1 and less than --dwell {args.dwell}")
    model, params, out = _study_setup(args)
    dwell = Dwell(transient_periods=args.dwell - args.measure, measure_periods=args.measure)
    with _executor(args) as pool:
        result = frequency_response_study(
            model, params, out, f_start=args.f_start, f_stop=args.f_stop, f_step=args.f_step, dwell=dwell, executor=pool
        )
    print(result["jumps"].to_string(index=False))
    return _report(result)


def cmd_bifurcation(args: argparse.Namespace) -> int:
    """Figs. 4-6: a coordinate at the Poincare section against a parameter, with lambda_1."""
    from .reproduce import bifurcation_study
    from .sweeps import linspace

    model, params, out = _study_setup(args)
    scale = math.pi / 180 if args.degrees else 1.0
    values = linspace(args.start * scale, args.stop * scale, args.num)
    with _executor(args) as pool:
        result = bifurcation_study(
            model,
            params,
            out,
            param=args.param,
            values=values,
            periods=args.periods,
            keep=args.keep,
            lyapunov=not args.no_lyapunov,
            executor=pool,
        )
    return _report(result)


def cmd_time_history(args: argparse.Namespace) -> int:
    """Fig. 7: time histories after a transient."""
    from .reproduce import time_history_study

    model, params, out = _study_setup(args)
    return _report(
        time_history_study(model, params, out, discard_periods=args.discard, duration=args.duration, dt=args.dt)
    )


def cmd_poincare(args: argparse.Namespace) -> int:
    """Fig. 8: Poincare maps."""
    from .reproduce import poincare_study

    model, params, out = _study_setup(args)
    return _report(poincare_study(model, params, out, discard_periods=args.discard, points=args.points))


def cmd_lyapunov(args: argparse.Namespace) -> int:
    """The exact Lyapunov spectrum with its convergence plot."""
    from .reproduce import lyapunov_study

    model, params, out = _study_setup(args)
    result = lyapunov_study(model, params, out, n_transient_periods=args.transient, n_periods=args.periods)
    s = result["spectrum"]
    print(s.to_frame().to_string(index=False))
    print(f"sum {s.exponents.sum():.6f} 1/s, mean trace J {s.mean_trace:.6f} 1/s, Kaplan-Yorke {s.kaplan_yorke:.3f}")
    return _report(result)


def cmd_timeseries(args: argparse.Namespace) -> int:
    """Section 3's table: D2 and the dominant exponent per coordinate, beside the exact exponent."""
    from .reproduce import timeseries_study
    from .studies import SeriesProtocol

    model, params, out = _study_setup(args)
    protocol = SeriesProtocol(discard_periods=args.discard, dt=args.dt, samples=args.samples)
    with _executor(args) as pool:
        result = timeseries_study(model, params, out, protocol=protocol, executor=pool)
    with pd.option_context("display.width", 220, "display.max_columns", 30, "display.float_format", "{:.3g}".format):
        print(result["table"].to_string(index=False))
    return _report(result)


def cmd_continuation(args: argparse.Namespace) -> int:
    """Periodic branches by shooting and pseudo-arclength continuation, with Floquet stability."""
    from .reproduce import continuation_study

    model, params, out = _study_setup(args)
    tables: dict[str, pd.DataFrame | None] = {"sweep": None, "jumps": None, "states": None}
    if args.param == "f":  # a frequency response in --out seeds the continuation and is overlaid
        for key, name in (("sweep", ""), ("jumps", "_jumps"), ("states", "_states")):
            path = out / f"frequency_response{name}.csv"
            if path.exists():
                tables[key] = pd.read_csv(path, keep_default_na=False, na_values=[""])
    result = continuation_study(model, params, out, param=args.param, start=args.start, stop=args.stop, **tables)
    bif = result["table"][result["table"]["bifurcation"] != ""]
    print(bif[["branch", "periods", "value", "bifurcation", "max_abs_multiplier"]].to_string(index=False))
    if result["labelled"] is not None:
        print(result["labelled"].to_string(index=False))
    return _report(result)


def cmd_bench(args: argparse.Namespace) -> int:
    """Benchmarks beside SciPy (and JiTCODE when installed): tables, work-precision plot, ratios."""
    from .bench import run_bench

    result = run_bench(Path(args.out), quick=args.quick)
    print(result["summary"])
    return _report(result)


def cmd_paper(args: argparse.Namespace) -> int:
    """Every figure and table of the paper, with its exact protocol."""
    from .reproduce import reproduce_paper

    summary = reproduce_paper(Path(args.out), workers=args.workers)
    for name, study in summary["studies"].items():
        print(f"{name:<36s} {study['seconds']:7.1f} s")
    print(f"{'all studies':<36s} {summary['seconds']:7.1f} s -> {args.out}")
    print(f"report: {summary['report']['html']} and {summary['report']['markdown']}")
    check = summary["report"]["browser_check"]
    if check is None:
        print("report: no Chromium installed, so the HTML was not checked in a browser (apt-get install chromium)")
    else:
        print(
            f"report: Chromium loaded {check['images']} images, {check['broken']} broken; screenshot {check['screenshot']}"
        )
        if check["broken"] != 0 or check["external_references"] != 0:
            print("report: the HTML is not self-contained or has broken images", file=sys.stderr)
            return 1
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """Rebuild the reproduction report from the tables in --out (no computing)."""
    from .report import build_report, check_in_browser

    page, md = build_report(Path(args.out))
    print(f"wrote {page}\nwrote {md}")
    if args.browser:
        check = check_in_browser(page, Path(args.out) / "report_screenshot.png")
        print(f"browser check: {check}")
        return 0 if check is not None and check["broken"] == 0 else 1
    return 0


def add_common(p: argparse.ArgumentParser, default_out: str, *, workers: bool = False) -> None:
    p.add_argument("--model", default="halfcar", help="built-in model name or spec file (default: halfcar)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override a parameter (repeatable)")
    p.add_argument("--out", default=default_out, help=f"output directory (default: {default_out})")
    if workers:
        p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
        p.add_argument("--dask", default=None, metavar="ADDRESS", help="run on a Dask cluster (scheduler address)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="halfcar", description="Zhu & Ishitobi (2004) half-car: studies and tools")
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name: str, fn: Callable[[argparse.Namespace], int], help_text: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(func=fn)
        return p

    b = add("build", cmd_build, "compile the built-in models and report the time")
    b.add_argument("models", nargs="*", help="model names (default: all built-in)")
    i = add("info", cmd_info, "show a model's states, parameters and derived quantities")
    i.add_argument("--model", default="halfcar")
    i.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override a parameter")
    c = add("convergence", cmd_convergence, "the Poincare section and Lyapunov exponent at tighter tolerances")
    add_common(c, "results/convergence")

    fr = add("frequency-response", cmd_frequency_response, "Fig. 3: frequency response, f swept up and down")
    add_common(fr, "results/frequency-response", workers=True)
    fr.add_argument("--f-start", type=float, default=0.01)
    fr.add_argument("--f-stop", type=float, default=6.0)
    fr.add_argument("--f-step", type=float, default=0.01)
    fr.add_argument("--dwell", type=int, default=100, help="periods per frequency step (default 100)")
    fr.add_argument("--measure", type=int, default=20, help="of which measured at the end (default 20)")

    bi = add("bifurcation", cmd_bifurcation, "Figs. 4-6: bifurcation diagram of theta at the Poincare section")
    add_common(bi, "results/bifurcation", workers=True)
    bi.add_argument("--param", required=True, help="parameter to vary, e.g. c_r2u or alpha")
    bi.add_argument("--start", type=float, required=True)
    bi.add_argument("--stop", type=float, required=True)
    bi.add_argument("--num", type=int, required=True, help="number of values, ends included")
    bi.add_argument("--degrees", action="store_true", help="--start/--stop are in degrees (for angles)")
    bi.add_argument("--periods", type=int, default=1440, help="forcing periods per value (default 1440)")
    bi.add_argument("--keep", type=int, default=250, help="last Poincare points kept (default 250)")
    bi.add_argument("--no-lyapunov", action="store_true", help="skip the largest Lyapunov exponent")

    th = add("time-history", cmd_time_history, "Fig. 7: time histories after a transient")
    add_common(th, "results/time-history")
    th.add_argument("--discard", type=int, default=1600, help="forcing cycles discarded (default 1600)")
    th.add_argument("--duration", type=float, default=10.0, help="seconds recorded (default 10)")
    th.add_argument("--dt", type=float, default=None, help="sampling interval (default T/50)")

    pm = add("poincare", cmd_poincare, "Fig. 8: Poincare maps")
    add_common(pm, "results/poincare")
    pm.add_argument("--discard", type=int, default=1600)
    pm.add_argument("--points", type=int, default=4300)

    ly = add("lyapunov", cmd_lyapunov, "the Lyapunov spectrum from the variational equations")
    add_common(ly, "results/lyapunov")
    ly.add_argument("--transient", type=int, default=400, help="transient periods (default 400)")
    ly.add_argument("--periods", type=int, default=2000, help="averaging periods (default 2000)")

    ts = add("timeseries", cmd_timeseries, "Section 3's table: D2 and Wolf exponents per coordinate")
    add_common(ts, "results/timeseries", workers=True)
    ts.add_argument("--discard", type=int, default=1600, help="forcing cycles discarded (default 1600)")
    ts.add_argument("--dt", type=float, default=0.0043, help="sampling interval in s (default 0.0043)")
    ts.add_argument("--samples", type=int, default=100_000, help="samples per series (default 10^5)")

    co = add("continuation", cmd_continuation, "periodic branches, Floquet stability and bifurcations (shooting)")
    add_common(co, "results/continuation")
    co.add_argument("--param", default="f", help="continuation parameter (default f)")
    co.add_argument("--start", type=float, default=0.5)
    co.add_argument("--stop", type=float, default=6.0)

    be = add("bench", cmd_bench, "benchmarks beside SciPy and JiTCODE, with the speed targets")
    be.add_argument("--out", default="results/bench")
    be.add_argument("--quick", action="store_true", help="tiny sizes (a smoke test, numbers meaningless)")

    rp = add("report", cmd_report, "rebuild the reproduction report from the tables of halfcar paper")
    rp.add_argument("--out", default="results/paper")
    rp.add_argument("--browser", action="store_true", help="also check it in headless Chromium (screenshot)")

    pa = add("paper", cmd_paper, "every figure and table of the paper into results/paper")
    pa.add_argument("--out", default="results/paper")
    pa.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print(
            f"halfcar {args.command}: interrupted; finished points are kept, the same command resumes", file=sys.stderr
        )
        return 130
    except (ValueError, KeyError, FileNotFoundError) as exc:
        print(f"halfcar {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
