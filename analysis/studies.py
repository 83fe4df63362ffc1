"""The paper's studies (Section 3): sweeps and runs that produce tidy tables.

Each study is data (a :class:`~analysis.sweeps.Sweep` or
:class:`~analysis.sweeps.Continuation`, or a protocol for a single run) and a
function that runs it and returns tables; :mod:`analysis.paper` writes them
with sidecars and draws the figures. Protocols (DESIGN.md section 5):

* Fig. 3, frequency response: f stepped by 0.01 Hz over (0, 6] Hz up and
  down, each step starting from the previous end state; amplitude = max |x|
  of each coordinate over the measured part of the dwell. The road phase is
  continuous across steps: each dwell is a whole number of periods, so the road
  is back at zero when the frequency changes, and the next step restarts its
  clock there. The dwell is counted in periods and bounded in seconds at the
  low-frequency end (see :class:`Dwell`).
* Figs. 4-6, bifurcation diagrams: theta at the Poincare section t = kT versus a
  parameter, 1440 periods from zero initial conditions, the last 250 kept. The
  largest Lyapunov exponent of the same kept window (one tangent vector riding
  on the same trajectory) comes with every point.
* Fig. 7, time histories after 1600 discarded cycles; Fig. 8, Poincare maps of
  4300 points after the same transient.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

from .integrate import Grid, Solver, Tangent, initial_state, run_segment
from .lyapunov import _batch_stderr, lyapunov_spectrum
from .model import Model
from .sweeps import Continuation, Sweep

COORDINATES = ("x_b", "theta", "x_f", "x_r")
#: Tolerances of the sweep studies (Figs. 3-6): ten times tighter than the paper's 1e-6;
#: the convergence study shows their statistics at the noise floor and periodic points to 1e-7.
SWEEP_SOLVER = Solver("dop853", 1e-7, 1e-9)


def coordinates(model: Model) -> tuple[str, ...]:
    n = model.n_state // 2
    return tuple(model.state_names[:n])


def period_of(samples: np.ndarray, *, max_period: int | None = None, rtol: float = 1e-3) -> int:
    """Smallest n with y(k + n) = y(k) for every k (to ``rtol`` of the largest |y|), or 0 if none.

    ``samples`` are consecutive strobe states (rows). The default tolerance is
    plotting resolution: periodic orbits here attract slowly (exponents down to
    -0.02 1/s), so after the 1190 transient periods of Figs. 4-6 a periodic
    section has settled to about 1e-3, not to the integration error.
    """
    samples = np.asarray(samples, dtype=float)
    n_rows = len(samples)
    if n_rows < 2 or not np.all(np.isfinite(samples)):
        return 0
    scale = np.abs(samples).max(axis=0) + 1e-12
    limit = max_period if max_period is not None else n_rows // 2
    for n in range(1, min(limit, n_rows - 1) + 1):
        if np.all(np.abs(samples[n:] - samples[:-n]) <= rtol * scale):
            return n
    return 0


def classify(period: int, lambda1: float, stderr: float) -> str:
    """Motion at a parameter value: period-n, chaotic (lambda_1 > 3 s.e.), or neither resolved."""
    if period > 0:
        return f"period-{period}"
    if np.isfinite(lambda1) and lambda1 > 3 * stderr:
        return "chaotic"
    return "quasi-periodic or long period"


# --------------------------------------------------------------------- bifurcation


def bifurcation_point(model: Model, params: dict[str, float], protocol: Mapping[str, Any]) -> pd.DataFrame:
    """Strobe states of the last ``keep`` of ``periods`` periods (zero start), with lambda_1 of that window."""
    n, keep = int(protocol["periods"]), int(protocol["keep"])
    solver = Solver(**protocol["solver"])
    w = model.work(params)
    period = model.forcing_period(params)
    first = n - keep
    y = initial_state(model, protocol.get("y0"))
    t, h = 0.0, 0.0
    if first > 0:
        seg = run_segment(model, w, 0.0, y, first * period, solver, period=period)
        y, t, h = seg.y, seg.t, seg.h
    tangent = None
    if protocol.get("lyapunov", True):
        phi = np.zeros((model.n_state, 1))
        phi[0, 0] = 1.0
        tangent = Tangent(phi=phi, qr_t0=t, qr_dt=period, history=np.zeros((keep + 16, 2)))
    grid = Grid((first + 1) * period, period, keep)
    seg = run_segment(model, w, t, y, n * period, solver, period=period, samples=grid, tangent=tangent, h=h)
    frame = pd.DataFrame(seg.samples, columns=list(model.state_names))
    frame.insert(0, "period", np.arange(first + 1, n + 1))
    if tangent is not None:
        rows = tangent.history[: tangent.n_history]
        frame["lambda1"] = tangent.log_r[0] / (keep * period)
        frame["lambda1_stderr"] = _batch_stderr(rows[:, 0], rows[:, 1:], 10)[0]
    return frame


def bifurcation(
    model: Model,
    base: Mapping[str, float] | None,
    param: str,
    values: Sequence[float],
    *,
    periods: int = 1440,
    keep: int = 250,
    lyapunov: bool = True,
    solver: Solver = SWEEP_SOLVER,
    name: str | None = None,
) -> Sweep:
    """Figs. 4-6: a bifurcation diagram over ``param`` as a sweep (data)."""
    if param not in model.parameters:
        raise KeyError(f"model {model.name!r} has no parameter {param!r}")
    if not 1 <= keep <= periods:
        raise ValueError(f"keep={keep} must be in 1..periods ({periods})")
    protocol = {
        "periods": int(periods),
        "keep": int(keep),
        "lyapunov": bool(lyapunov),
        "solver": solver.as_dict(),
        "y0": None,
    }
    return Sweep(
        name or f"bifurcation_{param}",
        model,
        model.params(base),
        {param: tuple(map(float, values))},
        bifurcation_point,
        protocol,
    )


def split_bifurcation(frame: pd.DataFrame, param: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The sweep's rows -> (section table ``param, value, period, states``, per-value lambda_1 table)."""
    states = [c for c in frame.columns if c not in (param, "period", "lambda1", "lambda1_stderr", "status", "message")]
    section = frame[[param, "period", *states, "status", "message"]].rename(columns={param: "value"})
    section.insert(0, "param", param)
    section["period"] = section["period"].astype("Int64")
    lam_cols = [c for c in ("lambda1", "lambda1_stderr") if c in frame]
    per_value = frame.groupby(param, sort=False).agg(
        {**{c: "first" for c in lam_cols}, "status": "first", "message": "first"}
    )
    per_value = per_value.reset_index().rename(columns={param: "value"})
    per_value.insert(0, "param", param)
    grouped = frame.groupby(param, sort=False)[states]
    spread = grouped.max() - grouped.min()
    per_value["section_spread"] = spread.max(axis=1).to_numpy()
    periods = frame.groupby(param, sort=False)[states].apply(lambda g: period_of(g.to_numpy()))
    per_value["period_n"] = periods.to_numpy()
    if "lambda1" in per_value:
        per_value["motion"] = [
            classify(int(n), lam, se) if status == "ok" else "failed"
            for n, lam, se, status in zip(
                per_value["period_n"], per_value["lambda1"], per_value["lambda1_stderr"], per_value["status"]
            )
        ]
    return section.reset_index(drop=True), per_value


