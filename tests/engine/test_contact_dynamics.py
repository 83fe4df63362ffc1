"""Integrated motion of the cars that can leave the road, against exact truths.

(a) the lift-off onset of the linear quarter car against its transfer function; (b) the
mechanical energy of the undamped car dropped onto a road at rest, across many lift-offs
and landings; (c) a gentle road on which the tyres never unload and the stops never engage
gives the bilateral model's trajectory.
"""

from __future__ import annotations

import numpy as np
import pytest

from analysis import load_model
from analysis.engine.integrate import simulate
from analysis.engine.solver import Solver

G = 9.81


@pytest.fixture(scope="module")
def quarter():
    return load_model("quarter_car_contact")


@pytest.fixture(scope="module")
def half():
    return load_model("halfcar_contact")


def linear_quarter_car(p, f):
    """Complex amplitudes per unit road amplitude of the linear 2-DOF quarter car at ``f`` [Hz].

    Deviations from the static equilibrium, road ``r = Im(e^{i w t})``, ``s = i w``::

        m_s x_s'' = -Z_s (x_s - x_u)
        m_u x_u'' =  Z_s (x_s - x_u) - Z_t (x_u - r),     Z_s = k_s + c_s s, Z_t = k_t + c_t s

    The sprung mass seen from the wheel is the dynamic stiffness
    ``K_s = m_s s^2 Z_s / (m_s s^2 + Z_s)``, so ``X_u = Z_t / (m_u s^2 + K_s + Z_t)``,
    ``X_s = Z_s X_u / (m_s s^2 + Z_s)`` and the dynamic tyre tension
    ``F = Z_t (X_u - 1) = -Z_t (m_u s^2 + K_s) / (m_u s^2 + K_s + Z_t) = H``.

    Returns
    -------
    tuple
        ``(X_s, X_u, H)``.
    """
    s = 2j * np.pi * f
    z_s = p["k_s"] + p["c_su"] * s
    z_t = p["k_t"] + p["c_t"] * s
    k_sprung = p["m_s"] * s**2 * z_s / (p["m_s"] * s**2 + z_s)
    x_u = z_t / (p["m_u"] * s**2 + k_sprung + z_t)
    x_s = z_s * x_u / (p["m_s"] * s**2 + z_s)
    return x_s, x_u, z_t * (x_u - 1)


def loses_contact(model, p, f, amplitude, periods=12, keep=6):
    """Start on the linear steady state; did the tyre force reach zero over the last ``keep`` periods?"""
    x_s, x_u, _ = linear_quarter_car(p, f)
    w = 2 * np.pi * f
    y0 = amplitude * np.array([x_s.imag, x_u.imag, w * x_s.real, w * x_u.real])
    q = model.params(p, A=amplitude, f=f)
    trajectory = simulate(model, q, periods / f, y0=y0, sample_dt=1 / f / 512, solver=Solver(rtol=1e-10, atol=1e-12))
    late = trajectory.t >= (periods - keep) / f
    force = model.outputs(trajectory.t[late], trajectory.y[late], q)[:, model.output_names.index("tyre.force")]
    return bool(force.min() <= 0.0)


@pytest.mark.parametrize("f", [3.0, 6.0, 9.5, 12.0, 20.0])
def test_lift_off_onset_matches_the_linear_transfer_function(quarter, f):
    """A_c(f) = (m_s + m_u) g / |H(f)|: contact holds until the dynamic tyre force reaches the static load.

    Linear springs (n = 1, the cm and SI readings agree), a symmetric suspension damper, stops
    1 m away. The undamped wheel-hop frequency sqrt((k_s + k_t)/m_u)/(2 pi) is 9.5 Hz; the
    frequencies run across and beyond it. Bisection in A on "the tyre force reached zero".
    """
    p = quarter.params(n_s=1.0, n_t=1.0, c_sd=500.0, c_su=500.0, gap_jounce=1.0, gap_rebound=1.0)
    theory = (p["m_s"] + p["m_u"]) * p["g"] / abs(linear_quarter_car(p, f)[2])
    lo, hi = 0.7 * theory, 1.3 * theory
    assert not loses_contact(quarter, p, f, lo) and loses_contact(quarter, p, f, hi)
    while hi - lo > 1e-3 * theory:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if loses_contact(quarter, p, f, mid) else (mid, hi)
    assert 0.5 * (lo + hi) == pytest.approx(theory, rel=1e-2)


def power_spring(k, n, d):
    """Potential of eq. (1) in the cm reading: k l^2 |D/l|^(n+1)/(n+1), l = 1/100."""
    ell = 0.01
    return k * ell**2 * np.abs(d / ell) ** (n + 1) / (n + 1)


