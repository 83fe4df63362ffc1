"""The FMU's archive and modelDescription.xml, read and validated by FMPy (a client we did not write)."""

from __future__ import annotations

import ctypes
import math
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from analysis import load_model
from analysis.cli import main
from analysis.engine.build import CompilerNotFoundError, check_compiler
from analysis.fmu import export_fmu
from analysis.fmu.description import _per_second
from analysis.fmu.units import parse_unit

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "docs" / "examples" / "oscillator.py"


@pytest.mark.parametrize("name", ["halfcar", "quarter_car", "duffing"])
def test_fmpy_finds_no_problems(exported, name):
    assert validate_fmu(str(exported(name))) == []


def test_fmpy_finds_no_problems_with_event_indicators(exported):
    path = exported("halfcar", event_indicators=True)
    assert validate_fmu(str(path)) == []
    assert read_model_description(str(path)).numberOfEventIndicators == 6


def test_a_spec_file_model_exports_too(tmp_path):
    """Any model: the oscillator of docs/examples is derived at run time, then exported."""
    model = load_model(SPEC)
    path = export_fmu(model, tmp_path / "oscillator.fmu")
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    k = next(v for v in md.modelVariables if v.name == "k")
    assert k.unit == "N/m^1.5"  # a fractional exponent: declared, without base-unit exponents
    unit = next(u for u in md.unitDefinitions if u.name == "N/m^1.5")
    assert unit.baseUnit is None


def test_the_archive_holds_the_sources_and_this_platforms_binary(exported):
    model = load_model("halfcar")
    with zipfile.ZipFile(exported("halfcar")) as archive:
        names = set(archive.namelist())
    assert "modelDescription.xml" in names
    assert "binaries/linux64/halfcar.so" in names
    for generated in model.sources:
        assert f"sources/{generated}" in names
    assert {"sources/fmi2_wrapper.c", "sources/fmi2.h", "sources/fmu_model.h", "sources/integrate.c"} <= names


def test_every_parameter_with_its_unit_range_and_default(exported):
    model = load_model("halfcar")
    md = read_model_description(str(exported("halfcar")))
    variables = {v.name: v for v in md.modelVariables}
    for name, info in model.parameters.items():
        v = variables[name]
        assert float(v.start) == info.default
        assert v.unit == info.unit
        assert info.description in v.description
        if info.frozen is not None:  # never settable
            assert (v.causality, v.variability) == ("local", "constant")
            continue
        assert (v.causality, v.variability, v.initial) == ("parameter", "tunable", "exact")
        if info.lower is None:
            assert v.min is None
        else:
            # FMI's min is inclusive: it must be the smallest double the parameter admits
            low = float(v.min)
            assert info.admits(low) and not info.admits(math.nextafter(low, -math.inf))
        assert v.max is None  # no parameter of the half-car has an upper bound
    frozen = [n for n, i in model.parameters.items() if i.frozen is not None]
    assert frozen == ["n_f2", "n_r2", "n_f1", "n_r1"]


def test_states_derivatives_outputs_and_units(exported):
    model = load_model("halfcar")
    md = read_model_description(str(exported("halfcar")))
    assert md.numberOfContinuousStates == model.n_state
    assert md.numberOfEventIndicators == 0
    assert [d.variable.derivative.name for d in md.derivatives] == list(model.state_names)
    assert [d.variable.name for d in md.derivatives] == [f"der({n})" for n in model.state_names]
    assert [o.variable.name for o in md.outputs] == list(model.output_names)
    assert [o.variable.unit for o in md.outputs] == list(model.output_units)
    assert [o.variable.description for o in md.outputs] == list(model.output_descriptions)
    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    newton = units["N"]
    assert (newton.kg, newton.m, newton.s) == (1, 1, -2)
    assert (units["kg m^2"].kg, units["kg m^2"].m) == (1, 2)
    assert units["rad/s^2"].rad == 1 and units["rad/s^2"].s == -2
    assert md.modelExchange.providesDirectionalDerivative
    assert md.coSimulation.providesDirectionalDerivative


@pytest.mark.parametrize("name", ["halfcar", "quarter_car"])
def test_derivative_dependencies_are_the_jacobians_nonzeros(exported, name):
    """Declared d f_i / d y_j dependencies = the entries a finite-difference Jacobian finds nonzero."""
    model = load_model(name)
    md = read_model_description(str(exported(name)))
    declared = {(i, model.state_names.index(dep.name)) for i, d in enumerate(md.derivatives) for dep in d.dependencies}
    rng = np.random.default_rng(7)
    seen: set[tuple[int, int]] = set()
    for _ in range(3):
        y = rng.normal(0.0, 0.02, model.n_state)
        t = float(rng.uniform(0, 1))
        for j in range(model.n_state):
            step = np.zeros(model.n_state)
            step[j] = 1e-7
            column = (model.rhs(t, y + step) - model.rhs(t, y - step)) / 2e-7
            seen |= {(i, j) for i in np.flatnonzero(np.abs(column) > 1e-9)}
    assert declared == seen