# ----------------------------------------------------------- frequency response


@dataclass(frozen=True)
class Dwell:
    """How long each frequency step lasts: periods, bounded in seconds at low frequency.

    Above ``f_floor`` a step integrates ``transient_periods`` periods and then
    measures max |x| over ``measure_periods`` periods. Below ``f_floor``, where
    the response is quasi-static (the first natural frequency is 1.88 Hz) and a
    period-counted dwell would cost thousands of seconds, the dwell lasts as many
    seconds as at ``f_floor`` (at least one period each).

    Default: 100 periods a step (80 + 20). The dwell study of ``halfcar paper``
    (50, 100, 200, 400 periods) finds the up-sweep jumps at 3.77-3.79, 4.21,
    4.89-4.90 and 5.42-5.43 Hz and the down-sweep ones at 5.40, 4.75-4.78,
    3.81, 3.26-3.27, 3.17-3.18 and 2.29-2.30 Hz for every dwell from 100 on; at
    50 they move by up to 0.03 Hz and the main jump smears over three steps.
    """

    transient_periods: int = 80
    measure_periods: int = 20
    f_floor: float = 1.0
    samples_per_period: int = 64

    def periods(self, period: float) -> tuple[int, int]:
        scale = min(1.0, 1.0 / (period * self.f_floor))
        transient = max(1, math.floor(self.transient_periods * scale))
        measure = max(1, math.floor(self.measure_periods * scale))
        return transient, measure


