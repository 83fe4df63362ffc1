"""The compiled model: parameters, validation, and the right-hand side contract.

:func:`load_model` returns a :class:`Model` for one of the specs in ``generated/``
(the paper's half-car by default), for a variant that the derivation builds on demand
(``unfreeze=True``), or for a user's own spec file. Its contract::

    model = load_model()
    p = model.default_params()        # dict[str, float]
    model.state_names                 # ('x_b', 'theta', ..., 'x_r_dot')
    model.rhs(t, y, p)                # shape (n_state,)
    model.jacobian(t, y, p)           # shape (n_state, n_state), d rhs / d y

Parameters are validated on every use: unknown names, non-finite values, values outside
the physical range (masses > 0, exponents >= 1, damping >= 0, ...) and changes to parameters
frozen into the generated code all raise :class:`ParameterError` naming the parameter and
what is allowed. A mapping may be partial; missing parameters take their defaults.
"""

from __future__ import annotations

import difflib
import hashlib
import importlib.util
import json
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

import generated

from .build import BuiltModule
from .display import summary_html
from .native import build_model_extension, extension_key

LOG = logging.getLogger("analysis.model")


class ParameterError(ValueError):
    """A parameter value or name is not allowed."""


class FrozenParameterError(ParameterError):
    """A parameter fixed at code-generation time was given another value."""


class ModelError(ValueError):
    """A model cannot be loaded (unknown name, a spec file that does not define one)."""


@dataclass(frozen=True)
class ParameterInfo:
    """One parameter of a model, as the manifest describes it.

    Attributes
    ----------
    name : str
        The parameter's name.
    default : float
        Its default value.
    unit : str
        Its unit.
    description : str
        What it is.
    kind : str
        The spec's kind (``mass``, ``stiffness``, ``exponent``, ...), which sets the bounds.
    lower, upper : float or None
        The bounds of the allowed range (None: unbounded).
    lower_inclusive, upper_inclusive : bool
        Whether each bound is allowed.
    allowed : str
        The range in words (for error messages).
    frozen : float or None
        The value built into the generated code, when frozen.
    note : str
        Why it is frozen, or other remarks.
    sweep : tuple of float or None
        The interval the spec declares for sweeping it.
    """

    name: str
    default: float
    unit: str
    description: str
    kind: str
    lower: float | None
    lower_inclusive: bool
    upper: float | None
    upper_inclusive: bool
    allowed: str
    frozen: float | None
    note: str = ""
    sweep: tuple[float, float] | None = None

    @classmethod
    def from_manifest(cls, entry: Mapping[str, Any]) -> ParameterInfo:
        """Build it from one entry of ``manifest.json``'s ``parameters`` list.

        Parameters
        ----------
        entry : mapping
            The manifest entry.

        Returns
        -------
        ParameterInfo
            The parameter's description.
        """
        b = entry["bounds"]
        sweep = entry.get("sweep")
        return cls(
            entry["name"],
            float(entry["default"]),
            entry["unit"],
            entry["description"],
            entry["kind"],
            b["lower"],
            b["lower_inclusive"],
            b["upper"],
            b["upper_inclusive"],
            entry["allowed"],
            entry["frozen"],
            entry.get("note", ""),
            (float(sweep[0]), float(sweep[1])) if sweep else None,
        )

    def admits(self, value: float) -> bool:
        """Whether ``value`` lies in the allowed range.

        Parameters
        ----------
        value : float
            A candidate value.

        Returns
        -------
        bool
            True when it is finite and within the bounds.
        """
        if not math.isfinite(value):
            return False
        if self.lower is not None and (value < self.lower or (value == self.lower and not self.lower_inclusive)):
            return False
        return not (
            self.upper is not None and (value > self.upper or (value == self.upper and not self.upper_inclusive))
        )


