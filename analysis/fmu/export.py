"""Write an FMI 2.0 FMU (Model Exchange and Co-Simulation in one archive) of any model.

The archive::

    modelDescription.xml
    sources/fmi2_wrapper.c        the FMI 2.0 functions (analysis/fmu/csrc), the one file to compile
    sources/fmi2.h                the FMI 2.0 declarations it implements
    sources/fmu_model.h           this model's tables (start values, ranges, names, GUID),
                                  written here; includes the generated model source
    sources/<model>.c, <model>.h  the generated model (Model.sources)
    sources/integrate.c, integrate.h, dop853_tableau.h, tsit5_tableau.h, hc_trig.h
                                  the engine's simulation core (fmi2DoStep calls hc_integrate)
                                  and its sin and cos (the model's HC_SIN, HC_COS)
    binaries/<platform>/<modelIdentifier>.<so|dylib>

The binary is compiled from the staged ``sources/`` themselves (so the sources are known to
build) with the engine's compiler (:func:`analysis.engine.build.check_compiler`) and the
engine's flags without ``-march=native``: an FMU is meant to run on other machines of its
platform.
"""

from __future__ import annotations

import hashlib
import json
import platform
import re
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from ..engine.build import BASE_COMPILE_ARGS, BuildError, check_compiler
from ..engine.model import Model
from ..engine.native import core_sources
from .description import Layout, model_description, start_values

CSRC = Path(__file__).resolve().parent / "csrc"
WRAPPER_FILES = ("fmi2_wrapper.c", "fmi2.h")
#: Compiler flags of the FMU's shared library (the engine's, portable, exporting only the fmi2 functions).
FMU_COMPILE_ARGS = (*BASE_COMPILE_ARGS, "-shared", "-fvisibility=hidden")
#: Whether the switching functions are event indicators by default (see docs/fmu.md for the measurements).
DEFAULT_EVENT_INDICATORS = False


def fmi2_platform() -> tuple[str, str]:
    """FMI 2.0's name of this platform's binaries folder and the shared-library suffix.

    Returns
    -------
    tuple
        ``("linux64", ".so")`` on 64-bit x86 Linux, ``("darwin64", ".dylib")`` on 64-bit macOS.

    Raises
    ------
    RuntimeError
        On other platforms (FMI 2.0 names win32/win64/linux32/linux64/darwin32/darwin64 only).
    """
    machine = platform.machine().lower()
    is_64 = sys.maxsize > 2**32
    if sys.platform.startswith("linux") and machine in ("x86_64", "amd64") and is_64:
        return "linux64", ".so"
    if sys.platform == "darwin" and is_64:
        return "darwin64", ".dylib"
    raise RuntimeError(
        f"FMU export builds binaries for 64-bit x86 Linux (linux64) and macOS (darwin64) only, "
        f"not {sys.platform} {machine}: FMI 2.0 names no other platform"
    )


def model_identifier(model: Model) -> str:
    """The FMU's ``modelIdentifier``: the model's name as a C identifier.

    Parameters
    ----------
    model
        The model.

    Returns
    -------
    str
        Its name with every character outside ``[A-Za-z0-9_]`` as ``_``, prefixed ``m_``
        when it would not start with a letter or ``_``; the shared library's file name.
    """
    identifier = re.sub(r"\W", "_", model.name, flags=re.ASCII)
    return identifier if re.match(r"[A-Za-z_]", identifier) else f"m_{identifier}"


def _c_string(text: str) -> str:
    return json.dumps(text, ensure_ascii=False)


def _c_array(kind: str, name: str, items: list[str]) -> str:
    values = items or ["0"]  # C has no empty arrays; the wrapper never reads this element
    return f"static const {kind} {name}[{len(values)}] = {{{', '.join(values)}}};\n"


def _c_number(value: float | None, missing: str) -> str:
    return missing if value is None else repr(float(value))


def config_header(model: Model, *, guid: str, event_indicators: bool) -> str:
    """The text of ``fmu_model.h``: the model's source, value-reference layout and tables.

    Parameters
    ----------
    model
        The model.
    guid
        The FMU's GUID (the wrapper checks it in ``fmi2Instantiate``).
    event_indicators
        Whether ``fmi2GetEventIndicators`` returns the switching functions.

    Returns
    -------
    str
        C source.
    """
    layout = Layout.of(model)
    infos = [model.parameters[name] for name in model.param_names]
    starts = start_values(model)
    n_events = len(model.entry.get("switches", [])) if event_indicators else 0
    lines = [
        f"/* fmu_model.h: the tables of the FMU of model {model.name!r}, written by `halfcar export-fmu`. */\n",
        "#ifndef FMU_MODEL_H\n#define FMU_MODEL_H\n",
        '#include "hc_trig.h"\n',  # the engine's sin and cos: the FMU computes what the engine computes
        f'#include "{model.entry["source"]}"\n',
        f"#define FMU_MODEL_IDENTIFIER {_c_string(model_identifier(model))}\n",
        f"#define FMU_GUID {_c_string(guid)}\n",
        f"#define FMU_NPARAM {layout.n_param}\n#define FMU_NSTATE {layout.n_state}\n",
        f"#define FMU_NOUTPUT {layout.n_output}\n#define FMU_NEVENT {n_events}\n",
        f"#define FMU_VR_PARAMS {layout.params}u\n#define FMU_VR_STATES {layout.states}u\n",
        f"#define FMU_VR_DERIVS {layout.derivatives}u\n#define FMU_VR_OUTPUTS {layout.outputs}u\n",
        f"#define FMU_VR_TIME {layout.time}u\n",
        _c_array("double", "FMU_START", [repr(starts[i.name]) for i in infos]),
        _c_array("double", "FMU_LOWER", [_c_number(i.lower, "-INFINITY") for i in infos]),
        _c_array("double", "FMU_UPPER", [_c_number(i.upper, "INFINITY") for i in infos]),
        _c_array("unsigned char", "FMU_LOWER_INCLUSIVE", [str(int(i.lower_inclusive)) for i in infos]),
        _c_array("unsigned char", "FMU_UPPER_INCLUSIVE", [str(int(i.upper_inclusive)) for i in infos]),
        _c_array("unsigned char", "FMU_FROZEN", [str(int(i.frozen is not None)) for i in infos]),
        _c_array("char *const", "FMU_PARAM_NAMES", [_c_string(i.name) for i in infos]),
        _c_array("char *const", "FMU_PARAM_UNITS", [_c_string(i.unit) for i in infos]),
        _c_array("char *const", "FMU_ALLOWED", [_c_string(i.allowed) for i in infos]),
        _c_array("char *const", "FMU_STATE_NAMES", [_c_string(n) for n in model.state_names]),
        "#endif\n",
    ]
    return "".join(lines)


