"""analysis.engine.continuation: shooting, Floquet multipliers, folds against harmonic balance and sweeps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.engine.branches import periodic_branches
from analysis.engine.continuation import continue_branch, shoot, solve_orbit, switch_period_doubling
from analysis.engine.integrate import Grid, Tangent, poincare, run_segment
from analysis.engine.orbits import period_of
from analysis.engine.solver import Solver

# A weakly nonlinear forced Duffing oscillator x'' + c x' + k1 x + k3 x^3 = F cos(w t).
DUFFING = {"c": 0.05, "k1": 1.0, "k3": 0.04, "F": 0.1}


def harmonic_balance_folds(c, k1, k3, F):
    """Fold frequencies of the first-order harmonic balance x = X cos(w t - phi):
    [(k1 - w^2) X + 3/4 k3 X^3]^2 + (c w X)^2 = F^2 (Nayfeh & Mook, Nonlinear Oscillations,
    Wiley 1979, Sec. 4.1). On the resonance curve's upper branch w(X) the folds are the local
    extrema of w; found on a fine grid in X."""
    X = np.linspace(0.2, 3.0, 400001)
    b = 0.75 * k3 * X**3
    A, B, C = X * X, -2 * X * (k1 * X + b) + (c * X) ** 2, (k1 * X + b) ** 2 - F * F
    disc = B * B - 4 * A * C
    with np.errstate(invalid="ignore"):
        w = np.sqrt((-B + np.sqrt(disc)) / (2 * A))
    ok = np.isfinite(w)
    X, w = X[ok], w[ok]
    dw = np.diff(w)
    extrema = np.nonzero(np.sign(dw[1:]) != np.sign(dw[:-1]))[0] + 1
    return sorted(w[extrema]), X[extrema]


@pytest.fixture(scope="module")
def duffing_branch(models):
    model = models["duffing"]
    base = model.params(DUFFING, w=0.8)
    seed = solve_orbit(model, base, poincare(model, base, 100, 1).y[-1], 1, param="w")
    return model, continue_branch(model, base, "w", seed, bounds=(0.8, 1.3))


def test_duffing_folds_match_harmonic_balance(duffing_branch):
    """The harmonic balance neglects the third harmonic, whose amplitude relative to the first is
    about k3 X^2 / (4 (9 w^2 - k1)) = 0.4 % at the folds (X <= 1.9); its effect on the fold
    frequencies is of the order of that times the nonlinear frequency shift (0.05), 2e-4:
    tolerance 5e-4."""
    _, branch = duffing_branch
    folds = sorted(b.value for b in branch.bifurcations if b.kind == "fold")
    expected, _ = harmonic_balance_folds(**DUFFING)
    assert len(folds) == 2 and len(expected) == 2
    assert folds == pytest.approx(expected, abs=5e-4)
    # between the folds the middle branch is unstable (a multiplier beyond +1), outside it is stable
    middle = [o for o in branch.orbits if folds[0] < o.value < folds[1]]
    assert any(not o.stable for o in middle) and all(o.stable for o in branch.orbits if o.value < folds[0] - 0.01)


def test_a_branch_that_leaves_its_bounds_ends_with_the_orbit_on_the_bound(duffing_branch):
    """Every orbit lies in [0.8, 1.3]; the last one is at w = 1.3 exactly, and it is the periodic
    attractor there (the only one beyond the upper fold): from rest, 300 periods reach it."""
    model, branch = duffing_branch
    values = [o.value for o in branch.orbits]
    assert min(values) >= 0.8 and max(values) <= 1.3 and values[-1] == 1.3
    assert "it ends on the bound, w = 1.3" in branch.end_reason
    end = branch.orbits[-1]
    attractor = poincare(model, model.params(DUFFING, w=1.3), 300, 1).y[-1]
    assert np.max(np.abs(end.y0 - attractor)) < 1e-6 and end.stable
    assert all(0.8 <= b.value <= 1.3 for b in branch.bifurcations)


@pytest.mark.parametrize("failure", ["ContinuationError", "ParameterError"])  # no convergence; a bound like f = 0
def test_a_branch_whose_orbit_on_the_bound_is_not_found_ends_at_its_last_orbit_inside(
    duffing_branch, monkeypatch, failure
):
    from analysis.engine import continuation

    model, whole = duffing_branch

    def no_orbit(*args, **kwargs):
        raise getattr(continuation, failure)("no orbit there")

    start = whole.orbits[-5]  # a few orbits below w = 1.3, beyond the upper fold
    monkeypatch.setattr(continuation, "solve_orbit", no_orbit)
    branch = continue_branch(model, model.params(DUFFING, w=start.value), "w", start, bounds=(0.8, 1.3))
    assert start.value < branch.orbits[-1].value < 1.3 and "no orbit found on the bound w = 1.3" in branch.end_reason


@pytest.mark.parametrize("offset", [3e-4, 1e-4, 2e-5])
def test_a_branch_that_turns_at_a_fold_beyond_its_bound_ends_on_the_sheet_it_crossed(duffing_branch, offset):
    """The upper fold lies just beyond the bound: the last step crosses the bound on the stable
    upper sheet, turns at the fold and lands on the unstable middle sheet, beyond the bound or
    (closer to the fold) back inside it. Either way the branch ends on the bound on the upper
    sheet: stable, and the orbit Newton finds there from the upper sheet's last orbit below it."""
    model, whole = duffing_branch
    fold = max((b for b in whole.bifurcations if b.kind == "fold"), key=lambda b: b.value)  # the upper of the two
    bound = fold.value - offset
    upper = [o for o in whole.orbits[: fold.index + 1] if o.value <= bound][-1]
    expected = solve_orbit(model, model.params(DUFFING, w=bound), upper.y0, 1, param="w")
    branch = continue_branch(model, model.params(DUFFING, w=0.8), "w", whole.orbits[0], bounds=(0.8, bound))
    end = branch.orbits[-1]
    assert expected.stable and end.value == bound and end.stable
    assert np.max(np.abs(end.y0 - expected.y0)) < 1e-6
    assert all(b.value <= bound for b in branch.bifurcations)


