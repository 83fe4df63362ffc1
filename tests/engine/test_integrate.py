"""analysis.engine.integrate: orders of convergence, agreement with SciPy, dense output, error paths."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from analysis.engine.integrate import Grid, IntegrationError, poincare, run_segment, simulate
from analysis.engine.solver import Solver

T_DUFFING = 2 * math.pi


def compiled_rhs(model, w):
    out = np.empty(model.n_state)

    def f(t, y):
        y = np.ascontiguousarray(y, dtype=float)
        model.lib.hc_rhs(t, model.ptr(y), model.ptr(w), model.ptr(out))
        return out.copy()

    return f


def observed_orders(errors, ratio=2.0):
    return [math.log(errors[i] / errors[i + 1], ratio) for i in range(len(errors) - 1)]


@pytest.fixture(scope="module")
def smooth_duffing(models):
    """x'' + 0.05 x' + x + x^3 = cos t: smooth (no switching surfaces), mildly nonlinear."""
    model = models["duffing"]
    p = model.params(k1=1.0, F=1.0)
    return model, p, model.work(p), np.array([0.5, 0.0])


def test_dop853_converges_with_order_8(smooth_duffing):
    model, _, w, y0 = smooth_duffing
    t_end = 2 * T_DUFFING
    ref = run_segment(model, w, 0.0, y0, t_end, Solver("dop853", 1e-14, 1e-16), period=T_DUFFING).y
    errors = []
    for n in (8, 16, 32):  # fixed steps: max_step caps the step, the loose tolerance accepts every one
        h = T_DUFFING / n
        seg = run_segment(model, w, 0.0, y0, t_end, Solver("dop853", 0.5, 1.0, max_step=h), period=T_DUFFING, h=h)
        assert seg.n_rejected == 0
        errors.append(np.abs(seg.y - ref).max())
    orders = observed_orders(errors)
    assert 7.5 < orders[-1] < 9.5, (errors, orders)


def test_tsit5_converges_with_order_5(smooth_duffing):
    model, _, w, y0 = smooth_duffing
    t_end = 2 * T_DUFFING
    ref = run_segment(model, w, 0.0, y0, t_end, Solver("dop853", 1e-14, 1e-16), period=T_DUFFING).y
    errors = []
    for n in (128, 256, 512):  # fixed steps, as for DOP853 above (the order settles from n = 128 on)
        h = T_DUFFING / n
        seg = run_segment(model, w, 0.0, y0, t_end, Solver("tsit5", 0.5, 1.0, max_step=h), period=T_DUFFING, h=h)
        assert seg.n_rejected == 0 and seg.n_rhs == 6 * seg.n_accepted + 1
        errors.append(np.abs(seg.y - ref).max())
    orders = observed_orders(errors)
    assert 4.6 < orders[-1] < 5.6, (errors, orders)


def test_tsit5_dense_output_keeps_the_order_5(smooth_duffing):
    """Samples between the step ends come from the 4th-order interpolant, whose local error O(h^5)
    matches the global error of the steps: the worst sample error falls by about 2^5 per halving
    (a cubic Hermite interpolant, local error O(h^4), gives 2^4 here)."""
    model, _, w, y0 = smooth_duffing
    grid = Grid(0.37, 0.05, 100)
    ref = run_segment(model, w, 0.0, y0, 5.5, Solver("dop853", 1e-14, 1e-16), period=T_DUFFING, samples=grid).samples
    errors = []
    for n in (16, 32, 64):
        h = T_DUFFING / n
        seg = run_segment(
            model, w, 0.0, y0, 5.5, Solver("tsit5", 0.5, 1.0, max_step=h), period=T_DUFFING, h=h, samples=grid
        )
        errors.append(np.abs(seg.samples - ref).max())
    orders = observed_orders(errors)
    assert orders[-1] > 4.6, (errors, orders)


