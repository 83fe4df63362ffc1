"""Cheap top-level tasks for the sweep tests (importable by worker processes)."""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from analysis.engine.integrate import poincare, run_segment
from analysis.engine.solver import Solver


def duffing_section(model, params, protocol):
    """A short Poincare section of the Duffing oscillator, logging each computation."""
    if protocol.get("log"):
        with open(protocol["log"], "a") as handle:
            handle.write(f"{params['c']!r}\n")
    time.sleep(protocol.get("sleep", 0.0))
    section = poincare(model, params, protocol["periods"], protocol["keep"]).y
    return pd.DataFrame({"strobe_index": np.arange(protocol["keep"]), "x": section[:, 0], "x_dot": section[:, 1]})


def duffing_step(model, params, protocol, carried):
    """A continuation step: a few periods from the carried state, max |x| over the last one."""
    time.sleep(protocol.get("sleep", 0.0))
    y = np.zeros(2) if carried is None else np.array(carried["y"])
    period = model.forcing_period(params)
    w = model.work(params)
    seg = run_segment(model, w, 0.0, y, protocol["periods"] * period, Solver(), period=period)
    return pd.DataFrame({"coordinate": ["x"], "max_abs": [abs(seg.y[0])]}), {"y": seg.y.tolist(), "h": seg.h}


def write_later(path, seconds):
    """A job that writes ``path`` after ``seconds`` and returns its name."""
    time.sleep(seconds)
    path.write_text("done")
    return path.name


def fail_now(message):
    """A job that fails at once."""
    raise ValueError(message)


def fail_integration(t):
    """A job whose integration failed at ``t`` (IntegrationError has keyword-only arguments)."""
    from analysis.engine.integrate import IntegrationError

    raise IntegrationError(f"failed at t = {t}", t=t, state={"x": 1.0}, status=1)


class Unpicklable(Exception):
    """An exception pickle cannot carry: it holds a lock (whatever reducer is installed for exceptions,
    as tblib's, which Dask installs, rebuilds those with keyword-only arguments)."""

    def __init__(self, message):
        import threading

        super().__init__(message)
        self.lock = threading.Lock()


def fail_unpicklable():
    """A job that fails with an exception pickle cannot carry back."""
    raise Unpicklable("no way back")


def die():
    """A job whose worker is killed (as by the out-of-memory killer)."""
    import os
    import signal

    os.kill(os.getpid(), signal.SIGKILL)
