"""Benchmarks beside what a user would otherwise write, measured in one run on this machine.

``halfcar bench`` (``nox -s bench``) times, in one process and on the same work:

* this project: the C integrators at a ladder of tolerances (DOP853) and step counts (RK4);
* the peers (:mod:`analysis.bench.peers`), each on the same SymPy expressions: SciPy
  ``solve_ivp`` with a lambdified NumPy RHS, JiTCODE, numbalsoda's DOP853 with a numba RHS and
  diffrax's Tsit5 and Dopri8 with a ``jax.numpy`` RHS; a peer that cannot be imported is
  skipped with a message (``nox -s bench`` installs them in the bench session only).

Work (:mod:`analysis.bench.work`): (a) a 10 s trajectory at f = 3.6 Hz, alpha = pi/9 from rest,
its error at t = 10 s against a reference computed once at rtol = 1e-13; (b) one 400 s run
(1440 periods); (c) the Lyapunov spectrum over 2000 periods; (d) derivation + code generation +
compilation (and each peer's compilation); (e) the ensemble of the paper's Fig. 5 on two cores
(:mod:`analysis.bench.ensemble`); (f) the sweep engine's overhead per point, (g) chaos-map
points per second on one and two workers and Dask, (h) the car that can leave the road beside
the paper's (:mod:`analysis.bench.throughput`). Also (:mod:`analysis.bench.ours`) the cost of
one RHS evaluation beside a hand-written C version and each speed lever switched off in turn.

Output in ``--out``: ``bench.csv`` (work, tool, method, setting, error, wall-time median and
spread over repeats, RHS evaluations), ``bench_ensemble.csv``, ``bench_throughput.csv``,
``bench_settle.csv`` (what taking settled orbits changes in (g)), ``bench_ratios.csv`` (our
speedup at equal or better error, (a) and (b)), ``bench_levers.csv``, ``bench_rhs_cost.csv``,
``bench_steps.csv`` and ``bench_floor.csv`` (where the steps go, and the smooth floor), the
work-precision plot ``work_precision.png``/``.pdf`` and ``bench.md``, the summary
(:mod:`analysis.bench.report`).
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import pandas as pd

from ..engine.model import load_model
from ..engine.tables import write_table
from .columns import BENCH_COLUMNS
from .ensemble import EnsembleBench, ensemble_work
from .expressions import jitcode_system, lambdified_rhs, sympy_rhs
from .ours import bench_derivation, bench_levers, bench_lyapunov, bench_rhs_cost
from .peers import load_peers
from .report import markdown_summary, ratios, work_precision_figure
from .steps import attribution_table, smooth_floor
from .throughput import settle_accuracy, throughput_tables
from .work import CONTACT_T_ERROR, LEVER_REPEATS, T_ERROR, bench_methods, frame, our_methods, reference_state

__all__ = ["T_ERROR", "jitcode_system", "lambdified_rhs", "reference_state", "run_bench", "sympy_rhs"]

#: (a) ladders and the (b) tolerance of the peers
RTOLS = (1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
RK4_STEPS = (100, 200, 400, 800, 1600, 3200)
SCIPY_RTOLS = (1e-4, 1e-6, 1e-8, 1e-10)
LONG_RTOL = 1e-8
PEER_PACKAGES = ("scipy", "jitcode", "numba", "numbalsoda", "jax", "jaxlib", "diffrax")


def _versions() -> dict[str, str]:
    found = {}
    for name in PEER_PACKAGES:
        try:
            found[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            continue
    return found


def _protocol(
    *, repeats: int, quick: bool, standard_map: bool, load_start: tuple[float, ...], started: float
) -> dict[str, Any]:
    """The sidecars' protocol: the machine, the peers' versions, the load before and after, the time taken."""
    return {
        "t_error": T_ERROR,
        "reference": "ours, DOP853 rtol 1e-13",
        "repeats": repeats,
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "peers": _versions(),
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
        "load_average": {"start": list(load_start), "end": list(os.getloadavg())},
        "quick": quick,
        "standard_map": standard_map,
        "seconds": round(time.perf_counter() - started, 1),
    }


def run_bench(
    out: Path | str, *, quick: bool = False, standard_map: bool = False, log: Callable[[str], None] = print
) -> dict[str, Any]:
    """All benchmarks into ``out``; ``quick`` shrinks every size (the test suite's smoke test).

    Parameters
    ----------
    out
        Output directory (created).
    quick
        Tiny sizes, one repeat, no (b) runs of the peers, no JiTCODE, no levers.
    standard_map
        Also run the standard 161 x 144 chaos map in full on two workers (about 23 minutes on two cores).
    log
        Where progress goes.

    Returns
    -------
    dict
        ``name``, ``paths`` written, ``seconds`` taken and the markdown ``summary``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    load_start = os.getloadavg()
    model = load_model("halfcar")
    p = model.default_params()
    rtols = (1e-6, 1e-8) if quick else RTOLS
    repeats = 1 if quick else 5
    log("reference (rtol 1e-13)")
    ref = reference_state(model, p)
    log("(d) derivation, code generation, compilation")
    rows = bench_derivation()
    setup = partial(
        load_peers,
        model_name=model.name,
        alpha=p["alpha"],
        rtols=rtols,
        scipy_rtols=(1e-4,) if quick else SCIPY_RTOLS,
        long_rtol=None if quick else LONG_RTOL,
        log=log,
    )
    if quick:
        log("JiTCODE left out of the quick run (its compilation takes about a minute)")
    peers = setup(["scipy", "numbalsoda"] if quick else ["scipy", "jitcode", "numbalsoda"])
    # the process pools fork before JAX starts its threads: the ensembles without JAX come first
    log("(e) ensemble, ours and the peers without JAX")
    work = ensemble_work(model, n_alphas=5, periods=20, keep=5) if quick else ensemble_work(model)
    ensemble = EnsembleBench(model, work, log)
    ensemble.run_peers(peers)
    log("(f) sweep overhead, (g) chaos-map throughput, (h) the contact model")
    throughput = throughput_tables(quick=quick, standard_map=standard_map)
    settle = settle_accuracy(2, 2) if quick else settle_accuracy()
    jax_peers = setup(["diffrax"])
    peers += jax_peers
    for peer in peers:
        rows += peer.setup_rows
    log("(a) 10 s trajectories and (b) 400 s runs")
    methods = our_methods(model, p, rtols=rtols, rk4_steps=(100,) if quick else RK4_STEPS, long_all=not quick)
    methods += [m for peer in peers for m in peer.methods]
    rows += bench_methods(methods, ref, period=model.forcing_period(p), repeats=repeats, log=log)
    log("(c) Lyapunov spectrum")
    rows += bench_lyapunov(model, repeats=1 if quick else 3)
    log("(e) ensemble, the peers with JAX")
    ensemble.run_peers(jax_peers)
    table = frame(rows)
    tables = {
        "bench": table,
        "bench_ensemble": ensemble.table(),
        "bench_throughput": throughput,
        "bench_settle": settle,
        "bench_ratios": ratios(table),
        **_our_core_tables(model, p, ref, quick=quick, log=log),
    }
    protocol = _protocol(
        repeats=repeats, quick=quick, standard_map=standard_map, load_start=load_start, started=started
    )
    paths, summary = _write_outputs(out, model, p, tables, protocol)
    return {"name": "bench", "paths": [str(q) for q in paths], "seconds": protocol["seconds"], "summary": summary}


def _our_core_tables(
    model: Any, p: dict[str, float], ref: Any, *, quick: bool, log: Callable[[str], None]
) -> dict[str, Any]:
    """The integrator alone: the RHS cost, where the steps go and (unless ``quick``) the levers."""
    log("RHS cost against a hand-written version")
    tables = {"bench_rhs_cost": bench_rhs_cost(model, n_calls=100_000 if quick else 2_000_000)}
    log("where the steps go (step log by switching surface)")
    tables["bench_steps"] = attribution_table(model, p)
    log("the smooth floor (every spring linear)")
    tables["bench_floor"] = smooth_floor(model, p)
    if not quick:
        log("levers, on the half-car and on the car that can leave the road")
        contact = load_model("halfcar_contact")
        pc = contact.params({"f": p["f"], "alpha": p["alpha"]})
        tables["bench_levers"] = pd.concat(
            [
                bench_levers(model, p, ref, repeats=LEVER_REPEATS),
                bench_levers(
                    contact,
                    pc,
                    reference_state(contact, pc, CONTACT_T_ERROR),
                    repeats=LEVER_REPEATS,
                    t_error=CONTACT_T_ERROR,
                ),
            ],
            ignore_index=True,
        )
    return tables


def _write_outputs(
    out: Path, model: Any, p: dict[str, float], tables: dict[str, Any], protocol: dict[str, Any]
) -> tuple[list[Path], str]:
    """The tables with their sidecars, the work-precision figure and ``bench.md``: (paths, bench.md's text)."""
    paths = [
        write_table(t, out / f"{name}.csv", model=model, params=p, protocol=protocol, columns=BENCH_COLUMNS)
        for name, t in tables.items()
    ]
    paths += work_precision_figure(tables["bench"], out / "work_precision")
    summary = markdown_summary(
        tables["bench"],
        tables["bench_ratios"],
        tables["bench_ensemble"],
        tables["bench_throughput"],
        tables["bench_rhs_cost"],
        tables.get("bench_levers"),
        protocol,
        steps=tables.get("bench_steps"),
        floor=tables.get("bench_floor"),
        settle=tables.get("bench_settle"),
    )
    (out / "bench.md").write_text(summary)
    paths.append(out / "bench.md")
    return paths, summary
