"""The Lyapunov exponents of the car that can leave the road are right across its jumps.

The touch-down of a tyre with damping makes the vector field jump (the damper force starts at
c |dD/dt|); the tangent vectors cross it with the saltation matrix. Three independent checks:
the tangent propagation equals the finite-difference derivative of the flow map across
touch-downs; det of it equals exp of the integrated trace plus the jumps' log|det S|
(Liouville with jumps), so the exponents sum to the mean volume growth; and lambda_1 equals
the two-trajectory estimate (no Jacobian, no saltation) on the same orbit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis import Solver, largest_exponent_two_trajectories, load_model, lyapunov_spectrum
from analysis.engine.integrate import Tangent, run_segment

TIGHT = Solver(rtol=1e-12, atol=1e-14)


@pytest.fixture(scope="module")
def contact():
    return load_model("halfcar_contact")


def _on_attractor(model, p, periods=300):
    w = model.work(p)
    period = model.forcing_period(p)
    y = run_segment(model, w, 0.0, np.zeros(model.n_state), periods * period, TIGHT, period=period).y
    return w, period, y, periods * period


@pytest.mark.parametrize("amplitude", [0.03, 0.08])
def test_tangent_across_touch_downs_is_the_flow_maps_derivative(contact, amplitude):
    p = contact.params(A=amplitude)
    w, period, y0, t0 = _on_attractor(contact, p)
    for _ in range(50):  # the first two-period window with a touch-down (the car flies at A = 0.08 m)
        t1 = t0 + 2 * period
        tangent = Tangent(phi=np.eye(8), qr_t0=t0, qr_dt=math.inf, history=np.zeros((1, 9)))
        seg = run_segment(contact, w, t0, y0, t1, TIGHT, period=period, tangent=tangent)
        if seg.n_jumps >= 1:
            break
        y0, t0 = seg.y, t1
    assert seg.n_jumps >= 1  # the interval holds touch-downs with a force jump
    eps = 1e-7
    columns = []
    for e in np.eye(8):
        plus = run_segment(contact, w, t0, y0 + eps * e, t1, TIGHT, period=period).y
        minus = run_segment(contact, w, t0, y0 - eps * e, t1, TIGHT, period=period).y
        columns.append((plus - minus) / (2 * eps))
    fd = np.column_stack(columns)
    assert np.abs(tangent.phi - fd).max() <= 1e-4 * np.abs(fd).max()
    # Liouville with jumps: det Phi = exp(int trace J dt + sum log|det S|)
    assert np.linalg.det(tangent.phi) == pytest.approx(math.exp(tangent.trace_integral), rel=1e-6)


@pytest.mark.slow
def test_lambda1_agrees_with_two_trajectories_at_the_fig7_point(contact):
    """Same orbit (same solver, same transient): the variational and the separation estimates agree."""
    spectrum = lyapunov_spectrum(contact, None, n_transient_periods=200, n_periods=500, n_exponents=1, solver=TIGHT)
    two = largest_exponent_two_trajectories(contact, None, n_transient_periods=200, n_periods=500, solver=TIGHT)
    assert spectrum.largest > 0.5  # chaotic
    combined = math.hypot(spectrum.stderr[0], two.stderr)
    assert abs(spectrum.largest - two.value) <= 3 * combined


def test_exponents_sum_to_the_volume_growth_with_jumps(contact):
    """Sum of exponents = mean of trace J plus the jumps' log|det S| per unit time.

    The tangent vectors ride on the state's steps without error control of their own; for the
    tumbling car (stops engaging, wheels hopping in the air) that costs about 1e-5 of log det
    per period, hence the tolerance (the bilateral half-car meets 1e-9).
    """
    s = lyapunov_spectrum(contact, None, n_transient_periods=100, n_periods=200, solver=Solver(rtol=1e-10, atol=1e-12))
    assert s.exponents.sum() == pytest.approx(s.mean_trace, rel=1e-5)


@pytest.mark.slow
def test_convergence_ladder_at_the_fig7_point(contact):
    """Event handling costs no accuracy: a periodic orbit that leaves the road converges pointwise
    with the tolerance, and lambda_1 at the Fig. 7 point agrees with the rtol = 1e-13 reference.

    Each rung is a different realization of the chaotic motion, so lambda_1 differs by its
    sampling error. For this car the batch-means standard error understates that error: over the
    361 alphas of the paper's contact sweep, two realizations (the same code with libm's and the
    core's sin and cos) differed with a spread 1.47x what their standard errors predict. Hence
    the bound of 3 x 1.5 combined standard errors.
    """
    from analysis.studies.convergence import convergence_ladder

    ladder = convergence_ladder(
        contact,
        None,
        rtols=(1e-7, 1e-9, 1e-10),
        rk4_steps=(),
        singular_rtols=(),
        tsit5_rtols=(),
        n_periods=600,
        keep=100,
        periodic={"A": 0.025, "f": 3.0},  # period 13, the front wheel off the road 2 % of the time
        lyapunov_periods=300,
        coordinate="x_b",
    ).set_index("rtol")
    diff = ladder["periodic_max_diff"]
    assert diff[1e-10] < 1e-8 and diff[1e-9] < 1e-7 and diff[1e-10] < diff[1e-7]
    ref = ladder.loc[1e-13]
    for rtol in (1e-7, 1e-9, 1e-10):
        row = ladder.loc[rtol]
        assert abs(row["lambda1"] - ref["lambda1"]) <= 4.5 * math.hypot(row["lambda1_stderr"], ref["lambda1_stderr"])
