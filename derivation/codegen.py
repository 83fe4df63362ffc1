"""Generate the C99 source, header and manifest entry of one model.

The generated translation unit defines, for ``N`` states and ``P`` parameters:

``model_prepare(p, w)``
    copies the ``P`` parameters into the work array ``w`` and appends every
    parameter-only constant (static deflections, ``2 pi f``, ``k/100/m``...).
    Call it once per parameter set; everything below reads ``w``.
``model_rhs(t, y, w, mode, mismatch, dy)``
    the right-hand side ``dy = f(t, y)``.
``model_jac(t, y, w, mode, mismatch, jac)``
    the dense Jacobian ``d f / d y`` in row-major order (one-sided at the kinks).
``model_rhs_jmul(t, y, w, mode, mismatch, k, phi, dy, dphi, trace)``
    ``f``, the product ``J Phi`` for ``k`` tangent vectors stored row-major as
    an ``N x k`` block, and ``trace(J)``, sharing one CSE: the variational
    equations' right-hand side.
``model_switches(t, y, w, g)``
    the switching functions (``MODEL_NSWITCH``): first the ``MODEL_NBRANCH`` branch
    switches (the relative velocities of the asymmetric dampers, ...; bit ``i`` of
    ``mode`` freezes branch ``i``), then the landing-only ones (the deformations of the
    springs whose force is not smooth at ``D = 0``). ``MODEL_LAND_MASK`` marks the switches
    steps must end on, ``MODEL_JUMP_MASK`` those across which the vector field may jump.
``model_switch_gradients(t, y, w, grad, dgdt)``
    the gradients ``d g_i / d y`` (row-major ``NSWITCH x NSTATE``) and ``d g_i / d t``, for
    the saltation matrix at a jump.
``model_derived(p, out)``
    named derived quantities: the forcing period and the static deflections.
``model_outputs(t, y, w, out)``
    every element's deformation (springs) or relative velocity (dampers) and its force,
    ``MODEL_NOUTPUT`` values in the order of the manifest's ``outputs``.

``mode`` selects the branches: ``HC_PHYSICAL`` lets the sign of each switching function
decide (eq. (3) as printed); otherwise bit ``i`` says whether branch ``i`` is on, and
``*mismatch`` collects the branches whose switching function was seen on the other side.
The event-locating integrator freezes the branches during a step so that the step sees a
smooth vector field.

All functions are ``static`` so that the integrators, compiled in the same
translation unit, inline them. They are printed from the expressions that the
audit (``derivation.paper``, ``derivation.statics``) checked: the only steps
between are the value-preserving rewrites of :mod:`derivation.printer`.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import sympy as sp

from . import __version__
from .functions import spow
from .lagrange import EquationsOfMotion, Switch, derive
from .printer import (
    CFunction,
    ModelCPrinter,
    ParameterHoister,
    count_operations,
    cse_function,
    prepare_expressions,
)
from .spec import ModelSpec, Parameter, t
from .statics import static_deflections

MODE_MACROS = """\
/* Branch switches (eq. (3) among them). With HC_PHYSICAL set in `mode` the sign of the
 * switching function g decides (branch "on" for g >= 0: c_u for a damper in rebound).
 * Otherwise bit i of `mode` says whether branch i is on: the event-locating integrator
 * freezes the branch within a step, and bit i of *mismatch records that some evaluation
 * saw g on the other side of the frozen branch. */
#ifndef HC_PHYSICAL
#define HC_PHYSICAL (1u << 31)
static inline int hc_branch(unsigned mode, unsigned *mismatch, int i, double g)
{
    if (mode & HC_PHYSICAL) return g >= 0.0;
    const int frozen = (int)((mode >> i) & 1u);
    if ((g >= 0.0) != frozen) *mismatch |= 1u << i;
    return frozen;
}
#endif
#define HC_BRANCH(i, g) hc_branch(mode, mismatch, (i), (g))"""

TRIG_MACROS = """\
/* sin and cos of the per-step functions. The simulation core's extension and an exported FMU
 * define HC_SIN and HC_COS as the core's inline kernels (analysis/engine/csrc/hc_trig.h)
 * before they include this model; the model compiled on its own gets the C library's. */
#ifndef HC_SIN
#define HC_SIN sin
#define HC_COS cos
#endif"""


