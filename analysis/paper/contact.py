"""The paper's results in a car that can leave the road: ``halfcar_contact`` beside ``halfcar``.

``halfcar_contact`` is the paper's half-car (the cm reading, Table 1) with unilateral tyres
(the road pushes, never pulls) and jounce and rebound travel stops (see
``derivation/models/contact.py``). :func:`reproduce_contact` runs the paper's studies on it with
the paper's protocols (Fig. 3 both sweeps, Fig. 5 with lambda_1, Figs. 7-8 at f = 3.6 Hz,
alpha = pi/9, the Lyapunov spectrum, the continuation in f) into ``<out>/contact/``, measures
how the motion uses the new elements (:func:`contact_validity`: the fraction of time each
wheel is off the road, the peak suspension travel, stop engagements per period), and draws
Fig. 3 and Fig. 5 of both models side by side.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..engine.integrate import simulate
from ..engine.model import Model, load_model
from ..engine.tables import ESTIMATE, Column, annotate
from ..engine.workers import gather, run_beside
from ..studies.base import StudyResult, Writer
from ..studies.bifurcation import SWEEP_SOLVER
from ..studies.convergence import convergence_study
from ..studies.plotting import new_figure, save, symbol
from . import constants as C
from .protocols import chaotic_point_studies, continuation_over_figure3, figure3, figure5

#: The physically valid variant of the paper's model.
CONTACT_MODEL = "halfcar_contact"
#: The contact model's periodic orbits grazing and leaving the road make its continuation slow
#: (over 9 minutes for 1-3 Hz with the bilateral model's settings): seeds every 0.5 Hz, at most
#: 300 orbits per branch, no period-doubled branches.
CONTINUATION_BUDGET: dict[str, Any] = {"seed_spacing": 0.5, "max_points": 300, "period_doubled": False}
#: The ladder's periodic case for the contact model: A = 25 mm at 3 Hz is a period-13 orbit on
#: which the front wheel leaves the road 2 % of the time, so the pointwise column tests the events.
CONTACT_PERIODIC_CASE = {"A": 0.025, "f": 3.0}
#: The motion measured for the contact statistics: 400 s at the Fig. 7 point after 100 s.
VALIDITY_TRANSIENT_S, VALIDITY_DURATION_S, VALIDITY_DT = 100.0, 400.0, 0.001


#: The columns of :func:`contact_validity`'s table (a long table: the unit is the quantity's).
CONTACT_VALIDITY_COLUMNS = {
    "element": Column("-", "the element (a tyre, a suspension, a stop) or the body"),
    "quantity": Column("-", "what is measured, with its unit in brackets when it has one"),
    "value": Column(
        "per row: in the quantity's brackets; 1 for fractions and events per forcing period",
        "the quantity over the measured motion",
        ESTIMATE,
    ),
}


def contact_validity(model: Model, params: Mapping[str, float], t: np.ndarray, y: np.ndarray) -> pd.DataFrame:
    """How a motion uses the contacts and stops: off-road time, peak travel, stop engagements.

    Parameters
    ----------
    model
        A model with contacts (outputs ``*.in_contact``) and stops (``*.penetration``).
    params
        Its parameters.
    t, y
        The sampled motion (uniform samples).

    Returns
    -------
    pandas.DataFrame
        One row per quantity: ``element``, ``quantity``, ``value``, ``unit``.
    """
    out = model.outputs(t, y, params)
    o = dict(zip(model.output_names, out.T))
    periods = (t[-1] - t[0]) / model.forcing_period(params)
    rows: list[dict[str, Any]] = []
    for name in (n for n in model.output_names if n.endswith(".in_contact")):
        element = name.split(".")[0]
        rows.append({"element": element, "quantity": "fraction of time off the road", "value": 1 - o[name].mean()})
        lifts = np.count_nonzero(np.diff(o[name]) < 0)
        rows.append({"element": element, "quantity": "lift-offs per forcing period", "value": lifts / periods})
    at_rest = dict(zip(model.output_names, model.outputs(0.0, np.zeros(model.n_state), params)))
    for name in (n for n in model.output_names if n.endswith("suspension_spring.deformation")):
        element = name.split(".")[0]
        travel = o[name] - at_rest[name]  # from the static position (the zero state), > 0 extension
        rows += [
            {"element": element, "quantity": "peak compression from the static position [m]", "value": -travel.min()},
            {"element": element, "quantity": "peak extension from the static position [m]", "value": travel.max()},
            {"element": element, "quantity": "fraction of time beyond its free length", "value": np.mean(o[name] > 0)},
        ]
    for name in (n for n in model.output_names if n.endswith("stop.penetration")):
        element = name.split(".")[0]
        engaged = o[name] > 0
        rows += [
            {"element": element, "quantity": "fraction of time engaged", "value": engaged.mean()},
            {
                "element": element,
                "quantity": "engagements per forcing period",
                "value": np.count_nonzero(np.diff(engaged.astype(int)) > 0) / periods,
            },
        ]
    rows.append({"element": "body", "quantity": "max |theta| [rad]", "value": float(np.abs(y[:, 1]).max())})
    rows.append({"element": "body", "quantity": "max x_b [m]", "value": float(y[:, 0].max())})
    return annotate(pd.DataFrame(rows), CONTACT_VALIDITY_COLUMNS)


def _wrapped(theta: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * np.asarray(theta, dtype=float)))


def fig3_comparison(bilateral: pd.DataFrame, contact: pd.DataFrame, stem: Path, units: Mapping[str, str]) -> list[Path]:
    """Fig. 3 of both models: max ``|x|`` against f, up and down, bilateral above, unilateral below.

    In the pitch panels a dotted line marks ``|theta| = pi``: above it the body has turned over
    (theta is the continuous angle, so its maximum counts the turns).

    Parameters
    ----------
    bilateral, contact : pandas.DataFrame
        The two frequency-response tables.
    stem : pathlib.Path
        Where to save.
    units : mapping of str to str
        Each coordinate's unit, for the axis labels.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    fig, axes = new_figure(2, 4, figsize=(19, 7.5), sharex=True, layout="constrained")
    for row, (name, table) in enumerate(
        (("bilateral (the paper's model)", bilateral), ("unilateral tyres + stops", contact))
    ):
        ok = table[table["status"] == "ok"]
        for ax, coord in zip(axes[row], C.COORDINATES):
            for sweep, style, color in (("up", "-", "C0"), ("down", "--", "C3")):
                g = ok[(ok["sweep"] == sweep) & (ok["coordinate"] == coord)]
                ax.plot(g["f"], g["max_abs"], style, color=color, lw=1.0, label=f"f {sweep}")
            ax.set_yscale("log")
            ax.set_title(name, fontsize=9)
            ax.set_ylabel(f"max |{symbol(coord)}| [{units[coord]}]")
            ax.grid(True, which="both", alpha=0.25)
            if coord == C.PITCH_COORDINATE and ok["max_abs"][ok["coordinate"] == coord].max() > np.pi:
                ax.axhline(np.pi, color="k", ls=":", lw=0.8)
                ax.annotate(
                    r"$|\theta| = \pi$: above it the body has turned over",
                    (0.02, np.pi),
                    xycoords=("axes fraction", "data"),
                    va="bottom",
                    fontsize=8,
                )
    for ax in axes[1]:
        ax.set_xlabel("forcing frequency f [Hz]")
    axes[0, 0].legend(fontsize=8)
    apart = departure_frequency(bilateral, contact)
    where = (
        f"the models differ above {apart:.2f} Hz (max |x_b| more than 10% apart, f up)"
        if np.isfinite(apart)
        else "the two agree"
    )
    fig.suptitle(f"Fig. 3 in both models (A = 0.08 m, alpha = pi/9): {where}")
    return save(fig, stem)


