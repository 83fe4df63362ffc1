"""The derivation audit report (``generated/derivation_report.md``).

Markdown with LaTeX so it renders on a code host. Everything in it is computed
here from the spec; nothing machine-dependent (timings, paths, dates) goes in,
so regeneration is byte-identical.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from . import __version__
from .functions import to_elementary
from .lagrange import EquationsOfMotion, element_name
from .paper import TEXT_NOTES, PrintedEquation, Proof, Transcription, transcribe
from .spec import ModelSpec, t
from .statics import at_rest, equilibrium_residual, static_deflections


def linearised_modes(eom: EquationsOfMotion) -> tuple[np.ndarray, np.ndarray]:
    """Undamped natural frequencies (Hz) and mode shapes at the static equilibrium.

    ``K = -M d(q'')/dq`` at the zero state with the road at rest and the
    static deflections substituted; modes solve ``K v = w^2 M v``. Mode shapes
    are scaled so that their largest component is +1.

    Parameters
    ----------
    eom : EquationsOfMotion
        The derived equations.

    Returns
    -------
    frequencies : numpy.ndarray
        Ascending [Hz].
    shapes : numpy.ndarray
        One mode shape per column.
    """
    spec = eom.spec
    n = len(eom.q)
    values = {p.symbol: p.default for p in spec.parameters}
    rest = at_rest(spec)
    zero = dict.fromkeys(eom.state, 0)
    deflections = static_deflections(spec)
    acc = sp.Matrix(eom.rhs[n:]).subs(deflections)
    stiffness = -(eom.mass_matrix * acc.jacobian(eom.q))
    k_num = np.array(stiffness.subs(rest).subs(zero).subs(t, 0).subs(values).evalf(), dtype=float)
    m_num = np.array(eom.mass_matrix.subs(values).evalf(), dtype=float)
    w2, vecs = np.linalg.eig(np.linalg.solve(m_num, k_num))
    order = np.argsort(w2.real)
    freqs = np.sqrt(w2.real[order]) / (2 * np.pi)
    shapes = vecs.real[:, order]
    for j in range(n):
        col = shapes[:, j]
        shapes[:, j] = col / col[np.argmax(np.abs(col))]
    return freqs, shapes


def _fmt(x: float, digits: int = 4) -> str:
    return f"{x:.{digits}g}"


def _latex(expr: sp.Expr) -> str:
    """LaTeX with x_b_dot -> \\dot{x}_{b} and theta_ddot -> \\ddot{\\theta}."""
    names = {}
    for s in sp.sympify(expr).free_symbols:
        for suffix, accent in (("_ddot", "ddot"), ("_dot", "dot")):
            if s.name.endswith(suffix):
                base = sp.latex(sp.Symbol(s.name.removesuffix(suffix)))
                names[s] = rf"\{accent}{{{base}}}"
                break
    return sp.latex(expr, symbol_names=names)


def parameter_table(spec: ModelSpec) -> list[str]:
    """The report's parameter table.

    Parameters
    ----------
    spec : ModelSpec
        The model's specification.

    Returns
    -------
    list of str
        Markdown table lines: name, default, unit, allowed range, description.
    """
    rows = ["| name | default | unit | allowed | description |", "|---|---|---|---|---|"]
    for p in spec.parameters:
        frozen = f" (frozen at {spec.frozen[p.name]} in the generated code)" if p.name in spec.frozen else ""
        note = f"; {p.note}" if p.note else ""
        rows.append(
            f"| `{p.name}` | {p.default:.6g} | {p.unit} | {p.bounds.describe()} | {p.description}{note}{frozen} |"
        )
    return rows


def element_list(spec: ModelSpec) -> list[str]:
    """The report's list of elements (bodies, springs, dampers, inputs, gravity).

    Parameters
    ----------
    spec : ModelSpec
        The model's specification.

    Returns
    -------
    list of str
        Markdown list lines.
    """
    lines = []
    for b in spec.bodies:
        if hasattr(b, "height"):
            lines.append(f"- point mass **{b.name}**: ${_latex(b.mass)}$ at height ${_latex(b.height)}$")  # type: ignore[union-attr]
        else:
            lines.append(
                f"- rigid body **{b.name}**: mass ${_latex(b.mass)}$, pitch inertia ${_latex(b.inertia)}$, "  # type: ignore[union-attr]
                f"heave ${_latex(b.heave)}$, pitch ${_latex(b.pitch)}$"  # type: ignore[union-attr]
            )
    for s in spec.springs:
        pre = "static (solved)" if s.preload == "static" else f"fixed ${_latex(sp.sympify(s.preload))}$"
        lines.append(
            f"- power-law spring **{s.name}**: $k = {_latex(s.k)}$, $n = {_latex(s.n)}$, between "
            f"${_latex(s.upper)}$ and ${_latex(s.lower)}$; deflection ${_latex(s.deflection)}$, preload {pre}"
        )
    for d in spec.dampers:
        if hasattr(d, "c_u"):
            lines.append(
                f"- asymmetric damper **{d.name}**: $c_u = {_latex(d.c_u)}$, $c_d = {_latex(d.c_d)}$, "  # type: ignore[union-attr]
                f"between ${_latex(d.upper)}$ and ${_latex(d.lower)}$"
            )
        else:
            lines.append(
                f"- viscous damper **{d.name}**: $c = {_latex(d.c)}$, between ${_latex(d.upper)}$ and "  # type: ignore[union-attr]
                f"${_latex(d.lower)}$"
            )
    for c in spec.contacts:
        pre = "static (solved)" if c.preload == "static" else f"fixed ${_latex(sp.sympify(c.preload))}$"
        lines.append(
            f"- unilateral contact **{c.name}**: $k = {_latex(c.k)}$, $n = {_latex(c.n)}$, $c = {_latex(c.c)}$, "
            f"between ${_latex(c.upper)}$ and ${_latex(c.lower)}$; deflection ${_latex(c.deflection)}$, preload {pre}"
        )
    for st in spec.stops:
        lines.append(
            f"- {st.direction} stop **{st.name}**: $k = {_latex(st.k)}$, clearance ${_latex(st.clearance)}$, "
            f"between ${_latex(st.upper)}$ and ${_latex(st.lower)}$"
        )
    for e in spec.excitations:
        lines.append(f"- base excitation **{e.name}**: ${_latex(e.symbol)} = {_latex(e.height)}$")
    for f in spec.forces:
        lines.append(f"- external force **{f.name}**: ${_latex(f.value)}$ at ${_latex(f.height)}$")
    if spec.gravity is not None:
        lines.append(f"- gravity ${_latex(spec.gravity)}$ on every mass")
    lines.append(f"- forcing period (Poincare sampling interval): $T = {_latex(spec.forcing_period)}$")
    return lines


def halfcar_report(
    eoms: dict[str, EquationsOfMotion],
    proofs: dict[str, Proof],
    other: dict[str, EquationsOfMotion],
    operation_counts: dict[str, dict[str, int]],
) -> str:
    """The audit report of the half-car (both readings) and the other shipped specs.

    Parameters
    ----------
    eoms : dict of str to EquationsOfMotion
        The half-car's readings.
    proofs : dict of str to Proof
        Their proofs against the paper.
    other : dict of str to EquationsOfMotion
        The other built-in models.
    operation_counts : dict of str to dict of str to int
        Operations per generated function, per model.

    Returns
    -------
    str
        The Markdown of ``generated/derivation_report.md``.
    """
    cm = eoms["halfcar"]
    transcription = transcribe(cm.spec)
    sections = [
        _report_header(cm.spec),
        _specification_section(cm.spec),
        _lagrangian_section(cm),
        _printed_equations_section(cm, transcription),
        _typos_section(transcription),
        _checks_section(eoms, proofs),
        _static_deflections_section(eoms),
        _modes_section(eoms),
        _codegen_section(operation_counts),
        _other_specs_section(other),
    ]
    unilateral = {name: eom for name, eom in other.items() if eom.spec.contacts or eom.spec.stops}
    if unilateral:
        sections.append(contact_section(unilateral))
    return "\n".join(line for section in sections for line in section).rstrip() + "\n"


def _report_header(spec: ModelSpec) -> list[str]:
    """The title, what generated the report, and the spec's source and fingerprint."""
    out: list[str] = []
    w = out.append
    w("# Derivation audit report")
    w("")
    w("Generated by `python -m derivation` (`nox -s derive`); do not edit. It documents how the")
    w("equations compiled in `generated/` were obtained and checked.")
    w("")
    w(f"- derivation {__version__}, SymPy {sp.__version__}")
    w(f"- source: {spec.reference}")
    w(f"- spec sha256 (`halfcar`): `{spec.fingerprint()}`")
    w("")
    return out