@dataclass(frozen=True)
class GeneratedModel:
    """The generated C of one model.

    Attributes
    ----------
    name : str
        The model's name.
    files : dict of str to str
        File name -> text (``<name>.c``, ``<name>.h``).
    manifest : dict
        This model's entry of ``generated/manifest.json``.
    """

    name: str
    #: file name -> text, e.g. {"halfcar.c": ..., "halfcar.h": ...}
    files: dict[str, str]
    #: this model's entry of generated/manifest.json
    manifest: dict[str, object]


def substituted_equations(eom: EquationsOfMotion) -> tuple[list[sp.Expr], dict[sp.Symbol, sp.Expr]]:
    """The right-hand side with static deflections and frozen parameters substituted.

    Parameters
    ----------
    eom : EquationsOfMotion
        The derived equations.

    Returns
    -------
    rhs : list of sympy.Expr
        The first-order right-hand side.
    frozen : dict of sympy.Symbol to sympy.Expr
        The frozen parameters' values.
    """
    spec = eom.spec
    deflections = static_deflections(spec)
    frozen = {spec.param(name).symbol: value for name, value in spec.frozen.items()}
    rhs = [sp.sympify(r).subs(deflections).subs(frozen) for r in eom.rhs]
    return rhs, frozen


def nonsmooth_switches(eom: EquationsOfMotion, frozen: dict[sp.Symbol, sp.Expr]) -> list[Switch]:
    """Branch switches in the order of their index, then the landing ones.

    A power-law spring whose exponent is an odd integer is smooth (``sgn(D)|D|^n = D^n``):
    it is left out.

    Parameters
    ----------
    eom : EquationsOfMotion
        The derived equations.
    frozen : dict of sympy.Symbol to sympy.Expr
        Frozen parameter values (an exponent frozen at an odd integer makes a spring smooth).

    Returns
    -------
    list of Switch
        The switches the generated code reports.
    """
    result = []
    for s in eom.switches:
        if s.kind == "spring" and not s.branch:
            n = sp.sympify(s.exponent).subs(frozen)
            if n.is_Integer and n.is_odd:
                continue
        result.append(s)
    branches = sorted((s for s in result if s.branch), key=lambda s: s.index)
    if [s.index for s in branches] != list(range(len(branches))):
        raise ValueError(f"branch switches must be numbered 0, 1, ...: got {[s.index for s in branches]}")
    if len(branches) > 31:
        raise ValueError(f"at most 31 branch switches (bits of `mode`), got {len(branches)}")
    return branches + [s for s in result if not s.branch]


def switch_mask(switches: list[Switch], flag: str) -> str:
    """A C literal with bit ``i`` set where switch ``i`` has ``flag`` (``"land"`` or ``"jump"``).

    Parameters
    ----------
    switches : list of Switch
        The switches.
    flag : str
        ``"land"`` or ``"jump"``.

    Returns
    -------
    str
        The C integer literal.
    """
    return f"0x{sum(1 << i for i, s in enumerate(switches) if getattr(s, flag)):x}u"


def _signature(name: str, args: str) -> str:
    return f"static inline void {name}({args})"


STEP_ARGS = "double t, const double *restrict y, const double *restrict w, unsigned mode, unsigned *restrict mismatch"
#: the first statement of every function that takes `mode` but may not read it
_UNUSED_MODE = "    (void)mode; (void)mismatch;"


@dataclass(frozen=True)
class _Symbolic:
    """The expressions the generated functions evaluate, as audited (before the printer's rewrites)."""

    rhs: list[sp.Expr]
    #: d f_i / d y_j at index i * N + j
    jacobian: list[sp.Expr]
    trace: sp.Expr
    switches: list[Switch]
    switch_values: list[sp.Expr]
    #: d g_i / d y_j at index i * N + j
    switch_gradients: list[sp.Expr]
    switch_time_derivatives: list[sp.Expr]
    outputs: list[sp.Expr]
    #: per switch i: d f_j / d spow(g_i, n_i) at spow = 0 (index i * N + j), then the n_i (0: none)
    singular: list[sp.Expr]
    derived_names: list[str]
    derived: list[sp.Expr]
    #: the parameters not frozen: what the printer's rewrites treat as constant
    free_parameters: set[sp.Symbol]