def test_a_branch_started_on_its_bound_and_leaving_it_keeps_one_orbit(duffing_branch):
    model, branch = duffing_branch
    start = branch.orbits[0]  # at w = 0.8, the lower bound
    down = continue_branch(model, model.params(DUFFING, w=0.8), "w", start, bounds=(0.8, 1.3), direction=-1.0)
    assert [o.value for o in down.orbits] == [0.8] and down.end_reason.startswith("left the bounds")
    # 0.7 / 0.6 * 0.6 is not 0.7 in floating point: the start keeps its value exactly
    base = model.params(DUFFING, w=0.7)
    seed = solve_orbit(model, base, poincare(model, base, 100, 1).y[-1], 1, param="w")
    down = continue_branch(model, base, "w", seed, bounds=(0.7, 1.3), direction=-1.0)
    assert [o.value for o in down.orbits] == [0.7]


def test_a_start_outside_the_bounds_is_refused_by_name(duffing_branch):
    model, branch = duffing_branch
    with pytest.raises(ValueError, match=r"orbit at w = 0\.8: the start must lie within bounds=\(0\.9, 1\.3\)"):
        continue_branch(model, model.params(DUFFING, w=0.8), "w", branch.orbits[0], bounds=(0.9, 1.3))


def test_periodic_branches_refuse_seeds_outside_their_interval(models):
    duffing = models["duffing"]
    with pytest.raises(ValueError, match=r"seeds at w = \[1\.5\]: they must lie in \[start, stop\] = \[0\.8, 1\.2\]"):
        periodic_branches(duffing, DUFFING, "w", 0.8, 1.2, seeds=[(1.5, (0.0, 0.0))])
    with pytest.raises(ValueError, match=r"start=1\.2, stop=0\.8: need start < stop"):
        periodic_branches(duffing, DUFFING, "w", 1.2, 0.8)


