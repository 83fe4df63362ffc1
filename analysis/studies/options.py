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


def positive_float(text: str) -> float:
    """A finite number > 0 (``--duration``, ``--dt``, timeouts).

    Parameters
    ----------
    text : str
        The option's value as given.

    Returns
    -------
    float
        The value.
    """
    value = _number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text} is not allowed: give a positive number")
    return value


def non_negative_float(text: str) -> float:
    """A finite number >= 0 (``--floor-frequency``: 0 turns it off).

    Parameters
    ----------
    text : str
        The option's value as given.

    Returns
    -------
    float
        The value.
    """
    value = _number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text} is not allowed: give a number >= 0")
    return value


def fraction_below_one(text: str) -> float:
    """A number in ``[0, 1)`` (``--tangent-tol``: 0 turns it off).

    Parameters
    ----------
    text : str
        The option's value as given.

    Returns
    -------
    float
        The value.
    """
    value = _number(text)
    if not 0.0 <= value < 1.0:
        raise argparse.ArgumentTypeError(f"{text} is not allowed: give a number in [0, 1), or 0 for none")
    return value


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

    def parse(text: str) -> float:
        value = _number(text)
        if not 0.0 <= value <= upper:
            raise argparse.ArgumentTypeError(f"{text} is not allowed: give a distance in (0, {upper:g}], or 0 for none")
        return value

    return parse


def relative_tolerance(text: str) -> float:
    """A number in ``[1e-15, 1)`` (``--rtol``).

    Parameters
    ----------
    text : str
        The option's value as given.

    Returns
    -------
    float
        The value.
    """
    value = _number(text)
    low, high = RTOL_RANGE  # the Solver's own bounds
    if not low <= value < high:
        raise argparse.ArgumentTypeError(f"{text} is not allowed: give a relative tolerance in [{low:g}, {high:g})")
    return value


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
        type=non_negative_float,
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