def _specification_section(spec: ModelSpec) -> list[str]:
    """Section 1: the coordinates, elements and parameters of the half-car spec."""
    out: list[str] = []
    w = out.append
    w("## 1. The specification")
    w("")
    w("Coordinates (zero at the static equilibrium):")
    w("")
    for c in spec.coordinates:
        w(f"- `{c.name}` [{c.unit}]: {c.description}")
    w("")
    w("Elements:")
    w("")
    out.extend(element_list(spec))
    w("")
    w("Parameters (defaults: Table 1 and Section 3 of the paper):")
    w("")
    out.extend(parameter_table(spec))
    w("")
    return out


def _lagrangian_section(cm: EquationsOfMotion) -> list[str]:
    """Section 2: the energies and the generalized forces of the cm reading."""
    out: list[str] = []
    w = out.append
    w("## 2. Lagrangian and generalized forces")
    w("")
    w("With $\\ell$ the length unit of eq. (1) ($\\ell = 1/100$ in the cm reading, $1$ in SI), a spring of")
    w("deformation $D$ stores $k \\ell^2 E(D/\\ell, n)$ with $E(u, n) = |u|^{n+1}/(n+1)$, so its tension is")
    w("$k \\ell \\operatorname{sgn}(D/\\ell)|D/\\ell|^n$: eq. (1) with $k_s = k\\ell$ and $D_s = D/\\ell$.")
    w("")
    w(f"$$T = {_latex(cm.kinetic)}$$")
    w("")
    w(f"$$V = {_latex(cm.potential)}$$")
    w("")
    w("Generalized forces from virtual power (dampers):")
    w("")
    for q, Q in zip(cm.q, cm.generalized_forces):
        w(f"$$Q_{{{_latex(q)}}} = {_latex(Q)}$$")
        w("")
    return out