def slow_sweep(model, base, param, values, y0, periods=150):
    """Step the parameter, each step from the previous end state; max |position| over the last period
    (one column per coordinate)."""
    y, amplitudes = np.array(y0, dtype=float), []
    for v in values:
        p = model.params(base, **{param: v})
        period = model.forcing_period(p)
        w = model.work(p)
        seg = run_segment(
            model,
            w,
            0.0,
            y,
            periods * period,
            Solver(),
            period=period,
            maxgrid=Grid((periods - 1) * period, period / 64, 65),
        )
        y = seg.y
        amplitudes.append(seg.maxabs[: model.n_state // 2])
    return np.array(amplitudes)


def jump_between(values, amplitudes, ratio=1.4):
    """Midpoints of the steps where some coordinate's amplitude changes by more than ``ratio``."""
    a = np.atleast_2d(np.asarray(amplitudes).T).T
    return [
        0.5 * (values[i] + values[i + 1])
        for i in range(len(values) - 1)
        if np.any(np.maximum(a[i], a[i + 1]) > ratio * np.minimum(a[i], a[i + 1]))
    ]


def test_duffing_folds_match_a_brute_force_sweep(duffing_branch):
    model, branch = duffing_branch
    low, high = sorted(b.value for b in branch.bifurcations if b.kind == "fold")
    base = model.params(DUFFING)
    step = 0.001
    up = np.round(np.arange(high - 0.02, high + 0.02, step), 6)
    start = next(
        o for o in reversed(branch.orbits) if o.stable and o.value < up[0] and o.amplitude[0] > 1.0
    )  # large branch
    amp_up = slow_sweep(model, base, "w", up, solve_orbit(model, model.params(base, w=up[0]), start.y0, 1).y0)
    down = np.round(np.arange(low + 0.02, low - 0.02, -step), 6)
    small = solve_orbit(
        model, model.params(base, w=down[0]), poincare(model, model.params(base, w=down[0]), 300, 1).y[-1], 1
    )
    assert small.amplitude[0] < 1.0  # the small-amplitude branch
    amp_down = slow_sweep(model, base, "w", down, small.y0)
    assert jump_between(up, amp_up) == [pytest.approx(high, abs=step)]
    assert jump_between(down, amp_down) == [pytest.approx(low, abs=step)]


def test_monodromy_determinant_is_liouville(halfcar):
    """det M = exp(integral of trace J over the period): an exact invariant of the variational equations."""
    p = halfcar.params(f=2.0)
    w, period = halfcar.work(p), halfcar.forcing_period(p)
    y = poincare(halfcar, p, 200, 1).y[-1]
    tangent = Tangent(phi=np.eye(8), qr_t0=0.0, qr_dt=math.inf, history=np.zeros((1, 9)))
    run_segment(halfcar, w, 0.0, y, period, Solver("dop853", 1e-12, 1e-14), period=period, tangent=tangent)
    assert np.linalg.det(tangent.phi) == pytest.approx(math.exp(tangent.trace_integral), rel=1e-8)


def test_newton_converges_quadratically_through_the_kinks(halfcar):
    """At f = 3.0 Hz the period-1 orbit crosses both damper surfaces (and tyre D = 0) transversally:
    the flow map is C^1 there, the monodromy its exact derivative, and Newton converges fast."""
    p = halfcar.params(f=3.0)
    orbit = solve_orbit(halfcar, p, poincare(halfcar, p, 300, 1).y[-1], 1, param="f")
    # the orbit does cross the switching surfaces
    period = halfcar.forcing_period(p)
    samples = run_segment(
        halfcar, halfcar.work(p), 0.0, orbit.y0, period, Solver(), period=period, samples=Grid(0.0, period / 400, 401)
    ).samples
    g = np.empty(6)
    crossings = np.zeros(6, dtype=int)
    previous = None
    for y in samples:
        halfcar.lib.hc_switches(0.0, halfcar.ptr(np.ascontiguousarray(y)), halfcar.ptr(halfcar.work(p)), halfcar.ptr(g))
        if previous is not None:
            crossings += np.sign(g[:2].tolist() + [0] * 4) != np.sign(previous[:2].tolist() + [0] * 4)
        previous = g.copy()
    assert crossings[0] >= 2 and crossings[1] >= 2  # each damper changes branch at least twice a period
    perturbed = orbit.y0 + 1e-3 * np.abs(orbit.y0).max() * np.linspace(-1, 1, 8)
    again = solve_orbit(halfcar, p, perturbed, 1, param="f")
    r = again.residuals
    assert again.newton_iterations <= 6 and np.max(np.abs(again.y0 - orbit.y0)) < 1e-8
    assert r[2] < 1e-2 * r[1] and r[-1] < 1e-9  # faster than linear: the derivative is exact


@pytest.mark.slow
def test_halfcar_folds_match_slow_sweep_jumps(halfcar):
    """Each fold that ends a stable part of the branch is where a slow 0.01 Hz sweep jumps (within two steps)."""
    base = halfcar.params(f=2.0)
    seed = solve_orbit(halfcar, base, poincare(halfcar, base, 200, 1).y[-1], 1, param="f")
    branch = continue_branch(halfcar, base, "f", seed, bounds=(2.0, 3.9), max_points=400)
    folds = [b for b in branch.bifurcations if b.kind == "fold"]
    assert any(abs(b.value - 3.7876) < 0.01 for b in folds)  # the end of the large-amplitude branch
    checked = 0
    for fold in folds:
        i = fold.index
        before, after = branch.orbits[i], branch.orbits[i + 1]
        stable = before if before.stable else (after if after.stable else None)
        if stable is None:
            continue
        # the stable part of the branch next to the fold, and the sweep direction that meets the
        # fold coming along it: up if that part lies below the fold in f, down if above
        side = branch.orbits[: i + 1][::-1] if stable is before else branch.orbits[i + 1 :]
        segment = []
        for o in side:
            if not o.stable:
                break
            segment.append(o)
        direction = 1.0 if np.mean([o.value for o in segment]) < fold.value else -1.0
        # start 0.08 Hz before the fold, at the segment's nearest point
        begin = min(segment, key=lambda o: abs(o.value - (fold.value - direction * 0.08)))
        values = np.round(
            np.arange(round(begin.value, 2), round(fold.value, 2) + direction * 0.06, direction * 0.01), 2
        )
        amplitudes = slow_sweep(halfcar, base, "f", values, begin.y0, periods=100)
        jumps = jump_between(values, amplitudes)
        assert jumps and abs(jumps[0] - fold.value) <= 0.02, (fold.value, jumps)
        checked += 1
    assert checked >= 2


def test_period_doubling_branch_switching(halfcar):
    """At the period doubling near 5.42 Hz a genuine period-2 orbit branches off."""
    base = halfcar.params(f=5.3)
    seed = solve_orbit(halfcar, base, poincare(halfcar, base, 200, 1).y[-1], 1, param="f")
    branch = continue_branch(halfcar, base, "f", seed, bounds=(5.3, 5.5), max_points=100)
    pd = [b for b in branch.bifurcations if b.kind == "period-doubling"]
    assert len(pd) == 1 and abs(pd[0].multiplier + 1) < 1e-3
    orbit = switch_period_doubling(halfcar, base, "f", pd[0])
    assert orbit is not None and orbit.periods == 2
    p = halfcar.params(base, f=orbit.value)
    half, _, _ = shoot(halfcar, p, orbit.y0, 1, monodromy=False)
    assert np.max(np.abs(half - orbit.y0)) > 1e-4  # not the period-1 orbit counted twice
    assert period_of(poincare(halfcar, p, 4, 4, y0=orbit.y0).y, rtol=1e-6) == 2


def test_the_corrector_returns_the_exact_jacobian_at_its_orbit_with_one_forward_difference_per_step(
    duffing_branch, monkeypatch
):
    """Each Newton step costs one shot with the monodromy and one without (a forward difference in
    the parameter); the converged orbit two without (central differences), so that the returned
    Jacobian is the exact one at the returned z: its last column equals the central difference
    there, computed independently, and its first n columns ``(M - I) s_y``."""
    import analysis.engine.continuation as cont_module

    model, branch = duffing_branch
    orbit = branch.orbits[len(branch.orbits) // 2]
    cont = cont_module._Continuer(model, model.params(DUFFING), "w", 1, np.maximum(orbit.amplitude, 1e-3), 0.5, 1e-9)
    state = cont.start(orbit, +1.0)
    shots = {"M": 0, "plain": 0}
    real_shoot = cont_module.shoot

    def counted(*args, **kwargs):
        shots["M" if kwargs.get("monodromy", True) else "plain"] += 1
        return real_shoot(*args, **kwargs)

    monkeypatch.setattr(cont_module, "shoot", counted)
    z, found, jac, iterations = cont.correct(state.z + 0.02 * state.tangent, state.tangent)
    assert iterations >= 2 and shots == {"M": iterations, "plain": (iterations - 1) + 2}
    monkeypatch.setattr(cont_module, "shoot", real_shoot)
    y, value = cont.unscale(z)
    delta = 1e-6 * max(abs(value), 1.0)
    plus = shoot(model, cont.params(value + delta), y, 1, monodromy=False)[0]
    minus = shoot(model, cont.params(value - delta), y, 1, monodromy=False)[0]
    np.testing.assert_allclose(jac[:, -1], (plus - minus) / (2 * delta) * cont.s_p, rtol=1e-12, atol=0)
    monodromy = shoot(model, cont.params(value), y, 1)[1]
    np.testing.assert_allclose(jac[:, :-1], (monodromy - np.eye(len(y))) * cont.s_y[None, :], rtol=1e-12, atol=1e-15)
    assert found.value == value and np.array_equal(found.y0, y)  # the orbit is the one at z
    np.testing.assert_allclose(found.monodromy, monodromy, rtol=1e-12, atol=1e-15)
