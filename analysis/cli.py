"""Command line: ``halfcar <study> [--set NAME=VALUE ...] [--out DIR]`` (also ``python -m analysis``)."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import pandas as pd

from .model import builtin_models, load_model


def parse_assignments(items: Sequence[str]) -> dict[str, float]:
    """``["f=3.0", "c_r2u=800"]`` -> ``{"f": 3.0, "c_r2u": 800.0}``, or a clear error."""
    result: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise SystemExit(f"--set expects NAME=VALUE, got {item!r}")
        try:
            result[name.strip()] = float(value)
        except ValueError:
            raise SystemExit(f"--set {name}: {value!r} is not a number") from None
    return result


def cmd_build(args: argparse.Namespace) -> int:
    """Compile the built-in models (or load them from the cache) and say how long it took."""
    names = args.models or builtin_models()
    for name in names:
        start = time.perf_counter()
        model = load_model(name)
        native = model.native
        what = "compiled" if native.compiled else "loaded from cache"
        print(f"{name:<14s} {what:<18s} {time.perf_counter() - start:6.2f} s  {native.path}")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    """Parameters, states and derived quantities of a model."""
    model = load_model(args.model)
    p = model.params(parse_assignments(args.set))
    print(f"{model.name}: {model.title}")
    print(f"  generated-code sha256 {model.code_hash}")
    print("  states: " + ", ".join(f"{n} [{u}]" for n, u in zip(model.state_names, model.state_units)))
    print("  parameters:")
    for name, info in model.parameters.items():
        frozen = "  (frozen)" if info.frozen is not None else ""
        print(f"    {name:<8s} = {p[name]:<12.6g} {info.unit:<8s} {info.description}{frozen}")
    print("  derived:")
    for name, value in model.derived(p).items():
        print(f"    {name:<16s} = {value:.6g}")
    return 0


def cmd_convergence(args: argparse.Namespace) -> int:
    """Poincare section and largest exponent at successively tighter tolerances (and RK4 step counts)."""
    from .convergence import convergence_study, protocol
    from .tables import write_table

    model = load_model(args.model)
    params = model.params(parse_assignments(args.set))
    frame = convergence_study(model, params)
    path = write_table(frame, Path(args.out) / "convergence.csv", model=model, params=params, protocol=protocol())
    with pd.option_context("display.width", 200, "display.max_columns", 20, "display.float_format", "{:.3g}".format):
        print(frame.to_string(index=False))
    print(f"wrote {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="halfcar", description="Zhu & Ishitobi (2004) half-car: studies and tools")
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name: str, fn: Callable[[argparse.Namespace], int], help_text: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(func=fn)
        return p

    b = add("build", cmd_build, "compile the built-in models and report the time")
    b.add_argument("models", nargs="*", help="model names (default: all built-in)")
    i = add("info", cmd_info, "show a model's states, parameters and derived quantities")
    i.add_argument("--model", default="halfcar")
    i.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override a parameter")
    c = add(
        "convergence", cmd_convergence, "the Poincare section and Lyapunov exponent at tighter and tighter tolerances"
    )
    add_common(c, "results/convergence")
    return parser


def add_common(p: argparse.ArgumentParser, default_out: str) -> None:
    p.add_argument("--model", default="halfcar", help="built-in model name or spec file (default: halfcar)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override a parameter (repeatable)")
    p.add_argument("--out", default=default_out, help=f"output directory (default: {default_out})")


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, KeyError, FileNotFoundError) as exc:
        print(f"halfcar {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
