"""The studies' tables: tidy layouts, the jump rule, and the half-car's command line end to end."""

from __future__ import annotations

import json
from dataclasses import asdict

import numpy as np
import pandas as pd
import pytest

from analysis import load_model
from analysis.cli import main as cli_main
from analysis.studies.bifurcation import split_bifurcation
from analysis.studies.continuation import continuation_study, label_jumps
from analysis.studies.frequency_response import detect_jumps


def test_bifurcation_tables_are_tidy():
    raw = pd.DataFrame(
        {
            "c_r2u": [0.0, 0.0, 10.0, 10.0],
            "strobe_index": [9, 10, 9, 10],
            "x_b": [0.1, 0.2, 0.3, 0.3],
            "theta": [1, 2, 3, 3],
            "lambda1": [0.2, 0.2, -0.1, -0.1],
            "lambda1_stderr": [0.01] * 4,
            "status": ["ok"] * 4,
            "message": [""] * 4,
        }
    )
    section, per_value = split_bifurcation(raw, "c_r2u")
    assert list(section.columns[:3]) == ["param", "value", "strobe_index"]
    assert set(section["param"]) == {"c_r2u"} and section["value"].tolist() == [0.0, 0.0, 10.0, 10.0]
    assert per_value["value"].tolist() == [0.0, 10.0] and per_value["lambda1"].tolist() == [0.2, -0.1]
    assert per_value["section_spread"].tolist() == [pytest.approx(1.0), 0.0]


def synthetic_response(jump_at=None):
    f = np.round(np.arange(1.0, 2.0, 0.01), 2)
    amp = 0.1 + 0.02 * np.sin(3 * f)  # smooth
    if jump_at is not None:
        amp = np.where(f > jump_at, amp / 3, amp)
    rows = [{"sweep": "up", "f": fi, "coordinate": "x_b", "max_abs": a, "status": "ok"} for fi, a in zip(f, amp)]
    return pd.DataFrame(rows)


def test_jump_detection_finds_a_jump_that_is_there():
    jumps = detect_jumps(synthetic_response(jump_at=1.5))
    assert len(jumps) == 1
    row = jumps.iloc[0]
    assert (row.f_before, row.f_after) == (1.5, 1.51) and row.amplitude_after == pytest.approx(
        row.amplitude_before / 3, rel=0.02
    )


def test_the_jump_columns_are_named_after_the_swept_parameter():
    response = synthetic_response(jump_at=1.5).rename(columns={"f": "w"})
    assert list(detect_jumps(response, param="w").columns[2:4]) == ["w_before", "w_after"]
    with pytest.raises(ValueError, match="param='amplitude'"):
        detect_jumps(response.rename(columns={"w": "amplitude"}), param="amplitude")


def test_jump_detection_finds_nothing_in_a_smooth_curve():
    assert detect_jumps(synthetic_response()).empty


def test_each_jump_gets_the_nearest_bifurcation_within_tolerance_in_the_order_the_sweep_meets_it():
    jumps = pd.DataFrame(
        [  # per coordinate, as the frequency response writes them: not in the order of f
            ("up", 4.90, 4.91, "x_b"),
            ("up", 3.78, 3.79, "x_b"),
            ("up", 3.78, 3.79, "theta"),
            ("down", 2.30, 2.29, "x_b"),
            ("down", 3.81, 3.80, "theta"),
        ],
        columns=["sweep", "f_before", "f_after", "coordinate"],
    )
    branches = pd.DataFrame(
        {
            "value": [3.70, 3.787, 3.80, 2.2955],
            "bifurcation": ["", "fold", "period-doubling", "period-doubling"],
            "branch": ["P1", "P1", "P2", "P1"],
        }
    )
    labelled = label_jumps(jumps, branches, tolerance=0.02, unit="Hz")
    assert labelled[["sweep", "f_before"]].values.tolist() == [
        ["up", 3.78],
        ["up", 4.90],
        ["down", 3.81],
        ["down", 2.30],
    ]
    assert labelled["coordinates"].tolist()[0] == "x_b theta"
    assert labelled["bifurcation"].tolist()[:1] + labelled["bifurcation"].tolist()[2:] == [
        "fold",
        "period-doubling",  # 3.80 lies in [3.80, 3.81]; the fold at 3.787 is farther from the jump's middle
        "period-doubling",
    ]
    assert labelled["bifurcation"][1] == "none within 0.02 Hz (non-periodic motion involved)"
    assert np.isnan(labelled["bifurcation_f"][1])
    # the same sweep in a parameter named w: its columns are named after it, the labels the same
    in_w = label_jumps(jumps.rename(columns={"f_before": "w_before", "f_after": "w_after"}), branches, param="w")
    assert list(in_w.columns[:3]) == ["sweep", "w_before", "w_after"] and "bifurcation_w" in in_w
    assert in_w["bifurcation"].tolist() == labelled["bifurcation"].str.replace(" Hz", "").tolist()
    # a table in f read back for a continuation in w: refused, naming what it has
    with pytest.raises(ValueError, match=r"no columns w_before/w_after .*its columns are sweep, f_before, f_after"):
        label_jumps(jumps, branches, param="w")