def frequency_response_step(
    model: Model, params: dict[str, float], protocol: Mapping[str, Any], carried: Any
) -> tuple[pd.DataFrame, Any]:
    """One frequency: dwell from the carried state; max |x| and strobe spread over the measured periods."""
    dwell = Dwell(**protocol["dwell"])
    solver = Solver(**protocol["solver"])
    w = model.work(params)
    period = model.forcing_period(params)
    n_tr, n_meas = dwell.periods(period)
    y = np.zeros(model.n_state) if carried is None else np.array(carried["y"], dtype=float)
    h = 0.0 if carried is None else float(carried["h"]) * 0.5
    coords = coordinates(model)
    seg = run_segment(model, w, 0.0, y, n_tr * period, solver, period=period, h=h)
    maxgrid = Grid(n_tr * period, period / dwell.samples_per_period, n_meas * dwell.samples_per_period + 1)
    strobe = Grid(n_tr * period, period, n_meas + 1)
    seg2 = run_segment(
        model,
        w,
        seg.t,
        seg.y,
        (n_tr + n_meas) * period,
        solver,
        period=period,
        samples=strobe,
        maxgrid=maxgrid,
        h=seg.h,
    )
    spread = seg2.samples.max(axis=0) - seg2.samples.min(axis=0)
    frame = pd.DataFrame(
        {
            "coordinate": list(coords),
            "max_abs": seg2.maxabs[: len(coords)],
            "strobe_spread": spread[: len(coords)],
            "transient_periods": n_tr,
            "measure_periods": n_meas,
        }
    )
    for name, value in zip(model.state_names, seg2.y):  # the attractor reached (split off by split_response)
        frame[f"end_{name}"] = value
    return frame, {"y": seg2.y.tolist(), "h": seg2.h}


