"""What kind of motion a sequence of stroboscopic states shows: period-n, chaotic, or neither."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

#: Name of the column that holds an orbit's period in forcing periods (0: none found), in every table.
ORBIT_PERIOD = "orbit_period"
#: The motion labels of :func:`classify_motion` (besides ``"period-<n>"``).
CHAOTIC = "chaotic"
UNRESOLVED = "quasi-periodic or long period"


#: :func:`period_of`'s rule for a window still approaching a period-d orbit, on a window of at
#: least :data:`APPROACH_MIN_ROWS` mismatches split into quarters: the stride-d mismatch stays
#: within :data:`APPROACH_BOUND` ``* rtol``, and the quarters' largest values shrink as a
#: geometric sequence whose limit (Aitken's delta-squared) is at most ``rtol``.
APPROACH_BOUND = 10.0
APPROACH_MIN_ROWS = 40


def period_of(samples: np.ndarray, *, max_period: int | None = None, rtol: float = 1e-3, atol: float = 0.0) -> int:
    """The period of a sequence of strobe states in forcing periods, or 0 if none is found.

    The period is the smallest n with ``y(k + n) = y(k)`` for every k (to ``rtol`` of each
    column's largest ``|y|``, and never finer than ``atol``); or a divisor d of that n when the window is still approaching a
    period-d orbit: the stride-d mismatch is small (within :data:`APPROACH_BOUND` ``* rtol``)
    and shrinks towards zero, not towards a nearby orbit: the largest values of the window's
    four quarters decrease as a geometric sequence does, and its limit (Aitken's
    delta-squared) is at most ``rtol``. Periodic orbits of the half-car attract at rates down
    to 0.02 1/s, and an approach that spirals in (complex Floquet multipliers) returns near its
    start every n periods, a multiple of d, well before it has settled to ``rtol`` at stride d:
    without the rule such a window reads as period-n (at alpha = 2 degrees, period-16 for a
    period-2 orbit). Windows shorter than :data:`APPROACH_MIN_ROWS` periods get the plain rule.

    Parameters
    ----------
    samples
        Consecutive strobe states, one per row.
    max_period
        Largest period tried (default half the number of rows).
    rtol
        Tolerance relative to each column's largest ``|value|``. The default is plotting
        resolution: after 1190 transient periods a periodic section of the half-car has
        settled to about 1e-3, not to the integration error.
    atol
        The absolute tolerance the states were integrated to: a column whose strobe values
        all lie within ``atol / rtol`` of zero is compared to ``atol``, not to ``rtol`` of
        its largest value, which is then integration error. (In a quasi-static response the
        road is at zero at every strobe time, and so are the positions, to 1e-10 of motions of
        centimetres; their stride-1 mismatch, relative to their largest value, is about 1.)

    Returns
    -------
    int
        The period in forcing periods, or 0 when no period up to ``max_period`` fits.
    """
    samples = np.asarray(samples, dtype=float)
    n_rows = len(samples)
    if n_rows < 2 or not np.all(np.isfinite(samples)):
        return 0
    scale = column_scale(np.abs(samples).max(axis=0), rtol, atol)
    limit = max_period if max_period is not None else n_rows // 2
    for n in range(1, min(limit, n_rows - 1) + 1):
        if np.all(np.abs(samples[n:] - samples[:-n]) <= rtol * scale):
            return next((d for d in range(1, n) if n % d == 0 and _approaches(samples, d, scale, rtol)), n)
    return 0


def column_scale(largest: np.ndarray, rtol: float, atol: float) -> np.ndarray:
    """What :func:`period_of` and :func:`same_orbit` measure each column's mismatch against, ``rtol`` times.

    Parameters
    ----------
    largest : numpy.ndarray
        Each column's largest ``|value|``.
    rtol : float
        The relative tolerance, > 0.
    atol : float
        The absolute tolerance the states were integrated to, >= 0: the scale is at least
        ``atol / rtol``, so that a column within that of zero is compared to ``atol``.

    Returns
    -------
    numpy.ndarray
        ``max(largest, atol / rtol) + 1e-12`` (an all-zero column matches itself).

    Raises
    ------
    ValueError
        For an ``rtol`` that is not > 0 or an ``atol`` that is not >= 0.
    """
    if not (math.isfinite(rtol) and rtol > 0):
        raise ValueError(f"rtol={rtol!r}: must be a finite number > 0")
    if not (math.isfinite(atol) and atol >= 0):
        raise ValueError(f"atol={atol!r}: must be a finite number >= 0")
    return np.maximum(largest, atol / rtol) + 1e-12


def same_orbit(a: np.ndarray, b: np.ndarray, period: int, rtol: float = 1e-3, atol: float = 0.0) -> bool:
    """Whether two windows of strobe states on period-``period`` orbits are on the same orbit.

    The last ``period`` states of each, those of ``b`` cyclically shifted (two runs may enter one
    orbit at different points of its cycle), agree to :data:`APPROACH_BOUND` ``* rtol`` of each
    column's largest ``|value|`` over both windows (never finer than ``atol``, as in
    :func:`period_of`): the looser tolerance of a window that :func:`period_of` found still
    approaching its orbit.

    Parameters
    ----------
    a, b
        Consecutive strobe states, one per row, each ending on a period-``period`` orbit.
    period
        The orbits' period in forcing periods (at least 1, at most either window's length).
    rtol, atol
        :func:`period_of`'s tolerances.

    Returns
    -------
    bool
        True when some cyclic shift brings them together.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = column_scale(np.maximum(np.abs(a).max(axis=0), np.abs(b).max(axis=0)), rtol, atol)
    a, b = a[-period:], b[-period:]
    return any(
        float(np.max(np.abs(a - np.roll(b, shift, axis=0)) / scale)) <= APPROACH_BOUND * rtol for shift in range(period)
    )


