"""Eqs. (7)-(10) of Zhu & Ishitobi (2004) as printed, their typos, and the proof.

The transcription keeps the paper's notation: ``D_bf2``, ``D_br2``, the
damping coefficients ``c_f2``, ``c_r2`` switched by eq. (3) on the relative
velocity of the damper's ends, and the spring law of eq. (1). Eq. (1) is
ambiguous about units (D in cm and k in N/cm, but Table 1 in N/m), so the
transcription takes the *reading* of eq. (1) as an argument:

* ``"cm"``: ``k_s sgn(D)|D|^n`` with ``k_s = k/100`` (N/cm) and ``D`` in cm,
  i.e. ``(k/100) sgn(100 D)|100 D|^n`` in SI quantities;
* ``"si"``: ``k sgn(D)|D|^n`` with everything in SI.

Each :class:`Typo` is a substitution on the printed equation; applying them
all gives the corrected equations, which :func:`prove` compares with the
Euler-Lagrange result symbolically (the difference expands to zero) and
numerically (random states, times and parameters).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from .functions import to_elementary
from .lagrange import EquationsOfMotion
from .spec import LENGTH_UNITS, ModelSpec, t


@dataclass(frozen=True)
class PrintedEquation:
    """One of eqs. (7)-(10) as printed: ``lhs = rhs``.

    Attributes
    ----------
    number : int
        The equation's number.
    label : str
        What it describes.
    lhs, rhs : sympy.Expr
        Its sides.
    """

    number: int
    label: str
    lhs: sp.Expr
    rhs: sp.Expr


@dataclass(frozen=True)
class Typo:
    """A typo in a printed equation and its correction.

    Attributes
    ----------
    equation : int
        The equation's number.
    printed : sympy.Expr
        The subexpression as printed.
    corrected : sympy.Expr
        What it must be.
    reason : str
        Why.
    """

    equation: int
    printed: sp.Expr
    corrected: sp.Expr
    reason: str

    def apply(self, eq: PrintedEquation) -> PrintedEquation:
        """The equation with this typo corrected (unchanged if it is another equation).

        Parameters
        ----------
        eq : PrintedEquation
            A printed equation.

        Returns
        -------
        PrintedEquation
            The corrected equation.
        """
        if eq.number != self.equation:
            return eq
        lhs = eq.lhs.subs(self.printed, self.corrected)
        rhs = eq.rhs.subs(self.printed, self.corrected)
        if (lhs, rhs) == (eq.lhs, eq.rhs):
            raise AssertionError(f"typo {self.printed} -> {self.corrected} not found in eq. ({eq.number})")
        return PrintedEquation(eq.number, eq.label, lhs, rhs)


#: Remarks on the text around the equations that are not equation typos.
TEXT_NOTES = [
    "After eq. (10) the text reads 'The static deformations Delta_sf1 and Delta_sri (i = 1, 2) "
    "can be evaluated by Eq. (1)'; it means all four, Delta_sfi and Delta_sri for i = 1, 2.",
    "Eq. (1) states D in cm and k in N/cm, while Table 1 lists k in N/m. The default model "
    "reads eq. (1) as written (k/100 N/cm, D in cm); the SI reading is the model 'halfcar_si'.",
    "Section 3 says the fourth-order Runge-Kutta algorithm 'provided by MATLAB' with an "
    "absolute error tolerance; MATLAB's adaptive solver is ode45 (Dormand-Prince 5(4)). "
    "We provide both a fixed-step RK4 and an adaptive embedded pair (DOP853).",
    "The paper does not give g; we use 9.81 m/s^2.",
]


@dataclass
class Transcription:
    """Eqs. (7)-(10) as printed, their typos and the corrected equations.

    Attributes
    ----------
    reading : str
        The reading of eq. (1), ``"cm"`` or ``"si"``.
    symbols : dict of str to sympy.Symbol
        The paper's symbols.
    definitions : dict of str to sympy.Expr
        Its auxiliary definitions (roads, dampers).
    printed : list of PrintedEquation
        As printed.
    typos : list of Typo
        The typos.
    corrected : list of PrintedEquation
        With the typos corrected (computed).
    """

    reading: str
    symbols: dict[str, sp.Symbol]
    definitions: dict[str, sp.Expr]
    printed: list[PrintedEquation]
    typos: list[Typo]
    corrected: list[PrintedEquation] = field(default_factory=list)

    def __post_init__(self) -> None:
        corrected = []
        for eq in self.printed:
            for typo in self.typos:
                eq = typo.apply(eq)
            corrected.append(eq)
        self.corrected = corrected


def transcribe(spec: ModelSpec, reading: str | None = None) -> Transcription:
    """Eqs. (7)-(10) as printed, over the symbols of the half-car ``spec``.

    Parameters
    ----------
    spec : ModelSpec
        A half-car spec.
    reading : str, optional
        The reading of eq. (1) (default: the spec's).

    Returns
    -------
    Transcription
        The printed and corrected equations.
    """
    reading = reading or spec.spring_units
    ell = LENGTH_UNITS[reading]
    s = _paper_symbols(spec)
    aux = _auxiliary_quantities(s, ell)
    definitions = {name: aux[name] for name in ("D_bf2", "D_br2", "x_fd", "x_rd", "c_f2", "c_r2")}
    return Transcription(reading, s, definitions, _printed_equations(s, aux, ell), _typos(s))


def _paper_symbols(spec: ModelSpec) -> dict[str, sp.Symbol]:
    """The paper's symbols by name: parameters, coordinates, static deflections, velocities, accelerations."""
    s = {p.name: p.symbol for p in spec.parameters}
    s.update({c.name: c.symbol for c in spec.coordinates})
    s.update({sp_.deflection.name: sp_.deflection for sp_ in spec.springs})
    for c in spec.coordinates:
        for suffix in ("_dot", "_ddot"):
            s[c.name + suffix] = sp.Symbol(c.name + suffix, real=True)
    return s


def _spring_law(k: sp.Expr, d: sp.Expr, n: sp.Expr, ell: sp.Expr) -> sp.Expr:
    """Eq. (1), f = k_s sgn(D)|D|^n, in the reading of length unit ``ell``."""
    return (k * ell) * sp.sign(d / ell) * sp.Abs(d / ell) ** n


def _damping_coefficient(c_u: sp.Expr, c_d: sp.Expr, relative_velocity: sp.Expr) -> sp.Expr:
    """Eq. (3)."""
    return sp.Piecewise((c_u, relative_velocity >= 0), (c_d, True))


def _auxiliary_quantities(s: dict[str, sp.Symbol], ell: sp.Expr) -> dict[str, sp.Expr]:
    """The quantities eqs. (7)-(10) are written in: roads, deformations, damper velocities and forces."""
    x_b, theta, x_f, x_r = (s[n] for n in ("x_b", "theta", "x_f", "x_r"))
    xb_d, th_d, xf_d, xr_d = (s[n + "_dot"] for n in ("x_b", "theta", "x_f", "x_r"))
    l_f, l_r = s["l_f"], s["l_r"]
    omega_t = 2 * sp.pi * s["f"] * t
    x_fd = s["A"] * sp.sin(omega_t)  # eq. (5)
    x_rd = s["A"] * sp.sin(omega_t + s["alpha"])  # eq. (6)
    D_bf2 = x_b - s["Delta_sf2"] - x_f - l_f * sp.sin(theta)
    D_br2 = x_b - s["Delta_sr2"] - x_r + l_r * sp.sin(theta)
    v_f2 = xb_d - xf_d - l_f * th_d * sp.cos(theta)
    v_r2 = xb_d - xr_d + l_r * th_d * sp.cos(theta)
    return {
        "x_fd": x_fd,
        "x_rd": x_rd,
        "D_bf2": D_bf2,
        "D_br2": D_br2,
        "v_f2": v_f2,
        "v_r2": v_r2,
        "c_f2": _damping_coefficient(s["c_f2u"], s["c_f2d"], v_f2),
        "c_r2": _damping_coefficient(s["c_r2u"], s["c_r2d"], v_r2),
        "F_f2": _spring_law(s["k_f2"], D_bf2, s["n_f2"], ell),
        "F_r2": _spring_law(s["k_r2"], D_br2, s["n_r2"], ell),
        "d_f1": x_f - s["Delta_sf1"] - x_fd,
        "d_r1": x_r - s["Delta_sr1"] - x_rd,
    }


def _printed_equations(s: dict[str, sp.Symbol], aux: dict[str, sp.Expr], ell: sp.Expr) -> list[PrintedEquation]:
    """Eqs. (7)-(10) exactly as printed, typos included."""
    theta, xb_d, xf_d, xr_d = s["theta"], s["x_b_dot"], s["x_f_dot"], s["x_r_dot"]
    l_f, l_r, g = s["l_f"], s["l_r"], s["g"]
    F_f2, F_r2, c_f2, c_r2, v_f2, v_r2 = (aux[n] for n in ("F_f2", "F_r2", "c_f2", "c_r2", "v_f2", "v_r2"))
    return [
        PrintedEquation(
            7,
            "heave of the body",
            s["m_b"] * s["x_b_ddot"],
            -F_f2 - c_f2 * v_f2 - F_r2 - c_r2 * v_r2 - s["m_b"] * g,
        ),
        PrintedEquation(
            8,
            "pitch of the body",
            s["J"] * s["theta_ddot"],
            (F_f2 + c_f2 * v_f2) * l_f * sp.cos(theta) - (F_r2 + c_r2 * v_r2) * l_r * sp.cos(theta),
        ),
        PrintedEquation(
            9,
            "front wheel",
            s["m_f"] * xf_d,  # printed: a first derivative
            F_f2
            + c_f2 * (xb_d - xf_d - l_f * theta * sp.cos(theta))  # printed: theta, not theta_dot
            - _spring_law(s["k_f1"], aux["d_f1"], s["n_f1"], ell)
            - s["c_f1"] * (xf_d - sp.diff(aux["x_fd"], t))
            - s["m_f"] * g,
        ),
        PrintedEquation(
            10,
            "rear wheel",
            s["m_r"] * s["x_r_ddot"],
            F_r2
            + c_r2 * v_r2
            - _spring_law(s["k_r1"], aux["d_r1"], s["n_r1"], ell)
            - s["c_r1"] * (xr_d - sp.diff(aux["x_rd"], t))
            - s["m_r"] * g,
        ),
    ]


def _typos(s: dict[str, sp.Symbol]) -> list[Typo]:
    """The typos in eq. (9) and their corrections."""
    theta, th_d, xf_d, l_f = s["theta"], s["theta_dot"], s["x_f_dot"], s["l_f"]
    return [
        Typo(
            9,
            s["m_f"] * xf_d,
            s["m_f"] * s["x_f_ddot"],
            "Newton's second law for the front wheel needs its acceleration; eqs. (7), (8) and (10) "
            "print the second derivative, and with a first derivative the system would not be "
            "second order in x_f.",
        ),
        Typo(
            9,
            l_f * theta * sp.cos(theta),
            l_f * th_d * sp.cos(theta),
            "The damper force depends on the relative velocity of its ends, "
            "d/dt(x_b - x_f - l_f sin(theta)) = x_b' - x_f' - l_f theta' cos(theta); eqs. (7) and (8) "
            "print this term with theta'. With theta the front damper would push the body and "
            "the wheel with different forces (Newton's third law).",
        ),
    ]


@dataclass
class EquationCheck:
    """The comparison of one derived equation with the corrected printed one.

    Attributes
    ----------
    number : int
        The equation's number.
    label : str
        What it describes.
    coefficient_matches : bool
        Whether the acceleration coefficients agree.
    symbolic_zero : bool
        Whether the difference expands to zero.
    numeric_max_rel_error : float
        Largest relative difference at random points.
    """

    number: int
    label: str
    coefficient_matches: bool
    symbolic_zero: bool
    numeric_max_rel_error: float


@dataclass
class Proof:
    """The proof that the derivation equals the corrected printed equations.

    Attributes
    ----------
    reading : str
        The reading of eq. (1).
    checks : list of EquationCheck
        One per equation.
    n_numeric_points : int
        Random points of the numeric comparison.
    printed_uncorrected_differs : bool
        Whether the uncorrected equations are shown not to match.
    """

    reading: str
    checks: list[EquationCheck]
    n_numeric_points: int
    printed_uncorrected_differs: bool

    @property
    def passed(self) -> bool:
        """Whether every check holds and the uncorrected equations do not match."""
        return (
            all(c.coefficient_matches and c.symbolic_zero and c.numeric_max_rel_error < 1e-12 for c in self.checks)
            and self.printed_uncorrected_differs
        )


def prove(eom: EquationsOfMotion, n_points: int = 200, seed: int = 20040101) -> Proof:
    """Prove the derived equations equal the corrected printed ones.

    Parameters
    ----------
    eom : EquationsOfMotion
        The derived equations.
    n_points : int, optional
        Random points of the numeric comparison.
    seed : int, optional
        Their seed.

    Returns
    -------
    Proof
        The checks.
    """
    spec = eom.spec
    tr = transcribe(spec)
    coordinate_index = {c.name: i for i, c in enumerate(spec.coordinates)}
    checks = []
    lam_args = [t, *eom.state, *spec.parameter_symbols, *(s.deflection for s in spec.springs)]
    rng = np.random.default_rng(seed)
    points = _random_points(spec, rng, n_points)
    for eq in tr.corrected:
        (acc,) = eq.lhs.atoms(sp.Symbol) & set(eom.qdd)
        i = coordinate_index[acc.name.removesuffix("_ddot")]
        coefficient_matches = sp.simplify(eq.lhs - eom.mass_matrix[i, i] * acc) == 0 and all(
            eom.mass_matrix[i, j] == 0 for j in range(len(eom.q)) if j != i
        )
        derived = to_elementary(eom.forces[i])
        f_derived = sp.lambdify(lam_args, derived, modules="numpy")
        f_printed = sp.lambdify(lam_args, eq.rhs, modules="numpy")
        worst = 0.0
        for args in points:
            a, b = float(f_derived(*args)), float(f_printed(*args))
            scale = max(abs(a), abs(b), _force_scale(args, lam_args))
            worst = max(worst, abs(a - b) / scale)
        difference = sp.expand(derived - eq.rhs)
        if difference != 0 and worst < 1e-9:
            # Equal at every sample but not in expanded form: let simplify decide. (For a
            # difference that is plainly non-zero simplify is slow and pointless.)
            difference = sp.simplify(sp.piecewise_fold(difference))
        checks.append(EquationCheck(eq.number, eq.label, coefficient_matches, difference == 0, worst))
    # The typos matter: the uncorrected eq. (9) must not equal the derivation.
    eq9 = next(e for e in tr.printed if e.number == 9)
    i9 = coordinate_index["x_f"]
    uncorrected_differs = sp.expand(to_elementary(eom.forces[i9]) - eq9.rhs) != 0
    return Proof(tr.reading, checks, n_points, uncorrected_differs)


def _random_points(spec: ModelSpec, rng: np.random.Generator, n: int) -> list[list[float]]:
    """Random times, states, parameters (defaults +-20 %) and static deflections."""
    points = []
    n_state = 2 * len(spec.coordinates)
    for _ in range(n):
        time = rng.uniform(0.0, 10.0)
        state = rng.uniform(-0.1, 0.1, n_state)
        params = [p.default * rng.uniform(0.8, 1.2) if p.default != 0 else rng.uniform(0, 1) for p in spec.parameters]
        deflections = rng.uniform(0.0, 0.1, len(spec.springs))
        points.append([time, *state, *params, *deflections])
    return points


def _force_scale(args: list[float], names: list[sp.Symbol]) -> float:
    """Magnitude of the largest term: the weight of the body (forces nearly cancel)."""
    values = dict(zip((s.name for s in names), args))
    return values["m_b"] * values["g"]
