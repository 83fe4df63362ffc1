"""Fault injection across the layers: each fault of docs/reliability.md, injected, and its outcome.

Processes are killed (the main process with SIGKILL and SIGTERM, a worker with SIGKILL), parts
and cached modules damaged, directories made unwritable, the compiler removed, the generated C
edited between an interrupted run and its resume, two runs pointed at one directory. Every
case asserts what the program does: the error it says (one or two lines, no traceback, the exit
status), what it keeps, and that the same command then resumes to the table an uninterrupted
run writes. Protocols are tiny (the Duffing oscillator, a few points); the cases that need
processes to run for seconds are marked slow.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import json
import logging
import math
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import sweep_tasks

from analysis import load_model, poincare, simulate
from analysis.cli import REPORT_BUG
from analysis.cli import main as cli_main
from analysis.engine import build as build_module
from analysis.engine.build import LockBusy, exclusive_lock
from analysis.engine.integrate import IntegrationError, OutputTooLargeError
from analysis.engine.lyapunov import lyapunov_spectrum
from analysis.engine.model import Model
from analysis.engine.sweeps import LOCK_NAME, PartStore, Sweep, run
from analysis.engine.workers import process_pool
from analysis.studies.bifurcation import SWEEP_SOLVER, bifurcation, bifurcation_study
from analysis.studies.chaos_map import chaos_map
from analysis.studies.frequency_response import Dwell, frequency_response

ROOT = Path(__file__).resolve().parents[1]
HELPERS = ROOT / "tests" / "helpers"
ENV = {
    **os.environ,
    "PYTHONPATH": os.pathsep.join([str(HELPERS), str(ROOT), os.environ.get("PYTHONPATH", "")]),
    "COLUMNS": "200",
}
#: a Duffing bifurcation sweep slow enough to be interrupted (about 0.25 s per point)
SLOW_SWEEP = [
    "bifurcation", "--model", "duffing", "--param", "c", "--start", "0.1", "--stop", "0.3",
    "--num", "16", "--periods", "10000", "--keep", "10", "--no-lyapunov", "--workers", "2",
]  # fmt: skip


@pytest.fixture(scope="module")
def duffing():
    return load_model("duffing")


def halfcar_cli(*argv: str, env: dict[str, str] | None = None, **kwargs) -> subprocess.CompletedProcess[str]:
    """``halfcar ARGV`` in a new process: exit status, stdout, stderr."""
    return subprocess.run(
        [sys.executable, "-m", "analysis", *argv], env=env or ENV, capture_output=True, text=True, timeout=300, **kwargs
    )


def error_lines(stderr: str) -> list[str]:
    """The lines that report the error (not the log of what ran)."""
    return [line for line in stderr.splitlines() if ": error: " in line or "internal error" in line or "bug" in line]


def assert_one_error(stderr: str, command: str, *needles: str) -> None:
    """One error line ``halfcar <command>: error: ...`` containing every needle, and no traceback."""
    assert "Traceback" not in stderr, stderr
    lines = error_lines(stderr)
    assert len(lines) == 1 and lines[0].startswith(f"halfcar {command}: error: "), stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


def children(pid: int) -> list[int]:
    """The pids whose parent is ``pid`` (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie does not: it waits only to be reaped)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def wait_for(condition, timeout: float = 60.0, what: str = "") -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def stored(workdir: Path) -> int:
    """Points in the parts stores under ``workdir/.parts``."""
    parts = workdir / ".parts"
    return sum(len(PartStore(d).keys()) for d in parts.glob("*") if d.is_dir()) if parts.exists() else 0


def without_dac_override() -> None:
    """In a child about to exec: drop root's right to write where the permission bits say no."""
    if os.geteuid() == 0:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        for capability in (1, 2):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH
            libc.prctl(24, capability, 0, 0, 0)  # PR_CAPBSET_DROP: gone after exec


def interruptible_cli(argv: list[str]) -> subprocess.Popen:
    """``python -m analysis *argv`` in a child that takes Ctrl-C (stderr piped, as text)."""
    return subprocess.Popen(
        [sys.executable, "-m", "analysis", *argv],
        env=ENV,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=with_default_ctrl_c,
    )


def with_default_ctrl_c() -> None:
    """In a child about to exec: Ctrl-C's default action, even when pytest itself runs in the
    background of a non-interactive shell (``pytest &``), whose jobs ignore SIGINT, as do the
    programs they start."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


# -- killed processes ------------------------------------------------------------------


@pytest.mark.slow
def test_main_process_killed_workers_exit_and_the_run_resumes(duffing, tmp_path):
    """SIGKILL of the main process: its workers are gone within seconds; the resume recomputes nothing stored."""
    log = tmp_path / "computed.log"
    protocol = {"periods": 20, "keep": 4, "log": str(log), "sleep": 0.3}
    values = tuple(round(0.05 + 0.05 * i, 6) for i in range(12))
    script = textwrap.dedent(
        f"""
        import sweep_tasks
        from analysis import load_model
        from analysis.engine.sweeps import Sweep, run
        m = load_model("duffing")
        s = Sweep("duffing_c", m, m.default_params(), {{"c": {values!r}}}, sweep_tasks.duffing_section, {protocol!r})
        run(s, workdir={str(tmp_path / "work")!r}, progress=False)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script], env=ENV)
    wait_for(lambda: stored(tmp_path / "work") >= 2, what="two stored points")
    workers = children(proc.pid)
    assert workers, "the sweep runs on worker processes"
    proc.send_signal(signal.SIGKILL)  # the main process only: the workers are not told
    proc.wait()
    killed = time.monotonic()
    wait_for(lambda: not any(alive(w) for w in workers), timeout=5.0, what="the orphaned workers to exit")
    assert time.monotonic() - killed < 5.0
    done_before = stored(tmp_path / "work")
    log.write_text("")
    sweep = Sweep("duffing_c", duffing, duffing.default_params(), {"c": values}, sweep_tasks.duffing_section, protocol)
    resumed = run(sweep, workdir=tmp_path / "work", executor=cf.ThreadPoolExecutor(2), progress=False)
    assert len(log.read_text().split()) == len(values) - done_before  # the stored points were read back
    fresh_sweep = Sweep(
        "duffing_c",
        duffing,
        duffing.default_params(),
        {"c": values},
        sweep_tasks.duffing_section,
        {**protocol, "sleep": 0},
    )
    fresh = run(fresh_sweep, workdir=tmp_path / "fresh", executor=cf.ThreadPoolExecutor(2), progress=False)
    pd.testing.assert_frame_equal(resumed, fresh)


def test_a_study_interrupted_while_drawing_its_figure_resumes_with_every_point(duffing, tmp_path, monkeypatch, caplog):
    """The sweep's table is written, then Ctrl-C arrives in the figure: the parts store is still
    there, and the same study reads every point back instead of computing it again."""
    from analysis.studies import bifurcation as study

    window = {"param": "w", "values": (1.0, 1.1, 1.2), "periods": 30, "keep": 10, "settle": None}

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(study, "bifurcation_figure", interrupted)
    with pytest.raises(KeyboardInterrupt), cf.ThreadPoolExecutor(1) as pool:
        bifurcation_study(duffing, None, tmp_path, **window, executor=pool, progress=False)
    assert (tmp_path / "bifurcation_w.csv").exists() and stored(tmp_path) == 3
    monkeypatch.undo()
    with caplog.at_level(logging.INFO, logger="analysis.sweeps"), cf.ThreadPoolExecutor(1) as pool:
        resumed = bifurcation_study(duffing, None, tmp_path, **window, executor=pool, progress=False)
    assert any("resumed: 3 of 3 points" in r.getMessage() for r in caplog.records)
    assert stored(tmp_path) == 0  # the study completed: its store is removed
    with cf.ThreadPoolExecutor(1) as pool:
        fresh = bifurcation_study(duffing, None, tmp_path / "fresh", **window, executor=pool, progress=False)
    pd.testing.assert_frame_equal(resumed.data["section"], fresh.data["section"])


