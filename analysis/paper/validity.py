"""Where the half-car's motion leaves the range in which the model describes a car.

The paper's tyres and suspension springs are bilateral (they pull as readily as they push);
these functions measure how much of a motion relies on that: tyre springs in tension (a
real wheel would have left the road), suspension springs beyond their free length, large
pitch angles.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from ..engine.model import Model
from ..engine.tables import COUNT, ESTIMATE, EXACT, Column, annotate
from .constants import COORDINATES


def element_deflections(model: Model, params: Mapping[str, float] | None, motion: pd.DataFrame) -> pd.DataFrame:
    """Spring deflections of the half-car along ``motion`` (columns t and the states), in m.

    The same geometry as the equations of motion (``derivation/models/halfcar.py``,
    eqs. (7)-(10)): suspension D = x_b - Delta_s2 - x_w -+ l sin(theta) (negative when
    compressed; -Delta_s2 at rest), tyre d = x_w - Delta_s1 - x_road (positive when the
    tyre spring is in tension, i.e. the wheel would have left the road).

    Parameters
    ----------
    model : Model
        The half-car (either reading of eq. (1)).
    params : mapping of str to float or None
        Its parameters (None: the defaults).
    motion : pandas.DataFrame
        A trajectory table (:meth:`Trajectory.to_frame <analysis.engine.integrate.Trajectory.to_frame>`).

    Returns
    -------
    pandas.DataFrame
        ``t`` and one column per spring [m].
    """
    p = model.params(params)
    missing = [c for c in ("t", *COORDINATES) if c not in motion.columns]
    if missing or not {"l_f", "l_r", "A", "f", "alpha"} <= set(p):
        raise ValueError(
            f"element_deflections needs a half-car model and a motion with columns t, {', '.join(COORDINATES)}; "
            f"model {model.name!r} / motion lack {missing or 'the half-car parameters'}"
        )
    d = model.derived(p)
    t = motion["t"].to_numpy()
    theta = motion["theta"].to_numpy()
    phase = 2 * math.pi * p["f"] * t
    return pd.DataFrame(
        {
            "t": t,
            "suspension_front": motion["x_b"] - d["Delta_sf2"] - motion["x_f"] - p["l_f"] * np.sin(theta),
            "suspension_rear": motion["x_b"] - d["Delta_sr2"] - motion["x_r"] + p["l_r"] * np.sin(theta),
            "tyre_front": motion["x_f"] - d["Delta_sf1"] - p["A"] * np.sin(phase),
            "tyre_rear": motion["x_r"] - d["Delta_sr1"] - p["A"] * np.sin(phase + p["alpha"]),
        }
    )


#: The columns of :func:`physical_validity`'s table.
VALIDITY_COLUMNS = {
    "condition": Column("-", "where the model leaves the range in which it describes a car"),
    "fraction_of_time": Column("1", "fraction of the samples in that condition", ESTIMATE, "fraction of time"),
    "samples": Column("1", "samples of the motion", COUNT),
    "duration_s": Column("s", "time the samples span", EXACT, "duration"),
}


def physical_validity(model: Model, params: Mapping[str, float] | None, motion: pd.DataFrame) -> pd.DataFrame:
    """Fraction of the samples of ``motion`` in which the model leaves its physical range.

    The model's tyres and suspension springs are bilateral: they pull as readily as they
    push, so a tyre "in tension" is a wheel that a real car would have lifted off the
    road, and a suspension spring stretched beyond its free length (D > 0) is beyond
    any real suspension's rebound stop. Pitch beyond 0.1 rad is where sin(theta) ~ theta
    (the small-angle idealisation of the paper's Fig. 1 geometry) stops being harmless.

    Parameters
    ----------
    model : Model
        The half-car.
    params : mapping of str to float or None
        Its parameters (None: the defaults).
    motion : pandas.DataFrame
        A trajectory table.

    Returns
    -------
    pandas.DataFrame
        One row per condition: what, its threshold and the fraction of samples beyond it.
    """
    e = element_deflections(model, params, motion)
    d = model.derived(params)
    theta = motion["theta"].to_numpy()
    front_lift, rear_lift = e["tyre_front"] > 0, e["tyre_rear"] > 0
    conditions: list[tuple[str, Any]] = [
        ("front tyre in tension (wheel off the road)", front_lift),
        ("rear tyre in tension (wheel off the road)", rear_lift),
        ("either tyre in tension", front_lift | rear_lift),
        ("front suspension beyond its free length", e["suspension_front"] > 0),
        ("rear suspension beyond its free length", e["suspension_rear"] > 0),
        ("front suspension compressed beyond twice its static deflection", e["suspension_front"] < -2 * d["Delta_sf2"]),
        ("rear suspension compressed beyond twice its static deflection", e["suspension_rear"] < -2 * d["Delta_sr2"]),
        ("|theta| > 0.1 rad (5.7 degrees)", np.abs(theta) > 0.1),
        ("|theta| > 0.2 rad (11.5 degrees)", np.abs(theta) > 0.2),
    ]
    t = motion["t"].to_numpy()
    table = pd.DataFrame(
        [
            {
                "condition": name,
                "fraction_of_time": float(np.mean(mask)),
                "samples": len(t),
                "duration_s": float(t[-1] - t[0]) if len(t) else 0.0,
            }
            for name, mask in conditions
        ]
    )
    return annotate(table, VALIDITY_COLUMNS)