@dataclass(frozen=True)
class _Hoisted:
    """The expressions of :class:`_Symbolic` rewritten for printing, reading the constants of ``w``."""

    rhs: list[sp.Expr]
    jacobian: list[sp.Expr]
    trace: sp.Expr
    switch_values: list[sp.Expr]
    switch_gradients: list[sp.Expr]
    switch_time_derivatives: list[sp.Expr]
    outputs: list[sp.Expr]
    singular: list[sp.Expr]
    #: (c_i, parameter-only expression), stored by model_prepare in w after the parameters
    constants: list[tuple[sp.Symbol, sp.Expr]]


@dataclass(frozen=True)
class _Functions:
    """The C functions of one translation unit, in the order they are printed."""

    prepare: CFunction
    rhs: CFunction
    jacobian: CFunction
    rhs_jmul: CFunction
    switches: CFunction
    switch_gradients: CFunction
    outputs: CFunction
    singular: CFunction
    derived: CFunction


def generate(spec: ModelSpec, eom: EquationsOfMotion | None = None, *, phase_shifts: bool = True) -> GeneratedModel:
    """Derive (unless given) and print ``spec`` as C99 (``phase_shifts=False`` only for the benchmark).

    Parameters
    ----------
    spec : ModelSpec
        The model's specification.
    eom : EquationsOfMotion, optional
        The derived equations (derived from ``spec`` when None).
    phase_shifts : bool, optional
        Expand the road's phase shifts (False only for the benchmark).

    Returns
    -------
    GeneratedModel
        The C files and the manifest entry.
    """
    eom = eom or derive(spec)
    symbolic = _symbolic_model(spec, eom)
    hoisted = _hoist(symbolic, phase_shifts=phase_shifts)
    nonzero = _jacobian_pattern(hoisted.jacobian, len(eom.state))
    n_param = len(spec.parameter_symbols)
    n_work = n_param + len(hoisted.constants)
    functions = _functions(symbolic, hoisted, nonzero, n_param)

    header = _header(spec, eom, n_work, symbolic.derived_names, nonzero, symbolic.switches, len(hoisted.outputs))
    source = _source(spec, functions, *_printers(spec, eom.state, hoisted.constants))
    manifest = _manifest(spec, eom, header + source, n_work, symbolic, nonzero, functions)
    return GeneratedModel(spec.name, {f"{spec.name}.h": header, f"{spec.name}.c": source}, manifest)


def _symbolic_model(spec: ModelSpec, eom: EquationsOfMotion) -> _Symbolic:
    """Every expression the C evaluates, with static deflections and frozen parameters substituted."""
    rhs, frozen = substituted_equations(eom)
    deflections = static_deflections(spec)

    def substituted(expr: object) -> sp.Expr:
        return sp.sympify(expr).subs(deflections).subs(frozen)

    state = eom.state
    jac = sp.Matrix(rhs).jacobian(state)
    switches = nonsmooth_switches(eom, frozen)
    switch_values = [substituted(s.expr) for s in switches]
    derived = [spec.forcing_period, *(deflections[s.deflection] for s in spec.preloaded)]
    return _Symbolic(
        rhs=rhs,
        jacobian=list(jac),
        trace=sp.Add(*(jac[i, i] for i in range(len(state)))),
        switches=switches,
        switch_values=switch_values,
        switch_gradients=[sp.diff(g, v) for g in switch_values for v in state],
        switch_time_derivatives=[sp.diff(g, t) for g in switch_values],
        outputs=[substituted(o.expr) for o in eom.outputs],
        singular=singular_terms(rhs, switches, switch_values, state),
        derived_names=["forcing_period", *(s.deflection.name for s in spec.preloaded)],
        derived=[sp.sympify(e).subs(frozen) for e in derived],
        free_parameters={p for p in spec.parameter_symbols if p not in frozen},
    )