def fmu_sources(model: Model) -> dict[str, str]:
    """The C files of ``sources/`` other than ``fmu_model.h``, by name.

    Parameters
    ----------
    model
        The model.

    Returns
    -------
    dict
        File name -> text: the FMI wrapper (:data:`WRAPPER_FILES` from ``csrc/``), the
        model's generated sources and the engine's simulation core.
    """
    wrapper = {name: (CSRC / name).read_text() for name in WRAPPER_FILES}
    return {**wrapper, **model.sources, **core_sources()}


def fmu_guid(model: Model, sources: dict[str, str], *, event_indicators: bool) -> str:
    """A GUID that changes whenever the FMU's content would (sources, start values, options).

    Parameters
    ----------
    model
        The model (its start values and manifest entry are hashed).
    sources
        The FMU's C sources by name (:func:`fmu_sources`).
    event_indicators
        Whether the FMU declares event indicators.

    Returns
    -------
    str
        ``{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}``: the first 32 hex digits of a SHA-256 of
        all of them, in GUID form.
    """
    payload = {
        "sources": sorted(sources.items()),
        "start": start_values(model),
        "entry": model.entry,
        "event_indicators": event_indicators,
    }
    digest = hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()
    return "{" + f"{digest[:8]}-{digest[8:12]}-{digest[12:16]}-{digest[16:20]}-{digest[20:32]}" + "}"


def compile_binary(sources: Path, target: Path) -> None:
    """Compile ``sources/fmi2_wrapper.c`` into the shared library ``target``.

    With :data:`FMU_COMPILE_ARGS` (portable, only the fmi2 functions exported).

    Parameters
    ----------
    sources
        The staged ``sources/`` folder (its files are included from there).
    target
        The shared library to write (its folder is created).

    Raises
    ------
    analysis.engine.build.CompilerNotFoundError
        When there is no C compiler (saying what to install).
    analysis.engine.build.BuildError
        With the compiler's output when the build fails.
    """
    cc = check_compiler()
    target.parent.mkdir(parents=True, exist_ok=True)
    command = [cc, *FMU_COMPILE_ARGS, "-I", str(sources), str(sources / "fmi2_wrapper.c"), "-o", str(target), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise BuildError(f"compiling the FMU failed ({' '.join(command)}):\n{(done.stdout + done.stderr)[-4000:]}")


def _zip_directory(directory: Path, out: Path) -> None:
    """Zip ``directory``'s files into ``out`` in a fixed order and with fixed timestamps."""
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(out.name + ".partial")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
        for path in sorted(p for p in directory.rglob("*") if p.is_file()):
            info = zipfile.ZipInfo(path.relative_to(directory).as_posix(), date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            archive.writestr(info, path.read_bytes())
    partial.replace(out)


def export_fmu(model: Model, out: str | Path, *, event_indicators: bool = DEFAULT_EVENT_INDICATORS) -> Path:
    """Write the FMI 2.0 FMU of ``model`` (Model Exchange and Co-Simulation) to ``out``.

    Parameters
    ----------
    model
        Any model (:func:`analysis.engine.model.load_model`).
    out
        The ``.fmu`` file to write (its folder is created).
    event_indicators
        Declare the switching functions (damper branches, spring zero crossings;
        ``model_switches``) as event indicators, so that a Model Exchange solver stops at
        each crossing. The vector field is continuous there, so no solver needs them.

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    ValueError
        When ``out`` does not end in ``.fmu``.
    analysis.engine.build.CompilerNotFoundError, analysis.engine.build.BuildError
        When the binary cannot be compiled.
    """
    out = Path(out)
    if out.suffix != ".fmu":
        raise ValueError(f"out={str(out)!r}: an FMU's file name ends in .fmu")
    folder, suffix = fmi2_platform()
    identifier = model_identifier(model)
    sources = fmu_sources(model)
    guid = fmu_guid(model, sources, event_indicators=event_indicators)
    with tempfile.TemporaryDirectory(prefix=f"fmu_{identifier}_") as tmp:
        stage = Path(tmp) / "fmu"
        source_dir = stage / "sources"
        source_dir.mkdir(parents=True)
        for name, text in sources.items():
            (source_dir / name).write_text(text)
        (source_dir / "fmu_model.h").write_text(config_header(model, guid=guid, event_indicators=event_indicators))
        description = model_description(
            model,
            model_identifier=identifier,
            guid=guid,
            event_indicators=event_indicators,
            source_files=["fmi2_wrapper.c"],
        )
        (stage / "modelDescription.xml").write_text(description, encoding="utf-8")
        compile_binary(source_dir, stage / "binaries" / folder / f"{identifier}{suffix}")
        _zip_directory(stage, out)
    return out
