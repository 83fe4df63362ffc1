"""Print SymPy expressions of a model as C99 functions.

Three transformations sit between the audited expressions and the C text;
each leaves the value unchanged:

1. :func:`~derivation.functions.expand_signed_powers`: ``sgn(D)|D|^n`` becomes
   ``D |D|^(n-1)``, so the force and its derivative share one power.
2. :func:`expand_phase_shifts`: ``sin(w t + a)`` becomes
   ``sin(w t) cos(a) + cos(w t) sin(a)``, so both road inputs share one
   ``sin(w t)``/``cos(w t)`` pair (one reduction and one pair of kernels, see ``hc_trig.h``).
3. :class:`ParameterHoister`: every maximal subexpression that depends on the
   parameters only (``k_f2/100/m_b``, ``2 pi f``, the static deflections...) is
   computed once per parameter set by ``model_prepare`` into the work array
   ``w``; the per-step functions read ``w``.

A branch (eq. (3) among them) is printed as ``HC_BRANCH(i, g) ? on : off``: the sign of
``g`` decides unless the caller froze branch ``i`` in ``mode`` (see the generated header). Then common-subexpression elimination (``sympy.cse``) and
a C99 printer that writes ``|x|^(1/2)`` as ``sqrt(fabs(x))``, ``|x|^(1/4)`` as
``sqrt(sqrt(fabs(x)))`` and small integer powers as products. The per-step functions call
``sin`` and ``cos`` through the macros ``HC_SIN`` and ``HC_COS`` (see ``TRIG_MACROS`` in
:mod:`derivation.codegen`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import sympy as sp
from sympy.printing.c import C99CodePrinter

from .functions import expand_signed_powers
from .spec import t


def check_printable(expr: sp.Expr) -> sp.Expr:
    """The C printer has no form for a general ``Piecewise``: branches arrive as ``branch`` or ``damper_coefficient``.

    Parameters
    ----------
    expr : sympy.Expr
        An expression.

    Returns
    -------
    sympy.Expr
        ``expr`` unchanged.
    """
    if expr.has(sp.Piecewise):
        raise NotImplementedError(f"no C form for a Piecewise in {expr}")
    return expr


class ModelCPrinter(C99CodePrinter):
    """C99 printer with a symbol table and cheap forms of common powers.

    Parameters
    ----------
    names : dict of sympy.Symbol to str
        The C name of each symbol (``p[3]``, ``y[0]``, ...).
    trig_macros : bool
        Print ``sin`` and ``cos`` as the macros ``HC_SIN`` and ``HC_COS`` (the per-step
        functions: the simulation core's extension and an FMU define them as the core's
        inline kernels, the model compiled on its own gets the C library's through the
        generated header), or as the C library's ``sin`` and ``cos`` (the
        once-per-parameter-set functions).
    """

    def __init__(self, names: dict[sp.Symbol, str], *, trig_macros: bool = False):
        super().__init__({"math_macros": {}})
        self._names = names
        if trig_macros:
            known: dict[str, Any] = dict(self.known_functions)  # type: ignore[has-type]
            self.known_functions = {**known, "sin": "HC_SIN", "cos": "HC_COS"}

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        if expr in self._names:
            return self._names[expr]
        return super()._print_Symbol(expr)

    def _print_damper_coefficient(self, expr: sp.Expr) -> str:
        v, c_u, c_d = (self._print(arg) for arg in expr.args[:3])
        return f"(HC_BRANCH({int(expr.args[3])}, {v}) ? {c_u} : {c_d})"

    def _print_branch(self, expr: sp.Expr) -> str:
        g, on, off = (self._print(arg) for arg in expr.args[:3])
        return f"(HC_BRANCH({int(expr.args[3])}, {g}) ? {on} : {off})"

    def _print_Pi(self, expr: sp.Expr) -> str:
        return "3.14159265358979323846"

    def _print_Exp1(self, expr: sp.Expr) -> str:
        return "2.71828182845904523536"

    def _print_Rational(self, expr: sp.Rational) -> str:
        return f"({expr.p}.0/{expr.q}.0)"

    def _print_Integer(self, expr: sp.Integer) -> str:
        return f"{int(expr)}.0" if abs(int(expr)) < 2**53 else super()._print_Integer(expr)

    def _print_Pow(self, expr: sp.Pow) -> str:
        base, exp = expr.args
        b = self.parenthesize(base, 100)  # always parenthesise compound bases
        if exp == sp.Rational(1, 2):
            return f"sqrt({self._print(base)})"
        if exp == sp.Rational(1, 4):
            return f"sqrt(sqrt({self._print(base)}))"
        if exp == sp.Rational(3, 4):
            inner = self._print(base)
            return f"(sqrt({inner})*sqrt(sqrt({inner})))"
        if exp == sp.Rational(3, 2):
            inner = self._print(base)
            return f"({b}*sqrt({inner}))"
        if exp == -1:
            return f"(1.0/{b})"
        if exp == -sp.Rational(1, 2):
            return f"(1.0/sqrt({self._print(base)}))"
        if exp.is_Integer and 2 <= int(exp) <= 4:
            return "(" + "*".join([b] * int(exp)) + ")"
        if exp.is_Integer and -4 <= int(exp) <= -2:
            return "(1.0/(" + "*".join([b] * -int(exp)) + "))"
        return f"pow({self._print(base)}, {self._print(exp)})"


def expand_phase_shifts(expr: sp.Expr, constants: set[sp.Symbol]) -> sp.Expr:
    """``sin(w t + a) -> sin(w t) cos a + cos(w t) sin a`` for constant ``w``, ``a``.

    Parameters
    ----------
    expr : sympy.Expr
        An expression.
    constants : set of sympy.Symbol
        The symbols that are constant in time (the parameters).

    Returns
    -------
    sympy.Expr
        The expanded expression.
    """

    def split(arg: sp.Expr) -> tuple[sp.Expr, sp.Expr] | None:
        if not isinstance(arg, sp.Add):
            return None
        const = [a for a in arg.args if a.free_symbols <= constants]
        rest = [a for a in arg.args if not a.free_symbols <= constants]
        if not const or not rest:
            return None
        moving = sp.Add(*rest)
        if moving.free_symbols - constants != {t} or sp.diff(moving, t, 2) != 0:
            return None
        return moving, sp.Add(*const)

    def is_shifted(e: sp.Expr) -> bool:
        return isinstance(e, (sp.sin, sp.cos)) and split(e.args[0]) is not None

    def expand(e: sp.Expr) -> sp.Expr:
        moving, shift = split(e.args[0])  # type: ignore[misc]
        if isinstance(e, sp.sin):
            return sp.sin(moving) * sp.cos(shift) + sp.cos(moving) * sp.sin(shift)
        return sp.cos(moving) * sp.cos(shift) - sp.sin(moving) * sp.sin(shift)

    return expr.replace(is_shifted, expand)


@dataclass
class ParameterHoister:
    """Collect parameter-only subexpressions as named constants ``c0, c1, ...``.

    Attributes
    ----------
    parameters : set of sympy.Symbol
        The parameter symbols.
    constants : dict of sympy.Expr to sympy.Symbol
        Each collected subexpression's constant.
    """

    parameters: set[sp.Symbol]
    constants: dict[sp.Expr, sp.Symbol] = field(default_factory=dict)

    def constant(self, expr: sp.Expr) -> sp.Symbol:
        """The constant that stands for ``expr`` (a new ``c<i>`` the first time).

        Parameters
        ----------
        expr : sympy.Expr
            A parameter-only expression.

        Returns
        -------
        sympy.Symbol
            Its constant.
        """
        if expr not in self.constants:
            self.constants[expr] = sp.Symbol(f"c{len(self.constants)}", real=True)
        return self.constants[expr]

    def _constant_only(self, expr: sp.Basic) -> bool:
        return expr.free_symbols <= self.parameters

    def visit(self, expr: sp.Basic) -> sp.Basic:
        """``expr`` with its parameter-only subexpressions replaced by constants.

        Parameters
        ----------
        expr : sympy.Basic
            An expression.

        Returns
        -------
        sympy.Basic
            The rewritten expression.
        """
        if expr.is_Atom:
            return expr
        if isinstance(expr, sp.Expr) and self._constant_only(expr):
            return self.constant(expr)
        if isinstance(expr, (sp.Add, sp.Mul)):
            const = [a for a in expr.args if self._constant_only(a)]
            other = [a for a in expr.args if not self._constant_only(a)]
            if len(const) >= 2 or (len(const) == 1 and not const[0].is_Atom):
                return expr.func(self.constant(expr.func(*const)), *(self.visit(a) for a in other))
        return expr.func(*(self.visit(a) for a in expr.args))

    @property
    def definitions(self) -> list[tuple[sp.Symbol, sp.Expr]]:
        """(constant, expression) in the order collected."""
        return [(sym, expr) for expr, sym in self.constants.items()]


def prepare_expressions(
    exprs: Iterable[sp.Expr], parameters: set[sp.Symbol], *, phase_shifts: bool = True
) -> list[sp.Expr]:
    """Transformations 1 and 2 of the module docstring (2 can be switched off, for the benchmark).

    Parameters
    ----------
    exprs : iterable of sympy.Expr
        The expressions.
    parameters : set of sympy.Symbol
        The parameter symbols.
    phase_shifts : bool, optional
        Apply transformation 2.

    Returns
    -------
    list of sympy.Expr
        The transformed expressions.
    """
    result = []
    for e in exprs:
        e = expand_signed_powers(sp.sympify(e))
        result.append(check_printable(expand_phase_shifts(e, parameters) if phase_shifts else e))
    return result


@dataclass
class CFunction:
    """One generated C function: signature, CSE'd locals and output statements.

    Attributes
    ----------
    signature : str
        The C signature.
    comment : str
        The comment above it.
    locals : list of (sympy.Symbol, sympy.Expr)
        The CSE temporaries.
    outputs : list of (str, sympy.Expr)
        The assignments.
    prologue, epilogue : list of str
        C lines before the locals and after the outputs.
    """

    signature: str
    comment: str
    locals: list[tuple[sp.Symbol, sp.Expr]]
    outputs: list[tuple[str, sp.Expr]]
    prologue: list[str] = field(default_factory=list)
    epilogue: list[str] = field(default_factory=list)

    def render(self, printer: ModelCPrinter) -> str:
        """The C source of the function.

        Parameters
        ----------
        printer : ModelCPrinter
            The printer with the model's symbol table.

        Returns
        -------
        str
            The function's text.
        """
        lines = [f"/* {line} */" if line else "" for line in self.comment.splitlines()]
        lines.append(self.signature)
        lines.append("{")
        lines.extend(self.prologue)
        for sym, expr in self.locals:
            lines.append(f"    const double {sym} = {printer.doprint(expr)};")
        for target, expr in self.outputs:
            lines.append(f"    {target} = {printer.doprint(expr)};")
        lines.extend(self.epilogue)
        lines.append("}")
        return "\n".join(lines)


def cse_function(
    signature: str,
    comment: str,
    targets: Sequence[str],
    exprs: Sequence[sp.Expr],
    prefix: str,
    *,
    prologue: Sequence[str] = (),
    epilogue: Sequence[str] = (),
) -> CFunction:
    """Common-subexpression elimination over ``exprs`` assigned to ``targets``.

    Parameters
    ----------
    signature : str
        The C signature.
    comment : str
        The comment above it.
    targets : sequence of str
        The C lvalues assigned.
    exprs : sequence of sympy.Expr
        Their expressions.
    prefix : str
        Prefix of the CSE temporaries.
    prologue : sequence of str, optional
        C lines before the locals.
    epilogue : sequence of str, optional
        C lines after the outputs.

    Returns
    -------
    CFunction
        The function, ready to render.
    """
    replacements, reduced = sp.cse(list(exprs), symbols=sp.numbered_symbols(prefix, real=True), order="canonical")
    return CFunction(
        signature, comment, list(replacements), list(zip(targets, reduced)), list(prologue), list(epilogue)
    )


def count_operations(function: CFunction) -> int:
    """Operation count of a function body (SymPy's ``count_ops``).

    Parameters
    ----------
    function : CFunction
        The function.

    Returns
    -------
    int
        Operations over its locals and outputs.
    """
    return int(sum(sp.count_ops(e) for _, e in function.locals) + sum(sp.count_ops(e) for _, e in function.outputs))