def _printed_equations_section(cm: EquationsOfMotion, tr: Transcription) -> list[str]:
    """Section 3: the printed definitions, then each of eqs. (7)-(10) printed, corrected and derived."""
    out: list[str] = []
    w = out.append
    w("## 3. Derived equations beside the printed ones")
    w("")
    w("Printed definitions (Section 2 of the paper, eq. (1) in the cm reading):")
    w("")
    for name, expr in tr.definitions.items():
        w(f"$${sp.latex(sp.Symbol(name))} = {_latex(expr)}$$")
        w("")
    for printed, corrected in zip(tr.printed, tr.corrected):
        out.extend(_printed_equation(cm, printed, corrected))
    return out


def _printed_equation(cm: EquationsOfMotion, printed: PrintedEquation, corrected: PrintedEquation) -> list[str]:
    """One equation of Section 3: as printed, corrected (if a typo changed it) and derived."""
    index = {c.name: i for i, c in enumerate(cm.spec.coordinates)}
    (acc,) = corrected.lhs.atoms(sp.Symbol) & set(cm.qdd)
    i = index[acc.name.removesuffix("_ddot")]
    out: list[str] = []
    w = out.append
    w(f"### Eq. ({printed.number}): {printed.label}")
    w("")
    w("As printed:")
    w("")
    w(f"$${_latex(printed.lhs)} = {_latex(printed.rhs)}$$")
    w("")
    if (printed.lhs, printed.rhs) != (corrected.lhs, corrected.rhs):
        w("Corrected:")
        w("")
        w(f"$${_latex(corrected.lhs)} = {_latex(corrected.rhs)}$$")
        w("")
    w("Derived (Euler-Lagrange, cm reading):")
    w("")
    w(f"$${_latex(cm.mass_matrix[i, i] * acc)} = {_latex(to_elementary(cm.forces[i]))}$$")
    w("")
    return out


