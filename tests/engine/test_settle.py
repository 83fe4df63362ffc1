"""analysis.engine.settle: the window of a run from rest, computed from the periodic orbit it settles on."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from analysis import load_model
from analysis.engine.integrate import Grid, run_segment
from analysis.engine.lyapunov import batch_stderr, lyapunov_spectrum
from analysis.engine.orbits import period_of
from analysis.engine.settle import ALIGN_PERIODS, measure_window
from analysis.engine.solver import Solver
from analysis.studies.bifurcation import SETTLE, SWEEP_SOLVER, bifurcation
from analysis.studies.chaos_map import chaos_map

# A linear damped oscillator x'' + c x' + k1 x = F cos(w t): its steady state and its Floquet
# multipliers are known in closed form. (The spec needs k3 > 0: 1e-12 changes X by about 1e-11.)
LINEAR = {"m": 1.0, "c": 0.4, "k1": 1.0, "k3": 1e-12, "F": 1.0, "w": 0.8}


def _window(model, params, settle, *, periods=1440, keep=250):
    return measure_window(
        model, params, SWEEP_SOLVER, periods=periods, keep=keep, max_per_period=16, settle=settle, max_period=32
    )


def test_linear_oscillator_settles_on_its_closed_form_orbit(models):
    """Steady state X cos(w t - phi) with X = F / sqrt((k1 - w^2)^2 + (c w)^2), tan(phi) = c w / (k1 - w^2);
    both Floquet multipliers have modulus exp(-c T / 2); lambda_1 over the window tends to -c/2."""
    model = models["duffing"]
    p = model.params(LINEAR)
    c, k1, w, F = (LINEAR[k] for k in ("c", "k1", "w", "F"))
    amplitude = F / math.hypot(k1 - w * w, c * w)
    phi = math.atan2(c * w, k1 - w * w)
    period = 2 * math.pi / w
    window = _window(model, p, SETTLE, periods=300, keep=100)
    orbit = window.orbit
    assert orbit is not None and orbit.periods == 1 and orbit.start < 100
    assert orbit.multiplier == pytest.approx(math.exp(-c * period / 2), rel=1e-6)
    expected = [amplitude * math.cos(phi), amplitude * w * math.sin(phi)]
    assert np.allclose(window.samples, expected, rtol=0, atol=1e-6 * amplitude)
    assert window.maxabs[0] == pytest.approx(amplitude, rel=1 - math.cos(math.pi / 16))
    assert window.log_r / (100 * period) == pytest.approx(-c / 2, abs=2e-3)


def test_lambda1_leaves_out_the_tangent_vectors_alignment():
    """docs/examples/oscillator.py: one degree of freedom whose Floquet multipliers on its periodic
    orbit are a complex pair, so lambda_1 = lambda_2 = -c / (2 m) = -1 1/s exactly. Its natural
    frequency is 20 rad/s: the window's start vector, a unit displacement, stretches about 20-fold
    into its first velocity, which the estimate over the whole 40-period window takes for growth
    (-0.79). Leaving out 1 to 20 periods, on the integrated and on the orbit's path, the re-
    normalisation ending the last period left out is at its end (the integrator's first step end
    after it), and lambda_1 is -1 to the window's oscillation. The standard error needs 10 blocks
    of two re-normalisations after the alignment: none for a window of 28 periods, one for 29."""
    model = load_model(Path(__file__).resolve().parents[2] / "docs" / "examples" / "oscillator.py")
    p = model.params(c=2.0)
    period = model.forcing_period(p)
    for settle in (None, SETTLE):
        window = measure_window(model, p, SWEEP_SOLVER, periods=200, keep=40, settle=settle)
        assert window.lambda1(period, align=0)[0] > -0.85, settle
        for align in (1, 5, 10, 20):
            assert window.lambda1(period, align=align)[0] == pytest.approx(-1.0, abs=0.06), (settle, align)
            end = window.history[align - 1, 0] / period - (160 + align)
            assert 0 <= end < 0.1, (settle, align)
        long = measure_window(model, p, SWEEP_SOLVER, periods=2200, keep=2000, settle=settle)
        assert long.lambda1(period)[0] == pytest.approx(-1.0, abs=2e-3), settle
        errors = [measure_window(model, p, SWEEP_SOLVER, periods=200, keep=k, settle=settle).lambda1(period)[1]
                  for k in (28, 29)]  # fmt: skip
        assert np.isnan(errors[0]) and np.isfinite(errors[1]), settle


def test_the_sweeps_take_lambda1_s_alignment_from_their_protocol(models):
    """A sweep point's lambda_1 leaves out the periods its protocol names (recorded, so that a sweep
    stored under another alignment is not resumed); a sweep without lambda_1 records none."""
    model = models["duffing"]
    p = model.params(LINEAR)
    T = model.forcing_period(p)
    window = _window(model, p, SETTLE, periods=60, keep=40)
    sweeps = [
        bifurcation(model, LINEAR, "c", [0.4], periods=60, keep=40),
        chaos_map(model, LINEAR, "c", [0.4], "w", [0.8], periods=60, keep=40),
    ]
    for sweep in sweeps:
        assert sweep.protocol["lambda1_align"] == ALIGN_PERIODS
        seen = []
        for align in (1, ALIGN_PERIODS):
            point = sweep.task(model, p, {**sweep.protocol, "lambda1_align": align})
            seen.append(float(np.asarray(point["lambda1"])[0]))
            assert seen[-1] == pytest.approx(window.lambda1(T, align=align)[0], rel=1e-9), (sweep.name, align)
        assert seen[0] != seen[1]
    assert bifurcation(model, LINEAR, "c", [0.4], periods=60, keep=40, lyapunov=False).protocol["lambda1_align"] is None
    for bad in (-1, 2.5, True, float("nan")):
        with pytest.raises(ValueError, match=r"align=.* must be a whole number of periods >= 0"):
            window.lambda1(T, align=bad)


@pytest.mark.slow
def test_lambda1_of_a_periodic_halfcar_window_agrees_with_the_spectrum(halfcar):
    """At alpha = 180 degrees the half-car is periodic: the paper's 250-period window and 4000 periods
    of the variational equations after the same transient agree within the window's 3 standard
    errors (before the alignment was left out: -0.018 against -0.064 1/s)."""
    p = halfcar.params(alpha=math.pi)
    spectrum = lyapunov_spectrum(halfcar, p, n_transient_periods=1190, n_periods=4000, solver=SWEEP_SOLVER)
    for settle in (None, SETTLE):
        lam, stderr = _window(halfcar, p, settle).lambda1(halfcar.forcing_period(p))
        assert abs(lam - spectrum.exponents[0]) < 3 * stderr + 3 * spectrum.stderr[0], settle


@pytest.mark.parametrize(
    ("f", "alpha_deg", "periods", "total"),
    [(3.814, 183.4, 1, 1440), (5.802, 41.7, 2, 1440), (5.802, 41.7, 2, 1441)],
    ids=["period-1", "period-2", "period-2-other-phase"],
)
def test_halfcar_window_from_the_orbit_matches_the_integrated_one(halfcar, f, alpha_deg, periods, total):
    """The protocol integrated in full against the window computed from the settled orbit: strobe
    states and amplitudes within the settling distance. lambda_1 against the protocol integrated
    at rtol 1e-10: the orbit's Jacobians are integrated at 1e-3 the sweep's tolerances, so it
    agrees with that reference to 2e-5 1/s, closer than the protocol at the sweep's own rtol 1e-7."""
    p = halfcar.params({"f": f, "alpha": math.radians(alpha_deg)})
    full, settled = _window(halfcar, p, None, periods=total), _window(halfcar, p, SETTLE, periods=total)
    assert full.orbit is None and settled.orbit is not None
    assert settled.orbit.periods == periods == period_of(full.samples, max_period=32)
    assert settled.orbit.distance <= SETTLE and settled.orbit.multiplier < 1
    scale = np.abs(full.samples).max(axis=0)
    assert np.all(np.abs(settled.samples - full.samples) <= 5 * SETTLE * scale)
    assert np.all(np.abs(settled.maxabs - full.maxabs) <= 5 * SETTLE * full.maxabs)
    reference = measure_window(halfcar, p, Solver("dop853", 1e-10, 1e-12), periods=total, keep=250)
    T = halfcar.forcing_period(p)
    rate = 1 / (250 * T)
    assert settled.log_r * rate == pytest.approx(reference.log_r * rate, abs=2e-5)
    assert abs(settled.log_r - reference.log_r) <= abs(full.log_r - reference.log_r)
    assert settled.history.shape == full.history.shape
    # the integrator re-normalises at the first step end after each period end
    assert np.all(
        (settled.history[:, 0] <= full.history[:, 0] + 1e-9) & (full.history[:, 0] < settled.history[:, 0] + 0.05 * T)
    )
    assert np.isfinite(batch_stderr(settled.history[:, 0], settled.history[:, 1:], 10)[0])


