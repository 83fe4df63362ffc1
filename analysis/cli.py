"""Command line: ``halfcar <command> [options]`` (also ``python -m analysis``).

Tools (``build``, ``info``, ``export-fmu``), one subcommand per registered study (:data:`analysis.studies.STUDIES`:
each writes tidy CSV tables with JSON sidecars and PNG + PDF figures into ``--out``, for any
model, built in or a spec file), the paper (``paper``, ``report``) and ``bench``. Sweeps run on
a process pool (``--workers``) or on a Dask cluster (``--dask ADDRESS``), resume after an
interruption, and record failed points as rows.

One error path (:func:`main`): a user's mistake is one or two lines,
``halfcar <command>: error: ...``, naming the input and the fix; exit status 2 for a usage
error (a bad option or parameter, an unknown model, a spec file that does not load), 1 for a
run that failed (a diverging integration, no compiler, an unwritable directory, a dead worker,
points of a sweep that failed: their rows are written all the same), 130 after Ctrl-C and 143
after SIGTERM (the finished points of a sweep are kept and the same command resumes), 141,
quietly, when the reader of stdout went away (``halfcar info | head``).
``--debug`` adds the traceback; anything else is a bug and says where to report it. Messages
go through :mod:`logging` (``--quiet``: warnings and errors only; ``--verbose``: debug), the
engine's loggers (``analysis.sweeps``, ``analysis.build``, ...) included.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import logging
import os
import select
import signal
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from derivation import __version__

from .engine.build import BuildError, CacheError, CompilerNotFoundError, LockBusy, exclusive_lock
from .engine.integrate import RAISING_HANDLERS, IntegrationError
from .engine.model import Model, builtin_models, load_model
from .engine.sweeps import LOCK_NAME
from .engine.workers import WorkerLost, process_pool
from .fmu import export_fmu
from .paper.document import check_in_browser
from .paper.report import build_report, require_tables
from .paper.reproduce import reproduce_paper
from .studies import STUDIES
from .studies.base import Context, Study, StudyResult, parse_assignments
from .studies.options import out_path, positive_float, positive_int

LOG = logging.getLogger("analysis.cli")

#: What an unexpected exception says after its message.
REPORT_BUG = (
    "this is a bug in halfcar-chaos: please open an issue in the project's tracker with the command line "
    "and what the same command prints with --debug"
)


class CommandError(Exception):
    """A failure to report in one line, with the exit status (2: usage, 1: the run failed).

    Parameters
    ----------
    message : str
        What went wrong and what to do.
    status : int, optional
        The exit status.
    """

    def __init__(self, message: str, status: int = 1):
        super().__init__(message)
        self.status = status


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C (finished points kept), with exit status 143."""


@contextlib.contextmanager
def _executor(args: argparse.Namespace) -> Iterator[Any]:
    """A process pool of --workers, or a Dask cluster's executor with --dask ADDRESS (its client closed after)."""
    if not getattr(args, "dask", None):
        with process_pool(getattr(args, "workers", None)) as pool:
            yield pool
        return
    try:
        from distributed import Client  # optional dependency
    except ImportError:
        raise CommandError("--dask needs the optional dependency: pip install 'halfcar-chaos[dask]'", 2) from None
    try:
        client = Client(args.dask, timeout=args.dask_timeout)
    except Exception as exc:  # distributed raises OSError, TimeoutError or its own CommClosedError
        raise CommandError(
            f"--dask {args.dask}: no Dask scheduler answered within {args.dask_timeout:g} s ({type(exc).__name__}: "
            f"{exc}); start one (`dask scheduler` prints its address) or run without --dask"
        ) from exc
    try:
        with client.get_executor() as executor:
            yield executor
    finally:
        client.close()


def prepare_out(out: Path, option: str = "--out") -> Path:
    """Create the output directory and check that it can be written, or a :class:`CommandError` saying why.

    Parameters
    ----------
    out : pathlib.Path
        The directory.
    option : str, optional
        The option that named it, for the message.

    Returns
    -------
    pathlib.Path
        ``out``.
    """
    if out.exists() and not out.is_dir():
        raise CommandError(
            f"{option} {out} is a file, not a directory: give a directory (it is created when missing)", 2
        )
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise CommandError(
            f"{option} {out} cannot be written ({type(exc).__name__}: {exc.strerror or exc}): choose another {option}"
        ) from exc
    return out