@pytest.mark.parametrize(
    ("name", "bound"), [("halfcar", 1e-8), ("quarter_car_contact", 1e-8), ("halfcar_contact", 1e-6)]
)
def test_tsit5_with_events_and_singular_terms_reaches_the_reference(name, bound):
    """3 s from rest at rtol 1e-10: the landings, cuts and terms hold Tsit5 to the DOP853 reference
    (the tumbling contact car amplifies local errors most)."""
    from analysis.engine.lyapunov import lyapunov_spectrum
    from analysis.engine.model import load_model

    model = load_model(name)
    p = model.default_params()
    w, period, y0 = model.work(p), model.forcing_period(p), np.zeros(model.n_state)
    ref = run_segment(model, w, 0.0, y0, 3.0, Solver(rtol=1e-13, atol=1e-15), period=period).y
    for singular in (False, True):
        seg = run_segment(model, w, 0.0, y0, 3.0, Solver("tsit5", 1e-10, 1e-12, singular=singular), period=period)
        assert seg.n_events > 50
        assert np.abs(seg.y - ref).max() < bound, singular
    s = lyapunov_spectrum(model, p, n_transient_periods=20, n_periods=60, solver=Solver("tsit5"))
    assert abs(s.exponents.sum() - s.mean_trace) <= 1e-6 * abs(s.mean_trace)


def test_rk4_converges_with_order_4(smooth_duffing):
    model, _, w, y0 = smooth_duffing
    t_end = 2 * T_DUFFING
    ref = run_segment(model, w, 0.0, y0, t_end, Solver("dop853", 1e-14, 1e-16), period=T_DUFFING).y
    errors = []
    for n in (100, 200, 400, 800):
        seg = run_segment(model, w, 0.0, y0, t_end, Solver("rk4", steps_per_period=n), period=T_DUFFING)
        errors.append(np.abs(seg.y - ref).max())
    orders = observed_orders(errors)
    assert 3.8 < orders[-1] < 4.2, (errors, orders)


@pytest.mark.slow
def test_both_integrators_agree_with_scipy_on_the_halfcar(halfcar):
    """10 s of the chaotic half-car from rest: ours (DOP853 and RK4) against solve_ivp DOP853 rtol 1e-12."""
    p = halfcar.default_params()
    w = halfcar.work(p)
    scipy_y = solve_ivp(compiled_rhs(halfcar, w), (0.0, 10.0), np.zeros(8), method="DOP853", rtol=1e-12, atol=1e-14).y[
        :, -1
    ]
    ours = simulate(halfcar, p, 10.0, solver=Solver(rtol=1e-12, atol=1e-14)).y_end
    rk4 = simulate(halfcar, p, 10.0, solver=Solver("rk4", steps_per_period=3200)).y_end
    # chaos amplifies local errors ~1e4-fold over 10 s; the state is O(0.1)
    assert np.abs(ours - scipy_y).max() < 1e-6
    assert np.abs(rk4 - scipy_y).max() < 1e-5


def test_dense_output_at_strobe_times_equals_stepping_to_them(halfcar):
    """A strobe sample from dense output equals the end state of a run that stops exactly there."""
    p = halfcar.default_params()
    period = halfcar.forcing_period(p)
    section = poincare(halfcar, p, 12, 12, solver=Solver(rtol=1e-11, atol=1e-13)).y
    for k in (1, 5, 12):
        stopped = simulate(halfcar, p, k * period, solver=Solver(rtol=1e-11, atol=1e-13)).y_end
        assert np.abs(section[k - 1] - stopped).max() < 1e-9, k


def test_rk4_strobe_samples_lie_on_steps(halfcar):
    p = halfcar.params(A=0.02)
    section = poincare(halfcar, p, 5, 5, solver=Solver("rk4", steps_per_period=400)).y
    period = halfcar.forcing_period(p)
    stopped = simulate(halfcar, p, 5 * period, solver=Solver("rk4", steps_per_period=400)).y_end
    assert np.array_equal(section[-1], stopped)