def _typos_section(tr: Transcription) -> list[str]:
    """Section 4: the table of typos and the remarks on the text."""
    out: list[str] = []
    w = out.append
    w("## 4. Typos in the printed equations")
    w("")
    w("| eq. | printed | corrected | reason |")
    w("|---|---|---|---|")
    for typo in tr.typos:
        w(f"| ({typo.equation}) | ${_latex(typo.printed)}$ | ${_latex(typo.corrected)}$ | {typo.reason} |")
    w("")
    w("Other remarks on the text:")
    w("")
    for note in TEXT_NOTES:
        w(f"- {note}")
    w("")
    return out


def _checks_section(eoms: dict[str, EquationsOfMotion], proofs: dict[str, Proof]) -> list[str]:
    """Section 5: the proof's checks per reading and equation, and the static equilibrium residuals."""
    out: list[str] = []
    w = out.append
    w("## 5. Checks")
    w("")
    w(
        "| reading | eq. | LHS coefficient = mass matrix | derived - corrected printed expands to 0 | numeric max rel. difference < 1e-12 |"
    )
    w("|---|---|---|---|---|")
    for reading, proof in proofs.items():
        for check in proof.checks:
            w(
                f"| {reading} | ({check.number}) | {'yes' if check.coefficient_matches else '**NO**'} | "
                f"{'yes' if check.symbolic_zero else '**NO**'} | {'yes' if check.numeric_max_rel_error < 1e-12 else '**NO**'} |"
            )
    w("")
    n_points = next(iter(proofs.values())).n_numeric_points
    w(f"Numeric comparison: {n_points} random times, states (|y| <= 0.1), parameters (defaults +-20 %) and")
    w("static deflections (0..0.1 m), differences relative to the largest of |derived|, |printed| and")
    w("the body weight. The printed eq. (9) *without* the corrections does not match the derivation:")
    w(f"{'confirmed' if all(p.printed_uncorrected_differs for p in proofs.values()) else '**NOT confirmed**'}.")
    w("")
    w("Static equilibrium: with the static deflections below, the right-hand side at the zero state")
    w("with the road at rest ($A = 0$) simplifies to")
    for name, eom in eoms.items():
        residual = equilibrium_residual(eom)
        w(f"- `{name}`: `{residual}`")
    w("")
    return out


def _static_deflections_section(eoms: dict[str, EquationsOfMotion]) -> list[str]:
    """Section 6: the static deflections per reading, their values, and which tyre the road lifts off."""
    cm, si = eoms["halfcar"], eoms["halfcar_si"]
    out: list[str] = []
    w = out.append
    w("## 6. Static deflections")
    w("")
    w("From eq. (1) and the static load split: the front suspension carries")
    w("$m_b g l_r/(l_f + l_r)$, the rear $m_b g l_f/(l_f + l_r)$, each tyre that plus its wheel's weight.")
    w("")
    for name, eom in eoms.items():
        w(f"`{name}`:")
        w("")
        for delta, expr in static_deflections(eom.spec).items():
            w(f"$${_latex(delta)} = {_latex(expr)}$$")
            w("")
    w("| deflection | cm reading [mm] | SI reading [mm] |")
    w("|---|---|---|")
    values = {p.symbol: p.default for p in cm.spec.parameters}
    d_cm = static_deflections(cm.spec)
    d_si = static_deflections(si.spec)
    for (delta, e_cm), e_si in zip(d_cm.items(), d_si.values()):
        v_cm = float(e_cm.subs(values)) * 1e3
        v_si = float(e_si.subs({p.symbol: p.default for p in si.spec.parameters})) * 1e3
        w(f"| ${_latex(delta)}$ | {_fmt(v_cm)} | {_fmt(v_si)} |")
    w("")
    amplitude = values[cm.spec.param("A").symbol] * 1e3
    for reading, eom, deflections in (("cm", cm, d_cm), ("SI", si, d_si)):
        w(_tyre_lift_off(reading, eom, deflections, amplitude))
    w("")
    return out


