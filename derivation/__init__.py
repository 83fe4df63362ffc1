"""Symbolic derivation of the half-car's equations of motion, and code generation.

Data flow: a :class:`~derivation.spec.ModelSpec` (Lagrangian + generalized
forces) -> :func:`~derivation.lagrange.derive` (Euler-Lagrange) ->
:mod:`derivation.paper` (proof against the printed eqs. (7)-(10)) and
:mod:`derivation.statics` (static equilibrium) -> :mod:`derivation.codegen`
(C99) -> ``generated/`` (written by ``python -m derivation``).
"""

__version__ = "0.1.0"
