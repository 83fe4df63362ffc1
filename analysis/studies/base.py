"""What a study is: a function that writes tables and figures, and its command-line face.

Every study module defines a function ``<name>_study(model, params, out, ...)`` that runs on
any model, writes its tidy tables (CSV + JSON sidecar) and figures into ``out`` and returns a
:class:`StudyResult`, plus one :class:`Study` value that says how the command line calls it.
Registering the study is adding that value to :data:`analysis.studies.STUDIES`; the
``halfcar`` command builds one subcommand per entry.
"""

from __future__ import annotations

import argparse
import logging
import shutil
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from ..engine.display import summary_html
from ..engine.model import Model
from ..engine.sweeps import Continuation, Sweep, parts_directory
from ..engine.sweeps import run as run_sweep
from ..engine.tables import FORMATS, Column, annotate, resolve_columns, write_table

LOG = logging.getLogger("analysis.studies")


def parse_assignments(items: Sequence[str], *, option: str = "--set") -> dict[str, float]:
    """``["f=3.0", "c_r2u=800"]`` -> ``{"f": 3.0, "c_r2u": 800.0}``, or a ValueError naming the item.

    Parameters
    ----------
    items : sequence of str
        ``NAME=VALUE`` strings.
    option : str, optional
        The option's name, for error messages.

    Returns
    -------
    dict of str to float
        Name -> value.
    """
    result: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ValueError(f"{option} expects NAME=VALUE, got {item!r}")
        if name.strip() in result:
            raise ValueError(f"{option} {name.strip()} is given twice: give each parameter once")
        try:
            result[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"{option} {name.strip()}: {value!r} is not a number") from None
    return result


def check_not_set(items: Sequence[str], swept: Sequence[str]) -> None:
    """Refuse ``--set`` of a parameter the study sweeps (the sweep would silently override it).

    Parameters
    ----------
    items : sequence of str
        The ``--set`` items, ``NAME=VALUE``.
    swept : sequence of str
        The parameters the study sweeps.

    Raises
    ------
    ValueError
        Naming the parameter.
    """
    for name in parse_assignments(items):
        if name in swept:
            raise ValueError(f"--set {name}=... and a sweep over {name}: the sweep sets {name}; drop the --set")


