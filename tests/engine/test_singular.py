"""Solver(singular=True): the leading non-smooth term at spring crossings, subtracted in closed form.

The coefficients b_i of ``f = ... + b_i spow(g_i, n_i)`` are checked against the vector field
itself (finite differences across the surface at two scales separate the ``|s|^n`` part from
the smooth one); the integration against an independent tight reference (without the term),
the dense output against the plain integrator's. Runs that carry tangent vectors are left to
the plain integrator (the terms act on the state only), bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from analysis.engine.integrate import Tangent, run_segment, simulate
from analysis.engine.lyapunov import lyapunov_spectrum
from analysis.engine.model import load_model
from analysis.engine.solver import Solver

REFERENCE = Solver(rtol=1e-13, atol=1e-15)


def _on_surface(model, w, t, y, i):
    """y moved along grad g_i onto g_i = 0 (Newton), and the direction d with g(y + s d) = s + O(s^2)."""
    lib = model.lib
    n, m = model.n_state, lib.hc_nswitch()
    g, grad, dgdt = np.zeros(m), np.zeros(m * n), np.zeros(m)
    for _ in range(20):
        lib.hc_switches(t, model.ptr(y), model.ptr(w), model.ptr(g))
        lib.hc_switch_gradients(t, model.ptr(y), model.ptr(w), model.ptr(grad), model.ptr(dgdt))
        row = grad[i * n : (i + 1) * n]
        y = y - g[i] * row / row.dot(row)
    return y, row / row.dot(row)


def _rhs(model, w, t, y):
    dy = np.zeros(model.n_state)
    model.lib.hc_rhs(t, model.ptr(np.ascontiguousarray(y)), model.ptr(w), model.ptr(dy))
    return dy


# exponents frozen, read at run time (quarter_car), and springs beside contacts and stops
@pytest.mark.parametrize("name", ["halfcar", "quarter_car", "halfcar_contact", "quarter_car_contact"])
def test_singular_coefficients_are_the_vector_fields_own(name):
    model = load_model(name)
    p = model.default_params()
    w = model.work(p)
    n, m = model.n_state, model.lib.hc_nswitch()
    rng = np.random.default_rng(7)
    kinds = [s["kind"] for s in model.entry["switches"]]
    t = 0.123
    for i, kind in enumerate(kinds):
        y0 = np.concatenate([rng.normal(0, 0.01, n // 2), rng.normal(0, 0.3, n // 2)])
        y, d = _on_surface(model, w, t, y0, i)
        b, expo = np.zeros(m * n), np.zeros(m)
        model.lib.hc_singular(t, model.ptr(y), model.ptr(w), model.ptr(b), model.ptr(expo))
        if kind != "spring":
            assert expo[i] == 0.0 and not b[i * n : (i + 1) * n].any()
            continue
        assert expo[i] > 1.0
        s = 1e-5

        def odd(h, y=y, d=d):
            return _rhs(model, w, t, y + h * d) - _rhs(model, w, t, y - h * d)

        estimate = (odd(2 * s) - 2 * odd(s)) / (2 * (2 ** expo[i] - 2) * s ** expo[i])
        coefficient = b[i * n : (i + 1) * n]
        assert np.abs(coefficient).max() > 0
        np.testing.assert_allclose(estimate, coefficient, rtol=2e-3, atol=2e-3 * np.abs(coefficient).max())


@pytest.fixture(scope="module")
def halfcar():
    model = load_model("halfcar")
    p = model.default_params()
    return model, p, model.work(p), model.forcing_period(p)


def test_singular_integration_converges_to_the_reference_with_fewer_evaluations(halfcar):
    model, _, w, period = halfcar
    y0 = np.zeros(model.n_state)
    ref = run_segment(model, w, 0.0, y0, 3.0, REFERENCE, period=period).y
    errors, evaluations = [], {}
    for rtol in (1e-7, 1e-9, 1e-11):
        on = run_segment(model, w, 0.0, y0, 3.0, Solver(rtol=rtol, atol=rtol * 1e-2, singular=True), period=period)
        off = run_segment(model, w, 0.0, y0, 3.0, Solver(rtol=rtol, atol=rtol * 1e-2), period=period)
        errors.append(np.abs(on.y - ref).max())
        evaluations[rtol] = (on.n_rhs, off.n_rhs)
    # it converges as the tolerance tightens, about as the plain integrator does (with the first
    # order alone, 1e-9 gave errors of a few 1e-8 here)
    assert errors[0] > errors[1] > errors[2]
    assert errors[0] < 1e-6 and errors[1] < 1e-8 and errors[2] < 2e-10
    on, off = evaluations[1e-7]
    assert on < 0.85 * off


def test_singular_error_follows_the_tolerance_nearly_as_the_plain_integrator(halfcar):
    """At rtol 1e-9 the error at 10 s stays within 4x the plain integrator's (the first order alone: 10x)."""
    model, _, _, _ = halfcar
    p = model.params(alpha=4.0)
    w, period = model.work(p), model.forcing_period(p)
    y0 = np.zeros(model.n_state)
    ref = run_segment(model, w, 0.0, y0, 10.0, REFERENCE, period=period).y
    plain, shifted = (
        np.abs(
            run_segment(model, w, 0.0, y0, 10.0, Solver(rtol=1e-9, atol=1e-11, singular=s), period=period).y - ref
        ).max()
        for s in (False, True)
    )
    assert shifted < 4 * plain


