"""The peers: the same equations integrated by the tools a user would otherwise reach for.

* SciPy ``solve_ivp`` (DOP853, RK45) with a NumPy RHS lambdified from the SymPy expressions;
* JiTCODE (``dopri5``) on the same expressions, compiled to C by JiTCODE;
* numbalsoda's DOP853 (Hairer's, in a modern Fortran edition) with a numba ``cfunc`` RHS printed from the
  same expressions;
* diffrax (JAX on the CPU, float64) Tsit5 and Dopri8 with a ``jax.numpy`` RHS printed from them.

Each peer is skipped, with a logged message, where it cannot be imported (``nox -s bench``
installs JiTCODE, numbalsoda and diffrax in the bench session only). The numbalsoda and diffrax
right-hand sides read alpha at run time (one compiled function serves (a), (b) and the ensemble
over alpha); every other parameter is substituted by its default.

Ensembles (``Peer.ensembles``) run on ``EnsembleWork.workers`` cores: numbalsoda in a process
pool (:func:`pool_context`), diffrax as one ``pmap`` over that many XLA host devices of a
``vmap`` over its share of the alphas.
The device count is fixed when JAX is first imported: :func:`import_jax` asks for
``--xla_force_host_platform_device_count`` then (``nox -s bench`` sets it too).
"""

from __future__ import annotations

import concurrent.futures as cf
import importlib.util
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .expressions import JaxPrinter, NumbaPrinter, jitcode_system, lambdified_rhs, python_source, symbolic_rhs
from .work import ATOL_PER_RTOL, Method

#: the XLA flag that splits the CPU into host devices (one per core of the ensemble)
XLA_DEVICES_FLAG = "--xla_force_host_platform_device_count"
#: diffrax's steps budget (the 400 s run at rtol 1e-12 would need about 2 million)
DIFFRAX_MAX_STEPS = 4_000_000
#: numbalsoda's (an int32 in its C interface)
NUMBALSODA_MAX_STEPS = 2**31 - 1
#: diffrax methods run over the ensemble: Tsit5 only. Dopri8 cost 3.4 times as much there when
#: this was decided (pmap on 2 devices, 362 alphas x 20 periods: 7.9 s against 2.3 s), which is
#: over 9 minutes for the full ensemble, beyond the bench's budget
DIFFRAX_ENSEMBLE_METHODS = ("Tsit5",)


@dataclass(frozen=True)
class EnsembleWork:
    """Strobe states of ``keep`` of ``periods`` forcing periods from rest, for each alpha [rad].

    Attributes
    ----------
    alphas : tuple of float
        The values of alpha [rad], in the order of the results.
    period : float
        The forcing period [s] (the same for every alpha).
    periods : int
        Forcing periods integrated from rest.
    keep : int
        Strobe states kept, the last ``keep`` of the ``periods`` (:attr:`strobe_times`).
    rtol, atol : float
        The tolerances every tool integrates with (``atol`` in the state units).
    workers : int
        Processes or devices the ensemble runs on.
    """

    alphas: tuple[float, ...]
    period: float
    periods: int
    keep: int
    rtol: float
    atol: float
    workers: int

    @property
    def strobe_times(self) -> np.ndarray:
        """t of the kept strobe states: k * period for k = periods - keep + 1 .. periods."""
        return np.arange(self.periods - self.keep + 1, self.periods + 1) * self.period


#: (work) -> (strobe states [alpha, k, state], seconds of compilation inside the run, what ran)
EnsembleRunner = Callable[[EnsembleWork], tuple[np.ndarray, float, str]]


