"""--method, --rtol, --atol and --steps-per-period reach the integrator of every study that integrates.

A bad value of each is refused naming the option: tests/test_faults.py.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from analysis.cli import main as cli_main
from analysis.studies import diagnostics

#: short protocols on the Duffing oscillator, per study that takes the solver options
SHORT = {
    "time-history": ["--discard", "5", "--duration", "2"],
    "poincare": ["--discard", "5", "--points", "30"],
    "lyapunov": ["--transient", "5", "--periods", "40"],
    "bifurcation": ["--param", "c", "--start", "0.05", "--stop", "0.5", "--num", "2", "--periods", "20", "--keep", "5"],
    "frequency-response": ["--param", "w", "--start", "0.8", "--stop", "1.2", "--step", "0.4", "--dwell", "6"],
    "timeseries": ["--discard", "5", "--dt", "0.05", "--samples", "3000"],
    "chaos-map": ["--x", "c", "--x-start", "0.05", "--x-stop", "0.2", "--y", "F", "--y-start", "5", "--y-stop", "10"],
}
SHORT["frequency-response"] += ["--measure", "2", "--floor-frequency", "0"]
SHORT["chaos-map"] += ["--x-num", "2", "--y-num", "2", "--periods", "20", "--keep", "8"]
PARALLEL = {"bifurcation", "frequency-response", "chaos-map", "timeseries"}


def _recording(function, calls):
    """``function``, recording the ``solver`` of each call in ``calls``."""

    def wrapper(*args, **kwargs):
        calls.append(kwargs["solver"])
        return function(*args, **kwargs)

    return wrapper


@pytest.mark.parametrize("command", sorted(SHORT))
def test_solver_options_reach_the_tables(command, tmp_path, monkeypatch):
    argv = [command, "--model", "duffing", *SHORT[command], "--method", "tsit5", "--rtol", "3e-6", "--atol", "2e-8"]
    workers = ["--workers", "1"] if command in PARALLEL else []
    sampled_with = []  # timeseries: the solver its sampled motion is integrated with (its tables record the argument)
    monkeypatch.setattr(diagnostics, "time_history", _recording(diagnostics.time_history, sampled_with))
    assert cli_main([*argv, *workers, "--out", str(tmp_path), "-q"]) == 0
    sidecars = [json.loads(p.read_text()) for p in tmp_path.glob("*.json")]
    protocols = [s.get("protocol", {}) for s in sidecars]
    solvers = [p["solver"] for p in protocols if "solver" in p]
    assert solvers, f"no table of {command} records its solver"
    for solver in solvers:
        assert (solver["method"], solver["rtol"], solver["atol"]) == ("tsit5", 3e-6, 2e-8)
    if command == "timeseries":  # the sampled motion and the exact spectrum beside the estimates alike
        exact = [p["exact_spectrum"]["solver"] for p in protocols]
        assert {(s["method"], s["rtol"], s["atol"]) for s in exact} == {("tsit5", 3e-6, 2e-8)}
        assert [(s.method, s.rtol, s.atol) for s in sampled_with] == [("tsit5", 3e-6, 2e-8)]
    if command == "lyapunov":  # the tangent vectors' bound follows the method: Tsit5's default
        assert {p["tangent_test"] for p in protocols} == {1e-3}


def test_rk4_steps_per_period_converge_at_fourth_order(tmp_path):
    """RK4's error against a tight DOP853 run falls 16-fold when --steps-per-period doubles."""
    base = ["time-history", "--model", "duffing", "--discard", "5", "--duration", "2", "-q"]

    def run(name: str, *solver: str) -> np.ndarray:
        assert cli_main([*base, *solver, "--out", str(tmp_path / name)]) == 0
        return pd.read_csv(tmp_path / name / "time_history.csv")[["x", "x_dot"]].to_numpy()

    reference = run("ref", "--method", "dop853", "--rtol", "1e-12", "--atol", "1e-14")
    coarse = np.abs(run("200", "--method", "rk4", "--steps-per-period", "200") - reference).max()
    fine = np.abs(run("400", "--method", "rk4", "--steps-per-period", "400") - reference).max()
    assert 12 < coarse / fine < 22  # 2^4 = 16 (measured: 17.2, then 16.8 from 400 to 800)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--method", "rk4", "--rtol", "1e-9"], "--rtol does not apply to --method rk4: rk4 takes fixed steps"),
        (["--method", "rk4", "--atol", "1e-3"], "--atol does not apply to --method rk4"),
        (["--steps-per-period", "400"], "--steps-per-period does not apply to --method dop853: dop853 chooses its own"),
        (["--method", "tsit5", "--steps-per-period", "50"], "--steps-per-period does not apply to --method tsit5"),
    ],
)
def test_an_option_the_method_does_not_use_is_refused(options, message, tmp_path, capsys):
    argv = ["time-history", "--model", "duffing", "--discard", "5", "--duration", "2", *options]
    assert cli_main([*argv, "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err
    assert not list(tmp_path.glob("time_history*"))  # refused before anything was integrated or written


def test_the_tangent_vectors_bound_is_refused_with_rk4(tmp_path, capsys):
    argv = ["lyapunov", "--model", "duffing", "--transient", "5", "--periods", "40", "--method", "rk4"]
    assert cli_main([*argv, "--tangent-tol", "0.1", "--out", str(tmp_path)]) == 2
    assert "--tangent-tol does not apply to --method rk4: rk4 takes fixed steps" in capsys.readouterr().err
    assert not list(tmp_path.glob("lyapunov*"))
