"""analysis.bench: a smoke test at tiny sizes, so that the benchmark cannot rot, and its parts.

The peers' right-hand sides are printed from the SymPy expressions, the project's C code from
the same expressions by another printer: the two must agree. The peers themselves (numbalsoda,
diffrax) are only installed in the bench session; their tests are skipped elsewhere.
"""

from __future__ import annotations

import json
import math
import types

import numpy as np
import pandas as pd
import pytest

from analysis.bench import run_bench
from analysis.bench.ensemble import agreement, ensemble_work, our_ensemble
from analysis.bench.expressions import JaxPrinter, NumbaPrinter, python_source, symbolic_rhs
from analysis.bench.report import _floor_lines, ratios, throughput_lines
from analysis.bench.steps import FLOOR_VARIANTS
from analysis.bench.work import reference_state
from analysis.engine.model import load_model
from analysis.studies.bifurcation import bifurcation, bifurcation_point


@pytest.fixture(scope="module")
def model():
    return load_model("halfcar")


@pytest.fixture(scope="module")
def rhs_with_free_alpha():
    return symbolic_rhs("halfcar", ("alpha",))


@pytest.mark.slow
def test_bench_runs_at_tiny_sizes(tmp_path):
    result = run_bench(tmp_path, quick=True, standard_map=True, log=lambda _: None)
    table = pd.read_csv(tmp_path / "bench.csv")
    assert {w[:2] for w in table["work"]} == {"a:", "b:", "c:", "d:"}
    ours = table[(table["tool"] == "ours") & table["work"].str.startswith("a:")]
    assert (ours["error_t10"] < 1e-2).all() and (table["wall_s_median"] > 0).all()
    scipy = table[table["tool"].str.startswith("scipy") & table["work"].str.startswith("a:")]
    assert len(scipy) == 2 and (scipy["error_t10"] < 1e-1).all()
    # the hand-written yardstick computes the same right-hand side as the generated code
    cost = pd.read_csv(tmp_path / "bench_rhs_cost.csv")
    assert cost["max_rel_difference"].max() < 1e-12
    ensemble = pd.read_csv(tmp_path / "bench_ensemble.csv")
    assert ensemble["tool"].iloc[0] == "ours" and (ensemble["wall_s"] > 0).all()
    assert list(ensemble["tool"][:2]) == ["ours", "ours"] and "settled" in ensemble["method"].iloc[1]
    assert (ensemble["alphas"] == 5).all() and (ensemble["periods"] == 20).all()
    # the ratio is of the unrounded times; the table rounds each to its precision
    np.testing.assert_allclose(ensemble["wall_vs_ours"], ensemble["wall_s"] / ensemble["wall_s"].iloc[0], rtol=2e-2)
    throughput = pd.read_csv(tmp_path / "bench_throughput.csv")
    assert {w[:2] for w in throughput["work"]} == {"f:", "g:", "h:"}
    assert set(throughput.loc[throughput["work"].str.startswith("h:"), "setting"]) == {"halfcar", "halfcar_contact"}
    chaos_map = throughput[throughput["work"].str.startswith("g:")]
    assert (chaos_map["points_per_s"] > 0).all()
    full = chaos_map["setting"] == "the 3 x 2 map in full, 2 workers"  # --standard-map, shrunk
    assert full.sum() == 1 and chaos_map.loc[full, "points"].item() == 6 and (chaos_map.loc[~full, "points"] == 4).all()
    assert chaos_map.loc[full, "standard_map_projected_s"].isna().all()  # measured, not projected
    assert (chaos_map["setting"] == "2 workers, every period integrated (settle=None)").sum() == 1
    # settled orbits against every period integrated, on the 2 x 2 map's periodic points
    settle = pd.read_csv(tmp_path / "bench_settle.csv").set_index("setting")
    assert settle.loc["lambda1", "points"] >= 1
    amplitudes = settle.drop(index="lambda1")
    assert len(amplitudes) == 4 and (amplitudes["settled_vs_integrated_max"] < 1e-5).all()
    assert "settled orbits taken against every period integrated" in result["summary"]
    assert (tmp_path / "work_precision.png").stat().st_size > 10_000
    assert "speedup" in result["summary"] and "Ensemble" in result["summary"]
    assert "measured / target" in result["summary"]
    steps = pd.read_csv(tmp_path / "bench_steps.csv")
    assert set(steps["setting"]) == {"rtol=1e-07", "rtol=1e-08", "rtol=1e-07 singular"}
    assert "Where the steps go" in result["summary"]
    # the smooth floor: linear springs (no singular crossing) need fewer evaluations than the model's exponents
    floor = pd.read_csv(tmp_path / "bench_floor.csv").set_index("variant")["rhs_evaluations"]
    assert floor.iloc[2] < floor.iloc[1] < floor.iloc[0]
    assert "The smooth floor" in result["summary"]
    # every column of every bench table is described, with a unit
    for sidecar in tmp_path.glob("bench*.json"):
        for column in json.loads(sidecar.read_text())["columns"]:
            assert column["unit"] and column["description"], (sidecar.name, column["name"])


