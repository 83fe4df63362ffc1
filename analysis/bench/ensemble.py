"""Work (e): the ensemble of the paper's Fig. 5 on two cores, ours beside the peers.

361 values of alpha (0, 1, ..., 360 degrees) x 1440 forcing periods from rest, the last 250
strobe states of each kept, no Lyapunov exponent, at the sweep studies' tolerance
(:data:`analysis.studies.bifurcation.SWEEP_SOLVER`, rtol 1e-7, atol 1e-9) for every tool. Ours runs
through the sweep engine (:func:`analysis.studies.bifurcation.bifurcation` with
``lyapunov=False``, :func:`analysis.engine.sweeps.run` on a 2-process pool) integrating every
period like the peers (``settle=None``), then once more with the sweeps' default of taking a
settled periodic orbit (:data:`~analysis.studies.bifurcation.SETTLE`), a second row of ours
that the peers' speedups are not measured against; the peers as :mod:`analysis.bench.peers`
says. The process pools ``fork`` (Linux's default: a worker inherits
the compiled code) as long as JAX is not imported, so the bench runs them before it sets up
diffrax (:func:`analysis.bench.peers.pool_context`). Each wall time includes starting the
workers and, for the JIT peers, compiling what the workers do not inherit (also apart as
``compile_s``).

Wall time and CPU time (this process and its finished children: cores used = CPU / wall) are
measured once. The sanity check: at the alphas where our section is period-1, the peer's last
strobe state must agree with ours to 1e-3 of each coordinate's largest value, the resolution
at which :func:`analysis.engine.orbits.period_of` calls a section periodic. (Earlier in the
kept window two correct integrations differ more: periodic orbits of the half-car attract
slowly, and each tool's integration error starts a slightly different approach.)
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import resource
import tempfile
import time
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np
import pandas as pd

from ..engine.model import Model
from ..engine.orbits import period_of
from ..engine.sweeps import linspace, run
from ..studies.bifurcation import SETTLE, SWEEP_SOLVER, bifurcation
from .peers import EnsembleWork, Peer, pool_context
from .work import LONG_PERIODS

#: agreement of two sections, relative to each coordinate's largest ``|value|`` (period_of's default)
AGREEMENT_RTOL = 1e-3
KEEP = 250
WORKERS = 2


def ensemble_work(model: Model, *, n_alphas: int = 361, periods: int = LONG_PERIODS, keep: int = KEEP) -> EnsembleWork:
    """The ensemble: ``n_alphas`` alphas over 0..360 degrees (in rad, as the sweep engine spaces them).

    Parameters
    ----------
    model
        The model (its forcing period at the defaults).
    n_alphas, periods, keep
        Values of alpha, forcing periods from rest, strobe states kept.

    Returns
    -------
    EnsembleWork
        The work every tool does.
    """
    return EnsembleWork(
        alphas=linspace(0.0, 2 * math.pi, n_alphas),
        period=model.forcing_period(),
        periods=periods,
        keep=keep,
        rtol=SWEEP_SOLVER.rtol,
        atol=SWEEP_SOLVER.atol,
        workers=WORKERS,
    )


def _cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def timed(fn: Callable[[], Any]) -> tuple[Any, float, float]:
    """``fn()``, its wall time and the CPU time it took (with its finished child processes).

    Parameters
    ----------
    fn
        The work, without arguments; called once.

    Returns
    -------
    tuple
        ``(result, wall_s, cpu_s)``: what ``fn()`` returned, its wall time [s] and the CPU
        time [s] of this process and of its children that finished meanwhile (user + system).
    """
    cpu, start = _cpu_seconds(), time.perf_counter()
    result = fn()
    return result, time.perf_counter() - start, _cpu_seconds() - cpu


def our_ensemble(model: Model, work: EnsembleWork, settle: float | None = None) -> tuple[np.ndarray, float, str]:
    """Ours through the sweep engine on a ``work.workers``-process pool: strobe states [alpha, k, state].

    Parameters
    ----------
    model
        The model (the sweep runs at its defaults, alpha varied).
    work
        The ensemble: alphas [rad], periods, strobe states kept and workers (its ``rtol`` and
        ``atol`` are those of :data:`~analysis.studies.bifurcation.SWEEP_SOLVER`, which this uses).
    settle
        The sweep's ``settle`` (None: every period integrated, the peers' work).

    Returns
    -------
    tuple
        ``(states, compile_s, how)``: the kept strobe states, shape
        ``(len(work.alphas), work.keep, model.n_state)`` in the model's state units; 0.0
        seconds of compilation (ours is compiled before the run); and a description of how it
        ran (the pool and its start method).

    Raises
    ------
    RuntimeError
        Naming the first alpha whose point failed, with its message.
    """
    sweep = bifurcation(
        model,
        None,
        "alpha",
        work.alphas,
        periods=work.periods,
        keep=work.keep,
        lyapunov=False,
        solver=SWEEP_SOLVER,
        settle=settle,
    )
    context, start_method = pool_context()
    with tempfile.TemporaryDirectory() as workdir:
        with cf.ProcessPoolExecutor(work.workers, mp_context=context) as pool:
            frame = run(sweep, workdir=workdir, executor=pool, progress=False)
    failed = frame[frame["status"] != "ok"]
    if not failed.empty:
        raise RuntimeError(f"our ensemble failed at alpha = {failed['alpha'].iloc[0]}: {failed['message'].iloc[0]}")
    states = frame[list(model.state_names)].to_numpy().reshape(len(work.alphas), work.keep, model.n_state)
    return states, 0.0, f"sweep engine, {work.workers}-process pool ({start_method})"


def agreement(ours: np.ndarray, theirs: np.ndarray, alphas: Sequence[float]) -> dict[str, Any]:
    """How a peer's sections compare with ours: at our period-1 alphas, and in period over all.

    Parameters
    ----------
    ours, theirs
        Strobe states [alpha, k, state] of the same work.
    alphas
        The values of alpha [rad], in that order.

    Returns
    -------
    dict
        ``period1_alphas`` (ours period-1), ``agree_at_period1`` (of those, where the last
        strobe states agree to :data:`AGREEMENT_RTOL` of each coordinate's largest ``|value|`` in
        our window), the largest such relative difference at the last strobe state and over the
        whole kept window (larger: the slow approach to the orbit), the alphas [deg] where they
        disagree and, the largest there, how far our own section still moved in its last period
        (relative, as above: a slowly attracting orbit not yet reached), the median of that
        drift over our period-1 alphas, and ``same_period_n``.
    """
    scale = np.abs(ours).max(axis=1) + 1e-12
    window = (np.abs(theirs - ours) / scale[:, None, :]).max(axis=(1, 2))
    last = (np.abs(theirs[:, -1] - ours[:, -1]) / scale).max(axis=1)
    our_drift = (np.abs(ours[:, -1] - ours[:, -2]) / scale).max(axis=1) if ours.shape[1] > 1 else np.zeros(len(ours))
    our_periods = np.array([period_of(s) for s in ours])
    their_periods = np.array([period_of(s) for s in theirs])
    period1 = our_periods == 1
    disagree = period1 & (last > AGREEMENT_RTOL)
    return {
        "period1_alphas": int(period1.sum()),
        "agree_at_period1": int((period1 & ~disagree).sum()),
        "max_rel_diff_last": float(last[period1].max()) if period1.any() else np.nan,
        "max_rel_diff_window": float(window[period1].max()) if period1.any() else np.nan,
        "disagree_deg": " ".join(f"{math.degrees(a):.0f}" for a, bad in zip(alphas, disagree) if bad),
        "our_drift_at_disagree": float(our_drift[disagree].max()) if disagree.any() else np.nan,
        "our_drift_median_period1": float(np.median(our_drift[period1])) if period1.any() else np.nan,
        "same_period_n": int((our_periods == their_periods).sum()),
    }


class EnsembleBench:
    """Work (e) for ours, then for each peer in turn: one row each, ours first.

    Parameters
    ----------
    model
        The model.
    work
        The ensemble every tool runs.
    log
        Where progress goes.
    """

    def __init__(self, model: Model, work: EnsembleWork, log: Callable[[str], None]) -> None:
        self.model, self.work, self.log = model, work, log
        self.rows: list[dict[str, Any]] = []
        work = self.work
        log(f"  (e) ours: {len(work.alphas)} alphas x {work.periods} periods on {work.workers} cores")
        (self.ours, _, how), wall, cpu = timed(partial(our_ensemble, model, work))
        self.our_wall = wall
        self._add("ours", "DOP853 (events)", wall, 0.0, cpu, how, self.ours)
        log("  (e) ours, settled orbits taken")
        (states, _, how), wall, cpu = timed(partial(our_ensemble, model, work, SETTLE))
        self._add("ours", f"DOP853 (events), settled orbits taken (settle={SETTLE:g})", wall, 0.0, cpu, how, states)

    def _add(
        self, tool: str, method: str, wall: float, compile_s: float, cpu: float, how: str, states: np.ndarray
    ) -> None:
        work = self.work
        self.rows.append(
            {
                "tool": tool,
                "method": method,
                "setting": f"rtol={work.rtol:g}, atol={work.atol:g}",
                "alphas": len(work.alphas),
                "periods": work.periods,
                "keep": work.keep,
                "wall_s": wall,
                "compile_s": compile_s,
                "cpu_s": cpu,
                "cores_used": cpu / wall,
                "how": how,
                **agreement(self.ours, states, work.alphas),
                "wall_vs_ours": wall / self.our_wall,
            }
        )

    def run_peers(self, peers: Sequence[Peer]) -> None:
        """Every ensemble of ``peers``, each measured once; one row each appended to ``rows``.

        Parameters
        ----------
        peers
            The peers; each runs its ``ensembles`` (none: no rows) on this bench's work.
        """
        for peer in peers:
            for method, runner in peer.ensembles:
                self.log(f"  (e) {peer.tool} {method}")
                (states, compile_s, how), wall, cpu = timed(partial(runner, self.work))
                self._add(peer.tool, method, wall, compile_s, cpu, how, states)

    def table(self) -> pd.DataFrame:
        """bench_ensemble.csv's rows.

        Returns
        -------
        pandas.DataFrame
            One row per tool and method, ours first: the work's size and tolerances, wall,
            compilation and CPU time [s], cores used, how it ran, its :func:`agreement` with
            ours and ``wall_vs_ours`` (its wall time / that of ours integrating every period).
        """
        return pd.DataFrame(self.rows)