def _hoist(symbolic: _Symbolic, *, phase_shifts: bool) -> _Hoisted:
    """The printer's rewrites, then hoisting of parameter-only subexpressions into ``w``.

    One hoister sees the expressions in a fixed order (the right-hand side first), which fixes
    the numbering of the constants ``c0, c1, ...`` and so the generated text.
    """
    hoister = ParameterHoister(symbolic.free_parameters)

    def prepared(exprs: list[sp.Expr]) -> list[sp.Expr]:
        rewritten = prepare_expressions(exprs, symbolic.free_parameters, phase_shifts=phase_shifts)
        return [hoister.visit(e) for e in rewritten]

    return _Hoisted(
        rhs=prepared(symbolic.rhs),
        jacobian=prepared(symbolic.jacobian),
        trace=prepared([symbolic.trace])[0],
        switch_values=prepared(symbolic.switch_values),
        switch_gradients=prepared(symbolic.switch_gradients),
        switch_time_derivatives=prepared(symbolic.switch_time_derivatives),
        outputs=prepared(symbolic.outputs),
        singular=prepared(symbolic.singular),
        constants=hoister.definitions,
    )


def _jacobian_pattern(jacobian: list[sp.Expr], n_state: int) -> list[tuple[int, int]]:
    """(i, j) with ``d f_i / d y_j`` not identically zero, row by row."""
    return [(i, j) for i in range(n_state) for j in range(n_state) if jacobian[i * n_state + j] != 0]


def _printers(
    spec: ModelSpec, state: list[sp.Symbol], constants: list[tuple[sp.Symbol, sp.Expr]]
) -> tuple[ModelCPrinter, ModelCPrinter]:
    """The printer of the per-step functions (``t``, ``y[i]``, ``w[i]``) and that of the ``p[i]`` functions."""
    params = spec.parameter_symbols
    names: dict[sp.Symbol, str] = {t: "t"}
    names.update({s: f"y[{i}]" for i, s in enumerate(state)})
    names.update({p: f"w[{i}]" for i, p in enumerate(params)})
    names.update({c: f"w[{len(params) + i}]" for i, (c, _) in enumerate(constants)})
    return ModelCPrinter(names, trig_macros=True), ModelCPrinter({p: f"p[{i}]" for i, p in enumerate(params)})


def _functions(symbolic: _Symbolic, hoisted: _Hoisted, nonzero: list[tuple[int, int]], n_param: int) -> _Functions:
    """Every C function of the translation unit, CSE'd."""
    return _Functions(
        prepare=_prepare_function(hoisted.constants, n_param),
        rhs=_rhs_function(hoisted.rhs),
        jacobian=_jacobian_function(hoisted.jacobian),
        rhs_jmul=_rhs_jmul_function(hoisted, nonzero),
        switches=_switches_function(symbolic.switches, hoisted.switch_values),
        switch_gradients=_switch_gradients_function(hoisted.switch_gradients, hoisted.switch_time_derivatives),
        outputs=_outputs_function(hoisted.outputs),
        singular=_singular_function(hoisted.singular, len(symbolic.switches), len(symbolic.rhs)),
        derived=_derived_function(symbolic.derived_names, symbolic.derived),
    )


def _prepare_function(constants: list[tuple[sp.Symbol, sp.Expr]], n_param: int) -> CFunction:
    """``model_prepare``: the work array, the parameters then the hoisted constants."""
    return cse_function(
        "static void model_prepare(const double *restrict p, double *restrict w)",
        "Work array: w[0..NPARAM-1] = p, then parameter-only constants.",
        [f"w[{n_param + i}]" for i in range(len(constants))],
        [e for _, e in constants],
        "q",
        # Parameters are copied first so that per-step functions address them as w[i].
        prologue=["    for (int i = 0; i < MODEL_NPARAM; ++i) w[i] = p[i];"],
    )


def _rhs_function(rhs: list[sp.Expr]) -> CFunction:
    """``model_rhs``: the right-hand side."""
    return cse_function(
        _signature("model_rhs", STEP_ARGS + ", double *restrict dy"),
        "Right-hand side dy = f(t, y).",
        [f"dy[{i}]" for i in range(len(rhs))],
        rhs,
        "x",
        prologue=[_UNUSED_MODE],
    )