@dataclass
class Peer:
    """One tool: its integrators, its set-up rows (work d) and the ensembles it runs.

    Attributes
    ----------
    tool : str
        The tool's name in the tables' ``tool`` column.
    methods : list of Method
        Its integrators for (a) and (b).
    setup_rows : list of dict
        Its rows of work (d) (:func:`setup_row`): compilation of the equations.
    ensembles : list of tuple
        ``(method, runner)`` pairs for work (e): the method's name and an
        :data:`EnsembleRunner`; empty when the tool runs no ensemble.
    """

    tool: str
    methods: list[Method]
    setup_rows: list[dict[str, Any]] = field(default_factory=list)
    ensembles: list[tuple[str, EnsembleRunner]] = field(default_factory=list)


def installed(module: str) -> bool:
    """Whether ``module`` can be found for import (without importing it).

    Parameters
    ----------
    module
        A top-level module name (``"jitcode"``).

    Returns
    -------
    bool
        True when :func:`importlib.util.find_spec` finds it.
    """
    return importlib.util.find_spec(module) is not None


def setup_row(tool: str, method: str, setting: str, seconds: float) -> dict[str, Any]:
    """A row of work (d): a peer's compilation of the equations.

    Parameters
    ----------
    tool
        The peer's tool name.
    method
        What was timed (``"lambdify"``, ``"compile_C"``, ...).
    setting
        The model and what else the row should say (e.g. the untimed set-up's seconds).
    seconds
        The wall time [s], measured once.

    Returns
    -------
    dict
        One row of bench.csv (no error, no RHS evaluations: NaN; spread 0, one repeat).
    """
    return {
        "work": "d: derive + codegen + compile",
        "tool": tool,
        "method": method,
        "setting": setting,
        "error_t10": math.nan,
        "wall_s_median": seconds,
        "wall_s_spread": 0.0,
        "repeats": 1,
        "rhs_evaluations": math.nan,
    }


#: peer name (its module) -> tool name, in the order the bench runs them
PEERS = {
    "scipy": "scipy solve_ivp + lambdified RHS",
    "jitcode": "JiTCODE",
    "numbalsoda": "numbalsoda",
    "diffrax": "diffrax",
}


def load_peers(
    names: Sequence[str],
    model_name: str,
    alpha: float,
    *,
    rtols: Sequence[float],
    scipy_rtols: Sequence[float],
    long_rtol: float | None,
    log: Callable[[str], None],
) -> list[Peer]:
    """The peers ``names`` that import, set up (compiled) and ready to run.

    Parameters
    ----------
    names
        Keys of :data:`PEERS`.
    model_name
        The built-in model.
    alpha
        The default phase (the numbalsoda and diffrax RHS take it at run time).
    rtols
        The ladder of (a) for JiTCODE (down to 1e-11), numbalsoda and diffrax.
    scipy_rtols
        SciPy's ladder of (a).
    long_rtol
        The tolerance of every peer's (b) run; None: no (b) runs.
    log
        Where the skip messages go.

    Returns
    -------
    list of Peer
        Those of ``names`` that are available, in that order.
    """
    unknown = sorted(set(names) - set(PEERS))
    if unknown:
        raise ValueError(f"names={list(names)!r}: {unknown} are not peers (allowed: {', '.join(PEERS)})")
    long = () if long_rtol is None else (long_rtol,)
    factories: dict[str, Callable[[], Peer]] = {
        "scipy": lambda: scipy_peer(model_name, scipy_rtols, long),
        "jitcode": lambda: jitcode_peer(model_name, rtols, long),
        "numbalsoda": lambda: numbalsoda_peer(model_name, alpha, rtols, long),
        "diffrax": lambda: diffrax_peer(model_name, alpha, rtols, long),
    }
    peers = []
    for name in names:
        if not installed(name):
            log(f"{PEERS[name]} is not installed: its rows are skipped (nox -s bench installs it)")
            continue
        log(f"setting up {PEERS[name]}")
        try:
            peers.append(factories[name]())
        except ImportError as error:
            log(f"{PEERS[name]} could not be imported ({error}): its rows are skipped")
    return peers