def test_a_continuation_refuses_a_jump_table_in_another_parameter_before_computing_branches(models, tmp_path):
    jumps = pd.DataFrame([("up", 1.0, 1.1, "x")], columns=["sweep", "f_before", "f_after", "coordinate"])
    with pytest.raises(ValueError, match=r"no columns w_before/w_after of the parameter 'w'"):
        continuation_study(
            models["duffing"],
            None,
            tmp_path,
            param="w",
            start=0.5,
            stop=2.0,
            sweep=pd.DataFrame({"w": [1.0]}),
            jumps=jumps,
        )
    assert list(tmp_path.iterdir()) == []  # nothing computed, nothing written


@pytest.mark.slow
def test_cli_end_to_end_on_short_protocols(tmp_path):
    out = tmp_path / "out"
    assert (
        cli_main(
            [
                "bifurcation",
                "--param",
                "c_r2u",
                "--start",
                "0",
                "--stop",
                "3000",
                "--num",
                "3",
                "--periods",
                "12",
                "--keep",
                "4",
                "--set",
                "c_r2d=360",
                "--out",
                str(out),
                "--workers",
                "2",
            ]
        )
        == 0
    )
    section = pd.read_csv(out / "bifurcation_c_r2u.csv")
    assert list(section.columns) == [
        "param",
        "value",
        "strobe_index",
        "x_b",
        "theta",
        "x_f",
        "x_r",
        "x_b_dot",
        "theta_dot",
        "x_f_dot",
        "x_r_dot",
        "status",
        "message",
    ]
    assert section["value"].unique().tolist() == [0.0, 1500.0, 3000.0] and section["strobe_index"].tolist()[:4] == [
        9,
        10,
        11,
        12,
    ]
    assert json.loads((out / "bifurcation_c_r2u.json").read_text())["parameters"]["c_r2d"] == 360.0
    assert (out / "bifurcation_c_r2u.png").stat().st_size > 10_000 and (out / "bifurcation_c_r2u.pdf").exists()
    assert (out / "lyapunov_c_r2u.csv").exists()

    assert (
        cli_main(
            [
                "frequency-response",
                "--start",
                "3.5",
                "--stop",
                "3.6",
                "--step",
                "0.05",
                "--dwell",
                "6",
                "--measure",
                "2",
                "--out",
                str(out),
                "--workers",
                "2",
            ]
        )
        == 0
    )
    response = pd.read_csv(out / "frequency_response.csv")
    assert {"sweep", "f", "coordinate", "max_abs"} <= set(response.columns)
    assert len(response) == 2 * 3 * 4 and (out / "frequency_response_jumps.csv").exists()
    assert (out / "frequency_response.png").exists()

    assert cli_main(["time-history", "--discard", "5", "--duration", "1", "--out", str(out)]) == 0
    assert list(pd.read_csv(out / "time_history.csv").columns) == ["t", *load_model().state_names]
    assert cli_main(["poincare", "--discard", "5", "--points", "20", "--out", str(out)]) == 0
    assert len(pd.read_csv(out / "poincare_map.csv")) == 20
    assert cli_main(["lyapunov", "--transient", "5", "--periods", "40", "--out", str(out)]) == 0
    assert len(pd.read_csv(out / "lyapunov_spectrum.csv")) == 8
    assert cli_main(["info", "--set", "f=-1"]) == 2  # a clear error, not a traceback


def test_a_dwell_shortened_by_the_floor_frequency_is_said(tmp_path, caplog):
    """Duffing's period is 2 pi s: below 1 Hz each step lasts as long as one at 1 Hz, 10 s, not 10 periods."""
    import concurrent.futures as cf
    import logging

    from analysis import load_model
    from analysis.studies.frequency_response import Dwell, frequency_response_study

    model = load_model("duffing")
    with caplog.at_level(logging.INFO, logger="analysis.studies"):
        result = frequency_response_study(
            model, None, tmp_path, values=(0.8, 1.2), param="w", dwell=Dwell(6, 4, 1.0),
            executor=cf.ThreadPoolExecutor(1), progress=False, figure_stem=None,
        )  # fmt: skip
    ok = result.tables["frequency_response"]
    # the bound by hand: at w = 0.8 rad/s (T = 7.85 s) max(1, floor(6 / 7.85)) = max(1, floor(4 / 7.85)) = 1
    assert set(ok["transient_periods"]) == {1} and set(ok["measure_periods"]) == {1}
    note = next(r.getMessage() for r in caplog.records if "floor frequency" in r.getMessage())
    assert "not 6 + 4 periods: 2 values of w (0.8 to 1.2), down to 1 + 1 at w = 0.8" in note
    from analysis.engine.tables import read_sidecar

    sidecar = read_sidecar(tmp_path / "frequency_response.csv")  # its protocol says 6 + 4: the note says otherwise
    assert sidecar["protocol"]["dwell"]["transient_periods"] == 6 and note.endswith(sidecar["bounded_dwell"])
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="analysis.studies"):
        frequency_response_study(
            model, None, tmp_path / "free", values=(0.8,), param="w", dwell=Dwell(6, 4, None),
            executor=cf.ThreadPoolExecutor(1), progress=False, figure_stem=None,
        )  # fmt: skip
    assert not any("floor frequency" in r.getMessage() for r in caplog.records)


