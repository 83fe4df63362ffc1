"""derivation.spec: declarative specs are checked, and a user's own spec file runs through the pipeline."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from analysis import load_model
from derivation.lagrange import derive
from derivation.spec import ModelSpec, SpecError
from derivation.statics import static_deflections


def oscillator(name: str = "osc", f_default: float = 1.0):
    spec = ModelSpec(name, title="test oscillator", spring_units="si")
    m = spec.parameter("m", 2.0, "kg", "mass", kind="mass")
    k = spec.parameter("k", 50.0, "N/m", "stiffness", kind="stiffness")
    f = spec.parameter("f", f_default, "Hz", "forcing frequency", kind="frequency")
    x = spec.coordinate("x", "m", "height")
    spec.point_mass("mass", m, x)
    spec.spring("spring", k, 1, upper=x, lower=0)
    spec.forcing_period = 1 / f
    return spec


def test_undeclared_symbol_is_an_error():
    import sympy as sp

    spec = oscillator()
    spec.damper("ghost", sp.Symbol("c_ghost"), upper=spec.coordinates[0].symbol, lower=0)
    with pytest.raises(SpecError, match=r"undeclared symbol.*c_ghost \(declare each with parameter\(\)"):
        derive(spec)


def test_a_time_symbol_of_its_own_is_named_as_such():
    import sympy as sp

    spec = oscillator()
    spec.force("drift", 1.0, sp.Symbol("t"), height=spec.coordinates[0].symbol)
    with pytest.raises(SpecError, match=r"undeclared symbol\(s\) t \(time is derivation.spec.t, not a new Symbol"):
        derive(spec)


def test_duplicate_names_unknown_kinds_and_bad_defaults():
    spec = oscillator()
    with pytest.raises(SpecError, match="used twice"):
        spec.parameter("m", 1.0, "kg", "again", kind="mass")
    with pytest.raises(SpecError, match="unknown kind"):
        spec.parameter("z", 1.0, "-", "?", kind="colour")
    with pytest.raises(SpecError, match="outside"):
        spec.parameter("n", 0.5, "1", "exponent", kind="exponent")


def test_a_name_that_is_not_a_c_identifier_is_an_error():
    spec = oscillator()
    spec.name = "lin-osc"
    with pytest.raises(SpecError, match=r"'lin-osc' must be a C identifier"):
        derive(spec)


def test_a_mass_matrix_singular_at_rest_is_an_error_naming_the_coordinate():
    """A pendulum bob as a point mass: its height -L cos(th) does not move at th = 0 to first order."""
    import sympy as sp

    spec = ModelSpec("pendulum", spring_units="si")
    m = spec.parameter("m", 1.0, "kg", "bob", kind="mass")
    length = spec.parameter("L", 1.0, "m", "arm", kind="length")
    f = spec.parameter("f", 1.0, "Hz", "forcing frequency", kind="frequency")
    th = spec.coordinate("th", "rad", "angle")
    spec.point_mass("bob", m, -length * sp.cos(th))
    spec.forcing_period = 1 / f
    with pytest.raises(SpecError, match=r"singular at rest.*coordinate\(s\) th carry no inertia.*pitching_body"):
        derive(spec)
    spec.bodies.clear()
    spec.point_mass("bob", m, length * sp.sin(th))  # moves vertically at th = 0: a mass matrix m L^2 there
    assert derive(spec).mass_matrix.subs(th, 0) == sp.Matrix([[m * length**2]])


def test_masses_of_very_different_size_are_not_taken_for_a_singular_mass_matrix():
    """1e6 kg beside 1e-6 kg: a condition number of 1e12, but each coordinate has its inertia."""
    import sympy as sp

    spec = ModelSpec("two", spring_units="si")
    heavy = spec.parameter("m_heavy", 1e6, "kg", "a heavy mass", kind="mass")
    light = spec.parameter("m_light", 1e-6, "kg", "a light mass", kind="mass")
    f = spec.parameter("f", 1.0, "Hz", "forcing frequency", kind="frequency")
    x, y = spec.coordinate("x", "m", "heavy height"), spec.coordinate("y", "m", "light height")
    spec.point_mass("heavy", heavy, x)
    spec.point_mass("light", light, y)
    spec.forcing_period = 1 / f
    assert derive(spec).mass_matrix == sp.diag(heavy, light)


def test_missing_forcing_period_is_an_error():
    spec = oscillator()
    spec.forcing_period = None
    with pytest.raises(SpecError, match="forcing_period"):
        derive(spec)


def test_a_forcing_period_that_is_not_a_positive_time_is_an_error():
    """A sign slip (T = -1 / f) was loaded, and every study then failed far from the spec."""
    spec = oscillator()
    spec.forcing_period = -1 / spec.parameters[2].symbol
    with pytest.raises(SpecError, match=r"forcing_period = -1/f is -1\.0* s at the parameters' defaults: it must be"):
        derive(spec)
    spec.forcing_period = 1 / (spec.parameters[2].symbol - 1)  # 1/0 at f = 1 Hz
    with pytest.raises(SpecError, match=r"forcing_period = 1/\(f - 1\) is zoo s"):
        derive(spec)


def test_a_forcing_period_that_is_not_a_positive_time_at_the_parameters_given_is_a_parameter_error():
    from analysis import poincare
    from analysis.engine.model import ParameterError, model_from_spec

    spec = oscillator("osc_shifted", f_default=2.0)
    spec.forcing_period = 1 / (spec.parameters[2].symbol - 1)  # 1 s at the default
    model = model_from_spec(spec)
    assert model.forcing_period(None) == 1.0
    with pytest.raises(ParameterError, match=r"T = -2\.0 s at these parameters \(the spec's forcing_period = "):
        model.forcing_period({"f": 0.5})
    with pytest.raises(ParameterError, match="must be a positive, finite time"):
        poincare(model, {"f": 0.5}, 10, 2)


def test_undetermined_preloads_are_an_error():
    import sympy as sp

    spec = oscillator()
    spec.set_gravity(spec.parameter("g", 9.81, "m/s^2", "gravity", kind="acceleration"))
    spec.spring("second spring", sp.Symbol("k", positive=True), 1, upper=spec.coordinates[0].symbol, lower=0)
    with pytest.raises(SpecError, match="does not determine the preloads"):
        static_deflections(spec)


def test_user_spec_file_runs_through_the_whole_pipeline(tmp_path):
    """A hanging mass on a linear spring: m x'' = -k (x - Delta) - m g with Delta = -m g / k... here loaded."""
    path = tmp_path / "hanging.py"
    path.write_text(
        textwrap.dedent(
            """
            from derivation.spec import ModelSpec

            def spec():
                s = ModelSpec("hanging_mass", title="mass on a spring under gravity", spring_units="si")
                m = s.parameter("m", 3.0, "kg", "mass", kind="mass")
                k = s.parameter("k", 300.0, "N/m", "stiffness", kind="stiffness")
                c = s.parameter("c", 2.0, "kg/s", "damping", kind="damping")
                g = s.parameter("g", 9.81, "m/s^2", "gravity", kind="acceleration")
                w = s.parameter("w", 5.0, "rad/s", "forcing", kind="frequency")
                x = s.coordinate("x", "m", "height")
                s.point_mass("mass", m, x)
                s.set_gravity(g)
                s.spring("spring", k, 1, upper=x, lower=0, deflection="Delta")
                s.damper("damper", c, upper=x, lower=0)
                s.forcing_period = 2 * 3.141592653589793 / w
                return s
            """
        )
    )
    model = load_model(path)
    p = model.default_params()
    assert model.state_names == ("x", "x_dot")
    assert model.derived(p)["Delta"] == pytest.approx(p["m"] * p["g"] / p["k"], rel=1e-14)
    y = np.array([0.02, -0.3])
    expected = [-0.3, (-p["k"] * 0.02 - p["c"] * -0.3) / p["m"]]  # gravity balanced by the preload
    assert model.rhs(0.0, y, p) == pytest.approx(expected, rel=1e-13)


def test_unfreeze_drops_a_spec_files_freeze(tmp_path):
    from analysis import FrozenParameterError

    path = tmp_path / "frozen_spring.py"
    path.write_text(
        textwrap.dedent(
            """
            import sympy as sp
            from derivation.spec import ModelSpec

            def spec():
                s = ModelSpec("frozen_spring", spring_units="si")
                m = s.parameter("m", 1.0, "kg", "mass", kind="mass")
                k = s.parameter("k", 10.0, "N/m", "stiffness", kind="stiffness")
                n = s.parameter("n", 1.5, "1", "exponent", kind="exponent")
                f = s.parameter("f", 1.0, "Hz", "forcing", kind="frequency")
                x = s.coordinate("x", "m", "height")
                s.point_mass("mass", m, x)
                s.spring("spring", k, n, upper=x, lower=0)
                s.forcing_period = 1 / f
                s.freeze(n=sp.Rational(3, 2))
                return s
            """
        )
    )
    with pytest.raises(FrozenParameterError, match=r"n frozen at 1\.5"):
        load_model(path).params(n=2.0)
    free = load_model(path, unfreeze=True)
    assert free.params(n=2.0)["n"] == 2.0 and free.name == "frozen_spring_free"