def pool_context() -> tuple[Any, str]:
    """The start method of the ensembles' process pools: ``fork`` (Linux's default) unless JAX runs here.

    A forked worker inherits the compiled code (ours, numba's); JAX's threads must not be
    forked, so once JAX is imported the pools ``spawn`` (each worker then imports and, for
    numbalsoda, compiles afresh, inside the measured time).

    Returns
    -------
    tuple
        The multiprocessing context and its method's name.
    """
    method = "spawn" if "jax" in sys.modules or "fork" not in multiprocessing.get_all_start_methods() else "fork"
    return multiprocessing.get_context(method), method


# ----------------------------------------------------------------------- SciPy


def scipy_peer(model_name: str, rtols: Sequence[float], long: tuple[float, ...]) -> Peer:
    """``solve_ivp`` DOP853 and RK45 on the lambdified RHS; (b) with DOP853 only (about 4 minutes).

    Parameters
    ----------
    model_name
        The built-in model (8 states, from rest).
    rtols
        The (a) ladder of both methods (``atol = rtol * ATOL_PER_RTOL``).
    long
        The tolerances of DOP853's (b) runs (empty: none).

    Returns
    -------
    Peer
        The two methods (their RHS evaluations are ``solve_ivp``'s ``nfev``) and one set-up
        row: the time to derive and lambdify the equations.
    """
    from scipy.integrate import solve_ivp

    start = time.perf_counter()
    f = lambdified_rhs(model_name)
    seconds = time.perf_counter() - start

    def runner(method: str) -> Callable[[float, float], tuple[np.ndarray, float]]:
        def run(rtol: float, t_end: float) -> tuple[np.ndarray, float]:
            sol = solve_ivp(f, (0.0, t_end), np.zeros(8), method=method, rtol=rtol, atol=rtol * ATOL_PER_RTOL)
            if not sol.success:
                raise RuntimeError(f"scipy {method} failed at rtol={rtol:g}: {sol.message}")
            return sol.y[:, -1], float(sol.nfev)

        return run

    tool = "scipy solve_ivp + lambdified RHS"
    methods = [
        Method(tool, "DOP853", runner("DOP853"), tuple(rtols), long),
        Method(tool, "RK45", runner("RK45"), tuple(rtols), ()),
    ]
    return Peer(tool, methods, [setup_row(tool, "lambdify", f"{model_name} (derivation included)", seconds)])


# --------------------------------------------------------------------- JiTCODE


def jitcode_peer(model_name: str, rtols: Sequence[float], long: tuple[float, ...]) -> Peer:
    """JiTCODE's ``dopri5`` (down to rtol 1e-11: below, its steps budget runs out).

    Parameters
    ----------
    model_name
        The built-in model (8 states, from rest).
    rtols
        The (a) ladder; those below 1e-11 are dropped (``atol = rtol * ATOL_PER_RTOL``).
    long
        The tolerances of the (b) runs (empty: none).

    Returns
    -------
    Peer
        The one method (RHS evaluations not reported: NaN) and one set-up row: the time of
        ``compile_C`` (the set-up before it, derivation included, in the row's setting).
    """
    start = time.perf_counter()
    system = jitcode_system(model_name)
    t_setup = time.perf_counter() - start
    start = time.perf_counter()
    system.compile_C()
    t_compile = time.perf_counter() - start

    def run(rtol: float, t_end: float) -> tuple[np.ndarray, float]:
        system.set_integrator("dopri5", rtol=rtol, atol=rtol * ATOL_PER_RTOL, nsteps=10**9)
        system.set_initial_value(np.zeros(8), 0.0)
        return np.array(system.integrate(t_end)), math.nan

    method = Method("JiTCODE", "dopri5", run, tuple(r for r in rtols if r >= 1e-11), long)
    row = setup_row("JiTCODE", "compile_C", f"{model_name} (setup {t_setup:.1f} s)", t_compile)
    return Peer("JiTCODE", [method], [row])


# ------------------------------------------------------------------ numbalsoda

