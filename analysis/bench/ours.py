"""Benchmarks of this project alone: (c) the Lyapunov spectrum, (d) derivation + code generation +
compilation, the cost of one RHS evaluation beside a hand-written C version (the yardstick of the
physical limit), and each speed lever switched off in turn.
"""

from __future__ import annotations

import math
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..engine.build import BASE_COMPILE_ARGS, build
from ..engine.integrate import levers, run_segment
from ..engine.lyapunov import lyapunov_spectrum
from ..engine.model import Model, load_model
from ..engine.native import cdef, core_sources, main_source
from ..engine.solver import Solver
from .work import LONG_PERIODS, T_ERROR, Measurement, measure, result_row

HANDWRITTEN = Path(__file__).resolve().parent / "handwritten_halfcar.c"


def bench_lyapunov(model: Model, *, repeats: int) -> list[dict[str, Any]]:
    """(c) the spectrum of all eight exponents over 2000 periods at the default tolerance.

    From rest at the defaults, no transient
    (:func:`~analysis.engine.lyapunov.lyapunov_spectrum` with ``n_transient_periods=0``).

    Parameters
    ----------
    model
        The model (the half-car: the row's label says eight exponents).
    repeats
        How many times the spectrum is computed (the row has their median and spread).

    Returns
    -------
    list of dict
        One row of bench.csv (:func:`~analysis.bench.work.result_row`), without error or RHS
        evaluations (NaN).
    """
    m = measure(lambda: lyapunov_spectrum(model, None, n_transient_periods=0, n_periods=2000), repeats)
    return [
        result_row(
            "c: spectrum, 2000 periods", "ours", "DOP853 + variational", "rtol=1e-8, 8 exponents", m, math.nan, math.nan
        )
    ]


def bench_derivation() -> list[dict[str, Any]]:
    """(d) derivation, code generation and compilation of the half-car, once each (empty build cache).

    Returns
    -------
    list of dict
        Four rows of bench.csv: the wall time [s] of derivation, of code generation, of
        compilation (into a temporary build cache) and of all three; each measured once.
    """
    from derivation.codegen import generate
    from derivation.lagrange import derive
    from derivation.models import builtin_spec

    start = time.perf_counter()
    eom = derive(builtin_spec("halfcar"))
    t_derive = time.perf_counter() - start
    start = time.perf_counter()
    generated = generate(eom.spec, eom)
    t_codegen = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as cache:
        start = time.perf_counter()
        build(
            "bench_halfcar",
            {**generated.files, **core_sources()},
            '#include "halfcar.c"\n#include "integrate.c"\n',
            cdef(),
            directory=Path(cache),
        )
        t_compile = time.perf_counter() - start
    rows = []
    for stage, seconds in (
        ("derivation", t_derive),
        ("code generation", t_codegen),
        ("compilation", t_compile),
        ("all three", t_derive + t_codegen + t_compile),
    ):
        rows.append(
            {
                "work": "d: derive + codegen + compile",
                "tool": "ours",
                "method": stage,
                "setting": "halfcar",
                "error_t10": math.nan,
                "wall_s_median": seconds,
                "wall_s_spread": 0.0,
                "repeats": 1,
                "rhs_evaluations": math.nan,
            }
        )
    return rows


def bench_rhs_cost(model: Model, n_calls: int = 2_000_000) -> pd.DataFrame:
    """ns per RHS evaluation: the generated code against a hand-written version, same loop, same flags.

    The hand-written version (``handwritten_halfcar.c``) is the half-car's, reading the packed
    parameters in the half-car's order; both loops start from the same state and feed each
    output into the next input.

    Parameters
    ----------
    model
        The half-car model (its generated source, parameters and work array).
    n_calls
        RHS evaluations per timed loop (each loop is timed 5 times).

    Returns
    -------
    pandas.DataFrame
        bench_rhs_cost.csv: one row each for the generated and the hand-written RHS, with
        ``ns_per_call_best`` and ``ns_per_call_median`` [ns] and ``max_rel_difference``, the
        largest difference of the two right-hand sides at one test state, relative to
        ``max(|hand-written|, 1)`` per component.
    """
    files = {**model.sources, **core_sources(), "bench_handwritten.c": HANDWRITTEN.read_text()}
    main = main_source(model.name) + '#include "bench_handwritten.c"\n'
    extra = "double bench_generated(long n, const double *w);\ndouble bench_handwritten(long n, const double *p);\n"
    extra += "void compare_rhs(double t, const double *y, const double *w, const double *p, double *generated, double *hand);\n"
    mod = build("bench_rhs", files, main, cdef() + "\n" + extra)
    p = model.pack()
    w = model.work()
    ffi, lib = mod.ffi, mod.lib
    generated, hand = np.empty(8), np.empty(8)
    y = np.array([0.01, 0.02, -0.01, 0.02, 0.1, -0.2, 0.3, 0.1])
    lib.compare_rhs(
        0.37,
        ffi.from_buffer("double[]", y),
        ffi.from_buffer("double[]", w),
        ffi.from_buffer("double[]", p),
        ffi.from_buffer("double[]", generated),
        ffi.from_buffer("double[]", hand),
    )
    agree = float(np.max(np.abs(generated - hand) / np.maximum(np.abs(hand), 1.0)))
    rows = []
    for label, fn, arg in (("generated", lib.bench_generated, w), ("hand-written", lib.bench_handwritten, p)):
        buf = ffi.from_buffer("double[]", arg)
        m = measure(partial(fn, n_calls, buf), 5)
        rows.append(
            {
                "rhs": label,
                "ns_per_call_best": min(m.seconds) / n_calls * 1e9,
                "ns_per_call_median": m.median / n_calls * 1e9,
                "max_rel_difference": agree,
            }
        )
    return pd.DataFrame(rows)