def _random_states(n: int, seed: int = 3) -> np.ndarray:
    """States near the static equilibrium, velocities of both signs (both damper branches)."""
    rng = np.random.default_rng(seed)
    return np.hstack([rng.normal(0, 0.02, (n, 4)), rng.normal(0, 0.5, (n, 4))])


@pytest.mark.parametrize("alpha", [math.pi / 9, 2.5])
def test_numba_source_is_the_generated_rhs(model, rhs_with_free_alpha, alpha):
    """The numba peer's printed RHS, run as plain Python, equals the C code at random points."""
    namespace = {"math": math}
    exec(python_source(rhs_with_free_alpha, NumbaPrinter(), "rhs", style="pointers"), namespace)
    p = model.params(alpha=alpha)
    for t, y in zip(np.linspace(0.0, 1.0, 40), _random_states(40)):
        du = np.empty(8)
        namespace["rhs"](t, y, du, [alpha])
        np.testing.assert_allclose(du, model.rhs(t, y, p), rtol=1e-12, atol=1e-10)


def test_jax_source_is_the_generated_rhs(model, rhs_with_free_alpha):
    """The diffrax peer's printed vector field, run on NumPy in JAX's place, equals the C code."""
    stand_in = types.SimpleNamespace(numpy=np)
    namespace = {"jax": stand_in}
    exec(python_source(rhs_with_free_alpha, JaxPrinter(), "vf", style="vector"), namespace)
    alpha = 1.1
    p = model.params(alpha=alpha)
    for t, y in zip(np.linspace(0.0, 1.0, 40), _random_states(40, seed=5)):
        np.testing.assert_allclose(namespace["vf"](t, y, (alpha,)), model.rhs(t, y, p), rtol=1e-12, atol=1e-10)


def test_unknown_free_parameter_is_named(rhs_with_free_alpha):
    with pytest.raises(ValueError, match="beta"):
        symbolic_rhs("halfcar", ("beta",))
    with pytest.raises(ValueError, match="style"):
        python_source(rhs_with_free_alpha, NumbaPrinter(), "rhs", style="columns")


def test_our_ensemble_is_one_integration_per_alpha_in_order(model):
    """The sweep engine's states, reshaped [alpha, k, state], are each alpha's own integration."""
    work = ensemble_work(model, n_alphas=3, periods=12, keep=4)
    states, _, _ = our_ensemble(model, work)
    assert states.shape == (3, 4, 8)
    np.testing.assert_allclose(work.alphas, [0.0, math.pi, 2 * math.pi], rtol=1e-11)
    protocol = bifurcation(model, None, "alpha", work.alphas, periods=12, keep=4, lyapunov=False).protocol
    for alpha, block in zip(work.alphas, states):
        alone = bifurcation_point(model, model.params(alpha=alpha), protocol)
        np.testing.assert_array_equal(block, alone[list(model.state_names)].to_numpy())
    assert np.abs(states[0] - states[1]).max() > 1e-3  # alpha = 0 and pi: different motions


def test_agreement_counts_period1_alphas_and_the_differences():
    orbit = np.array([0.5, -1.0, 2.0])
    period1 = np.tile(orbit, (6, 1))
    period2 = np.tile(np.vstack([orbit, -orbit]), (3, 1))
    ours = np.stack([period1, period2, period1])
    theirs = ours.copy()
    theirs[2, -1, 2] += 0.01  # 0.5 % of that coordinate's largest |value|, 2.0
    result = agreement(ours, theirs, [0.0, 1.0, math.pi / 2])
    assert result["period1_alphas"] == 2 and result["agree_at_period1"] == 1
    assert result["max_rel_diff_last"] == pytest.approx(0.005)
    assert result["disagree_deg"] == "90" and result["our_drift_at_disagree"] == 0.0
    assert result["same_period_n"] == 2  # the perturbed one is no longer period-1 at 1e-3


