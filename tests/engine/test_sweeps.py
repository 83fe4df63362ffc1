"""analysis.engine.sweeps and the study layer: workers, resume, failures, tidy tables, sidecars, CLI."""

from __future__ import annotations

import concurrent.futures as cf
import logging
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest
import sweep_tasks

from analysis import load_model
from analysis.engine.sweeps import Continuation, PartStore, Sweep, run
from analysis.engine.tables import read_sidecar, write_table

HELPERS = Path(__file__).parents[1] / "helpers"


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


def stored_points(parts: Path) -> dict[str, pd.DataFrame]:
    """Every point in the parts stores under ``parts`` (one store per sweep), by key."""
    found: dict[str, pd.DataFrame] = {}
    for directory in (d for d in parts.glob("*") if d.is_dir()):
        store = PartStore(directory)
        found.update({key: store.read(key) for key in store.keys()})
    return found


def _kill_after(script: str, parts: Path, n_parts: int, timeout: float = 60.0) -> None:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(HELPERS), str(HELPERS.parents[1]), os.environ.get("PYTHONPATH", "")]),
    }
    proc = subprocess.Popen([sys.executable, "-c", script], env=env, start_new_session=True)
    deadline = time.time() + timeout
    while time.time() < deadline:
        if parts.exists() and len(stored_points(parts)) >= n_parts:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the process and its workers, without warning
    proc.wait()


@pytest.mark.slow
def test_a_killed_sweep_resumes_without_recomputing(duffing, tmp_path, caplog):
    log = tmp_path / "computed.log"
    protocol = {"periods": 20, "keep": 4, "log": str(log), "sleep": 0.2}
    values = tuple(0.05 + 0.05 * i for i in range(10))
    script = textwrap.dedent(
        f"""
        import concurrent.futures as cf, sweep_tasks
        from analysis import load_model
        from analysis.engine.sweeps import Sweep, run
        m = load_model("duffing")
        s = Sweep("duffing_c", m, m.default_params(), {{"c": {values!r}}}, sweep_tasks.duffing_section, {protocol!r})
        run(s, workdir={str(tmp_path / "work")!r}, executor=cf.ProcessPoolExecutor(2), progress=False)
        """
    )
    _kill_after(script, tmp_path / "work" / ".parts", 4)
    stored = stored_points(tmp_path / "work" / ".parts")
    assert 4 <= len(stored) < 10
    done_before = {float(frame["c"].iloc[0]) for frame in stored.values()}
    log.write_text("")
    with caplog.at_level(logging.INFO, logger="analysis.sweeps"):
        resumed = run(
            section_sweep(duffing, protocol, values),
            workdir=tmp_path / "work",
            executor=cf.ProcessPoolExecutor(2),
            progress=False,
        )
    assert any(f"resumed: {len(stored)} of 10 points" in r.getMessage() for r in caplog.records)
    recomputed = {float(line) for line in log.read_text().split()}
    assert not (recomputed & done_before)  # finished points were read back, not recomputed
    assert recomputed | done_before == set(values)
    fresh = run(
        section_sweep(duffing, {**protocol, "sleep": 0.0, "log": ""}, values),
        workdir=tmp_path / "fresh",
        progress=False,
    )
    pd.testing.assert_frame_equal(resumed, fresh)