def test_the_command_s_frequency_response_gives_every_step_its_dwell_unless_told_otherwise(tmp_path):
    """No floor frequency by default: Duffing's steps (periods of 3-13 s, all below 1 Hz) each get --dwell
    periods, 40 + 10; the floor cuts them only when --floor-frequency asks for one."""
    argv = ["frequency-response", "--model", "duffing", "--start", "0.5", "--stop", "2", "--step", "0.5", "--dwell",
            "50", "--measure", "10", "--settle", "0", "--quiet"]  # fmt: skip
    assert cli_main([*argv, "--out", str(tmp_path / "default")]) == 0
    table = pd.read_csv(tmp_path / "default" / "frequency_response.csv")
    assert set(table["transient_periods"]) == {40} and set(table["measure_periods"]) == {10}
    assert cli_main([*argv, "--floor-frequency", "1", "--out", str(tmp_path / "floor")]) == 0
    table = pd.read_csv(tmp_path / "floor" / "frequency_response.csv")
    assert table["transient_periods"].max() < 40  # 40 periods of 2 pi / w s, cut to 40 s


def test_an_empty_printed_table_says_so(tmp_path, capsys):
    """No jumps in a short Duffing sweep: one line, not pandas' 'Empty DataFrame' dump."""
    from analysis.cli import main as cli_main

    argv = ["frequency-response", "--model", "duffing", "--start", "0.8", "--stop", "0.9", "--step", "0.1"]
    assert cli_main([*argv, "--dwell", "4", "--measure", "2", "--out", str(tmp_path)]) == 0
    assert capsys.readouterr().out == "frequency_response_jumps: no rows\n"


def test_an_angle_sweep_in_whole_degrees_tabulates_whole_degrees(tmp_path):
    import concurrent.futures as cf
    import math

    from analysis import load_model
    from analysis.engine.sweeps import linspace
    from analysis.studies.bifurcation import bifurcation_study

    values = linspace(0.0, 2 * math.pi, 361)[::30]  # 0, 30, ..., 360 degrees, as the CLI spaces them
    result = bifurcation_study(
        load_model("halfcar"), None, tmp_path, param="alpha", values=values, periods=4, keep=2, lyapunov=False,
        degrees=True, executor=cf.ThreadPoolExecutor(1), progress=False,
    )  # fmt: skip
    assert sorted(result.tables["lyapunov_alpha"]["value_deg"]) == [30.0 * k for k in range(13)]


def test_a_quasi_static_response_is_period_1_although_its_positions_at_the_strobe_times_are_integration_error(
    tmp_path,
):
    """At f = 0.01 Hz and alpha = 0 the half-car follows the road quasi-statically, and the road is at zero at
    every strobe time: the positions there are 1e-10 to 1e-11 m, their stride-1 mismatch as large, while the
    motion is centimetres. The period is compared to the sweep's atol, and the label is period-1."""
    import concurrent.futures as cf

    from analysis.studies.bifurcation import SWEEP_SOLVER, bifurcation_study

    result = bifurcation_study(
        load_model("halfcar"), {"alpha": 0.0}, tmp_path, param="f", values=[0.01], periods=40, keep=20,
        executor=cf.ThreadPoolExecutor(1), progress=False,
    )  # fmt: skip
    positions = result.tables["bifurcation_f"][["x_f", "x_r"]].abs().max()
    assert (positions < 1e2 * SWEEP_SOLVER.atol).all()  # the case: zero at the strobe times, within the tolerance
    per_value = result.tables["lyapunov_f"]
    assert per_value["orbit_period"].tolist() == [1] and per_value["motion"].tolist() == ["period-1"]


def test_a_quasi_static_point_of_a_chaos_map_is_one_orbit_from_both_starts(tmp_path):
    """The same point in a chaos map with a second start: both runs are period-1 on one orbit, their positions at
    the strobe times integration error of two runs; the map does not call it start-sensitive."""
    import concurrent.futures as cf

    from analysis.studies.chaos_map import chaos_map_study

    result = chaos_map_study(
        load_model("halfcar"), None, tmp_path, x="f", x_values=[0.01], y="alpha", y_values=[0.0], periods=40,
        keep=20, second_start=1e-3, executor=cf.ThreadPoolExecutor(1), progress=False,
    )  # fmt: skip
    row = result.tables["chaos_map_f_alpha"].iloc[0]
    assert (row["orbit_period"], row["orbit_period_second"]) == (1, 1)
    assert not row["start_sensitive"] and row["sensitive_reason"] == ""


def test_a_settled_frequency_response_step_is_the_closed_form_steady_state(tmp_path):
    """The linear oscillator (Duffing with k3 ~ 0) settles within its dwell: the settled steps take the
    measured periods from the orbit, and give X = F / sqrt((k1 - w^2)^2 + (c w)^2) as max |x| (to the
    grid's cos(pi / 64)) and the same max |x| as every period integrated, to 1e-6."""
    import concurrent.futures as cf

    from analysis import load_model
    from analysis.studies.bifurcation import SETTLE
    from analysis.studies.frequency_response import Dwell, frequency_response_study

    model = load_model("duffing")
    linear = {"m": 1.0, "c": 0.4, "k1": 1.0, "k3": 1e-12, "F": 1.0}
    values = (0.6, 0.8, 1.0, 1.2)

    def response(settle):
        result = frequency_response_study(
            model, linear, tmp_path / str(settle), values=values, param="w", dwell=Dwell(180, 20, None),
            settle=settle, executor=cf.ThreadPoolExecutor(2), progress=False, figure_stem=None,
        )  # fmt: skip
        table = result.tables["frequency_response"]
        return table[table["coordinate"] == "x"].set_index(["sweep", "w"]).sort_index()

    settled, integrated = response(SETTLE), response(None)
    assert (settled["settled_at"] > 0).all() and (settled["settled_at"] < 180).all()
    assert (integrated["settled_at"] == 0).all()
    w = settled.index.get_level_values("w").to_numpy()
    closed_form = 1.0 / np.hypot(1.0 - w**2, 0.4 * w)
    assert np.all(settled["max_abs"] <= closed_form * (1 + 1e-6))
    assert np.all(settled["max_abs"] >= closed_form * np.cos(np.pi / 64))
    assert np.allclose(settled["max_abs"], integrated["max_abs"], rtol=1e-6, atol=0)
    assert np.all(settled["strobe_spread"] < 1e-6 * closed_form)