def _jacobian_function(jacobian: list[sp.Expr]) -> CFunction:
    """``model_jac``: the dense row-major Jacobian, zeros written."""
    return cse_function(
        _signature("model_jac", STEP_ARGS + ", double *restrict jac"),
        "Jacobian jac[i*N + j] = d f_i / d y_j (row-major, zeros written).",
        [f"jac[{k}]" for k in range(len(jacobian))],
        jacobian,
        "x",
        prologue=[_UNUSED_MODE],
    )


def _rhs_jmul_function(hoisted: _Hoisted, nonzero: list[tuple[int, int]]) -> CFunction:
    """``model_rhs_jmul``: ``f``, ``trace J`` and ``J Phi`` from one CSE.

    The CSE assigns ``dy``, ``*trace`` and a local ``J<i>_<j>`` per Jacobian entry that is
    neither zero nor one; a loop over the ``k`` tangent vectors then sums the nonzero terms.
    """
    n_state = len(hoisted.rhs)
    targets = [f"dy[{i}]" for i in range(n_state)] + ["*trace"]
    exprs = [*hoisted.rhs, hoisted.trace]
    jac_locals = set()
    for i, j in nonzero:
        value = hoisted.jacobian[i * n_state + j]
        if value != 1:
            jac_locals.add((i, j))
            targets.append(f"const double J{i}_{j}")
            exprs.append(value)
    return cse_function(
        _signature(
            "model_rhs_jmul",
            STEP_ARGS + ", int k, const double *restrict phi, double *restrict dy, double *restrict dphi, "
            "double *restrict trace",
        ),
        "f(t, y), J(t, y) Phi for k tangent vectors (Phi row-major N x k), and trace J.",
        targets,
        exprs,
        "x",
        prologue=[_UNUSED_MODE],
        epilogue=_tangent_loop(n_state, nonzero, jac_locals),
    )


def _tangent_loop(n_state: int, nonzero: list[tuple[int, int]], jac_locals: set[tuple[int, int]]) -> list[str]:
    """The C loop ``dphi = J phi`` over the tangent vectors (a unit entry is a bare ``phi`` term)."""
    loop = ["    for (int c = 0; c < k; ++c) {"]
    for i in range(n_state):
        terms = [
            f"J{i}_{j} * phi[{j} * k + c]" if (i, j) in jac_locals else f"phi[{j} * k + c]"
            for j in range(n_state)
            if (i, j) in nonzero
        ]
        loop.append(f"        dphi[{i} * k + c] = {' + '.join(terms) if terms else '0.0'};")
    loop.append("    }")
    return loop


def _switches_function(switches: list[Switch], values: list[sp.Expr]) -> CFunction:
    """``model_switches``: the switching functions ``g``."""
    return cse_function(
        _signature(
            "model_switches", "double t, const double *restrict y, const double *restrict w, double *restrict g"
        ),
        "Switching functions: " + "; ".join(f"g[{i}] {s.kind} {s.name}" for i, s in enumerate(switches)) + ".",
        [f"g[{i}]" for i in range(len(switches))],
        values,
        "x",
        prologue=["    (void)t; (void)y; (void)w; (void)g;"],
    )


def _switch_gradients_function(gradients: list[sp.Expr], time_derivatives: list[sp.Expr]) -> CFunction:
    """``model_switch_gradients``: ``d g / d y`` (row-major) and ``d g / d t``."""
    return cse_function(
        _signature(
            "model_switch_gradients",
            "double t, const double *restrict y, const double *restrict w, double *restrict grad, "
            "double *restrict dgdt",
        ),
        "Gradients of the switching functions: grad[i*N + j] = d g_i / d y_j, dgdt[i] = d g_i / d t.",
        [f"grad[{k}]" for k in range(len(gradients))] + [f"dgdt[{i}]" for i in range(len(time_derivatives))],
        [*gradients, *time_derivatives],
        "x",
        prologue=["    (void)t; (void)y; (void)w; (void)grad; (void)dgdt;"],
    )


