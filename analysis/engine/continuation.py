"""Periodic orbits: shooting, pseudo-arclength continuation, Floquet multipliers, bifurcations.

A periodic orbit of period ``m T`` (``T`` the forcing period, ``m = 1, 2, ...``) is a zero of
``F(y0, p) = y(m T; y0, p) - y0``. :func:`solve_orbit` finds it by Newton's method with the
exact derivative ``dF/dy0 = M - I``, ``M`` the monodromy matrix integrated with the generated
Jacobian in C (the variational equations of :mod:`analysis.engine.lyapunov`, without
re-orthonormalisation). :func:`continue_branch` follows a branch in one parameter by
pseudo-arclength continuation (predictor along the tangent, Newton corrector on the extended
system with the arclength condition, step control by the corrector's iteration count), so it
passes folds. Along the branch the Floquet multipliers (eigenvalues of ``M``) give stability
and three test functions locate the codimension-one bifurcations by bisection on the arclength:

* fold (saddle-node, a multiplier through +1): the parameter component of the tangent changes sign;
* period doubling (a multiplier through -1): ``det(M + I)`` changes sign;
* Neimark-Sacker (a complex pair through the unit circle): the number of complex multipliers
  outside it changes.

:func:`switch_period_doubling` starts the period-``2m`` branch from a period-doubling point
along the multiplier's eigenvector.

Non-smoothness. The damper branches and the spring zero crossings make the flow only piecewise
smooth, but the vector field is continuous across them, so the flow map is C^1 in the initial
state wherever the orbit crosses the switching surfaces transversally: the monodromy from the
one-sided Jacobian is then the exact derivative and Newton converges quadratically (the DOP853
integration locates every crossing, so each step sees one smooth piece). Where an orbit grazes a
surface (touches it tangentially) the derivative jumps and Newton may stall; the corrector then
shrinks the step, and a branch that cannot be continued ends with the reason recorded.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .display import short_array, summary_html
from .integrate import Grid, IntegrationError, Tangent, run_segment
from .model import Model, ParameterError
from .orbits import ORBIT_PERIOD
from .solver import Solver
from .tables import COMMON, COUNT, SOLVED, Column

#: Shooting tolerances: tight, because F is a difference of nearly equal states.
SHOOTING = Solver("dop853", 1e-11, 1e-13)


class ContinuationError(RuntimeError):
    """Newton did not converge, or a branch could not be started."""


#: What makes a corrector step fail (and the step size shrink) rather than the continuation stop.
STEP_FAILURES = (ContinuationError, IntegrationError, ParameterError, np.linalg.LinAlgError)


@dataclass
class Orbit:
    """A periodic orbit: its state at the strobe phase, period in forcing periods, monodromy.

    Attributes
    ----------
    value : float
        The continuation parameter's value (NaN when solved at fixed parameters without one).
    y0 : numpy.ndarray
        The state at the strobe phase (t = 0 modulo the forcing period).
    periods : int
        The period in forcing periods, ``m``.
    monodromy : numpy.ndarray
        ``M = d y(m T) / d y0``, shape ``(n, n)``.
    amplitude : numpy.ndarray
        ``max |y_i|`` over the orbit, per state.
    newton_iterations : int
        Newton iterations that found it.
    residual : float
        ``max |y(m T) - y0|`` at the solution.
    residuals : list of float
        The residual of each Newton iteration of :func:`solve_orbit`.
    """

    value: float
    y0: np.ndarray
    periods: int
    monodromy: np.ndarray
    amplitude: np.ndarray  # max |y_i| over the orbit
    newton_iterations: int = 0
    residual: float = 0.0
    residuals: list[float] = field(default_factory=list)  # of solve_orbit's Newton iterations

    @property
    def multipliers(self) -> np.ndarray:
        """The Floquet multipliers (eigenvalues of the monodromy), largest modulus first."""
        mu = np.linalg.eigvals(self.monodromy)
        return mu[np.argsort(-np.abs(mu))]

    @property
    def max_multiplier(self) -> float:
        """The largest modulus of the multipliers."""
        return float(np.max(np.abs(self.multipliers)))

    @property
    def stable(self) -> bool:
        """Whether every multiplier lies inside the unit circle."""
        return self.max_multiplier < 1.0

    def __repr__(self) -> str:
        kind = "stable" if self.stable else "unstable"
        return (
            f"<Orbit period {self.periods} at {self.value:.6g}, {kind} (max |mu| {self.max_multiplier:.4g}),"
            f" residual {self.residual:.1e}>"
        )

    def _repr_html_(self) -> str:
        return summary_html(
            f"Orbit of period {self.periods}",
            [
                ("parameter value", f"{self.value:.8g}"),
                ("stable", f"{self.stable} (max |mu| = {self.max_multiplier:.6g})"),
                ("Floquet multipliers", short_array(self.multipliers, shown=len(self.y0))),
                ("y0", short_array(self.y0, shown=len(self.y0))),
                ("Newton", f"{self.newton_iterations} iterations, residual {self.residual:.2e}"),
            ],
        )


@dataclass
class Bifurcation:
    """A bifurcation located on a branch.

    Attributes
    ----------
    kind : str
        ``"fold"``, ``"period-doubling"`` or ``"neimark-sacker"``.
    value : float
        The parameter value at the bifurcation.
    orbit : Orbit
        The orbit at the bifurcation.
    index : int
        It lies between orbits ``index`` and ``index + 1`` of its branch.
    """

    kind: str  # "fold", "period-doubling", "neimark-sacker"
    value: float
    orbit: Orbit
    index: int  # between orbits index and index + 1 of its branch

    @property
    def multiplier(self) -> complex:
        """The critical multiplier: nearest +1 (fold), -1 (period doubling) or the unit circle."""
        mu = self.orbit.multipliers
        target = {"fold": 1.0, "period-doubling": -1.0}.get(self.kind)
        if target is None:  # the complex pair nearest the unit circle
            pair = mu[np.abs(mu.imag) > 1e-9]
            return complex(pair[np.argmin(np.abs(np.abs(pair) - 1))]) if pair.size else complex("nan")
        return complex(mu[np.argmin(np.abs(mu - target))])

    def __repr__(self) -> str:
        return f"<Bifurcation {self.kind} at {self.value:.6g} (multiplier {self.multiplier:.4g}), orbit period {self.orbit.periods}>"


@dataclass
class Branch:
    """A branch of periodic orbits in one parameter.

    Attributes
    ----------
    param : str
        The continuation parameter.
    periods : int
        The orbits' period in forcing periods.
    orbits : list of Orbit
        The orbits in arclength order.
    bifurcations : list of Bifurcation
        The bifurcations located between them.
    end_reason : str
        Why the continuation stopped (left the interval, closed a loop, ...).
    """

    param: str
    periods: int
    orbits: list[Orbit] = field(default_factory=list)
    bifurcations: list[Bifurcation] = field(default_factory=list)
    end_reason: str = ""

    def __repr__(self) -> str:
        values = [o.value for o in self.orbits]
        span = f"{min(values):.6g} ... {max(values):.6g}" if values else "empty"
        kinds = ", ".join(f"{b.kind} {b.value:.4g}" for b in self.bifurcations[:3])
        more = ", ..." if len(self.bifurcations) > 3 else ""
        return (
            f"<Branch period {self.periods} in {self.param} = {span}: {len(self.orbits)} orbits,"
            f" {len(self.bifurcations)} bifurcations{' (' + kinds + more + ')' if kinds else ''}>"
        )

    def _repr_html_(self) -> str:
        values = [o.value for o in self.orbits]
        stable = sum(o.stable for o in self.orbits)
        return summary_html(
            f"Branch of period-{self.periods} orbits in {self.param}",
            [
                ("orbits", f"{len(self.orbits)} ({stable} stable)"),
                (self.param, f"{min(values):.6g} ... {max(values):.6g}" if values else "empty"),
                ("bifurcations", "; ".join(f"{b.kind} at {b.value:.6g}" for b in self.bifurcations) or "none"),
                ("ended", self.end_reason or "-"),
            ],
        )


# ------------------------------------------------------------------ shooting


def shoot(
    model: Model,
    params: Mapping[str, float],
    y0: np.ndarray,
    periods: int,
    *,
    monodromy: bool = True,
    solver: Solver = SHOOTING,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """``y(m T)``, the monodromy ``M`` (or None) and ``max |y_i|`` over [0, m T] from ``y0``.

    Parameters
    ----------
    model : Model
        The model.
    params : mapping of str to float
        Its complete parameters.
    y0 : numpy.ndarray
        Initial state at t = 0.
    periods : int
        Integrate over ``periods`` forcing periods.
    monodromy : bool, optional
        Also integrate the variational equations for ``M`` (default True).
    solver : Solver, optional
        Integration settings (default :data:`SHOOTING`).

    Returns
    -------
    y_end : numpy.ndarray
        The state at ``t = periods T``.
    monodromy : numpy.ndarray or None
        ``d y_end / d y0``, or None when not asked for.
    amplitude : numpy.ndarray
        ``max |y_i|`` over the interval, per state.
    """
    w = model.work(params)
    period = model.forcing_period(params)
    n = model.n_state
    grid = Grid(0.0, period / 64, 64 * periods + 1)
    tangent = Tangent(phi=np.eye(n), qr_t0=0.0, qr_dt=math.inf, history=np.zeros((1, n + 1))) if monodromy else None
    seg = run_segment(
        model,
        w,
        0.0,
        np.asarray(y0, dtype=float),
        periods * period,
        solver,
        period=period,
        maxgrid=grid,
        tangent=tangent,
    )
    return seg.y, (tangent.phi.copy() if tangent is not None else None), seg.maxabs.copy()


def minimal_period(
    model: Model, params: Mapping[str, float], orbit: Orbit, rtol: float = 1e-6, *, solver: Solver = SHOOTING
) -> int:
    """The smallest divisor d of the orbit's period with y(d T) = y(0).

    A period-3 solution may be a period-1 orbit traversed three times.

    Parameters
    ----------
    model : Model
        The model.
    params : mapping of str to float
        Its parameters at the orbit.
    orbit : Orbit
        The orbit.
    rtol : float, optional
        Closure tolerance relative to the orbit's amplitude per state.
    solver : Solver, optional
        Integration settings.

    Returns
    -------
    int
        The minimal period in forcing periods.
    """
    scale = np.maximum(orbit.amplitude, 1e-3)
    for d in range(1, orbit.periods):
        if orbit.periods % d == 0:
            y_end, _, _ = shoot(model, params, orbit.y0, d, monodromy=False, solver=solver)
            if np.max(np.abs(y_end - orbit.y0) / scale) < rtol:
                return d
    return orbit.periods


def solve_orbit(
    model: Model,
    params: Mapping[str, float],
    y_guess: np.ndarray,
    periods: int = 1,
    *,
    param: str | None = None,
    tol: float = 1e-9,
    max_iter: int = 20,
    solver: Solver = SHOOTING,
) -> Orbit:
    """Newton on ``y(m T) - y = 0`` at fixed parameters.

    Parameters
    ----------
    model, params
        The model and its parameters.
    y_guess
        Initial guess of the orbit's state at the strobe phase.
    periods
        The orbit's period ``m`` in forcing periods.
    param
        The continuation parameter, whose value is recorded in the orbit.
    tol
        Convergence: ``max |y(m T) - y|`` below ``tol (1 + max |y|)``.
    max_iter
        Newton iterations before :class:`ContinuationError`.
    solver
        Integration settings of the shooting (tight by default).

    Returns
    -------
    Orbit
        The orbit with its monodromy matrix and the Newton residuals.
    """
    p = model.params(params)
    y = np.array(y_guess, dtype=float)
    history: list[float] = []
    for iteration in range(1, max_iter + 1):
        y_end, M, amp = shoot(model, p, y, periods, solver=solver)
        residual = y_end - y
        res = float(np.max(np.abs(residual)))
        history.append(res)
        if res < tol * (1.0 + float(np.max(np.abs(y)))):
            value = float(p[param]) if param else math.nan
            return Orbit(value, y, periods, M, amp, iteration, res, history)  # type: ignore[arg-type]
        try:
            step = np.linalg.solve(M - np.eye(len(y)), -residual)  # type: ignore[operator]
        except np.linalg.LinAlgError as exc:
            raise ContinuationError(f"singular Newton matrix at iteration {iteration}") from exc
        scale = 1.0 if np.max(np.abs(step)) < 0.5 else 0.5 / float(np.max(np.abs(step)))
        y = y + scale * step
    raise ContinuationError(f"Newton did not converge in {max_iter} iterations (residual {res:.2e})")


# ---------------------------------------------------------------- continuation


@dataclass
class _State:
    z: np.ndarray  # scaled (y / s_y, p / s_p)
    orbit: Orbit
    tangent: np.ndarray
    jacobian: np.ndarray  # dF/dz (n x n+1)


class _Continuer:
    """Pseudo-arclength continuation in scaled variables z = (y / s_y, p / s_p)."""

    def __init__(
        self,
        model: Model,
        base: Mapping[str, float],
        param: str,
        periods: int,
        s_y: np.ndarray,
        s_p: float,
        tol: float,
        solver: Solver = SHOOTING,
    ):
        self.model, self.base, self.param, self.periods = model, model.params(base), param, periods
        self.s_y, self.s_p, self.tol, self.solver = s_y, s_p, tol, solver
        self.n = model.n_state

    def rescale(self, state: _State) -> _State:
        """Follow the orbit's size: the state scales track its amplitudes (factor-2 hysteresis).

        Branches of this model span amplitudes from centimetres to metres; a fixed scale would
        spend the arclength on the states alone. The tangent is converted, not recomputed.
        """
        target = np.maximum(state.orbit.amplitude, 1e-3 * float(np.max(state.orbit.amplitude)))
        ratio = target / self.s_y
        if np.all((ratio < 2.0) & (ratio > 0.5)):
            return state
        n = self.n
        tangent = state.tangent.copy()
        tangent[:n] *= self.s_y / target
        tangent /= np.linalg.norm(tangent)
        z = state.z.copy()
        z[:n] *= self.s_y / target
        jac = state.jacobian.copy()
        jac[:, :n] *= (target / self.s_y)[None, :]
        self.s_y = target
        return _State(z, state.orbit, tangent, jac)

    def distance(self, a: Orbit, b: Orbit) -> float:
        """Distance of two orbits in the scaled variables of the arclength."""
        return float(np.linalg.norm(np.concatenate([(a.y0 - b.y0) / self.s_y, [(a.value - b.value) / self.s_p]])))

    def unscale(self, z: np.ndarray) -> tuple[np.ndarray, float]:
        return z[: self.n] * self.s_y, float(z[self.n] * self.s_p)

    def params(self, value: float) -> dict[str, float]:
        return {**self.base, self.param: value}

    def residual_and_jacobian(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, Orbit]:
        residual, orbit, _ = self.residual(z)
        return residual, self.jacobian(orbit, self.parameter_column(z)), orbit

    def residual(self, z: np.ndarray) -> tuple[np.ndarray, Orbit, np.ndarray]:
        """``y(m T) - y0`` at z, the orbit through it with its monodromy, and ``y(m T)`` (one shot)."""
        y, value = self.unscale(z)
        y_end, M, amp = shoot(self.model, self.params(value), y, self.periods, solver=self.solver)
        residual = y_end - y
        orbit = Orbit(value, y, self.periods, M, amp, 0, float(np.max(np.abs(residual))))  # type: ignore[arg-type]
        return residual, orbit, y_end

    def parameter_column(self, z: np.ndarray, y_end: np.ndarray | None = None) -> np.ndarray:
        """``d y(m T) / d value`` at z: by central differences (two shots without the monodromy), or
        with ``y_end`` (the shot at z) by a forward difference (one shot; error ``O(delta)``)."""
        y, value = self.unscale(z)
        delta = 1e-6 * max(abs(value), 1.0)
        plus, _, _ = shoot(self.model, self.params(value + delta), y, self.periods, monodromy=False, solver=self.solver)
        if y_end is not None:
            return (plus - y_end) / delta
        minus, _, _ = shoot(
            self.model, self.params(value - delta), y, self.periods, monodromy=False, solver=self.solver
        )
        return (plus - minus) / (2 * delta)

    def jacobian(self, orbit: Orbit, column: np.ndarray) -> np.ndarray:
        """``dF / dz`` (n x n+1) in the scaled variables, from the orbit's monodromy and the parameter column."""
        return np.hstack([(orbit.monodromy - np.eye(self.n)) * self.s_y[None, :], (column * self.s_p)[:, None]])

    def tangent(self, jac: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
        if previous is None:
            null = np.linalg.svd(jac)[2][-1]
            return null / np.linalg.norm(null)
        system = np.vstack([jac, previous[None, :]])
        rhs = np.zeros(self.n + 1)
        rhs[-1] = 1.0
        t = np.linalg.solve(system, rhs)
        return t / np.linalg.norm(t)

    def correct(
        self, z_pred: np.ndarray, direction: np.ndarray, max_iter: int = 8
    ) -> tuple[np.ndarray, Orbit, np.ndarray, int]:
        z = z_pred.copy()
        for iteration in range(1, max_iter + 1):
            residual, orbit, y_end = self.residual(z)
            y, _ = self.unscale(z)
            converged = orbit.residual < self.tol * (1.0 + float(np.max(np.abs(y)))) and iteration > 1
            # a Newton step needs the column only to O(delta); the orbit's tangent and tests, exactly
            column = self.parameter_column(z, None if converged else y_end)
            jac = self.jacobian(orbit, column)
            if converged:
                orbit.newton_iterations = iteration
                return z, orbit, jac, iteration
            system = np.vstack([jac, direction[None, :]])
            rhs = -np.concatenate([residual, [direction @ (z - z_pred)]])
            step = np.linalg.solve(system, rhs)
            if not np.all(np.isfinite(step)):
                break
            z = z + step
        raise ContinuationError("the corrector did not converge")

    def start(self, orbit: Orbit, direction: float) -> _State:
        z = np.concatenate([orbit.y0 / self.s_y, [orbit.value / self.s_p]])
        _, jac, fresh = self.residual_and_jacobian(z)
        t = self.tangent(jac, None)
        if np.sign(t[-1]) != np.sign(direction):
            t = -t
        fresh.newton_iterations = orbit.newton_iterations
        fresh.value = orbit.value  # exactly (z's scaled value need not round-trip)
        return _State(z, fresh, t, jac)


def _pd_test(orbit: Orbit) -> float:
    return float(np.linalg.det(orbit.monodromy + np.eye(len(orbit.y0))))


def _ns_count(orbit: Orbit) -> int:
    mu = orbit.multipliers
    return int(np.sum((np.abs(mu.imag) > 1e-7) & (np.abs(mu) > 1.0)))


def continue_branch(
    model: Model,
    base: Mapping[str, float],
    param: str,
    orbit: Orbit,
    *,
    bounds: tuple[float, float],
    direction: float = 1.0,
    ds: float = 0.01,
    ds_min: float = 1e-6,
    ds_max: float = 0.5,
    max_points: int = 2000,
    tol: float = 1e-9,
    locate: bool = True,
    solver: Solver = SHOOTING,
) -> Branch:
    """Follow the branch through ``orbit`` in ``param`` until it leaves ``bounds``.

    Parameters
    ----------
    model, base
        The model and the parameters held fixed.
    param
        The continuation parameter.
    orbit
        A periodic orbit on the branch (from :func:`solve_orbit`).
    bounds
        ``(lo, hi)``, holding ``orbit``. Where the branch leaves it (its newest orbit, or a fold
        on its last step, lies beyond), it ends on the orbit at the bound it crossed.
    direction
        +1 or -1: the initial direction in ``param``.
    ds, ds_min, ds_max
        Arclength step (initial, smallest, largest) in scaled units: states over the orbit's
        amplitudes (at least 1e-3 of the largest), the parameter over the width of ``bounds``.
    max_points
        Orbits on the branch before it ends.
    tol
        Newton tolerance of the corrector.
    locate
        Locate folds, period doublings and Neimark-Sacker points on the way.
    solver
        Integration settings of the shooting.

    Returns
    -------
    Branch
        Its orbits, the located bifurcations and why it ended (``end_reason``).

    Raises
    ------
    ValueError
        When ``bounds`` are not ordered or do not hold ``orbit``.
    """
    lo, hi = _checked_bounds(bounds, orbit, param)
    cont = _Continuer(model, base, param, orbit.periods, np.maximum(orbit.amplitude, 1e-3), hi - lo, tol, solver)
    state = cont.start(orbit, direction)
    branch = Branch(param, orbit.periods, [state.orbit])
    step = ds
    while len(branch.orbits) < max_points:
        z_pred = state.z + step * state.tangent
        try:
            z, new_orbit, jac, iterations = cont.correct(z_pred, state.tangent)
        except STEP_FAILURES:
            step *= 0.5
            if step < ds_min:
                return _finish(
                    cont, branch, bounds, f"step size fell below {ds_min:g} at {param} = {state.orbit.value:.6g}"
                )
            continue
        new_tangent = cont.tangent(jac, state.tangent)
        new_state = _State(z, new_orbit, new_tangent, jac)
        if locate:
            branch.bifurcations += _locate_between(cont, state, new_state, step, len(branch.orbits) - 1)
        branch.orbits.append(new_orbit)
        state = cont.rescale(new_state)
        reason = _why_it_ends(cont, branch, bounds, max(step, ds), solver)
        if reason:
            return _finish(cont, branch, bounds, reason)
        step = min(step * 1.5, ds_max) if iterations <= 3 else (step * 0.6 if iterations >= 6 else step)
    return _finish(cont, branch, bounds, f"reached {max_points} points")


def _checked_bounds(bounds: tuple[float, float], orbit: Orbit, param: str) -> tuple[float, float]:
    """``bounds`` as ``(lo, hi)``, after checking that they are ordered and hold the start."""
    lo, hi = bounds
    if not lo < hi:
        raise ValueError(f"bounds={bounds}: need lo < hi")
    if not lo <= orbit.value <= hi:
        raise ValueError(f"orbit at {param} = {orbit.value!r}: the start must lie within bounds={bounds}")
    return lo, hi


def _finish(cont: _Continuer, branch: Branch, bounds: tuple[float, float], reason: str) -> Branch:
    """The branch ended for ``reason``: on the bound if it left them, without bifurcations beyond them."""
    branch.end_reason = reason
    if _beyond(branch, bounds) is not None:
        _end_on_bound(cont, branch, bounds)
    branch.bifurcations = [b for b in branch.bifurcations if bounds[0] <= b.value <= bounds[1]]  # a step can pass one
    return branch


def _beyond(branch: Branch, bounds: tuple[float, float]) -> Orbit | None:
    """Where the last step went beyond ``bounds``: a fold located on it beyond them (the step may
    have turned there and come back inside, on the other sheet), else its orbit if beyond; or None."""
    last = len(branch.orbits) - 2
    folds = [b.orbit for b in branch.bifurcations if b.kind == "fold" and b.index == last]
    for orbit in [*folds, branch.orbits[-1]]:
        if not bounds[0] <= orbit.value <= bounds[1]:
            return orbit
    return None


def _why_it_ends(cont: _Continuer, branch: Branch, bounds: tuple[float, float], closing: float, solver: Solver) -> str:
    """Why the branch ends at its newest orbit: out of bounds, a closed loop, a collapsed doubling; or ''."""
    orbit, param = branch.orbits[-1], branch.param
    beyond = _beyond(branch, bounds)
    if beyond is not None:
        return f"left the bounds at {param} = {beyond.value:.6g}" + (" (a fold)" if beyond is not orbit else "")
    if len(branch.orbits) > 10 and cont.distance(orbit, branch.orbits[0]) < closing:
        return f"closed loop (back at its start, {param} = {orbit.value:.6g})"
    if orbit.periods > 1 and _degenerate(cont.model, cont.base, param, orbit, solver=solver):
        return f"became the period-{orbit.periods // 2} orbit at {param} = {orbit.value:.6g}"
    return ""


def _end_on_bound(cont: _Continuer, branch: Branch, bounds: tuple[float, float]) -> None:
    """Replace the branch's last orbit, past the point where its last step left ``bounds``, by the
    orbit on the bound it crossed.

    Newton at the bound's value, from the state interpolated between the last orbit inside and
    where the step went beyond the bound (:func:`_beyond`): a fold located on the step, since
    past the fold the path lies on the other sheet, else the orbit beyond. An orbit found
    farther from the last one inside than that point is not the crossing; then, or where
    Newton fails (a fold on the bound), the branch ends at its last orbit inside.
    """
    inside, far = branch.orbits[-2], _beyond(branch, bounds)
    assert far is not None
    bound = bounds[0] if far.value < bounds[0] else bounds[1]
    if math.isclose(inside.value, bound, rel_tol=1e-12, abs_tol=1e-300):  # it started on the bound
        branch.orbits.pop()
        return
    guess = inside.y0 + (bound - inside.value) / (far.value - inside.value) * (far.y0 - inside.y0)
    try:
        end = solve_orbit(
            cont.model, cont.params(bound), guess, cont.periods, param=cont.param, tol=cont.tol, solver=cont.solver
        )
    except STEP_FAILURES:  # e.g. a bound the parameter may not take (f = 0)
        end = None
    if end is not None and cont.distance(end, inside) <= cont.distance(far, inside):
        branch.orbits[-1] = end
        branch.end_reason += f"; it ends on the bound, {cont.param} = {bound:.6g}"
    else:
        branch.orbits.pop()
        branch.end_reason += (
            f"; no orbit found on the bound {cont.param} = {bound:.6g}, so it ends at the last orbit inside"
        )


def _degenerate(
    model: Model, base: Mapping[str, float], param: str, orbit: Orbit, rtol: float = 1e-4, *, solver: Solver = SHOOTING
) -> bool:
    """A period-2m orbit that has shrunk onto a period-m orbit (at a period doubling)."""
    if orbit.periods % 2:
        return False
    p = {**model.params(base), param: orbit.value}
    half, _, _ = shoot(model, p, orbit.y0, orbit.periods // 2, monodromy=False, solver=solver)
    return bool(np.max(np.abs(half - orbit.y0) / np.maximum(orbit.amplitude, 1e-3)) < rtol)


def _locate_between(cont: _Continuer, a: _State, b: _State, step: float, index: int) -> list[Bifurcation]:
    """Bisection on the arclength for each test function that changes sign between a and b."""
    tests = {
        "fold": lambda s: s.tangent[-1],
        "period-doubling": lambda s: _pd_test(s.orbit),
        "neimark-sacker": lambda s: _ns_count(s.orbit) - _ns_count(a.orbit) - 0.5,
    }
    found = []
    for kind, test in tests.items():
        ga, gb = test(a), test(b)
        if kind == "neimark-sacker":
            if _ns_count(a.orbit) == _ns_count(b.orbit):
                continue
        elif not (np.sign(ga) != np.sign(gb) and ga != 0):
            continue
        lo_t, hi_t, best = 0.0, 1.0, b
        for _ in range(30):
            mid = 0.5 * (lo_t + hi_t)
            try:
                z, orbit, jac, _ = cont.correct(a.z + mid * step * a.tangent, a.tangent)
            except STEP_FAILURES:
                break
            s = _State(z, orbit, cont.tangent(jac, a.tangent), jac)
            if np.sign(test(s)) == np.sign(ga):
                lo_t = mid
            else:
                hi_t, best = mid, s
            if abs(b.orbit.value - a.orbit.value) * (hi_t - lo_t) < 1e-7 * max(1.0, abs(b.orbit.value)):
                break
        bifurcation = Bifurcation(kind, best.orbit.value, best.orbit, index)
        if kind == "neimark-sacker":
            mu = bifurcation.multiplier
            # a complex pair through the circle away from the real axis (not two real multipliers
            # meeting near +1 or -1, which happens next to folds and period doublings)
            if not (
                np.isfinite(mu.real)
                and abs(np.angle(mu)) > 0.05
                and abs(abs(np.angle(mu)) - np.pi) > 0.05
                and abs(abs(mu) - 1) < 1e-2
            ):
                continue
        found.append(bifurcation)
    return found


def switch_period_doubling(
    model: Model,
    base: Mapping[str, float],
    param: str,
    bifurcation: Bifurcation,
    *,
    steps: tuple[float, ...] = (0.02, 0.05, 0.1, 0.2),
    solver: Solver = SHOOTING,
) -> Orbit | None:
    """The first orbit of the period-2m branch born at a period-doubling point.

    At the period doubling the period-2m problem has a branch point: the period-m orbit (counted
    twice) crosses the new branch there, which leaves it along the eigenvector v of the multiplier
    -1 with no change of the parameter. A predictor along (v, 0) and the pseudo-arclength corrector
    land on the new branch, on whichever side of the point it lies (sub- or supercritical).

    Parameters
    ----------
    model : Model
        The model.
    base : mapping of str to float
        The other parameters.
    param : str
        The continuation parameter.
    bifurcation : Bifurcation
        A period-doubling point (``kind == "period-doubling"``).
    steps : tuple of float, optional
        Predictor step lengths tried in turn, each on both sides.
    solver : Solver, optional
        Integration settings.

    Returns
    -------
    Orbit or None
        The first orbit of the period-2m branch, or None when no step lands on one.
    """
    orbit = bifurcation.orbit
    mu, vectors = np.linalg.eig(orbit.monodromy)
    v = np.real(vectors[:, np.argmin(np.abs(mu + 1))])
    base_p = {**model.params(base), param: orbit.value}
    s_y = np.maximum(orbit.amplitude, 1e-3 * float(np.max(orbit.amplitude)))
    cont = _Continuer(model, base_p, param, 2 * orbit.periods, s_y, max(abs(orbit.value), 1.0), 1e-9, solver)
    direction = np.concatenate([v / s_y, [0.0]])
    direction /= np.linalg.norm(direction)
    z0 = np.concatenate([orbit.y0 / s_y, [orbit.value / cont.s_p]])
    for ds in steps:
        for sign in (1.0, -1.0):
            try:
                _, candidate, _, _ = cont.correct(z0 + sign * ds * direction, sign * direction)
            except STEP_FAILURES:
                continue
            # a genuine period-2m orbit, not the period-m orbit counted twice
            p = {**base_p, param: candidate.value}
            half, _, _ = shoot(model, p, candidate.y0, orbit.periods, monodromy=False, solver=solver)
            if np.max(np.abs(half - candidate.y0) / np.maximum(candidate.amplitude, 1e-3)) > 1e-4:
                return candidate
    return None


def summary_columns(model: Model, param: str, coordinates: tuple[str, ...]) -> dict[str, Column]:
    """The columns of :func:`summary_rows`, with their units and descriptions.

    Parameters
    ----------
    model : Model
        The model.
    param : str
        The continuation parameter.
    coordinates : tuple of str
        The states whose amplitudes are columns.

    Returns
    -------
    dict of str to Column
        By column name.
    """
    columns = {
        "branch": Column("-", "the branch's label (P<period>-<number><direction from its seed>)"),
        ORBIT_PERIOD: COMMON[ORBIT_PERIOD],
        "point": Column("1", "the row's position along its branch (bifurcation rows between their neighbours)", COUNT),
        "value": Column(model.parameter(param).unit or "1", f"{param} at the orbit", SOLVED, param),
    }
    for c in coordinates:
        columns[c] = Column(model.unit(c), f"max |{c}| over the orbit", SOLVED, f"max |{c}|")
    columns.update(
        {
            "stable": Column("-", "whether every Floquet multiplier lies inside the unit circle"),
            "max_abs_multiplier": Column("1", "the largest modulus of the Floquet multipliers", SOLVED, "max |mu|"),
            "bifurcation": Column(
                "-", "fold, period-doubling or neimark-sacker on a bifurcation row; empty on an orbit"
            ),
        }
    )
    for j in range(1, model.n_state + 1):
        columns[f"mu{j}_re"] = Column(
            "1", f"real part of Floquet multiplier {j} (numbered by decreasing modulus)", SOLVED
        )
        columns[f"mu{j}_im"] = Column("1", f"imaginary part of Floquet multiplier {j}", SOLVED)
    return columns


def summary_rows(
    branch: Branch, label: str, coordinates: tuple[str, ...], state_names: tuple[str, ...]
) -> list[dict[str, Any]]:
    """Tidy rows: one per orbit, and one per located bifurcation (with its label).

    Parameters
    ----------
    branch : Branch
        The branch.
    label : str
        The branch's label in the ``branch`` column.
    coordinates : tuple of str
        The states whose amplitudes become columns.
    state_names : tuple of str
        The model's state names (to index the amplitudes).

    Returns
    -------
    list of dict
        Rows with ``branch, orbit_period, point, value``, the amplitudes, ``stable,
        max_abs_multiplier, bifurcation`` and each multiplier's real and imaginary parts.
    """
    index = {name: i for i, name in enumerate(state_names)}
    rows = []
    entries: list[tuple[Orbit, str]] = []
    for i, orbit in enumerate(branch.orbits):
        entries.append((orbit, ""))
        entries += [(b.orbit, b.kind) for b in branch.bifurcations if b.index == i]
    for k, (orbit, kind) in enumerate(entries):
        mu = orbit.multipliers
        row: dict[str, Any] = {"branch": label, ORBIT_PERIOD: orbit.periods, "point": k, "value": orbit.value}
        for c in coordinates:
            row[c] = float(orbit.amplitude[index[c]])
        row.update({"stable": orbit.stable, "max_abs_multiplier": orbit.max_multiplier, "bifurcation": kind})
        for j, m in enumerate(mu, start=1):
            row[f"mu{j}_re"] = float(m.real)
            row[f"mu{j}_im"] = float(m.imag)
        rows.append(row)
    return rows