def test_a_settled_frequency_response_keeps_the_hysteresis(tmp_path):
    """A hardening Duffing oscillator: the up sweep stays on the resonant branch to 1.2 rad/s and jumps down,
    the down sweep jumps up below 1.2; the state each step carries decides which. With settled orbits the
    sweeps find the same branches and jumps, and max |x| within 1e-6 of every period integrated."""
    import concurrent.futures as cf

    from analysis import load_model
    from analysis.studies.bifurcation import SETTLE
    from analysis.studies.frequency_response import Dwell, frequency_response_study

    hardening = {"m": 1.0, "c": 0.1, "k1": 1.0, "k3": 0.1, "F": 0.3}
    values = tuple(np.round(np.arange(1.0, 1.401, 0.05), 2))
    runs = {}
    for settle in (SETTLE, None):
        runs[settle] = frequency_response_study(
            load_model("duffing"), hardening, tmp_path / str(settle), values=values, param="w",
            dwell=Dwell(180, 20, None), settle=settle, executor=cf.ThreadPoolExecutor(2), progress=False,
            figure_stem=None,
        )  # fmt: skip
    table = {s: r.tables["frequency_response"].set_index(["sweep", "w"]).sort_index() for s, r in runs.items()}
    settled, integrated = table[SETTLE], table[None]
    assert (settled["settled_at"] > 0).mean() > 0.8
    assert settled.loc[("up", 1.2), "max_abs"] > 3 * settled.loc[("down", 1.2), "max_abs"]  # two branches at 1.2
    assert np.allclose(settled["max_abs"], integrated["max_abs"], rtol=1e-6, atol=0)
    jumps = {s: r.data["jumps"][["sweep", "w_before", "w_after"]].values.tolist() for s, r in runs.items()}
    assert jumps[SETTLE] == jumps[None] == [["up", 1.2, 1.25], ["down", 1.2, 1.15]]
    # the jump table names the swept parameter's columns after it, and its sidecar says what they hold
    sidecar = json.loads((tmp_path / str(SETTLE) / "frequency_response_jumps.json").read_text())
    described = {c["name"]: c["description"] for c in sidecar["columns"]}
    assert described["w_before"].startswith("w on the near side of the jump")


def test_a_frequency_response_step_without_settling_is_the_dwell_integrated(models):
    """settle=None: the step is the transient, then the measured periods, integrated as two runs by hand."""
    from analysis.engine.integrate import Grid, run_segment
    from analysis.studies.bifurcation import SWEEP_SOLVER
    from analysis.studies.frequency_response import Dwell, frequency_response_step

    model = models["halfcar"]
    params = model.params(f=2.0)
    protocol = {"dwell": asdict(Dwell(8, 4, None, 16)), "solver": SWEEP_SOLVER.as_dict(), "settle": None}
    rows, carried = frequency_response_step(model, params, protocol, None)
    w, period = model.work(params), model.forcing_period(params)
    first = run_segment(model, w, 0.0, np.zeros(model.n_state), 8 * period, SWEEP_SOLVER, period=period)
    second = run_segment(
        model, w, first.t, first.y, 12 * period, SWEEP_SOLVER, period=period, h=first.h,
        samples=Grid(8 * period, period, 5), maxgrid=Grid(8 * period, period / 16, 4 * 16 + 1),
    )  # fmt: skip
    n = len(model.coordinates)
    assert rows["max_abs"].tolist() == second.maxabs[:n].tolist()
    spread = second.samples.max(axis=0) - second.samples.min(axis=0)
    assert np.allclose(rows["strobe_spread"], spread[:n], rtol=1e-12, atol=0)
    assert carried["y"] == second.y.tolist() and carried["h"] == second.h