def _outputs_function(outputs: list[sp.Expr]) -> CFunction:
    """``model_outputs``: the element outputs, the branches decided by the signs (``HC_PHYSICAL``)."""
    return cse_function(
        "static void model_outputs(double t, const double *restrict y, const double *restrict w, double *restrict out)",
        "Element outputs (the manifest's `outputs`), with the damper branches decided by the signs.",
        [f"out[{i}]" for i in range(len(outputs))],
        outputs,
        "x",
        prologue=[
            "    (void)t; (void)y; (void)w; (void)out;",
            "    const unsigned mode = HC_PHYSICAL;",
            "    unsigned unused = 0u, *mismatch = &unused;",
            _UNUSED_MODE,
        ],
    )


def singular_terms(
    rhs: list[sp.Expr], switches: list[Switch], switch_values: list[sp.Expr], state: list[sp.Symbol]
) -> list[sp.Expr]:
    """The leading non-smooth term of ``f`` at each spring's zero crossing: ``b_i spow(g_i, n_i)``.

    Where switch ``i`` is a spring whose force ``spow(lambda g_i, n)`` (``lambda`` a constant,
    such as a unit scale) appears in the right-hand side, ``b_i = d f / d spow(g_i, n)`` at
    ``spow = 0``, that is ``lambda |lambda|^(n-1)`` times the derivative in the printed power.
    The integrator subtracts the part of the solution this term drives near a crossing (see
    ``analysis/engine/csrc/integrate.c``). Other switches get ``b_i = 0`` and ``n_i = 0``.

    Parameters
    ----------
    rhs : list of sympy.Expr
        The right-hand side, one expression per state.
    switches : list of Switch
        The switches, in the generated order.
    switch_values : list of sympy.Expr
        Their switching functions ``g_i`` as the generated code evaluates them.
    state : list of sympy.Symbol
        The state symbols.

    Returns
    -------
    list of sympy.Expr
        ``b_i`` row by row (``len(switches) * len(state)`` entries), then the exponents ``n_i``.
    """
    powers = set().union(set(), *(e.atoms(spow) for e in rhs))
    coefficients: list[sp.Expr] = []
    exponents: list[sp.Expr] = []
    for switch, g in zip(switches, switch_values, strict=True):
        match = _signed_power_of(powers, g, state) if switch.kind == "spring" else None
        if match is None:
            coefficients += [sp.S.Zero] * len(state)
            exponents.append(sp.S.Zero)
            continue
        power, scale = match
        n = power.args[1]
        marker = sp.Dummy("spow")
        factor = scale * sp.Abs(scale) ** (n - 1)
        coefficients += [sp.diff(e.xreplace({power: marker}), marker).subs(marker, 0) * factor for e in rhs]
        exponents.append(n)
    return coefficients + exponents


def _signed_power_of(powers: set[sp.Expr], g: sp.Expr, state: list[sp.Symbol]) -> tuple[sp.Expr, sp.Expr] | None:
    """The ``spow(lambda g, n)`` among ``powers`` with ``lambda`` free of the state and of t, and lambda."""
    for power in sorted(powers, key=sp.default_sort_key):
        scale = sp.simplify(power.args[0] / g)
        if scale != 0 and not (scale.free_symbols & {*state, t}):
            return power, scale
    return None


def _singular_function(singular: list[sp.Expr], n_switch: int, n_state: int) -> CFunction:
    """``model_singular``: each switch's coefficient ``b_i`` of ``spow(g_i, n_i)`` in ``f``, and ``n_i``.

    Any branch in ``b_i`` is decided by the signs (``HC_PHYSICAL``), as in ``model_outputs``.
    """
    return cse_function(
        _signature(
            "model_singular",
            "double t, const double *restrict y, const double *restrict w, double *restrict b, double *restrict n",
        ),
        "Leading non-smooth terms: f = ... + b_i spow(g_i, n_i) near g_i = 0; b[i*N + j], n[i] (0: none).",
        [f"b[{k}]" for k in range(n_switch * n_state)] + [f"n[{i}]" for i in range(n_switch)],
        singular,
        "x",
        prologue=[
            "    (void)t; (void)y; (void)w; (void)b; (void)n;",
            "    const unsigned mode = HC_PHYSICAL;",
            "    unsigned unused = 0u, *mismatch = &unused;",
            _UNUSED_MODE,
        ],
    )