def test_ratios_pick_our_fastest_setting_at_equal_or_better_error():
    def row(work, tool, setting, error, seconds):
        return {
            "work": work,
            "tool": tool,
            "method": "m",
            "setting": setting,
            "error_t10": error,
            "wall_s_median": seconds,
        }

    a, b = "a: 10 s trajectory", "b: 400 s run"
    table = pd.DataFrame(
        [
            row(a, "ours", "loose", 1e-4, 1.0),
            row(a, "ours", "tight", 1e-7, 3.0),
            row(a, "ours", "tighter but slow", 1e-8, 9.0),
            row(a, "peer", "x", 1e-6, 30.0),  # only 'tight' and the slower one are as good
            row(a, "peer", "y", 1e-9, 1.0),  # better than all of ours: no ratio
            row(b, "ours", "tight", 1e-7, 40.0),
            row(b, "peer", "x", 1e-6, 100.0),
        ]
    )
    result = ratios(table)
    assert list(result["work"]) == [a, b]
    assert list(result["ours"]) == ["m tight", "m tight"]
    np.testing.assert_allclose(result["speedup"], [10.0, 2.5])


def test_the_400s_target_takes_our_fastest_run_at_the_target_error():
    def row(tool, setting, error, seconds):
        return {
            "work": "b: 400 s run",
            "tool": tool,
            "method": "m",
            "setting": setting,
            "error_t10": error,
            "wall_s_median": seconds,
        }

    runs = pd.DataFrame(
        [
            row("ours", "too loose", 2e-6, 0.01),  # fastest, but above 1e-6
            row("ours", "just", 9e-7, 0.08),
            row("ours", "tight", 1e-8, 0.12),
            row("peer", "faster peer", 1e-7, 0.05),  # a peer's row is not ours
        ]
    )
    throughput = pd.DataFrame({"work": ["f: x"], "setting": ["s"], "points": [1], "wall_s": [1.0]})

    def target_lines(table):
        return [x for x in throughput_lines(throughput, table) if "error <= 1e-06" in x]

    (line,) = target_lines(runs)
    assert "m just" in line and "0.08 s" in line and "**2.00**" in line
    assert target_lines(runs.iloc[[0, 3]]) == []
    # without the throughput rows (a bench run without (f)-(h)) the target still has its table
    lines = throughput_lines(throughput.iloc[:0], runs)
    assert lines[1].startswith("| target |") and "m just" in lines[-1]


def test_numbalsoda_reaches_the_reference(model):
    pytest.importorskip("numbalsoda")
    from analysis.bench.peers import load_peers

    p = model.default_params()
    (peer,) = load_peers(
        ["numbalsoda"], "halfcar", p["alpha"], rtols=(1e-10,), scipy_rtols=(), long_rtol=None, log=print
    )
    y, _ = peer.methods[0].run(1e-10, 10.0)
    np.testing.assert_allclose(y, reference_state(model, p), atol=1e-5)


def test_diffrax_reaches_the_reference(model):
    pytest.importorskip("diffrax")
    from analysis.bench.peers import load_peers

    p = model.default_params()
    (peer,) = load_peers(["diffrax"], "halfcar", p["alpha"], rtols=(1e-10,), scipy_rtols=(), long_rtol=None, log=print)
    ref = reference_state(model, p)
    for method in peer.methods:
        y, _ = method.run(1e-10, 10.0)
        np.testing.assert_allclose(y, ref, atol=1e-5, err_msg=method.method)


def test_step_attribution_accounts_for_every_step_of_the_window(model):
    """The charged steps tile the logged window, and add up to the integrator's own counters."""
    from analysis.bench.steps import AWAY, step_attribution
    from analysis.engine.integrate import STEP_KINDS, initial_state, run_segment
    from analysis.engine.solver import Solver

    p, solver, periods = model.default_params(), Solver(rtol=1e-7, atol=1e-9), 20
    table = step_attribution(model, p, solver, transient_periods=10, periods=periods)
    assert list(table["surface"]) == [s["name"] for s in model.entry["switches"]] + [AWAY]
    # the accepted steps cover the window exactly once
    assert table["time_share"].sum() == pytest.approx(1.0, abs=1e-9)
    # the integrator's own counters over the same window (C keeps them apart from the log)
    period, w = model.forcing_period(p), model.work(p)
    first = run_segment(model, w, 0.0, initial_state(model, None), 10 * period, solver, period=period)
    seg = run_segment(model, w, first.t, first.y, 30 * period, solver, period=period, h=first.h, step_log=10**5)
    flips = int(np.sum(seg.steps[:, 2] == STEP_KINDS.index("flipped")))  # redone, but not in n_rejected
    assert table["accepted_per_period"].sum() * periods == pytest.approx(seg.n_accepted, abs=1e-6)
    assert table["rejected_per_period"].sum() * periods == pytest.approx(seg.n_rejected + flips, abs=1e-6)
    assert table["attempted_share"].sum() == pytest.approx(1.0)
    # springs are landed on and cost steps; a damper's branch is cut, about one step per crossing
    springs, dampers = table[table["kind"] == "spring"], table[table["kind"] == "damper"]
    assert (springs["excess_accepted_per_period"] > 2 * springs["crossings_per_period"]).all()
    assert (dampers["excess_accepted_per_period"] < 1.5 * dampers["crossings_per_period"]).all()