@pytest.mark.slow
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
        from analysis.engine.sweeps import Continuation, run
        m = load_model("duffing")
        v = {values!r}
        c = Continuation("cont", m, m.default_params(), "w", {{"up": v, "down": v[::-1]}}, sweep_tasks.duffing_step, {protocol!r})
        run(c, workdir={str(tmp_path / "work")!r}, executor=cf.ProcessPoolExecutor(2), progress=False)
        """
    )
    _kill_after(script, tmp_path / "work" / ".parts", 8)
    assert 8 <= len(stored_points(tmp_path / "work" / ".parts")) < 24
    resumed = run(make(protocol), workdir=tmp_path / "work", executor=cf.ProcessPoolExecutor(2), progress=False)
    fresh = run(make(protocol), workdir=tmp_path / "fresh", executor=cf.ThreadPoolExecutor(2), progress=False)
    pd.testing.assert_frame_equal(resumed, fresh)  # bit for bit: the carried state is stored exactly
    assert resumed["sweep"].tolist() == ["up"] * 12 + ["down"] * 12


def test_a_changed_sweep_does_not_reuse_stored_points(duffing, tmp_path):
    a = section_sweep(duffing, {"periods": 10, "keep": 2})
    b = section_sweep(duffing, {"periods": 11, "keep": 2})
    assert a.key() != b.key()


def test_points_stored_by_another_release_are_computed_again(duffing, tmp_path, monkeypatch):
    """The parts store is keyed by the package's version: an upgrade whose estimators changed never
    resumes the old release's points into a new table (a Continuation's key too)."""
    import derivation

    sweep = section_sweep(duffing, {"periods": 10, "keep": 2})
    continuation = Continuation("c", duffing, duffing.default_params(), "c", {"up": [0.1]}, sweep_tasks.duffing_step)
    old = run(sweep, workdir=tmp_path, executor=cf.ThreadPoolExecutor(2), progress=False, keep_parts=True)
    before = (sweep.key(), continuation.key())
    monkeypatch.setattr(derivation, "__version__", derivation.__version__ + ".post1")
    assert sweep.key() != before[0] and continuation.key() != before[1]
    new = run(sweep, workdir=tmp_path, executor=cf.ThreadPoolExecutor(2), progress=False, keep_parts=True)
    stores = {p.name: len(PartStore(p).keys()) for p in (tmp_path / ".parts").iterdir()}
    assert stores == {f"duffing_c-{before[0]}": 6, f"duffing_c-{sweep.key()}": 6}  # all 6 points computed again
    pd.testing.assert_frame_equal(old, new)  # the same code: the same table


def test_an_edit_to_the_python_that_computes_a_point_changes_the_key(duffing, tmp_path, monkeypatch, caplog):
    """Within one version, an edit to the task's module or to the engine's Python (an estimator)
    keys a new parts store in the next process; an edit elsewhere (a figure) does not. Within a
    process the key stays that of the code it loaded (its workers compute with that code)."""
    from analysis.engine import sweeps

    module = tmp_path / "edited_tasks.py"
    module.write_text(Path(sweep_tasks.__file__).read_text())
    monkeypatch.syspath_prepend(str(tmp_path))
    import edited_tasks

    def key(*, new_process: bool = True) -> str:
        if new_process:  # what a new process reads
            sweeps._engine_digest.cache_clear()
            sweeps._module_digest.cache_clear()
        return Sweep("s", duffing, duffing.default_params(), {"c": [0.1]}, edited_tasks.duffing_section).key()

    before = key()
    assert key() == before  # the same code: the same store
    module.write_text(module.read_text() + "\n# an edit\n")
    assert key(new_process=False) == before  # this process still computes with the code it loaded
    edited_module = key()
    assert edited_module != before
    digest = sweeps._digest
    monkeypatch.setattr(sweeps, "_digest", lambda path: "edited" if path.name == "lyapunov.py" else digest(path))
    assert key() != edited_module
    monkeypatch.setattr(sweeps, "_digest", lambda path: "edited" if path.name == "plotting.py" else digest(path))
    assert key() == edited_module
    (Path(sweeps.__file__).parent / ".#lyapunov.py").symlink_to("nowhere")  # an editor's lock file
    try:
        assert key() == edited_module
    finally:
        (Path(sweeps.__file__).parent / ".#lyapunov.py").unlink()
    (tmp_path / ".parts" / "duffing_c-0123456789ab").mkdir(parents=True)  # a store under another key
    with caplog.at_level(logging.WARNING, logger="analysis.sweeps"):
        run(section_sweep(duffing, {"periods": 10, "keep": 2}), workdir=tmp_path, executor=cf.ThreadPoolExecutor(1),
            progress=False)  # fmt: skip
    assert any("duffing_c-0123456789ab" in r.getMessage() and "not resumed" in r.getMessage() for r in caplog.records)


def test_sidecar_contents(duffing, tmp_path):
    frame = pd.DataFrame({"a": [1.0, 2.0]})
    path = write_table(frame, tmp_path / "t.csv", model=duffing, params={"c": 0.1}, protocol={"periods": 3})
    meta = read_sidecar(path)
    assert meta["parameters"] == {**duffing.default_params(), "c": 0.1}  # the full set
    assert meta["protocol"] == {"periods": 3}
    assert meta["generated_code_sha256"] == duffing.code_hash and len(meta["generated_code_sha256"]) == 64
    assert meta["package_version"] and [c["name"] for c in meta["columns"]] == ["a"] and meta["rows"] == 2
    assert pd.read_csv(path)["a"].tolist() == [1.0, 2.0]


@pytest.mark.slow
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


@pytest.mark.parametrize("damage", ["truncated", "empty", "altered"])
def test_a_damaged_part_is_named_discarded_and_recomputed(duffing, tmp_path, damage):
    sweep = section_sweep(duffing, {"periods": 10, "keep": 3})
    reference = run(sweep, workdir=tmp_path / "ref", executor=cf.ThreadPoolExecutor(2), progress=False)
    run(sweep, workdir=tmp_path / "w", executor=cf.ThreadPoolExecutor(2), progress=False, keep_parts=True)
    store_dir = next((tmp_path / "w" / ".parts").glob("*"))
    victim = sorted(store_dir.glob("*.part"))[2]
    data = victim.read_bytes()
    victim.write_bytes({"truncated": data[: len(data) - 7], "empty": b"", "altered": data[:-3] + b"xyz"}[damage])
    messages: list[str] = []
    store = PartStore(store_dir, log=messages.append)
    assert len(store.keys()) == len(sweep.points) - 1  # the damaged part's point is not done
    assert len(messages) == 1 and victim.name in messages[0]
    assert victim.with_name(victim.name + ".corrupt").exists() and not victim.exists()
    resumed = run(sweep, workdir=tmp_path / "w", executor=cf.ThreadPoolExecutor(2), progress=False)
    pd.testing.assert_frame_equal(resumed, reference)


def test_points_are_batched_per_worker_call():
    from analysis.engine.sweeps import MAX_BATCH, batch_size

    assert batch_size(10, 2) == 1 and batch_size(1000, 2) == MAX_BATCH and batch_size(160, 2) == 10