@contextlib.contextmanager
def output_lock(out: Path, option: str = "--out") -> Iterator[None]:
    """Hold the output directory's lock for the whole command: a second run into it fails at once, saying by whom.

    Parameters
    ----------
    out : pathlib.Path
        The output directory (:func:`prepare_out` first).
    option : str, optional
        The option that named it, for the message.

    Yields
    ------
    None
        While the lock is held.
    """
    try:
        with exclusive_lock(out / LOCK_NAME, what=f"the output directory {out}", wait=False):
            yield
    except LockBusy as exc:
        holder = exc.holder or "another process"
        raise CommandError(
            f"{option} {out} is in use by {holder}: wait for it to finish, or choose another {option}"
        ) from None


def _report(result: StudyResult, tables: Sequence[str], command: str, quiet: bool) -> int:
    for name in tables:
        if name in result.tables and not quiet:
            table = result.tables[name]
            if table.empty:
                print(f"{name}: no rows")
                continue
            with pd.option_context(
                "display.width", 220, "display.max_columns", 30, "display.float_format", "{:.4g}".format
            ):
                print(table.to_string(index=False))
    for path in result.paths:
        LOG.info(f"wrote {path}")
    failed, total = result.failed_points
    folders = sorted({str(p.parent) for p in result.paths})
    LOG.info(
        f"ran {command}: {len(result.paths)} files (plus each table's .json sidecar) in "
        f"{', '.join(folders) or '(none)'}, "
        f"{result.seconds:.1f} s" + (f", {failed} of {total} {result.failed_unit} failed" if failed else "")
    )
    if failed:
        first = next(s["first_error"] for s in result.sweeps if s["failed"])
        raise CommandError(
            f"{failed} of {total} {result.failed_unit} failed (first: {first}); the tables with their rows and "
            "messages are written"
        )
    return 0


#: The relative defect (:meth:`Model.periodicity_defect`) above which the forcing period is said not to be one.
PERIODICITY_TOLERANCE = 1e-6


def _warn_if_not_periodic(model: Model, params: dict[str, float]) -> None:
    """Warn when the spec's forcing_period is not a period of its right-hand side (the strobe would be no section)."""
    defect = model.periodicity_defect(params)
    if defect > PERIODICITY_TOLERANCE:
        LOG.warning(
            f"model {model.name!r}: its right-hand side at t + T differs from that at t by {defect:.2g} of how much "
            "it varies with t, "
            f"T = {model.forcing_period(params):.6g} s being the spec's forcing_period "
            f"({model.entry.get('forcing_period', '?')}): the strobe times kT are not a Poincare section of this "
            "forcing, and periods, sections and labels are not the motion's; check forcing_period (2 pi / omega for a "
            "frequency omega in rad/s)"
        )


def run_study(study: Study, args: argparse.Namespace) -> int:
    """Build the study's context from the common options and run it."""
    model = load_model(args.model, unfreeze=args.unfreeze)
    params = model.params(parse_assignments(args.set))
    coordinates = model.select(args.coordinate, what="--coordinate") if getattr(args, "coordinate", None) else None
    _warn_if_not_periodic(model, params)
    out = prepare_out(Path(args.out))
    ctx = Context(model, params, out, coordinates, progress=not args.quiet)
    with output_lock(out):
        if study.parallel:
            with _executor(args) as pool:
                ctx.executor = pool
                result = study.run(args, ctx)
        else:
            result = study.run(args, ctx)
    return _report(result, study.print_tables, args.command_line, args.quiet)