def departure_frequency(bilateral: pd.DataFrame, contact: pd.DataFrame, rel: float = 0.1) -> float:
    """The lowest f of the up sweep where the two models' max ``|x_b|`` differ by more than ``rel``.

    Parameters
    ----------
    bilateral, contact : pandas.DataFrame
        The two frequency-response tables.
    rel : float, optional
        The relative difference that counts as apart.

    Returns
    -------
    float
        The frequency [Hz], nan when they never part.
    """

    def up(table: pd.DataFrame) -> pd.Series:
        ok = table[(table["status"] == "ok") & (table["sweep"] == "up") & (table["coordinate"] == "x_b")]
        return ok.set_index("f")["max_abs"]

    a, b = up(bilateral).align(up(contact), join="inner")
    apart = (b - a).abs() > rel * a.abs()
    return float(apart.index[apart.to_numpy()].min()) if apart.any() else math.nan


def fig5_comparison(
    bilateral: tuple[pd.DataFrame, pd.DataFrame], contact: tuple[pd.DataFrame, pd.DataFrame], stem: Path
) -> list[Path]:
    """Fig. 5 of both models: theta at the section (wrapped into (-pi, pi]) and lambda_1 against alpha.

    Parameters
    ----------
    bilateral, contact : tuple of pandas.DataFrame
        Each model's section table and per-value table.
    stem : pathlib.Path
        Where to save.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    fig, axes = new_figure(3, 1, figsize=(11, 10), sharex=True, gridspec_kw={"height_ratios": [2.2, 2.2, 1.6]})
    ax_b, ax_c, ax_l = axes[:, 0]
    for ax, (section, _), name in ((ax_b, bilateral, "bilateral"), (ax_c, contact, "unilateral + stops")):
        ok = section[section["status"] == "ok"]
        ax.scatter(
            np.degrees(ok["value"]), _wrapped(ok["theta"]), s=0.5, color="k", alpha=0.5, linewidths=0, rasterized=True
        )
        ax.set_ylabel(r"$\theta(kT)$ [rad], wrapped" + "\n" + name)
        ax.grid(True, alpha=0.25)
    for (_, per_value), name, color in ((bilateral, "bilateral", "C0"), (contact, "unilateral + stops", "C3")):
        good = per_value[per_value["status"] == "ok"]
        ax_l.errorbar(
            np.degrees(good["value"]),
            good["lambda1"],
            yerr=3 * good["lambda1_stderr"],
            fmt=".-",
            ms=2,
            lw=0.7,
            color=color,
            label=f"{name} (bars: 3 standard errors)",
        )
    ax_l.axhline(0, color="0.5", lw=0.8)
    ax_l.set_ylabel(r"$\lambda_1$ [1/s]")
    ax_l.set_xlabel(r"$\alpha$ [deg]")
    ax_l.legend(fontsize=8)
    ax_l.grid(True, alpha=0.25)
    ax_b.set_title(
        "Fig. 5 in both models: theta at t = kT (k: the strobe index) and lambda_1 against alpha", fontsize=11
    )
    fig.tight_layout()
    return save(fig, stem)


#: The titles of the contact model's figures that follow the paper's protocols.
FIG3_TITLE = "Frequency response of the car that can leave the road (Fig. 3's protocol)"
FIG5_TITLE = r"The car that can leave the road: $\theta$ at the Poincare section vs $\alpha$ (Fig. 5's protocol)"
CHAOTIC_POINT_TITLES = (
    "The car that can leave the road: time histories at f = 3.6 Hz, alpha = pi/9 (Fig. 7's protocol)",
    "The car that can leave the road: Poincare maps (Fig. 8's protocol)",
)
CONTINUATION_TITLE = "The car that can leave the road: periodic branches by continuation, over its Fig. 3 sweeps"


def reproduce_contact(
    out: Path, bilateral: Mapping[str, StudyResult], *, executor: Any, progress: bool
) -> list[StudyResult]:
    """The paper's studies on the contact model into ``<out>/contact``, and the comparisons.

    Parameters
    ----------
    out
        ``halfcar paper``'s output directory.
    bilateral
        The bilateral model's results by study name (``frequency_response``, ``bifurcation_alpha``).
    executor, progress
        Where the sweeps run, and beside them the studies of one run (as jobs of the same
        executor); whether to show progress bars.

    Returns
    -------
    list of StudyResult
        One per study; names prefixed with ``contact_``.
    """
    model = load_model(CONTACT_MODEL)
    base = model.default_params()
    where = out / "contact"
    fig3 = figure3(model, base, where, executor=executor, progress=progress, title=FIG3_TITLE)
    single_runs = _single_run_studies(model, base, where, fig3, executor)  # beside the Fig. 5 sweep
    fig5 = figure5(model, base, where, executor=executor, progress=progress, title=FIG5_TITLE)
    continuation, chaotic, validity, convergence = gather(single_runs)
    results = [fig3, fig5, *chaotic, continuation, validity, convergence]
    writer = Writer("contact_comparison", model, base, out)
    b3, b5 = bilateral["frequency_response"], bilateral["bifurcation_alpha"]
    units = {coord: model.unit(coord) for coord in C.COORDINATES}
    writer.figure(fig3_comparison(b3.data["table"], fig3.data["table"], out / "contact_fig3_comparison", units))
    writer.figure(
        fig5_comparison(
            (b5.data["section"], b5.data["per_value"]),
            (fig5.data["section"], fig5.data["per_value"]),
            out / "contact_fig5_comparison",
        )
    )
    results.append(writer.result())
    for r in results:
        r.name = f"contact_{r.name}"
    return results


def _single_run_studies(
    model: Model, base: Mapping[str, float], where: Path, fig3: StudyResult, executor: Any
) -> list[Any]:
    """The contact model's studies of one run, as jobs of ``executor`` (the continuation, the longest, first)."""
    budget = {"title": CONTINUATION_TITLE, **CONTINUATION_BUDGET}
    ladder = {"periodic": CONTACT_PERIODIC_CASE, "coordinate": "x_b", "rk4_steps": ()}
    return [
        run_beside(executor, continuation_over_figure3, model, base, where, fig3, **budget),
        run_beside(executor, chaotic_point_studies, model, base, where, titles=CHAOTIC_POINT_TITLES),
        run_beside(executor, _validity, model, base, where),
        run_beside(executor, convergence_study, model, base, where, **ladder),
    ]