def _tyre_lift_off(
    reading: str, eom: EquationsOfMotion, deflections: dict[sp.Symbol, sp.Expr], amplitude: float
) -> str:
    """The bullet saying which tyres' static deflection the road amplitude (mm) exceeds in one reading."""
    params = {p.symbol: p.default for p in eom.spec.parameters}
    tyres = [(str(d), float(e.subs(params)) * 1e3) for d, e in deflections.items() if str(d).endswith("1")]
    below = [name for name, v in tyres if v < amplitude]
    return (
        f"- {reading} reading: the road amplitude A = {_fmt(amplitude)} mm exceeds the static tyre "
        f"deflection of {', '.join(below) if below else 'neither tyre'}"
        + (
            ": even with the wheel at rest that tyre spring passes D = 0 (the wheel would leave the road)."
            if below
            else "."
        )
    )


def _modes_section(eoms: dict[str, EquationsOfMotion]) -> list[str]:
    """Section 7: the linearised natural frequencies and mode shapes per reading."""
    out: list[str] = []
    w = out.append
    w("## 7. Linearised natural frequencies and mode shapes")
    w("")
    w("Undamped, about the static equilibrium, defaults of Table 1. Mode shapes list")
    w("(x_b [m], theta [rad], x_f [m], x_r [m]) scaled so the largest component is 1.")
    w("")
    for name, eom in eoms.items():
        freqs, shapes = linearised_modes(eom)
        w(f"`{name}`:")
        w("")
        w("| mode | f [Hz] | x_b | theta | x_f | x_r |")
        w("|---|---|---|---|---|---|")
        for j, fr in enumerate(freqs):
            cells = " | ".join(_fmt(v, 3) for v in shapes[:, j])
            w(f"| {j + 1} | {_fmt(fr)} | {cells} |")
        w("")
    return out


def _codegen_section(operation_counts: dict[str, dict[str, int]]) -> list[str]:
    """Section 8: the rewrites between the derived expressions and the C, and the operation counts."""
    out: list[str] = []
    w = out.append
    w("## 8. Code generation")
    w("")
    w("The C printed in `generated/` comes from the derived expressions above after value-preserving")
    w("rewrites only (`derivation/printer.py`): sgn(D)|D|^n -> D|D|^(n-1); sin(wt + a) expanded so both")
    w("roads share one sin/cos pair; parameter-only subexpressions (static deflections included)")
    w("computed once per parameter set in `model_prepare`; then `sympy.cse`. The tests compare the")
    w("compiled right-hand side and Jacobian with these expressions at random states.")
    w("")
    w("| model | rhs ops | Jacobian ops | rhs + J Phi + trace ops | prepare ops |")
    w("|---|---|---|---|---|")
    for name, counts in operation_counts.items():
        w(f"| `{name}` | {counts['rhs']} | {counts['jacobian']} | {counts['rhs_jmul']} | {counts['prepare']} |")
    w("")
    return out


def _other_specs_section(other: dict[str, EquationsOfMotion]) -> list[str]:
    """Section 9: each other shipped spec's elements, equations and static equilibrium residual."""
    out: list[str] = []
    w = out.append
    w("## 9. The other shipped specs")
    w("")
    for name, eom in other.items():
        w(f"### `{name}`: {eom.spec.title}")
        w("")
        out.extend(element_list(eom.spec))
        w("")
        for i, acc in enumerate(eom.qdd):
            w(f"$${_latex(eom.mass_matrix[i, i] * acc)} = {_latex(to_elementary(eom.forces[i]))}$$")
            w("")
        w(f"Static equilibrium residual: `{equilibrium_residual(eom)}`")
        w("")
    return out


