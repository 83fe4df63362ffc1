"""The periodic branches of a model in one parameter, found from its attractors.

:func:`periodic_branches` seeds the continuation of :mod:`analysis.engine.continuation`
from the attractors (when periodic) at both ends of an interval and at given seeds,
recognises branches found twice (including the other strobe phases of a period-m orbit),
and follows the branches born at period doublings.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .continuation import (
    Branch,
    ContinuationError,
    Orbit,
    continue_branch,
    minimal_period,
    shoot,
    solve_orbit,
    switch_period_doubling,
)
from .integrate import IntegrationError, poincare
from .model import Model
from .orbits import period_of
from .solver import DEFAULT


def _on_branch(model: Model, params: Mapping[str, float], param: str, orbit: Orbit, branch: Branch) -> bool:
    """Whether ``orbit`` lies on ``branch``: Newton from the state interpolated between the two
    branch points that bracket its parameter value converges to the same orbit. A period-m orbit
    has m strobe states (y0, y(T), ...): any of them may be the one on the branch."""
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
    pieces: Sequence[tuple[str, Branch]],
    branches: Sequence[tuple[str, Branch]],
) -> bool:
    """Whether freshly continued ``pieces`` retrace a known branch: a start next to a fold can
    escape the check on the start alone, a whole branch cannot. A few interior points are tested."""
    samples = [
        o for _, piece in pieces for o in piece.orbits[len(piece.orbits) // 4 :: max(1, len(piece.orbits) // 4)]
    ][:6]
    return any(_on_branch(model, {**params, param: o.value}, param, o, b) for o in samples for _, b in branches)


def drop_branch_points(branches: Sequence[tuple[str, Branch]]) -> None:
    """Remove "folds" of period-2m branches that sit on a period doubling of a period-m branch.

    There the period-2m branch turns through its birth point, which is no fold.

    Parameters
    ----------
    branches : sequence of (str, Branch)
        Labelled branches; their ``bifurcations`` lists are filtered in place.
    """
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


def _periodic_seed(model: Model, q: Mapping[str, float], param: str, y: Any, max_period: int) -> Orbit | None:
    """The periodic orbit the motion from ``y`` settles on (its minimal period), or None if it is not periodic."""
    try:
        # Periodic orbits here attract slowly (exponents down to -0.02 1/s): settle, guess the
        # period loosely, and let Newton decide.
        section = poincare(model, q, 200, 2 * max_period + 1, y0=y).y
        m = period_of(section, max_period=max_period, rtol=1e-2, atol=DEFAULT.atol)
        if m == 0:
            return None  # not periodic here (chaotic or quasi-periodic)
        seed = solve_orbit(model, q, section[-1], m, param=param)
        d = minimal_period(model, q, seed)
        return solve_orbit(model, q, seed.y0, d, param=param) if d < m else seed
    except (ContinuationError, IntegrationError):
        return None


def _both_ways(
    model: Model,
    q: Mapping[str, float],
    param: str,
    orbit: Orbit,
    bounds: tuple[float, float],
    max_points: int,
    label: str,
) -> list[tuple[str, Branch]]:
    """The branch through ``orbit`` continued up (``label+``) and down (``label-``); once if it is a closed loop."""
    pieces = []
    for direction in (1.0, -1.0):
        piece = continue_branch(model, q, param, orbit, bounds=bounds, direction=direction, max_points=max_points)
        pieces.append((f"{label}{'+' if direction > 0 else '-'}", piece))
        if piece.end_reason.startswith("closed loop"):
            break  # the other direction is the same loop
    return pieces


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
) -> list[tuple[str, Branch]]:
    """Periodic branches in ``[start, stop]`` of ``param``.

    Branches start from the attractors at both ends and at ``seeds`` (parameter value,
    state) when they are periodic; each is continued both ways across the interval, and the
    period-doubled branches born at their period doublings are followed too (one level).

    Parameters
    ----------
    model, base
        The model and the parameters held fixed.
    param, start, stop
        The continuation parameter and its interval.
    seeds
        More starting points: (parameter value, state), e.g. the end states of a sweep.
    max_period
        Longest period (in forcing periods) looked for at a seed.
    period_doubled
        Also follow the branches born at period doublings.
    max_points
        Orbits per branch before it ends.

    Returns
    -------
    list of (str, Branch)
        Labelled branches: ``P<m>-<i>+`` / ``-`` (period m, i-th such branch, the two
        directions from its seed) and ``P<2m>-from-<label>-PD<k>+`` / ``-``.

    Raises
    ------
    ValueError
        When ``start >= stop`` or a seed lies outside ``[start, stop]``.
    """
    if not start < stop:
        raise ValueError(f"start={start}, stop={stop}: need start < stop")
    p = model.params(base)
    branches: list[tuple[str, Branch]] = []
    candidates: list[tuple[float, Any]] = [(start, None), (stop, None), *((float(v), np.asarray(y)) for v, y in seeds)]
    outside = [v for v, _ in candidates if not start <= v <= stop]
    if outside:
        raise ValueError(f"seeds at {param} = {outside[:3]}: they must lie in [start, stop] = [{start}, {stop}]")
    for value, y in candidates:
        q = {**p, param: value}
        seed = _periodic_seed(model, q, param, y, max_period)
        if seed is None or any(_on_branch(model, q, param, seed, b) for _, b in branches):
            continue
        m = seed.periods
        label = f"P{m}-{sum(1 for name, _ in branches if name.startswith(f'P{m}-') and name.endswith('+')) + 1}"
        pieces = _both_ways(model, q, param, seed, (start, stop), max_points, label)
        if not _known(model, p, param, pieces, branches):
            branches += pieces
    if period_doubled:
        for label, branch in list(branches):
            for k, bif in enumerate(b for b in branch.bifurcations if b.kind == "period-doubling"):
                orbit = switch_period_doubling(model, {**p, param: bif.value}, param, bif)
                if orbit is None or not start <= orbit.value <= stop:  # born beyond a bound: not in the interval
                    continue
                q2 = {**p, param: orbit.value}
                if any(_on_branch(model, q2, param, orbit, b) for _, b in branches):
                    continue
                doubled = f"P{orbit.periods}-from-{label}-PD{k + 1}"
                pieces = _both_ways(model, q2, param, orbit, (start, stop), max_points // 2, doubled)
                if not _known(model, p, param, pieces, branches):
                    branches += pieces
    drop_branch_points(branches)
    return branches