def cmd_build(args: argparse.Namespace) -> int:
    """Compile the built-in models (or load them from the cache) and say how long it took."""
    for name in args.models or builtin_models():
        start = time.perf_counter()
        native = load_model(name).native
        what = "compiled" if native.compiled else "loaded from cache"
        print(f"{name:<14s} {what:<18s} {time.perf_counter() - start:6.2f} s  {native.path}")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    """Parameters, states and derived quantities of a model."""
    model = load_model(args.model, unfreeze=args.unfreeze)
    p = model.params(parse_assignments(args.set))
    print(f"{model.name}: {model.title}")
    print(f"  compiled-code sha256 {model.code_hash} (generated C, integrators, compiler flags)")
    if model.origin != "generated":
        state = f"derived at run time: {model.origin}"
    elif model.stale:
        state = f"DIFFERS from generated/manifest.json's {model.manifest_hash}"
    else:
        state = "as generated/manifest.json records"
    print(f"  generated-C sha256   {model.source_hash} ({state})")
    print("  states: " + ", ".join(f"{n} [{u}]" for n, u in zip(model.state_names, model.state_units)))
    print(f"  observed: {', '.join(model.observed)}; section coordinate: {model.section_coordinate}")
    print("  parameters:")
    width = max(map(len, model.parameters), default=0)
    for name, info in model.parameters.items():
        frozen = "  (frozen)" if info.frozen is not None else ""
        print(f"    {name:<{width}s} = {p[name]:<12.6g} {info.unit:<8s} {info.description}{frozen}")
    print("  derived:")
    derived = model.derived(p)
    width = max(map(len, derived), default=0)
    for name, value in derived.items():
        print(f"    {name:<{width}s} = {value:.6g}")
    return 0


def fmu_path(out: Path) -> Path:
    """Check ``export-fmu --out`` before the FMU is compiled: a ``.fmu`` file name in a folder that can be written.

    Parameters
    ----------
    out : pathlib.Path
        The FMU to write (its folder is created when missing).

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    CommandError
        Saying what is wrong with ``--out``: exit status 2 for a name or a folder that cannot be
        one, 1 for a folder that cannot be written.
    """
    if out.suffix != ".fmu":
        raise CommandError(f"--out {out}: an FMU's file name ends in .fmu", 2)
    if out.is_dir():
        raise CommandError(f"--out {out} is a directory: give the FMU's file name", 2)
    nearest = next((p for p in out.parents if p.exists()), None)
    if nearest is not None and not nearest.is_dir():
        raise CommandError(f"--out {out}: {nearest} is a file, not a folder", 2)
    prepare_out(out.parent)  # its message names the folder that cannot be written
    return out


def cmd_export_fmu(args: argparse.Namespace) -> int:
    """Write an FMI 2.0 FMU (Model Exchange and Co-Simulation) of a model, its binary compiled here."""
    model = load_model(args.model, unfreeze=args.unfreeze)
    out = fmu_path(Path(args.out) if args.out else Path(f"{model.name}.fmu"))
    try:
        path = export_fmu(model, out, event_indicators=args.event_indicators)
    except RuntimeError as exc:  # no compiler, a failed build, an unsupported platform
        raise CommandError(str(exc)) from exc
    frozen = sum(info.frozen is not None for info in model.parameters.values())
    n_events = len(model.entry.get("switches", [])) if args.event_indicators else 0
    LOG.info(
        f"wrote {path}: FMI 2.0 Model Exchange + Co-Simulation of {model.name}, {model.n_state} states, "
        f"{len(model.param_names)} parameters ({frozen} frozen: constant), {len(model.output_names)} outputs, "
        f"{n_events} event indicators"
    )
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """Benchmarks beside SciPy (and JiTCODE when installed): tables, work-precision plot, ratios."""
    from .bench import run_bench  # SymPy and the peers' printers: loaded only for the bench

    out = prepare_out(Path(args.out))
    with output_lock(out):
        result = run_bench(out, quick=args.quick, standard_map=args.standard_map)
    print(result["summary"])
    for path in result["paths"]:
        LOG.info(f"wrote {path}")
    LOG.info(f"ran {args.command_line}: {len(result['paths'])} files in {out}, {result['seconds']:.1f} s")
    return 0