def test_samples_are_on_the_requested_grid(halfcar):
    traj = simulate(halfcar, None, 1.0, sample_dt=0.01)
    assert traj.t.shape == (101,) and traj.y.shape == (101, 8)
    assert np.allclose(np.diff(traj.t), 0.01)
    assert np.array_equal(traj.y[0], np.zeros(8))
    frame = traj.to_frame()
    assert list(frame.columns) == ["t", *halfcar.state_names]


def test_events_and_plain_stepping_agree(halfcar):
    """Locating the switching surfaces changes the step sequence, not the solution."""
    p = halfcar.default_params()
    a = simulate(halfcar, p, 2.0, solver=Solver(rtol=1e-12, atol=1e-14)).y_end
    w = halfcar.work(p)
    b = run_segment(
        halfcar, w, 0.0, np.zeros(8), 2.0, Solver("dop853", 1e-12, 1e-14, events=False), period=1 / p["f"]
    ).y
    assert np.abs(a - b).max() < 1e-8


def test_crossings_to_the_resolution_of_t_change_nothing_but_rounding(halfcar):
    """The roots_to_resolution lever stops the root search at 8 ulp of t instead of 1e-14 of the step:
    10 s at the default tolerances cross the same surfaces, and end within 1e-10 of the run without it."""
    from analysis.engine.integrate import levers

    p = halfcar.default_params()
    w, period = halfcar.work(p), halfcar.forcing_period(p)
    runs = {}
    for lever in (1, 0):
        with levers(roots_to_resolution=lever):
            runs[lever] = run_segment(halfcar, w, 0.0, np.zeros(8), 10.0, Solver(), period=period)
    assert runs[1].n_events == runs[0].n_events > 30
    assert np.abs(runs[1].y - runs[0].y).max() < 1e-10 * np.abs(runs[0].y).max()


def test_divergence_is_an_error_with_time_and_state(models):
    model = models["duffing"]
    with pytest.raises(IntegrationError) as info:
        simulate(model, None, 1.0, y0=[1e120, 0.0])
    err = info.value
    assert err.status in (1, 2)
    assert "t = " in str(err) and "x=" in str(err)
    assert set(err.state) == {"x", "x_dot"}


def test_step_budget_keeps_partial_samples(halfcar):
    with pytest.raises(IntegrationError, match="step budget") as info:
        simulate(halfcar, None, 400.0, sample_dt=0.01, solver=Solver(max_steps=2000))
    partial = info.value.partial
    assert 0 < len(partial.samples) < 40001
    assert np.all(np.isfinite(partial.samples))
    assert 0 < info.value.t < 400.0


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"rtol": 0.0}, "rtol"),
        ({"rtol": -1e-6}, "rtol"),
        ({"rtol": math.nan}, "rtol"),
        ({"atol": -1.0}, "atol"),
        ({"atol": 0.0}, "atol=0.0: must be finite and > 0"),
        ({"method": "rk4", "tangent_tol": 0.1}, "tangent_tol=0.1: rk4 takes fixed steps and rejects none"),
        ({"method": "euler"}, "method"),
        ({"steps_per_period": 0, "method": "rk4"}, "steps_per_period"),
    ],
)
def test_bad_solver_settings_are_rejected(kwargs, word):
    with pytest.raises(ValueError, match=re.escape(word)):
        Solver(**kwargs)


def test_bad_sample_interval_is_rejected(halfcar):
    with pytest.raises(ValueError, match="sample_dt"):
        simulate(halfcar, None, 1.0, sample_dt=-0.1)


def test_time_span_must_be_positive(halfcar):
    with pytest.raises(ValueError, match="t_end"):
        simulate(halfcar, None, 0.0)
    with pytest.raises(ValueError, match="t_end"):
        simulate(halfcar, None, 1.0, t0=2.0)
    with pytest.raises(ValueError, match="keep"):
        poincare(halfcar, None, 10, 11)


