"""analysis.engine.timeseries against published values on standard systems (series generated here).

References:
- P. Grassberger, I. Procaccia, Phys. Rev. Lett. 50 (1983) 346: D2 = 1.21 +- 0.01 (Henon map,
  a = 1.4, b = 0.3) and 2.05 +- 0.01 (Lorenz, sigma = 10, r = 28, b = 8/3).
- A. Wolf, J. B. Swift, H. L. Swinney, J. A. Vastano, Physica D 16 (1985) 285, Table 1: Henon
  lambda_1 = 0.603 bits/iteration.
- J. C. Sprott, Chaos and Time-Series Analysis (Oxford, 2003): Lorenz lambda_1 = 0.9056 1/s.
- M. T. Rosenstein, J. J. Collins, C. J. De Luca, Physica D 65 (1993) 117: Henon 0.418 nats/it.

Tolerances: D2 from 2-3 x 10^4 points carries a finite-sample bias of a few hundredths
(J. Theiler, J. Opt. Soc. Am. A 7 (1990) 1055), so 0.05 (Henon) and 0.10 (Lorenz, with the
embedding's extra bias). Wolf's algorithm is known to depend on its evolution time and
replacement thresholds by 10-20 % (Wolf et al. 1985, Sec. 6; Rosenstein et al. 1993, Sec. 4):
10 % for the Henon map and 25 % for the Lorenz flow; Rosenstein's method is stated within about
10 % on clean data: 10 % (Henon) and 15 % (Lorenz).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from analysis.engine import timeseries as ts


def henon(n, a=1.4, b=0.3):
    x = np.empty(n + 1000)
    xv, y = 0.1, 0.0
    for i in range(n + 1000):
        xv, y = 1 - a * xv * xv + y, b * xv
        x[i] = xv
    return x[1000:]


@pytest.fixture(scope="module")
def henon_x():
    return henon(20000)


@pytest.fixture(scope="module")
def lorenz_x():
    dt, n = 0.01, 30000
    t = np.arange(n + 2000) * dt

    def f(_, s):
        return [10 * (s[1] - s[0]), s[0] * (28 - s[2]) - s[1], s[0] * s[1] - 8 / 3 * s[2]]

    sol = solve_ivp(f, (0, t[-1]), [1.0, 1.0, 1.0], t_eval=t, rtol=1e-10, atol=1e-12, method="DOP853")
    return sol.y[0, 2000:]


@pytest.mark.slow
def test_henon_correlation_dimension(henon_x):
    result = ts.correlation_dimension(henon_x, 2, 1, theiler=10)
    assert result.d2 == pytest.approx(1.21, abs=0.05)
    assert result.error < 0.05 and result.fit_range[0] < result.fit_range[1]


def test_a_local_slope_beside_a_radius_without_pairs_is_none_not_infinite():
    """At radii below the smallest distance (here 1/299: evenly spaced points) C(r) = 0; the slope beside
    one (log 0 = -inf) is NaN, as at it."""
    points = np.random.default_rng(3).permutation(np.linspace(0.0, 1.0, 300))
    result = ts.correlation_dimension(points, 1, 1, theiler=1, n_reference=None, min_pairs=10)
    empty = result.correlation_sum == 0
    assert empty.any() and not empty.all()
    assert not np.isinf(result.local_slopes).any()
    assert np.isnan(result.local_slopes[empty]).all()
    assert np.isfinite(result.local_slopes[~empty][1:]).all()  # the first counted radius borders an empty one


@pytest.mark.slow
def test_lorenz_correlation_dimension(lorenz_x):
    delay = ts.first_minimum(ts.mutual_information(lorenz_x, 60))
    result = ts.correlation_dimension(lorenz_x, 4, delay)
    assert result.d2 == pytest.approx(2.05, abs=0.10)


def test_henon_largest_exponent(henon_x):
    wolf = ts.wolf_lyapunov(henon_x, 1.0, 2, 1, evolve=1)
    assert wolf.bits_per_second == pytest.approx(0.603, rel=0.10)
    assert wolf.replacements > 0
    ros = ts.rosenstein_lyapunov(henon_x, 1.0, 2, 1, horizon=12, theiler=10)
    assert ros.nats_per_second == pytest.approx(0.418, rel=0.10)


def test_lorenz_largest_exponent(lorenz_x):
    delay = ts.first_minimum(ts.mutual_information(lorenz_x, 60))
    assert 10 <= delay <= 25  # a quarter of the ~0.7 s mean rotation period is 0.17 s
    wolf = ts.wolf_lyapunov(lorenz_x, 0.01, 3, delay)
    assert wolf.nats_per_second == pytest.approx(0.9056, rel=0.25)
    ros = ts.rosenstein_lyapunov(lorenz_x, 0.01, 3, delay)
    assert ros.nats_per_second == pytest.approx(0.9056, rel=0.15)


@pytest.mark.slow
def test_white_noise_fills_every_embedding_dimension():
    noise = np.random.default_rng(0).normal(size=20000)
    d2 = [ts.correlation_dimension(noise, m, 1, theiler=1, n_reference=3000).d2 for m in (1, 2, 3, 4)]
    assert np.all(np.diff(d2) > 0.7)
    assert d2 == pytest.approx([1, 2, 3, 4], abs=0.2)


@pytest.mark.slow
def test_sine_has_dimension_one():
    s = np.sin(2 * np.pi * 0.0137 * np.arange(20000))
    assert ts.correlation_dimension(s, 3, 18).d2 == pytest.approx(1.0, abs=0.05)


def test_correlation_sum_equals_brute_force_with_theiler_window():
    rng = np.random.default_rng(1)
    points = ts.delay_embedding(rng.normal(size=400).cumsum(), 3, 2)
    radii = np.array([0.5, 1.0, 2.0, 5.0])
    theiler = 5
    n = len(points)
    i, j = np.triu_indices(n, k=theiler + 1)  # every pair with |i - j| > theiler, once
    d = np.max(np.abs(points[i] - points[j]), axis=1)
    brute = np.array([(d <= r).sum() for r in radii]) / len(i)
    assert ts.correlation_sum(points, radii, theiler=theiler) == pytest.approx(brute, rel=1e-12)


@pytest.mark.parametrize(
    "settings",
    [
        {},
        # a region up against saturation: the top fitted radius's slope takes its saturated neighbour
        {"min_pairs": 2_000_000, "window": 4},
        # a given fit_range into the saturated radii: counted in full
        {"fit_range": (0.05, 0.5)},
    ],
)
def test_the_small_draw_at_saturated_radii_changes_nothing_fitted(henon_x, settings):
    """Every usable radius, its local slope, D2, its error and the region are those of the full count;
    the radii from the small draw agree with the full count within its sampling error."""
    full = ts.correlation_dimension(henon_x, 2, 1, theiler=10, saturated_reference=None, **settings)
    quick = ts.correlation_dimension(henon_x, 2, 1, theiler=10, saturated_reference=500, **settings)
    few = quick.reference_points == 500
    assert few.any() != ("fit_range" in settings)
    np.testing.assert_array_equal(quick.correlation_sum[~few], full.correlation_sum[~few])
    assert np.all(full.correlation_sum[few] > 0.1)
    # the spread of the per-reference-point fractions over sqrt(500): a few percent at C > 0.1
    assert quick.correlation_sum[few] == pytest.approx(full.correlation_sum[few], rel=0.05)
    fitted = (full.radii >= full.fit_range[0]) & (full.radii <= full.fit_range[1])
    np.testing.assert_array_equal(quick.local_slopes[fitted], full.local_slopes[fitted])
    assert (quick.d2, quick.error, quick.fit_range) == (full.d2, full.error, full.fit_range)


def test_mutual_information_of_noise_and_of_a_sine():
    noise = np.random.default_rng(2).normal(size=50000)
    ami = ts.mutual_information(noise, 5, bins=16)
    assert ami[0] > 2.0 and np.all(ami[1:] < 0.01)  # bias ~ bins^2 / 2N = 0.0026
    # A noisy sine whose period (100.3 samples) does not divide the sampling: the AMI is flat
    # around a quarter period (x(t + T/4) fixes x(t) up to a sign), so +-5 lags.
    s = np.sin(2 * np.pi * np.arange(50000) / 100.3) + 0.05 * np.random.default_rng(3).normal(size=50000)
    assert ts.first_minimum(ts.mutual_information(s, 60)) == pytest.approx(100.3 / 4, abs=5)


def test_false_nearest_neighbours_choose_the_right_dimension(henon_x, lorenz_x):
    assert ts.embedding_dimension(ts.false_nearest_neighbours(henon_x, 1, 5)) == 2
    assert ts.embedding_dimension(ts.false_nearest_neighbours(lorenz_x, 17, 6)) == 3


@pytest.mark.parametrize(
    "call, word",
    [
        (lambda: ts.correlation_dimension(np.ones(5), 2, 1), "samples"),
        (lambda: ts.correlation_dimension(np.r_[np.arange(200.0), np.nan], 2, 1), "non-finite"),
        (lambda: ts.correlation_dimension(np.arange(200.0), 0, 1), "dim"),
        (lambda: ts.correlation_dimension(np.arange(200.0), 2, 0), "delay"),
        (lambda: ts.correlation_dimension(np.arange(200.0), 2, 1, n_reference=0), "n_reference"),
        (lambda: ts.correlation_dimension(np.arange(200.0), 2, 1, n_reference=50, saturated_reference=0), "saturated"),
        (lambda: ts.wolf_lyapunov(np.arange(200.0), 0.01, 2.5, 1), "dim"),
        (lambda: ts.wolf_lyapunov(np.arange(200.0), -1.0, 2, 1), "dt"),
        (lambda: ts.mutual_information(np.ones(200), 5), "constant"),
        (lambda: ts.mutual_information(np.arange(200.0), 150), "max_lag"),
        (lambda: ts.delay_embedding(np.zeros((10, 10)), 2, 1), "one-dimensional"),
        (lambda: ts.rosenstein_lyapunov(np.arange(200.0), 0.01, 2, True), "delay"),
    ],
)
def test_input_validation(call, word):
    with pytest.raises(ValueError, match=word):
        call()


def test_too_little_data_is_a_value_error_that_keeps_its_reason_and_remedy_through_pickling():
    import pickle

    from analysis.engine.timeseries import TooLittleData

    error = pickle.loads(pickle.dumps(TooLittleData("no linear region", "pass fit_range")))
    assert isinstance(error, ValueError) and (error.reason, error.remedy) == ("no linear region", "pass fit_range")
    assert str(error) == "no linear region; pass fit_range" and str(TooLittleData("short")) == "short"
