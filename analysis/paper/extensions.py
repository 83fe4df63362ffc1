"""The report's sections beyond the paper: the car that can leave the road, and the chaos map.

Each function reads the tables ``halfcar paper`` wrote (it computes no dynamics) and returns
the report's blocks; every number in the text is read from a table of the run.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..engine.tables import find_table, read_sidecar, read_table
from . import constants as C
from .claims import Claim
from .document import Block

CONTACT_CAPTIONS = {
    "contact_fig3_comparison": "Fig. 3's protocol in both models: max |x| with f swept up (solid) and down (dashed); above the paper's bilateral model, below the car with unilateral tyres and travel stops. theta is the continuous pitch angle: above the dotted line |theta| = pi the body has turned over.",
    "contact_fig5_comparison": "Fig. 5's protocol in both models: theta at the section (wrapped into (-pi, pi], since the unilateral car turns over) and lambda_1 with three standard errors.",
    "contact/fig7_time_history": "Fig. 7's protocol (f = 3.6 Hz, alpha = pi/9, after {discard_periods} cycles) for the car that can leave the road.",
    "contact/fig8_poincare_map": "Fig. 8's protocol for the car that can leave the road.",
    "contact/lyapunov_spectrum": "The Lyapunov spectrum of the car that can leave the road (variational equations with the saltation matrix at every touch-down).",
    "contact/continuation_f": "Periodic branches of the car that can leave the road (seeds every 0.5 Hz, at most 300 orbits per branch).",
    "contact/fig3_frequency_response": "Fig. 3's protocol for the car that can leave the road, each coordinate on its own (the comparison above puts it under the bilateral model's).",
    "contact/fig5_bifurcation_alpha": "Fig. 5's protocol for the car that can leave the road: theta at the section against alpha, with lambda_1.",
    "contact/convergence": "The tolerance ladder of the car that can leave the road (its periodic case: A = 25 mm at 3 Hz, where the front wheel leaves the road).",
}


def _read(path: Path) -> pd.DataFrame | None:
    """The table at ``path`` (CSV or Parquet), its sidecar's data dictionary in ``attrs``; None when absent."""
    return read_table(path) if find_table(path) is not None else None


def _value(table: pd.DataFrame, element: str, quantity: str) -> float:
    rows = table[(table["element"] == element) & (table["quantity"] == quantity)]
    return float(rows["value"].iloc[0]) if len(rows) else math.nan


def contact_blocks(out: Path, bilateral: list[Claim], unilateral: list[Claim]) -> list[Block]:
    """The section "the paper's results in a car that can leave the road".

    Parameters
    ----------
    out : pathlib.Path
        ``halfcar paper``'s output directory (the contact model's tables are in ``contact/``).
    bilateral, unilateral : list of Claim
        The claims evaluated on the paper's model and on the contact model's tables.

    Returns
    -------
    list of Block
        Empty when the contact model's tables are missing.
    """
    validity = _read(out / "contact" / "contact_validity.csv")
    spectrum = _read(out / "contact" / "lyapunov_spectrum.csv")
    if validity is None or spectrum is None:
        return []
    b = [Block("h2", "The paper's results in a car that can leave the road")]
    off = np.mean([_value(validity, w, "fraction of time off the road") for w in ("front_tyre", "rear_tyre")])
    lam, se = float(spectrum["nats_per_s"].iloc[0]), float(spectrum["stderr_nats_per_s"].iloc[0])
    theta_max = _value(validity, "body", "max |theta| [rad]")
    road_g = C.CHAOTIC_POINT["A"] * (2 * math.pi * C.CHAOTIC_POINT["f"]) ** 2 / 9.81
    motion = "chaotic" if lam > 3 * se else "not chaotic (lambda_1 within three standard errors of zero or below)"
    verdict = (
        f"The paper's road ({C.CHAOTIC_POINT['A'] * 1e3:.0f} mm at {C.CHAOTIC_POINT['f']} Hz: {road_g:.1f} g of vertical "
        "acceleration) throws a car that can leave the road off it most of the time"
        + (", and the body turns over" if theta_max > math.pi / 2 else "")
        + (
            ". The motion stays chaotic, but it is the chaos of a car thrown through the air"
            if lam > 3 * se
            else ". The motion is no longer chaotic"
        )
        + ": the paper's results rest on a tyre that pulls the wheel back to the road. "
        "The claims below say which of its results survive."
        if off > 0.5
        else "The car keeps to the road most of the time; the claims below say which of the paper's results survive."
    )
    b.append(
        Block(
            "p",
            (
                "`halfcar_contact` is the paper's model (the cm reading of eq. (1), Table 1) with two changes that make it a car: "
                "unilateral tyres (the road pushes, never pulls; eq. (4) while compressed, nothing off the road, the touch-down "
                "jump of the damper force kept and handled by the saltation matrix) and jounce and rebound travel stops "
                "(`derivation/models/contact.py`; the formulas in `generated/derivation_report.md`). The same protocols give: "
                f"at the paper's chaotic point (f = 3.6 Hz, alpha = pi/9) the wheels are off the road {off:.0%} of the time, "
                f"the body rises up to {_value(validity, 'body', 'max x_b [m]'):.1f} m and max |theta| = {theta_max:.1f} rad; "
                f"the motion is {motion} (lambda_1 = {lam:+.2f} +- {se:.2f} 1/s). " + verdict
            ),
        )
    )
    rows = []
    by_topic = {c.topic: c for c in unilateral}
    for c in bilateral:
        u = by_topic.get(c.topic)
        rows.append(
            {
                "claim": c.topic,
                "bilateral model": c.ours,
                "verdict (bilateral)": c.verdict,
                "car that can leave the road": u.ours if u else "(not computed)",
                "verdict (unilateral)": u.verdict if u else "",
            }
        )
    b.append(Block("table", caption="Claim by claim, the same rules on both models' tables", frame=pd.DataFrame(rows)))
    b.append(
        Block(
            "table",
            caption="How the motion at the Fig. 7 point uses the contacts and stops (400 s after 100 s)",
            frame=validity,
        )
    )
    return b + _contact_figures(out)