@dataclass
class StudyResult:
    """What a study wrote and computed.

    Attributes
    ----------
    name : str
        The study's name.
    tables : dict[str, pandas.DataFrame]
        Each table written, by file stem.
    paths : list[pathlib.Path]
        Every file written (tables, sidecars excluded; figures as PNG and PDF).
    seconds : float
        Wall time of the study.
    data : dict
        Results that are not tables (a spectrum object, continuation branches, ...).
    sweeps : list of dict
        Each sweep's outcome: ``name``, ``points``, ``failed``, ``first_error``; and of work
        that is not a sweep but can fail in parts (:meth:`Writer.record_failures`), with
        ``unit``, what its parts are called.
    warnings : list of str
        What the study warned about (also in the sidecars written after the warning).
    """

    name: str
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    paths: list[Path] = field(default_factory=list)
    seconds: float = 0.0
    data: dict[str, Any] = field(default_factory=dict)
    sweeps: list[dict[str, Any]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def failed_points(self) -> tuple[int, int]:
        """(failed, total) points over the study's sweeps."""
        return sum(s["failed"] for s in self.sweeps), sum(s["points"] for s in self.sweeps)

    @property
    def failed_unit(self) -> str:
        """What the parts :attr:`failed_points` counts are called: ``"points"``, or the one unit all the records give."""
        units = {s.get("unit", "points") for s in self.sweeps}
        return units.pop() if len(units) == 1 else "points"

    def __repr__(self) -> str:
        return f"<StudyResult {self.name}: {len(self.tables)} tables, {len(self.paths)} files, {self.seconds:.1f} s>"

    def _repr_html_(self) -> str:
        tables = ", ".join(f"{stem} ({len(frame)} rows)" for stem, frame in self.tables.items())
        files = ", ".join(sorted({p.name for p in self.paths}))
        return summary_html(
            f"StudyResult {self.name}",
            [("tables", tables or "none"), ("files", files or "none"), ("wall time", f"{self.seconds:.1f} s")],
        )


class Writer:
    """Collects a study's outputs into ``out`` and times it; :meth:`result` closes it.

    The parts stores of its sweeps (:meth:`run`) stay until :meth:`result`: a study interrupted
    after its sweeps, while it writes its tables or draws its figures, resumes with every point.

    Parameters
    ----------
    name : str
        The study's name.
    model : Model
        The model it runs on.
    params : mapping of str to float or None
        Its parameters (recorded in every sidecar).
    out : pathlib.Path or str
        Output directory (created when missing).
    table_format : str, optional
        ``"csv"`` (default) or ``"parquet"``.
    """

    def __init__(
        self,
        name: str,
        model: Model,
        params: Mapping[str, float] | None,
        out: Path | str,
        table_format: str = "csv",
    ):
        if table_format not in FORMATS:
            raise ValueError(f"table_format={table_format!r}: must be one of {', '.join(FORMATS)}")
        self.name = name
        self.model = model
        self.params = params
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.table_format = table_format
        self.started = time.perf_counter()
        self.tables: dict[str, pd.DataFrame] = {}
        self.paths: list[Path] = []
        self.sweeps: list[dict[str, Any]] = []
        self.warnings: list[str] = []
        self._parts: list[Path] = []

    def run(self, sweep: Sweep | Continuation, *, executor: Any = None, progress: bool = True) -> pd.DataFrame:
        """Run (or resume) a sweep with its parts store in ``out``, and record how many points failed.

        Parameters
        ----------
        sweep : Sweep or Continuation
            The sweep.
        executor : concurrent.futures.Executor, optional
            Where its points run (default: a process pool).
        progress : bool, optional
            Show a progress bar.

        Returns
        -------
        pandas.DataFrame
            Its table (:func:`analysis.engine.sweeps.run`).
        """
        frame = run_sweep(sweep, workdir=self.out, executor=executor, progress=progress, keep_parts=True)
        self._parts.append(parts_directory(sweep, self.out))  # until the figures are drawn too
        self.sweeps.append(dict(frame.attrs.get("sweep", {"name": sweep.name, "points": 0, "failed": 0})))
        return frame

    def record_failures(self, name: str, points: int, failed: int, first_error: str, unit: str = "points") -> None:
        """Record failures of work that is not a sweep's points (a series' estimates), as a sweep's are.

        The command line then says how many of how many failed, after the tables are written, and
        exits with status 1.

        Parameters
        ----------
        name : str
            What failed.
        points, failed : int
            How many units of the work there were, and how many failed.
        first_error : str
            Why the first failed.
        unit : str, optional
            What the units of the work are called in the command line's message.
        """
        self.sweeps.append({"name": name, "points": points, "failed": failed, "first_error": first_error, "unit": unit})

    def warn(self, message: str) -> None:
        """Warn (logger ``analysis.studies``) and record it in the sidecars of the tables written after.

        Parameters
        ----------
        message : str
            The warning.
        """
        LOG.warning(f"{self.name}: {message}")
        self.warnings.append(message)

    def table(
        self,
        stem: str,
        frame: pd.DataFrame,
        protocol: Mapping[str, Any],
        params: Mapping[str, float] | None = None,
        columns: Mapping[str, Column] | None = None,
        **extra: Any,
    ) -> pd.DataFrame:
        """Write ``frame`` as ``<out>/<stem>.csv`` (or ``.parquet``) with its sidecar and data dictionary.

        Parameters
        ----------
        stem : str
            The file stem.
        frame : pandas.DataFrame
            The table.
        protocol : mapping
            The study's protocol, for the sidecar.
        params : mapping of str to float, optional
            Parameters for the sidecar, when they differ from the study's.
        columns : mapping of str to Column, optional
            What the study's own columns hold (units, descriptions, CSV digits); the model's
            states and parameters and the engine's common columns are known without it
            (:func:`analysis.engine.tables.resolve_columns`).
        **extra
            More sidecar entries (the study's warnings so far are added as ``warnings``).

        Returns
        -------
        pandas.DataFrame
            ``frame``, its columns' units and meanings in ``attrs``.
        """
        if self.warnings:
            extra = {"warnings": list(self.warnings), **extra}
        self.paths.append(
            write_table(
                frame,
                self.out / f"{stem}.{self.table_format}",
                model=self.model,
                params=self.params if params is None else params,
                protocol=protocol,
                columns=columns,
                **extra,
            )
        )
        described = {k: v for k, v in resolve_columns(frame, self.model, columns).items() if v is not None}
        self.tables[stem] = annotate(frame, described)
        return frame

    def figure(self, paths: Sequence[Path]) -> None:
        """Record the files a figure function saved.

        Parameters
        ----------
        paths : sequence of pathlib.Path
            The files.
        """
        self.paths += list(paths)

    def result(self, **data: Any) -> StudyResult:
        """The :class:`StudyResult` with the wall time so far.

        Parameters
        ----------
        **data
            Results that are not tables, by name.

        Returns
        -------
        StudyResult
            Tables, paths, wall time and ``data``.
        """
        for directory in self._parts:  # the study is complete: its sweeps' stores are not needed again
            shutil.rmtree(directory, ignore_errors=True)
        seconds = round(time.perf_counter() - self.started, 3)
        return StudyResult(self.name, self.tables, self.paths, seconds, data, self.sweeps, self.warnings)


@dataclass
class Context:
    """What the command line hands a study: model, parameters, output directory and options.

    Attributes
    ----------
    model : Model
        The model.
    params : dict of str to float
        Its full parameters (defaults and ``--set``).
    out : pathlib.Path
        Output directory.
    coordinates : tuple of str or None
        The ``--coordinate`` choice (None: the model's observed coordinates).
    executor : concurrent.futures.Executor or None
        Where sweeps run (studies that take ``--workers``).
    progress : bool
        Show progress bars.
    table_format : str
        ``"csv"`` or ``"parquet"`` (``--format``).
    """

    model: Model
    params: dict[str, float]
    out: Path
    coordinates: tuple[str, ...] | None
    executor: Any = None
    progress: bool = True
    table_format: str = "csv"


@dataclass(frozen=True)
class Study:
    """A study's command-line face: the ``halfcar <name>`` subcommand.

    Attributes
    ----------
    name : str
        The subcommand.
    help : str
        One line: what it computes, for any model (the paper layer says which figure a run reproduces).
    add_arguments : callable
        Adds the study's own options to its parser.
    run : callable
        ``run(args, context) -> StudyResult``: calls the study function.
    example : str
        An example command line for the help's epilog.
    coordinates : bool
        Whether it takes ``--coordinate`` (it plots or tabulates coordinates).
    parallel : bool
        Whether it takes ``--workers`` and ``--dask`` (it runs a sweep).
    print_tables : tuple of str
        Tables printed to the terminal after the run.
    """

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace, Context], StudyResult]
    example: str = ""
    coordinates: bool = True
    parallel: bool = False
    print_tables: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        run = self.run

        def run_with_common_options(args: argparse.Namespace, ctx: Context) -> StudyResult:
            # the options every study takes (the command line's add_common) reach the study's Context here
            ctx.table_format = getattr(args, "format", None) or ctx.table_format
            return run(args, ctx)

        object.__setattr__(self, "run", run_with_common_options)

    @property
    def default_out(self) -> str:
        """``results/<name>``."""
        return f"results/{self.name}"