def test_singular_samples_are_the_trajectory(halfcar):
    """The dense output adds the subtracted part back: samples agree with the plain integrator's."""
    model, p, _, _ = halfcar
    tight = Solver(rtol=1e-11, atol=1e-13)
    plain = simulate(model, p, 2.0, sample_dt=1e-3, solver=tight)
    shifted = simulate(model, p, 2.0, sample_dt=1e-3, solver=tight.replace(singular=True))
    np.testing.assert_allclose(shifted.y, plain.y, rtol=0, atol=1e-8)


def test_singular_leaves_runs_with_tangent_vectors_alone(halfcar):
    """The terms act on the state only: with tangent vectors the run is the plain one, bit for bit."""
    model, p, w, period = halfcar
    n = model.n_state
    y0 = np.full(n, 0.01)

    def fundamental(solver):
        tangent = Tangent(phi=np.eye(n).copy(), qr_t0=0.0, qr_dt=np.inf, log_r=np.zeros(n))
        end = run_segment(model, w, 0.0, y0, 1.0, solver, period=period, tangent=tangent)
        return end.y, tangent.phi

    plain = fundamental(Solver(rtol=1e-9, atol=1e-11))
    shifted = fundamental(Solver(rtol=1e-9, atol=1e-11, singular=True))
    np.testing.assert_array_equal(shifted[0], plain[0])
    np.testing.assert_array_equal(shifted[1], plain[1])
    s = lyapunov_spectrum(model, p, n_transient_periods=20, n_periods=60, solver=Solver(singular=True))
    assert abs(s.exponents.sum() - s.mean_trace) <= 1e-6 * abs(s.mean_trace)


def test_singular_terms_take_the_steps_out_of_the_spring_crossings(halfcar):
    """The steps each spring crossing adds (beyond the density away from any crossing) fall."""
    from analysis.bench.steps import step_attribution

    model, p, _, _ = halfcar
    plain = step_attribution(model, p, Solver(rtol=1e-7, atol=1e-9), transient_periods=10, periods=40)
    shifted = step_attribution(model, p, Solver(rtol=1e-7, atol=1e-9, singular=True), transient_periods=10, periods=40)
    springs = plain["kind"] == "spring"
    excess = ["excess_accepted_per_period", "excess_rejected_per_period"]
    assert shifted.loc[springs, excess].to_numpy().sum() < 0.6 * plain.loc[springs, excess].to_numpy().sum()


def test_singular_terms_do_not_stall_the_tumbling_contact_car():
    """An approach term whose crossing never came once stalled this run at t = 315 s (steps of 1e-8 s)."""
    model = load_model("halfcar_contact")
    p = model.default_params()
    w, period = model.work(p), model.forcing_period(p)
    solver = Solver(rtol=1e-6, atol=1e-8, singular=True)
    end = run_segment(model, w, 0.0, np.zeros(model.n_state), 400.0, solver, period=period)
    assert end.t == pytest.approx(400.0)


def test_singular_needs_located_crossings():
    with pytest.raises(ValueError, match="singular=True needs method='dop853' or 'tsit5' with events=True"):
        Solver(method="rk4", singular=True)
    with pytest.raises(ValueError, match="singular=True needs"):
        Solver(events=False, singular=True)
