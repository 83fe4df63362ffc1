"""analysis.sweeps and the study layer: workers, resume, failures, tidy tables, sidecars, CLI."""

from __future__ import annotations

import concurrent.futures as cf
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import sweep_tasks

from analysis import load_model
from analysis.cli import main as cli_main
from analysis.studies import detect_jumps, split_bifurcation
from analysis.sweeps import Continuation, Sweep, run
from analysis.tables import read_sidecar, write_table

TESTS = Path(__file__).parent


@pytest.fixture(scope="module")
def duffing():
    return load_model("duffing")


def section_sweep(model, protocol, values=(0.05, 0.1, 0.2, 0.3, 0.4, 0.5)):
    return Sweep("duffing_c", model, model.default_params(), {"c": values}, sweep_tasks.duffing_section, protocol)


def test_results_do_not_depend_on_the_number_of_workers(duffing, tmp_path):
    sweep = section_sweep(duffing, {"periods": 30, "keep": 5})
    with cf.ProcessPoolExecutor(1) as one, cf.ProcessPoolExecutor(2) as two:
        a = run(sweep, workdir=tmp_path / "a", executor=one, progress=False)
        b = run(sweep, workdir=tmp_path / "b", executor=two, progress=False)
    with cf.ThreadPoolExecutor(3) as threads:
        c = run(sweep, workdir=tmp_path / "c", executor=threads, progress=False)
    pd.testing.assert_frame_equal(a, b)
    pd.testing.assert_frame_equal(a, c)
    assert list(a["c"].unique()) == [0.05, 0.1, 0.2, 0.3, 0.4, 0.5]  # parameter order
    assert (a["status"] == "ok").all() and len(a) == 30


def test_two_parameter_grid(duffing, tmp_path):
    grid = Sweep(
        "grid",
        duffing,
        duffing.default_params(),
        {"c": (0.1, 0.2), "F": (1.0, 2.0, 3.0)},
        sweep_tasks.duffing_section,
        {"periods": 10, "keep": 2},
    )
    frame = run(grid, workdir=tmp_path, executor=cf.ThreadPoolExecutor(2), progress=False)
    combos = frame[["c", "F"]].drop_duplicates().to_numpy().tolist()
    assert combos == [[0.1, 1.0], [0.1, 2.0], [0.1, 3.0], [0.2, 1.0], [0.2, 2.0], [0.2, 3.0]]


def test_failed_points_are_rows_and_the_sweep_goes_on(duffing, tmp_path):
    sweep = section_sweep(duffing, {"periods": 10, "keep": 3}, values=(0.1, -1.0, 0.2))
    frame = run(sweep, workdir=tmp_path, executor=cf.ThreadPoolExecutor(2), progress=False)
    failed = frame[frame["status"] == "failed"]
    assert failed["c"].tolist() == [-1.0]
    assert "ParameterError" in failed["message"].iloc[0] and "c = -1.0" in failed["message"].iloc[0]
    assert (frame[frame["c"] != -1.0]["status"] == "ok").all() and len(frame) == 7


def _kill_after(script: str, parts: Path, n_parts: int, timeout: float = 60.0) -> None:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(TESTS), str(TESTS.parent), os.environ.get("PYTHONPATH", "")]),
    }
    proc = subprocess.Popen([sys.executable, "-c", script], env=env, start_new_session=True)
    deadline = time.time() + timeout
    while time.time() < deadline:
        if len(list(parts.glob("**/*.csv"))) >= n_parts:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the process and its workers, without warning
    proc.wait()


def test_a_killed_sweep_resumes_without_recomputing(duffing, tmp_path):
    log = tmp_path / "computed.log"
    protocol = {"periods": 20, "keep": 4, "log": str(log), "sleep": 0.2}
    values = tuple(0.05 + 0.05 * i for i in range(10))
    script = textwrap.dedent(
        f"""
        import concurrent.futures as cf, sweep_tasks
        from analysis import load_model
        from analysis.sweeps import Sweep, run
        m = load_model("duffing")
        s = Sweep("duffing_c", m, m.default_params(), {{"c": {values!r}}}, sweep_tasks.duffing_section, {protocol!r})
        run(s, workdir={str(tmp_path / "work")!r}, executor=cf.ProcessPoolExecutor(2), progress=False)
        """
    )
    _kill_after(script, tmp_path / "work" / ".parts", 4)
    stored = sorted((tmp_path / "work" / ".parts").glob("*/*.csv"))
    assert 4 <= len(stored) < 10
    done_before = {float(pd.read_csv(p)["c"].iloc[0]) for p in stored}
    log.write_text("")
    resumed = run(
        section_sweep(duffing, protocol, values),
        workdir=tmp_path / "work",
        executor=cf.ProcessPoolExecutor(2),
        progress=False,
    )
    recomputed = {float(line) for line in log.read_text().split()}
    assert not (recomputed & done_before)  # finished points were read back, not recomputed
    assert recomputed | done_before == set(values)
    fresh = run(
        section_sweep(duffing, {**protocol, "sleep": 0.0, "log": ""}, values),
        workdir=tmp_path / "fresh",
        progress=False,
    )
    pd.testing.assert_frame_equal(resumed, fresh)