def split_response(table: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The sweep's rows -> (the tidy response table, one end state per sweep step)."""
    ends = [c for c in table.columns if c.startswith("end_")]
    response = table.drop(columns=ends)
    states = table.drop_duplicates(["sweep", "f"])[["sweep", "f", "status", *ends]].rename(
        columns=lambda c: c.removeprefix("end_")
    )
    return response, states.reset_index(drop=True)


def sweep_seeds(states: pd.DataFrame, model: Model, spacing: float = 0.1) -> list[tuple[float, np.ndarray]]:
    """End states of the sweeps every ``spacing`` in f: the attractors the sweeps actually visited."""
    ok = states[states["status"] == "ok"]
    names = list(model.state_names)
    picked = ok[np.isclose((ok["f"] / spacing) - np.round(ok["f"] / spacing), 0.0, atol=1e-6)]
    return [(float(r["f"]), r[names].to_numpy(dtype=float)) for _, r in picked.iterrows()]


def frequency_values(f_start: float, f_stop: float, f_step: float) -> tuple[float, ...]:
    if not (f_start > 0 and f_stop > f_start and f_step > 0):
        raise ValueError(f"frequencies: need 0 < f_start < f_stop and f_step > 0, got {f_start}, {f_stop}, {f_step}")
    n = round((f_stop - f_start) / f_step) + 1
    return tuple(round(f_start + i * f_step, 10) for i in range(n))


def frequency_response(
    model: Model,
    base: Mapping[str, float] | None,
    *,
    f_start: float = 0.01,
    f_stop: float = 6.0,
    f_step: float = 0.01,
    dwell: Dwell = Dwell(),
    solver: Solver = SWEEP_SOLVER,
    name: str = "frequency_response",
) -> Continuation:
    """Fig. 3: the up and down sweeps as one continuation (two branches)."""
    values = frequency_values(f_start, f_stop, f_step)
    protocol = {
        "dwell": asdict(dwell),
        "solver": solver.as_dict(),
        "f_start": f_start,
        "f_stop": f_stop,
        "f_step": f_step,
    }
    branches = {"up": values, "down": tuple(reversed(values))}
    return Continuation(name, model, model.params(base), "f", branches, frequency_response_step, protocol)


def detect_jumps(table: pd.DataFrame, *, ratio: float = 1.4, persistence: float = 1.3) -> pd.DataFrame:
    """Jumps in the frequency response, scale-free.

    A jump between consecutive steps i and i+1 is an amplitude ratio above
    ``ratio`` that persists: the amplitudes one step further out on either side
    (i-1 and i+2) still differ by more than ``persistence`` in the same
    direction. Chaotic bands, whose amplitude fluctuates from step to step
    without settling, do not count.
    """
    rows = []
    ok = table[table["status"] == "ok"]
    for (sweep, coord), group in ok.groupby(["sweep", "coordinate"], sort=False):
        amp = np.log(np.maximum(group["max_abs"].to_numpy(dtype=float), 1e-300))
        f = group["f"].to_numpy()
        for i in range(len(amp) - 1):
            step = amp[i + 1] - amp[i]
            if abs(step) <= math.log(ratio):
                continue
            before, after = amp[max(i - 1, 0)], amp[min(i + 2, len(amp) - 1)]
            if np.sign(after - before) != np.sign(step) or abs(after - before) <= math.log(persistence):
                continue
            rows.append(
                {
                    "sweep": sweep,
                    "coordinate": coord,
                    "f_before": f[i],
                    "f_after": f[i + 1],
                    "amplitude_before": math.exp(amp[i]),
                    "amplitude_after": math.exp(amp[i + 1]),
                }
            )
    return pd.DataFrame(
        rows, columns=["sweep", "coordinate", "f_before", "f_after", "amplitude_before", "amplitude_after"]
    )


# ------------------------------------------------------------------ single runs


def time_history(
    model: Model,
    params: Mapping[str, float] | None,
    *,
    discard_periods: int = 1600,
    duration: float = 10.0,
    dt: float | None = None,
    solver: Solver = Solver(),
) -> pd.DataFrame:
    """Fig. 7: the motion after ``discard_periods`` cycles, sampled every ``dt`` (default T/50)."""
    p = model.params(params)
    w = model.work(p)
    period = model.forcing_period(p)
    step = period / 50 if dt is None else float(dt)
    t0 = discard_periods * period
    seg = run_segment(model, w, 0.0, np.zeros(model.n_state), t0, solver, period=period)
    n = math.floor(duration / step + 1e-9) + 1
    seg2 = run_segment(
        model, w, t0, seg.y, t0 + (n - 1) * step, solver, period=period, samples=Grid(t0, step, n), h=seg.h
    )
    frame = pd.DataFrame(seg2.samples, columns=list(model.state_names))
    frame.insert(0, "t", t0 + step * np.arange(len(frame)))
    return frame


def poincare_map(
    model: Model,
    params: Mapping[str, float] | None,
    *,
    discard_periods: int = 1600,
    points: int = 4300,
    solver: Solver = Solver(),
) -> pd.DataFrame:
    """Fig. 8: ``points`` strobe states after ``discard_periods`` cycles."""
    p = model.params(params)
    w = model.work(p)
    period = model.forcing_period(p)
    total = discard_periods + points
    grid = Grid((discard_periods + 1) * period, period, points)
    seg = run_segment(model, w, 0.0, np.zeros(model.n_state), total * period, solver, period=period, samples=grid)
    frame = pd.DataFrame(seg.samples, columns=list(model.state_names))
    frame.insert(0, "period", np.arange(discard_periods + 1, total + 1))
    return frame


def lyapunov_tables(
    model: Model,
    params: Mapping[str, float] | None,
    *,
    n_transient_periods: int = 400,
    n_periods: int = 2000,
    solver: Solver = Solver(),
) -> tuple[pd.DataFrame, pd.DataFrame, Any]:
    """The exact spectrum (tidy table), its convergence history and the result object."""
    spectrum = lyapunov_spectrum(
        model, params, n_transient_periods=n_transient_periods, n_periods=n_periods, rtol=solver.rtol, atol=solver.atol
    )
    table = spectrum.to_frame()
    table["mean_trace"] = spectrum.mean_trace
    table["kaplan_yorke"] = spectrum.kaplan_yorke
    return table, spectrum.history, spectrum


# ------------------------------------------------------------ time-series table

#: Section 3 of the paper: D2 (Grassberger-Procaccia) and the dominant exponent (Wolf et al.), bits/s.
PAPER_TIMESERIES = {
    "x_b": {"d2": 2.02, "lambda_bits": 0.78},
    "theta": {"d2": 1.64, "lambda_bits": 6.32},
    "x_f": {"d2": 2.01, "lambda_bits": 2.32},
    "x_r": {"d2": 1.69, "lambda_bits": 3.93},
}


@dataclass(frozen=True)
class SeriesProtocol:
    """The paper's sampling (0.0043 s, 10^5 samples after 1600 cycles) and our estimator settings."""

    discard_periods: int = 1600
    dt: float = 0.0043
    samples: int = 100_000
    max_lag: int = 400
    max_dim: int = 10
    fnn_threshold: float = 0.01
    d2_reference_points: int = 5000
    rosenstein_horizon_s: float = 10.0


def timeseries_coordinate(series: np.ndarray, protocol: Mapping[str, Any]) -> dict[str, Any]:
    """Delay (AMI), dimension (FNN), D2, Wolf and Rosenstein exponents of one coordinate's series."""
    from . import timeseries as ts

    p = SeriesProtocol(**protocol)
    ami = ts.mutual_information(series, p.max_lag)
    delay = ts.first_minimum(ami)
    fnn = ts.false_nearest_neighbours(series, delay, p.max_dim)
    dim = ts.embedding_dimension(fnn, p.fnn_threshold)
    d2 = ts.correlation_dimension(series, dim, delay, n_reference=p.d2_reference_points)
    wolf = ts.wolf_lyapunov(series, p.dt, dim, delay)
    ros = ts.rosenstein_lyapunov(
        series, p.dt, dim, delay, horizon=round(p.rosenstein_horizon_s / p.dt), n_reference=2000
    )
    return {"ami": ami, "delay": delay, "fnn": fnn, "dim": dim, "d2": d2, "wolf": wolf, "rosenstein": ros}


def sample_series(model: Model, params: Mapping[str, float] | None, protocol: SeriesProtocol) -> pd.DataFrame:
    return time_history(
        model,
        params,
        discard_periods=protocol.discard_periods,
        duration=(protocol.samples - 1) * protocol.dt,
        dt=protocol.dt,
    )


def timeseries_table(results: Mapping[str, dict[str, Any]], exact: Any) -> pd.DataFrame:
    """The paper's Section 3 table beside ours: one row per coordinate."""
    rows = []
    for coord, r in results.items():
        paper = PAPER_TIMESERIES.get(coord, {})
        d2, wolf, ros = r["d2"], r["wolf"], r["rosenstein"]
        rows.append(
            {
                "coordinate": coord,
                "delay_samples": r["delay"],
                "delay_s": r["delay"] * wolf.parameters["dt"],
                "embedding_dim": r["dim"],
                "d2_paper": paper.get("d2", math.nan),
                "d2": d2.d2,
                "d2_error": d2.error,
                "d2_fit_r_min": d2.fit_range[0],
                "d2_fit_r_max": d2.fit_range[1],
                "lambda_paper_bits": paper.get("lambda_bits", math.nan),
                "lambda_wolf_bits": wolf.bits_per_second,
                "wolf_replacements": wolf.replacements,
                "lambda_rosenstein_bits": ros.bits_per_second,
                "lambda_exact_bits": float(exact.bits_per_second[0]),
                "lambda_exact_stderr_bits": float(exact.stderr_bits[0]),
                "kaplan_yorke": exact.kaplan_yorke,
            }
        )
    return pd.DataFrame(rows)


# -------------------------------------------------------------- physical validity


def element_deflections(model: Model, params: Mapping[str, float] | None, motion: pd.DataFrame) -> pd.DataFrame:
    """Spring deflections of the half-car along ``motion`` (columns t and the states), in m.

    The same geometry as the equations of motion (``derivation/paper.py``,
    eqs. (7)-(10)): suspension D = x_b - Delta_s2 - x_w -+ l sin(theta) (negative when
    compressed; -Delta_s2 at rest), tyre d = x_w - Delta_s1 - x_road (positive when the
    tyre spring is in tension, i.e. the wheel would have left the road).
    """
    p = model.params(params)
    missing = [c for c in ("t", *COORDINATES) if c not in motion.columns]
    if missing or not {"l_f", "l_r", "A", "f", "alpha"} <= set(p):
        raise ValueError(
            f"element_deflections needs a half-car model and a motion with columns t, {', '.join(COORDINATES)}; "
            f"model {model.name!r} / motion lack {missing or 'the half-car parameters'}"
        )
    d = model.derived(p)
    t = motion["t"].to_numpy()
    theta = motion["theta"].to_numpy()
    phase = 2 * math.pi * p["f"] * t
    return pd.DataFrame(
        {
            "t": t,
            "suspension_front": motion["x_b"] - d["Delta_sf2"] - motion["x_f"] - p["l_f"] * np.sin(theta),
            "suspension_rear": motion["x_b"] - d["Delta_sr2"] - motion["x_r"] + p["l_r"] * np.sin(theta),
            "tyre_front": motion["x_f"] - d["Delta_sf1"] - p["A"] * np.sin(phase),
            "tyre_rear": motion["x_r"] - d["Delta_sr1"] - p["A"] * np.sin(phase + p["alpha"]),
        }
    )


def physical_validity(model: Model, params: Mapping[str, float] | None, motion: pd.DataFrame) -> pd.DataFrame:
    """Fraction of the samples of ``motion`` in which the model leaves its physical range.

    The model's tyres and suspension springs are bilateral: they pull as readily as they
    push, so a tyre "in tension" is a wheel that a real car would have lifted off the
    road, and a suspension spring stretched beyond its free length (D > 0) is beyond
    any real suspension's rebound stop. Pitch beyond 0.1 rad is where sin(theta) ~ theta
    (the small-angle idealisation of the paper's Fig. 1 geometry) stops being harmless.
    """
    e = element_deflections(model, params, motion)
    d = model.derived(params)
    theta = motion["theta"].to_numpy()
    front_lift, rear_lift = e["tyre_front"] > 0, e["tyre_rear"] > 0
    conditions = [
        ("front tyre in tension (wheel off the road)", front_lift),
        ("rear tyre in tension (wheel off the road)", rear_lift),
        ("either tyre in tension", front_lift | rear_lift),
        ("front suspension beyond its free length", e["suspension_front"] > 0),
        ("rear suspension beyond its free length", e["suspension_rear"] > 0),
        ("front suspension compressed beyond twice its static deflection", e["suspension_front"] < -2 * d["Delta_sf2"]),
        ("rear suspension compressed beyond twice its static deflection", e["suspension_rear"] < -2 * d["Delta_sr2"]),
        ("|theta| > 0.1 rad (5.7 degrees)", np.abs(theta) > 0.1),
        ("|theta| > 0.2 rad (11.5 degrees)", np.abs(theta) > 0.2),
    ]
    t = motion["t"].to_numpy()
    return pd.DataFrame(
        [
            {
                "condition": name,
                "fraction_of_time": float(np.mean(mask)),
                "samples": len(t),
                "duration_s": float(t[-1] - t[0]) if len(t) else 0.0,
            }
            for name, mask in conditions
        ]
    )


# ------------------------------------------------------------------ continuation


def _on_branch(model: Model, params: Mapping[str, float], param: str, orbit: Any, branch: Any) -> bool:
    """Whether ``orbit`` lies on ``branch``: Newton from the state interpolated between the two
    branch points that bracket its parameter value converges to the same orbit. A period-m orbit
    has m strobe states (y0, y(T), ...): any of them may be the one on the branch."""
    from .continuation import ContinuationError, shoot, solve_orbit
    from .integrate import IntegrationError

    scale = np.maximum(orbit.amplitude, 1e-3)
    shifts = [orbit.y0] + [shoot(model, params, orbit.y0, k, monodromy=False)[0] for k in range(1, orbit.periods)]
    points = [o for o in branch.orbits if o.periods == orbit.periods]
    for a, b in itertools.pairwise(points):
        lo, hi = sorted((a.value, b.value))
        if not lo - 1e-9 <= orbit.value <= hi + 1e-9:
            continue
        theta = 0.0 if hi == lo else (orbit.value - a.value) / (b.value - a.value)
        guess = a.y0 + theta * (b.y0 - a.y0)
        try:
            other = solve_orbit(model, params, guess, orbit.periods, param=param)
        except (ContinuationError, IntegrationError):
            continue
        if min(np.max(np.abs(other.y0 - y) / scale) for y in shifts) < 1e-5:
            return True
    return False


def _known(
    model: Model,
    params: Mapping[str, float],
    param: str,
    pieces: Sequence[tuple[str, Any]],
    branches: Sequence[tuple[str, Any]],
) -> bool:
    """Whether freshly continued ``pieces`` retrace a known branch: a start next to a fold can
    escape the check on the start alone, a whole branch cannot. A few interior points are tested."""
    samples = [
        o for _, piece in pieces for o in piece.orbits[len(piece.orbits) // 4 :: max(1, len(piece.orbits) // 4)]
    ][:6]
    return any(_on_branch(model, {**params, param: o.value}, param, o, b) for o in samples for _, b in branches)


def drop_branch_points(branches: Sequence[tuple[str, Any]]) -> None:
    """Remove "folds" of period-2m branches that sit on a period doubling of a period-m branch:
    there the period-2m branch turns through its birth point, which is no fold."""
    doublings = [(b.periods, x.value) for _, b in branches for x in b.bifurcations if x.kind == "period-doubling"]
    for _, branch in branches:
        branch.bifurcations = [
            x
            for x in branch.bifurcations
            if not (
                x.kind == "fold"
                and any(2 * m == branch.periods and abs(v - x.value) < 1e-3 * max(1.0, abs(v)) for m, v in doublings)
            )
        ]


def periodic_branches(
    model: Model,
    base: Mapping[str, float] | None,
    param: str,
    start: float,
    stop: float,
    *,
    seeds: Sequence[tuple[float, Any]] = (),
    max_period: int = 4,
    period_doubled: bool = True,
    max_points: int = 1500,
) -> list[tuple[str, Any]]:
    """Periodic branches in [start, stop]: from the attractors at both ends and at ``seeds``
    (parameter value, state), each continued both ways across the interval, and the
    period-doubled branches born at their period doublings (one level)."""
    from .continuation import ContinuationError, continue_branch, minimal_period, solve_orbit, switch_period_doubling
    from .integrate import IntegrationError, poincare

    p = model.params(base)
    branches: list[tuple[str, Any]] = []
    candidates: list[tuple[float, Any]] = [(start, None), (stop, None), *((float(v), np.asarray(y)) for v, y in seeds)]
    for value, y in candidates:
        q = {**p, param: value}
        try:
            # Periodic orbits here attract slowly (exponents down to -0.02 1/s): settle, guess the
            # period loosely, and let Newton decide.
            section = poincare(model, q, 200, 2 * max_period + 1, y0=y)
            m = period_of(section, max_period=max_period, rtol=1e-2)
            if m == 0:
                continue  # not periodic here (chaotic or quasi-periodic)
            seed = solve_orbit(model, q, section[-1], m, param=param)
            d = minimal_period(model, q, seed)
            if d < m:
                seed = solve_orbit(model, q, seed.y0, d, param=param)
                m = d
        except (ContinuationError, IntegrationError):
            continue
        if any(_on_branch(model, q, param, seed, b) for _, b in branches):
            continue
        label = f"P{m}-{sum(1 for name, _ in branches if name.startswith(f'P{m}-') and name.endswith('+')) + 1}"
        pieces = []
        for direction in (1.0, -1.0):
            piece = continue_branch(
                model, q, param, seed, bounds=(start, stop), direction=direction, max_points=max_points
            )
            pieces.append((f"{label}{'+' if direction > 0 else '-'}", piece))
            if piece.end_reason.startswith("closed loop"):
                break  # the other direction is the same loop
        if not _known(model, p, param, pieces, branches):
            branches += pieces
    if period_doubled:
        for label, branch in list(branches):
            for k, bif in enumerate(b for b in branch.bifurcations if b.kind == "period-doubling"):
                q = {**p, param: bif.value}
                orbit = switch_period_doubling(model, q, param, bif)
                if orbit is None:
                    continue
                q2 = {**p, param: orbit.value}
                if any(_on_branch(model, q2, param, orbit, b) for _, b in branches):
                    continue
                pieces = []
                for direction in (1.0, -1.0):
                    piece = continue_branch(
                        model, q2, param, orbit, bounds=(start, stop), direction=direction, max_points=max_points // 2
                    )
                    pieces.append((f"P{orbit.periods}-from-{label}-PD{k + 1}{'+' if direction > 0 else '-'}", piece))
                    if piece.end_reason.startswith("closed loop"):
                        break
                if not _known(model, p, param, pieces, branches):
                    branches += pieces
    drop_branch_points(branches)
    return branches


def continuation_table(model: Model, branches: Sequence[tuple[str, Any]]) -> pd.DataFrame:
    from .continuation import summary_rows

    rows = []
    for label, branch in branches:
        rows += summary_rows(branch, label, coordinates(model), model.state_names)
    return pd.DataFrame(rows)


def label_jumps(jumps: pd.DataFrame, table: pd.DataFrame, *, tolerance: float = 0.02) -> pd.DataFrame:
    """Each jump of the sweep with the nearest located bifurcation within ``tolerance`` of it."""
    bif = table[table["bifurcation"] != ""]
    rows = []
    for (sweep, f_before, f_after), group in jumps.groupby(["sweep", "f_before", "f_after"], sort=False):
        lo, hi = sorted((float(f_before), float(f_after)))  # type: ignore[arg-type]
        near = bif[(bif["value"] >= lo - tolerance) & (bif["value"] <= hi + tolerance)]
        row = {"sweep": sweep, "f_before": f_before, "f_after": f_after, "coordinates": " ".join(group["coordinate"])}
        if near.empty:
            row.update(
                {
                    "bifurcation": f"none within {tolerance:.2g} Hz (non-periodic motion involved)",
                    "bifurcation_f": math.nan,
                    "branch": "",
                }
            )
        else:
            mid = 0.5 * (lo + hi)
            best = near.iloc[int(np.argmin(np.abs(near["value"].to_numpy() - mid)))]
            row.update({"bifurcation": best["bifurcation"], "bifurcation_f": best["value"], "branch": best["branch"]})
        rows.append(row)
    return pd.DataFrame(rows)
