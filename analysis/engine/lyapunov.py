"""Lyapunov exponents: the spectrum from the variational equations, and a two-trajectory check.

:func:`lyapunov_spectrum` integrates ``y' = f(t, y)`` together with
``Phi' = J(t, y) Phi`` (the generated Jacobian, in C, on the state's own step
sequence) and re-orthonormalises ``Phi`` by modified Gram-Schmidt (QR) once per
``qr_every`` forcing periods, accumulating ``log |R_jj|``. The exponents are
those logs over the elapsed time: the full spectrum of this non-autonomous
system has ``n_state`` exponents (the time direction adds none; for the flow of
the autonomised system it contributes an extra exact zero).

Two checks hold by construction and are tested:

* the sum of the exponents equals the time average of ``trace J`` along the
  same orbit (Liouville's formula), integrated as an extra component;
* the largest exponent agrees, within its statistical error, with
  :func:`largest_exponent_two_trajectories` (Benettin et al. 1980), which never
  touches the Jacobian.

Statistical errors are batch means: the run is cut into ``n_blocks`` equal
blocks and the standard error of the block exponents is reported.

The damper branches and spring zero crossings make ``J`` jump, but the vector
field is continuous there, so the variational equations need no saltation
matrix: the one-sided Jacobian is right almost everywhere.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from .display import short_array, summary_html
from .integrate import (
    OutputTooLargeError,
    Tangent,
    initial_state,
    memory_budget,
    memory_size,
    random_direction,
    run_segment,
)
from .model import Model
from .solver import Solver
from .tables import COUNT, ERROR, INTEGRATED, Column, annotate

LN2 = math.log(2.0)


def kaplan_yorke(exponents: np.ndarray | list[float]) -> float:
    """Kaplan-Yorke dimension ``j + sum_{i<=j} l_i / |l_{j+1}|`` of a spectrum (any order).

    Parameters
    ----------
    exponents : array_like
        The Lyapunov exponents (any unit, any order).

    Returns
    -------
    float
        The dimension: 0 when the largest exponent is negative, the number of exponents when
        every partial sum is non-negative.
    """
    lam = np.sort(np.asarray(exponents, dtype=float))[::-1]
    cumulative = np.cumsum(lam)
    if lam.size == 0 or lam[0] < 0:
        return 0.0
    nonneg = np.nonzero(cumulative >= 0)[0]
    j = int(nonneg[-1]) + 1  # number of exponents with a non-negative partial sum
    if j == lam.size:
        return float(lam.size)
    return float(j + cumulative[j - 1] / abs(lam[j]))


#: The columns of :meth:`LyapunovSpectrum.to_frame`.
SPECTRUM_COLUMNS = {
    "index": Column("1", "i: the exponent's rank, largest first", COUNT, label="i"),
    "nats_per_s": Column("1/s", "the i-th Lyapunov exponent (natural logarithm per second)", INTEGRATED, "λᵢ"),
    "stderr_nats_per_s": Column(
        "1/s", "its standard error (batch means over equal-time blocks)", ERROR, "λᵢ std. error"
    ),
    "bits_per_s": Column("bit/s", "the i-th Lyapunov exponent in bits per second (divided by ln 2)", INTEGRATED, "λᵢ"),
    "stderr_bits_per_s": Column("bit/s", "its standard error in bits per second", ERROR, "λᵢ std. error"),
}


def history_columns(k: int) -> dict[str, Column]:
    """The columns of :attr:`LyapunovSpectrum.history` with ``k`` exponents.

    Parameters
    ----------
    k : int
        The number of exponents.

    Returns
    -------
    dict of str to Column
        ``t`` and ``lambda_1 ... lambda_k``.
    """
    columns = {"t": Column("s", "time of the re-orthonormalisation (QR)", INTEGRATED)}
    for j in range(1, k + 1):
        columns[f"lambda_{j}"] = Column(
            "1/s",
            f"running estimate of exponent {j}: log stretch since the transient over elapsed time",
            INTEGRATED,
        )
    return columns


@dataclass
class LyapunovSpectrum:
    """The result of :func:`lyapunov_spectrum`; exponents in nats/s, descending.

    Attributes
    ----------
    model_name : str
        The model's name.
    exponents : numpy.ndarray
        The exponents [1/s], largest first.
    stderr : numpy.ndarray
        Their batch-means standard errors [1/s].
    mean_trace : float
        The time average of trace J along the orbit (equals the sum of a full spectrum).
    history : pandas.DataFrame
        The running estimates against time.
    t_start, t_end : float
        The averaging interval [s].
    protocol : dict
        Transient, periods, re-orthonormalisation interval, blocks, the state dimension, the
        solver's settings (``"solver"``, as every table's protocol holds them) and the tangent
        vectors' bound in effect (``"tangent_test"``).
    """

    model_name: str
    exponents: np.ndarray
    stderr: np.ndarray
    mean_trace: float
    history: pd.DataFrame
    t_start: float
    t_end: float
    protocol: dict[str, Any] = field(default_factory=dict)

    @property
    def bits_per_second(self) -> np.ndarray:
        """The exponents in bits/s."""
        return self.exponents / LN2

    @property
    def stderr_bits(self) -> np.ndarray:
        """The standard errors in bits/s."""
        return self.stderr / LN2

    @property
    def largest(self) -> float:
        """The largest exponent [1/s]."""
        return float(self.exponents[0])

    @property
    def kaplan_yorke(self) -> float:
        """Kaplan-Yorke dimension of the attractor of the flow (the time direction's zero included)."""
        return kaplan_yorke([*self.exponents.tolist(), 0.0]) if len(self.exponents) == self.n_state else math.nan

    @property
    def kaplan_yorke_map(self) -> float:
        """Kaplan-Yorke dimension of the stroboscopic (Poincare) map's attractor."""
        return kaplan_yorke(self.exponents) if len(self.exponents) == self.n_state else math.nan

    @property
    def n_state(self) -> int:
        """The dimension of the model's state."""
        return int(self.protocol.get("n_state", len(self.exponents)))

    def to_frame(self) -> pd.DataFrame:
        """Tidy: one row per exponent; units in ``frame.attrs["units"]``.

        Returns
        -------
        pandas.DataFrame
            Columns ``index, nats_per_s, stderr_nats_per_s, bits_per_s, stderr_bits_per_s``.
        """
        frame = pd.DataFrame(
            {
                "index": np.arange(1, len(self.exponents) + 1),
                "nats_per_s": self.exponents,
                "stderr_nats_per_s": self.stderr,
                "bits_per_s": self.bits_per_second,
                "stderr_bits_per_s": self.stderr_bits,
            }
        )
        return annotate(frame, SPECTRUM_COLUMNS)

    def __repr__(self) -> str:
        shown = ", ".join(f"{v:+.3g}" for v in self.exponents[:4]) + (", ..." if len(self.exponents) > 4 else "")
        return (
            f"<LyapunovSpectrum {self.model_name}: [{shown}] 1/s over {self.t_end - self.t_start:.6g} s, "
            f"sum {self.exponents.sum():+.4g}, mean trace J {self.mean_trace:+.4g}>"
        )

    def _repr_html_(self) -> str:
        return summary_html(
            f"LyapunovSpectrum of {self.model_name}",
            [
                ("averaged over", f"{self.t_end - self.t_start:.6g} s ({self.protocol.get('n_periods', '?')} periods)"),
                ("sum, mean trace J", f"{self.exponents.sum():+.6g}, {self.mean_trace:+.6g} 1/s"),
                ("Kaplan-Yorke dimension", f"{self.kaplan_yorke:.4g}"),
            ],
            self.to_frame().to_html(index=False, float_format="{:+.4g}".format),
        )


def batch_stderr(times: np.ndarray, logs: np.ndarray, n_blocks: int) -> np.ndarray:
    """Standard error of the exponents from ``n_blocks`` equal-time blocks of the QR history.

    Parameters
    ----------
    times : numpy.ndarray
        The times of the re-orthonormalisations, shape ``(m,)``.
    logs : numpy.ndarray
        The accumulated log stretch of each vector there, shape ``(m, k)``.
    n_blocks : int
        Number of blocks.

    Returns
    -------
    numpy.ndarray
        One standard error per exponent (NaN when there are fewer than two records per block).
    """
    if len(times) < 2 * n_blocks:
        return np.full(logs.shape[1], np.nan)
    edges = np.linspace(times[0], times[-1], n_blocks + 1)
    idx = np.searchsorted(times, edges)
    idx[-1] = len(times) - 1
    idx = np.clip(idx, 0, len(times) - 1)
    rates = (logs[idx[1:]] - logs[idx[:-1]]) / (times[idx[1:]] - times[idx[:-1]])[:, None]
    return rates.std(axis=0, ddof=1) / math.sqrt(n_blocks)


def after_transient(
    model: Model, params: Mapping[str, float] | None, y0: Any, n_transient_periods: int, solver: Solver
) -> tuple[np.ndarray, float, np.ndarray, float, float]:
    """Work array, forcing period, and (state, time, last step) after the transient periods.

    Parameters
    ----------
    model : Model
        The model.
    params : mapping of str to float or None
        Parameter overrides (None: the defaults).
    y0 : array_like, mapping or None
        Initial state (None: the static equilibrium).
    n_transient_periods : int
        Forcing periods to integrate and discard.
    solver : Solver
        Integration settings.

    Returns
    -------
    w : numpy.ndarray
        The model's work array for the parameters.
    period : float
        The forcing period [s].
    y : numpy.ndarray
        The state after the transient.
    t : float
        The time reached [s].
    h : float
        The last step size (0 when no transient was run).
    """
    p = model.params(params)
    w = model.work(p)
    period = model.forcing_period(p)
    y = initial_state(model, y0)
    if n_transient_periods <= 0:
        return w, period, y, 0.0, 0.0
    seg = run_segment(model, w, 0.0, y, n_transient_periods * period, solver, period=period)
    return w, period, seg.y, seg.t, seg.h


def _checked_protocol(
    n_transient_periods: int, n_periods: int, qr_every: int, n_exponents: int | None, n_state: int
) -> int:
    """The number of exponents, after checking the spectrum's protocol (a ValueError naming what is wrong)."""
    if int(n_periods) != n_periods or n_periods < 1:
        raise ValueError(f"n_periods={n_periods!r}: must be a positive integer")
    if int(n_transient_periods) != n_transient_periods or n_transient_periods < 0:
        raise ValueError(f"n_transient_periods={n_transient_periods!r}: must be an integer >= 0")
    if int(qr_every) != qr_every or not 1 <= qr_every <= n_periods:
        raise ValueError(f"qr_every={qr_every!r}: must be an integer in 1..n_periods")
    k = n_state if n_exponents is None else int(n_exponents)
    if not 1 <= k <= n_state:
        raise ValueError(f"n_exponents={n_exponents!r}: must be in 1..{n_state}")
    return k


#: Copies of the QR history counted against the memory budget: the integrator's rows, which
#: become the table of running averages in place, and one temporary column beside them (a
#: fraction 1 / (1 + k) of a copy: at most half of one, with one exponent).
HISTORY_COPIES = 2


def check_protocol(
    model: Model,
    *,
    n_transient_periods: int = 400,
    n_periods: int = 2000,
    n_exponents: int | None = None,
    qr_every: int = 1,
) -> int:
    """Refuse a spectrum's protocol before anything is integrated, as :func:`lyapunov_spectrum` does.

    A study that computes other things before its spectrum calls this first, so that a
    refused protocol loses none of its work.

    Parameters
    ----------
    model
        The compiled model.
    n_transient_periods, n_periods, n_exponents, qr_every
        As for :func:`lyapunov_spectrum`.

    Returns
    -------
    int
        The number of exponents.

    Raises
    ------
    ValueError
        A protocol value out of range, named.
    OutputTooLargeError
        When the running exponents at every QR would exceed the memory budget.
    """
    k = _checked_protocol(n_transient_periods, n_periods, qr_every, n_exponents, model.n_state)
    _check_history(int(n_periods), int(qr_every), k)
    return k


def _check_history(n_periods: int, qr_every: int, k: int) -> int:
    """The rows of the QR history, after refusing a history beyond :func:`~analysis.engine.integrate.memory_budget`."""
    capacity = n_periods // qr_every + 16
    row = (1 + k) * 8 * HISTORY_COPIES
    budget = memory_budget()
    if capacity * row <= budget:
        return capacity
    rows_fit = budget // row - 16  # n_periods // qr_every may be at most this
    fits = (
        f"At most {(rows_fit + 1) * qr_every - 1} periods fit"
        if rows_fit >= 1
        else "No spectrum fits (raise HALFCAR_MEMORY_BUDGET)"
    )
    raise OutputTooLargeError(
        f"n_periods={n_periods} (the averaging periods), qr_every={qr_every}: the running exponents at each of the "
        f"{capacity - 16} re-orthonormalisations would take {memory_size(capacity * row)}, above the memory budget "
        f"of {memory_size(budget)} (HALFCAR_MEMORY_BUDGET). {fits}; or, in the Python API, re-orthonormalise less "
        "often (a larger qr_every) or ask for fewer exponents (n_exponents); or raise HALFCAR_MEMORY_BUDGET"
    )


def _running_averages(rows: np.ndarray, t_start: float) -> pd.DataFrame:
    """The table of running exponent estimates ``log R / (t - t_start)`` at each QR, annotated.

    ``rows`` (the integrator's ``t, log R_1, ...`` at each QR) becomes the table in place, so
    that a long history is not copied.
    """
    k = rows.shape[1] - 1
    elapsed = rows[:, 0] - t_start  # the one temporary column
    np.maximum(elapsed, 1e-300, out=elapsed)
    rows[:, 1:] /= elapsed[:, None]
    history = pd.DataFrame(rows, columns=["t", *(f"lambda_{j + 1}" for j in range(k))], copy=False)
    annotate(history, history_columns(k))
    return history


def lyapunov_spectrum(
    model: Model,
    params: Mapping[str, float] | None = None,
    *,
    n_transient_periods: int = 400,
    n_periods: int = 2000,
    y0: Any = None,
    n_exponents: int | None = None,
    qr_every: int = 1,
    n_blocks: int = 20,
    solver: Solver | None = None,
) -> LyapunovSpectrum:
    """Lyapunov spectrum along the orbit from ``y0`` (zero by default) after a transient.

    Parameters
    ----------
    model
        The compiled model.
    params
        Parameters (None: the defaults).
    n_transient_periods
        Forcing periods integrated (and discarded) before the tangent vectors start.
    n_periods
        Forcing periods of averaging after the transient.
    y0
        Initial state (None: zero).
    n_exponents
        How many exponents (default all): the tangent vectors start as the first unit vectors.
    qr_every
        Re-orthonormalise every this many forcing periods.
    n_blocks
        Blocks of equal time for the batch-means standard errors.
    solver
        How to integrate (default :data:`analysis.engine.solver.DEFAULT`).

    Returns
    -------
    LyapunovSpectrum
        Exponents (nats/s, descending) with standard errors, the mean of trace J and the
        running averages at every QR (``history``).

    Raises
    ------
    ValueError
        A protocol value out of range, named.
    OutputTooLargeError
        When the running exponents at every QR would exceed the memory budget; raised before
        the transient is integrated.
    IntegrationError
        When the integration fails (with ``t`` and the state).
    """
    n = model.n_state
    k = _checked_protocol(n_transient_periods, n_periods, qr_every, n_exponents, n)
    capacity = _check_history(int(n_periods), int(qr_every), k)  # before the transient runs
    solver = Solver.of(solver)
    w, period, y, t, h = after_transient(model, params, y0, n_transient_periods, solver)
    t_start = t
    t_end = t_start + n_periods * period
    tangent = _unit_tangents(n, k, t_start, qr_every * period, capacity)
    run_segment(model, w, t_start, y, t_end, solver, period=period, tangent=tangent, h=h)
    rows = tangent.history[: tangent.n_history]
    times, logs = rows[:, 0], rows[:, 1:]
    elapsed = t_end - t_start
    exponents = tangent.log_r / elapsed
    stderr = batch_stderr(times, logs, n_blocks)
    order = np.argsort(exponents)[::-1]
    history = _running_averages(rows, t_start)  # rows hold the running averages from here on
    counts = {"n_transient_periods": n_transient_periods, "n_periods": n_periods, "qr_every_periods": qr_every}
    protocol = {
        **{key: int(v) for key, v in counts.items()},
        "n_blocks": int(n_blocks),
        "n_state": n,
        "solver": solver.as_dict(),
        "tangent_test": solver.tangent_test,  # the bound in effect (tangent_tol None: the method's)
    }
    mean_trace = tangent.trace_integral / elapsed
    return LyapunovSpectrum(model.name, exponents[order], stderr[order], mean_trace, history, t_start, t_end, protocol)


def _unit_tangents(n: int, k: int, qr_t0: float, qr_dt: float, capacity: int) -> Tangent:
    """``k`` tangent vectors starting as the first unit vectors, re-orthonormalised every ``qr_dt``
    from ``qr_t0``, with room for ``capacity`` rows of QR history."""
    phi = np.ascontiguousarray(np.eye(n)[:, :k])
    return Tangent(phi=phi, qr_t0=qr_t0, qr_dt=qr_dt, history=np.zeros((capacity, 1 + k)))


#: Two-trajectory estimates need the integration error far below the perturbation d0 = 1e-8.
TWO_TRAJECTORY_SOLVER = Solver("dop853", 1e-12, 1e-14)


@dataclass
class TwoTrajectoryEstimate:
    """The result of :func:`largest_exponent_two_trajectories` (``value`` and ``stderr`` in nats/s).

    Attributes
    ----------
    value : float
        The largest exponent [1/s].
    stderr : float
        Its batch-means standard error [1/s].
    logs : numpy.ndarray
        ``log(d / d0)`` per renormalisation interval.
    interval : float
        The renormalisation interval [s].
    """

    value: float  # nats/s
    stderr: float
    logs: np.ndarray  # log(d / d0) per renormalisation interval
    interval: float

    @property
    def bits_per_second(self) -> float:
        """The estimate in bits/s."""
        return self.value / LN2

    def __repr__(self) -> str:
        return (
            f"<TwoTrajectoryEstimate {self.value:+.4g} +- {self.stderr:.2g} 1/s from {len(self.logs)} intervals"
            f" of {self.interval:.6g} s>"
        )

    def _repr_html_(self) -> str:
        return summary_html(
            "TwoTrajectoryEstimate (largest exponent, Benettin et al.)",
            [
                ("lambda_1", f"{self.value:+.6g} +- {self.stderr:.3g} 1/s ({self.bits_per_second:+.4g} bit/s)"),
                ("intervals", f"{len(self.logs)} of {self.interval:.6g} s"),
                ("log(d/d0)", short_array(self.logs)),
            ],
        )


def largest_exponent_two_trajectories(
    model: Model,
    params: Mapping[str, float] | None = None,
    *,
    n_transient_periods: int = 400,
    n_periods: int = 2000,
    y0: Any = None,
    d0: float = 1e-8,
    renormalise_every: int = 1,
    n_blocks: int = 20,
    seed: int = 0,
    solver: Solver = TWO_TRAJECTORY_SOLVER,
) -> TwoTrajectoryEstimate:
    """Largest exponent from a reference and a perturbed trajectory (no Jacobian involved).

    Parameters
    ----------
    model, params, n_transient_periods, n_periods, y0
        As for :func:`lyapunov_spectrum`.
    d0
        Size of the perturbation (Euclidean norm of the raw state), restored every interval.
    renormalise_every
        Forcing periods between renormalisations.
    n_blocks
        Blocks for the batch-means standard error.
    seed
        Seed of the random perturbation direction.
    solver
        How to integrate; tight by default (rtol 1e-12) so that the integration error stays
        far below ``d0``.

    Returns
    -------
    TwoTrajectoryEstimate
        The mean of ``log(d/d0)`` per unit time, with its standard error.
    """
    w, period, y, t, h_ref = after_transient(model, params, y0, n_transient_periods, solver)
    perturbed = y + d0 * random_direction(model.n_state, seed)
    h_pert = h_ref
    interval = renormalise_every * period
    n_intervals = max(1, n_periods // renormalise_every)
    logs = np.empty(n_intervals)
    for i in range(n_intervals):
        t_next = t + interval
        ref = run_segment(model, w, t, y, t_next, solver, period=period, h=h_ref)
        pert = run_segment(model, w, t, perturbed, t_next, solver, period=period, h=h_pert)
        delta = pert.y - ref.y
        d = float(np.linalg.norm(delta))
        if not (d > 0 and math.isfinite(d)):
            raise ArithmeticError(f"two-trajectory estimate: separation became {d} at t = {t_next}")
        logs[i] = math.log(d / d0)
        y, h_ref, h_pert, t = ref.y, ref.h, pert.h, t_next
        perturbed = y + delta * (d0 / d)
    rates = logs / interval
    blocks = np.array_split(rates, n_blocks)
    block_means = np.array([b.mean() for b in blocks if len(b)])
    stderr = float(block_means.std(ddof=1) / math.sqrt(len(block_means))) if len(block_means) > 1 else math.nan
    return TwoTrajectoryEstimate(float(rates.mean()), stderr, logs, interval)