#: The integrator's levers (:data:`~analysis.engine.integrate.LEVERS`), each switched off in a row of bench_levers.csv.
INTEGRATOR_LEVERS = {
    "land_on_rejection": "a rejected step across a landing surface (a spring, a tyre touching down) shrunk, not redone to end on it",
    "restart_after_cut": "the step after a cut at a branch surface (a damper, a stop) not bounded by the new branch's starting-step estimate",
    "roots_to_resolution": "crossings located to 1e-14 of the step, not to the resolution of t",
}


def bench_levers(
    model: Model, p: dict[str, float], ref: np.ndarray, *, repeats: int, t_error: float = T_ERROR
) -> pd.DataFrame:
    """Each speed lever off in turn: 400 s run at the default tolerance, and the error at ``t_error``.

    The levers: switching surfaces located (events), exponents frozen into the code,
    ``-march=native``, the core's inline sin and cos, the road's sin/cos shared between the wheels (phase-shift expansion), and
    the integrator's own (:data:`INTEGRATOR_LEVERS`).

    Parameters
    ----------
    model
        The model (a built-in one: the levers rebuild it from its spec).
    p
        Its parameters by name.
    ref
        The reference state at ``t_error`` (:func:`~analysis.bench.work.reference_state`), in
        the state units (m, rad, m/s, rad/s).
    repeats
        Timed runs per configuration, taken round-robin over the configurations (the best is kept).
    t_error
        When the error is measured [s]: 10 s, or earlier for a motion whose chaos amplifies the
        integration error to the size of the state by then (the contact car's, at 1 s).

    Returns
    -------
    pandas.DataFrame
        bench_levers.csv: the ``model``; per configuration (all levers on first) ``wall_s_best`` [s] of the
        400 s run, ``error`` (max absolute state error at ``error_at_s`` against ``ref``),
        ``rhs_evaluations`` of the 400 s run and ``slowdown_vs_default`` (wall time / that with
        all levers on).
    """
    configs: list[tuple[str, Model, Solver, dict[str, float]]] = [
        ("all on (default)", model, Solver(), {}),
        ("switching surfaces not located (events off)", model, Solver(events=False), {}),
    ]
    configs += [(label, variant, Solver(), {}) for label, variant in _rebuilt_variants(model)]
    configs += [(label, model, Solver(), {lever: 0}) for lever, label in INTEGRATOR_LEVERS.items()]
    runs = [_lever_run(m, p, solver, settings) for _, m, solver, settings in configs]
    long_run = LONG_PERIODS * model.forcing_period(p)
    timed = _round_robin(runs, repeats, long_run)
    rows = []
    for (label, *_), run, measured in zip(configs, runs, timed):
        error = float(np.abs(run(t_error).y - ref).max())
        rows.append(
            {
                "lever": label,
                "wall_s_best": min(measured.seconds),
                "error": error,
                "rhs_evaluations": measured.result.n_rhs,
            }
        )
    frame = pd.DataFrame(rows)
    frame["slowdown_vs_default"] = frame["wall_s_best"] / frame["wall_s_best"].iloc[0]
    frame.insert(0, "model", model.name)
    frame.insert(4, "error_at_s", float(t_error))
    return frame


def _round_robin(runs: list[Callable[[float], Any]], repeats: int, t_end: float) -> list[Measurement]:
    """Time each of ``runs`` to ``t_end`` ``repeats`` times, one round over all of them after another.

    A slow spell of a shared machine (seconds long) then slows every configuration alike, not
    the one that happened to be timed during it.
    """
    seconds: list[list[float]] = [[] for _ in runs]
    last: list[Any] = [None] * len(runs)
    for _ in range(max(1, repeats)):
        for i, run in enumerate(runs):
            measured = measure(partial(run, t_end), 1)
            seconds[i] += measured.seconds
            last[i] = measured.result
    return [Measurement(times, result) for times, result in zip(seconds, last)]


def _lever_run(m: Model, p: dict[str, float], solver: Solver, settings: dict[str, float]) -> Callable[[float], Any]:
    """A run from rest to ``t_end`` [s] with the integrator's levers changed by ``settings``."""
    w, period, y0 = m.work(p), m.forcing_period(p), np.zeros(m.n_state)

    def run(t_end: float) -> Any:
        with levers(**settings):
            return run_segment(m, w, 0.0, y0, t_end, solver, period=period)

    return run


def _rebuilt_variants(model: Model) -> list[tuple[str, Model]]:
    """The model rebuilt without each code-generation lever: (what is off, the model)."""
    from derivation.codegen import generate
    from derivation.models import builtin_spec

    files = {**model.sources, **core_sources()}
    portable = Model(model.name, model.entry, model.sources, "portable build")
    portable.__dict__["native"] = build(
        f"hc_{model.name}_portable", files, main_source(model.name), cdef(), flags=BASE_COMPILE_ARGS
    )
    libm_trig = Model(model.name, model.entry, model.sources, "the C library's sin and cos")
    libm_trig.__dict__["native"] = build(
        f"hc_{model.name}_libm_trig", files, f'#include "{model.name}.c"\n#include "integrate.c"\n', cdef()
    )
    g = generate(builtin_spec(model.name), phase_shifts=False)
    return [
        ("exponents not frozen (pow at run time)", load_model(model.name, unfreeze=True)),
        ("no -march=native", portable),
        ("the C library's sin and cos, not the core's inline kernels (hc_trig.h)", libm_trig),
        (
            "road sin/cos not shared (two sin/cos pairs of the forcing per RHS)",
            Model(model.name, g.manifest, g.files, "no phase-shift expansion"),
        ),
    ]