class Model:
    """A derived model compiled to C: metadata from the manifest, functions from the extension.

    Parameters
    ----------
    name
        The model's name (``MODEL_NAME`` of its generated C).
    entry
        Its entry of ``generated/manifest.json`` (or of a spec derived at run time).
    sources
        File name -> text of its generated header and source.
    origin
        Where it came from, for messages (``"generated"``, a spec file's path, ...).
    """

    def __init__(self, name: str, entry: Mapping[str, Any], sources: Mapping[str, str], origin: str):
        self.name = name
        self.entry = dict(entry)
        self.sources = dict(sources)
        self.origin = origin
        self.title: str = entry["title"]
        self.reference: str = entry.get("reference", "")
        self.spring_units: str = entry.get("spring_units", "")
        self.state_names: tuple[str, ...] = tuple(entry["state_names"])
        self.state_units: tuple[str, ...] = tuple(entry["state_units"])
        #: what each state component is (the spec's coordinate descriptions; velocities "time derivative of ...")
        self.state_descriptions: tuple[str, ...] = tuple(entry.get("state_descriptions", self.state_names))
        self.n_state = len(self.state_names)
        #: the generalized coordinates (the first half of the state)
        self.coordinates: tuple[str, ...] = tuple(entry.get("coordinates", self.state_names[: self.n_state // 2]))
        #: what the studies plot and tabulate by default (the spec's ``observe``; default all coordinates)
        self.observed: tuple[str, ...] = tuple(entry.get("observed", self.coordinates))
        #: the coordinate a bifurcation diagram shows at the Poincare section by default
        self.section_coordinate: str = entry.get("section_coordinate", self.observed[0])
        #: the parameter the forcing period depends on (``f`` for the half-car), or None
        self.forcing_parameter: str | None = entry.get("forcing_parameter")
        self.parameters: dict[str, ParameterInfo] = {
            p["name"]: ParameterInfo.from_manifest(p) for p in entry["parameters"]
        }
        self.param_names: tuple[str, ...] = tuple(self.parameters)
        self.derived_names: tuple[str, ...] = tuple(entry["derived"])
        #: each element's deformation or relative velocity and its force (:meth:`outputs`)
        self.output_names: tuple[str, ...] = tuple(o["name"] for o in entry.get("outputs", []))
        self.output_units: tuple[str, ...] = tuple(o["unit"] for o in entry.get("outputs", []))
        self.output_descriptions: tuple[str, ...] = tuple(o["description"] for o in entry.get("outputs", []))
        self.n_work = int(entry["n_work"])
        #: SHA-256 of the generated C (header + source) as the manifest records it (see :attr:`code_hash`).
        self.manifest_hash: str = entry["source_sha256"]
        self.spec_hash: str = entry["spec_hash"]

    @cached_property
    def code_hash(self) -> str:
        """SHA-256 of what is compiled: the model's C as loaded, the integrators, the compiler flags.

        It keys the resumable sweeps' parts stores and goes into every table's sidecar, so rows
        computed by different code never meet in one table: an edit to the generated C or to
        ``analysis/engine/csrc/`` changes it. (:attr:`manifest_hash` is the generated C's hash
        that ``generated/manifest.json`` records; :attr:`source_hash`, the C's as loaded.)
        """
        return extension_key(self.name, self.sources)

    @property
    def source_hash(self) -> str:
        """SHA-256 of the model's generated C (header + source) as loaded (the manifest's way)."""
        header, source = (self.sources.get(self.entry.get(k, ""), "") for k in ("header", "source"))
        return hashlib.sha256((header + source).encode()).hexdigest()

    @property
    def stale(self) -> bool:
        """Whether the generated C differs from what the manifest records (edited after derivation)."""
        return self.source_hash != self.manifest_hash

    def __repr__(self) -> str:
        return f"<Model {self.name!r} ({self.origin}), {self.n_state} states, {len(self.param_names)} parameters>"

    def _repr_html_(self) -> str:
        return summary_html(
            f"Model {self.name}: {self.title}",
            [
                ("states", ", ".join(f"{n} [{u}]" for n, u in zip(self.state_names, self.state_units))),
                ("parameters", ", ".join(f"{n} [{i.unit}]" for n, i in self.parameters.items())),
                ("origin", self.origin),
                ("generated code", f"SHA-256 {self.code_hash[:16]}..."),
            ],
        )

    def __reduce__(self) -> tuple[Any, ...]:
        # Worker processes rebuild the extension from the cache; cffi objects do not pickle.
        return (_restore_model, (self.name, self.entry, self.sources, self.origin))

    # -- the compiled extension -------------------------------------------------------
    @cached_property
    def native(self) -> BuiltModule:
        """The compiled extension (built on first use, then loaded from the cache)."""
        built = build_model_extension(self.name, self.sources)
        self._check_sizes(built.lib)
        return built

    def _check_sizes(self, lib: Any) -> None:
        expected = {
            "states": (lib.hc_nstate(), self.n_state),
            "parameters": (lib.hc_nparam(), len(self.param_names)),
            "work array": (lib.hc_nwork(), self.n_work),
            "derived quantities": (lib.hc_nderived(), len(self.derived_names)),
            "switching functions": (lib.hc_nswitch(), len(self.entry.get("switches", []))),
            "outputs": (lib.hc_noutput(), len(self.output_names)),
        }
        wrong = {k: v for k, v in expected.items() if v[0] != v[1]}
        if wrong:
            detail = ", ".join(f"{k}: compiled {c}, manifest {m}" for k, (c, m) in wrong.items())
            raise ModelError(f"model {self.name!r}: the compiled code does not match its manifest ({detail})")

    @property
    def lib(self) -> Any:
        """The extension's C functions (cffi ``lib``)."""
        return self.native.lib

    @property
    def ffi(self) -> Any:
        """The extension's cffi ``FFI`` object."""
        return self.native.ffi

    def ptr(self, array: np.ndarray) -> Any:
        """C ``double *`` into a contiguous float64 array (no copy).

        Parameters
        ----------
        array : numpy.ndarray
            A C-contiguous float64 array (kept alive by the caller during the C call).

        Returns
        -------
        cffi.FFI.CData
            The pointer.
        """
        if array.dtype != np.float64 or not array.flags.c_contiguous:
            raise TypeError(
                f"expected a C-contiguous float64 array, got {array.dtype} (contiguous: {array.flags.c_contiguous})"
            )
        return self.ffi.from_buffer("double[]", array)

    # -- parameters ------------------------------------------------------------------
    def default_params(self) -> dict[str, float]:
        """Every parameter at its default value.

        Returns
        -------
        dict of str to float
            Name -> default, in the model's parameter order.
        """
        return {name: info.default for name, info in self.parameters.items()}

    def params(self, p: Mapping[str, float] | None = None, **overrides: float) -> dict[str, float]:
        """Validated full parameter set: defaults, updated by ``p`` and ``overrides``.

        Parameters
        ----------
        p
            Name -> value for some or all parameters (None: none).
        **overrides
            More values, applied after ``p``.

        Returns
        -------
        dict[str, float]
            Every parameter, in the documented order.

        Raises
        ------
        ParameterError
            For an unknown name, a value that is not a number or lies outside its allowed range.
        FrozenParameterError
            For a parameter frozen into the generated code given another value.
        """
        given: dict[str, Any] = {}
        if p is not None:
            if not isinstance(p, Mapping):
                raise ParameterError(f"parameters must be a mapping of names to numbers, not {type(p).__name__}")
            given.update(p)
        given.update(overrides)
        result = self.default_params()
        for name, value in given.items():
            result[name] = self._checked(name, value)
        return result

    def _checked(self, name: str, value: Any) -> float:
        info = self.parameters.get(name)
        if info is None:
            close = difflib.get_close_matches(str(name), self.param_names, n=3)
            hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else "."
            raise ParameterError(
                f"unknown parameter {name!r} for model {self.name!r}{hint} Known parameters: {', '.join(self.param_names)}"
            )
        if isinstance(value, (bool, np.bool_)):
            raise ParameterError(
                f"parameter {name} = {value!r} is a boolean, not a number ({info.description}, {info.unit})"
            )
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ParameterError(
                f"parameter {name} = {value!r} is not a number ({info.description}, {info.unit})"
            ) from None
        if not info.admits(number):
            raise ParameterError(
                f"parameter {name} = {number!r} is not allowed: {name} ({info.description}, {info.unit}) must be {info.allowed}"
            )
        if info.frozen is not None and number != info.frozen:
            raise FrozenParameterError(
                f"parameter {name} = {number!r} cannot be used: model {self.name!r} has {name} frozen at "
                f"{info.frozen!r} in its generated code (for speed). load_model({self.name!r}, unfreeze=True) "
                "(the command line's --unfreeze) builds a variant in which it can vary"
            )
        return number

    def parameter(self, name: str) -> ParameterInfo:
        """The description of parameter ``name`` (a :class:`ParameterError` naming the known ones if none).

        Parameters
        ----------
        name : str
            A parameter name.

        Returns
        -------
        ParameterInfo
            Its unit, bounds, default and description.
        """
        if name not in self.parameters:
            self._checked(name, 0.0)  # raises with the suggestions
        return self.parameters[name]

    def sweep_range(self, name: str) -> tuple[float, float] | None:
        """The interval the spec declares for sweeping parameter ``name`` (None if it declares none).

        Parameters
        ----------
        name : str
            A parameter name.

        Returns
        -------
        tuple of float or None
            ``(start, stop)``.
        """
        return self.parameter(name).sweep

    def pack(self, p: Mapping[str, float] | None = None) -> np.ndarray:
        """The flat parameter array in the documented order (``param_names``).

        Parameters
        ----------
        p : mapping of str to float, optional
            Overrides of the defaults (validated).

        Returns
        -------
        numpy.ndarray
            float64, shape ``(len(param_names),)``.
        """
        full = self.params(p)
        return np.array([full[name] for name in self.param_names], dtype=np.float64)

    def work(self, p: Mapping[str, float] | None = None) -> np.ndarray:
        """Work array of the C code: parameters plus the constants derived from them.

        Parameters
        ----------
        p : mapping of str to float, optional
            Overrides of the defaults (validated).

        Returns
        -------
        numpy.ndarray
            float64, shape ``(n_work,)``, as the generated ``model_prepare`` fills it.
        """
        packed = self.pack(p)
        w = np.empty(self.n_work, dtype=np.float64)
        self.lib.hc_prepare(self.ptr(packed), self.ptr(w))
        return w

    def derived(self, p: Mapping[str, float] | None = None) -> dict[str, float]:
        """Forcing period and static deflections, recomputed from ``p``.

        Parameters
        ----------
        p : mapping of str to float, optional
            Overrides of the defaults (validated).

        Returns
        -------
        dict of str to float
            By name (``derived_names``), in SI units.
        """
        packed = self.pack(p)
        out = np.empty(len(self.derived_names), dtype=np.float64)
        self.lib.hc_derived(self.ptr(packed), self.ptr(out))
        return dict(zip(self.derived_names, out.tolist()))

    def forcing_period(self, p: Mapping[str, float] | None = None) -> float:
        """The forcing period T [s] (the Poincare sampling interval) at ``p``.

        Parameters
        ----------
        p : mapping of str to float, optional
            Overrides of the defaults (validated).

        Returns
        -------
        float
            T [s].

        Raises
        ------
        ParameterError
            When the spec's ``forcing_period`` is not a positive finite time at ``p``.
        """
        period = self.derived(p)["forcing_period"]
        if not 0.0 < period < math.inf:
            raise ParameterError(
                f"the forcing period T = {period!r} s at these parameters (the spec's forcing_period = "
                f"{self.entry.get('forcing_period', '?')}): it must be a positive, finite time"
            )
        return period

    def periodicity_defect(self, p: Mapping[str, float] | None = None) -> float:
        """How far the right-hand side is from repeating with the forcing period T at ``p``.

        The largest ``|f(t + T, y) - f(t, y)|`` over a few times in the first period and two
        states (rest, and a small displacement of every state), relative to how much ``f``
        varies over those times at the same state: rounding (about 1e-14) for a spec whose
        ``forcing_period`` is a period of its forcing, of order 1 for one that is not
        (``1 / omega`` for a frequency ``omega`` in rad/s), whatever the forcing's amplitude.
        The strobe times kT are a Poincare section only in the first case.

        Parameters
        ----------
        p : mapping of str to float, optional
            Overrides of the defaults.

        Returns
        -------
        float
            The relative defect (0 for a right-hand side that does not depend on t).
        """
        period = self.forcing_period(p)
        times = period * np.array([0.0, 0.137, 0.391, 0.618, 0.853])
        worst = 0.0
        for y in (np.zeros(self.n_state), np.full(self.n_state, 1e-3)):
            now, later = (np.array([self.rhs(float(t), y, p) for t in ts]) for ts in (times, times + period))
            variation = float(np.max(np.ptp(np.vstack([now, later]), axis=0)))  # how much f depends on t at y
            if variation > 0:
                worst = max(worst, float(np.max(np.abs(later - now))) / variation)
        return worst

    # -- coordinates -----------------------------------------------------------------
    def select(self, names: Sequence[str] | None, *, what: str = "coordinate") -> tuple[str, ...]:
        """Validated coordinate names (None or empty: :attr:`observed`).

        Parameters
        ----------
        names : sequence of str or None
            Coordinate names.
        what : str, optional
            What the names are called in the error message (e.g. ``"--coordinate"``).

        Returns
        -------
        tuple of str
            The names, or the observed coordinates.

        Raises
        ------
        ValueError
            Naming the unknown coordinate and the model's coordinates.
        """
        if not names:
            return self.observed
        unknown = [n for n in names if n not in self.coordinates]
        if unknown:
            raise ValueError(
                f"{what} {unknown[0]!r} is not a coordinate of model {self.name!r}; "
                f"its coordinates are {', '.join(self.coordinates)}"
            )
        return tuple(dict.fromkeys(names))

    def unit(self, state_name: str) -> str:
        """The unit of a state component (e.g. ``"m/s"`` for ``x_b_dot``).

        Parameters
        ----------
        state_name : str
            A state name.

        Returns
        -------
        str
            Its unit.
        """
        return self.state_units[self.state_names.index(state_name)]

    # -- the right-hand side -----------------------------------------------------------
    def state(self, y: Any, name: str = "y") -> np.ndarray:
        """``y`` as a contiguous float64 state vector, or a clear error.

        Parameters
        ----------
        y : array_like
            A state, in :attr:`state_names` order.
        name : str, optional
            What to call it in the error message.

        Returns
        -------
        numpy.ndarray
            float64, C-contiguous, shape ``(n_state,)``.

        Raises
        ------
        ValueError
            When the shape is wrong or a component is not finite.
        """
        arr = np.ascontiguousarray(y, dtype=np.float64)
        if arr.shape != (self.n_state,):
            raise ValueError(
                f"{name} must have shape ({self.n_state},) for the states {self.state_names}, got {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite, got {dict(zip(self.state_names, arr.tolist()))}")
        return arr

    def rhs(self, t: float, y: Any, p: Mapping[str, float] | None = None) -> np.ndarray:
        """The right-hand side ``dy/dt = f(t, y; p)``.

        Parameters
        ----------
        t
            Time [s].
        y
            State, in the order of :attr:`state_names`.
        p
            Parameters (None: the defaults).

        Returns
        -------
        numpy.ndarray
            ``f(t, y)``, shape ``(n_state,)``.
        """
        w = self.work(p)
        y = self.state(y)
        out = np.empty(self.n_state, dtype=np.float64)
        self.lib.hc_rhs(float(t), self.ptr(y), self.ptr(w), self.ptr(out))
        return out

    def jacobian(self, t: float, y: Any, p: Mapping[str, float] | None = None) -> np.ndarray:
        """The Jacobian ``d f / d y`` (one-sided at the switching surfaces).

        Parameters
        ----------
        t
            Time [s].
        y
            State, in the order of :attr:`state_names`.
        p
            Parameters (None: the defaults).

        Returns
        -------
        numpy.ndarray
            Shape ``(n_state, n_state)``; entry ``[i, j]`` is ``d f_i / d y_j``.
        """
        w = self.work(p)
        y = self.state(y)
        out = np.empty((self.n_state, self.n_state), dtype=np.float64)
        self.lib.hc_jac(float(t), self.ptr(y), self.ptr(w), self.ptr(out))
        return out

    def outputs(self, t: Any, y: Any, p: Mapping[str, float] | None = None) -> np.ndarray:
        """Every element's deformation or relative velocity and its force (:attr:`output_names`).

        Parameters
        ----------
        t
            A time [s], or an array of ``n`` times.
        y
            The state at that time (shape ``(n_state,)``), or one state per time ``(n, n_state)``.
        p
            Parameters (None: the defaults).

        Returns
        -------
        numpy.ndarray
            Shape ``(len(output_names),)`` for one time, ``(n, len(output_names))`` for ``n``.
        """
        w = self.work(p)
        times = np.ascontiguousarray(np.atleast_1d(np.asarray(t, dtype=np.float64)))
        states = np.ascontiguousarray(np.asarray(y, dtype=np.float64).reshape(-1, self.n_state))
        if states.shape[0] != times.shape[0]:
            raise ValueError(f"t has {times.shape[0]} times but y has {states.shape[0]} states")
        out = np.empty((times.shape[0], len(self.output_names)), dtype=np.float64)
        self.lib.hc_outputs_many(times.shape[0], self.ptr(times), self.ptr(states), self.ptr(w), self.ptr(out))
        return out[0] if np.ndim(t) == 0 else out


# -- loading ---------------------------------------------------------------------------

#: Models unpickled in this process, so that a worker receiving the same model with every
#: batch of a sweep builds (and loads) it once.
_RESTORED: dict[tuple[str, str, tuple[tuple[str, str], ...]], Model] = {}


def _restore_model(name: str, entry: Mapping[str, Any], sources: Mapping[str, str], origin: str) -> Model:
    key = (name, origin, tuple(sorted(sources.items())))
    model = _RESTORED.get(key)
    if model is None:
        model = _RESTORED[key] = Model(name, entry, sources, origin)
    return model


def _generated_manifest() -> dict[str, Any]:
    return json.loads((generated.DIRECTORY / "manifest.json").read_text())  # type: ignore[no-any-return]


_LOADED: dict[tuple[str, bool], Model] = {}


def builtin_models() -> tuple[str, ...]:
    """Names of the models whose C is committed in ``generated/``.

    Returns
    -------
    tuple of str
        The model names, as ``load_model`` accepts them.
    """
    return tuple(_generated_manifest()["models"])


def load_model(name: str | Path = "halfcar", *, unfreeze: bool = False) -> Model:
    """Load a model by name (see :func:`builtin_models`) or from a spec file.

    Parameters
    ----------
    name
        A built-in model (its committed C in ``generated/`` is compiled on first use and
        cached), or the path of a Python file that defines ``spec()`` returning a
        :class:`derivation.spec.ModelSpec` (or a module-level ``SPEC``): the derivation then
        runs in this process.
    unfreeze
        Derive a variant with no frozen parameters (e.g. the half-car with free spring
        exponents); for a spec file, its ``freeze()`` is dropped.

    Returns
    -------
    Model
        The model (cached: a second call returns the same object).
    """
    key = (str(name), unfreeze)
    if key in _LOADED:
        return _LOADED[key]
    path = Path(str(name))
    if path.suffix == ".py":
        spec = _spec_from_file(path)
        if unfreeze and spec.frozen:
            spec.name, spec.frozen = f"{spec.name}_free", {}
        model = model_from_spec(spec, origin=f"{path} (unfrozen)" if unfreeze else str(path))
    else:
        manifest = _generated_manifest()
        if name not in manifest["models"]:
            raise ModelError(
                f"no model {name!r}: built-in models are {', '.join(manifest['models'])}; "
                "or pass the path of a spec file (*.py)"
            )
        if unfreeze:
            model = _unfrozen(str(name))
        else:
            entry = manifest["models"][name]
            sources = {f: (generated.DIRECTORY / f).read_text() for f in (entry["header"], entry["source"])}
            model = Model(str(name), entry, sources, origin="generated")
            if model.stale:
                LOG.warning(
                    f"model {name!r}: generated/{entry['source']} or its header differs from what "
                    "generated/manifest.json records (edited by hand, or the manifest is stale); "
                    "`python -m derivation --check` compares them with the derivation"
                )
    _LOADED[key] = model
    return model


def _unfrozen(name: str) -> Model:
    # The derivation (SymPy, about 1.5 s to import) is loaded only when a model is derived at run time.
    from derivation.models import builtin_spec

    spec = builtin_spec(name)
    if spec.frozen:
        spec.name = f"{spec.name}_free"
        spec.frozen = {}
    return model_from_spec(spec, origin=f"{name} (unfrozen)")


def model_from_spec(spec: Any, origin: str = "spec") -> Model:
    """Run the derivation on a :class:`derivation.spec.ModelSpec` and wrap the result.

    Parameters
    ----------
    spec
        The model specification.
    origin
        Where it came from, for messages.

    Returns
    -------
    Model
        The derived and (on first use) compiled model.
    """
    from derivation.codegen import generate  # SymPy: loaded only when a model is derived at run time

    g = generate(spec)
    return Model(spec.name, g.manifest, g.files, origin=origin)


def _checked_spec(spec: Any, what: str) -> Any:
    """``spec`` if it is a :class:`derivation.spec.ModelSpec`; a :class:`ModelError` saying ``what`` it is otherwise."""
    from derivation.spec import ModelSpec

    if not isinstance(spec, ModelSpec):
        raise ModelError(f"{what} {type(spec).__name__} {spec!r:.60}, not a derivation.spec.ModelSpec")
    return spec


def _spec_from_file(path: Path) -> Any:
    if not path.exists():
        raise FileNotFoundError(f"spec file {path} does not exist")
    module_spec = importlib.util.spec_from_file_location(f"_user_spec_{path.stem}", path)
    if module_spec is None or module_spec.loader is None:
        raise ModelError(f"spec file {path} cannot be imported as a Python module")
    module = importlib.util.module_from_spec(module_spec)
    try:
        module_spec.loader.exec_module(module)
        if hasattr(module, "spec"):
            return _checked_spec(module.spec(), f"spec file {path}: spec() returned")
        if hasattr(module, "SPEC"):
            return _checked_spec(module.SPEC, f"spec file {path}: SPEC is")
    except ModelError:
        raise
    except SyntaxError as exc:
        raise ModelError(f"spec file {path}, line {exc.lineno}: {exc.msg}: fix the file") from exc
    except Exception as exc:  # the user's code: say where, keep the traceback for --debug
        raise ModelError(
            f"spec file {path} raised {type(exc).__name__}: {exc} (fix the file; --debug shows the traceback)"
        ) from exc
    raise ModelError(f"spec file {path} defines neither spec() nor SPEC")