def _approaches(samples: np.ndarray, d: int, scale: np.ndarray, rtol: float) -> bool:
    """Whether the stride-d mismatch is small and shrinking to zero along the window (:func:`period_of`'s rule)."""
    mismatch = (np.abs(samples[d:] - samples[:-d]) / scale).max(axis=1)
    if len(mismatch) < APPROACH_MIN_ROWS:
        return False
    q = [float(part.max()) for part in np.array_split(mismatch, 4)]
    small = max(q) <= APPROACH_BOUND * rtol
    return small and _aitken_limit(q) <= rtol


def _aitken_limit(q: list[float]) -> float:
    """The limit of a geometrically converging sequence from its last three terms; its last term otherwise."""
    step, previous = q[3] - q[2], q[2] - q[1]
    curvature = step - previous
    if not (step <= 0 and previous <= 0 and curvature > 0):  # not decreasing and slowing down as a geometric sequence
        return q[3]
    return q[3] - step * step / curvature


def classify_motion(period: int, lambda1: float, stderr: float) -> str:
    """``"period-<n>"``, ``"chaotic"`` (lambda_1 above three standard errors), or unresolved.

    Parameters
    ----------
    period
        The period from :func:`period_of` (0: none found).
    lambda1, stderr
        The largest Lyapunov exponent and its standard error [1/s].

    Returns
    -------
    str
        The label.
    """
    if period > 0:
        return f"period-{period}"
    if np.isfinite(lambda1) and lambda1 > 3 * stderr:
        return CHAOTIC
    return UNRESOLVED


#: The rule of :func:`protocol_shortfalls`: a study's transient must last this many relaxation
#: times, and its measured window at least this many, before its claim (lambda_1, a period, a
#: motion label) is about the motion rather than about the transient from rest.
PROTOCOL_RULE = {"transient_relaxation_times": 5.0, "window_relaxation_times": 1.0}


def relaxation_time(model: Any, params: Mapping[str, float] | None = None) -> float:
    """The slowest decay time of the model's linearisation at rest: ``1 / min |Re lambda|`` [s].

    The eigenvalues are those of the Jacobian at the zero state (the static equilibrium) and
    t = 0; eigenvalues with no decay are left out: ``Re lambda = 0`` (an undamped direction),
    and eigenvalues zero within rounding, ``|lambda| <= 10 sqrt(eps) max |lambda|``. A body
    with no restoring force (a wheel off the road at t = 0, as the contact car's is when the
    road starts below its tyre) has a defective zero eigenvalue, and rounding errors of order
    ``eps max |lambda|^2`` in the cancelling stiffness terms split it into ``+-sqrt`` of
    that: it would otherwise read as a decay time of 1e6 s or more. A slow decay of a mode
    that oscillates (``|lambda|`` not small) is kept, however stiff the rest of the model. A
    transient from rest shrinks like ``exp(-t / tau)`` at best.

    Parameters
    ----------
    model : Model
        The model.
    params : mapping of str to float, optional
        Its parameters (None: the defaults).

    Returns
    -------
    float
        ``tau`` [s] (``nan`` when no eigenvalue decays).
    """
    eigenvalues = np.linalg.eigvals(model.jacobian(0.0, np.zeros(model.n_state), params))
    eigenvalues = eigenvalues[np.isfinite(eigenvalues)]
    zero = 10.0 * math.sqrt(np.finfo(float).eps) * float(np.abs(eigenvalues).max(initial=0.0))
    rates = np.abs(eigenvalues.real)[np.abs(eigenvalues) > zero]
    rates = rates[rates > 1e-12]
    return float(1.0 / rates.min()) if rates.size else float("nan")


def protocol_shortfalls(
    model: Any,
    params: Mapping[str, float],
    *,
    transient_s: float,
    window_s: float,
    rule: Mapping[str, float] = PROTOCOL_RULE,
) -> list[str]:
    """What falls short of :data:`PROTOCOL_RULE` for one parameter set ([] when nothing does).

    Parameters
    ----------
    model : Model
        The model.
    params : mapping of str to float
        Its parameters.
    transient_s : float
        The physical time discarded before measuring [s].
    window_s : float
        The physical time measured (averaged over) [s].
    rule : mapping, optional
        ``transient_relaxation_times`` and ``window_relaxation_times``.

    Returns
    -------
    list of str
        One phrase per shortfall, with the numbers.
    """
    tau = relaxation_time(model, params)
    if not np.isfinite(tau):
        return []
    short = []
    need = rule["transient_relaxation_times"] * tau
    if transient_s < need:
        short.append(
            f"the transient is {_seconds(transient_s)}, under {rule['transient_relaxation_times']:g} tau = {_seconds(need)}"
        )
    need = rule["window_relaxation_times"] * tau
    if window_s < need:
        short.append(
            f"the measured window is {_seconds(window_s)}, under {rule['window_relaxation_times']:g} tau = {_seconds(need)}"
        )
    return short


def _seconds(value: float) -> str:
    return f"{value * 1e3:.3g} ms" if abs(value) < 1 else f"{value:.3g} s"