#: the compiled RHS of this process, by source (a worker compiles its own)
_NUMBA_RHS: dict[str, Any] = {}
#: a worker's compilation time, until its first task reports it
_WORKER_COMPILE_S: list[float] = []


def _numba_cfunc(source: str) -> Any:
    """The numba ``cfunc`` of ``source`` (LSODA's C signature), compiled once per process."""
    cached = _NUMBA_RHS.get(source)
    if cached is None:
        import numba
        import numbalsoda

        namespace: dict[str, Any] = {"math": math}
        exec(compile(source, "<numbalsoda rhs>", "exec"), namespace)
        cached = numba.cfunc(numbalsoda.lsoda_sig)(namespace["rhs"])
        _NUMBA_RHS.clear()
        _NUMBA_RHS[source] = cached
    return cached


def numbalsoda_solve(source: str, alpha: float, t_eval: np.ndarray, rtol: float, atol: float) -> np.ndarray:
    """numbalsoda's DOP853 from rest through ``t_eval`` (which starts at 0); the states there.

    Parameters
    ----------
    source
        The RHS's Python source (:func:`~analysis.bench.expressions.python_source`,
        ``style="pointers"``, a function ``rhs``); compiled once per process.
    alpha
        The phase [rad], the RHS's one run-time parameter.
    t_eval
        The output times [s], increasing from 0.
    rtol, atol
        The tolerances (``atol`` in the state units).

    Returns
    -------
    numpy.ndarray
        The states at ``t_eval``, shape ``(len(t_eval), 8)``, the first row the initial rest.

    Raises
    ------
    RuntimeError
        When numbalsoda reports a failure.
    """
    import numbalsoda

    rhs = _numba_cfunc(source)
    usol, success = numbalsoda.dop853(
        rhs.address,
        np.zeros(8),
        np.ascontiguousarray(t_eval, dtype=np.float64),
        data=np.array([alpha], dtype=np.float64),
        rtol=rtol,
        atol=atol,
        mxstep=NUMBALSODA_MAX_STEPS,
    )
    if not success:
        raise RuntimeError(f"numbalsoda dop853 failed (alpha={alpha!r}, rtol={rtol:g}, t_end={t_eval[-1]:g})")
    return np.asarray(usol)


def _numbalsoda_worker_init(source: str) -> None:
    """Compile the RHS and numbalsoda's driver in a fresh worker (the time is read by the first task)."""
    start = time.perf_counter()
    numbalsoda_solve(source, 0.0, np.array([0.0, 1e-3]), 1e-6, 1e-8)
    _WORKER_COMPILE_S.append(time.perf_counter() - start)


def _numbalsoda_strobe(source: str, alpha: float, t_eval: np.ndarray, rtol: float, atol: float) -> tuple[Any, float]:
    states = numbalsoda_solve(source, alpha, t_eval, rtol, atol)[1:]
    return states, _WORKER_COMPILE_S.pop() if _WORKER_COMPILE_S else 0.0


