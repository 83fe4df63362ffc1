"""Assemble one model's extension module: generated model + simulation core.

The translation unit is ``#include "hc_trig.h"``, ``#include "<model>.c"`` and
``#include "integrate.c"``: the core's stage loops call the model's static
functions directly, so the compiler inlines them, and the model's ``sin`` and
``cos`` (the macros ``HC_SIN``, ``HC_COS`` of the generated header) are the
core's inline kernels of ``hc_trig.h`` rather than the C library's calls. The cffi declarations are
``csrc/integrate.h`` itself (minus its preprocessor lines), so the Python side
can never disagree with the C side about a signature: cffi's API mode checks
them at compile time.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from .build import COMPILE_ARGS, BuiltModule, build, module_key

CSRC = Path(__file__).resolve().parent / "csrc"
CORE_FILES = ("integrate.h", "integrate.c", "hc_trig.h", "dop853_tableau.h", "tsit5_tableau.h")


@cache
def core_sources() -> dict[str, str]:
    """The simulation core's C files, by name."""
    return {name: (CSRC / name).read_text() for name in CORE_FILES}


@cache
def cdef() -> str:
    """The cffi declarations: ``integrate.h`` without its preprocessor lines."""
    lines = (CSRC / "integrate.h").read_text().splitlines()
    return "\n".join(line for line in lines if not line.lstrip().startswith("#"))


def main_source(name: str) -> str:
    """The translation unit of model ``name``'s extension: the core's trigonometry, the model, the core.

    ``HC_WATCH_SIGNALS`` compiles in the core's signal watch (``hc_run.stop_on_signal``), which
    an exported FMU leaves out.

    Parameters
    ----------
    name : str
        The model's name (its C file is ``<name>.c``).

    Returns
    -------
    str
        The ``#include`` lines, in order.
    """
    return f'#define HC_WATCH_SIGNALS 1\n#include "hc_trig.h"\n#include "{name}.c"\n#include "integrate.c"\n'


def extension_inputs(name: str, model_sources: dict[str, str]) -> tuple[dict[str, str], str, str]:
    """What the extension of model ``name`` is compiled from: files, main source, declarations.

    Parameters
    ----------
    name : str
        The model's name (its C file is ``<name>.c``).
    model_sources : dict of str to str
        The generated C and header files by file name.

    Returns
    -------
    files : dict of str to str
        The model's files and the core's, by name.
    main : str
        The translation unit cffi compiles.
    cdef : str
        The cffi declarations.
    """
    files = {**model_sources, **core_sources()}
    main = main_source(name)
    return files, main, cdef()


def extension_key(name: str, model_sources: dict[str, str]) -> str:
    """The build key of model ``name``'s extension: a SHA-256 of exactly what is compiled.

    It covers the generated C, the integrators of ``csrc/``, the declarations, the compiler
    and its flags (:func:`analysis.engine.build.module_key`), so it changes whenever the
    compiled code does; it is the model's :attr:`~analysis.engine.model.Model.code_hash`.

    Parameters
    ----------
    name : str
        The model's name.
    model_sources : dict of str to str
        The generated C and header files by file name.

    Returns
    -------
    str
        64 hex digits.
    """
    return module_key(*extension_inputs(name, model_sources), COMPILE_ARGS)


def build_model_extension(name: str, model_sources: dict[str, str]) -> BuiltModule:
    """Compile (or load from the cache) the extension for the model ``name``.

    Parameters
    ----------
    name : str
        The model's name (its C file is ``<name>.c``).
    model_sources : dict of str to str
        The generated C and header files by file name.

    Returns
    -------
    BuiltModule
        The extension with the model and the integrators of ``csrc/``.
    """
    return build(f"hc_{name}", *extension_inputs(name, model_sources), flags=COMPILE_ARGS)