def _contact_figures(out: Path) -> list[Block]:
    """The contact model's figures that exist, with their captions (protocol numbers from the sidecars)."""
    recorded = out / "contact" / "time_history.json"
    discard = read_sidecar(recorded).get("protocol", {}).get("discard_periods", "?") if recorded.exists() else "?"
    return [
        Block("figure", path=out / f"{stem}.png", caption=caption.format(discard_periods=discard), paper_caption=False)
        for stem, caption in CONTACT_CAPTIONS.items()
        if (out / f"{stem}.png").exists()
    ]


def _settled_sentence(ok: pd.DataFrame) -> str:
    """How many points stopped integrating on a settled periodic orbit (empty for a table without the column)."""
    if "settled_at" not in ok:
        return ""
    settled = ok["settled_at"] > 0
    median = f", at period {ok.loc[settled, 'settled_at'].median():.0f} at the median" if settled.any() else ""
    return (
        f" {settled.mean():.0%} of the points settled on a stable periodic orbit before their window{median}; "
        "their window is computed from the orbit (`settled_at`; the methods page of the docs says how)."
    )


def chaos_map_blocks(out: Path) -> list[Block]:
    """The chaos map of the (f, alpha) plane, next to the paper's Fig. 5 line.

    Parameters
    ----------
    out : pathlib.Path
        ``halfcar paper``'s output directory.

    Returns
    -------
    list of Block
        Empty when the map's table is missing.
    """
    table = _read(out / "chaos_map_f_alpha.csv")
    if table is None:
        return []
    ok = table[table["status"] == "ok"]
    chaotic = ok["motion"] == "chaotic"
    periodic = ok["motion"].str.startswith("period-")
    line = ok[np.isclose(ok["f"], 3.6)]
    b = [Block("h2", "Chaos map of the (f, alpha) plane")]
    b.append(
        Block(
            "p",
            (
                f"lambda_1 and the attractor's period at {len(table)} points (f = {ok['f'].min():g} ... {ok['f'].max():g} Hz, "
                f"alpha = 0 ... {np.degrees(ok['alpha'].max()):.0f} degrees), each with Figs. 4-6's protocol (1190 transient + 250 "
                f"measured periods from rest). Chaotic (lambda_1 above three standard errors): {chaotic.mean():.0%} of the plane; "
                f"periodic: {periodic.mean():.0%}; the rest quasi-periodic or of long period. Along the paper's Fig. 5 line "
                f"(f = 3.6 Hz) {np.mean(line['motion'] == 'chaotic') if len(line) else math.nan:.0%} of the alphas are chaotic."
                + _settled_sentence(ok)
            ),
        )
    )
    png = out / "chaos_map_f_alpha.png"
    if png.exists():
        b.append(
            Block(
                "figure",
                path=png,
                caption="(No figure in the paper.) lambda_1 over (f, alpha): red above zero, blue below; hatched: neither periodic nor chaotic (no period, lambda_1 not three standard errors above zero), so an unhatched red cell without a period number is chaotic; numbers: the period; the dashed line is Fig. 5's cut, the star Fig. 7's point.",
                paper_caption=False,
            )
        )
    counts = ok["motion"].value_counts().rename_axis("motion").reset_index(name="points")
    b.append(Block("table", caption="Points of the map by motion", frame=counts))
    return b