def numbalsoda_peer(model_name: str, alpha: float, rtols: Sequence[float], long: tuple[float, ...]) -> Peer:
    """numbalsoda's ``dop853`` on a numba ``cfunc`` printed from the SymPy expressions.

    Parameters
    ----------
    model_name
        The built-in model (8 states, from rest).
    alpha
        The phase [rad] of (a) and (b) (the RHS reads it at run time).
    rtols
        The (a) ladder (``atol = rtol * ATOL_PER_RTOL``).
    long
        The tolerances of the (b) runs (empty: none).

    Returns
    -------
    Peer
        The one method (RHS evaluations not reported: NaN), one set-up row (compiling the
        ``cfunc`` and numbalsoda's driver; printing's time in the row's setting) and the
        DOP853 ensemble on a process pool of ``work.workers``, one alpha per task.
    """
    start = time.perf_counter()
    source = python_source(symbolic_rhs(model_name, ("alpha",)), NumbaPrinter(), "rhs", style="pointers")
    t_print = time.perf_counter() - start
    start = time.perf_counter()
    numbalsoda_solve(source, alpha, np.array([0.0, 1e-3]), 1e-6, 1e-8)  # cfunc and numbalsoda's njit driver
    t_compile = time.perf_counter() - start

    def run(rtol: float, t_end: float) -> tuple[np.ndarray, float]:
        return numbalsoda_solve(source, alpha, np.array([0.0, t_end]), rtol, rtol * ATOL_PER_RTOL)[-1], math.nan

    def ensemble(work: EnsembleWork) -> tuple[np.ndarray, float, str]:
        t_eval = np.concatenate([[0.0], work.strobe_times])
        context, start_method = pool_context()
        with cf.ProcessPoolExecutor(
            work.workers, mp_context=context, initializer=_numbalsoda_worker_init, initargs=(source,)
        ) as pool:
            futures = [pool.submit(_numbalsoda_strobe, source, a, t_eval, work.rtol, work.atol) for a in work.alphas]
            results = [f.result() for f in futures]
        compile_s = max(c for _, c in results)
        what = f"{work.workers}-process pool ({start_method}), one alpha per task"
        return np.stack([s for s, _ in results]), compile_s, what

    method = Method("numbalsoda", "DOP853", run, tuple(rtols), long)
    row = setup_row(
        "numbalsoda", "numba cfunc + njit driver", f"{model_name} (SymPy + printing {t_print:.1f} s)", t_compile
    )
    return Peer("numbalsoda", [method], [row], [("DOP853", ensemble)])


# ---------------------------------------------------------------------- diffrax


def import_jax(devices: int = 2) -> Any:
    """JAX with float64, asking for ``devices`` XLA host devices if JAX is not imported yet.

    Parameters
    ----------
    devices
        Host devices to split the CPU into (the ensemble's cores).

    Returns
    -------
    module
        ``jax``.
    """
    if "jax" not in sys.modules:
        flags = os.environ.get("XLA_FLAGS", "")
        if XLA_DEVICES_FLAG not in flags:
            os.environ["XLA_FLAGS"] = f"{flags} {XLA_DEVICES_FLAG}={devices}".strip()
    import jax

    jax.config.update("jax_enable_x64", True)
    return jax


def diffrax_vector_field(model_name: str) -> Callable[..., Any]:
    """``f(t, y, args)`` in ``jax.numpy`` printed from the SymPy expressions (``args = (alpha,)``).

    Imports JAX (:func:`import_jax`) if it is not imported yet.

    Parameters
    ----------
    model_name
        The built-in model.

    Returns
    -------
    callable
        ``f(t, y, args)``: time [s], the state array and ``(alpha,)`` [rad] to the array of
        state derivatives; a diffrax vector field (traceable by ``jax.jit`` and ``vmap``).
    """
    jax = import_jax()
    source = python_source(symbolic_rhs(model_name, ("alpha",)), JaxPrinter(), "vector_field", style="vector")
    namespace: dict[str, Any] = {"jax": jax}
    exec(compile(source, "<diffrax vector field>", "exec"), namespace)
    return namespace["vector_field"]  # type: ignore[no-any-return]