def cmd_paper(args: argparse.Namespace) -> int:
    """Every figure and table of the paper, with its exact protocol."""
    out = prepare_out(Path(args.out))
    with output_lock(out):
        summary = reproduce_paper(out, workers=args.workers, progress=not args.quiet)
    for name, study in summary["studies"].items():
        failed = (
            f"  {study['failed_points']} of {study['points']} {study.get('unit', 'points')} failed"
            if study["failed_points"]
            else ""
        )
        print(f"{name:<36s} {study['seconds']:7.1f} s{failed}")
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
    failing = [name for name, study in summary["studies"].items() if study["failed_points"]]
    if failing:
        raise CommandError(
            f"points or estimates failed in {', '.join(failing)}; the first in {failing[0]}: "
            f"{summary['studies'][failing[0]]['first_error']}; their rows say why, and the report is written"
        )
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """Rebuild the reproduction report from the tables in --out (no computing)."""
    require_tables(Path(args.out))  # before the lock, which would leave a file in the directory
    out = prepare_out(Path(args.out))
    with output_lock(out):
        page, md = build_report(out)
    print(f"wrote {page}\nwrote {md}")
    if args.browser:
        check = check_in_browser(page, Path(args.out) / "report_screenshot.png")
        print(f"browser check: {check}")
        return 0 if check is not None and check["broken"] == 0 else 1
    return 0


def add_unfreeze(p: argparse.ArgumentParser) -> None:
    """``--unfreeze``: the model with no frozen parameters (the studies, ``info`` and ``export-fmu``)."""
    p.add_argument(
        "--unfreeze",
        action="store_true",
        help="the model with no frozen parameters, e.g. the half-car's spring exponents free (derived at "
        "run time; default: as generated)",
    )


def add_common(p: argparse.ArgumentParser, study: Study) -> None:
    """The options every study takes: model, parameters, output, and (when used) coordinates and workers."""
    p.add_argument("--model", default="halfcar", help="built-in model name or spec file *.py (default: halfcar)")
    add_unfreeze(p)
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a parameter, in its own unit (`halfcar info` lists them; repeatable; default: none)",
    )
    p.add_argument(
        "--out", type=out_path, default=study.default_out, help=f"output directory (default: {study.default_out})"
    )
    p.add_argument("--format", choices=("csv", "parquet"), default="csv", help="tables as csv (default) or parquet")
    if study.coordinates:
        p.add_argument(
            "--coordinate",
            action="append",
            default=[],
            metavar="NAME",
            help="a coordinate to plot, and to tabulate where a table is per coordinate (frequency-response, timeseries; repeatable; default: the model's observed coordinates)",
        )
    if study.parallel:
        p.add_argument("--workers", type=positive_int, default=None, help="worker processes (default: all cores)")
        p.add_argument(
            "--dask",
            default=None,
            metavar="ADDRESS",
            help="run on a Dask cluster: its scheduler's address, e.g. tcp://host:8786 (default: a local process pool)",
        )
        p.add_argument(
            "--dask-timeout",
            type=positive_float,
            default=10.0,
            metavar="SECONDS",
            help="seconds to wait for the Dask scheduler to answer (default 10 s)",
        )


def build_parser() -> argparse.ArgumentParser:
    """The ``halfcar`` argument parser: tools, one subcommand per registered study, the paper, bench."""
    parser = argparse.ArgumentParser(
        prog="halfcar", description="Derived vehicle models: studies on any model, and the Zhu & Ishitobi (2004) paper"
    )
    parser.add_argument("--version", action="version", version=f"halfcar-chaos {__version__}")
    add_run_options(parser, argparse.SUPPRESS)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    add = functools.partial(_subcommand, sub)
    _add_model_tools(add)
    for study in STUDIES:
        p = add(study.name, functools.partial(run_study, study), study.help, study.example)
        add_common(p, study)
        study.add_arguments(p)
    _add_paper_commands(add)
    _add_export_fmu(add)
    be = add(
        "bench",
        cmd_bench,
        "benchmarks beside SciPy, JiTCODE, numbalsoda and diffrax, with the speed targets",
        "halfcar bench --quick",
    )
    be.add_argument("--out", type=out_path, default="results/bench", help="output directory (default: results/bench)")
    be.add_argument(
        "--quick", action="store_true", help="tiny sizes: a smoke test, numbers meaningless (default: the full sizes)"
    )
    be.add_argument(
        "--standard-map",
        action="store_true",
        help="also run the standard 161 x 144 chaos map in full on 2 workers, about 23 min (default: projected only)",
    )
    return parser


