"""The 4-DOF half-car of Zhu & Ishitobi (2004), Fig. 1 and Table 1.

Coordinates (all zero at the static equilibrium): body heave ``x_b`` (up),
body pitch ``theta``, front and rear wheel heave ``x_f``, ``x_r`` (up).
The pitch sign follows the paper's deformations
``D_bf2 = x_b - Delta_sf2 - x_f - l_f sin(theta)`` and
``D_br2 = x_b - Delta_sr2 - x_r + l_r sin(theta)``: the body's front
attachment point sits at height ``x_b - l_f sin(theta)``, so positive theta
lowers the front (nose down).

Defaults: Table 1; the dampers of Section 3 (c_f2u = c_r2u = 500 kg/s with
c_u/c_d = 1.39, so c_f2d = c_r2d = 500/1.39 = 359.71 kg/s; c_f1 = c_r1 = 10
kg/s); the road of Fig. 7 (A = 0.08 m, f = 3.6 Hz, alpha = pi/9). The paper
does not state g: 9.81 m/s^2 is our choice.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import sympy as sp

from ..spec import ModelSpec

REFERENCE = (
    "Q. Zhu, M. Ishitobi, Chaos and bifurcations in a nonlinear vehicle model, "
    "J. Sound Vib. 275 (2004) 1136-1146, doi:10.1016/j.jsv.2003.10.016"
)

#: Exponents of Table 1, frozen into the generated code (``|D|^1.5 -> D sqrt|D|``).
TABLE1_EXPONENTS = {
    "n_f2": sp.Rational(3, 2),
    "n_r2": sp.Rational(3, 2),
    "n_f1": sp.Rational(5, 4),
    "n_r1": sp.Rational(5, 4),
}


def _table1_parameters(spec: ModelSpec) -> SimpleNamespace:
    """Declare the half-car's parameters (Table 1, the dampers of Section 3, the road); their symbols by name."""
    P = spec.parameter
    P("m_b", 1180.0, "kg", "vehicle body mass", kind="mass")
    P("J", 633.615, "kg m^2", "vehicle body pitch inertia", kind="inertia")
    P("m_f", 50.0, "kg", "front unsprung mass", kind="mass")
    P("m_r", 45.0, "kg", "rear unsprung mass", kind="mass")
    P("l_f", 1.123, "m", "front length (CG to front axle)", kind="length")
    P("l_r", 1.377, "m", "rear length (CG to rear axle)", kind="length")
    P("k_f2", 36952.0, "N/m", "front suspension spring stiffness (Table 1)", kind="stiffness")
    P("k_r2", 30130.0, "N/m", "rear suspension spring stiffness (Table 1)", kind="stiffness")
    P("k_f1", 140000.0, "N/m", "front tyre stiffness (Table 1)", kind="stiffness")
    P("k_r1", 140000.0, "N/m", "rear tyre stiffness (Table 1)", kind="stiffness")
    P("n_f2", 1.5, "1", "front suspension spring exponent", kind="exponent")
    P("n_r2", 1.5, "1", "rear suspension spring exponent", kind="exponent")
    P("n_f1", 1.25, "1", "front tyre spring exponent", kind="exponent")
    P("n_r1", 1.25, "1", "rear tyre spring exponent", kind="exponent")
    P("c_f2u", 500.0, "kg/s", "front suspension damping in rebound (tension)", kind="damping")
    P(
        "c_f2d",
        500.0 / 1.39,
        "kg/s",
        "front suspension damping in compression",
        kind="damping",
        note="c_f2u / c_f2d = 1.39",
    )
    P("c_r2u", 500.0, "kg/s", "rear suspension damping in rebound (tension)", kind="damping", sweep=(0.0, 3000.0))
    P(
        "c_r2d",
        500.0 / 1.39,
        "kg/s",
        "rear suspension damping in compression",
        kind="damping",
        note="c_r2u / c_r2d = 1.39",
    )
    P("c_f1", 10.0, "kg/s", "front tyre damping", kind="damping")
    P("c_r1", 10.0, "kg/s", "rear tyre damping", kind="damping")
    P("A", 0.08, "m", "road amplitude", kind="amplitude")
    P("f", 3.6, "Hz", "road (forcing) frequency", kind="frequency", sweep=(0.01, 6.0))
    P("alpha", math.pi / 9, "rad", "phase of the rear road input", kind="angle", sweep=(0.0, 2 * math.pi))
    P(
        "g",
        9.81,
        "m/s^2",
        "gravitational acceleration",
        kind="acceleration",
        note="not given in the paper; 9.81 m/s^2 assumed",
    )
    return SimpleNamespace(**{p.name: p.symbol for p in spec.parameters})