def diffrax_peer(model_name: str, alpha: float, rtols: Sequence[float], long: tuple[float, ...]) -> Peer:
    """diffrax Tsit5 and Dopri8 (PID controller, automatic first step), each ``jax.jit``-compiled once.

    Parameters
    ----------
    model_name
        The built-in model (8 states, from rest).
    alpha
        The phase [rad] of (a) and (b) (the vector field reads it at run time).
    rtols
        The (a) ladder of both methods (``atol = rtol * ATOL_PER_RTOL``).
    long
        The tolerances of both methods' (b) runs (empty: none).

    Returns
    -------
    Peer
        The two methods (RHS evaluations not reported: NaN), one set-up row per method (its
        ``jax.jit`` compilation; printing's time in the row's setting) and the ensembles of
        :data:`DIFFRAX_ENSEMBLE_METHODS`: a ``pmap`` over the host devices of a ``vmap`` over
        alphas, compiled inside the run (reported as its compilation time).
    """
    jax = import_jax()
    import diffrax
    import jax.numpy as jnp

    start = time.perf_counter()
    vector_field = diffrax_vector_field(model_name)
    t_print = time.perf_counter() - start
    solvers = {"Tsit5": diffrax.Tsit5(), "Dopri8": diffrax.Dopri8()}
    term = diffrax.ODETerm(vector_field)

    def solve(solver: Any, t1: Any, rtol: Any, atol: Any, a: Any, saveat: Any) -> Any:
        return diffrax.diffeqsolve(
            term,
            solver,
            t0=0.0,
            t1=t1,
            dt0=None,
            y0=jnp.zeros(8),
            args=(a,),
            stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol),
            saveat=saveat,
            max_steps=DIFFRAX_MAX_STEPS,
        )

    methods, rows = [], []
    for name, solver in solvers.items():

        def end_state(t1: Any, rtol: Any, atol: Any, a: Any, solver: Any = solver) -> Any:
            return solve(solver, t1, rtol, atol, a, diffrax.SaveAt(t1=True)).ys[-1]

        start = time.perf_counter()
        compiled = jax.jit(end_state).lower(10.0, 1e-8, 1e-10, alpha).compile()
        setting = f"{model_name} (SymPy + printing {t_print:.1f} s)"
        rows.append(setup_row("diffrax", f"jax.jit {name}", setting, time.perf_counter() - start))

        def run(rtol: float, t_end: float, compiled: Any = compiled) -> tuple[np.ndarray, float]:
            return np.asarray(compiled(float(t_end), rtol, rtol * ATOL_PER_RTOL, alpha)), math.nan

        methods.append(Method("diffrax", name, run, tuple(rtols), long))

    ensembles = [(name, _diffrax_ensemble(solve, solvers[name])) for name in DIFFRAX_ENSEMBLE_METHODS]
    return Peer("diffrax", methods, rows, ensembles)


def _diffrax_ensemble(solve: Callable[..., Any], solver: Any) -> EnsembleRunner:
    """The ensemble with one diffrax method: a ``pmap`` over the host devices of a ``vmap`` over alphas.

    ``solve(solver, t1, rtol, atol, alpha, saveat)`` is :func:`diffrax_peer`'s call of
    ``diffrax.diffeqsolve``; the ensemble is compiled inside the run (its compilation time is
    reported).
    """
    jax = import_jax()
    import diffrax
    import jax.numpy as jnp

    def ensemble(work: EnsembleWork) -> tuple[np.ndarray, float, str]:
        n_dev = min(work.workers, jax.local_device_count())
        ts = jnp.asarray(work.strobe_times)
        t1 = work.periods * work.period

        def strobe(a: Any) -> Any:
            return solve(solver, t1, work.rtol, work.atol, a, diffrax.SaveAt(ts=ts)).ys

        alphas = np.asarray(work.alphas, dtype=np.float64)
        per_device = -(-len(alphas) // n_dev)
        padded = np.concatenate([alphas, np.full(per_device * n_dev - len(alphas), alphas[-1])])
        start = time.perf_counter()
        compiled = jax.pmap(jax.vmap(strobe)).lower(padded.reshape(n_dev, per_device)).compile()
        compile_s = time.perf_counter() - start
        states = np.asarray(compiled(padded.reshape(n_dev, per_device)))
        states = states.reshape(n_dev * per_device, *states.shape[2:])[: len(alphas)]
        what = f"pmap over {n_dev} XLA host devices of vmap over {per_device} alphas"
        return states, compile_s, what

    return ensemble