def mechanical_energy(model, p, t, y):
    """Kinetic + gravity + springs + tyres while compressed + stops while engaged (from the outputs)."""
    out = model.outputs(t, y, p)
    o = dict(zip(model.output_names, out.T))
    if model.name == "halfcar_contact":
        x_b, _, x_f, x_r, v_b, w, v_f, v_r = y.T
        kinetic = (p["m_b"] * v_b**2 + p["J"] * w**2 + p["m_f"] * v_f**2 + p["m_r"] * v_r**2) / 2
        gravity = p["g"] * (p["m_b"] * x_b + p["m_f"] * x_f + p["m_r"] * x_r)
        springs = [("front_suspension_spring", "k_f2", "n_f2"), ("rear_suspension_spring", "k_r2", "n_r2")]
        tyres = [("front_tyre", "k_f1", "n_f1"), ("rear_tyre", "k_r1", "n_r1")]
        stops = [(f"{w}_{d}_stop", f"k_{d}_{w[0]}") for w in ("front", "rear") for d in ("jounce", "rebound")]
    else:
        x_s, x_u, v_s, v_u = y.T
        kinetic = (p["m_s"] * v_s**2 + p["m_u"] * v_u**2) / 2
        gravity = p["g"] * (p["m_s"] * x_s + p["m_u"] * x_u)
        springs, tyres = [("suspension_spring", "k_s", "n_s")], [("tyre", "k_t", "n_t")]
        stops = [("jounce_stop", "k_jounce"), ("rebound_stop", "k_rebound")]
    energy = kinetic + gravity
    for name, k, n in springs:
        energy += power_spring(p[k], p[n], o[f"{name}.deformation"])
    for name, k, n in tyres:
        energy += power_spring(p[k], p[n], np.minimum(o[f"{name}.deformation"], 0.0))
    for name, k in stops:
        energy += p[k] * np.maximum(o[f"{name}.penetration"], 0.0) ** 3 / 3
    return energy, [o[f"{name}.deformation"] for name, _, _ in tyres]


UNDAMPED = {
    "halfcar_contact": dict(c_f2u=0.0, c_f2d=0.0, c_r2u=0.0, c_r2d=0.0, c_f1=0.0, c_r1=0.0),
    "quarter_car_contact": dict(c_su=0.0, c_sd=0.0, c_t=0.0),
}
DROP = {"halfcar_contact": [0.3, 0.02, 0.3, 0.3, 0, 0, 0, 0], "quarter_car_contact": [0.3, 0.3, 0, 0]}


@pytest.mark.parametrize("name", list(UNDAMPED))
def test_energy_is_conserved_across_lift_offs_and_landings(name):
    """No damping, no road motion, dropped from 30 cm: E(t) = E(0) to the integrator's tolerance.

    The motion is chaotic, so the run's sequence of lift-offs, landings and stop impacts, and its
    energy error, change with the last bit of the arithmetic. Over starts displaced by 1e-13 the
    largest error was 2e-8 of the drop's energy at rtol 1e-11 (and up to 4e-6 at rtol 1e-10,
    from single under-resolved impacts), hence rtol 1e-11 and a bound of 1e4 rtol. It is read at
    the samples where no travel stop is engaged: inside a stop the energy moves by the stop's
    force (up to 5e4 N) times the dense output's interpolation error, which rtol does not bound.
    """
    model = load_model(name)
    p = model.params(A=0.0, **UNDAMPED[name])
    rtol = 1e-11
    trajectory = simulate(model, p, 20.0, y0=DROP[name], sample_dt=1e-3, solver=Solver(rtol=rtol, atol=rtol * 1e-2))
    energy, tyres = mechanical_energy(model, p, trajectory.t, trajectory.y)
    events = sum(int(np.count_nonzero(np.diff(np.sign(d)))) for d in tyres)
    assert events >= 20
    out = dict(zip(model.output_names, model.outputs(trajectory.t, trajectory.y, p).T))
    free = np.all([v < 0 for k, v in out.items() if k.endswith("stop.penetration")], axis=0)
    assert free.mean() > 0.2  # the run spends time between impacts
    rest, _ = mechanical_energy(model, p, np.zeros(1), np.zeros((1, model.n_state)))
    drop = energy[0] - rest[0]  # the energy the drop put in, > 0
    error = np.max(np.abs(energy[free] - energy[0])) / drop
    assert error <= 1e4 * rtol, error


GENTLE = {
    "halfcar_contact": ("halfcar", dict(A=0.005, f=1.2)),
    "quarter_car_contact": ("quarter_car", dict(A=0.003, f=1.0)),
}


@pytest.mark.parametrize("name", list(GENTLE))
def test_a_gentle_road_gives_the_bilateral_trajectory(name):
    """Tyres never unload, stops never engage: the contact model's trajectory is the bilateral one."""
    bilateral_name, road = GENTLE[name]
    model, bilateral = load_model(name), load_model(bilateral_name)
    p = model.params(**road)
    q = {k: v for k, v in p.items() if k in bilateral.parameters}
    mine = simulate(model, p, 30.0)
    theirs = simulate(bilateral, q, 30.0)
    out = dict(zip(model.output_names, model.outputs(mine.t, mine.y, p).T))
    assert min(v.min() for k, v in out.items() if k.endswith("tyre.force")) > 0
    assert max(v.max() for k, v in out.items() if k.endswith("stop.penetration")) < 0
    np.testing.assert_allclose(mine.y, theirs.y, rtol=0, atol=1e-10)