def halfcar(units: str = "cm", *, freeze_exponents: bool = True, unilateral_tyres: bool = False) -> ModelSpec:
    """The paper's half-car; ``units`` selects the reading of eq. (1) ("cm" or "si").

    Parameters
    ----------
    units : str, optional
        The reading of eq. (1): ``"cm"`` (as printed, the default) or ``"si"``.
    freeze_exponents : bool, optional
        Build Table 1's exponents into the generated code.
    unilateral_tyres : bool, optional
        Put each tyre's spring and damper into one unilateral contact (the wheel can leave
        the road; see :mod:`derivation.models.contact`).

    Returns
    -------
    ModelSpec
        The spec.
    """
    reading = {
        "cm": "eq. (1) read as printed: D in cm, k in N/cm = Table 1 value / 100",
        "si": "eq. (1) read in SI: D in m, k in N/m as in Table 1",
    }
    if units not in reading:
        raise ValueError(f"units={units!r}: use 'cm' (the paper's eq. (1)) or 'si'")
    spec = ModelSpec(
        name="halfcar" if units == "cm" else "halfcar_si",
        title="Zhu & Ishitobi (2004) nonlinear half-car, " + reading[units],
        description=__doc__ or "",
        reference=REFERENCE,
        spring_units=units,
    )
    q = _table1_parameters(spec)

    x_b = spec.coordinate("x_b", "m", "body heave at the centre of mass (up)")
    theta = spec.coordinate("theta", "rad", "body pitch (positive lowers the front)")
    x_f = spec.coordinate("x_f", "m", "front unsprung mass heave (up)")
    x_r = spec.coordinate("x_r", "m", "rear unsprung mass heave (up)")

    spec.pitching_body("body", q.m_b, q.J, heave=x_b, pitch=theta)
    spec.point_mass("front wheel", q.m_f, x_f)
    spec.point_mass("rear wheel", q.m_r, x_r)
    spec.set_gravity(q.g)

    front = x_b - q.l_f * sp.sin(theta)
    rear = x_b + q.l_r * sp.sin(theta)
    x_fd = spec.base_excitation("front road", "x_fd", amplitude=q.A, frequency=q.f)
    x_rd = spec.base_excitation("rear road", "x_rd", amplitude=q.A, frequency=q.f, phase=q.alpha)

    spec.spring("front suspension spring", q.k_f2, q.n_f2, upper=front, lower=x_f, deflection="Delta_sf2")
    spec.spring("rear suspension spring", q.k_r2, q.n_r2, upper=rear, lower=x_r, deflection="Delta_sr2")
    if unilateral_tyres:
        spec.contact("front tyre", q.k_f1, q.n_f1, q.c_f1, upper=x_f, lower=x_fd, deflection="Delta_sf1")
        spec.contact("rear tyre", q.k_r1, q.n_r1, q.c_r1, upper=x_r, lower=x_rd, deflection="Delta_sr1")
    else:
        spec.spring("front tyre spring", q.k_f1, q.n_f1, upper=x_f, lower=x_fd, deflection="Delta_sf1")
        spec.spring("rear tyre spring", q.k_r1, q.n_r1, upper=x_r, lower=x_rd, deflection="Delta_sr1")
    spec.asymmetric_damper("front suspension damper", q.c_f2u, q.c_f2d, upper=front, lower=x_f)
    spec.asymmetric_damper("rear suspension damper", q.c_r2u, q.c_r2d, upper=rear, lower=x_r)
    if not unilateral_tyres:
        spec.damper("front tyre damper", q.c_f1, upper=x_f, lower=x_fd)
        spec.damper("rear tyre damper", q.c_r1, upper=x_r, lower=x_rd)
    spec.forcing_period = 1 / q.f
    spec.observe(x_b, theta, x_f, x_r, section=theta)
    if freeze_exponents:
        spec.freeze(**TABLE1_EXPONENTS)
    return spec