def _subcommand(
    sub: Any, name: str, fn: Callable[[argparse.Namespace], int], help_text: str, example: str = ""
) -> argparse.ArgumentParser:
    """A subcommand running ``fn``, with its help, an example and the run options."""
    p = sub.add_parser(
        name,
        help=help_text,
        description=help_text,
        epilog=f"example:\n  {example}" if example else None,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.set_defaults(func=fn)
    add_run_options(p, argparse.SUPPRESS)
    return p


def _add_model_tools(add: Callable[..., argparse.ArgumentParser]) -> None:
    """``build`` and ``info``."""
    b = add("build", cmd_build, "compile the built-in models and report the time", "halfcar build halfcar duffing")
    b.add_argument("models", nargs="*", help="model names (default: all built-in models)")
    i = add("info", cmd_info, "show a model's states, parameters and derived quantities", "halfcar info --set f=3.0")
    i.add_argument("--model", default="halfcar", help="built-in model name or spec file *.py (default: halfcar)")
    add_unfreeze(i)
    i.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a parameter, in its own unit (repeatable; default: none)",
    )


def _add_paper_commands(add: Callable[..., argparse.ArgumentParser]) -> None:
    """``paper`` and ``report``."""
    pa = add(
        "paper", cmd_paper, "every figure and table of the paper into results/paper, then the report", "halfcar paper"
    )
    pa.add_argument("--out", type=out_path, default="results/paper", help="output directory (default: results/paper)")
    pa.add_argument("--workers", type=positive_int, default=None, help="worker processes (default: all cores)")
    rp = add(
        "report",
        cmd_report,
        "rebuild the reproduction report from the tables of halfcar paper",
        "halfcar report --browser",
    )
    rp.add_argument(
        "--out",
        type=out_path,
        default="results/paper",
        help="directory of halfcar paper's tables (default: results/paper)",
    )
    rp.add_argument(
        "--browser",
        action="store_true",
        help="also check it in headless Chromium, with a screenshot (default: no check)",
    )


def _add_export_fmu(add: Callable[..., argparse.ArgumentParser]) -> None:
    """``export-fmu``."""
    fm = add(
        "export-fmu",
        cmd_export_fmu,
        "write an FMI 2.0 FMU (Model Exchange + Co-Simulation) of a model, compiled for this platform",
        "halfcar export-fmu --model quarter_car --out quarter_car.fmu",
    )
    fm.add_argument("--model", default="halfcar", help="built-in model name or spec file *.py (default: halfcar)")
    fm.add_argument(
        "--out",
        type=out_path,
        default=None,
        metavar="PATH",
        help="the .fmu file to write (default: <model name>.fmu here)",
    )
    fm.add_argument(
        "--event-indicators",
        action="store_true",
        help="declare the switching functions (damper branches, spring zero crossings) as event indicators "
        "(default: none; the vector field is continuous there, see docs/fmu.md)",
    )
    add_unfreeze(fm)


def add_run_options(p: argparse.ArgumentParser, default: Any = False) -> None:
    """``--quiet``, ``--verbose`` and ``--debug``, taken before or after the subcommand.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The parser (the main one or a subcommand's).
    default : object, optional
        The options' default (``argparse.SUPPRESS``, so that a subcommand's does not override the main one's).
    """
    p.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        default=default,
        help="warnings and errors only, no progress bars (default: progress, and a line per file written)",
    )
    p.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        default=default,
        help="also debug messages (default: info, warnings and errors)",
    )
    p.add_argument(
        "--debug", action="store_true", default=default, help="show the traceback of an error (default: one line)"
    )


class _Format(logging.Formatter):
    def __init__(self, command: str):
        super().__init__()
        self.command = command

    def format(self, record: logging.LogRecord) -> str:
        kind = "" if record.levelno < logging.WARNING else f"{record.levelname.lower()}: "
        return f"halfcar {self.command}: {kind}{record.getMessage()}"


_HANDLER: logging.Handler | None = None


def configure_logging(command: str, *, quiet: bool = False, verbose: bool = False) -> None:
    """Send the package's log records (``analysis.*``) to stderr, prefixed ``halfcar <command>:``.

    Parameters
    ----------
    command : str
        The subcommand, for the prefix.
    quiet : bool, optional
        Warnings and errors only.
    verbose : bool, optional
        Debug messages too.
    """
    global _HANDLER
    logger = logging.getLogger("analysis")
    if _HANDLER is not None:
        logger.removeHandler(_HANDLER)
    _HANDLER = logging.StreamHandler(sys.stderr)
    _HANDLER.setFormatter(_Format(command))
    logger.addHandler(_HANDLER)
    logger.setLevel(logging.DEBUG if verbose else logging.WARNING if quiet else logging.INFO)