def test_a_second_start_flags_where_ueda_s_oscillator_has_two_attractors(tmp_path, capsys):
    """x'' + 0.05 x' + x^3 = F cos t (Ueda): at F = 12 a stable period-1 orbit, reached from rest,
    coexists with a chaotic attractor, reached from rest displaced by 3; at F = 2 both starts end
    on one period-1 orbit. A period-1 orbit's multipliers are a complex pair there, so its
    lambda_1 = -c / 2 exactly (the exponents sum to -c)."""
    from analysis.engine.integrate import nudged_start
    from analysis.engine.settle import measure_window
    from analysis.studies.bifurcation import SWEEP_SOLVER
    from analysis.studies.chaos_map import MAX_PERIOD, chaos_map

    out = tmp_path / "out"
    arguments = ["chaos-map", "--model", "duffing", "--x", "F", "--x-start", "2", "--x-stop", "12", "--x-num", "2",
                 "--y", "w", "--y-start", "1", "--y-stop", "1", "--y-num", "1", "--periods", "400", "--keep", "200",
                 "--workers", "1", "--out", str(out), "-q"]  # fmt: skip
    assert cli_main([*arguments, "--second-start", "3"]) == 0
    table = pd.read_csv(out / "chaos_map_F_w.csv", comment="#").set_index("F")
    assert table["motion"].tolist() == ["period-1", "period-1"]
    assert table["start_sensitive"].tolist() == [False, True]
    assert table["sensitive_reason"].fillna("").tolist() == ["", "period"]
    assert table.loc[12.0, "motion_second"] == "chaotic" and table.loc[12.0, "lambda1_second"] > 0.1
    assert table["orbit_period_second"].tolist() == [1, 0] and table["lambda1_stderr_second"].notna().all()
    assert np.allclose(table["lambda1_second"].loc[2.0], -0.025, atol=3 * table["lambda1_stderr_second"].loc[2.0])
    assert np.allclose(table["lambda1"], -0.025, atol=3 * table["lambda1_stderr"].max())
    model = load_model("duffing")  # the second run is the protocol from the nudged start
    p = model.params({"F": 12.0})
    second = measure_window(model, p, SWEEP_SOLVER, periods=400, keep=200, y0=nudged_start(model, 3.0),
                            max_per_period=16, settle=1e-6, max_period=MAX_PERIOD)  # fmt: skip
    assert second.lambda1(model.forcing_period(p))[0] == pytest.approx(table.loc[12.0, "lambda1_second"], rel=1e-5)
    assert json.loads((out / "chaos_map_F_w.json").read_text())["protocol"]["second_start"] == 3.0
    assert (out / "chaos_map_F_w.png").exists()
    with pytest.raises(SystemExit):  # argparse: a displacement must be positive
        cli_main([*arguments, "--second-start", "0"])
    assert "--second-start: 0 is not allowed: give a positive number (omit --second-start" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"second_start=nan must be a positive finite displacement"):
        chaos_map(model, None, "F", [4.0], "w", [1.0], second_start=float("nan"))


def test_a_second_start_is_flagged_for_another_period_or_orbit_or_lambda1_not_for_a_label_at_the_threshold():
    from analysis.studies.chaos_map import start_difference

    orbit = np.array([[0.3, -1.0], [0.1, 0.5], [-0.2, 0.4]])  # a period-3 orbit's strobe states

    def run(period, lam, stderr, samples=None):
        samples = np.tile(orbit, (4, 1)) if samples is None else samples
        return {"orbit_period": period, "lambda1": lam, "lambda1_stderr": stderr, "samples": samples}

    assert start_difference(run(1, -0.02, 0.001), run(9, -0.02, 0.001)) == "period"  # two periodic orbits
    assert start_difference(run(1, -0.02, 0.001), run(0, -0.02, 0.05)) == "period"  # an orbit against none
    assert start_difference(run(0, 0.32, 0.037), run(0, 0.0, 0.029)) == "lambda1"  # 6.9 combined errors apart
    # chaotic (0.166 > 3 x 0.031) against not (0.095 < 3 x 0.04): 1.4 combined errors, one attractor
    assert start_difference(run(0, 0.166, 0.031), run(0, 0.095, 0.04)) == ""
    assert start_difference(run(0, 0.2, float("nan")), run(0, 0.0, 0.01)) == ""  # no error: no verdict
    entered_later = np.roll(np.tile(orbit, (4, 1)), 1, axis=0)  # the same orbit, another phase of its cycle
    assert start_difference(run(3, -0.05, 0.001), run(3, -0.05, 0.001, entered_later)) == ""
    assert start_difference(run(3, -0.05, 0.001), run(3, -0.05, 0.001, np.tile(2 * orbit, (4, 1)))) == "orbit"


def test_a_second_start_tells_the_two_period_1_orbits_of_a_hardening_duffing_oscillator_apart(models):
    """x'' + 0.1 x' + x + x^3 = 0.3 cos(1.4 t): above its linear resonance a small orbit (reached
    from rest) and a large one (from rest displaced by 2) coexist, both of period 1 with complex
    multipliers, so lambda_1 = -c/2 = -0.05 on each: only the orbits tell them apart."""
    from analysis.studies.chaos_map import chaos_map, chaos_map_point

    model = models["duffing"]
    base = {"m": 1.0, "c": 0.1, "k1": 1.0, "k3": 1.0, "F": 0.3, "w": 1.4}
    sweep = chaos_map(model, base, "F", [0.3], "w", [1.4], periods=400, keep=200, second_start=2.0)
    point = chaos_map_point(model, model.params(base), sweep.protocol)
    assert point["orbit_period"] == point["orbit_period_second"] == [1]
    assert np.allclose([point["lambda1"][0], point["lambda1_second"][0]], -0.05, atol=1e-3)
    assert point["start_sensitive"] == [True] and point["sensitive_reason"] == ["orbit"]
    assert point["message_second"] == [""] and point["max_abs_x_second"][0] > 2 * point["max_abs_x"][0]