def test_chaotic_point_is_integrated_as_without_settle(halfcar):
    """At f = 3.693 Hz, alpha = 330.2 degrees the motion is chaotic: the strobe states never
    repeat, no orbit is taken, and the run is the one without ``settle``, bit for bit."""
    p = halfcar.params({"f": 3.693, "alpha": math.radians(330.2)})
    window, plain = _window(halfcar, p, SETTLE), _window(halfcar, p, None)
    assert window.orbit is None
    assert period_of(window.samples, max_period=32) == 0 and window.log_r > 0
    assert np.array_equal(window.samples, plain.samples) and window.log_r == plain.log_r
    assert np.array_equal(window.history, plain.history) and np.array_equal(window.maxabs, plain.maxabs)


def test_repeat_ends_the_run_where_the_samples_repeat(models):
    """run_segment(repeat=...): the linear oscillator's strobe states repeat once its transient
    has decayed to 1e-3 (|mu| = exp(-c T / 2) per period); the run ends within a period of that
    sample, and its steps up to there are those of the run without the check."""
    model = models["duffing"]
    p = model.params(LINEAR)
    w, T = model.work(p), model.forcing_period(p)
    y0 = np.zeros(2)
    early = run_segment(model, w, 0.0, y0, 50 * T, SWEEP_SOLVER, period=T, samples=Grid(T, T, 50), repeat=(4, 1e-3))
    plain = run_segment(model, w, 0.0, y0, 50 * T, SWEEP_SOLVER, period=T, samples=Grid(T, T, 50))
    assert early.repeated == 1 and early.t < 50 * T
    n = len(early.samples)
    assert n * T <= early.t < (n + 1) * T
    np.testing.assert_array_equal(early.samples, plain.samples[:n])
    scale = np.abs(plain.samples[max(0, n - 9) : n]).max(axis=0) + SWEEP_SOLVER.atol
    assert np.all(np.abs(plain.samples[n - 1] - plain.samples[n - 2]) <= 1e-3 * scale)
    assert not np.all(np.abs(plain.samples[n - 2] - plain.samples[n - 3]) <= 1e-3 * scale)


