"""A run measured over its last periods, cut short once it has settled on a periodic orbit.

The sweeps' protocol (the paper's) integrates ``periods`` forcing periods from rest (a frequency
response's step: from the previous step's end state) and measures the last ``keep`` of them:
their strobe states, ``max |y_i|``, and the largest Lyapunov exponent of one tangent vector
re-normalised every period. :func:`measure_window` runs it.

With ``settle`` set, the transient is one run that the integrator ends early where the strobe
states repeat with some period ``m`` (at most ``max_period``, to 1e-3 of each state's largest
value; ``run_segment(repeat=...)``), and there the run is tested for settling on a stable
periodic orbit. The next ``m`` periods are integrated with the
one-period Jacobians ``Phi_j``, and one Newton step of ``y(m T) = y(0)`` with the monodromy
``M = Phi_(m-1) ... Phi_0`` gives the run's offset from the orbit. That offset, carried by the
``Phi_j`` to the window's start, is the run's distance from the orbit there; the test passes
when it is at most ``settle`` of each state's largest value and every Floquet multiplier
(eigenvalue of ``M``) lies inside the unit circle. The orbit is then found by Newton at
:data:`FINER` times the run's tolerances, with its Jacobians, and the window is computed from it
instead of integrated:

* strobe states: the orbit's states repeated, in the window's phase;
* ``max |y_i|``: over one traversal of the orbit, on the same grid of phases;
* lambda_1: the same tangent vector (the first unit vector at the window's start) stepped by
  the ``Phi_j`` and re-normalised every period, the log of each norm summed as the integrator
  does. The Jacobians being integrated at the finer tolerances, this is closer to the protocol
  integrated at those tolerances than the protocol at the run's own is.

A test whose offset is too large for the linear prediction (above 1e-3) predicts from the
leading multiplier when the next can pass; a test whose prediction fails means the run will not
be near enough by the window, and the rest is integrated in one piece. A test's ``m`` periods
are part of the run, so nothing is integrated twice. A transient whose strobe states never
repeat (chaotic, quasi-periodic) is integrated exactly as without ``settle``, step for step.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .integrate import Grid, IntegrationError, Tangent, check_samples, initial_state, run_segment
from .lyapunov import batch_stderr
from .model import Model
from .solver import Solver

#: Blocks of lambda_1's batch-means standard error (:meth:`Window.lambda1`).
STDERR_BLOCKS = 10
#: The fewest forcing periods between two tests for a settled orbit.
MIN_WAIT = 20
#: The longest period a run can settle on (``max_period``'s bound).
MAX_PERIOD = 1000
#: A test is tried only where the strobe states repeat with period m to this (relative to amplitude).
CANDIDATE = 1e-3
#: lambda_1 leaves out the first ``ALIGN_PERIODS`` periods of the window (at most half of it): its
#: tangent vector starts as a unit displacement of the first state, in the mixed units of the
#: state, and its stretch while it turns into the flow is not a growth rate. On the half-car the
#: first period alone stretches it by about 2.8 nats (+0.04 1/s over the paper's 250-period
#: window, enough to call periodic orbits chaotic); leaving out one period still left lambda_1
#: 0.005 to 0.014 1/s high at five of six chaotic alphas of Fig. 5 against 40 000-period runs
#: (0.004 low at the sixth), and ten remove most of that (docs/methods.md).
ALIGN_PERIODS = 10
#: The orbit and its Jacobians are integrated at this factor of the run's tolerances: the window
#: applies the same Jacobians hundreds of times, so their error adds up coherently where the
#: integrated window's errors vary from period to period.
FINER = 1e-3


@dataclass
class Orbit:
    """A periodic orbit the transient settled on.

    Attributes
    ----------
    start : int
        The forcing period at whose end the passing test started (the orbit's phase: its states
        are those at the ends of periods ``start + 1``, ``start + 2``, ...).
    states : numpy.ndarray
        Its strobe states at the ends of periods ``start + 1 ... start + m``, shape ``(m, n_state)``.
    jacobians : numpy.ndarray
        The one-period Jacobians along it, ``(m, n_state, n_state)``: ``jacobians[j]`` maps a
        tangent vector over period ``start + j + 1``.
    maxabs : numpy.ndarray or None
        ``max |y_i|`` over each of its periods, ``(m, n_state)``, on the window's grid of phases.
    distance : float
        The run's predicted distance from the orbit at the window's start, relative to each
        state's largest value (at most ``settle``).
    multiplier : float
        The largest modulus of its Floquet multipliers.
    """

    start: int
    states: np.ndarray
    jacobians: np.ndarray
    maxabs: np.ndarray | None
    distance: float
    multiplier: float

    @property
    def periods(self) -> int:
        """Its period in forcing periods."""
        return len(self.states)


@dataclass
class Window:
    """What the last ``keep`` periods of a run yield.

    Attributes
    ----------
    samples : numpy.ndarray
        The strobe states at the ends of the window's periods, ``(keep, n_state)``.
    maxabs : numpy.ndarray or None
        ``max |y_i|`` over the window (with ``max_per_period``).
    log_r : float
        The tangent vector's log stretch over the window (0 without ``lyapunov``).
    history : numpy.ndarray or None
        Rows ``(t, accumulated log stretch)`` at each re-normalisation (with ``lyapunov``).
    orbit : Orbit or None
        The periodic orbit the window was computed from, or None if it was integrated.
    start, end : numpy.ndarray
        The states at the window's start (the end of the transient) and at its end: the
        integrator's own end state, or the orbit's.
    h : float
        The last step size of the integrated window, to go on from (0 when computed from the
        orbit: the next run chooses its own).
    """

    samples: np.ndarray
    maxabs: np.ndarray | None
    log_r: float
    history: np.ndarray | None
    orbit: Orbit | None
    start: np.ndarray
    end: np.ndarray
    h: float = 0.0

    def lambda1(self, period: float, n_blocks: int = STDERR_BLOCKS, align: int = ALIGN_PERIODS) -> tuple[float, float]:
        """lambda_1 over the window after its alignment periods, and its batch-means standard error [1/s].

        The first ``align`` periods of the window (at most half of it: :func:`alignment_periods`)
        turn the tangent vector into the flow; their stretch is left out, and the standard
        error's blocks start after them too.

        Parameters
        ----------
        period : float
            The forcing period [s].
        n_blocks : int
            Blocks of the standard error (:func:`analysis.engine.lyapunov.batch_stderr`).
        align : int
            The periods left out at the window's start (default :data:`ALIGN_PERIODS`).

        Returns
        -------
        tuple of float
            ``(lambda1, stderr)``. The error is NaN (and the label unresolved) when the window
            after its alignment has fewer than two re-normalisations a block: under 29 periods
            at the defaults. Fewer blocks would each hold fewer periods of anti-correlated
            stretches and few degrees of freedom, and a 3-error test on them calls noise chaotic.

        Raises
        ------
        ValueError
            When the window carried no tangent vector.
        """
        if self.history is None:
            raise ValueError("the window carried no tangent vector (lyapunov=False): no lambda_1")
        keep = len(self.samples)
        align = min(alignment_periods(keep, align), len(self.history))
        rows = self.history[_first_record(align) :]
        aligned = float(self.history[align - 1, 1]) if align else 0.0
        stderr = batch_stderr(rows[:, 0], rows[:, 1:], n_blocks)[0]
        return (self.log_r - aligned) / ((keep - align) * period), float(stderr)


def stderr_shortfall(keep: int, align: int = ALIGN_PERIODS, n_blocks: int = STDERR_BLOCKS) -> str:
    """Why a window of ``keep`` periods gives lambda_1 no standard error ("" when it gives one).

    :meth:`Window.lambda1` needs two re-normalisations a block from the last alignment period
    on (from the first, without alignment periods): 29 periods at the defaults, 20 without
    alignment. Without the error no point can be labelled chaotic (the label needs lambda_1
    above three of them).

    Parameters
    ----------
    keep : int
        The window's periods.
    align, n_blocks : int
        As in :meth:`Window.lambda1`.

    Returns
    -------
    str
        The warning, naming ``--keep`` and the fewest periods that give the error.
    """

    def records(k: int) -> int:  # the history rows lambda1 batches
        return k - _first_record(alignment_periods(k, align))

    fewest = next(k for k in range(1, 2 * (n_blocks + align) + 2) if records(k) >= 2 * n_blocks)
    if keep >= fewest:
        return ""
    after = f" after the first {alignment_periods(fewest, align)}" if align else ""
    return (
        f"--keep {keep}: lambda_1 gets no standard error from fewer than {fewest} kept periods ({n_blocks} blocks "
        f"of two re-normalisations{after}), so lambda1_stderr is empty and no point is labelled chaotic"
    )


def _first_record(align: int) -> int:
    """The first row of a window's tangent history that lambda_1's batches use: the last alignment period's
    (the stretch is counted from there), or the first when there is none."""
    return align - 1 if align else 0


def alignment_periods(keep: int, align: int = ALIGN_PERIODS) -> int:
    """The periods at the start of a window of ``keep`` that lambda_1 leaves out: ``align``, at most half of them.

    Parameters
    ----------
    keep : int
        The window's periods.
    align : int
        The periods asked for (default :data:`ALIGN_PERIODS`).

    Returns
    -------
    int
        ``align``, or half the window (rounded down) when that is fewer.

    Raises
    ------
    ValueError
        For an ``align`` that is not a whole number of periods >= 0.
    """
    if isinstance(align, bool) or not isinstance(align, numbers.Integral) or align < 0:
        raise ValueError(f"align={align!r} must be a whole number of periods >= 0")
    return min(int(align), keep // 2)


def measure_window(
    model: Model,
    params: Mapping[str, float],
    solver: Solver,
    *,
    periods: int,
    keep: int,
    y0: Any = None,
    h: float = 0.0,
    lyapunov: bool = True,
    max_per_period: int = 0,
    settle: float | None = None,
    max_period: int = 32,
) -> Window:
    """``periods`` forcing periods from ``y0`` (rest by default), measured over the last ``keep``.

    Parameters
    ----------
    model : Model
        The compiled model.
    params : mapping of str to float
        The point's full parameters.
    solver : Solver
        Integration settings.
    periods, keep : int
        Forcing periods in all, and how many of the last are measured (``1 <= keep <= periods``).
    y0 : optional
        Initial state (default: rest).
    h : float
        The first step size (0: chosen by the integrator), e.g. :attr:`Window.h` of the run
        this one continues.
    lyapunov : bool
        Carry one tangent vector over the window (lambda_1).
    max_per_period : int
        Take ``max |y_i|`` over the window on this many points a period (0: not at all).
    settle : float, optional
        Take a periodic orbit the transient settles on to this distance (relative to each
        state's amplitude) instead of integrating the rest (None: integrate everything).
    max_period : int
        The longest period looked for when settling (at least 1).

    Returns
    -------
    Window
        The window's strobe states, amplitudes and tangent stretch.
    """
    if not 1 <= keep <= periods:
        raise ValueError(f"keep={keep} must be in 1..periods ({periods})")
    check_settle(settle)
    if not 1 <= max_period <= MAX_PERIOD:
        raise ValueError(f"max_period={max_period} must be in 1..{MAX_PERIOD}")
    run = _Run(model, model.work(params), model.forcing_period(params), solver, max_per_period)
    y = initial_state(model, y0)
    first = periods - keep
    if settle is None:
        y, h = run.advance(0, y, first, h) if first > 0 else (y, h)
        return run.window(first, y, h, keep, lyapunov)
    found = _transient(run, y, first, settle, max_period, h)
    if isinstance(found, Orbit):
        return _from_orbit(run, found, first, keep, lyapunov)
    y, h = found
    return run.window(first, y, h, keep, lyapunov)


def check_window(model: Model, params: Mapping[str, float], periods: int, keep: int, settle: float | None) -> None:
    """Refuse a window whose strobe states would exceed the memory budget, before a sweep runs.

    :func:`measure_window` keeps the ``keep`` measured strobe states and, when it settles,
    the transient's too (to find the orbit it repeats). A sweep calls this once, so that
    ``--periods 1000000000000`` is one error rather than one per point.

    Parameters
    ----------
    model : Model
        The model.
    params : mapping of str to float
        Its parameters (the forcing period, for the message).
    periods, keep : int
        Forcing periods in all, and how many of the last are measured.
    settle : float or None
        As in :func:`measure_window` (None: the transient's states are not kept).

    Raises
    ------
    ValueError
        For a ``settle`` that :func:`check_settle` refuses.
    OutputTooLargeError
        Naming the memory the strobe states would take, the budget, and the periods.
    """
    check_settle(settle)
    kept = max(int(keep), int(periods) - int(keep) if settle is not None else 0)
    why = (
        "the transient's, kept to find a periodic orbit; --settle 0 integrates every period and keeps "
        "only the measured ones"
        if kept > keep
        else "the measured ones"
    )
    check_samples(model, kept, model.forcing_period(params), note=f" (periods={periods}, keep={keep}: {why})")


def check_settle(settle: float | None) -> float | None:
    """``settle`` itself, if it is None or in (0, CANDIDATE]; a ValueError naming it otherwise.

    A larger distance would take a run for settled before the linear prediction holds.

    Parameters
    ----------
    settle : float or None
        The settling distance, relative to each state's largest value.

    Returns
    -------
    float or None
        ``settle``.

    Raises
    ------
    ValueError
        Naming ``settle`` and what is allowed.
    """
    number = isinstance(settle, numbers.Real) and not isinstance(settle, bool)
    if settle is not None and not (number and 0.0 < settle <= CANDIDATE):
        raise ValueError(
            f"settle={settle!r} must be a distance in (0, {CANDIDATE:g}], or None to integrate every period"
        )
    return settle


class _Run:
    """One point's integrations: the model, its work array, the forcing period and the solver."""

    def __init__(self, model: Model, w: np.ndarray, period: float, solver: Solver, max_per_period: int):
        self.model, self.w, self.period, self.solver = model, w, period, solver
        self.max_per_period = int(max_per_period)
        adaptive = solver.method != "rk4"
        self.finer = (
            solver.replace(rtol=max(solver.rtol * FINER, 1e-13), atol=solver.atol * FINER) if adaptive else solver
        )

    def advance(self, k: int, y: np.ndarray, n: int, h: float) -> tuple[np.ndarray, float]:
        """From the end of period k over n periods: (y, h)."""
        T = self.period
        seg = run_segment(self.model, self.w, k * T, y, (k + n) * T, self.solver, period=T, h=h)
        return seg.y, seg.h

    def until_repeat(self, k: int, y: np.ndarray, n: int, h: float, max_period: int) -> tuple:
        """From the end of period k over at most n periods, ended where the strobe states repeat.

        Returns (y, h, the strobe states, their period m or 0 when they never repeated).
        """
        T = self.period
        seg = run_segment(
            self.model,
            self.w,
            k * T,
            y,
            (k + n) * T,
            self.solver,
            period=T,
            samples=Grid((k + 1) * T, T, n),
            h=h,
            repeat=(max_period, CANDIDATE),
        )
        return seg.y, seg.h, seg.samples, seg.repeated

    def maxgrid(self, k: int, n: int) -> Grid | None:
        """The max-grid over periods k+1 ... k+n (None without ``max_per_period``)."""
        m = self.max_per_period
        return Grid(k * self.period, self.period / m, m * n + 1) if m > 0 else None

    def window(self, first: int, y: np.ndarray, h: float, keep: int, lyapunov: bool) -> Window:
        """The window integrated: periods first+1 ... first+keep from y."""
        T, n = self.period, self.model.n_state
        tangent = None
        if lyapunov:
            phi = np.zeros((n, 1))
            phi[0, 0] = 1.0
            tangent = Tangent(phi=phi, qr_t0=first * T, qr_dt=T, history=np.zeros((keep + 16, 2)))
        seg = run_segment(
            self.model,
            self.w,
            first * T,
            y,
            (first + keep) * T,
            self.solver,
            period=T,
            samples=Grid((first + 1) * T, T, keep),
            maxgrid=self.maxgrid(first, keep),
            tangent=tangent,
            h=h,
        )
        maxabs = seg.maxabs if self.max_per_period > 0 else None
        if tangent is None:
            return Window(seg.samples, maxabs, 0.0, None, None, y, seg.y, seg.h)
        history = tangent.history[: tangent.n_history].copy()
        return Window(seg.samples, maxabs, float(tangent.log_r[0]), history, None, y, seg.y, seg.h)

    def traverse(self, k: int, y: np.ndarray, m: int, h: float, *, finer: bool = False) -> tuple:
        """m periods from the end of period k, with the one-period Jacobians.

        At the run's tolerances, or at :data:`FINER` times them with ``finer``; steps of at most
        1/64 of a period (the error control sees the state only, and near an equilibrium its
        steps would grow to a period, leaving the Jacobians unresolved). Returns (states,
        jacobians, max ``|y_i|`` of each period (``(m, n_state)``, or None), h).
        """
        solver = self.finer if finer else self.solver
        T, n = self.period, self.model.n_state
        if solver.max_step is None or solver.max_step > T / 64:
            solver = solver.replace(max_step=T / 64)
        states, jacobians, maxabs = np.empty((m, n)), np.empty((m, n, n)), np.zeros((m, n))
        for j in range(m):
            tangent = Tangent(phi=np.eye(n), qr_t0=0.0, qr_dt=math.inf, history=np.zeros((1, n + 1)))
            seg = run_segment(
                self.model,
                self.w,
                (k + j) * T,
                y,
                (k + j + 1) * T,
                solver,
                period=T,
                maxgrid=self.maxgrid(k + j, 1),
                tangent=tangent,
                h=h,
            )
            y, h = seg.y, seg.h
            states[j], jacobians[j], maxabs[j] = y, tangent.phi, seg.maxabs
        return states, jacobians, (maxabs if self.max_per_period > 0 else None), h


def _transient(run: _Run, y: np.ndarray, first: int, settle: float, max_period: int, h: float) -> Orbit | tuple:
    """The transient from y with first step h: the orbit it settles on, or (y, h) at the end of period ``first``.

    One run that ends early where the strobe states repeat (its steps are those of a run without
    that check, so a transient that never repeats is integrated exactly as without ``settle``);
    from there each test, the wait it asks for, and again.
    """
    k = 0
    while k < first:
        y_end, h_end, strobe, m = run.until_repeat(k, y, first - k, h, max_period)
        if m == 0:
            return y_end, h_end
        k += len(strobe)
        y, h = strobe[-1], h_end  # the state at the end of period k (dense output)
        if k + m > first:
            break
        scale = np.abs(strobe[-(2 * max_period + 1) :]).max(axis=0) + run.solver.atol
        found, wait, (states, h) = _test(run, k, y, m, h, scale, first, settle)
        if found is not None:
            return found
        y, k = states[-1], k + m
        n = int(min(wait, first - k))
        if n > 0:
            y, h = run.advance(k, y, n, h)
            k += n
    return run.advance(k, y, first - k, h) if k < first else (y, h)


def _test(
    run: _Run, k: int, y: np.ndarray, m: int, h: float, scale: np.ndarray, first: int, settle: float
) -> tuple[Orbit | None, float, tuple[np.ndarray, float]]:
    """Whether the run, at y after period k, settles on a period-m orbit by period ``first``.

    Returns the orbit (or None), the periods to wait before the next test (``inf``: no test can
    pass), and the run's own m next strobe states and step size (to go on from).
    """
    states, jacobians, _, h_after = run.traverse(k, y, m, h)
    monodromy = _product(jacobians)
    multiplier = _largest_multiplier(monodromy)
    if not multiplier < 1.0:  # unstable, or not finite: the run may still leave
        return None, 5 * MIN_WAIT, (states, h_after)
    step = _newton_step(monodromy, states[-1] - y)
    distance = float(np.max(np.abs(step) / scale))
    if distance > CANDIDATE:  # too far for the linear prediction: wait until it is near enough
        return None, _periods_until(distance, CANDIDATE, multiplier, m), (states, h_after)
    # the run's offset from the orbit, -step, carried to the window's start by the Jacobians
    offset = -step
    for j in range(first - k):
        offset = jacobians[j % m] @ offset
    predicted = float(np.max(np.abs(offset) / scale))
    if predicted > settle:
        return None, math.inf, (states, h_after)
    orbit = _refine(run, k, y + step, m, scale, settle)
    if orbit is None:
        return None, math.inf, (states, h_after)
    refined = _largest_multiplier(_product(orbit[1]))
    return Orbit(k, *orbit, distance=predicted, multiplier=refined), 0, (states, h_after)


def _largest_multiplier(monodromy: np.ndarray) -> float:
    """The largest modulus of the monodromy's eigenvalues (inf when it is not finite)."""
    if not np.all(np.isfinite(monodromy)):
        return math.inf
    return float(np.max(np.abs(np.linalg.eigvals(monodromy))))


def _newton_step(monodromy: np.ndarray, residual: np.ndarray) -> np.ndarray:
    """The Newton step of ``y(m T) - y(0) = 0``: ``-(M - I)^-1 residual``."""
    return -np.linalg.solve(monodromy - np.eye(len(residual)), residual)


def _refine(
    run: _Run, k: int, y: np.ndarray, m: int, scale: np.ndarray, settle: float, iterations: int = 4
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None] | None:
    """Newton from y at the end of period k onto the orbit: (states, jacobians, maxabs), or None.

    Integrated at :data:`FINER` times the run's tolerances. Converged when a step is at most
    ``settle`` of the scale (the integration's own noise, about rtol / (1 - multiplier), keeps
    Newton from going far below the run's tolerance); None when it is not after ``iterations``
    steps. The orbit is returned at its minimal period (a divisor of m).
    """
    for _ in range(iterations):
        try:
            states, jacobians, maxabs, _ = run.traverse(k, y, m, 0.0, finer=True)
            step = _newton_step(_product(jacobians), states[-1] - y)
        except (IntegrationError, np.linalg.LinAlgError):  # the run goes on integrating instead
            return None
        if np.max(np.abs(step) / scale) <= settle:
            d = next((d for d in range(1, m) if m % d == 0 and _closes(states[d - 1], y, scale, settle)), m)
            return states[:d], jacobians[:d], (maxabs[:d] if maxabs is not None else None)
        y = y + step
    return None


def _closes(a: np.ndarray, b: np.ndarray, scale: np.ndarray, settle: float) -> bool:
    """Whether two states agree to a few ``settle`` of the scale (a period-d orbit within a period-m one)."""
    return bool(np.max(np.abs(a - b) / scale) <= min(10 * settle, CANDIDATE))


def _product(jacobians: np.ndarray) -> np.ndarray:
    """``jacobians[m-1] @ ... @ jacobians[0]``: the monodromy over the orbit's m periods."""
    monodromy = np.eye(jacobians.shape[1])
    for phi in jacobians:
        monodromy = phi @ monodromy
    return monodromy


def _periods_until(distance: float, target: float, multiplier: float, m: int) -> int:
    """Forcing periods until a distance shrinking by ``multiplier`` every m periods is below ``target``."""
    if not (np.isfinite(distance) and 0.0 < multiplier < 1.0) or distance <= target:
        return MIN_WAIT
    return max(MIN_WAIT, math.ceil(m * math.log(target / distance) / math.log(multiplier)))


def _from_orbit(run: _Run, orbit: Orbit, first: int, keep: int, lyapunov: bool) -> Window:
    """The window of periods first+1 ... first+keep on the orbit, not integrated."""
    m = orbit.periods
    phase = (first - orbit.start) % m  # the orbit's index of the window's first period
    index = (phase + np.arange(keep)) % m
    samples = orbit.states[index]
    maxabs = orbit.maxabs[np.unique(index)].max(axis=0) if orbit.maxabs is not None else None
    start = orbit.states[(phase - 1) % m]  # the state at the end of period `first`
    if not lyapunov:
        return Window(samples, maxabs, 0.0, None, orbit, start, samples[-1])
    v = np.zeros(run.model.n_state)
    v[0] = 1.0
    logs = np.empty(keep)
    for i, j in enumerate(index):
        v = orbit.jacobians[j] @ v
        norm = float(np.linalg.norm(v))
        logs[i] = math.log(norm)
        v /= norm
    times = (first + 1 + np.arange(keep)) * run.period
    history = np.column_stack([times, np.cumsum(logs)])
    return Window(samples, maxabs, float(history[-1, 1]), history, orbit, start, samples[-1])