def test_a_second_start_that_fails_keeps_the_first_run_and_says_why(models):
    from analysis.studies.chaos_map import chaos_map, chaos_map_point

    model = models["duffing"]
    sweep = chaos_map(model, None, "F", [4.0], "w", [1.0], periods=400, keep=200, second_start=1e200)
    point = chaos_map_point(model, model.params({"F": 4.0}), sweep.protocol)
    assert point["motion"] == ["period-1"] and np.isfinite(point["lambda1"][0])  # the run from rest
    assert point["motion_second"] == ["failed"] and np.isnan(point["lambda1_second"][0])
    assert point["start_sensitive"] == [True] and point["sensitive_reason"] == ["failed"]
    assert point["message_second"][0].startswith("IntegrationError") and np.isnan(point["max_abs_x_second"][0])
    for bad in (float("inf"), -1.0, 0.0):
        with pytest.raises(ValueError, match=r"second_start=.* must be a positive finite displacement"):
            chaos_map(model, None, "F", [4.0], "w", [1.0], second_start=bad)
    for bad in (True, "3"):
        with pytest.raises(ValueError, match=r"second_start=.* must be a number: a positive finite displacement"):
            chaos_map(model, None, "F", [4.0], "w", [1.0], second_start=bad)


def test_second_starts_that_fail_are_counted_in_a_warning(tmp_path, caplog):
    """Every second start of a small map fails (1e200 beyond the state bound): the study says how many and why;
    the points keep their first runs."""
    import concurrent.futures as cf
    import logging

    from analysis.studies.chaos_map import chaos_map_study

    with caplog.at_level(logging.WARNING, logger="analysis.studies"):
        result = chaos_map_study(
            load_model("duffing"), None, tmp_path, x="F", x_values=[4.0, 5.0], y="w", y_values=[1.0], periods=60,
            keep=30, second_start=1e200, executor=cf.ThreadPoolExecutor(1), progress=False,
        )  # fmt: skip
    table = result.tables["chaos_map_F_w"]
    assert (table["sensitive_reason"] == "failed").all() and (table["status"] == "ok").all()
    warning = next(r.getMessage() for r in caplog.records if "second starts failed" in r.getMessage())
    assert "2 of 2 second starts failed (first: IntegrationError" in warning


def test_a_second_start_flags_the_mirror_image_of_an_asymmetric_orbit(models):
    """x'' + 0.05 x' + x^3 = 4 cos t is unchanged by x -> -x, t -> t + T/2, so the mirror image of
    an asymmetric period-1 orbit is another attractor with its period and lambda_1: the run from
    rest displaced by 3 ends on it, half a period out of step and negated."""
    from analysis.engine.integrate import nudged_start, simulate
    from analysis.studies.chaos_map import chaos_map, chaos_map_point

    model = models["duffing"]
    p = model.params({"F": 4.0})
    T = model.forcing_period(p)
    sweep = chaos_map(model, None, "F", [4.0], "w", [1.0], periods=400, keep=200, second_start=3.0)
    point = chaos_map_point(model, p, sweep.protocol)
    assert point["orbit_period"] == point["orbit_period_second"] == [1] and point["start_sensitive"] == [True]
    assert point["lambda1_second"][0] == pytest.approx(point["lambda1"][0], abs=3 * point["lambda1_stderr"][0])
    first = np.asarray(simulate(model, p, 400 * T, sample_dt=T / 2).y)
    second = np.asarray(simulate(model, p, 400 * T, y0=nudged_start(model, 3.0), sample_dt=T / 2).y)
    np.testing.assert_allclose(second[-1], -first[-2], atol=1e-4)  # y2(kT) = -y1(kT - T/2)
    assert np.abs(second[-1] - first[-1]).max() > 0.5  # and not the first orbit