@pytest.mark.slow
def test_a_killed_worker_is_a_clear_error_and_the_same_command_resumes(tmp_path):
    out = tmp_path / "out"
    argv = [*SLOW_SWEEP, "--out", str(out), "--quiet"]
    proc = subprocess.Popen([sys.executable, "-m", "analysis", *argv], env=ENV, stderr=subprocess.PIPE, text=True)
    wait_for(lambda: stored(out) >= 2, what="two stored points")
    os.kill(children(proc.pid)[0], signal.SIGKILL)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 1
    assert_one_error(stderr, "bifurcation", "a worker process died", "finished points are kept", "same command resumes")
    kept = stored(out)
    assert kept >= 2
    again = halfcar_cli(*argv)
    assert again.returncode == 0, again.stderr
    table = pd.read_csv(out / "lyapunov_c.csv")
    assert len(table) == 16 and (table["status"] == "ok").all()
    assert not (out / ".parts").exists() or stored(out) == 0  # the store is removed once the table is written


@pytest.mark.slow
@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_sigterm_and_ctrl_c_keep_the_finished_points(tmp_path, sig, status):
    out = tmp_path / "out"
    argv = [*SLOW_SWEEP, "--out", str(out), "--quiet"]
    proc = interruptible_cli(argv)
    wait_for(lambda: stored(out) >= 2, what="two stored points")
    workers = children(proc.pid)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr and "finished points are kept, the same command resumes" in stderr
    wait_for(lambda: not any(alive(w) for w in workers), timeout=5.0, what="the workers to exit")
    assert stored(out) >= 2
    again = halfcar_cli(*argv)
    assert again.returncode == 0, again.stderr
    assert len(pd.read_csv(out / "lyapunov_c.csv")) == 16


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of ``pid`` so far (from /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.slow
@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_sigterm_and_ctrl_c_end_one_long_integration_at_once(tmp_path, sig, status):
    """A study that runs one long C call in the main process (a transient of 3 million periods,
    minutes of integration) stops at the integrator's next step, not when the call returns."""
    argv = ["time-history", "--discard", "3000000", "--duration", "1", "--out", str(tmp_path), "-q"]
    proc = interruptible_cli(argv)
    try:
        # the whole of a short run (imports, integration, table, figure) takes under 2.5 s of CPU
        wait_for(lambda: cpu_seconds(proc.pid) > 5.0, timeout=60, what="the integration to be under way")
        proc.send_signal(sig)
        sent = time.monotonic()
        _, stderr = proc.communicate(timeout=30)  # it took minutes, until the call returned
        assert time.monotonic() - sent < 5.0
    finally:
        proc.kill()
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr and ("interrupted" in stderr or "terminated (SIGTERM)" in stderr)
    assert not list(tmp_path.glob("time_history*"))


def test_pool_workers_ignore_ctrl_c_and_die_with_the_block():
    """The pool's workers leave SIGINT to the main process; an exception in the block ends them at once."""
    with pytest.raises(RuntimeError, match="boom"):
        with process_pool(2) as pool:
            pool.submit(time.sleep, 0.01).result()
            workers = list(pool._processes.values())
            assert all(p.is_alive() for p in workers)
            os.kill(workers[0].pid, signal.SIGINT)  # ignored by the worker
            time.sleep(0.2)
            assert workers[0].is_alive()
            pool.submit(time.sleep, 30)
            started = time.monotonic()
            raise RuntimeError("boom")
    # Read from /proc, not Process.is_alive(): the pool's manager thread may be reaping the same
    # child at that moment, and multiprocessing then reports it alive for an instant.
    wait_for(lambda: not any(alive(p.pid) for p in workers), timeout=5.0, what="the killed workers to exit")
    assert time.monotonic() - started < 5


@pytest.mark.parametrize("pooled", [True, False])
def test_a_failed_job_beside_others_raises_after_they_have_written(tmp_path, pooled):
    """The studies of one run go beside the sweeps as jobs: one that fails loses none of the others."""
    from analysis.engine.workers import gather, run_beside

    with process_pool(2) if pooled else contextlib.nullcontext() as pool:
        jobs = [
            run_beside(pool, sweep_tasks.fail_now, "a study failed"),
            run_beside(pool, sweep_tasks.write_later, tmp_path / "slow.txt", 0.5),
        ]
        with pytest.raises(ValueError, match="a study failed"):
            gather(jobs)
        assert (tmp_path / "slow.txt").read_text() == "done"  # finished before the failure was raised
        assert gather(jobs[1:]) == ["slow.txt"]


def test_a_job_that_fails_integrating_or_unpicklably_leaves_the_others_running(tmp_path):
    """IntegrationError comes back with its time and state; an exception pickle cannot rebuild comes back
    as a RuntimeError naming it (unpickling it would have broken the pool and every job in it)."""
    from analysis.engine.workers import gather, run_beside

    with process_pool(2) as pool:
        jobs = [
            run_beside(pool, sweep_tasks.fail_integration, 1.5),
            run_beside(pool, sweep_tasks.fail_unpicklable),
            run_beside(pool, sweep_tasks.write_later, tmp_path / "slow.txt", 0.5),
        ]
        with pytest.raises(IntegrationError, match=r"failed at t = 1\.5") as caught:
            gather(jobs)
        assert caught.value.t == 1.5 and caught.value.state == {"x": 1.0}
        with pytest.raises(RuntimeError, match="Unpicklable: no way back"):
            gather(jobs[1:2])
        assert gather(jobs[2:]) == ["slow.txt"]


def test_failed_jobs_come_back_whole_with_dasks_exception_reducer(tmp_path):
    """Importing ``distributed`` installs tblib's reducer for every exception (traceback and context
    included): the same three jobs, in a fresh process where it is installed before the pool forks."""
    pytest.importorskip("distributed")
    script = textwrap.dedent(f"""
        import pathlib
        import distributed  # noqa: F401
        import sweep_tasks
        from analysis.engine.workers import gather, process_pool, run_beside
        with process_pool(2) as pool:
            jobs = [run_beside(pool, sweep_tasks.fail_integration, 1.5), run_beside(pool, sweep_tasks.fail_unpicklable),
                    run_beside(pool, sweep_tasks.write_later, pathlib.Path({str(tmp_path / "slow.txt")!r}), 0.5)]
            for job in jobs:
                try:
                    print(gather([job]))
                except Exception as exc:
                    print(type(exc).__name__, exc)
        """)
    done = subprocess.run([sys.executable, "-c", script], env=ENV, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [
        "IntegrationError failed at t = 1.5",
        "RuntimeError Unpicklable: no way back",
        "['slow.txt']",
    ]


def test_a_job_whose_worker_dies_is_worker_lost():
    from analysis.engine.workers import WorkerLost, gather, run_beside

    with process_pool(1) as pool:
        with pytest.raises(WorkerLost, match="a worker process died while running a study"):
            gather([run_beside(pool, sweep_tasks.die)])


# -- damaged parts, damaged modules, unwritable places -----------------------------------


@pytest.mark.parametrize("damage", ["truncated", "empty", "altered"])
def test_damaged_parts_are_named_moved_aside_and_recomputed(duffing, tmp_path, caplog, damage):
    sweep = Sweep(
        "duffing_c", duffing, duffing.default_params(), {"c": (0.1, 0.2, 0.3)}, sweep_tasks.duffing_section,
        {"periods": 10, "keep": 3},
    )  # fmt: skip
    whole = run(sweep, workdir=tmp_path, executor=cf.ThreadPoolExecutor(2), progress=False, keep_parts=True)
    part = sorted((tmp_path / ".parts").glob("*/*.part"))[0]
    data = part.read_bytes()
    part.write_bytes({"truncated": data[: len(data) // 2], "empty": b"", "altered": data[:-1] + b"\x00"}[damage])
    with caplog.at_level(logging.WARNING, logger="analysis.sweeps"):
        again = run(sweep, workdir=tmp_path, executor=cf.ThreadPoolExecutor(2), progress=False, keep_parts=True)
    assert any(part.name in r.getMessage() and "computed again" in r.getMessage() for r in caplog.records)
    assert part.with_name(part.name + ".corrupt").exists()
    pd.testing.assert_frame_equal(again, whole)


TINY_C = "int answer(void) { return 42; }\n"


def _build_in_new_process(cache: Path) -> subprocess.CompletedProcess[str]:
    script = (
        "from analysis.engine.build import build; "
        f"b = build('faulty', {{}}, {TINY_C!r}, 'int answer(void);', directory=__import__('pathlib').Path({str(cache)!r})); "
        "print(b.compiled, b.lib.answer())"
    )
    return subprocess.run([sys.executable, "-c", script], env=ENV, capture_output=True, text=True, timeout=120)


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["truncated", "random bytes", "empty"])
def test_a_damaged_cached_module_is_rebuilt_not_loaded(tmp_path, damage):
    first = _build_in_new_process(tmp_path)
    assert first.returncode == 0 and first.stdout.split() == ["True", "42"], first.stderr
    (module,) = [p for p in tmp_path.iterdir() if p.suffix == ".so"]
    size = module.stat().st_size
    content = {"truncated": module.read_bytes()[: size // 3], "random bytes": os.urandom(size), "empty": b""}[damage]
    module.write_bytes(content)
    again = _build_in_new_process(tmp_path)
    assert again.returncode == 0, again.stderr  # not a bus error, a segfault or an ImportError
    assert again.stdout.split() == ["True", "42"]  # rebuilt
    assert "does not match its checksum" in again.stderr and "rebuilding" in again.stderr
    marker = json.loads(next(tmp_path.glob("*.ready")).read_text())
    assert marker["sha256"] == build_module.file_sha256(module)


@pytest.mark.slow
def test_an_unwritable_cache_is_one_error_naming_the_variable(tmp_path):
    cache = tmp_path / "cache"
    cache.mkdir()
    cache.chmod(0o555)
    env = {**ENV, "HALFCAR_CACHE_DIR": str(cache)}
    result = halfcar_cli("build", "duffing", env=env, preexec_fn=without_dac_override)
    assert result.returncode == 1
    assert_one_error(result.stderr, "build", f"the build cache {cache} is not writable", "HALFCAR_CACHE_DIR")


@pytest.mark.slow
@pytest.mark.parametrize("where", ["read-only directory", "inside a read-only directory", "a file"])
def test_an_unwritable_out_is_one_error(tmp_path, where):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    (tmp_path / "file").write_text("")
    out = {"read-only directory": locked, "inside a read-only directory": locked / "x", "a file": tmp_path / "file"}
    argv = ["poincare", "--model", "duffing", "--discard", "1", "--points", "3", "--out", str(out[where])]
    result = halfcar_cli(*argv, preexec_fn=without_dac_override)
    if where == "a file":
        assert result.returncode == 2
        assert_one_error(result.stderr, "poincare", "is a file, not a directory")
    else:
        assert result.returncode == 1
        assert_one_error(result.stderr, "poincare", f"--out {out[where]} cannot be written", "Permission denied")


@pytest.mark.slow
@pytest.mark.parametrize("how", ["CC=/nonexistent", "PATH without a compiler"])
def test_no_compiler_is_one_error_saying_what_to_install(tmp_path, how):
    env = {**ENV, "HALFCAR_CACHE_DIR": str(tmp_path / "cache")}  # nothing cached: a build is needed
    if how == "CC=/nonexistent":
        env["CC"] = "/nonexistent"
    else:
        env["PATH"] = str(Path(sys.executable).parent)
        env["CC"] = "cc"
    result = halfcar_cli("build", "duffing", env=env)
    assert result.returncode == 1
    assert_one_error(result.stderr, "build", "no C compiler found", "apt-get install gcc")


# -- two runs into one directory -----------------------------------------------------------


@pytest.mark.slow
def test_a_second_run_into_the_same_out_fails_clearly_and_the_first_completes(tmp_path):
    out = tmp_path / "out"
    argv = [*SLOW_SWEEP, "--out", str(out), "--quiet"]
    argv[argv.index("--periods") + 1] = "60000"  # about 1.5 s a point: the first run outlasts the second's start
    first = subprocess.Popen([sys.executable, "-m", "analysis", *argv], env=ENV, stderr=subprocess.PIPE, text=True)
    wait_for(lambda: stored(out) >= 1, what="the first run's first point")
    second = halfcar_cli(*argv)
    assert second.returncode == 1
    assert_one_error(second.stderr, "bifurcation", f"--out {out} is in use by pid {first.pid}", "choose another --out")
    _, stderr = first.communicate(timeout=180)
    assert first.returncode == 0, stderr
    assert len(pd.read_csv(out / "lyapunov_c.csv")) == 16


@pytest.mark.slow
def test_a_sweep_waits_for_the_directory_and_says_so(duffing, tmp_path, monkeypatch):
    """The engine's run() waits for another process's sweep into the same directory (the CLI fails at once)."""
    monkeypatch.setattr(build_module, "LOCK_NOTICE_AFTER", 0.2)
    holder = subprocess.Popen(
        [
            sys.executable, "-c",
            "import sys, time; from pathlib import Path; from analysis.engine.build import exclusive_lock\n"
            f"with exclusive_lock(Path({str(tmp_path / LOCK_NAME)!r})):\n    print('held', flush=True); time.sleep(1.5)",
        ],
        env=ENV, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(LockBusy, match=f"pid {holder.pid}"):
        with exclusive_lock(tmp_path / LOCK_NAME, wait=False):
            pass
    messages: list[str] = []
    sweep = Sweep(
        "duffing_c", duffing, duffing.default_params(), {"c": (0.1,)}, sweep_tasks.duffing_section,
        {"periods": 5, "keep": 2},
    )  # fmt: skip
    monkeypatch.setattr("analysis.engine.sweeps.LOG.warning", messages.append)
    started = time.monotonic()
    frame = run(sweep, workdir=tmp_path, executor=cf.ThreadPoolExecutor(1), progress=False)
    assert time.monotonic() - started > 0.8 and len(frame) == 2
    assert any("waiting for pid" in m and str(holder.pid) in m for m in messages), messages
    holder.wait()


# -- the code that was compiled ------------------------------------------------------------


def edited(model: Model, old: str, new: str) -> Model:
    """The model with its generated C edited (as a hand edit of generated/<model>.c would)."""
    source = model.entry["source"]
    assert old in model.sources[source]
    return Model(model.name, model.entry, {**model.sources, source: model.sources[source].replace(old, new)}, "edited")


@pytest.mark.slow
def test_generated_c_edited_between_an_interrupted_run_and_its_resume(duffing, tmp_path, monkeypatch):
    monkeypatch.setenv("HALFCAR_CACHE_DIR", str(tmp_path / "cache"))  # the edited model is compiled there
    values = tuple(round(0.1 + 0.05 * i, 6) for i in range(6))
    protocol = {"periods": 30, "keep": 4}

    def sweep(model):
        return Sweep("duffing_c", model, model.default_params(), {"c": values}, sweep_tasks.duffing_section, protocol)

    old = sweep(duffing)
    run(old, workdir=tmp_path / "work", executor=cf.ThreadPoolExecutor(2), progress=False, keep_parts=True)
    store = PartStore(tmp_path / "work" / ".parts" / f"duffing_c-{old.key()}")
    for part in sorted(store.directory.glob("*.part"))[3:]:
        part.unlink()  # what an interrupted run leaves: the first three points
    store = PartStore(store.directory)
    assert store.keys() == ["000000", "000001", "000002"]
    changed = edited(duffing, "w[4]*HC_COS(t*w[5])", "1.01*w[4]*HC_COS(t*w[5])")  # forcing 1 % stronger
    assert changed.code_hash != duffing.code_hash and changed.manifest_hash == duffing.manifest_hash
    assert changed.stale and not duffing.stale
    resumed = run(sweep(changed), workdir=tmp_path / "work", executor=cf.ThreadPoolExecutor(2), progress=False)
    fresh = run(sweep(changed), workdir=tmp_path / "fresh", executor=cf.ThreadPoolExecutor(2), progress=False)
    pd.testing.assert_frame_equal(resumed, fresh)  # no row of the old code
    old_rows = pd.concat([store.read(k) for k in store.keys()], ignore_index=True)
    assert not np.allclose(old_rows["x"], resumed["x"].iloc[: len(old_rows)])  # and the codes do differ
    assert PartStore(store.directory).keys() == ["000000", "000001", "000002"]  # the old store is left alone


def test_the_code_hash_covers_the_integrators_and_a_stale_manifest_warns(
    duffing, tmp_path, monkeypatch, caplog, capsys
):
    import generated
    from analysis.engine import model as model_module
    from analysis.engine import native

    copy = tmp_path / "generated"
    copy.mkdir()
    for path in generated.DIRECTORY.iterdir():
        if path.is_file():
            (copy / path.name).write_bytes(path.read_bytes())
    (copy / "duffing.c").write_text((copy / "duffing.c").read_text() + "\n/* edited by hand */\n")
    monkeypatch.setattr(generated, "DIRECTORY", copy)
    monkeypatch.setattr(model_module, "_LOADED", {})
    with caplog.at_level(logging.WARNING, logger="analysis.model"):
        hand_edited = load_model("duffing")
    assert any("differs from what generated/manifest.json records" in r.getMessage() for r in caplog.records)
    assert hand_edited.code_hash != duffing.code_hash and hand_edited.manifest_hash == duffing.manifest_hash
    core = native.core_sources()
    monkeypatch.setattr(native, "core_sources", lambda: {**core, "integrate.c": core["integrate.c"] + "\n/* x */\n"})
    assert native.extension_key("duffing", duffing.sources) != duffing.code_hash
    monkeypatch.undo()
    assert cli_main(["info", "--model", "duffing"]) == 0
    shown = capsys.readouterr().out
    assert f"compiled-code sha256 {duffing.code_hash}" in shown and "(as generated/manifest.json records)" in shown


# -- failing points ------------------------------------------------------------------------


def test_a_diverging_point_fails_at_once_under_the_paper_protocol():
    model = load_model("halfcar")
    started = time.perf_counter()
    with pytest.raises(IntegrationError, match="diverges") as caught:
        poincare(model, {"A": 1e10}, 1440, 250, solver=SWEEP_SOLVER)
    assert time.perf_counter() - started < 2.0
    assert caught.value.t < model.forcing_period() and caught.value.status == 5


@pytest.mark.parametrize(
    "argv, table, n",
    [
        (["bifurcation", "--set", "A=1e10", "--param", "c_r2u", "--num", "3", "--periods", "20", "--keep", "5"],
         "lyapunov_c_r2u", 3),
        (["frequency-response", "--set", "A=1e10", "--start", "1", "--stop", "2", "--step", "0.5", "--dwell", "10",
          "--measure", "2"], "frequency_response", 6),
        (["chaos-map", "--set", "A=1e10", "--x-num", "2", "--y-num", "2", "--periods", "20", "--keep", "5"],
         "chaos_map_f_alpha", 4),
    ],
)  # fmt: skip
def test_an_all_failed_sweep_writes_its_table_and_exits_1(tmp_path, capsys, argv, table, n):
    assert cli_main([*argv, "--out", str(tmp_path), "--workers", "1", "--quiet"]) == 1
    assert_one_error(capsys.readouterr().err, argv[0], f"{n} of {n} points failed")
    frame = pd.read_csv(tmp_path / f"{table}.csv")
    assert len(frame) == n and (frame["status"] == "failed").all()
    assert frame["message"].str.contains("FrozenParameterError|IntegrationError").all()


def test_nan_values_keep_their_rows(duffing, tmp_path):
    result = bifurcation_study(
        duffing, None, tmp_path, param="c", values=(0.1, math.nan), periods=10, keep=3,
        executor=cf.ThreadPoolExecutor(1), progress=False,
    )  # fmt: skip
    table = pd.read_csv(tmp_path / "lyapunov_c.csv")
    assert len(table) == 2 and table["status"].tolist() == ["ok", "failed"] and math.isnan(table["value"][1])
    assert "ParameterError" in table["message"][1] and result.failed_points == (1, 2)


# -- memory, protocol, small ones -----------------------------------------------------------


def test_samples_beyond_the_memory_budget_are_refused_before_allocating(monkeypatch):
    model = load_model("halfcar")
    started = time.perf_counter()
    with pytest.raises(OutputTooLargeError, match=r"3\.81 GiB, above the memory budget of 1 GiB") as caught:
        simulate(model, {"f": 1e6}, 1.0)  # the default T/64 sampling: 6.4e7 samples
    assert time.perf_counter() - started < 1.0
    assert "HALFCAR_MEMORY_BUDGET" in str(caught.value) and "the default sample_dt is T/64" in str(caught.value)
    monkeypatch.setenv("HALFCAR_MEMORY_BUDGET", "64K")  # 1024 states of 8 components
    with pytest.raises(OutputTooLargeError) as caught:
        simulate(model, None, 10.0, sample_dt=0.001)
    fits = float(str(caught.value).split("of at least ")[1].split(" s")[0])
    trajectory = simulate(model, None, 10.0, sample_dt=fits * 1.001)
    assert len(trajectory.t) * model.n_state * 8 <= 64 * 1024


def test_a_spectrum_whose_qr_history_exceeds_the_budget_is_refused_before_its_transient(monkeypatch, duffing):
    import tracemalloc

    monkeypatch.setenv("HALFCAR_MEMORY_BUDGET", "1M")
    started = time.perf_counter()
    with pytest.raises(OutputTooLargeError, match=r"n_periods=50000 \(the averaging periods\), qr_every=1: .* budget"):
        lyapunov_spectrum(duffing, None, n_transient_periods=10**6, n_periods=50_000)  # a transient of seconds
    assert time.perf_counter() - started < 1.0
    with pytest.raises(OutputTooLargeError, match=r"n_periods=90000 .*qr_every=3") as caught:
        lyapunov_spectrum(duffing, None, n_transient_periods=10, n_periods=90_000, qr_every=3)
    fits = int(str(caught.value).split("At most ")[1].split(" periods")[0])
    lyapunov_spectrum(duffing, None, n_transient_periods=10, n_periods=30)  # imports and first calls, untraced
    tracemalloc.start()
    try:
        spectrum = lyapunov_spectrum(duffing, None, n_transient_periods=10, n_periods=fits, qr_every=3)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert (
        len(spectrum.history) == -(-fits // 3) and peak <= 2**20
    )  # one QR per 3 periods and at the end; held within the budget
    with pytest.raises(OutputTooLargeError):
        lyapunov_spectrum(duffing, None, n_transient_periods=10, n_periods=fits + 1, qr_every=3)
    monkeypatch.setenv("HALFCAR_MEMORY_BUDGET", "512")
    with pytest.raises(OutputTooLargeError, match="No spectrum fits"):
        lyapunov_spectrum(duffing, None, n_periods=1)


def test_the_ladder_refuses_its_lambda1_history_before_its_reference_sections(monkeypatch, duffing):
    """The convergence ladder computes rtol 1e-13 reference sections before any lambda_1; a lambda_1
    history beyond the budget is refused before them (the same message as the spectrum's own)."""
    from analysis.studies import convergence

    monkeypatch.setenv("HALFCAR_MEMORY_BUDGET", "1M")  # 1M / (2 x 16 bytes) = 32768 rows

    def no_references(*args, **kwargs):
        raise AssertionError("the reference sections ran before the refusal")

    monkeypatch.setattr(convergence, "_references", no_references)
    with pytest.raises(OutputTooLargeError, match=r"lyapunov_periods=40000 \(--lyapunov-periods\): .* At most"):
        convergence.convergence_ladder(duffing, None, lyapunov_periods=40_000)
    with pytest.raises(ValueError, match=r"lyapunov_periods=0 \(--lyapunov-periods\): must be a positive integer"):
        convergence.convergence_ladder(duffing, None, lyapunov_periods=0)
    with pytest.raises(AssertionError, match="reference sections ran"):  # 32000 fit: the ladder goes on
        convergence.convergence_ladder(duffing, None, lyapunov_periods=32_000)
    with pytest.raises(ValueError, match=r"n_periods=10 \(--section-periods\), keep=20 \(--keep\): keep must be"):
        convergence.convergence_ladder(duffing, None, n_periods=10, keep=20)  # was a table of 20 rows


def test_a_sweep_whose_strobe_states_exceed_the_budget_is_one_error_before_it_runs(monkeypatch, duffing, tmp_path):
    monkeypatch.setenv("HALFCAR_MEMORY_BUDGET", "1M")  # 65536 states of 2 components
    window = {"param": "w", "values": (1.0, 1.1), "periods": 70_000, "keep": 10}
    too_many = r"periods=70000, keep=10: the transient's, kept .*--settle 0 integrates every period"
    with pytest.raises(OutputTooLargeError, match=too_many), cf.ThreadPoolExecutor(1) as pool:
        bifurcation_study(duffing, None, tmp_path, **window, settle=1e-6, executor=pool)
    assert list(tmp_path.iterdir()) == []  # refused before any point ran
    with pytest.raises(OutputTooLargeError, match=too_many):
        chaos_map(duffing, None, "w", (1.0,), "F", (0.1,), periods=70_000, keep=10, settle=1e-6)
    with pytest.raises(OutputTooLargeError, match=r"periods=66010, keep=10: the transient's"):
        frequency_response(duffing, None, (1.0, 1.1), dwell=Dwell(66_000, 10, floor_frequency=None), settle=1e-6)
    with pytest.raises(ValueError, match=r"settle=0\.0 must be a distance"):  # a bad settle is named first
        bifurcation(duffing, None, "w", (1.0,), periods=70_000, keep=10, settle=0.0)
    # 66000 periods: too many to keep when settling, yet the same sweep runs without settling
    with pytest.raises(OutputTooLargeError):
        bifurcation(duffing, None, "w", (1.0,), periods=66_000, keep=10, settle=1e-6)
    with cf.ThreadPoolExecutor(1) as pool:
        result = bifurcation_study(
            duffing, None, tmp_path, **{**window, "values": (1.0,), "periods": 66_000}, settle=None, lyapunov=False,
            solver=SWEEP_SOLVER.replace(rtol=1e-6), executor=pool, progress=False,
        )  # fmt: skip
    assert result.data["per_value"]["status"].eq("ok").all() and len(result.data["section"]) == 10


def test_a_protocol_too_short_in_physical_time_warns_in_the_log_and_the_sidecar(tmp_path, caplog):
    model = load_model("halfcar")
    with caplog.at_level(logging.WARNING, logger="analysis.studies"):
        result = bifurcation_study(
            model, {"f": 1e6}, tmp_path, param="c_r2u", values=(750.0,), executor=cf.ThreadPoolExecutor(1),
            progress=False,
        )  # fmt: skip
    assert result.warnings and "too little physical time" in result.warnings[0]
    assert any("too little physical time" in r.getMessage() for r in caplog.records)
    sidecar = json.loads((tmp_path / "lyapunov_c_r2u.json").read_text())
    assert sidecar["warnings"] == result.warnings
    settled = bifurcation_study(
        model, None, tmp_path / "paper", param="c_r2u", values=(750.0,), executor=cf.ThreadPoolExecutor(1),
        progress=False,
    )  # fmt: skip
    assert settled.warnings == []  # the paper's protocol: 1190 transient periods = 330 s, 58 relaxation times


def test_a_chaos_map_on_a_protocol_too_short_warns_naming_the_point(tmp_path):
    from analysis.studies.chaos_map import chaos_map_study

    model = load_model("halfcar")
    result = chaos_map_study(
        model, None, tmp_path, x="f", x_values=(3.0, 4.0), y="alpha", y_values=(0.0,), periods=40, keep=10,
        executor=cf.ThreadPoolExecutor(1), progress=False,
    )  # fmt: skip
    assert (
        result.warnings and "of 2 points rest on too little physical time (at f = 3, alpha = 0:" in result.warnings[0]
    )
    sidecar = json.loads((tmp_path / "chaos_map_f_alpha.json").read_text())
    assert sidecar["warnings"] == result.warnings


@pytest.mark.parametrize(
    "argv, status, needle",
    [
        (["time-history", "--set", "A=1e10", "--discard", "2", "--duration", "1"], 1, "the motion diverges"),
        (["time-history", "--set", "f=1e6"], 2, "above the memory budget of 1 GiB (HALFCAR_MEMORY_BUDGET; it keeps a "
         "mistyped parameter or interval from exhausting the machine's memory). A sample interval (sample_dt, --dt) of "
         "at least"),
        (["bifurcation", "--param", "m_b", "--start", "10", "--stop", "-10", "--num", "2"], 2,
         "parameter m_b = -10.0 is not allowed"),  # the last value, not only the first
        (["poincare", "--set", "f=true"], 2, "'true' is not a number"),
        (["poincare", "--model", "no_such_model"], 2, "no model 'no_such_model'"),
        (["poincare", "--set", "f=2", "--set", "f=3"], 2, "--set f is given twice: give each parameter once"),
        (["bifurcation", "--param", "f", "--set", "f=2", "--num", "2"], 2,
         "--set f=... and a sweep over f: the sweep sets f; drop the --set"),
        (["chaos-map", "--set", "alpha=1"], 2, "--set alpha=... and a sweep over alpha"),
        (["poincare", "--points", "1000000000000"], 2, "At most 1.678e+07 samples fit"),  # 2**30 B / (8 x 8 B)
        (["poincare", "--set", "zzz=1"], 2, "unknown parameter 'zzz' for model 'halfcar'. Known parameters: m_b,"),
        (["bifurcation", "--param", "n_f1", "--start", "1", "--stop", "2", "--num", "2"], 2,
         "n_f1 frozen at 1.25 in its generated code (for speed). load_model('halfcar', unfreeze=True) (the command "
         "line's --unfreeze)"),
        (["bifurcation", "--param", "m_b", "--start", "-10", "--stop", "10", "--num", "2"], 2,
         "parameter m_b = -10.0 is not allowed: m_b (vehicle body mass, kg) must be finite and > 0"),
        (["frequency-response", "--start", "0", "--stop", "1", "--step", "0.5"], 2, "parameter f = 0.0 is not allowed"),
        (["frequency-response", "--start", "2", "--stop", "1"], 2, "--start 2.0, --stop 1.0, --step 0.01: need finite"),
        (["frequency-response", "--start", "1", "--stop", "inf"], 2, "--start 1.0, --stop inf, --step 0.01: need finite"),
        (["chaos-map", "--model", "duffing", "--x-num", "2", "--y-num", "2"], 2,
         "--x f: model 'duffing' has no parameter 'f' (--x and --y default to the half-car's f and alpha)"),
        (["poincare", "--coordinate", "nope"], 2, "--coordinate 'nope' is not a coordinate"),
        (["bifurcation", "--param", "c_r2u", "--start", "nan", "--stop", "1"], 2, "must be finite"),
        (["bifurcation", "--param", "c_r2u", "--num", "2", "--dask", "tcp://127.0.0.1:1", "--dask-timeout", "0.5"], 1,
         "no Dask scheduler answered within 0.5 s"),
    ],
)  # fmt: skip
def test_user_errors_are_one_line_with_the_exit_status(tmp_path, capsys, argv, status, needle):
    assert cli_main([*argv, "--out", str(tmp_path)]) == status
    assert_one_error(capsys.readouterr().err, argv[0], needle)


@pytest.mark.slow
def test_the_dask_client_is_closed_after_a_run_and_after_a_failed_one(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    argv = ["bifurcation", "--param", "c_r2u", "--num", "2", "--periods", "6", "--keep", "2"]
    with distributed.LocalCluster(
        processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None
    ) as cluster:
        before = set(cluster.scheduler.clients)
        dask = ["--dask", cluster.scheduler_address]
        assert cli_main([*argv, *dask, "--out", str(tmp_path / "ok"), "--quiet"]) == 0
        wait_for(lambda: set(cluster.scheduler.clients) == before, timeout=10.0, what="the client to leave")
        assert cli_main([*argv, *dask, "--set", "A=1e10", "--out", str(tmp_path / "bad"), "--quiet"]) == 1
        assert "2 of 2 points failed" in capsys.readouterr().err
        wait_for(lambda: set(cluster.scheduler.clients) == before, timeout=10.0, what="the client to leave")


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["time-history", "--dt", "0", "--discard", "1"], "argument --dt: 0 is not allowed: give a positive number"),
        (["time-history", "--dt", "-1"], "argument --dt: -1 is not allowed: give a positive number"),
        (["time-history", "--duration", "inf"], "argument --duration: inf is not allowed: give a finite number"),
        (["timeseries", "--dt", "0"], "argument --dt: 0 is not allowed: give a positive number"),
        (["poincare", "--points", "0"], "argument --points: 0 is not allowed: give a positive integer"),
        (["poincare", "--points", "x"], "argument --points: 'x' is not an integer"),
        (["time-history", "--discard", "-1"], "argument --discard: -1 is not allowed: give an integer >= 0"),
        (["lyapunov", "--periods", "0"], "argument --periods: 0 is not allowed: give a positive integer"),
        (["bifurcation", "--param", "c_r2u", "--settle", "-1"],
         "argument --settle: -1 is not allowed: give a distance in (0, 0.001], or 0 for none"),
        (["chaos-map", "--x-num", "0"], "argument --x-num: 0 is not allowed: give a positive integer"),
        (["lyapunov", "--transient", "-1"], "argument --transient: -1 is not allowed: give an integer >= 0"),
        (["convergence", "--section-periods", "0"], "argument --section-periods: 0 is not allowed"),
        (["frequency-response", "--step", "0"], "argument --step: 0 is not allowed: give a positive number"),
        (["frequency-response", "--settle", "-1"],
         "argument --settle: -1 is not allowed: give a distance in (0, 0.001], or 0 for none"),
        (["timeseries", "--samples", "0"], "argument --samples: 0 is not allowed"),
        (["chaos-map", "--out", ""], "argument --out: '' is not allowed: give a path"),  # wrote into the cwd
        (["-q", "info", "-v"], "--quiet and --verbose: give one of them"),
        (["frequency-response", "--floor-frequency", "-1"],
         "argument --floor-frequency: -1 is not allowed: give a number >= 0"),  # said floor_frequency=-1.0
        (["lyapunov", "--tangent-tol", "1"], "argument --tangent-tol: 1 is not allowed: give a number in [0, 1)"),
        (["bifurcation", "--param", "alpha", "--rtol", "1"],
         "argument --rtol: 1 is not allowed: give a relative tolerance in [1e-15, 1)"),
        (["time-history", "--atol=-1e-9"], "argument --atol: -1e-9 is not allowed: give a positive number"),
        (["poincare", "--method", "euler"], "argument --method: invalid choice: 'euler'"),
        (["chaos-map", "--steps-per-period", "0"], "argument --steps-per-period: 0 is not allowed"),
        (["poincare", "--atol", "0"], "argument --atol: 0 is not allowed: give a positive number"),
    ],
)  # fmt: skip
def test_bad_option_values_are_refused_naming_the_option(capsys, argv, needle):
    """The command line checks its own options: the message names the option, not the function's parameter."""
    with pytest.raises(SystemExit) as caught:
        cli_main(argv)
    assert caught.value.code == 2 and needle in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["chaos-map", "--x-degrees", "--x-start", "2", "--x-stop", "4", "--x-num", "2", "--y-num", "2"],
         "--x-degrees: f is in Hz, not an angle in rad"),  # was a map of f = 0.035 and 0.070 Hz
        (["bifurcation", "--param", "f", "--degrees", "--start", "2", "--stop", "4", "--num", "2"],
         "--degrees: f is in Hz, not an angle in rad"),
        (["chaos-map", "--model", "duffing", "--x", "w", "--y", "F"],
         "give --x-start and --x-stop: model 'duffing' declares no sweep range for 'w'"),  # named --start
        # ranges that are not ones ran silently: three identical points, --stop ignored, one frequency, one sample
        (["bifurcation", "--param", "f", "--start", "3", "--stop", "3", "--num", "3"],
         "--start 3, --stop 3, --num 3: several values need two different ends"),
        (["chaos-map", "--x-start", "3", "--x-stop", "4", "--x-num", "1"], "--x-start 3, --x-stop 4, --x-num 1"),
        (["bifurcation", "--param", "f", "--start", "3", "--stop", "3.0000000000001", "--num", "3"],
         "--num 3: several values need two different ends"),  # three values of 3.0 after rounding to 12 digits
        (["frequency-response", "--start", "3", "--stop", "3.2", "--step", "0.3"],
         "--step 0.3: wider than the range --start 3.0 .. --stop 3.2"),  # was 3.0 and 3.3, beyond --stop
        (["time-history", "--duration", "1", "--dt", "2"],
         "dt=2.0 (--dt): the sampling interval exceeds duration=1.0 s (--duration)"),
        # named only the API's arguments: start=4.0, stop=3.0; keep=30 must be in 1..periods (20)
        (["continuation", "--start", "4", "--stop", "3"], "--start 4, --stop 3: need --start < --stop"),
        (["timeseries", "--dt", "2"],
         "--dt 2.0: Rosenstein's 10 s horizon needs at least 10 samples to fit its linear region: give --dt <= 1 s"),
        (["bifurcation", "--param", "f", "--num", "2", "--periods", "20", "--keep", "30"],
         "keep=30 (--keep) must be in 1..periods (--periods, 20)"),
        (["chaos-map", "--x-num", "2", "--y-num", "2", "--periods", "20", "--keep", "1"],
         "keep=1 (--keep) must be in 2..periods (--periods, 20)"),
    ],
)  # fmt: skip
def test_a_refusal_names_the_options_of_its_command(tmp_path, capsys, argv, needle):
    assert cli_main([*argv, "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert_one_error(capsys.readouterr().err, argv[0], needle)
    left = [p.name for p in (tmp_path / "out").iterdir()] if (tmp_path / "out").exists() else []
    assert left in ([], [".halfcar.lock"])  # refused before any work


def test_an_estimate_that_finds_nothing_keeps_the_others_and_says_what_to_do(tmp_path, capsys):
    """2000 samples of theta are too few for D2's scaling region (the estimator raises on that series by
    itself) and for Rosenstein's 10 s horizon, not for the delay, the dimension or Wolf's estimate: the
    row holds those, equal to the estimators' own results on the series, with status and message; the
    exit status is 1, and no message names an API argument."""
    from analysis.engine import timeseries as ts
    from analysis.studies.diagnostics import SeriesProtocol, diagnose, sample_series

    argv = ["timeseries", "--workers", "1", "--samples", "2000", "--discard", "10", "--coordinate", "theta"]
    assert cli_main([*argv, "--out", str(tmp_path), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "theta: d2 found nothing: no scaling region" in err and "take more samples (--samples, now 2000)" in err
    assert "2 of 3 estimates failed (first: theta d2: no scaling region" in err
    assert not any(name in err for name in ("fit_range", "min_pairs", "horizon="))  # the functions' arguments
    row = pd.read_csv(tmp_path / "timeseries_table.csv").iloc[0]
    assert row["status"] == "partial" and row["message"].startswith("d2: no scaling region")
    assert "rosenstein: a series of 2000 samples is too short to follow 50 pairs of neighbours" in row["message"]
    assert np.isnan(row["d2"]) and np.isnan(row["lambda_rosenstein_bits"])
    protocol = SeriesProtocol(discard_periods=10, samples=2000)
    series = sample_series(load_model("halfcar"), None, protocol)["theta"].to_numpy()
    alone = diagnose(series, {**vars(protocol)})
    assert row["delay_samples"] == alone["delay"] and row["embedding_dim"] == alone["dim"]
    wolf = ts.wolf_lyapunov(series, protocol.dt, alone["dim"], alone["delay"])
    assert row["lambda_wolf_bits"] == pytest.approx(wolf.bits_per_second, rel=1e-5)  # the CSV's 6 digits
    with pytest.raises(ts.TooLittleData, match="no scaling region"):
        ts.correlation_dimension(series, alone["dim"], alone["delay"], n_reference=protocol.d2_reference_points)
    # every file is written, the curves of an estimate that found nothing without rows: a run into the same
    # --out leaves none of an earlier run's beside this one's table
    assert len(pd.read_csv(tmp_path / "timeseries_wolf.csv")) > 0
    for stem in ("timeseries_rosenstein", "timeseries_correlation_sum"):
        assert pd.read_csv(tmp_path / f"{stem}.csv").empty
    assert (tmp_path / "timeseries_correlation_sums.png").exists()


def test_one_value_may_be_given_by_one_end():
    """``--num 1`` with only ``--start`` (or ``--stop``) is that value, not the spec's range's other end."""
    from analysis.studies.bifurcation import sweep_values

    model = load_model("halfcar")
    assert sweep_values(model, "alpha", 20.0, None, 1, True) == (round(math.radians(20.0), 12),)
    assert sweep_values(model, "alpha", None, 30.0, 1, True) == (round(math.radians(30.0), 12),)
    assert len(sweep_values(model, "alpha", None, None, 5, True)) == 5  # the spec's range


def test_spec_file_errors_and_argument_errors(tmp_path, capsys):
    (tmp_path / "bad.py").write_text("def spec(:\n")
    (tmp_path / "raises.py").write_text("def spec():\n    return 1 / 0\n")
    assert cli_main(["poincare", "--model", str(tmp_path / "bad.py"), "--out", str(tmp_path)]) == 2
    assert_one_error(capsys.readouterr().err, "poincare", "line 1: invalid syntax")
    assert cli_main(["poincare", "--model", str(tmp_path / "raises.py"), "--out", str(tmp_path)]) == 2
    assert_one_error(capsys.readouterr().err, "poincare", "raised ZeroDivisionError")
    (tmp_path / "number.py").write_text("def spec():\n    return 42\n")
    assert cli_main(["poincare", "--model", str(tmp_path / "number.py"), "--out", str(tmp_path)]) == 2
    assert_one_error(capsys.readouterr().err, "poincare", "spec() returned int 42, not a derivation.spec.ModelSpec")
    with pytest.raises(SystemExit) as caught:
        cli_main(["bifurcation", "--param", "c_r2u", "--workers", "0"])
    assert caught.value.code == 2 and "--workers: 0 is not allowed" in capsys.readouterr().err


def test_a_bug_says_so_and_debug_shows_the_traceback(tmp_path, capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise KeyError("theta")

    monkeypatch.setattr("analysis.cli.load_model", broken)
    assert cli_main(["poincare", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "internal error: KeyError: 'theta'" in err and REPORT_BUG in err and "Traceback" not in err
    assert cli_main(["poincare", "--out", str(tmp_path), "--debug"]) == 1
    assert "Traceback" in capsys.readouterr().err


def test_small_ones(duffing):
    with pytest.raises(ValueError, match="must be finite"):
        simulate(duffing, None, math.inf)
    with pytest.raises(ValueError, match="positive integer"):
        process_pool(0)


def test_a_resumed_progress_bar_counts_only_this_runs_points(duffing, tmp_path, monkeypatch):
    sweep = Sweep(
        "duffing_c", duffing, duffing.default_params(), {"c": (0.1, 0.2, 0.3, 0.4)}, sweep_tasks.duffing_section,
        {"periods": 5, "keep": 2},
    )  # fmt: skip
    run(sweep, workdir=tmp_path, executor=cf.ThreadPoolExecutor(2), progress=False, keep_parts=True)
    for part in sorted((tmp_path / ".parts").glob("*/*.part"))[:3]:
        part.unlink()  # one point stays stored
    bars = []

    class Recorder:
        def __init__(self, **kwargs):
            self.kwargs, self.updates = kwargs, []
            bars.append(self)

        def update(self, n):
            self.updates.append(n)

        def close(self):
            pass

    monkeypatch.setattr("analysis.engine.sweeps.tqdm", Recorder)
    run(sweep, workdir=tmp_path, executor=cf.ThreadPoolExecutor(2), progress=True)
    (bar,) = bars
    assert bar.kwargs["initial"] == 1 and bar.kwargs["total"] == 4 and sum(bar.updates) == 3


def test_a_report_of_a_directory_without_tables_is_refused(tmp_path, capsys):
    """`halfcar report` on an empty or missing directory says what to run, and writes nothing."""
    empty = tmp_path / "empty"
    empty.mkdir()
    assert cli_main(["report", "--out", str(empty)]) == 2
    assert_one_error(capsys.readouterr().err, "report", "holds no tables of `halfcar paper`")
    assert not any(empty.iterdir())
    assert cli_main(["report", "--out", str(tmp_path / "missing")]) == 2
    assert_one_error(capsys.readouterr().err, "report", "no directory")
    assert not (tmp_path / "missing").exists()
    other = tmp_path / "other"  # another study's table only: was a report of 0 claims
    other.mkdir()
    pd.DataFrame({"x": [1.0]}).to_csv(other / "chaos_map_f_alpha.csv", index=False)
    assert cli_main(["report", "--out", str(other)]) == 2
    assert_one_error(capsys.readouterr().err, "report", "holds no tables of `halfcar paper` from which a claim")
    assert sorted(p.name for p in other.iterdir()) == ["chaos_map_f_alpha.csv"]
    pd.DataFrame({"f": [1.0]}).to_csv(other / "frequency_response.csv", index=False)  # without its jumps: no claim
    assert cli_main(["report", "--out", str(other)]) == 2
    assert_one_error(capsys.readouterr().err, "report", "from which a claim is computed")


def test_a_closed_stdout_ends_the_run_quietly():
    """`halfcar info | head`: the reader went away; exit 141 as a shell would, with no error message."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "analysis", "info"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # before the command writes: its first write finds no reader
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141 and err == ""


def test_a_broken_pipe_that_is_not_stdout_is_an_error(tmp_path, capsys, monkeypatch):
    def socket_gone(*args, **kwargs):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr("analysis.cli.load_model", socket_gone)
    assert cli_main(["poincare", "--out", str(tmp_path)]) == 1
    assert_one_error(capsys.readouterr().err, "poincare", "BrokenPipeError: Broken pipe")


def test_a_forcing_period_that_is_not_a_period_of_the_forcing_is_said(tmp_path, capsys):
    """A spec forced by cos(w t), w in rad/s, whose forcing_period is 1 / w instead of 2 pi / w: its right-hand
    side does not repeat with T, and a study says so (the strobe is no Poincare section); with 2 pi / w, and on
    the built-in half-car, the defect is rounding."""
    spec = """
import sympy as sp
from derivation.spec import ModelSpec, t


def spec():
    s = ModelSpec("forced_PERIOD", title="a forced linear oscillator", spring_units="si")
    m = s.parameter("m", 1.0, "kg", "mass", kind="mass")
    k = s.parameter("k", 100.0, "N/m", "stiffness", kind="stiffness")
    c = s.parameter("c", 0.5, "kg/s", "damping", kind="damping")
    w = s.parameter("w", 8.0, "rad/s", "forcing angular frequency", kind="frequency")
    F = s.parameter("F", 1.0, "N", "force amplitude", kind="force")
    x = s.coordinate("x", "m", "height")
    s.point_mass("mass", m, x)
    s.spring("spring", k, 1, upper=x, lower=0)
    s.damper("damper", c, upper=x, lower=0)
    s.force("push", F, sp.cos(w * t), height=x)
    s.forcing_period = PERIOD
    return s
"""
    said = {}
    for name, period in (("slip", "1 / w"), ("right", "2 * sp.pi / w")):
        path = tmp_path / f"{name}.py"
        path.write_text(spec.replace("forced_PERIOD", f"forced_{name}").replace("PERIOD", period))
        argv = ["poincare", "--model", str(path), "--points", "3", "--discard", "2", "--out", str(tmp_path / name)]
        assert cli_main([*argv, "--quiet"]) == 0
        said[name] = capsys.readouterr().err
    assert "its right-hand side at t + T differs from that at t by" in said["slip"]
    assert "T = 0.125 s being the spec's forcing_period" in said["slip"]  # 1 / w at w = 8 rad/s
    assert said["right"] == ""
    slip = load_model(str(tmp_path / "slip.py"))
    assert slip.periodicity_defect({"F": 1e-10}) > 0.1  # relative to the forcing, not to the springs' forces
    assert load_model("halfcar").periodicity_defect(None) < 1e-12


@pytest.mark.slow
def test_the_compiler_s_warnings_are_not_printed_and_its_errors_are_in_the_message(tmp_path):
    """A model without switches draws gcc warnings from the core (-Wall's array bounds on the unused
    switch arrays; two before the compiler's output was captured): a build prints none of them; a
    compiler that fails has what it said in the build's message."""
    spec = str(ROOT / "docs" / "examples" / "oscillator.py")
    env = {**ENV, "HALFCAR_CACHE_DIR": str(tmp_path / "cache")}  # nothing cached: a build is needed
    built = halfcar_cli("build", spec, env=env)
    assert built.returncode == 0, built.stderr
    assert "warning:" not in built.stderr and "warning:" not in built.stdout
    failing = tmp_path / "failing-cc"
    failing.write_text("#!/bin/sh\necho 'failing-cc: error: nothing compiles here' >&2\nexit 1\n")
    failing.chmod(0o755)
    failed = halfcar_cli("build", spec, env={**env, "HALFCAR_CACHE_DIR": str(tmp_path / "other"), "CC": str(failing)})
    assert failed.returncode == 1
    assert "building _hc_oscillator" in failed.stderr and "failing-cc: error: nothing compiles here" in failed.stderr


def _signal_soon(sig: int, after: float = 0.3) -> threading.Timer:
    timer = threading.Timer(after, os.kill, (os.getpid(), sig))
    timer.start()
    return timer


def test_a_signal_ends_a_run_only_for_a_handler_that_raises(duffing):
    """Ctrl-C's default handler ends a long run at once; a handler that only takes note, and an ignored
    signal, leave the run to finish, step for step the run without the signal (as before the core watched)."""
    from analysis.engine.integrate import run_segment
    from analysis.engine.solver import Solver

    w, period = duffing.work(None), duffing.forcing_period(None)

    def run(t_end: float):
        return run_segment(duffing, w, 0.0, np.zeros(duffing.n_state), t_end, Solver(), period=period)

    timer, started = _signal_soon(signal.SIGINT), time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        run(2e7)  # minutes of integration
    timer.join()
    assert time.monotonic() - started < 3.0
    quiet = run(3e5)
    noted: list[int] = []
    for handler in (lambda sig, frame: noted.append(sig), signal.SIG_IGN):
        previous = signal.signal(signal.SIGINT, handler)
        try:
            timer = _signal_soon(signal.SIGINT, 0.05)
            seg = run(3e5)
            timer.join()
        finally:
            signal.signal(signal.SIGINT, previous)
        assert seg.t == quiet.t and np.array_equal(seg.y, quiet.y) and seg.n_rhs == quiet.n_rhs
    assert noted == [signal.SIGINT]
