"""A small declarative language for lumped mechanical models.

A :class:`ModelSpec` lists what a modeller would draw: generalized
coordinates, named parameters (with units, defaults and allowed ranges),
masses (point masses moving vertically, rigid bodies in heave and pitch),
gravity, power-law springs (eq. (1) of Zhu & Ishitobi 2004) between two
attachment points with a static preload, viscous and asymmetric dampers
(eqs. (2)-(4)), unilateral contacts (a tyre that can leave the road), travel
stops (jounce and rebound), prescribed base excitations with a phase
(eqs. (5)-(6)) and external forces. Nothing here derives anything: :mod:`derivation.lagrange`
turns a spec into equations of motion.

Attachment points are given as *heights*: SymPy expressions of the coordinate
symbols (and of time, for a road). A spring's elongation is
``upper - lower`` measured from the static equilibrium, so its deformation in
the sense of eq. (1) is ``D = (upper - lower) - Delta`` where ``Delta`` is the
static compression (preload deflection). Positive ``D`` is tension.

Example, a forced Duffing oscillator ``x'' + c x' + k x**3 = F cos(w t)``::

    spec = ModelSpec("duffing", title="Forced Duffing oscillator")
    m = spec.parameter("m", 1.0, "kg", "mass", kind="mass")
    ...
    x = spec.coordinate("x", "m", "displacement")
    spec.point_mass("mass", m, x)
    spec.spring("cubic spring", k, n, upper=x, lower=0, preload=0)

See ``derivation/models/`` for the three models that ship with the project.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import sympy as sp

#: The symbol for time in every spec.
t = sp.Symbol("t", real=True)


class SpecError(ValueError):
    """A model specification is inconsistent or incomplete."""


@dataclass(frozen=True)
class Bounds:
    """Allowed range of a parameter: an interval, open or closed at each end.

    Attributes
    ----------
    lower, upper : float or None
        The ends (None: unbounded).
    lower_inclusive, upper_inclusive : bool
        Whether each end is allowed.
    """

    lower: float | None = None
    lower_inclusive: bool = True
    upper: float | None = None
    upper_inclusive: bool = True

    def contains(self, value: float) -> bool:
        """Whether ``value`` is finite and in the range.

        Parameters
        ----------
        value : float
            A candidate value.

        Returns
        -------
        bool
            True when allowed.
        """
        if not math.isfinite(value):
            return False
        if self.lower is not None:
            if value < self.lower or (value == self.lower and not self.lower_inclusive):
                return False
        if self.upper is not None:
            if value > self.upper or (value == self.upper and not self.upper_inclusive):
                return False
        return True

    def describe(self) -> str:
        """The range in words, for error messages and reports.

        Returns
        -------
        str
            E.g. ``"finite and > 0"``.
        """
        parts = []
        if self.lower is not None:
            parts.append(f"{'>=' if self.lower_inclusive else '>'} {self.lower:g}")
        if self.upper is not None:
            parts.append(f"{'<=' if self.upper_inclusive else '<'} {self.upper:g}")
        return "finite and " + " and ".join(parts) if parts else "finite"

    def as_dict(self) -> dict[str, object]:
        """The range for the manifest.

        Returns
        -------
        dict
            ``lower``, ``lower_inclusive``, ``upper``, ``upper_inclusive``.
        """
        return {
            "lower": self.lower,
            "lower_inclusive": self.lower_inclusive,
            "upper": self.upper,
            "upper_inclusive": self.upper_inclusive,
        }


#: Allowed range and SymPy assumptions for each kind of parameter.
KINDS: dict[str, tuple[Bounds, dict[str, bool]]] = {
    "mass": (Bounds(0.0, False), {"positive": True}),
    "inertia": (Bounds(0.0, False), {"positive": True}),
    "length": (Bounds(0.0, False), {"positive": True}),
    "stiffness": (Bounds(0.0, False), {"positive": True}),
    # n < 1 makes d(sgn(D)|D|^n)/dD infinite at D = 0: the Jacobian would not exist there.
    "exponent": (Bounds(1.0, True), {"positive": True}),
    "damping": (Bounds(0.0, True), {"nonnegative": True}),
    # a coefficient that may vanish, e.g. the linear stiffness of Ueda's oscillator
    "coefficient": (Bounds(0.0, True), {"nonnegative": True}),
    "amplitude": (Bounds(0.0, True), {"nonnegative": True}),
    "frequency": (Bounds(0.0, False), {"positive": True}),
    "angle": (Bounds(), {"real": True}),
    "acceleration": (Bounds(0.0, True), {"nonnegative": True}),
    "force": (Bounds(), {"real": True}),
}


@dataclass(frozen=True)
class Parameter:
    """A declared parameter (made by :meth:`ModelSpec.parameter`).

    Attributes
    ----------
    name : str
        Its name.
    default : float
        Its default value.
    unit : str
        Its unit.
    description : str
        What it is.
    kind : str
        A key of :data:`KINDS`.
    symbol : sympy.Symbol
        Its symbol, with the kind's assumptions.
    bounds : Bounds
        The allowed range.
    note : str
        Where the default comes from, or a caveat.
    sweep : tuple of float or None
        The interval studies sweep it over by default.
    """

    name: str
    default: float
    unit: str
    description: str
    kind: str
    symbol: sp.Symbol
    bounds: Bounds
    note: str = ""
    #: The interval a study sweeps this parameter over when none is given (or None).
    sweep: tuple[float, float] | None = None


@dataclass(frozen=True)
class Coordinate:
    """A generalized coordinate (made by :meth:`ModelSpec.coordinate`).

    Attributes
    ----------
    name : str
        Its name.
    unit : str
        Its unit.
    description : str
        What it measures.
    symbol : sympy.Symbol
        Its symbol.
    """

    name: str
    unit: str
    description: str
    symbol: sp.Symbol


@dataclass(frozen=True)
class PointMass:
    """A mass that moves vertically.

    Attributes
    ----------
    name : str
        Its label.
    mass : sympy.Symbol
        Its mass.
    height : sympy.Expr
        Its height, an expression of the coordinates.
    """

    name: str
    mass: sp.Symbol
    height: sp.Expr


@dataclass(frozen=True)
class PitchingBody:
    """Rigid body whose centre of mass heaves by ``heave`` and pitches by ``pitch``.

    Attributes
    ----------
    name : str
        Its label.
    mass, inertia : sympy.Symbol
        Mass and pitch moment of inertia.
    heave, pitch : sympy.Symbol
        Its coordinates.
    """

    name: str
    mass: sp.Symbol
    inertia: sp.Symbol
    heave: sp.Symbol
    pitch: sp.Symbol


@dataclass(frozen=True)
class Spring:
    """Power-law spring ``f = k sgn(D)|D|^n`` between ``upper`` and ``lower``.

    Attributes
    ----------
    name : str
        Its label.
    k, n : sympy.Expr
        Stiffness and exponent.
    upper, lower : sympy.Expr
        The heights of its ends.
    deflection : sympy.Symbol
        The static deflection's symbol.
    preload : str or sympy.Expr
        ``"static"`` (solved from the equilibrium) or a fixed deflection.
    """

    name: str
    k: sp.Expr
    n: sp.Expr
    upper: sp.Expr
    lower: sp.Expr
    deflection: sp.Symbol
    #: ``"static"`` (solved from the equilibrium) or a fixed value of ``deflection``.
    preload: str | sp.Expr

    @property
    def elongation(self) -> sp.Expr:
        """``upper - lower``, measured from the static equilibrium."""
        return sp.sympify(self.upper - self.lower)


@dataclass(frozen=True)
class Damper:
    """Viscous damper, tension ``c v`` with ``v = d(upper - lower)/dt`` (eq. (4)).

    Attributes
    ----------
    name : str
        Its label.
    c : sympy.Expr
        The damping coefficient.
    upper, lower : sympy.Expr
        The heights of its ends.
    """

    name: str
    c: sp.Expr
    upper: sp.Expr
    lower: sp.Expr


@dataclass(frozen=True)
class AsymmetricDamper:
    """Damper with ``c = c_u`` in rebound (``v >= 0``) and ``c_d`` in compression (eq. (3)).

    Attributes
    ----------
    name : str
        Its label.
    c_u, c_d : sympy.Expr
        The coefficients in rebound and compression.
    upper, lower : sympy.Expr
        The heights of its ends.
    """

    name: str
    c_u: sp.Expr
    c_d: sp.Expr
    upper: sp.Expr
    lower: sp.Expr


@dataclass(frozen=True)
class Contact:
    """Unilateral contact: the power-law spring and viscous damper of eq. (4), pushing only.

    With ``D = (upper - lower) - Delta`` (eq. (1); ``D < 0``: compressed) the compressive
    force on ``upper`` is ``N = -(k l sgn(D/l)|D/l|^n + c dD/dt)`` while ``D < 0``; it is
    ``max(N, 0)`` (the damper cannot pull the wheel onto the road) and zero while ``D >= 0``
    (off the road): ``N_contact = branch(-D, branch(N, N, 0), 0)``.

    Attributes
    ----------
    name : str
        Its label.
    k, n, c : sympy.Expr
        Stiffness and exponent of eq. (1), and the damping of eq. (4).
    upper, lower : sympy.Expr
        The heights of its ends (the wheel and the road).
    deflection : sympy.Symbol
        The static deflection's symbol.
    preload : str or sympy.Expr
        ``"static"`` (solved from the equilibrium) or a fixed deflection.
    """

    name: str
    k: sp.Expr
    n: sp.Expr
    c: sp.Expr
    upper: sp.Expr
    lower: sp.Expr
    deflection: sp.Symbol
    #: ``"static"`` (solved from the equilibrium, like a compressed spring) or a fixed deflection.
    preload: str | sp.Expr

    @property
    def elongation(self) -> sp.Expr:
        """``upper - lower``, measured from the static equilibrium."""
        return sp.sympify(self.upper - self.lower)


#: The two travel stops: "jounce" (bump) engages in compression, "rebound" in extension.
STOP_DIRECTIONS = ("jounce", "rebound")


@dataclass(frozen=True)
class TravelStop:
    """Progressive end stop ``F = k e^2`` for the penetration ``e > 0``, zero below.

    ``e`` is the travel beyond ``clearance`` measured from the static position: with
    ``s = upper - lower`` and ``s0`` its value at the static equilibrium,
    ``e = (s0 - s) - clearance`` for a jounce (bump) stop, which pushes the ends apart,
    and ``e = (s - s0) - clearance`` for a rebound stop, which pulls them together.

    Attributes
    ----------
    name : str
        Its label.
    k : sympy.Expr
        The stiffness of the quadratic law [N/m^2].
    clearance : sympy.Expr
        The free travel from the static position [m].
    upper, lower : sympy.Expr
        The heights of its ends (the suspension spring's).
    direction : str
        ``"jounce"`` or ``"rebound"``.
    """

    name: str
    k: sp.Expr
    clearance: sp.Expr
    upper: sp.Expr
    lower: sp.Expr
    direction: str

    @property
    def elongation(self) -> sp.Expr:
        """``upper - lower``, measured from the static equilibrium."""
        return sp.sympify(self.upper - self.lower)


@dataclass(frozen=True)
class BaseExcitation:
    """Prescribed height ``A sin(2 pi f t + phase)`` (eqs. (5)-(6)).

    Attributes
    ----------
    name : str
        Its label.
    symbol : sympy.Symbol
        Its symbol in the printed equations.
    amplitude, frequency, phase : sympy.Expr
        ``A`` [m], ``f`` [Hz], phase [rad].
    """

    name: str
    symbol: sp.Symbol
    amplitude: sp.Expr
    frequency: sp.Expr
    phase: sp.Expr

    @property
    def height(self) -> sp.Expr:
        """The height as an expression of time."""
        return self.amplitude * sp.sin(2 * sp.pi * self.frequency * t + self.phase)


@dataclass(frozen=True)
class Force:
    """External force ``amplitude * waveform(t)`` acting upward at ``height``.

    Attributes
    ----------
    name : str
        Its label.
    amplitude : sympy.Expr
        Its amplitude [N].
    waveform : sympy.Expr
        A dimensionless expression of time.
    height : sympy.Expr
        Where it acts.
    """

    name: str
    amplitude: sp.Expr
    waveform: sp.Expr
    height: sp.Expr

    @property
    def value(self) -> sp.Expr:
        """The force as an expression of time [N]."""
        return self.amplitude * self.waveform


#: The two readings of eq. (1). The paper states D in cm and k in N/cm while its
#: Table 1 lists k in N/m: "cm" reads it as written, F = (k/100) sgn(D)|100 D|^n
#: with D in m and k the table value; "si" reads F = k sgn(D)|D|^n.
LENGTH_UNITS: dict[str, sp.Rational] = {"cm": sp.Rational(1, 100), "si": sp.Integer(1)}


@dataclass
class ModelSpec:
    """Everything the derivation needs to know about one model.

    Build it with the methods (:meth:`parameter`, :meth:`coordinate`, :meth:`point_mass`,
    :meth:`spring`, ...); the attributes hold what they declared.

    Attributes
    ----------
    name : str
        The model's name (a C identifier: the generated files are ``<name>.c/.h``).
    title, description, reference : str
        For the reports.
    spring_units : str
        The reading of eq. (1), a key of :data:`LENGTH_UNITS` (``"si"`` or ``"cm"``).
    coordinates : list of Coordinate
        The generalized coordinates.
    parameters : list of Parameter
        The parameters.
    bodies, springs, dampers, excitations, forces : list
        The elements.
    gravity : sympy.Symbol or None
        The gravity parameter, when gravity acts.
    forcing_period : sympy.Expr or None
        The Poincare sampling interval.
    frozen : dict of str to sympy.Expr
        Parameters fixed at code-generation time.
    observed : list of str
        The coordinates studies show by default (empty: all).
    section_coordinate : str or None
        The coordinate of bifurcation diagrams (None: the first observed).
    """

    name: str
    title: str = ""
    description: str = ""
    reference: str = ""
    #: Which reading of eq. (1) the power-law springs use (see LENGTH_UNITS).
    spring_units: str = "si"
    coordinates: list[Coordinate] = field(default_factory=list)
    parameters: list[Parameter] = field(default_factory=list)
    bodies: list[PointMass | PitchingBody] = field(default_factory=list)
    springs: list[Spring] = field(default_factory=list)
    dampers: list[Damper | AsymmetricDamper] = field(default_factory=list)
    contacts: list[Contact] = field(default_factory=list)
    stops: list[TravelStop] = field(default_factory=list)
    excitations: list[BaseExcitation] = field(default_factory=list)
    forces: list[Force] = field(default_factory=list)
    gravity: sp.Symbol | None = None
    #: Period of the forcing, the Poincare (stroboscopic) sampling interval.
    forcing_period: sp.Expr | None = None
    #: Parameters fixed at code-generation time (name -> exact value); the
    #: compiled model refuses any other value for them.
    frozen: dict[str, sp.Expr] = field(default_factory=dict)
    #: What the studies plot and tabulate by default: coordinate names (empty: all of them),
    #: and the coordinate a bifurcation diagram shows at the Poincare section (None: the first).
    observed: list[str] = field(default_factory=list)
    section_coordinate: str | None = None

    # -- building -----------------------------------------------------------------
    def parameter(
        self,
        name: str,
        default: float,
        unit: str,
        description: str,
        *,
        kind: str,
        note: str = "",
        sweep: tuple[float, float] | None = None,
    ) -> sp.Symbol:
        """Declare a named parameter and return its SymPy symbol.

        Parameters
        ----------
        name, default, unit, description
            The parameter's name (a Python identifier), default value, unit and a short description.
        kind
            One of :data:`KINDS`; it sets the allowed range (e.g. ``"mass"``: > 0).
        note
            Where the default comes from, or any caveat (shown in the reports).
        sweep
            ``(lo, hi)``: the interval studies sweep this parameter over when no range is given.

        Returns
        -------
        sympy.Symbol
            The symbol to use in heights, stiffnesses and the forcing period.
        """
        if kind not in KINDS:
            raise SpecError(f"parameter {name!r}: unknown kind {kind!r}; use one of {sorted(KINDS)}")
        self._check_new_name(name)
        bounds, assumptions = KINDS[kind]
        if not bounds.contains(float(default)):
            raise SpecError(f"parameter {name!r}: default {default!r} is outside {bounds.describe()}")
        if sweep is not None:
            lo, hi = (float(v) for v in sweep)
            if not (lo < hi and bounds.contains(lo) and bounds.contains(hi)):
                raise SpecError(f"parameter {name!r}: sweep={sweep!r} must be lo < hi within {bounds.describe()}")
            sweep = (lo, hi)
        symbol = sp.Symbol(name, **{"real": True, **assumptions})
        self.parameters.append(Parameter(name, float(default), unit, description, kind, symbol, bounds, note, sweep))
        return symbol

    def observe(self, *coordinates: sp.Symbol | str, section: sp.Symbol | str | None = None) -> None:
        """Say what the studies plot and tabulate by default.

        Parameters
        ----------
        *coordinates
            Coordinates (symbols or names) in the order of the figures' panels; none given: all.
        section
            The coordinate a bifurcation diagram shows at the Poincare section (default: the first).
        """
        self.observed = [str(c) for c in coordinates]
        self.section_coordinate = None if section is None else str(section)

    def coordinate(self, name: str, unit: str, description: str) -> sp.Symbol:
        """Declare a generalized coordinate (zero at the static equilibrium).

        Parameters
        ----------
        name : str
            Its name (a Python identifier).
        unit : str
            Its unit.
        description : str
            What it measures (and its sign).

        Returns
        -------
        sympy.Symbol
            Its symbol, to use in heights.
        """
        self._check_new_name(name)
        symbol = sp.Symbol(name, real=True)
        self.coordinates.append(Coordinate(name, unit, description, symbol))
        return symbol

    def point_mass(self, name: str, mass: sp.Symbol, height: sp.Expr) -> None:
        """Add a mass that moves vertically.

        Its kinetic energy is ``m/2 (d height/dt)^2``: only the vertical motion counts, so a
        coordinate that moves it sideways (a pendulum's angle at the bottom) gives it no
        inertia there, and :func:`derivation.lagrange.derive` refuses a mass matrix that is
        singular at rest. A rotation with inertia is a :meth:`pitching_body`.

        Parameters
        ----------
        name
            Label of the body (in reports).
        mass
            Its mass (a parameter symbol).
        height
            Its height as an expression of the coordinates (e.g. the coordinate itself).
        """
        self.bodies.append(PointMass(name, mass, sp.sympify(height)))

    def pitching_body(self, name: str, mass: sp.Symbol, inertia: sp.Symbol, heave: sp.Symbol, pitch: sp.Symbol) -> None:
        """Add a rigid body whose centre of mass heaves by ``heave`` and that pitches by ``pitch``.

        Parameters
        ----------
        name
            Label of the body.
        mass, inertia
            Mass and pitch moment of inertia about the centre of mass (parameter symbols).
        heave, pitch
            The two coordinates of the body.
        """
        self.bodies.append(PitchingBody(name, mass, inertia, heave, pitch))

    def set_gravity(self, g: sp.Symbol) -> None:
        """Let gravity ``g`` (a parameter symbol, acting downward) act on every body.

        Parameters
        ----------
        g : sympy.Symbol
            The gravity parameter.
        """
        self.gravity = g

    def spring(
        self,
        name: str,
        k: sp.Expr,
        n: sp.Expr,
        *,
        upper: sp.Expr,
        lower: sp.Expr,
        deflection: str | None = None,
        preload: str | float | sp.Expr = "static",
    ) -> sp.Symbol:
        """Add a power-law spring ``f = k sgn(D)|D|^n`` (eq. (1)) between two heights.

        Parameters
        ----------
        name
            Label of the spring.
        k, n
            Stiffness and exponent (parameter symbols or numbers); ``n >= 1``.
        upper, lower
            Heights of the two ends; the elongation is ``upper - lower``.
        deflection
            Name of the static-deflection symbol (default ``Delta_<i>``).
        preload
            ``"static"``: the deflection that makes the zero state an equilibrium (solved for);
            or a fixed deflection.

        Returns
        -------
        sympy.Symbol
            The static deflection's symbol.
        """
        label = deflection or f"Delta_{len(self.springs) + 1}"
        self._check_new_name(label)
        delta = sp.Symbol(label, real=True)
        pre = preload if preload == "static" else sp.sympify(preload)
        self.springs.append(Spring(name, k, n, sp.sympify(upper), sp.sympify(lower), delta, pre))
        return delta

    def contact(
        self,
        name: str,
        k: sp.Expr,
        n: sp.Expr,
        c: sp.Expr,
        *,
        upper: sp.Expr,
        lower: sp.Expr,
        deflection: str | None = None,
        preload: str | float | sp.Expr = "static",
    ) -> sp.Symbol:
        """Add a unilateral contact (a tyre on the road) between ``upper`` and ``lower``.

        While compressed (``D = upper - lower - Delta < 0``) it is the power-law spring of
        eq. (1) and the viscous damper of eq. (4) in parallel, pushing the ends apart with
        ``N = -(k l sgn(D/l)|D/l|^n + c dD/dt)`` (``l``: :attr:`length_unit`); it never
        pulls (``max(N, 0)``) and exerts nothing while ``D >= 0`` (the wheel off the road).

        Parameters
        ----------
        name
            Label of the contact.
        k, n, c
            Stiffness, exponent (``n >= 1``) and damping (parameter symbols or numbers).
        upper, lower
            Heights of the two sides (the wheel, the road).
        deflection
            Name of the static-deflection symbol (default ``Delta_<i>``).
        preload
            ``"static"``: the compression that makes the zero state an equilibrium (as for a
            compressed spring); or a fixed deflection.

        Returns
        -------
        sympy.Symbol
            The static deflection's symbol.
        """
        label = deflection or f"Delta_{len(self.springs) + len(self.contacts) + 1}"
        self._check_new_name(label)
        delta = sp.Symbol(label, real=True)
        pre = preload if preload == "static" else sp.sympify(preload)
        self.contacts.append(Contact(name, k, n, c, sp.sympify(upper), sp.sympify(lower), delta, pre))
        return delta

    def travel_stop(
        self, name: str, k: sp.Expr, clearance: sp.Expr, *, upper: sp.Expr, lower: sp.Expr, direction: str
    ) -> None:
        """Add a jounce (bump) or rebound stop ``F = k e^2`` between ``upper`` and ``lower``.

        Parameters
        ----------
        name
            Label of the stop.
        k
            Stiffness of the quadratic law [N/m^2] (a parameter symbol or number).
        clearance
            Free travel from the static position before the stop engages [m], > 0 (a
            ``"length"`` parameter): the stops are open at the static equilibrium.
        upper, lower
            Heights of the two ends (the same points as the suspension spring's).
        direction
            ``"jounce"``: engages when ``upper - lower`` shortens by more than ``clearance``
            and pushes the ends apart; ``"rebound"``: engages when it lengthens by more than
            ``clearance`` and pulls them together.
        """
        if direction not in STOP_DIRECTIONS:
            raise SpecError(f"travel stop {name!r}: direction={direction!r}; use one of {STOP_DIRECTIONS}")
        if sp.sympify(clearance).is_positive is not True:
            raise SpecError(f"travel stop {name!r}: clearance={clearance!r} must be > 0 (a 'length' parameter)")
        self.stops.append(TravelStop(name, k, sp.sympify(clearance), sp.sympify(upper), sp.sympify(lower), direction))

    def damper(self, name: str, c: sp.Expr, *, upper: sp.Expr, lower: sp.Expr) -> None:
        """Add a viscous damper, tension ``c v`` with ``v`` the rate of ``upper - lower`` (eq. (4)).

        Parameters
        ----------
        name : str
            Its label.
        c : sympy.Expr
            The damping coefficient.
        upper, lower : sympy.Expr
            The heights of its ends.
        """
        self.dampers.append(Damper(name, c, sp.sympify(upper), sp.sympify(lower)))

    def asymmetric_damper(self, name: str, c_u: sp.Expr, c_d: sp.Expr, *, upper: sp.Expr, lower: sp.Expr) -> None:
        """Add a damper with ``c_u`` in rebound (``v >= 0``) and ``c_d`` in compression (eq. (3)).

        Parameters
        ----------
        name : str
            Its label.
        c_u, c_d : sympy.Expr
            The coefficients in rebound and compression.
        upper, lower : sympy.Expr
            The heights of its ends.
        """
        self.dampers.append(AsymmetricDamper(name, c_u, c_d, sp.sympify(upper), sp.sympify(lower)))

    def base_excitation(
        self, name: str, symbol: str, *, amplitude: sp.Expr, frequency: sp.Expr, phase: sp.Expr = 0
    ) -> sp.Expr:
        """Add a prescribed height ``A sin(2 pi f t + phase)`` (a road input, eqs. (5)-(6)).

        Parameters
        ----------
        name
            Label of the input.
        symbol
            Name of its symbol in the printed equations (e.g. ``"x_fd"``).
        amplitude, frequency, phase
            ``A`` [m], ``f`` [Hz] and the phase [rad] (parameter symbols or numbers).

        Returns
        -------
        sympy.Expr
            The height, to attach springs and dampers to.
        """
        exc = BaseExcitation(name, sp.Symbol(symbol, real=True), amplitude, frequency, sp.sympify(phase))
        self.excitations.append(exc)
        return exc.height

    def force(self, name: str, amplitude: sp.Expr, waveform: sp.Expr, *, height: sp.Expr) -> None:
        """Add an external force ``amplitude * waveform`` acting upward at ``height``.

        It enters by its virtual power, ``Q_i = F d(height)/d(q_i)``. The waveform may also
        depend on the coordinates (a force that follows the motion, e.g. a position feedback);
        the Jacobian then includes that dependence. The static equilibrium leaves external
        forces out, as it does the road: they are excitations, not loads at rest.

        Parameters
        ----------
        name : str
            Its label.
        amplitude : sympy.Expr
            Its amplitude [N], or [N per unit of the waveform].
        waveform : sympy.Expr
            An expression of time ``t`` and optionally of the coordinates (not of velocities).
        height : sympy.Expr
            Where it acts.
        """
        self.forces.append(Force(name, amplitude, sp.sympify(waveform), sp.sympify(height)))

    def freeze(self, **values: float | sp.Expr) -> None:
        """Fix parameters at code-generation time (exact values, e.g. 3/2).

        Parameters
        ----------
        **values
            Parameter name -> value (made exact with ``nsimplify``).
        """
        for name, value in values.items():
            self.param(name)  # raises for unknown names
            self.frozen[name] = sp.nsimplify(value)

    # -- queries ------------------------------------------------------------------
    def param(self, name: str) -> Parameter:
        """The declared parameter ``name`` (a :class:`SpecError` if there is none).

        Parameters
        ----------
        name : str
            A parameter name.

        Returns
        -------
        Parameter
            Its declaration.
        """
        for p in self.parameters:
            if p.name == name:
                return p
        raise SpecError(f"model {self.name!r} has no parameter {name!r}")

    @property
    def length_unit(self) -> sp.Rational:
        """The length of eq. (1)'s unit in metres (1/100 for the cm reading, 1 for SI)."""
        try:
            return LENGTH_UNITS[self.spring_units]
        except KeyError:
            raise SpecError(f"spring_units={self.spring_units!r}: use one of {sorted(LENGTH_UNITS)}") from None

    @property
    def forcing_parameter(self) -> str | None:
        """The one parameter the forcing period depends on (e.g. ``f``), or None."""
        free = sp.sympify(self.forcing_period).free_symbols if self.forcing_period is not None else set()
        names = sorted(p.name for p in self.parameters if p.symbol in free)
        return names[0] if len(names) == 1 else None

    @property
    def preloaded(self) -> list[Spring | Contact]:
        """The elements with a static deflection: springs, then contacts."""
        return [*self.springs, *self.contacts]

    @property
    def parameter_symbols(self) -> list[sp.Symbol]:
        """The parameters' symbols, in declaration order."""
        return [p.symbol for p in self.parameters]

    @property
    def coordinate_symbols(self) -> list[sp.Symbol]:
        """The coordinates' symbols, in declaration order."""
        return [c.symbol for c in self.coordinates]

    def validate(self) -> None:
        """Check the name, that every expression uses only declared symbols, and the bookkeeping."""
        if not (self.name.isascii() and self.name.isidentifier()):
            raise SpecError(
                f"model name {self.name!r} must be a C identifier (ASCII letters, digits and _, not starting "
                "with a digit): it names the generated files and functions"
            )
        if not self.coordinates:
            raise SpecError(f"model {self.name!r} declares no coordinates")
        if not any(True for _ in self.bodies):
            raise SpecError(f"model {self.name!r} declares no masses")
        allowed = set(self.parameter_symbols) | set(self.coordinate_symbols) | {t}
        for label, expr in self._expressions():
            unknown = sp.sympify(expr).free_symbols - allowed
            if unknown:
                names = ", ".join(sorted(str(s) for s in unknown))
                hint = (
                    " (time is derivation.spec.t, not a new Symbol('t'): import it)"
                    if any(str(s) == "t" for s in unknown)
                    else " (declare each with parameter() or coordinate())"
                )
                raise SpecError(f"model {self.name!r}: {label} uses undeclared symbol(s) {names}{hint}")
        if self.forcing_period is None:
            raise SpecError(f"model {self.name!r}: set forcing_period (the Poincare sampling interval)")
        period = sp.sympify(self.forcing_period).subs({p.symbol: p.default for p in self.parameters})
        if not (period.is_number and period.is_extended_real and 0 < float(period) < math.inf):
            raise SpecError(
                f"model {self.name!r}: forcing_period = {self.forcing_period} is {period} s at the parameters' "
                "defaults: it must be a positive, finite time (the Poincare sampling interval)"
            )
        declared = [c.name for c in self.coordinates]
        for name in [*self.observed, *([self.section_coordinate] if self.section_coordinate else [])]:
            if name not in declared:
                raise SpecError(
                    f"model {self.name!r}: observe() names {name!r}, which is not a coordinate ({', '.join(declared)})"
                )
        self.length_unit  # noqa: B018  (raises for an unknown reading)

    def fingerprint(self) -> str:
        """SHA-256 of a canonical description of the spec (the manifest's spec hash).

        Returns
        -------
        str
            64 hex digits.
        """
        lines = [
            f"name={self.name}",
            f"spring_units={self.spring_units}",
            f"gravity={sp.srepr(self.gravity)}",
            f"forcing_period={sp.srepr(self.forcing_period)}",
        ]
        lines += [f"coordinate {c.name} [{c.unit}] {c.description}" for c in self.coordinates]
        lines += [f"parameter {p.name}={p.default!r} [{p.unit}] {p.kind} {p.description}" for p in self.parameters]
        for group in (
            self.bodies,
            self.springs,
            self.dampers,
            self.contacts,
            self.stops,
            self.excitations,
            self.forces,
        ):
            for element in group:
                lines.append(type(element).__name__ + " " + _srepr_fields(element))
        lines += [f"frozen {k}={sp.srepr(v)}" for k, v in sorted(self.frozen.items())]
        lines += [f"sweep {p.name}={p.sweep!r}" for p in self.parameters if p.sweep is not None]
        lines += [f"observe {','.join(self.observed)} section={self.section_coordinate}"]
        return hashlib.sha256("\n".join(lines).encode()).hexdigest()

    # -- internals ----------------------------------------------------------------
    def _check_new_name(self, name: str) -> None:
        if not name.isidentifier():
            raise SpecError(f"{name!r} is not a valid name (use letters, digits and _)")
        taken = {p.name for p in self.parameters} | {c.name for c in self.coordinates}
        taken |= {s.deflection.name for s in self.preloaded}
        if name in taken or name == "t":
            raise SpecError(f"model {self.name!r}: the name {name!r} is used twice")

    def _expressions(self) -> Iterable[tuple[str, sp.Expr]]:
        for b in self.bodies:
            if isinstance(b, PointMass):
                yield f"mass {b.name!r}", b.mass + b.height
        for s in self.springs:
            yield f"spring {s.name!r}", s.k + s.n + s.upper + s.lower
            if s.preload != "static":
                yield f"spring {s.name!r} preload", sp.sympify(s.preload)
        for d in self.dampers:
            coeffs = d.c if isinstance(d, Damper) else d.c_u + d.c_d
            yield f"damper {d.name!r}", coeffs + d.upper + d.lower
        for c in self.contacts:
            yield f"contact {c.name!r}", c.k + c.n + c.c + c.upper + c.lower
            if c.preload != "static":
                yield f"contact {c.name!r} preload", sp.sympify(c.preload)
        for st in self.stops:
            yield f"travel stop {st.name!r}", st.k + st.clearance + st.upper + st.lower
        for e in self.excitations:
            yield f"excitation {e.name!r}", e.height
        for f in self.forces:
            yield f"force {f.name!r}", f.value + f.height
        if self.forcing_period is not None:
            yield "forcing_period", self.forcing_period


def _srepr_fields(element: object) -> str:
    values = []
    for name in element.__dataclass_fields__:  # type: ignore[attr-defined]
        value = getattr(element, name)
        values.append(f"{name}={value if isinstance(value, str) else sp.srepr(value)}")
    return " ".join(values)