@pytest.mark.parametrize(("value", "limits"), [(-2.0, (-2.02, -1.98)), (0.0, (-0.5, 0.5)), (3.6, (3.564, 3.636))])
def test_a_map_axis_of_one_value_is_drawn_2_percent_of_the_value_wide_with_one_tick(
    models, tmp_path, monkeypatch, value, limits
):
    """A 1 x N map (a line) is a strip around its one value, 1 wide at zero; the other axis keeps its cells."""
    import matplotlib.figure

    from analysis.studies.chaos_map import chaos_map_figure

    drawn = []
    original = matplotlib.figure.Figure.savefig

    def recording(fig, *args, **kwargs):
        drawn.append((fig.axes[0].get_xlim(), list(fig.axes[0].get_xticks()), fig.axes[0].get_ylim()))
        return original(fig, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", recording)
    table = pd.DataFrame({"F": value, "w": [1.0, 2.0, 4.0], "lambda1": [0.1, -0.1, 0.2], "orbit_period": [0, 1, 0]})
    table = table.assign(status="ok", start_sensitive=[True, False, False])  # a flag's triangle inside its cell
    chaos_map_figure(models["duffing"], table, tmp_path / "map", x="F", y="w")
    xlim, xticks, ylim = drawn[0]
    assert xlim == pytest.approx(limits) and xticks == pytest.approx([value])
    assert ylim == pytest.approx((0.5, 5.0))  # cell edges halfway between 1, 2, 4 and as far beyond the ends


def test_the_map_hatches_exactly_the_cells_that_are_neither_periodic_nor_chaotic(models, tmp_path, monkeypatch):
    """Red means lambda_1 > 0, not chaos: the cells whose label is unresolved carry a hatch (and a key entry), the
    chaotic and periodic ones none."""
    from analysis.studies import chaos_map as cm

    saved = []
    monkeypatch.setattr(cm, "save", lambda fig, stem: saved.append(fig) or [])
    motion = ["chaotic", "quasi-periodic or long period", "period-1", "quasi-periodic or long period"]
    table = pd.DataFrame({"F": [1.0, 1.0, 2.0, 2.0], "w": [1.0, 2.0, 1.0, 2.0], "lambda1": [0.3, 0.2, -0.1, -0.01],
                          "orbit_period": [0, 0, 1, 0], "motion": motion, "status": "ok"})  # fmt: skip
    cm.chaos_map_figure(models["duffing"], table, tmp_path / "map", x="F", y="w")
    ax = saved[0].axes[0]
    hatched = [c for c in ax.collections if c.get_hatch()]
    assert len(hatched) == 1 and len(hatched[0].get_paths()) == 2  # the two unresolved cells
    centres = sorted(tuple(np.round(p.vertices[:4].mean(axis=0), 6)) for p in hatched[0].get_paths())
    assert centres == [(1.0, 2.0), (2.0, 2.0)]  # (F, w) of the unresolved points
    assert any("hatched" in t.get_text() for t in ax.get_legend().get_texts())


def test_a_window_too_short_for_lambda_1_s_standard_error_is_said_before_the_sweep(tmp_path, caplog):
    import concurrent.futures as cf
    import logging

    from analysis.studies.bifurcation import bifurcation_study

    def messages(**protocol):
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="analysis.studies"):
            bifurcation_study(
                load_model("duffing"), None, tmp_path, param="w", values=[0.8], periods=60,
                executor=cf.ThreadPoolExecutor(1), progress=False, **protocol,
            )  # fmt: skip
        return " ".join(r.getMessage() for r in caplog.records)

    assert "--keep 28: lambda_1 gets no standard error" in messages(keep=28)
    assert "standard error" not in messages(keep=29)
    assert "standard error" not in messages(keep=28, lyapunov=False)  # no lambda_1, nothing missing


def test_the_supporting_tables_of_a_full_diagnosis_have_the_columns_an_empty_one_is_written_with():
    """Where every estimate finds something (3000 samples every 0.05 s), the curves' tables have exactly the
    columns of SUPPORT_COLUMNS, which a table without rows (an estimate that found nothing) is written with."""
    from dataclasses import asdict

    from analysis.studies.diagnostics import SUPPORT_COLUMNS, SeriesProtocol, diagnose, sample_series, supporting_tables

    protocol = SeriesProtocol(discard_periods=5, dt=0.05, samples=3000)
    series = sample_series(load_model("halfcar"), None, protocol)["x_b"].to_numpy()
    result = diagnose(series, asdict(protocol))
    assert result["failures"] == {}
    tables = supporting_tables({"x_b": result})
    assert {name: tuple(frame.columns) for name, frame in tables.items()} == SUPPORT_COLUMNS
    assert all(len(frame) for frame in tables.values())


def test_a_continuation_uses_a_stored_frequency_response_only_of_its_model_and_parameters(tmp_path, caplog):
    """The command line's continuation reads the frequency response in --out (seeds, the sweep drawn, the
    jumps labelled) only when that response's sidecar names the same model and parameters, f aside."""
    out = tmp_path / "out"
    response = ["frequency-response", "--model", "quarter_car", "--start", "1", "--stop", "3", "--step", "0.5"]
    assert cli_main([*response, "--dwell", "10", "--measure", "3", "--workers", "1", "--out", str(out), "-q"]) == 0
    continuation = ["continuation", "--start", "1", "--stop", "3", "--out", str(out)]
    for other, reason in (
        (["--model", "quarter_car_contact"], "it is of model 'quarter_car'"),
        (["--model", "quarter_car", "--set", "A=0.03"], "its parameters differ (A = 0.02 there, 0.03 here)"),
    ):
        caplog.clear()
        assert cli_main([*continuation, *other]) == 0
        assert f"is not used (seeds, sweep drawn, jumps labelled): {reason}" in caplog.text
        assert not (out / "frequency_response_jumps_labelled.csv").exists()
        assert json.loads((out / "continuation_f.json").read_text())["protocol"]["seeds"] == []
    caplog.clear()
    assert cli_main([*continuation, "--model", "quarter_car"]) == 0  # its own: used
    assert "is not used" not in caplog.text
    assert (out / "frequency_response_jumps_labelled.csv").exists()
    assert json.loads((out / "continuation_f.json").read_text())["protocol"]["seeds"]


