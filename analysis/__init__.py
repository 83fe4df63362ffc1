"""Numerical analysis of the derived models: compiled RHS, integrators, studies.

Data flow: ``generated/`` (C from the derivation) -> :mod:`analysis.build`
(cffi, cached) -> :class:`analysis.model.Model` -> integrators and Lyapunov
exponents -> sweeps -> tidy tables -> figures.
"""

from .model import FrozenParameterError, Model, ParameterError, builtin_models, load_model

__version__ = "0.1.0"

__all__ = ["FrozenParameterError", "Model", "ParameterError", "builtin_models", "load_model"]
