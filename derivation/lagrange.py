"""Euler-Lagrange equations of a :class:`~derivation.spec.ModelSpec`.

The Lagrangian is ``L = T - V`` with

* ``T``: kinetic energy of the point masses (``m v**2 / 2`` of their height)
  and of the pitching bodies (``m x'**2 / 2 + J theta'**2 / 2``);
* ``V``: gravity ``m g h`` and the spring potentials
  ``k l**2 E((e - Delta)/l, n)`` with ``E`` the :class:`spring_energy`,
  ``e`` the elongation and ``l`` the length unit of eq. (1) (1/100 for the
  paper's cm reading, 1 for SI), so that ``dV/dD = k l sgn(D/l)|D/l|**n``.

Dampers and external forces do not derive from a potential: they enter as
generalized forces from virtual power, ``Q_i = F * d(v)/d(q_i')`` for a force
``F`` acting along a velocity ``v``. A damper's tension ``c(v) v`` acts against
the elongation rate ``v = d(upper - lower)/dt``.

Unilateral contacts and travel stops enter the same way. A contact of deformation
``D = (upper - lower) - Delta`` pushes its ends apart with

    N = -(k l sgn(D/l)|D/l|**n + c dD/dt),    N_contact = branch(-D, branch(N, N, 0, j), 0, i)

(eq. (4) while compressed and pushing; nothing off the road, ``D >= 0``; zero where the
damper would pull, ``N < 0``), so ``Q = N_contact d(dD/dt)/dq'``. A travel stop of
penetration ``e`` exerts ``F = branch(e, k e**2, 0, i)``, pushing the ends apart (jounce)
or pulling them together (rebound); it is conservative, with potential ``k e**3/3``
while engaged. One numbering of the branch switches serves the whole spec: the
asymmetric dampers first (in spec order), then two per contact (``i``: touch-down,
``j``: the clamp), then one per stop.

``d/dt (dL/dq_i') - dL/dq_i = Q_i`` is linear in the accelerations,
``M(q) q'' = F(t, q, q')``; solving it gives the first-order system over the
state ``(q, q')`` in the order coordinates-then-velocities.

Coordinates are plain real symbols; time derivatives follow the chain rule
(:func:`time_derivative`), which keeps every expression free of
``Derivative`` objects and ready for printing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import sympy as sp

from .functions import branch, damper_coefficient, spow, spring_energy
from .spec import AsymmetricDamper, Contact, ModelSpec, PitchingBody, PointMass, SpecError, TravelStop, t


@dataclass(frozen=True)
class Switch:
    """A surface where the vector field is not smooth: ``expr = 0``.

    Two properties say how the integrator treats it (``analysis/engine/csrc/integrate.c``):

    * a *branch* switch (``index >= 0``) selects between two smooth expressions by the sign
      of ``expr`` (``branch(expr, on, off, index)``, "on" where ``expr >= 0``); the
      integrator freezes the branch within a step (each branch extends smoothly across the
      surface) and cuts the step where ``expr`` changes sign;
    * a *landing* switch (``land``) has no smooth extension across it (``sgn(D)|D|^n`` at
      ``D = 0``, whose second derivative is unbounded for non-integer ``n``): steps end on it.

    ``jump`` says that the vector field may jump across the (branch) switch, so the tangent
    vectors need a saltation matrix there. ``kind`` names the element (``"damper"``: eq. (3)
    changes branch where the relative velocity changes sign; ``"spring"``: a power-law
    spring at ``D = 0``, ``exponent`` says which power; ``"contact"``: a tyre touches down or
    lifts off, ``g = -D``, branch, landing and jump; ``"clamp"``: a compressed contact's
    force ``N`` reaches zero, ``g = N``, continuous; ``"stop"``: a travel stop engages,
    ``g = e``, continuous with a continuous derivative).

    Attributes
    ----------
    name : str
        The element's identifier.
    kind : str
        ``"damper"``, ``"spring"``, ``"contact"``, ``"clamp"`` or ``"stop"``.
    expr : sympy.Expr
        The switching function; the surface is ``expr = 0``.
    index : int
        The branch's index in the generated code (-1: not a branch switch).
    exponent : sympy.Expr
        The spring's exponent (1 for a damper).
    land : bool
        Whether steps end on the surface.
    jump : bool
        Whether the vector field may jump across it.
    """

    name: str
    kind: str
    expr: sp.Expr
    index: int = -1
    exponent: sp.Expr = sp.S.One
    land: bool = False
    jump: bool = False

    @property
    def branch(self) -> bool:
        """Whether the switch selects a branch of the vector field (frozen within a step)."""
        return self.index >= 0


@dataclass(frozen=True)
class Output:
    """A named quantity of one element along the motion (an output of the generated code).

    ``expr`` is an expression of time, the state and the parameters (static deflections
    still symbols); e.g. a spring's deformation ``D`` of eq. (1) or its tension.

    Attributes
    ----------
    name : str
        The output's identifier.
    unit : str
        Its SI unit.
    description : str
        What it is.
    expr : sympy.Expr
        Its expression.
    """

    name: str
    unit: str
    description: str
    expr: sp.Expr


def element_name(label: str) -> str:
    """An element's label as an identifier: ``"front tyre spring"`` -> ``"front_tyre_spring"``.

    Parameters
    ----------
    label : str
        The element's label.

    Returns
    -------
    str
        Lower case, non-alphanumerics replaced by ``_``.
    """
    cleaned = "".join(ch if ch.isalnum() else "_" for ch in label.strip())
    return "_".join(part for part in cleaned.split("_") if part)


@dataclass(frozen=True)
class EquationsOfMotion:
    """The derived model. Static deflections are still symbols (like the paper's).

    Attributes
    ----------
    spec : ModelSpec
        The specification it was derived from.
    q, qd, qdd : list of sympy.Symbol
        Coordinates, velocities, accelerations.
    kinetic, potential : sympy.Expr
        Kinetic and potential energy.
    generalized_forces : list of sympy.Expr
        The non-conservative generalized forces (dampers, external forces).
    mass_matrix : sympy.Matrix
        ``M`` of ``M q'' = forces``.
    forces : list of sympy.Expr
        The right-hand sides of ``M q'' = forces``, in the form of eqs. (7)-(10).
    rhs : list of sympy.Expr
        The first-order right-hand side over ``state = q + qd``.
    switches : list of Switch
        Where the right-hand side is not smooth.
    outputs : list of Output
        Each element's deformation or relative velocity and its force, in SI units.
    """

    spec: ModelSpec
    q: list[sp.Symbol]
    qd: list[sp.Symbol]
    qdd: list[sp.Symbol]
    kinetic: sp.Expr
    potential: sp.Expr
    generalized_forces: list[sp.Expr]
    mass_matrix: sp.Matrix
    #: ``M q'' = forces``: the right-hand sides, in the form of eqs. (7)-(10).
    forces: list[sp.Expr]
    #: first-order right-hand side over ``state = q + qd``.
    rhs: list[sp.Expr]
    #: where the right-hand side is not smooth (damper branches, spring zero crossings)
    switches: list[Switch]
    #: each element's deformation or relative velocity and its force, in SI units
    outputs: list[Output]

    @property
    def state(self) -> list[sp.Symbol]:
        """The state symbols: coordinates, then velocities."""
        return self.q + self.qd

    @property
    def state_names(self) -> list[str]:
        """The state names (``x``, ..., ``x_dot``, ...)."""
        return [s.name for s in self.state]


def velocity_symbol(q: sp.Symbol) -> sp.Symbol:
    """The velocity symbol of a coordinate.

    Parameters
    ----------
    q : sympy.Symbol
        A coordinate.

    Returns
    -------
    sympy.Symbol
        ``<q>_dot``.
    """
    return sp.Symbol(f"{q.name}_dot", real=True)


def acceleration_symbol(q: sp.Symbol) -> sp.Symbol:
    """The acceleration symbol of a coordinate.

    Parameters
    ----------
    q : sympy.Symbol
        A coordinate.

    Returns
    -------
    sympy.Symbol
        ``<q>_ddot``.
    """
    return sp.Symbol(f"{q.name}_ddot", real=True)


def time_derivative(expr: sp.Expr, q: list[sp.Symbol], qd: list[sp.Symbol], qdd: list[sp.Symbol]) -> sp.Expr:
    """Total time derivative of ``expr(t, q, q')`` along the motion.

    Parameters
    ----------
    expr : sympy.Expr
        An expression of time, coordinates and velocities.
    q : list of sympy.Symbol
        Coordinates.
    qd : list of sympy.Symbol
        Velocities.
    qdd : list of sympy.Symbol
        Accelerations.

    Returns
    -------
    sympy.Expr
        ``d expr / dt``.
    """
    expr = sp.sympify(expr)
    result = sp.diff(expr, t)
    for qi, qdi, qddi in zip(q, qd, qdd):
        result += sp.diff(expr, qi) * qdi + sp.diff(expr, qdi) * qddi
    return result


def damper_tension(damper: object, v: sp.Expr, index: int = 0) -> sp.Expr:
    """Tension of a damper at elongation rate ``v`` (eqs. (2)-(4)); ``index`` numbers asymmetric ones.

    Parameters
    ----------
    damper : Damper or AsymmetricDamper
        The damper.
    v : sympy.Expr
        The rate of ``upper - lower``.
    index : int, optional
        The branch index of an asymmetric damper.

    Returns
    -------
    sympy.Expr
        The tension (positive pulls the ends together).
    """
    if isinstance(damper, AsymmetricDamper):
        return damper_coefficient(v, damper.c_u, damper.c_d, index) * v
    return damper.c * v  # type: ignore[attr-defined]


def spring_deformation(spec: ModelSpec, spring: object) -> sp.Expr:
    """``D = elongation - Delta`` of eq. (1), in metres.

    Parameters
    ----------
    spec : ModelSpec
        The model's specification.
    spring : Spring
        The spring.

    Returns
    -------
    sympy.Expr
        The deformation; positive is tension.
    """
    return spring.elongation - spring.deflection  # type: ignore[attr-defined]


def contact_forces(spec: ModelSpec, contact: Contact, rate: sp.Expr, i: int, j: int) -> tuple[sp.Expr, sp.Expr]:
    """``(N, N_contact)`` of a contact: the bilateral compressive force and the unilateral one.

    Parameters
    ----------
    spec : ModelSpec
        The spec (for the reading of eq. (1)).
    contact : Contact
        The contact.
    rate : sympy.Expr
        ``dD/dt`` along the motion.
    i, j : int
        The branch numbers of the touch-down switch (``g = -D``) and of the clamp (``g = N``).

    Returns
    -------
    tuple of sympy.Expr
        ``N = -(k l spow(D/l, n) + c dD/dt)`` and ``N_contact = branch(-D, branch(N, N, 0, j), 0, i)``.
    """
    ell = spec.length_unit
    d = contact.elongation - contact.deflection
    push = -(contact.k * ell * spow(d / ell, contact.n) + contact.c * rate)
    return push, branch(-d, branch(push, push, 0, j), 0, i)


def stop_penetration(spec: ModelSpec, stop: TravelStop) -> sp.Expr:
    """``e`` of a travel stop: its travel beyond ``clearance`` from the static position.

    Parameters
    ----------
    spec : ModelSpec
        The spec (for the static position).
    stop : TravelStop
        The stop.

    Returns
    -------
    sympy.Expr
        The penetration ``e``; the stop is engaged where ``e > 0``.
    """
    from .statics import at_rest  # statics imports this module

    rest = {**dict.fromkeys(spec.coordinate_symbols, 0), **at_rest(spec)}
    static = sp.sympify(stop.elongation).subs(rest).subs(t, 0)
    travel = stop.elongation - static
    return (-travel if stop.direction == "jounce" else travel) - stop.clearance


def derive(spec: ModelSpec) -> EquationsOfMotion:
    """Derive the equations of motion of ``spec`` by Euler-Lagrange.

    Parameters
    ----------
    spec : ModelSpec
        The model's specification.

    Returns
    -------
    EquationsOfMotion
        Energies, generalized forces, mass matrix, right-hand side, switches and outputs.
    """
    spec.validate()
    q = spec.coordinate_symbols
    qd = [velocity_symbol(s) for s in q]
    qdd = [acceleration_symbol(s) for s in q]

    def ddt(expr: sp.Expr) -> sp.Expr:
        return time_derivative(expr, q, qd, qdd)

    kinetic, gravity = _body_energies(spec, ddt)
    springs = _spring_terms(spec, len(q))
    dampers = _damper_terms(spec, qd, ddt)
    n_asymmetric = len(dampers.switches)
    contacts = _contact_terms(spec, qd, ddt, first_branch=n_asymmetric)
    stops = _stop_terms(spec, qd, ddt, first_branch=n_asymmetric + len(contacts.switches))
    external = _external_force_terms(spec, qd, ddt)
    kinds = (springs, dampers, contacts, stops, external)
    potential = gravity + sum((kind.potential for kind in kinds), sp.S.Zero)
    generalized = [sum(terms, sp.S.Zero) for terms in zip(*(kind.generalized for kind in kinds))]
    mass_matrix, forces, accelerations = _solve_euler_lagrange(kinetic - potential, generalized, q, qd, qdd, ddt)
    _check_inertia_at_rest(spec, mass_matrix, q)
    return EquationsOfMotion(
        spec=spec,
        q=q,
        qd=qd,
        qdd=qdd,
        kinetic=kinetic,
        potential=potential,
        generalized_forces=generalized,
        mass_matrix=mass_matrix,
        forces=forces,
        rhs=list(qd) + accelerations,
        # the branch switches first, numbered in order: asymmetric dampers, contacts, stops
        switches=dampers.switches + springs.switches + contacts.switches + stops.switches,
        outputs=springs.outputs + dampers.outputs + contacts.outputs + stops.outputs,
    )


#: ``d/dt`` along the motion (:func:`time_derivative` over a spec's coordinates).
_TimeDerivative = Callable[[sp.Expr], sp.Expr]


class _ElementTerms(NamedTuple):
    """What one kind of element adds to the equations of motion."""

    potential: sp.Expr
    generalized: list[sp.Expr]
    switches: list[Switch]
    outputs: list[Output]


def _virtual_power(force: sp.Expr, velocity: sp.Expr, qd: list[sp.Symbol]) -> list[sp.Expr]:
    """``Q_i = F d(v)/d(q_i')``: the generalized forces of a force ``F`` acting along ``v``."""
    return [force * sp.diff(velocity, qdi) for qdi in qd]


def _body_energies(spec: ModelSpec, ddt: _TimeDerivative) -> tuple[sp.Expr, sp.Expr]:
    """The bodies' kinetic energy and their potential energy in gravity."""
    kinetic = sp.S.Zero
    potential = sp.S.Zero
    for body in spec.bodies:
        if isinstance(body, PointMass):
            kinetic += body.mass * ddt(body.height) ** 2 / 2
            height = body.height
        elif isinstance(body, PitchingBody):
            kinetic += body.mass * ddt(body.heave) ** 2 / 2 + body.inertia * ddt(body.pitch) ** 2 / 2
            height = body.heave
        else:  # pragma: no cover - the spec only builds the two kinds
            raise TypeError(body)
        if spec.gravity is not None:
            potential += body.mass * spec.gravity * height
    return kinetic, potential


def _spring_terms(spec: ModelSpec, n_coordinates: int) -> _ElementTerms:
    """The springs' potential (eq. (1)), their landing switches at ``D = 0`` and outputs."""
    ell = spec.length_unit
    potential = sp.S.Zero
    switches: list[Switch] = []
    outputs: list[Output] = []
    for spring in spec.springs:
        d = spring_deformation(spec, spring)
        potential += spring.k * ell**2 * spring_energy(d / ell, spring.n)
        switches.append(Switch(spring.name, "spring", d, exponent=sp.sympify(spring.n), land=True))
        name = element_name(spring.name)
        outputs += [
            Output(f"{name}.deformation", "m", f"{spring.name}: deformation D (eq. (1)), > 0 in tension", d),
            Output(f"{name}.force", "N", f"{spring.name}: tension", spring.k * ell * spow(d / ell, spring.n)),
        ]
    return _ElementTerms(potential, [sp.S.Zero] * n_coordinates, switches, outputs)


def _damper_terms(spec: ModelSpec, qd: list[sp.Symbol], ddt: _TimeDerivative) -> _ElementTerms:
    """The dampers' generalized forces, the branch switches of the asymmetric ones (numbered from 0), outputs."""
    generalized = [sp.S.Zero] * len(qd)
    switches: list[Switch] = []
    outputs: list[Output] = []
    for damper in spec.dampers:
        v = ddt(damper.upper - damper.lower)
        tension = damper_tension(damper, v, len(switches))
        if isinstance(damper, AsymmetricDamper):
            switches.append(Switch(damper.name, "damper", v, index=len(switches)))
        name = element_name(damper.name)
        outputs += [
            Output(f"{name}.velocity", "m/s", f"{damper.name}: elongation rate, > 0 in rebound", v),
            Output(f"{name}.force", "N", f"{damper.name}: tension", tension),
        ]
        generalized = [g - term for g, term in zip(generalized, _virtual_power(tension, v, qd))]
    return _ElementTerms(sp.S.Zero, generalized, switches, outputs)


def _contact_terms(spec: ModelSpec, qd: list[sp.Symbol], ddt: _TimeDerivative, first_branch: int) -> _ElementTerms:
    """The contacts' generalized forces, their touch-down and clamp switches (two branches each), outputs."""
    generalized = [sp.S.Zero] * len(qd)
    switches: list[Switch] = []
    outputs: list[Output] = []
    for n, contact in enumerate(spec.contacts):
        d = spring_deformation(spec, contact)
        rate = ddt(contact.elongation)
        i, j = first_branch + 2 * n, first_branch + 2 * n + 1
        push, n_contact = contact_forces(spec, contact, rate, i, j)
        switches += [
            Switch(contact.name, "contact", -d, index=i, exponent=sp.sympify(contact.n), land=True, jump=True),
            Switch(f"{contact.name} clamp", "clamp", push, index=j),
        ]
        name = element_name(contact.name)
        outputs += [
            Output(f"{name}.deformation", "m", f"{contact.name}: deformation D (eq. (1)), < 0 compressed", d),
            Output(f"{name}.force", "N", f"{contact.name}: contact force pushing the wheel up, >= 0", n_contact),
            Output(
                f"{name}.in_contact",
                "1",
                f"{contact.name}: 1 while compressed and pushing (eq. (4) acts), else 0",
                branch(-d, branch(push, 1, 0, j), 0, i),
            ),
        ]
        generalized = [g + term for g, term in zip(generalized, _virtual_power(n_contact, rate, qd))]
    return _ElementTerms(sp.S.Zero, generalized, switches, outputs)


def _stop_terms(spec: ModelSpec, qd: list[sp.Symbol], ddt: _TimeDerivative, first_branch: int) -> _ElementTerms:
    """The travel stops' generalized forces, their branch switches (one each) and outputs."""
    generalized = [sp.S.Zero] * len(qd)
    switches: list[Switch] = []
    outputs: list[Output] = []
    for n, stop in enumerate(spec.stops):
        e = stop_penetration(spec, stop)
        stop_force = branch(e, stop.k * e**2, 0, first_branch + n)
        switches.append(Switch(stop.name, "stop", e, index=first_branch + n))
        name = element_name(stop.name)
        pulls = "pulling the ends together" if stop.direction == "rebound" else "pushing the ends apart"
        outputs += [
            Output(f"{name}.penetration", "m", f"{stop.name}: travel beyond the clearance, > 0 engaged", e),
            Output(f"{name}.force", "N", f"{stop.name}: force k e^2, {pulls}, >= 0", stop_force),
        ]
        tension = stop_force if stop.direction == "rebound" else -stop_force
        generalized = [g - term for g, term in zip(generalized, _virtual_power(tension, ddt(stop.elongation), qd))]
    return _ElementTerms(sp.S.Zero, generalized, switches, outputs)


def _external_force_terms(spec: ModelSpec, qd: list[sp.Symbol], ddt: _TimeDerivative) -> _ElementTerms:
    """The generalized forces of the external forces."""
    generalized = [sp.S.Zero] * len(qd)
    for force in spec.forces:
        generalized = [g + term for g, term in zip(generalized, _virtual_power(force.value, ddt(force.height), qd))]
    return _ElementTerms(sp.S.Zero, generalized, [], [])


def _check_inertia_at_rest(spec: ModelSpec, mass_matrix: sp.Matrix, q: list[sp.Symbol]) -> None:
    """Refuse a mass matrix that is singular at rest (every coordinate 0, the default parameters).

    The integration starts there, and a singular mass matrix has no accelerations: without
    this check the first step fails as a collapsed step size, or the motion "diverges".
    """
    values = {p.name: p.default for p in spec.parameters} | {k: float(v) for k, v in spec.frozen.items()}
    at_rest = {p.symbol: values[p.name] for p in spec.parameters} | dict.fromkeys(q, 0)
    try:
        numeric = np.array(mass_matrix.subs(at_rest).evalf(), dtype=float)
    except (TypeError, ValueError):  # an entry that is no number at rest (of time, say): not checked
        return
    # each coordinate's own inertia scales its row and column: 1e-6 kg beside 1e6 kg is regular
    diagonal = np.sqrt(np.abs(np.diag(numeric)))
    without = [c.name for c, d in zip(spec.coordinates, diagonal) if d == 0]
    if not without and np.linalg.cond(numeric / np.outer(diagonal, diagonal)) < 1e12:
        return
    which = f"coordinate(s) {', '.join(without)} carry no inertia there" if without else "its rows are dependent"
    raise SpecError(
        f"model {spec.name!r}: the mass matrix is singular at rest (coordinates 0, default parameters): {which}. "
        "Point masses count their vertical motion only (m/2 (d height/dt)^2); a rotation with inertia is a "
        "pitching_body"
    )


def _solve_euler_lagrange(
    lagrangian: sp.Expr,
    generalized: list[sp.Expr],
    q: list[sp.Symbol],
    qd: list[sp.Symbol],
    qdd: list[sp.Symbol],
    ddt: _TimeDerivative,
) -> tuple[sp.Matrix, list[sp.Expr], list[sp.Expr]]:
    """``M q'' = forces`` from ``d/dt (dL/dq_i') - dL/dq_i = Q_i``, and the accelerations solving it."""
    residuals = []
    for i, (qi, qdi) in enumerate(zip(q, qd)):
        residuals.append(ddt(sp.diff(lagrangian, qdi)) - sp.diff(lagrangian, qi) - generalized[i])
    mass_matrix = sp.Matrix([[sp.diff(r, a) for a in qdd] for r in residuals])
    if any(sp.diff(mass_matrix, a) != sp.zeros(*mass_matrix.shape) for a in qdd):  # pragma: no cover
        raise AssertionError("Euler-Lagrange residuals must be linear in the accelerations")
    zero_acc = dict.fromkeys(qdd, 0)
    forces = [-(r - sum((m * a for m, a in zip(mass_matrix.row(i), qdd)), sp.S.Zero)) for i, r in enumerate(residuals)]
    forces = [sp.expand(f).subs(zero_acc) if f.has(*qdd) else f for f in forces]
    if mass_matrix.is_diagonal():
        accelerations = [forces[i] / mass_matrix[i, i] for i in range(len(q))]
    else:
        accelerations = list(mass_matrix.LUsolve(sp.Matrix(forces)))
    return mass_matrix, forces, accelerations