def test_a_continuation_that_finds_no_branch_says_so(tmp_path, capsys):
    """Past the flutter threshold (feedback a > stiffness k) the oscillator has no stable orbit to start a
    branch from: the table is empty and the command says why (a result, not a failure: exit 0)."""
    spec = tmp_path / "feedback.py"
    spec.write_text(
        "import sympy as sp\n"
        "from derivation.spec import ModelSpec, t\n"
        "def spec():\n"
        "    s = ModelSpec(name='feedback', title='oscillator with feedback', spring_units='si')\n"
        "    m = s.parameter('m', 1.0, 'kg', 'mass', kind='mass')\n"
        "    k = s.parameter('k', 100.0, 'N/m', 'stiffness', kind='stiffness')\n"
        "    c = s.parameter('c', 0.5, 'kg/s', 'damping', kind='damping')\n"
        "    a = s.parameter('a', 0.0, 'N/m', 'feedback gain', kind='coefficient')\n"
        "    F = s.parameter('F', 1.0, 'N', 'force amplitude', kind='amplitude')\n"
        "    f = s.parameter('f', 1.0, 'Hz', 'forcing frequency', kind='frequency', sweep=(0.5, 3.0))\n"
        "    x = s.coordinate('x', 'm', 'position')\n"
        "    s.point_mass('mass', m, x)\n"
        "    s.spring('spring', k, 1, upper=x, lower=0, preload=0)\n"
        "    s.damper('damper', c, upper=x, lower=0)\n"
        "    s.force('drive', F, sp.cos(2 * sp.pi * f * t), height=x)\n"
        "    s.force('feedback', a, x, height=x)\n"
        "    s.forcing_period = 1 / f\n"
        "    return s\n"
    )
    assert cli_main(["continuation", "--model", str(spec), "--set", "a=110", "--out", str(tmp_path / "out")]) == 0
    assert (
        "no periodic branch found in f = [0.5, 3]: branches start from the periodic orbits" in capsys.readouterr().err
    )
    assert pd.read_csv(tmp_path / "out" / "continuation_f.csv").empty
    assert cli_main(["continuation", "--model", str(spec), "--out", str(tmp_path / "stable")]) == 0  # a = 0: one branch


def test_a_series_too_short_or_too_coarse_for_its_forcing_period_is_said():
    """The paper's sampling (0.0043 s, 10^5 samples) spans 1548 periods of the half-car at 3.6 Hz, 65 samples
    each; 5000 such samples of a 2 pi s period span 3.4 periods, and 1 s samples give 6.3 a period."""
    from analysis.studies.diagnostics import SeriesProtocol, sampling_warnings

    assert sampling_warnings(SeriesProtocol(), 1 / 3.6) == []
    (short,) = sampling_warnings(SeriesProtocol(samples=5000), 2 * np.pi)
    assert short.startswith("the series spans 3.42 forcing periods (5000 samples every 0.0043 s, period 6.283 s)")
    (coarse,) = sampling_warnings(SeriesProtocol(dt=1.0), 2 * np.pi)
    assert coarse.startswith("6.28 samples a forcing period (--dt 1 s, period 6.283 s)")


def test_jumps_at_steps_too_coarse_for_the_rule_are_said():
    """A response proportional to the square of a parameter changes by 1.4x, the rule's ratio, over a step of
    18 % of the parameter: jumps at such steps are named, those at fine steps are not."""
    from analysis.studies.frequency_response import coarse_jumps_note

    fine = pd.DataFrame({"A_before": [1.0, 2.0], "A_after": [1.1, 2.3]})  # 10 % and 15 %
    assert coarse_jumps_note(fine, "A") == ""
    coarse = pd.DataFrame({"A_before": [0.0, 0.01, 1.0], "A_after": [0.01, 0.02, 1.05]})  # from 0, 100 %, 5 %
    assert coarse_jumps_note(coarse, "A").startswith("2 of the 3 jumps lie at steps where A changes by more than 18 %")
    assert coarse_jumps_note(coarse.iloc[::-1].set_axis(["A_after", "A_before"], axis=1), "A").startswith("2 of")


def test_a_stored_frequency_response_without_its_sidecar_is_not_used(tmp_path, caplog):
    out = tmp_path / "out"
    response = ["frequency-response", "--model", "quarter_car", "--start", "1", "--stop", "2", "--step", "0.5"]
    assert cli_main([*response, "--dwell", "10", "--measure", "3", "--workers", "1", "--out", str(out), "-q"]) == 0
    (out / "frequency_response.json").unlink()
    assert cli_main(["continuation", "--model", "quarter_car", "--start", "1", "--stop", "2", "--out", str(out)]) == 0
    assert (
        "is not used (seeds, sweep drawn, jumps labelled): its sidecar cannot be read (FileNotFoundError)"
        in caplog.text
    )


def test_the_studies_say_a_coarse_sweep_s_jumps_and_a_short_series(tmp_path, caplog):
    """The two sampling warnings, from the commands: the quarter car's response is proportional to the road
    amplitude A, so steps of A = 0.01 ... 0.05 double it at first (jumps by the rule, none real); 3000 samples
    every 0.05 s span 23.9 periods of the Duffing oscillator's 2 pi s forcing."""
    response = ["frequency-response", "--model", "quarter_car", "--param", "A", "--start", "0.01", "--stop", "0.05"]
    assert (
        cli_main(
            [
                *response,
                "--step",
                "0.01",
                "--dwell",
                "10",
                "--measure",
                "3",
                "--workers",
                "1",
                "--out",
                str(tmp_path / "a"),
            ]
        )
        == 0
    )
    assert "jumps lie at steps where A changes by more than 18 % of itself" in caplog.text
    series = [
        "timeseries",
        "--model",
        "duffing",
        "--discard",
        "5",
        "--dt",
        "0.05",
        "--samples",
        "3000",
        "--workers",
        "1",
    ]
    assert cli_main([*series, "--out", str(tmp_path / "b")]) == 0
    assert "the series spans 23.9 forcing periods (3000 samples every 0.05 s, period 6.283 s)" in caplog.text