def _derived_function(names: list[str], derived: list[sp.Expr]) -> CFunction:
    """``model_derived``: the named derived quantities, from the parameters ``p``."""
    return cse_function(
        "static void model_derived(const double *restrict p, double *restrict out)",
        "Derived quantities: " + ", ".join(names) + ".",
        [f"out[{i}]" for i in range(len(names))],
        derived,
        "q",
    )


def _source(spec: ModelSpec, functions: _Functions, step_printer: ModelCPrinter, param_printer: ModelCPrinter) -> str:
    """The text of ``<name>.c``: the functions in their order, each followed by a blank line."""
    step_functions = (
        functions.rhs,
        functions.jacobian,
        functions.rhs_jmul,
        functions.switches,
        functions.switch_gradients,
        functions.outputs,
        functions.singular,
    )
    rendered = [
        functions.prepare.render(param_printer),
        *(f.render(step_printer) for f in step_functions),
        functions.derived.render(param_printer),
    ]
    lines = [
        f"/* {spec.name}.c: generated by `python -m derivation` (derivation {__version__}). Do not edit. */",
        f'#include "{spec.name}.h"',
        "#include <math.h>",
        "",
    ]
    for text in rendered:
        lines += [text, ""]
    return "\n".join(lines)


def _manifest(
    spec: ModelSpec,
    eom: EquationsOfMotion,
    text: str,
    n_work: int,
    symbolic: _Symbolic,
    nonzero: list[tuple[int, int]],
    functions: _Functions,
) -> dict[str, object]:
    """This model's entry of ``generated/manifest.json`` (``text``: header then source, hashed)."""
    coordinates = spec.coordinates
    return {
        "spec_hash": spec.fingerprint(),
        "title": spec.title,
        "reference": spec.reference,
        "spring_units": spec.spring_units,
        "header": f"{spec.name}.h",
        "source": f"{spec.name}.c",
        "source_sha256": hashlib.sha256(text.encode()).hexdigest(),
        "state_names": [s.name for s in eom.state],
        "coordinates": [c.name for c in coordinates],
        "observed": spec.observed or [c.name for c in coordinates],
        "section_coordinate": spec.section_coordinate or (spec.observed or [coordinates[0].name])[0],
        "forcing_parameter": spec.forcing_parameter,
        "state_units": [c.unit for c in coordinates] + [f"{c.unit}/s" for c in coordinates],
        "state_descriptions": [c.description for c in coordinates]
        + [f"time derivative of {c.name}: {c.description}" for c in coordinates],
        "parameters": [_parameter_entry(spec, p) for p in spec.parameters],
        "n_work": n_work,
        "derived": symbolic.derived_names,
        "switches": [
            {"name": s.name, "kind": s.kind, "branch": s.branch, "land": s.land, "jump": s.jump}
            for s in symbolic.switches
        ],
        "outputs": [{"name": o.name, "unit": o.unit, "description": o.description} for o in eom.outputs],
        "forcing_period": str(spec.forcing_period),
        "jacobian_nonzeros": len(nonzero),
        #: (i, j) with d f_i / d y_j not identically zero: the derivative dependencies
        "jacobian_pattern": [list(ij) for ij in nonzero],
        "operation_counts": {
            "rhs": count_operations(functions.rhs),
            "jacobian": count_operations(functions.jacobian),
            "rhs_jmul": count_operations(functions.rhs_jmul),
            "prepare": count_operations(functions.prepare),
        },
    }


def _parameter_entry(spec: ModelSpec, p: Parameter) -> dict[str, object]:
    """One parameter of the manifest's ``parameters``."""
    return {
        "name": p.name,
        "default": p.default,
        "unit": p.unit,
        "description": p.description,
        "kind": p.kind,
        "bounds": p.bounds.as_dict(),
        "allowed": p.bounds.describe(),
        "frozen": float(spec.frozen[p.name]) if p.name in spec.frozen else None,
        "note": p.note,
        "sweep": list(p.sweep) if p.sweep is not None else None,
    }