def _validity(model: Model, base: Mapping[str, float], where: Path) -> StudyResult:
    """The contact statistics of 400 s at the Fig. 7 point, after 100 s."""
    writer = Writer("validity", model, base, where)
    trajectory = simulate(
        model, base, VALIDITY_TRANSIENT_S + VALIDITY_DURATION_S, sample_dt=VALIDITY_DT, solver=SWEEP_SOLVER
    )
    keep = trajectory.t >= VALIDITY_TRANSIENT_S
    table = contact_validity(model, base, trajectory.t[keep], trajectory.y[keep])
    protocol = {
        "transient_s": VALIDITY_TRANSIENT_S,
        "duration_s": VALIDITY_DURATION_S,
        "sample_dt_s": VALIDITY_DT,
        "solver": SWEEP_SOLVER.as_dict(),
    }
    writer.table("contact_validity", table, protocol)
    return writer.result(table=table)


def wrapped_theta_fraction(section: pd.DataFrame, limit: float = math.pi / 2) -> float:
    """The fraction of strobe points with ``|theta|`` beyond ``limit`` (a car on its side or roof).

    Parameters
    ----------
    section : pandas.DataFrame
        A section table (column ``theta``, ``status``).
    limit : float
        The bound on the wrapped pitch [rad].

    Returns
    -------
    float
        The fraction (NaN without points).
    """
    ok = section[section["status"] == "ok"]
    return float(np.mean(np.abs(_wrapped(ok["theta"])) > limit)) if len(ok) else math.nan