def test_running_maximum_over_a_window(halfcar):
    """The max over a fine grid equals the max of dense samples on the same grid."""
    p = halfcar.params(A=0.02)
    w = halfcar.work(p)
    period = 1 / p["f"]
    grid = Grid(10 * period, period / 100, 501)
    seg = run_segment(halfcar, w, 0.0, np.zeros(8), 15 * period, Solver(), period=period, samples=grid, maxgrid=grid)
    assert np.allclose(seg.maxabs, np.abs(seg.samples).max(axis=0), rtol=0, atol=0)


def test_dop853_tableau_matches_scipy():
    """Our C tableau (typed from Hairer-Norsett-Wanner) against SciPy's independent copy."""
    from pathlib import Path

    from scipy.integrate._ivp import dop853_coefficients as ref

    text = (Path(__file__).parents[2] / "analysis" / "engine" / "csrc" / "dop853_tableau.h").read_text()

    def array(name):
        body = re.search(rf"{name}(?:\[\d+\])+ = \{{(.*?)\}};", text, re.S).group(1)
        return np.array([float(v) for v in re.findall(r"[-+]?\d[\d.]*(?:e[-+]?\d+)?", body)])

    assert np.array_equal(array("DOP_C"), ref.C)
    assert np.array_equal(array("DOP_A").reshape(16, 16), ref.A)
    assert np.array_equal(array("DOP_B"), ref.B)
    assert np.array_equal(array("DOP_E3"), ref.E3)
    assert np.array_equal(array("DOP_E5"), ref.E5)
    assert np.array_equal(array("DOP_D").reshape(4, 16), ref.D)


def tsit5_tableau():
    from pathlib import Path

    text = (Path(__file__).parents[2] / "analysis" / "engine" / "csrc" / "tsit5_tableau.h").read_text()

    def array(name):
        body = re.search(rf"{name}(?:\[\d+\])+ = \{{(.*?)\}};", text, re.S).group(1)
        return np.array([float(v) for v in re.findall(r"[-+]?\d[\d.]*(?:e[-+]?\d+)?", body)])

    return array("TS_C"), array("TS_A").reshape(7, 7), array("TS_B"), array("TS_E"), array("TS_R").reshape(7, 4)


def rk_order_conditions(a, c, w, theta=1.0):
    """Residuals of the Runge-Kutta order conditions up to order 5 for weights w, grouped by order:
    one per rooted tree (1, 1, 2, 4 and 9 of them), sum w Phi(tree) = theta^r / gamma(tree)."""
    ac = a @ c
    trees = {
        1: [(np.ones_like(c), 1)],
        2: [(c, 2)],
        3: [(c**2, 3), (ac, 6)],
        4: [(c**3, 4), (c * ac, 8), (a @ c**2, 12), (a @ ac, 24)],
        5: [
            (c**4, 5),
            (c**2 * ac, 10),
            (c * (a @ c**2), 15),
            (c * (a @ ac), 30),
            (ac**2, 20),
            (a @ c**3, 20),
            (a @ (c * ac), 40),
            (a @ (a @ c**2), 60),
            (a @ (a @ ac), 120),
        ],
    }
    return {r: [w @ phi - theta**r / g for phi, g in group] for r, group in trees.items()}


def test_tsit5_tableau_satisfies_the_order_conditions():
    """The typed constants against the theory: order 5 (17 conditions), the embedded pair order 4,
    the interpolant order 4 at every theta and equal to the step's weights at theta = 1."""
    c, a, b, e, r = tsit5_tableau()
    assert np.allclose(a.sum(axis=1), c, atol=1e-15, rtol=0)
    assert np.array_equal(a[6], b)  # first same as last
    for order, residuals in rk_order_conditions(a, c, b).items():
        assert np.abs(residuals).max() < 5e-15, order
    embedded = rk_order_conditions(a, c, b - e)
    assert max(np.abs(embedded[q]).max() for q in (1, 2, 3, 4)) < 5e-15
    assert np.abs(embedded[5]).max() > 1e-4  # a genuine 4th-order estimate
    for theta in (0.1, 0.5, 0.9, 1.0):
        weights = r @ theta ** np.arange(1, 5)
        interp = rk_order_conditions(a, c, weights, theta)
        assert max(np.abs(interp[q]).max() for q in (1, 2, 3, 4)) < 2e-14, theta
    assert np.abs(r @ np.ones(4) - b).max() < 1e-13  # a few ulp of the coefficients (up to 88)