def _on_sigterm(signum: int, frame: Any) -> None:
    raise Terminated()


RAISING_HANDLERS.add(_on_sigterm)  # a long integration ends at its next step for it


def _error_status(exc: BaseException) -> tuple[int, str] | None:
    """Exit status and one-line message of an anticipated error (None: a bug)."""
    if isinstance(exc, CommandError):
        return exc.status, str(exc)
    if isinstance(exc, IntegrationError):
        return 1, f"{exc} (check the parameters and the protocol: with these the motion cannot be integrated)"
    if isinstance(exc, (CompilerNotFoundError, BuildError, CacheError, WorkerLost, LockBusy)):
        return 1, str(exc)
    if isinstance(exc, MemoryError):
        return 1, (
            "out of memory: the run needs more than this machine has; shorten it, sample it more coarsely "
            "(--dt, --samples, --points) or use fewer --workers"
        )
    if isinstance(exc, FileNotFoundError):
        return 2, str(exc) if exc.filename is None else f"{exc.strerror}: {exc.filename}"
    if isinstance(exc, OSError):
        where = f": {exc.filename}" if exc.filename else ""
        return 1, f"{type(exc).__name__}: {exc.strerror or exc}{where}"
    if isinstance(exc, ValueError):  # the package's convention for bad input (ParameterError, ModelError, ...)
        return 2, str(exc)
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0, 1 (the run failed), 2 (a usage error), 130 (Ctrl-C), 141 (stdout's reader went
        away) or 143 (SIGTERM).
    """
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.quiet, args.verbose, args.debug = (bool(getattr(args, k, False)) for k in ("quiet", "verbose", "debug"))
    if args.quiet and args.verbose:
        parser.error("--quiet and --verbose: give one of them")
    args.command_line = " ".join(["halfcar", *argv])
    configure_logging(args.command, quiet=args.quiet, verbose=args.verbose)
    previous = signal.getsignal(signal.SIGTERM)
    in_main_thread = threading.current_thread() is threading.main_thread()
    if in_main_thread:
        signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return int(args.func(args))
    except KeyboardInterrupt as exc:
        terminated = isinstance(exc, Terminated)
        what = "terminated (SIGTERM)" if terminated else "interrupted"
        kept = "; finished points are kept, the same command resumes" if _is_sweep(args) else ""
        print(f"halfcar {args.command}: {what}{kept}", file=sys.stderr)
        return 143 if terminated else 130
    except BrokenPipeError as exc:
        if _stdout_is_broken():  # its reader went away (`halfcar info | head`): nothing to report
            return 141
        return _report_error(args, exc)
    except Exception as exc:
        return _report_error(args, exc)
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)


def _report_error(args: argparse.Namespace, exc: Exception) -> int:
    """One line on stderr for an anticipated error (its exit status), or say it is a bug (exit 1)."""
    known = _error_status(exc)
    if args.debug:
        traceback.print_exc()
    if known is None:
        print(f"halfcar {args.command}: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        print(f"halfcar {args.command}: {REPORT_BUG}", file=sys.stderr)
        return 1
    status, message = known
    print(f"halfcar {args.command}: error: {message}", file=sys.stderr)
    return status


def _stdout_is_broken() -> bool:
    """Whether stdout's reader is gone; if so, stdout now points at /dev/null (no second error at exit).

    A pipe whose read end is closed polls as an error (POLLERR); where ``select.poll`` is
    missing, a broken pipe is taken to be stdout's.
    """
    try:
        fd = sys.stdout.fileno()
    except (OSError, ValueError, AttributeError):
        return False
    if hasattr(select, "poll"):
        poller = select.poll()
        poller.register(fd, select.POLLOUT)
        if not any(events & select.POLLERR for _, events in poller.poll(0)):
            return False
    with contextlib.suppress(OSError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, fd)
        os.close(devnull)
    return True


def _is_sweep(args: argparse.Namespace) -> bool:
    return args.command == "paper" or any(s.name == args.command and s.parallel for s in STUDIES)


if __name__ == "__main__":
    sys.exit(main())