def contact_section(eoms: dict[str, EquationsOfMotion]) -> list[str]:
    """Section 10: the unilateral tyres and travel stops, their exact formulas and switching surfaces.

    Parameters
    ----------
    eoms : dict of str to EquationsOfMotion
        The derived contact models, by name.

    Returns
    -------
    list of str
        Markdown lines.
    """
    out = [
        "## 10. Unilateral tyres and travel stops",
        "",
        "A unilateral contact (a tyre on the road) of deformation $D = (\\text{upper} - \\text{lower}) - \\Delta$",
        "(eq. (1), $D < 0$ compressed) acts exactly as the bilateral tyre of eq. (4) while it is compressed and",
        "pushes, exerts nothing off the road and never pulls:",
        "",
        "$$N = -\\left(k \\ell \\operatorname{sgn}(D/\\ell)|D/\\ell|^{n} + c \\dot{D}\\right), \\qquad "
        "N_c = \\begin{cases} N & D < 0 \\text{ and } N \\geq 0 \\\\ 0 & \\text{otherwise} \\end{cases}"
        " = \\operatorname{branch}\\left(-D, \\operatorname{branch}(N, N, 0, j), 0, i\\right)$$",
        "",
        "$N_c$ pushes the two sides apart; it enters as the generalized force $Q_k = N_c\\,\\partial\\dot{D}/\\partial\\dot{q}_k$.",
        "Its switching surfaces: $g_i = -D$ (touch-down; branch, landing because $|D|^n$ is not smooth at",
        "$D = 0$, jump because at a touch-down with closing speed the force jumps by $c|\\dot{D}|$) and",
        "$g_j = N$ (the damper would pull; the force reaches zero continuously; branch only). At the static",
        "equilibrium the tyre is compressed by the bilateral model's static deflection and carries the same load.",
        "",
        "A travel stop between the points of a suspension spring, with $s = \\text{upper} - \\text{lower}$ and",
        "$s_0$ its value at the static equilibrium, has the penetration $e = (s_0 - s) - \\text{gap}$ (jounce,",
        "pushes the ends apart) or $e = (s - s_0) - \\text{gap}$ (rebound, pulls them together) and the force",
        "",
        "$$F = \\begin{cases} k e^2 & e \\geq 0 \\\\ 0 & e < 0 \\end{cases} = \\operatorname{branch}(e, k e^2, 0, m),"
        " \\qquad V = \\frac{k e^3}{3} \\ (e > 0),$$",
        "",
        "continuous with a continuous slope at $e = 0$: one branch switch $g_m = e$, neither landing nor jump.",
        "The clearances are $> 0$, so the stops are open at the static equilibrium. Branch indices: the",
        "asymmetric dampers first, then $(i, j)$ for each contact, then one per stop.",
        "",
    ]
    for name, eom in eoms.items():
        spec = eom.spec
        out += [f"### `{name}`", "", "| index | kind | switch | $g$ | flags |", "|---|---|---|---|---|"]
        ordered = sorted(eom.switches, key=lambda s: (not s.branch, s.index))
        for sw in ordered:
            flags = ", ".join(f for f, on in (("branch", sw.branch), ("land", sw.land), ("jump", sw.jump)) if on)
            index = str(sw.index) if sw.branch else "-"
            out.append(f"| {index} | {sw.kind} | {sw.name} | ${_latex(sw.expr)}$ | {flags} |")
        out += ["", "Element outputs of the contacts and stops (in `model_outputs`):", ""]
        for o in eom.outputs:
            if any(o.name.startswith(p) for p in _element_prefixes(spec)):
                out.append(f"- `{o.name}` [{o.unit}]: {o.description}; $= {_latex(to_elementary(o.expr))}$")
        out += ["", "Parameters of the stops (defaults and where they come from):", ""]
        stop_parameters = {str(s) for st in spec.stops for s in (st.k, st.clearance)}
        rows = parameter_table(spec)
        out += rows[:2] + [row for row, p in zip(rows[2:], spec.parameters) if p.name in stop_parameters]
        out.append("")
    return out


def _element_prefixes(spec: ModelSpec) -> list[str]:
    names = [c.name for c in spec.contacts] + [st.name for st in spec.stops]
    return [element_name(name) + "." for name in names]