def _header(
    spec: ModelSpec,
    eom: EquationsOfMotion,
    n_work: int,
    derived_names: list[str],
    nonzero: list[tuple[int, int]],
    switches: list[Switch],
    n_outputs: int,
) -> str:
    """The text of ``<name>.h``: sizes, masks, the branch macros, the layouts and the prototypes."""
    n_branch = sum(s.branch for s in switches)
    guard = f"MODEL_{spec.name.upper()}_H"
    lines = [
        f"/* {spec.name}.h: generated by `python -m derivation` (derivation {__version__}). Do not edit. */",
        f"/* {spec.title} */",
        f"/* spec sha256 {spec.fingerprint()} */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        f'#define MODEL_NAME "{spec.name}"',
        f"#define MODEL_NSTATE {len(eom.state)}",
        f"#define MODEL_NPARAM {len(spec.parameters)}",
        f"#define MODEL_NWORK {n_work}",
        f"#define MODEL_NDERIVED {len(derived_names)}",
        f"#define MODEL_JAC_NONZEROS {len(nonzero)}",
        f"#define MODEL_NSWITCH {len(switches)}",
        f"#define MODEL_NBRANCH {n_branch}",
        f"#define MODEL_LAND_MASK {switch_mask(switches, 'land')}",
        f"#define MODEL_JUMP_MASK {switch_mask(switches, 'jump')}",
        f"#define MODEL_NOUTPUT {n_outputs}",
        "",
        MODE_MACROS,
        "",
        TRIG_MACROS,
        "",
        "/* State y[i]:",
    ]
    units = [c.unit for c in spec.coordinates] + [f"{c.unit}/s" for c in spec.coordinates]
    for i, (s, u) in enumerate(zip(eom.state, units)):
        lines.append(f" *   {i:2d}  {s.name} [{u}]")
    lines.append(" */")
    lines.append("/* Parameters p[i] (the flat array passed to model_prepare):")
    for i, p in enumerate(spec.parameters):
        extra = f"  FROZEN at {spec.frozen[p.name]} in this code" if p.name in spec.frozen else ""
        lines.append(f" *   {i:2d}  {p.name} [{p.unit}] {p.description}{extra}")
    lines.append(" */")
    lines.append("/* Switching functions g[i] of model_switches:")
    for i, s in enumerate(switches):
        flags = ", ".join(f for f, on in (("branch", s.branch), ("land", s.land), ("jump", s.jump)) if on)
        lines.append(f" *   {i:2d}  {s.kind:<6s} {s.name} ({flags})")
    lines.append(" */")
    lines.append("/* Derived quantities out[i] of model_derived: " + ", ".join(derived_names) + " */")
    lines.append("/* Outputs out[i] of model_outputs:")
    for i, o in enumerate(eom.outputs):
        lines.append(f" *   {i:2d}  {o.name} [{o.unit}]")
    lines.append(" */")
    step_args = STEP_ARGS
    lines += [
        "",
        "static void model_prepare(const double *restrict p, double *restrict w);",
        f"static inline void model_rhs({step_args}, double *restrict dy);",
        f"static inline void model_jac({step_args}, double *restrict jac);",
        f"static inline void model_rhs_jmul({step_args}, int k, const double *restrict phi, double *restrict dy, "
        "double *restrict dphi, double *restrict trace);",
        "static inline void model_switches(double t, const double *restrict y, const double *restrict w, "
        "double *restrict g);",
        "static inline void model_switch_gradients(double t, const double *restrict y, const double *restrict w, "
        "double *restrict grad, double *restrict dgdt);",
        "static void model_outputs(double t, const double *restrict y, const double *restrict w, "
        "double *restrict out);",
        "static inline void model_singular(double t, const double *restrict y, const double *restrict w, "
        "double *restrict b, double *restrict n);",
        "static void model_derived(const double *restrict p, double *restrict out);",
        "",
        f"#endif /* {guard} */",
        "",
    ]
    return "\n".join(lines)