def test_window_shorter_than_the_orbit(halfcar):
    """keep = 1 on a period-2 orbit: the window's samples and amplitudes are those of its one period."""
    p = halfcar.params({"f": 5.802, "alpha": math.radians(41.7)})
    for total in (1440, 1441):
        full = _window(halfcar, p, None, periods=total, keep=1)
        settled = _window(halfcar, p, SETTLE, periods=total, keep=1)
        assert settled.orbit is not None and settled.orbit.periods == 2
        scale = np.abs(settled.orbit.states).max(axis=0)
        assert np.all(np.abs(settled.samples - full.samples) <= 5 * SETTLE * scale)
        assert np.all(np.abs(settled.maxabs - full.maxabs) <= 5 * SETTLE * full.maxabs)


def test_no_settling_without_a_transient(models):
    """keep == periods leaves no transient to cut short."""
    model = models["duffing"]
    window = _window(model, model.params(LINEAR), SETTLE, periods=40, keep=40)
    assert window.orbit is None and window.samples.shape == (40, 2)


@pytest.mark.parametrize("settle", [0.0, -1e-6, 2e-3, 1.0, "1e-6", True])
def test_bad_settle_is_named(models, settle):
    model = models["duffing"]
    with pytest.raises(ValueError, match="settle="):
        _window(model, model.params(LINEAR), settle, periods=40, keep=10)
    with pytest.raises(ValueError, match="settle="):
        chaos_map(model, LINEAR, "F", [1.0], "w", [0.8], periods=40, keep=10, settle=settle)
    with pytest.raises(ValueError, match="settle="):
        bifurcation(model, LINEAR, "w", [0.8], periods=40, keep=10, settle=settle)


def test_bad_window_is_named(models):
    model = models["duffing"]
    with pytest.raises(ValueError, match="keep=50"):
        _window(model, model.params(LINEAR), SETTLE, periods=40, keep=50)
    for max_period in (0, 10**6):
        with pytest.raises(ValueError, match=f"max_period={max_period}"):
            measure_window(
                model, model.params(LINEAR), SWEEP_SOLVER, periods=40, keep=10, settle=SETTLE, max_period=max_period
            )


@pytest.mark.parametrize("align", [ALIGN_PERIODS, 0])
def test_the_window_without_a_standard_error_is_the_one_the_shortfall_names(models, align):
    """stderr_shortfall's bound is where Window.lambda1 starts to give an error: NaN one period below it,
    finite at it (with and without alignment periods); the message names --keep and the bound."""
    from analysis.engine.settle import stderr_shortfall

    model = models["duffing"]
    p = model.params(LINEAR)

    def stderr(keep):
        window = measure_window(model, p, SWEEP_SOLVER, periods=keep + 10, keep=keep)
        return window.lambda1(model.forcing_period(p), align=align)[1]

    bound = next(k for k in range(1, 60) if not stderr_shortfall(k, align=align))
    assert math.isnan(stderr(bound - 1)) and math.isfinite(stderr(bound))
    assert stderr_shortfall(bound - 1, align=align).startswith(f"--keep {bound - 1}:")
    assert f"fewer than {bound} kept periods" in stderr_shortfall(bound - 1, align=align)