def test_step_attribution_of_a_smooth_model_charges_nothing_to_crossings():
    from analysis.bench.steps import step_attribution
    from analysis.engine.solver import Solver

    duffing = load_model("duffing")
    table = step_attribution(duffing, duffing.default_params(), Solver(), transient_periods=2, periods=5)
    assert len(table) == 1 and table["attempted_share"].item() == 1.0
    assert table["excess_accepted_per_period"].item() == 0.0 and table["time_share"].item() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="periods=0"):
        step_attribution(duffing, duffing.default_params(), Solver(), periods=0)


def test_every_integrator_lever_has_a_bench_row():
    """Each lever of the integrator is switched off in bench_levers.csv (so what it gains is measured)."""
    from analysis.bench.ours import INTEGRATOR_LEVERS
    from analysis.engine.integrate import LEVERS

    assert set(INTEGRATOR_LEVERS) == set(LEVERS)


def test_levers_table_times_round_robin_each_run_under_its_own_levers(monkeypatch, model):
    """bench_levers: round r times every configuration once, and each run sees its configuration's levers."""
    import analysis.bench.ours as ours
    from analysis.engine.integrate import LEVERS

    calls = []

    def fake_run_segment(m, w, t0, y0, t_end, solver, *, period):
        calls.append((solver.events, tuple(sorted(LEVERS.items())), t_end))
        return types.SimpleNamespace(n_rhs=len(calls), y=np.zeros(m.n_state))

    monkeypatch.setattr(ours, "run_segment", fake_run_segment)
    monkeypatch.setattr(ours, "_rebuilt_variants", lambda m: [])
    p = model.default_params()
    table = ours.bench_levers(model, p, np.zeros(model.n_state), repeats=3, t_error=1.0)
    n = 2 + len(ours.INTEGRATOR_LEVERS)  # all on, events off, one row per integrator lever
    expected = [(True, tuple(sorted(LEVERS.items())))] * 2
    expected[1] = (False, expected[0][1])
    expected += [(True, tuple(sorted({**LEVERS, lever: 0}.items()))) for lever in ours.INTEGRATOR_LEVERS]
    long_run = ours.LONG_PERIODS * model.forcing_period(p)
    timed, error_runs = calls[: 3 * n], calls[3 * n :]
    assert [c[:2] for c in timed] == expected * 3 and {c[2] for c in timed} == {long_run}
    assert [c[:2] for c in error_runs] == expected and {c[2] for c in error_runs} == {1.0}
    assert table["lever"].tolist()[:2] == ["all on (default)", "switching surfaces not located (events off)"]
    assert table["rhs_evaluations"].tolist() == [2 * n + i + 1 for i in range(n)]  # each from its last timed run
    assert table["slowdown_vs_default"].iloc[0] == 1.0


def test_the_smooth_floor_in_time_is_its_evaluations_at_our_run_s_cost_per_evaluation():
    floor = pd.DataFrame(
        {
            "variant": [v for v, _, _ in FLOOR_VARIANTS],
            "setting": "rtol=1e-07",
            "run_accepted_per_period": [65.0, 42.0, 25.0],
        }
    ).assign(run_rejected_per_period=[20.0, 12.0, 2.0], rhs_evaluations=[1.5e6, 1.0e6, 0.5e6])
    ours = {
        "work": "b: 400 s run",
        "tool": "ours",
        "method": "DOP853 (events, singular terms)",
        "setting": "rtol=1e-07",
    }
    table = pd.DataFrame([{**ours, "wall_s_median": 0.1, "rhs_evaluations": 1.0e6}])
    text = "\n".join(_floor_lines(floor, table))
    assert "cost 3.00x the linear car's evaluations (2.00x with the singular terms)" in text
    assert "(100 ns, the build with frozen exponents: 100 ms), the linear car's evaluations would take 50 ms" in text
    assert "no time for the floor" in "\n".join(_floor_lines(floor, table.assign(setting="rtol=1e-08")))