def test_a_killed_continuation_resumes_to_the_same_table(duffing, tmp_path):
    values = tuple(0.5 + 0.05 * i for i in range(12))
    protocol = {"periods": 5, "sleep": 0.1}

    def make(prot):
        return Continuation(
            "cont",
            duffing,
            duffing.default_params(),
            "w",
            {"up": values, "down": values[::-1]},
            sweep_tasks.duffing_step,
            prot,
        )

    script = textwrap.dedent(
        f"""
        import concurrent.futures as cf, sweep_tasks
        from analysis import load_model
        from analysis.sweeps import Continuation, run
        m = load_model("duffing")
        v = {values!r}
        c = Continuation("cont", m, m.default_params(), "w", {{"up": v, "down": v[::-1]}}, sweep_tasks.duffing_step, {protocol!r})
        run(c, workdir={str(tmp_path / "work")!r}, executor=cf.ProcessPoolExecutor(2), progress=False)
        """
    )
    _kill_after(script, tmp_path / "work" / ".parts", 8)
    assert 8 <= len(list((tmp_path / "work" / ".parts").glob("*/*.csv"))) < 24
    resumed = run(make(protocol), workdir=tmp_path / "work", executor=cf.ProcessPoolExecutor(2), progress=False)
    fresh = run(make(protocol), workdir=tmp_path / "fresh", executor=cf.ThreadPoolExecutor(2), progress=False)
    pd.testing.assert_frame_equal(resumed, fresh)  # bit for bit: the carried state is stored exactly
    assert resumed["sweep"].tolist() == ["up"] * 12 + ["down"] * 12


def test_a_changed_sweep_does_not_reuse_stored_points(duffing, tmp_path):
    a = section_sweep(duffing, {"periods": 10, "keep": 2})
    b = section_sweep(duffing, {"periods": 11, "keep": 2})
    assert a.key() != b.key()


def test_bifurcation_tables_are_tidy():
    raw = pd.DataFrame(
        {
            "c_r2u": [0.0, 0.0, 10.0, 10.0],
            "period": [9, 10, 9, 10],
            "x_b": [0.1, 0.2, 0.3, 0.3],
            "theta": [1, 2, 3, 3],
            "lambda1": [0.2, 0.2, -0.1, -0.1],
            "lambda1_stderr": [0.01] * 4,
            "status": ["ok"] * 4,
            "message": [""] * 4,
        }
    )
    section, per_value = split_bifurcation(raw, "c_r2u")
    assert list(section.columns[:3]) == ["param", "value", "period"]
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


def test_jump_detection_finds_nothing_in_a_smooth_curve():
    assert detect_jumps(synthetic_response()).empty


def test_sidecar_contents(duffing, tmp_path):
    frame = pd.DataFrame({"a": [1.0, 2.0]})
    path = write_table(frame, tmp_path / "t.csv", model=duffing, params={"c": 0.1}, protocol={"periods": 3})
    meta = read_sidecar(path)
    assert meta["parameters"] == {**duffing.default_params(), "c": 0.1}  # the full set
    assert meta["protocol"] == {"periods": 3}
    assert meta["generated_code_sha256"] == duffing.code_hash and len(meta["generated_code_sha256"]) == 64
    assert meta["package_version"] and meta["columns"] == ["a"] and meta["rows"] == 2
    assert pd.read_csv(path)["a"].tolist() == [1.0, 2.0]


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
        "period",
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
    assert section["value"].unique().tolist() == [0.0, 1500.0, 3000.0] and section["period"].tolist()[:4] == [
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
                "--f-start",
                "3.5",
                "--f-stop",
                "3.6",
                "--f-step",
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
    assert (out / "fig3_frequency_response.png").exists()

    assert cli_main(["time-history", "--discard", "5", "--duration", "1", "--out", str(out)]) == 0
    assert list(pd.read_csv(out / "time_history.csv").columns) == ["t", *load_model().state_names]
    assert cli_main(["poincare", "--discard", "5", "--points", "20", "--out", str(out)]) == 0
    assert len(pd.read_csv(out / "poincare_map.csv")) == 20
    assert cli_main(["lyapunov", "--transient", "5", "--periods", "40", "--out", str(out)]) == 0
    assert len(pd.read_csv(out / "lyapunov_spectrum.csv")) == 8
    assert cli_main(["info", "--set", "f=-1"]) == 2  # a clear error, not a traceback


def test_dask_executor_when_installed(duffing, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None) as client:
        frame = run(
            section_sweep(duffing, {"periods": 10, "keep": 2}),
            workdir=tmp_path,
            executor=client.get_executor(),
            progress=False,
        )
    reference = run(
        section_sweep(duffing, {"periods": 10, "keep": 2}),
        workdir=tmp_path / "ref",
        executor=cf.ThreadPoolExecutor(1),
        progress=False,
    )
    pd.testing.assert_frame_equal(frame, reference)


def test_period_detection():
    from analysis.studies import classify, period_of

    k = np.arange(40)
    assert period_of(np.c_[np.cos(np.pi * k), np.ones(40)]) == 2
    assert period_of(np.c_[np.cos(2 * np.pi * k / 3)]) == 3
    assert period_of(np.ones((10, 2))) == 1
    assert period_of(np.c_[np.cos(np.sqrt(2) * k)]) == 0  # quasi-periodic: never repeats
    assert (
        period_of(np.c_[1 + 1e-2 * np.cos(np.pi * k)], rtol=1e-3) == 2
        and period_of(np.c_[1 + 1e-4 * np.cos(np.pi * k)]) == 1
    )
    assert classify(0, 0.2, 0.01) == "chaotic" and classify(2, 0.2, 0.01) == "period-2"
    assert classify(0, 0.01, 0.01) == "quasi-periodic or long period"