def test_switching_functions_are_the_damper_velocities_and_spring_deformations(halfcar):
    """g = (v_f2, v_r2, D_bf2, D_br2, D_f1, D_r1), computed independently from the paper's definitions."""
    p = halfcar.default_params()
    d = halfcar.derived(p)
    w = halfcar.work(p)
    rng = np.random.default_rng(5)
    for _ in range(20):
        time = rng.uniform(0, 5)
        x_b, th, x_f, x_r, vb, om, vf, vr = y = rng.uniform(-0.1, 0.1, 8)
        g = np.empty(halfcar.lib.hc_nswitch())
        halfcar.lib.hc_switches(time, halfcar.ptr(y), halfcar.ptr(w), halfcar.ptr(g))
        road = 2 * np.pi * p["f"] * time
        expected = [
            vb - vf - p["l_f"] * om * np.cos(th),
            vb - vr + p["l_r"] * om * np.cos(th),
            x_b - d["Delta_sf2"] - x_f - p["l_f"] * np.sin(th),
            x_b - d["Delta_sr2"] - x_r + p["l_r"] * np.sin(th),
            x_f - d["Delta_sf1"] - p["A"] * np.sin(road),
            x_r - d["Delta_sr1"] - p["A"] * np.sin(road + p["alpha"]),
        ]
        assert g == pytest.approx(expected, abs=1e-14)


def test_a_diverging_point_fails_at_once_with_its_time_and_state(halfcar):
    """A road of 1e10 m: the state leaves the solver's bound within microseconds of model time."""
    import time

    start = time.perf_counter()
    with pytest.raises(IntegrationError, match="state_bound") as info:
        poincare(halfcar, {"A": 1e10}, 1440, 250, solver=Solver(rtol=1e-7, atol=1e-9))
    assert time.perf_counter() - start < 2.0
    assert info.value.status == 5 and info.value.t < 1e-3
    assert max(abs(v) for v in info.value.state.values()) > 1e6


def test_a_step_rate_beyond_the_budget_fails_within_one_period(halfcar):
    with pytest.raises(IntegrationError, match="max_steps_per_period") as info:
        simulate(halfcar, None, 100.0, solver=Solver(max_steps_per_period=40))
    assert info.value.status == 6 and info.value.t < 2 / 3.6  # within the first two periods
    assert Solver(max_steps_per_period=None).max_steps_per_period is None
    with pytest.raises(ValueError, match="max_steps_per_period"):
        Solver(max_steps_per_period=0)
    with pytest.raises(ValueError, match="state_bound"):
        Solver(state_bound=-1.0)


def test_step_log_accounts_for_every_step(halfcar):
    from analysis.engine.integrate import STEP_KINDS

    p = halfcar.default_params()
    seg = run_segment(halfcar, halfcar.work(p), 0.0, np.zeros(8), 5.0, Solver(), period=1 / p["f"], step_log=100_000)
    kinds = seg.steps[:, 2].astype(int)
    count = {name: int(np.sum(kinds == i)) for i, name in enumerate(STEP_KINDS)}
    assert count["accepted"] + count["cut"] + count["landed"] == seg.n_accepted
    assert count["rejected"] + count["overshot"] == seg.n_rejected
    assert count["cut"] + count["landed"] + count["flipped"] <= seg.n_events
    # every landing follows a step that overshot the surface (accepted, or rejected by the error test)
    assert 0 < count["landed"] <= count["overshot"] + count["rejected"]
    # the accepted steps tile [0, 5] exactly
    done = seg.steps[np.isin(kinds, [0, 3, 4])]
    assert np.isclose(done[:, 1].sum(), 5.0, rtol=0, atol=1e-12)