@pytest.mark.parametrize(
    "unit, exponents, factor",
    [
        ("kg m^2", {"kg": 1, "m": 2}, 1.0),
        ("N/m^3", {"kg": 1, "m": -2, "s": -2}, 1.0),
        ("m/s^2", {"m": 1, "s": -2}, 1.0),
        ("Hz", {"s": -1}, 1.0),
        ("1", {}, 1.0),
        ("N/cm", {"kg": 1, "s": -2}, 100.0),
    ],
)
def test_unit_strings_in_si_base_units(unit, exponents, factor):
    definition = parse_unit(unit)
    assert definition.exponents == exponents
    assert definition.factor == pytest.approx(factor, rel=1e-15)


@pytest.mark.parametrize("unit", ["m", "rad", "m/s", "m/s^2", "N/m", "N/m^3", "kg m^2/s", "N m/rad", "1"])
def test_a_derivatives_unit_is_the_states_per_second(unit):
    """Dimensional arithmetic: d/dt lowers the exponent of s by one and keeps the rest and the factor."""
    state, derivative = parse_unit(unit), parse_unit(_per_second(unit))
    expected = dict(state.exponents)
    expected["s"] = expected.get("s", 0) - 1
    assert derivative.exponents == {b: e for b, e in expected.items() if e}
    assert derivative.factor == pytest.approx(state.factor, rel=1e-15)


def test_an_unknown_unit_is_declared_without_dimension():
    assert parse_unit("furlong/fortnight").exponents is None
    assert parse_unit("N/m^1.5").exponents is None


def test_sources_compile_alone_with_a_function_prefix(exported, tmp_path):
    """A source-code importer compiles sources/fmi2_wrapper.c with FMI2_FUNCTION_PREFIX (FMI 2.0, 2.1)."""
    with zipfile.ZipFile(exported("quarter_car")) as archive:
        for name in archive.namelist():
            if name.startswith("sources/"):
                (tmp_path / Path(name).name).write_bytes(archive.read(name))
    library = tmp_path / "prefixed.so"
    command = [check_compiler(), "-std=c99", "-O1", "-fPIC", "-shared", "-DFMI2_FUNCTION_PREFIX=quarter_car_"]
    subprocess.run(
        [*command, "-I", str(tmp_path), str(tmp_path / "fmi2_wrapper.c"), "-o", str(library), "-lm"], check=True
    )
    lib = ctypes.CDLL(str(library))
    lib.quarter_car_fmi2GetVersion.restype = ctypes.c_char_p
    assert lib.quarter_car_fmi2GetVersion() == b"2.0"
    assert not hasattr(lib, "fmi2GetVersion")


def test_a_missing_compiler_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setenv("CC", "no-such-compiler-halfcar")
    with pytest.raises(CompilerNotFoundError, match=r"no C compiler found.*install a C compiler"):
        export_fmu(load_model("duffing"), tmp_path / "duffing.fmu")


def test_the_file_name_must_end_in_fmu(tmp_path):
    with pytest.raises(ValueError, match=r"out='.*duffing\.zip'.*\.fmu"):
        export_fmu(load_model("duffing"), tmp_path / "duffing.zip")


def test_cli_export_fmu(tmp_path, capsys):
    out = tmp_path / "sub" / "duffing.fmu"
    assert main(["export-fmu", "--model", "duffing", "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().err  # a line per file written, as every command logs it
    assert validate_fmu(str(out)) == []
    assert main(["-q", "export-fmu", "--model", "duffing", "--out", str(out)]) == 0
    assert capsys.readouterr() == ("", "")  # --quiet: warnings and errors only


@pytest.mark.parametrize(
    "out, needle",
    [
        ("{tmp}", "--out {tmp}: an FMU's file name ends in .fmu"),  # said out='...', the API's argument
        ("{tmp}/a_file/duffing.fmu", "--out {tmp}/a_file/duffing.fmu: {tmp}/a_file is a file, not a folder"),
        ("{tmp}/a_file/deeper/duffing.fmu", ": {tmp}/a_file is a file, not a folder"),  # was FileExistsError
        ("{tmp}/folder.fmu", "--out {tmp}/folder.fmu is a directory: give the FMU's file name"),
    ],
)
def test_cli_export_fmu_refuses_an_out_that_cannot_be_the_fmu_before_compiling(
    tmp_path, capsys, monkeypatch, out, needle
):
    monkeypatch.setenv("CC", "no-such-compiler-halfcar")  # refused before the compiler is looked for
    (tmp_path / "a_file").write_text("")
    (tmp_path / "folder.fmu").mkdir()
    assert main(["export-fmu", "--model", "duffing", "--out", out.format(tmp=tmp_path)]) == 2
    err = capsys.readouterr().err
    assert needle.format(tmp=tmp_path) in err and err.count("\n") == 1


def test_the_co_simulation_step_runs_the_integrator_with_the_engines_levers():
    """The FMU's DoStep fills the integrator's run itself: every lever of the engine must be set as the engine sets it."""
    from pathlib import Path

    from analysis.engine.integrate import LEVERS

    wrapper = (Path(__file__).resolve().parents[2] / "analysis" / "fmu" / "csrc" / "fmi2_wrapper.c").read_text()
    for lever, value in LEVERS.items():
        assert f"run.{lever} = {int(value)};" in wrapper, lever
