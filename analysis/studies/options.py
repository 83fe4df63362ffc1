"""Types of command-line options: a bad value is an argparse error that names the option and what it allows."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from ..engine.solver import METHODS, RTOL_RANGE, Solver


def positive_int(text: str) -> int:
    """An integer >= 1 (``--periods``, ``--points``, ``--num``, ``--workers``).

    Parameters
    ----------
    text : str
        The option's value as given.

    Returns
    -------
    int
        The value.
    """
    value = _integer(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not allowed: give a positive integer")
    return value


def out_path(text: str) -> str:
    """A path that is not empty (``--out``; an empty one would write into the current directory).

    Parameters
    ----------
    text : str
        The option's value as given.

    Returns
    -------
    str
        The value.
    """
    if not text.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: give a path")
    return text


def count(text: str) -> int:
    """An integer >= 0 (``--discard``).

    Parameters
    ----------
    text : str
        The option's value as given.

    Returns
    -------
    int
        The value.
    """
    value = _integer(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} is not allowed: give an integer >= 0")
    return value


def _number_type(name: str, allowed: Callable[[float], bool], remedy: str, summary: str) -> Callable[[str], float]:
    """An argparse type for a finite number that ``allowed`` accepts; else "<text> is not allowed: <remedy>".

    Parameters
    ----------
    name : str
        The type's name (as argparse and the API docs show it).
    allowed : callable
        Whether a finite value is allowed.
    remedy : str
        What to give instead, in the error.
    summary : str
        The first line of the type's docstring: what it allows and which options take it.

    Returns
    -------
    callable
        The argparse type: the option's text to its value.
    """

    def parse(text: str) -> float:
        value = _number(text)
        if not allowed(value):
            raise argparse.ArgumentTypeError(f"{text} is not allowed: {remedy}")
        return value

    parse.__name__ = parse.__qualname__ = name
    parse.__doc__ = f"""{summary}

    Parameters
    ----------
    text : str
        The option's value as given.

    Returns
    -------
    float
        The value.
    """
    return parse


positive_float = _number_type(
    "positive_float",
    lambda v: v > 0,
    "give a positive number",
    "A finite number > 0 (``--duration``, ``--dt``, ``--atol``, timeouts).",
)
non_negative_float = _number_type(
    "non_negative_float",
    lambda v: v >= 0,
    "give a number >= 0",
    "A finite number >= 0 (``--floor-frequency``: 0 turns it off).",
)
fraction_below_one = _number_type(
    "fraction_below_one",
    lambda v: 0.0 <= v < 1.0,
    "give a number in [0, 1), or 0 for none",
    "A number in ``[0, 1)`` (``--tangent-tol``: 0 turns it off).",
)
relative_tolerance = _number_type(
    "relative_tolerance",
    lambda v: RTOL_RANGE[0] <= v < RTOL_RANGE[1],  # the Solver's own bounds
    f"give a relative tolerance in [{RTOL_RANGE[0]:g}, {RTOL_RANGE[1]:g})",
    f"A number in ``[{RTOL_RANGE[0]:g}, {RTOL_RANGE[1]:g})`` (``--rtol``).",
)


def distance_or_zero(upper: float) -> Callable[[str], float]:
    """A number in ``[0, upper]`` (``--settle``: 0 turns it off).

    Parameters
    ----------
    upper : float
        The largest value allowed.

    Returns
    -------
    callable
        The argparse type.
    """
    return _number_type(
        "distance_or_zero",
        lambda v: 0.0 <= v <= upper,
        f"give a distance in (0, {upper:g}], or 0 for none",
        f"A number in ``[0, {upper:g}]``, 0 for none.",
    )


def solver_arguments(p: argparse.ArgumentParser, default: Solver) -> None:
    """``--method``, ``--rtol``, ``--atol``, ``--steps-per-period``: how the study integrates.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The study's parser.
    default : Solver
        The study's own solver, whose settings are the defaults (its other settings are kept).
    """
    p.add_argument(
        "--method",
        choices=sorted(METHODS),
        default=default.method,
        help=f"integration method (default {default.method}; tsit5: Tsitouras 5(4); rk4: fixed steps)",
    )
    p.add_argument(
        "--rtol",
        type=relative_tolerance,
        default=default.rtol,
        help=f"relative tolerance of dop853 and tsit5 (default {default.rtol:g})",
    )
    p.add_argument(
        "--atol",
        type=positive_float,
        default=default.atol,
        help=f"absolute tolerance of dop853 and tsit5 (default {default.atol:g})",
    )
    p.add_argument(
        "--steps-per-period",
        type=positive_int,
        default=default.steps_per_period,
        help=f"rk4's steps per forcing period; dop853 and tsit5 choose their own (default {default.steps_per_period})",
    )


def solver_of(args: argparse.Namespace, default: Solver) -> Solver:
    """The solver that :func:`solver_arguments`' options ask for.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options.
    default : Solver
        The study's own solver (the one :func:`solver_arguments` was given).

    Returns
    -------
    Solver
        ``default`` with the method and tolerances of the options.

    Raises
    ------
    ValueError
        An option given that the chosen method does not use (``--rtol`` or ``--atol`` with
        ``rk4``, ``--steps-per-period`` with an adaptive method), before anything is integrated.
    """
    if args.method == "rk4":
        unused = [f"--{name}" for name in ("rtol", "atol") if getattr(args, name) != getattr(default, name)]
        remedy = "rk4 takes fixed steps: give --steps-per-period"
    else:
        unused = ["--steps-per-period"] if args.steps_per_period != default.steps_per_period else []
        remedy = f"{args.method} chooses its own steps: give --rtol and --atol"
    if unused:
        verb = "does" if len(unused) == 1 else "do"
        raise ValueError(f"{' and '.join(unused)} {verb} not apply to --method {args.method}: {remedy}")
    return default.replace(method=args.method, rtol=args.rtol, atol=args.atol, steps_per_period=args.steps_per_period)


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text} is not allowed: give a finite number")
    return value
