"""Generate the C99 source, header and manifest entry of one model.

The generated translation unit defines, for ``N`` states and ``P`` parameters:

``model_prepare(p, w)``
    copies the ``P`` parameters into the work array ``w`` and appends every
    parameter-only constant (static deflections, ``2 pi f``, ``k/100/m``...).
    Call it once per parameter set; everything below reads ``w``.
``model_rhs(t, y, w, dy)``
    the right-hand side ``dy = f(t, y)``.
``model_jac(t, y, w, jac)``
    the dense Jacobian ``d f / d y`` in row-major order.
``model_rhs_jmul(t, y, w, k, phi, dy, dphi, trace)``
    ``f``, the product ``J Phi`` for ``k`` tangent vectors stored row-major as
    an ``N x k`` block, and ``trace(J)``, sharing one CSE: the variational
    equations' right-hand side.
``model_derived(p, out)``
    named derived quantities: the forcing period and the static deflections.

All of them are ``static`` so that the integrators, compiled in the same
translation unit, inline them. They are printed from the expressions that the
audit (``derivation.paper``, ``derivation.statics``) checked: the only steps
between are the value-preserving rewrites of :mod:`derivation.printer`.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import sympy as sp

from . import __version__
from .lagrange import EquationsOfMotion, derive
from .printer import (
    ModelCPrinter,
    ParameterHoister,
    count_operations,
    cse_function,
    prepare_expressions,
)
from .spec import ModelSpec, t
from .statics import static_deflections


@dataclass(frozen=True)
class GeneratedModel:
    name: str
    #: file name -> text, e.g. {"halfcar.c": ..., "halfcar.h": ...}
    files: dict[str, str]
    #: this model's entry of generated/manifest.json
    manifest: dict[str, object]


def substituted_equations(eom: EquationsOfMotion) -> tuple[list[sp.Expr], dict[sp.Symbol, sp.Expr]]:
    """The right-hand side with static deflections and frozen parameters substituted."""
    spec = eom.spec
    deflections = static_deflections(spec)
    frozen = {spec.param(name).symbol: value for name, value in spec.frozen.items()}
    rhs = [sp.sympify(r).subs(deflections).subs(frozen) for r in eom.rhs]
    return rhs, frozen


def generate(spec: ModelSpec, eom: EquationsOfMotion | None = None) -> GeneratedModel:
    """Derive (unless given) and print ``spec`` as C99."""
    eom = eom or derive(spec)
    state = eom.state
    n_state = len(state)
    params = spec.parameter_symbols
    n_param = len(params)
    rhs, frozen = substituted_equations(eom)
    free_params = [p for p in params if p not in frozen]

    jac = sp.Matrix(rhs).jacobian(state)
    trace = sp.Add(*(jac[i, i] for i in range(n_state)))
    deflections = static_deflections(spec)
    derived_names = ["forcing_period", *(s.deflection.name for s in spec.springs)]
    derived_exprs = [spec.forcing_period, *(deflections[s.deflection] for s in spec.springs)]
    derived_exprs = [sp.sympify(e).subs(frozen) for e in derived_exprs]

    # Rewrites, then hoisting of parameter-only subexpressions into w.
    param_set = set(free_params)
    rhs_p = prepare_expressions(rhs, param_set)
    jac_p = prepare_expressions(list(jac), param_set)
    trace_p = prepare_expressions([trace], param_set)[0]
    hoister = ParameterHoister(param_set)
    rhs_h = [hoister.visit(e) for e in rhs_p]
    jac_h = [hoister.visit(e) for e in jac_p]
    trace_h = hoister.visit(trace_p)
    constants = hoister.definitions
    n_work = n_param + len(constants)

    names: dict[sp.Symbol, str] = {t: "t"}
    names.update({s: f"y[{i}]" for i, s in enumerate(state)})
    names.update({p: f"w[{i}]" for i, p in enumerate(params)})
    names.update({c: f"w[{n_param + i}]" for i, (c, _) in enumerate(constants)})
    printer = ModelCPrinter(names)
    param_printer = ModelCPrinter({p: f"p[{i}]" for i, p in enumerate(params)})

    nonzero = [(i, j) for i in range(n_state) for j in range(n_state) if jac_h[i * n_state + j] != 0]

    prepare = cse_function(
        "static void model_prepare(const double *restrict p, double *restrict w)",
        "Work array: w[0..NPARAM-1] = p, then parameter-only constants.",
        [f"w[{n_param + i}]" for i in range(len(constants))],
        [e for _, e in constants],
        "q",
        # Parameters are copied first so that per-step functions address them as w[i].
        prologue=["    for (int i = 0; i < MODEL_NPARAM; ++i) w[i] = p[i];"],
    )
    rhs_fn = cse_function(
        "static inline void model_rhs(double t, const double *restrict y, const double *restrict w, "
        "double *restrict dy)",
        "Right-hand side dy = f(t, y).",
        [f"dy[{i}]" for i in range(n_state)],
        rhs_h,
        "x",
    )
    jac_fn = cse_function(
        "static inline void model_jac(double t, const double *restrict y, const double *restrict w, "
        "double *restrict jac)",
        "Jacobian jac[i*N + j] = d f_i / d y_j (row-major, zeros written).",
        [f"jac[{k}]" for k in range(n_state * n_state)],
        jac_h,
        "x",
    )
    jmul_targets = [f"dy[{i}]" for i in range(n_state)] + ["*trace"]
    jmul_exprs = [*rhs_h, trace_h]
    jac_locals = []
    for i, j in nonzero:
        value = jac_h[i * n_state + j]
        if value != 1:
            jac_locals.append((i, j))
            jmul_targets.append(f"const double J{i}_{j}")
            jmul_exprs.append(value)
    loop = ["    for (int c = 0; c < k; ++c) {"]
    for i in range(n_state):
        terms = []
        for j in range(n_state):
            if (i, j) not in nonzero:
                continue
            phi = f"phi[{j} * k + c]"
            terms.append(phi if (i, j) not in jac_locals else f"J{i}_{j} * {phi}")
        loop.append(f"        dphi[{i} * k + c] = {' + '.join(terms) if terms else '0.0'};")
    loop.append("    }")
    jmul_fn = cse_function(
        "static inline void model_rhs_jmul(double t, const double *restrict y, const double *restrict w, int k, "
        "const double *restrict phi, double *restrict dy, double *restrict dphi, double *restrict trace)",
        "f(t, y), J(t, y) Phi for k tangent vectors (Phi row-major N x k), and trace J.",
        jmul_targets,
        jmul_exprs,
        "x",
        epilogue=loop,
    )
    derived_fn = cse_function(
        "static void model_derived(const double *restrict p, double *restrict out)",
        "Derived quantities: " + ", ".join(derived_names) + ".",
        [f"out[{i}]" for i in range(len(derived_names))],
        derived_exprs,
        "q",
    )

    header = _header(spec, eom, n_work, derived_names, nonzero, frozen)
    body_parts = [
        f"/* {spec.name}.c: generated by `python -m derivation` (derivation {__version__}). Do not edit. */",
        f'#include "{spec.name}.h"',
        "#include <math.h>",
        "",
        prepare.render(param_printer),
        "",
        rhs_fn.render(printer),
        "",
        jac_fn.render(printer),
        "",
        jmul_fn.render(printer),
        "",
        derived_fn.render(param_printer),
        "",
    ]
    source = "\n".join(body_parts)
    files = {f"{spec.name}.h": header, f"{spec.name}.c": source}
    manifest = {
        "spec_hash": spec.fingerprint(),
        "title": spec.title,
        "reference": spec.reference,
        "spring_units": spec.spring_units,
        "header": f"{spec.name}.h",
        "source": f"{spec.name}.c",
        "source_sha256": hashlib.sha256((header + source).encode()).hexdigest(),
        "state_names": [s.name for s in state],
        "state_units": [c.unit for c in spec.coordinates] + [f"{c.unit}/s" for c in spec.coordinates],
        "parameters": [
            {
                "name": p.name,
                "default": p.default,
                "unit": p.unit,
                "description": p.description,
                "kind": p.kind,
                "bounds": p.bounds.as_dict(),
                "allowed": p.bounds.describe(),
                "frozen": float(spec.frozen[p.name]) if p.name in spec.frozen else None,
                "note": p.note,
            }
            for p in spec.parameters
        ],
        "n_work": n_work,
        "derived": derived_names,
        "forcing_period": str(spec.forcing_period),
        "jacobian_nonzeros": len(nonzero),
        "operation_counts": {
            "rhs": count_operations(rhs_fn),
            "jacobian": count_operations(jac_fn),
            "rhs_jmul": count_operations(jmul_fn),
            "prepare": count_operations(prepare),
        },
    }
    return GeneratedModel(spec.name, files, manifest)


def _header(
    spec: ModelSpec,
    eom: EquationsOfMotion,
    n_work: int,
    derived_names: list[str],
    nonzero: list[tuple[int, int]],
    frozen: dict[sp.Symbol, sp.Expr],
) -> str:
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
    lines.append("/* Derived quantities out[i] of model_derived: " + ", ".join(derived_names) + " */")
    lines += [
        "",
        "static void model_prepare(const double *restrict p, double *restrict w);",
        "static inline void model_rhs(double t, const double *restrict y, const double *restrict w, "
        "double *restrict dy);",
        "static inline void model_jac(double t, const double *restrict y, const double *restrict w, "
        "double *restrict jac);",
        "static inline void model_rhs_jmul(double t, const double *restrict y, const double *restrict w, int k, "
        "const double *restrict phi, double *restrict dy, double *restrict dphi, double *restrict trace);",
        "static void model_derived(const double *restrict p, double *restrict out);",
        "",
        f"#endif /* {guard} */",
        "",
    ]
    return "\n".join(lines)
