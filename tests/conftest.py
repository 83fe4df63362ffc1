"""Shared fixtures: derived equations (once per session) and compiled models."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from analysis import load_model
from derivation.functions import to_elementary
from derivation.lagrange import derive
from derivation.models import builtin_spec
from derivation.spec import t
from derivation.statics import static_deflections

MODELS = ("halfcar", "halfcar_si", "quarter_car", "duffing")


@pytest.fixture(scope="session")
def eoms():
    return {name: derive(builtin_spec(name)) for name in MODELS}


@pytest.fixture(scope="session")
def halfcar():
    return load_model("halfcar")


@pytest.fixture(scope="session")
def models():
    return {name: load_model(name) for name in MODELS}


class SymbolicReference:
    """The derived right-hand side as NumPy functions of (t, y, p), independent of the C path."""

    def __init__(self, eom):
        spec = eom.spec
        self.spec = spec
        deflections = static_deflections(spec)
        args = [t, *eom.state, *spec.parameter_symbols]
        rhs = [to_elementary(sp.sympify(r).subs(deflections)) for r in eom.rhs]
        jac = sp.Matrix([sp.sympify(r).subs(deflections) for r in eom.rhs]).jacobian(eom.state)
        self._rhs = sp.lambdify(args, rhs, modules="numpy")
        self._jac = sp.lambdify(args, to_elementary(jac), modules="numpy")
        # Each additive term of each force, to measure "the largest term".
        n = len(eom.q)
        self._terms = [
            [
                sp.lambdify(args, to_elementary(term.subs(deflections)) / eom.mass_matrix[i, i], modules="numpy")
                for term in sp.Add.make_args(sp.expand(eom.forces[i]))
            ]
            for i in range(n)
        ]
        self.n = n

    def _args(self, time, y, p):
        return [time, *y, *(p[q.name] for q in self.spec.parameters)]

    def rhs(self, time, y, p):
        return np.array(self._rhs(*self._args(time, y, p)), dtype=float)

    def jacobian(self, time, y, p):
        return np.array(self._jac(*self._args(time, y, p)), dtype=float)

    def term_scale(self, time, y, p):
        """Per component: the largest |term| (velocities: |y'| itself)."""
        args = self._args(time, y, p)
        acc = [max(abs(float(f(*args))) for f in terms) for terms in self._terms]
        return np.array([max(abs(v), 1e-300) for v in y[self.n :]] + acc)


@pytest.fixture(scope="session")
def references(eoms):
    return {name: SymbolicReference(eom) for name, eom in eoms.items()}
