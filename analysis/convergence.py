"""Convergence evidence: the paper's quantities at successively tighter tolerances.

The paper says its step size "was verified to ensure no such results were
generated as a result of time discretization". This study shows it for ours:
for DOP853 at a ladder of tolerances and RK4 at a ladder of steps per period,

* ``err_t10``: the trajectory error at t = 10 s against a reference run
  (DOP853, rtol 1e-13) from the same zero initial state;
* ``theta_mean``, ``theta_std``, ``wasserstein_theta``: the chaotic Poincare
  section of Fig. 4-5's protocol (last 250 of 1440 periods). Pointwise it cannot
  converge (the orbit is chaotic, errors grow like exp(lambda t)); its
  distribution must, so we give the Wasserstein-1 distance of theta at the
  section to the reference's, and ``wasserstein_floor``: the same distance
  between two reference runs whose initial states differ by 1e-9, the level a
  converged result cannot beat;
* ``periodic_max_diff``: the pointwise difference of a *periodic* section
  (A = 0.02 m), which must converge;
* ``lambda1`` and its standard error: the largest Lyapunov exponent.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from scipy.stats import wasserstein_distance

from .integrate import Solver, initial_state, run_segment
from .lyapunov import lyapunov_spectrum
from .model import Model

DOP853_RTOLS = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
RK4_STEPS = (100, 200, 400, 800, 1600)
REFERENCE = Solver("dop853", 1e-13, 1e-15)


def _section(model: Model, p: Mapping[str, float], solver: Solver, n_periods: int, keep: int, y0: Any = None):
    from .integrate import Grid

    w = model.work(p)
    period = model.forcing_period(p)
    grid = Grid((n_periods - keep + 1) * period, period, keep)
    start = time.perf_counter()
    seg = run_segment(model, w, 0.0, initial_state(model, y0), n_periods * period, solver, period=period, samples=grid)
    return seg, time.perf_counter() - start


def convergence_study(
    model: Model,
    params: Mapping[str, float] | None = None,
    *,
    rtols: Sequence[float] = DOP853_RTOLS,
    rk4_steps: Sequence[int] = RK4_STEPS,
    n_periods: int = 1440,
    keep: int = 250,
    periodic: Mapping[str, float] | None = None,
    lyapunov_periods: int = 1000,
) -> pd.DataFrame:
    p = model.params(params)
    periodic_p = model.params(p, **(periodic if periodic is not None else {"A": 0.02}))
    w = model.work(p)
    period = model.forcing_period(p)
    theta = model.state_names.index("theta") if "theta" in model.state_names else 0

    ref_t10 = run_segment(model, w, 0.0, initial_state(model, None), 10.0, REFERENCE, period=period).y
    ref_section = _section(model, p, REFERENCE, n_periods, keep)[0].samples
    shifted = np.full(model.n_state, 1e-9)
    floor_section = _section(model, p, REFERENCE, n_periods, keep, y0=shifted)[0].samples
    ref_periodic = _section(model, periodic_p, REFERENCE, n_periods, keep)[0].samples
    floor = wasserstein_distance(ref_section[:, theta], floor_section[:, theta])

    settings = [Solver("dop853", r, r * 1e-2) for r in rtols] + [Solver("rk4", steps_per_period=n) for n in rk4_steps]
    rows = []
    for solver in settings:
        seg10 = run_segment(model, w, 0.0, initial_state(model, None), 10.0, solver, period=period)
        section, seconds = _section(model, p, solver, n_periods, keep)
        periodic_section = _section(model, periodic_p, solver, n_periods, keep)[0].samples
        spectrum = lyapunov_spectrum(
            model,
            p,
            n_transient_periods=200,
            n_periods=lyapunov_periods,
            n_exponents=1,
            method=solver.method,
            rtol=solver.rtol,
            atol=solver.atol,
            steps_per_period=solver.steps_per_period,
        )
        th = section.samples[:, theta]
        rows.append(
            {
                "method": solver.method,
                "rtol": solver.rtol if solver.method == "dop853" else np.nan,
                "steps_per_period": solver.steps_per_period if solver.method == "rk4" else np.nan,
                "wall_s_400s": seconds,
                "rhs_evaluations_400s": section.n_rhs,
                "err_t10": float(np.abs(seg10.y - ref_t10).max()),
                "theta_mean": float(th.mean()),
                "theta_std": float(th.std()),
                "wasserstein_theta": float(wasserstein_distance(th, ref_section[:, theta])),
                "wasserstein_floor": float(floor),
                "periodic_max_diff": float(np.abs(periodic_section - ref_periodic).max()),
                "lambda1": spectrum.largest,
                "lambda1_stderr": float(spectrum.stderr[0]),
            }
        )
    ref = lyapunov_spectrum(
        model, p, n_transient_periods=200, n_periods=lyapunov_periods, n_exponents=1, rtol=1e-13, atol=1e-15
    )
    rows.append(
        {
            "method": "reference dop853",
            "rtol": REFERENCE.rtol,
            "steps_per_period": np.nan,
            "wall_s_400s": np.nan,
            "rhs_evaluations_400s": np.nan,
            "err_t10": 0.0,
            "theta_mean": float(ref_section[:, theta].mean()),
            "theta_std": float(ref_section[:, theta].std()),
            "wasserstein_theta": 0.0,
            "wasserstein_floor": float(floor),
            "periodic_max_diff": 0.0,
            "lambda1": ref.largest,
            "lambda1_stderr": float(ref.stderr[0]),
        }
    )
    return pd.DataFrame(rows)


def protocol(n_periods: int = 1440, keep: int = 250, lyapunov_periods: int = 1000) -> dict[str, Any]:
    return {
        "reference": REFERENCE.as_dict(),
        "section_periods": n_periods,
        "section_keep": keep,
        "periodic_case": {"A": 0.02},
        "lyapunov_transient_periods": 200,
        "lyapunov_periods": lyapunov_periods,
        "t_error": 10.0,
    }
