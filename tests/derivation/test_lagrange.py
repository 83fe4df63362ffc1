"""derivation.lagrange: Euler-Lagrange on the shipped specs equals equations derived by hand."""

from __future__ import annotations

import sympy as sp

from derivation.functions import spow, spring_energy, to_elementary
from derivation.lagrange import time_derivative
from derivation.spec import t


def sym(eom, name):
    spec = eom.spec
    table = {p.name: p.symbol for p in spec.parameters}
    table.update({s.name: s for s in eom.state + eom.qdd})
    table.update({s.deflection.name: s.deflection for s in spec.springs})
    return table[name]


def assert_same(a, b):
    assert sp.expand(to_elementary(a) - to_elementary(b)) == 0, sp.expand(to_elementary(a) - to_elementary(b))


def test_quarter_car_matches_hand_derivation(eoms):
    eom = eoms["quarter_car"]
    s = lambda n: sym(eom, n)  # noqa: E731
    cm = sp.Rational(1, 100)

    def spring(k, d, n):  # eq. (1) read in cm: (k/100) sgn(100 D)|100 D|^n
        return k * cm * sp.sign(d / cm) * sp.Abs(d / cm) ** n

    v = s("x_s_dot") - s("x_u_dot")
    c = sp.Piecewise((s("c_su"), v >= 0), (s("c_sd"), True))
    road = s("A") * sp.sin(2 * sp.pi * s("f") * t)
    f_s = spring(s("k_s"), s("x_s") - s("x_u") - s("Delta_s"), s("n_s"))
    f_t = spring(s("k_t"), s("x_u") - road - s("Delta_t"), s("n_t"))
    body = -f_s - c * v - s("m_s") * s("g")
    wheel = f_s + c * v - f_t - s("c_t") * (s("x_u_dot") - sp.diff(road, t)) - s("m_u") * s("g")
    assert eom.mass_matrix == sp.diag(s("m_s"), s("m_u"))
    assert_same(eom.forces[0], body)
    assert_same(eom.forces[1], wheel)
    assert eom.rhs[:2] == [s("x_s_dot"), s("x_u_dot")]


def test_duffing_matches_hand_derivation(eoms):
    eom = eoms["duffing"]
    s = lambda n: sym(eom, n)  # noqa: E731
    x, xd = s("x"), s("x_dot")
    # preload 0: Delta_1 = Delta_3 = 0 enter only through the substitution in codegen
    force = s("F") * sp.cos(s("w") * t) - s("c") * xd - s("k1") * (x - s("Delta_1")) - s("k3") * (x - s("Delta_3")) ** 3
    assert eom.mass_matrix == sp.Matrix([[s("m")]])
    assert_same(eom.forces[0], force)


def test_halfcar_mass_matrix_and_energy(eoms):
    eom = eoms["halfcar"]
    s = lambda n: sym(eom, n)  # noqa: E731
    assert eom.mass_matrix == sp.diag(s("m_b"), s("J"), s("m_f"), s("m_r"))
    expected_t = (
        s("m_b") * s("x_b_dot") ** 2
        + s("J") * s("theta_dot") ** 2
        + s("m_f") * s("x_f_dot") ** 2
        + s("m_r") * s("x_r_dot") ** 2
    ) / 2
    assert sp.expand(eom.kinetic - expected_t) == 0
    assert eom.state_names == ["x_b", "theta", "x_f", "x_r", "x_b_dot", "theta_dot", "x_f_dot", "x_r_dot"]


def test_spring_functions_have_the_stated_derivatives():
    d = sp.Symbol("d", real=True)
    n = sp.Symbol("n", positive=True)
    assert sp.diff(spring_energy(d, n), d) == spow(d, n)
    assert sp.diff(spow(d, n), d) == n * sp.Abs(d) ** (n - 1)
    # and they agree with the sign/Abs forms away from zero
    for value in (-0.7, 0.3, 2.5):
        for expo in (1, 1.25, 1.5, 3):
            a = float(to_elementary(spow(d, n)).subs({d: value, n: expo}))
            assert abs(a - (1 if value > 0 else -1) * abs(value) ** expo) < 1e-15


def test_time_derivative_uses_the_chain_rule():
    q, qd, qdd = sp.symbols("q qd qdd", real=True)
    expr = sp.sin(q) * qd + t**2
    assert sp.expand(time_derivative(expr, [q], [qd], [qdd]) - (sp.cos(q) * qd**2 + sp.sin(q) * qdd + 2 * t)) == 0


def test_a_force_that_depends_on_the_coordinates_enters_by_its_virtual_power():
    from derivation.lagrange import derive
    from derivation.spec import ModelSpec

    s = ModelSpec("feedback", spring_units="si")
    m = s.parameter("m", 1.0, "kg", "mass", kind="mass")
    J = s.parameter("J", 0.5, "kg m^2", "inertia", kind="inertia")
    a = s.parameter("a", 0.8, "m", "lever arm", kind="length")
    k = s.parameter("k", 100.0, "N/m", "stiffness", kind="stiffness")
    kf = s.parameter("kf", 30.0, "N/m", "feedback gain", kind="force")
    w = s.parameter("w", 2.0, "1/s", "forcing frequency", kind="frequency")
    x = s.coordinate("x", "m", "heave")
    th = s.coordinate("th", "rad", "pitch")
    s.pitching_body("body", m, J, x, th)
    s.spring("spring", k, 1, upper=x + a * sp.sin(th), lower=0, preload=0)
    tip = x + a * sp.sin(th)
    s.force("feedback", kf, -tip * sp.cos(w * t), height=tip)  # pushes the tip back, in time with the forcing
    s.forcing_period = 2 * sp.pi / w
    eom = derive(s)
    force = -kf * tip * sp.cos(w * t)
    spring_force = -k * tip
    no_preload = {s.springs[0].deflection: 0}  # preload 0 enters through codegen's substitution
    assert_same(eom.forces[0].subs(no_preload), spring_force + force)  # dh/dx = 1
    assert_same(eom.forces[1].subs(no_preload), (spring_force + force) * a * sp.cos(th))  # dh/dth = a cos(th)
