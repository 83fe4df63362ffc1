"""Periodicity of strobe sequences and the motion labels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.engine.orbits import classify_motion, period_of, relaxation_time, same_orbit


def test_period_detection():
    k = np.arange(40)
    assert period_of(np.c_[np.cos(np.pi * k), np.ones(40)]) == 2
    assert period_of(np.c_[np.cos(2 * np.pi * k / 3)]) == 3
    assert period_of(np.ones((10, 2))) == 1
    assert period_of(np.c_[np.cos(np.sqrt(2) * k)]) == 0  # quasi-periodic: never repeats
    assert (
        period_of(np.c_[1 + 1e-2 * np.cos(np.pi * k)], rtol=1e-3) == 2
        and period_of(np.c_[1 + 1e-4 * np.cos(np.pi * k)]) == 1
    )
    assert classify_motion(0, 0.2, 0.01) == "chaotic" and classify_motion(2, 0.2, 0.01) == "period-2"
    assert classify_motion(0, 0.01, 0.01) == "quasi-periodic or long period"


def test_a_column_at_zero_within_the_integration_tolerance_is_compared_to_that_tolerance():
    """A period-1 motion whose second column is 1e-11 noise at every strobe time (a position where the
    road is at zero) is period-1 at the states' atol; a period-2 column of 1e-7, above that atol, stays
    period-2; and without atol the noise column hides the period."""
    rng = np.random.default_rng(1)
    k = np.arange(40)
    noise = np.c_[np.full(40, 5e-3), 1e-11 * rng.standard_normal(40)]
    assert period_of(noise) == 0
    assert period_of(noise, atol=1e-9) == 1
    small_period_two = np.c_[np.full(40, 5e-3), 1e-7 * np.cos(np.pi * k)]
    assert period_of(small_period_two, atol=1e-9) == 2
    assert period_of(np.c_[noise[:, 1] + 1e-8 * np.cos(np.pi * k)], atol=1e-9) == 2
    other_noise = np.c_[noise[:, 0], 1e-11 * rng.standard_normal(40)]  # another run onto the same orbit
    assert same_orbit(noise, other_noise, 1, atol=1e-9) and not same_orbit(noise, other_noise, 1)
    assert not same_orbit(noise, other_noise + np.array([0.0, 1e-7]), 1, atol=1e-9)  # apart by more than atol
    with pytest.raises(ValueError, match=r"rtol=0\.0: must be a finite number > 0"):
        period_of(noise, rtol=0.0, atol=1e-9)
    with pytest.raises(ValueError, match=r"atol=-1\.0: must be a finite number >= 0"):
        period_of(noise, atol=-1.0)


def spiral_onto_period_two(rho: float, n: int = 250, amplitude: float = 3e-3) -> np.ndarray:
    """A period-2 orbit plus an approach that turns by 2 pi / 16 a period and shrinks by rho a period."""
    k = np.arange(n)
    orbit = np.where(k % 2 == 0, 1.0, -1.0)[:, None] * np.array([1.0, 0.5])
    approach = amplitude * (rho**k)[:, None] * np.c_[np.cos(2 * np.pi * k / 16), np.sin(2 * np.pi * k / 16)]
    return orbit + approach


def test_a_window_still_spiralling_onto_a_period_two_orbit_is_period_two():
    approaching = spiral_onto_period_two(rho=0.995)  # 0.995 a period: 0.02 1/s at 3.6 Hz, as at alpha = 2 deg
    stride = lambda d: (np.abs(approaching[d:] - approaching[:-d]) / np.abs(approaching).max(axis=0)).max()  # noqa: E731
    assert stride(2) > 1e-3 > stride(16)  # what made the old rule say period-16
    assert period_of(approaching) == 2
    # not shrinking: a genuine period-16 orbit near a period-2 one stays period-16
    assert period_of(spiral_onto_period_two(rho=1.0)) == 16
    # shrinking, but too far from period-2 (beyond 10 rtol at the window's start) to call it so
    far = spiral_onto_period_two(rho=0.996, amplitude=7.5e-3)
    stride = lambda d: (np.abs(far[d:] - far[:-d]) / np.abs(far).max(axis=0)).max()  # noqa: E731
    assert stride(2) > 10 * 1e-3 and stride(16) < 1e-3
    assert period_of(far) == 16
    assert period_of(far, rtol=2e-3) == 2


def test_a_window_approaching_a_nearby_period_two_orbit_is_not_period_one():
    """Just past a period doubling, x -> -(1 + mu) x + (mu / a^2) x^3 has a stable period-2 orbit +-a.

    From x = 3a the stride-1 mismatch shrinks, but to 2a = 2e-3 (above rtol), not to zero.
    """
    mu, a = 0.01, 1e-3
    x = [3 * a]
    for _ in range(249):
        x.append(-(1 + mu) * x[-1] + (mu / a**2) * x[-1] ** 3)
    w = np.asarray(x)
    window = np.c_[1 + w, 0.5 + 0.3 * w]
    assert period_of(window) == 2


class _Linear:
    """A model stand-in whose Jacobian at rest is a fixed matrix."""

    def __init__(self, jacobian: np.ndarray) -> None:
        self.n_state = len(jacobian)
        self._jacobian = jacobian

    def jacobian(self, t: float, y: np.ndarray, params: object) -> np.ndarray:
        return self._jacobian


def test_the_relaxation_time_is_the_slowest_decay_and_leaves_out_a_free_body_split_by_rounding():
    """A damped oscillator x'' + c x' + k x = 0 decays at c / 2. Beside it a free body (a wheel off
    the road: x'' = 0, a defective zero eigenvalue) whose Jacobian entry carries a rounding error
    of the oscillator's stiffness (1e-13, about eps k) splits into +-sqrt(1e-13) = +-3.2e-7: no
    decay, which must not read as tau = 3e6 s."""
    k, c = 400.0, 0.5
    oscillator = np.array([[0.0, 1.0], [-k, -c]])
    assert relaxation_time(_Linear(oscillator), None) == pytest.approx(2.0 / c, rel=1e-12)
    free_body = np.array([[0.0, 1.0], [1e-13, 0.0]])
    both = np.block([[oscillator, np.zeros((2, 2))], [np.zeros((2, 2)), free_body]])
    assert np.sort(np.abs(np.linalg.eigvals(both).real))[0] == pytest.approx(math.sqrt(1e-13), rel=1e-6)
    assert relaxation_time(_Linear(both), None) == pytest.approx(2.0 / c, rel=1e-12)
    slow = np.array([[0.0, 1.0], [-k, -1e-3]])  # a real decay, 5e-4 1/s, slow as it is, stays
    assert relaxation_time(_Linear(np.block([[slow, np.zeros((2, 2))], [np.zeros((2, 2)), free_body]])), None) == (
        pytest.approx(2e3, rel=1e-9)
    )
    assert np.isnan(relaxation_time(_Linear(np.array([[0.0, 1.0], [-k, 0.0]])), None))  # nothing decays
    # beside a stiff part (|lambda| = 1e4), a slow oscillation decaying at 1e-3 1/s is a real decay
    stiff, gentle = np.array([[0.0, 1.0], [-1e8, -10.0]]), np.array([[0.0, 1.0], [-1.0, -2e-3]])
    pair = np.block([[stiff, np.zeros((2, 2))], [np.zeros((2, 2)), gentle]])
    assert relaxation_time(_Linear(pair), None) == pytest.approx(1e3, rel=1e-6)


def test_the_contact_car_whose_rear_tyre_starts_off_the_road_relaxes_like_its_damped_modes():
    """At alpha = 3.543 rad the road starts below the contact car's rear tyre: its wheel is a free
    body at t = 0. The decay time is then its slowest damped mode's (seconds), not 1e6 s."""
    from analysis import load_model

    model = load_model("halfcar_contact")
    p = model.params(None, alpha=3.54302)
    y = np.zeros(model.n_state)
    assert abs(model.rhs(0.0, y, p)[model.state_names.index("x_r_dot")]) > 9.81  # falling faster than g
    eigenvalues = np.linalg.eigvals(model.jacobian(0.0, y, p))
    damped = np.abs(eigenvalues.real)[np.abs(eigenvalues.imag) > 1.0]  # the oscillating modes
    assert relaxation_time(model, p) == pytest.approx(1.0 / damped.min(), rel=1e-12)
    assert relaxation_time(model, p) < 10.0
