"""How to integrate: one :class:`Solver` value, taken by every function that integrates.

``simulate``, ``poincare``, ``lyapunov_spectrum``, the continuation and every study take
``solver=Solver(...)`` (default: :data:`DEFAULT`); nothing takes ``rtol=`` or ``method=``
keywords of its own. Defaults: DOP853 with ``rtol = 1e-8``, ``atol = 1e-10`` and the
switching surfaces located (``events=True``), chosen from the convergence ladder
(``halfcar convergence``): there the trajectory error at t = 10 s is about 1e-7, a periodic
Poincare section agrees with a rtol = 1e-13 reference to about 1e-9, and the chaotic
section's distribution and the largest Lyapunov exponent sit at their statistical noise
floor from rtol = 1e-6 on.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

DEFAULT_RTOL = 1e-8
DEFAULT_ATOL = 1e-10
DEFAULT_STEPS_PER_PERIOD = 200
#: Each adaptive method's default ``tangent_tol`` (:class:`Solver`): DOP853's error estimate (5th and 3rd
#: order) lies far above the error of its 8th-order step, Tsit5's (4th order) near its 5th-order one's,
#: so Tsit5 needs the tighter bound for the same accuracy (measured on the half-car at rest: each misses
#: the Liouville identity by 0.4 % and 0.2 % of the mean trace with these).
DEFAULT_TANGENT_TOL = {"dop853": 1e-2, "tsit5": 1e-3, "rk4": 0.0}
#: The integration methods and their codes in the C core (``enum hc_method``).
METHODS = {"dop853": 0, "rk4": 1, "tsit5": 2}
#: The relative tolerances allowed, [low, high): below 1e-15 a double cannot resolve the error.
RTOL_RANGE = (1e-15, 1.0)
#: The adaptive methods (error control, events, singular terms).
ADAPTIVE = ("dop853", "tsit5")


@dataclass(frozen=True)
class Solver:
    """Method and accuracy of an integration.

    Parameters
    ----------
    method
        ``"dop853"`` (Dormand-Prince 8(5,3), adaptive, 7th-order dense output), ``"tsit5"``
        (Tsitouras 5(4), adaptive, 4th-order dense output: six RHS evaluations a step against
        DOP853's twelve, for loose tolerances) or ``"rk4"`` (classical fixed-step
        Runge-Kutta, the paper's method).
    rtol, atol
        The adaptive methods' relative and absolute tolerances on the state components
        (``atol > 0``: a purely relative test cannot be met where a component is zero).
    steps_per_period
        RK4's steps per forcing period.
    max_steps
        Budget of attempted steps (None: 200 000 per forcing period).
    events
        DOP853 and Tsit5: locate the switching surfaces (damper branches, spring zero crossings) and
        end steps on them.
    max_step
        DOP853 and Tsit5: largest step [s] (None: no limit).
    state_bound
        A state component beyond ``+- state_bound`` (in its own unit) is a divergence: the
        integration stops with an :class:`~analysis.engine.integrate.IntegrationError` at once
        (None: no bound). The default, 1e6, is far beyond any motion of a vehicle model.
    max_steps_per_period
        Attempted steps allowed within one forcing period before the run is declared stuck
        (None: no limit). The half-car needs about 130 per period at the default tolerance and
        a few thousand at rtol = 1e-13; a run that needs 20 000 has stopped being the model.
    singular
        DOP853 or Tsit5 with events: near each zero crossing of a power-law spring, integrate
        the solution less the part its ``sgn(D)|D|^n`` drives (the leading term and the next
        order, in closed form; see the simulation page of the docs). The steps that approach and leave a crossing
        get longer, so fewer RHS evaluations reach a tolerance. Off by default: the error
        follows the tolerance less closely (the bench and the convergence ladder measure
        both). It acts on the state only: a run that carries tangent vectors (Lyapunov
        exponents) integrates as without it.
    tangent_tol
        DOP853 and Tsit5 with tangent vectors (Lyapunov exponents): a step whose error
        estimate of a tangent vector exceeds ``tangent_tol`` times that vector's norm is
        rejected (0: the state's test alone; None: the method's default,
        :data:`DEFAULT_TANGENT_TOL`). The state's test sizes every step, unless this one has
        rejected one and still dominates. Where the state rests within ``atol`` of an
        equilibrium its own test lets a step grow to the segment's length, far beyond what
        the variational equations can be integrated on: a damped oscillator at rest got
        exponents of +0.08 and +0.04 1/s instead of -c/2m = -1. Elsewhere the state's steps
        carry the tangent vectors nearly everywhere (the tests measure how often this test
        rejects a step of the paper's sweeps).
    """

    method: str = "dop853"
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD
    max_steps: int | None = None
    events: bool = True
    max_step: float | None = None
    state_bound: float | None = 1e6
    max_steps_per_period: int | None = 20_000
    singular: bool = False
    tangent_tol: float | None = None

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method={self.method!r}: use one of {', '.join(METHODS)}")
        low, high = RTOL_RANGE
        if not (np.isfinite(self.rtol) and low <= self.rtol < high):
            raise ValueError(f"rtol={self.rtol!r}: must be in [{low:g}, {high:g})")
        if not (np.isfinite(self.atol) and self.atol > 0.0):
            raise ValueError(
                f"atol={self.atol!r}: must be finite and > 0 (a purely relative test cannot be met where a state "
                "component is zero: at rest, and wherever an oscillating one crosses zero)"
            )
        if int(self.steps_per_period) != self.steps_per_period or self.steps_per_period < 1:
            raise ValueError(f"steps_per_period={self.steps_per_period!r}: must be a positive integer")
        if self.max_steps is not None and self.max_steps < 1:
            raise ValueError(f"max_steps={self.max_steps!r}: must be a positive integer or None")
        if self.max_step is not None and not (np.isfinite(self.max_step) and self.max_step > 0):
            raise ValueError(f"max_step={self.max_step!r}: must be finite and > 0, or None")
        if self.state_bound is not None and not (np.isfinite(self.state_bound) and self.state_bound > 0):
            raise ValueError(f"state_bound={self.state_bound!r}: must be finite and > 0, or None")
        if self.max_steps_per_period is not None and (
            int(self.max_steps_per_period) != self.max_steps_per_period or self.max_steps_per_period < 1
        ):
            raise ValueError(f"max_steps_per_period={self.max_steps_per_period!r}: must be a positive integer or None")
        if self.tangent_tol is not None and not (np.isfinite(self.tangent_tol) and 0.0 <= self.tangent_tol < 1.0):
            raise ValueError(
                f"tangent_tol={self.tangent_tol!r}: must be in [0, 1) (0: the state's test alone), or None"
            )
        if self.tangent_tol is not None and self.method == "rk4":
            raise ValueError(f"tangent_tol={self.tangent_tol!r}: rk4 takes fixed steps and rejects none; leave it None")
        if self.singular not in (True, False):
            raise ValueError(f"singular={self.singular!r}: must be True or False")
        if self.singular and not (self.method in ADAPTIVE and self.events):
            raise ValueError(
                "singular=True needs method='dop853' or 'tsit5' with events=True (it acts at located crossings)"
            )

    @property
    def tangent_test(self) -> float:
        """The tangent vectors' bound in effect: ``tangent_tol``, or the method's default when it is None."""
        return DEFAULT_TANGENT_TOL[self.method] if self.tangent_tol is None else float(self.tangent_tol)

    def as_dict(self) -> dict[str, Any]:
        """The settings as a plain dict (for sidecars and protocols); ``Solver(**d)`` restores it.

        Returns
        -------
        dict
            Setting name -> value.
        """
        return dataclasses.asdict(self)

    def replace(self, **changes: Any) -> Solver:
        """A copy with some settings changed.

        Parameters
        ----------
        **changes
            Settings by name (``rtol=1e-10``, ...).

        Returns
        -------
        Solver
            The new settings (validated).
        """
        return dataclasses.replace(self, **changes)

    @classmethod
    def of(cls, value: Solver | Mapping[str, Any] | None) -> Solver:
        """``value`` as a Solver: a Solver, a dict of its settings, or None for the default.

        Parameters
        ----------
        value : Solver, mapping or None
            The settings in any of the accepted forms.

        Returns
        -------
        Solver
            The settings.

        Raises
        ------
        TypeError
            For any other type.
        """
        if value is None:
            return DEFAULT
        if isinstance(value, Solver):
            return value
        if isinstance(value, Mapping):
            return cls(**value)
        raise TypeError(f"solver must be a Solver, a mapping of its settings or None, not {type(value).__name__}")


#: The default solver: DOP853, rtol 1e-8, atol 1e-10, events located.
DEFAULT = Solver()
