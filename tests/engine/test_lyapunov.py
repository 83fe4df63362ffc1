"""analysis.engine.lyapunov: Liouville's identity, the two-trajectory check, a published spectrum, a stable orbit."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.engine.lyapunov import kaplan_yorke, largest_exponent_two_trajectories, lyapunov_spectrum
from analysis.engine.solver import Solver


@pytest.fixture(scope="module")
def chaotic_spectrum(halfcar):
    return lyapunov_spectrum(
        halfcar, None, n_transient_periods=200, n_periods=1000, solver=Solver(rtol=1e-10, atol=1e-12)
    )


def test_sum_of_exponents_equals_mean_trace(chaotic_spectrum):
    s = chaotic_spectrum
    assert len(s.exponents) == 8
    assert abs(s.exponents.sum() - s.mean_trace) <= 1e-6 * abs(s.mean_trace)


def test_largest_exponent_agrees_with_two_trajectories(halfcar, chaotic_spectrum):
    ben = largest_exponent_two_trajectories(halfcar, None, n_transient_periods=200, n_periods=1000)
    s = chaotic_spectrum
    assert s.largest > 0 and ben.value > 0  # chaotic at f = 3.6 Hz, alpha = pi/9
    combined = np.hypot(s.stderr[0], ben.stderr)
    assert abs(s.largest - ben.value) < 3 * combined, (s.largest, s.stderr[0], ben.value, ben.stderr)


def test_ueda_oscillator_matches_published_exponents(models):
    """Ueda's oscillator x'' + 0.05 x' + x^3 = 7.5 cos t (our duffing spec's defaults).

    J. C. Sprott, Chaos and Time-Series Analysis (Oxford University Press, 2003),
    Appendix A (common chaotic systems), lists the exponents 0.1034, 0, -0.1534 for
    the autonomised flow; the zero belongs to the time direction, which our
    non-autonomous spectrum excludes. The sum is exactly -0.05 (= -c). Tolerance:
    four standard errors of our estimate (batch means), and at least 0.005, the
    spread between published estimates of this attractor's exponent.
    """
    s = lyapunov_spectrum(models["duffing"], None, n_transient_periods=200, n_periods=4000, y0=[2.5, 0.0])
    assert abs(s.exponents[0] - 0.1034) < max(4 * s.stderr[0], 0.005)
    assert abs(s.exponents[1] - (-0.1534)) < max(4 * s.stderr[1], 0.005)
    assert s.exponents.sum() == pytest.approx(-0.05, abs=1e-7)
    assert s.mean_trace == pytest.approx(-0.05, abs=1e-12)


def test_period_one_orbit_has_all_exponents_negative(halfcar):
    """A = 0.02 m at f = 3.6 Hz: the Poincare section is a single point."""
    from analysis.engine.integrate import poincare

    section = poincare(halfcar, {"A": 0.02}, 600, 20).y
    assert np.abs(section - section[-1]).max() < 1e-8
    s = lyapunov_spectrum(halfcar, {"A": 0.02}, n_transient_periods=200, n_periods=300)
    assert np.all(s.exponents < 0), s.exponents
    assert s.kaplan_yorke_map == 0.0 and s.kaplan_yorke == 1.0  # a limit cycle


def test_units_and_tidy_table(chaotic_spectrum):
    s = chaotic_spectrum
    assert np.allclose(s.bits_per_second, s.exponents / np.log(2))
    frame = s.to_frame()
    assert list(frame.columns) == ["index", "nats_per_s", "stderr_nats_per_s", "bits_per_s", "stderr_bits_per_s"]
    assert frame["nats_per_s"].is_monotonic_decreasing
    assert list(s.history.columns) == ["t"] + [f"lambda_{j}" for j in range(1, 9)]
    assert s.history["t"].iloc[-1] == pytest.approx(s.t_end)


@pytest.mark.parametrize(
    "spectrum, expected",
    [
        ([1.0, 0.0, -2.0], 2.5),
        ([-1.0, -2.0], 0.0),
        ([0.9056, 0.0, -14.5723], 2.0 + 0.9056 / 14.5723),  # Lorenz (Sprott 2003): D_KY = 2.062
        ([0.5, 0.3], 2.0),
    ],
)
def test_kaplan_yorke_dimension(spectrum, expected):
    assert kaplan_yorke(spectrum) == pytest.approx(expected)


def test_a_damped_oscillator_at_rest_has_both_exponents_minus_c_over_2m():
    """At rest (no base motion) the state's own error test lets a step grow to the whole period: the tangent
    vectors' test (Solver.tangent_tol) rejects such steps, and the spectrum is the linearisation's, Re
    lambda = -c / 2m = -1 1/s for both exponents (the pair is complex), within three standard errors, their
    sum -c/m to 0.25 % (Liouville), with either method's default bound. (Without the test the same run gave
    two positive exponents; with DOP853's bound at 0.1 the sum missed by 1.2 %, with Tsit5's at 1e-2 by 1.1 %.)"""
    from pathlib import Path

    from analysis import load_model

    model = load_model(str(Path(__file__).resolve().parents[2] / "docs" / "examples" / "oscillator.py"))
    at_rest = model.params({"A": 0.0})
    c, m = at_rest["c"], at_rest["m"]
    eigenvalues = np.linalg.eigvals(model.jacobian(0.0, np.zeros(2), at_rest))
    assert np.allclose(eigenvalues.real, -c / (2 * m)) and np.all(eigenvalues.imag != 0)  # the closed form
    for method in ("dop853", "tsit5"):
        spectrum = lyapunov_spectrum(model, at_rest, n_transient_periods=50, n_periods=400, solver=Solver(method))
        assert np.all(np.abs(spectrum.exponents + c / (2 * m)) <= 3 * spectrum.stderr), method
        assert spectrum.exponents.sum() == pytest.approx(-c / m, rel=2.5e-3), method


def test_the_tangent_vectors_test_rejects_almost_no_step_where_the_half_car_moves_and_many_at_rest(halfcar):
    """Over 1440 periods at the paper's point and at alpha = 2 (a period-2 orbit) and 50 degrees the test rejects
    at most one step in a thousand, and the period-2 orbit's lambda_1 is the one without the test to 1e-3 1/s.
    On a flat road (A = 0) the state rests and the test rejects steps throughout: lambda_1 is then the slowest
    decay of the linearisation at rest (Re lambda = -0.17 1/s; the dampers' branches at rest shift it), where
    the state's test alone gave +0.014 1/s."""
    from analysis.engine.integrate import Tangent, run_segment
    from analysis.studies.bifurcation import SWEEP_SOLVER

    def lambda1(params, solver, periods=1440):
        p = halfcar.params(params)
        period = halfcar.forcing_period(p)
        tangent = Tangent(phi=np.eye(8)[:, :1].copy(), qr_t0=0.0, qr_dt=period, history=np.zeros((periods + 1, 2)))
        segment = run_segment(halfcar, halfcar.work(p), 0.0, np.zeros(8), periods * period, solver, period=period,
                              tangent=tangent)  # fmt: skip
        return segment, float(tangent.log_r[0]) / (periods * period)

    for params in ({}, {"alpha": np.radians(2.0)}, {"alpha": np.radians(50.0)}):
        segment, _ = lambda1(params, SWEEP_SOLVER)
        assert segment.n_tangent_rejected <= 1e-3 * segment.n_accepted, params
    periodic = {"alpha": np.radians(2.0)}
    assert lambda1(periodic, SWEEP_SOLVER)[1] == pytest.approx(
        lambda1(periodic, SWEEP_SOLVER.replace(tangent_tol=0.0))[1], abs=1e-3
    )
    at_rest, exponent = lambda1({"A": 0.0}, SWEEP_SOLVER, periods=300)
    slowest = np.linalg.eigvals(halfcar.jacobian(0.0, np.zeros(8), halfcar.params({"A": 0.0}))).real.max()
    assert at_rest.n_tangent_rejected > 100 and slowest == pytest.approx(-0.17, abs=0.01)
    assert 1.5 * slowest < exponent < 0.5 * slowest


def test_a_spectrum_whose_sum_misses_the_mean_trace_is_said(halfcar):
    """Liouville's identity (sum of the exponents = mean trace of J) holds to 1e-8 at the paper's point; at rest,
    with the tangent vectors' test off, the sum misses by half the trace, and the study says so, with the remedy
    of the method: a smaller tangent-vector bound, or for RK4 (whose steps at 20 a period miss by 22 %) more steps."""
    from analysis.studies.spectrum import liouville_residual

    good = lyapunov_spectrum(halfcar, None, n_transient_periods=100, n_periods=400)
    assert liouville_residual(good, Solver()) == ""
    at_rest = halfcar.params({"A": 0.0})
    bad = lyapunov_spectrum(halfcar, at_rest, n_transient_periods=100, n_periods=400, solver=Solver(tangent_tol=0))
    message = liouville_residual(bad, Solver(tangent_tol=0))
    assert message.startswith(f"the exponents sum to {bad.exponents.sum():.4g} 1/s, not to the mean trace of J")
    assert message.endswith("give --tangent-tol, e.g. 0.001")
    loose = lyapunov_spectrum(halfcar, at_rest, n_transient_periods=100, n_periods=400, solver=Solver(tangent_tol=0.1))
    assert liouville_residual(loose, Solver(tangent_tol=0.1)).endswith("use a smaller --tangent-tol (now 0.1)")  # 3 %
    coarse = Solver("rk4", steps_per_period=20)
    rk4 = lyapunov_spectrum(halfcar, at_rest, n_transient_periods=10, n_periods=100, solver=coarse)
    assert liouville_residual(rk4, coarse).endswith("give more --steps-per-period (now 20)")
