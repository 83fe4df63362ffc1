"""The reproduction report: every claim of the paper beside our numbers, in one document.

:func:`build_report` reads the tables that ``halfcar paper`` wrote (it computes no dynamics)
and writes ``report.md`` and a self-contained ``report.html``. The verdicts come from the
rules of :mod:`analysis.paper.claims`; the rendering from :mod:`analysis.paper.document`.
"""

from __future__ import annotations

import importlib.metadata
import json
import math
import platform
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from derivation import __version__

from ..engine.model import Model, load_model
from ..engine.tables import find_table, read_sidecar, read_table
from .claims import (
    NOT,
    PARTLY,
    REPRODUCED,
    Claim,
    claim_chaos,
    claim_d2,
    claim_damping_sensitivity,
    claim_jump,
    claim_lambda,
    claim_pitch_jumps,
    claim_strange_attractor,
    claim_unstable_region,
    claim_windows_and_crises,
    with_pitch_range,
)
from .constants import CAPTIONS, FIGURE_TITLES, MODEL, MODEL_SI, PAPER
from .document import Block, render_html, render_markdown
from .extensions import chaos_map_blocks, contact_blocks


def _version(distribution: str) -> str:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def _read(out: Path, name: str) -> pd.DataFrame | None:
    """The table ``name`` in ``out`` (CSV or Parquet), its sidecar's data dictionary in ``attrs``; None when absent."""
    return read_table(out / name) if find_table(out / name) is not None else None


#: Where the figures that are ours (not the paper's) stand in the report, by section.
OUR_FIGURES = {
    "spectrum": (
        "lyapunov_spectrum",
        "timeseries_correlation_sums",
        "timeseries_mutual_information",
        "timeseries_lyapunov",
    ),
    "continuation": ("continuation_f",),
    "convergence": ("convergence",),
}


def _protocol(out: Path, name: str) -> dict[str, Any]:
    """The protocol recorded in the sidecar of table ``name`` in ``out`` (empty when there is none)."""
    side = out / f"{name}.json"
    return dict(read_sidecar(side).get("protocol", {})) if side.exists() else {}


def _stem(out: Path, png: Path) -> str:
    """A figure's name: its path in ``out`` without the suffix (``contact/fig7_time_history``)."""
    return png.relative_to(out).with_suffix("").as_posix() if png.is_relative_to(out) else png.stem


def _title(stem: str) -> str:
    """A figure's short title for the contents; one in a subdirectory says which (``..., contact/``)."""
    folder, _, base = stem.rpartition("/")
    title = FIGURE_TITLES.get(base, base)
    return f"{title} ({folder}/)" if folder else title


def _number_sections(blocks: Sequence[Block]) -> None:
    """Number the sections in the order they stand (the extensions' and "other figures" included)."""
    for i, h in enumerate((x for x in blocks if x.kind == "h2"), start=1):
        h.text = f"{i}. {re.sub(r'^[0-9]+[.] ', '', h.text)}"  # (numbered once, also when rebuilt)


def _figures(out: Path, stems: Sequence[str], placed: set[str]) -> list[Block]:
    """Figure blocks for the stems whose PNG exists in ``out``, with their captions; marks them placed."""
    blocks = []
    for stem in stems:
        png = out / f"{stem}.png"
        if png.exists() and stem not in placed:
            caption = CAPTIONS.get(stem, "(No caption.)")
            paper = not caption.startswith("(No")
            title = _title(stem)
            blocks.append(Block("figure", path=png, caption=caption, paper_caption=paper, title=title, name=stem))
            placed.add(stem)
    return blocks


def _data(frame: pd.DataFrame, caption: str = "") -> Block:
    """A table of the run: headers with units from its data dictionary, columns equal on every row stated once."""
    return Block("table", frame=frame, caption=caption, fold_constants=True)


def gather_claims(out: Path) -> list[Claim]:
    """Every claim whose tables exist in ``out``, with its verdict.

    Parameters
    ----------
    out : pathlib.Path
        The directory of ``halfcar paper``'s tables.

    Returns
    -------
    list of Claim
        In the paper's order; a claim whose tables are missing is left out.
    """
    claims = []
    response, jumps = _read(out, "frequency_response"), _read(out, "frequency_response_jumps")
    if response is not None and jumps is not None:
        claims += [
            claim_jump(jumps, 1, PAPER.first_jump_hz),
            claim_jump(jumps, 2, PAPER.second_jump_hz),
            claim_unstable_region(response, jumps),
            claim_pitch_jumps(jumps),
        ]
    spectrum = _read(out, "lyapunov_spectrum")
    if spectrum is not None:
        claims += [claim_chaos(spectrum), claim_strange_attractor(spectrum)]
    c_r2u = _read(out, "lyapunov_c_r2u")
    if c_r2u is not None:
        claims.append(claim_damping_sensitivity(c_r2u))
    alpha_sweeps = [t for t in (_alpha_sweep(out, suffix) for suffix in ("", "_fig6a", "_fig6b")) if t is not None]
    if alpha_sweeps:
        claims.append(claim_windows_and_crises(alpha_sweeps))
    ts = _read(out, "timeseries_table")
    if ts is not None:
        claims += [claim_d2(ts), claim_lambda(ts)]
    return claims


def _alpha_sweep(out: Path, suffix: str) -> pd.DataFrame | None:
    """An alpha sweep's per-value table with its section's pitch range; None when either table is absent."""
    per_value, section = _read(out, f"lyapunov_alpha{suffix}"), _read(out, f"bifurcation_alpha{suffix}")
    return with_pitch_range(per_value, section) if per_value is not None and section is not None else None


def require_tables(out: Path) -> None:
    """Refuse a directory from whose tables no claim can be computed (a report of nothing).

    Parameters
    ----------
    out : pathlib.Path
        The directory the report would be built from.

    Raises
    ------
    FileNotFoundError, ValueError
        ``out`` is missing, or holds neither ``run.json`` nor the tables of any claim.
    """
    if not out.is_dir():
        raise FileNotFoundError(f"no directory {out}: run `halfcar paper --out {out}` first")
    if not (out / "run.json").exists() and not gather_claims(out):
        raise ValueError(
            f"{out} holds no tables of `halfcar paper` from which a claim is computed: "
            f"run `halfcar paper --out {out}` first"
        )


def build_report(out: Path | str) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` from the tables in ``out``.

    Parameters
    ----------
    out : pathlib.Path or str
        The directory of ``halfcar paper``'s tables; the report is written there.

    Returns
    -------
    tuple of pathlib.Path
        The HTML and the Markdown file.

    Raises
    ------
    FileNotFoundError, ValueError
        ``out`` is missing, or holds neither ``run.json`` nor the tables of any claim.
    """
    out = Path(out)
    require_tables(out)
    model = load_model(MODEL)
    claims = gather_claims(out)
    run = json.loads((out / "run.json").read_text()) if (out / "run.json").exists() else {}
    b = _claims_section(claims) + _model_section(model, model.default_params())
    b.append(Block("h2", "The figures, beside the paper's captions"))
    placed: set[str] = set()
    ours = {stem for stems in OUR_FIGURES.values() for stem in stems}
    b += _figures(out, [stem for stem in CAPTIONS if stem not in ours], placed)
    b += _spectrum_section(out, placed) + _continuation_section(out, placed)
    b += _convergence_section(out, placed) + _validity_section(out)
    b += _extensions(out, claims, placed)
    pngs = [p for p in out.rglob("*.png") if not p.stem.startswith("report") and ".parts" not in p.parts]
    rest = _figures(out, sorted(_stem(out, p) for p in pngs), placed)
    if rest:  # every figure of the run is shown, also one whose section is missing or that has no caption
        b += [Block("h2", "Other figures of the run"), *rest]
    b += _provenance_section(model, run)
    _number_sections(b)
    md = out / "report.md"
    md.write_text(render_markdown(b, out))
    page = out / "report.html"
    page.write_text(render_html(b, "Zhu & Ishitobi (2004), reproduced"))
    return page, md


def _extensions(out: Path, claims: list[Claim], placed: set[str]) -> list[Block]:
    """The sections beyond the paper (the contact model, the chaos map), their figures marked as placed."""
    extensions = contact_blocks(out, claims, gather_claims(out / "contact")) + chaos_map_blocks(out)
    for x in extensions:
        if x.kind == "figure" and x.path is not None:
            x.name = x.name or _stem(out, x.path)
            x.title = x.title or _title(x.name)
            placed.add(x.name)
    return extensions


def _claims_section(claims: list[Claim]) -> list[Block]:
    """The title, the tally of verdicts and the table of claims."""
    b: list[Block] = [Block("h1", "Zhu & Ishitobi (2004), reproduced")]
    counts = {v: sum(c.verdict == v for c in claims) for v in (REPRODUCED, PARTLY, NOT)}
    b.append(
        Block(
            "p",
            (
                "Q. Zhu, M. Ishitobi, Chaos and bifurcations in a nonlinear vehicle model, J. Sound Vib. 275 (2004) 1136-1146. "
                f"Every claim of its Section 3 beside our numbers: **{counts[REPRODUCED]} reproduced, {counts[PARTLY]} partly, {counts[NOT]} not**. "
                "Each verdict is computed from the tables in this directory by the rule beside it (`analysis/paper/claims.py`)."
            ),
        )
    )
    b.append(Block("h2", "Claims"))
    b.append(
        Block(
            "table",
            frame=pd.DataFrame(
                [
                    {"claim": c.topic, "the paper": c.paper, "ours": c.ours, "verdict": c.verdict, "rule": c.rule}
                    for c in claims
                ]
            ),
        )
    )

    return b


def _model_section(model: Model, p: dict[str, float]) -> list[Block]:
    """The model, the units of eq. (1), the static deflections and the parameters."""
    b: list[Block] = [Block("h2", "The model")]
    b.append(
        Block(
            "p",
            (
                "The 4-DOF half-car of the paper's Fig. 1: body heave x_b and pitch theta (positive lowers the front), front and rear "
                "wheel heave x_f, x_r, all zero at the static equilibrium. Power-law springs f = k sgn(D)|D|^n (eq. (1)), asymmetric "
                "suspension dampers (eqs. (2)-(3)), viscous tyre dampers (eq. (4)), road inputs A sin(2 pi f t) and A sin(2 pi f t + alpha). "
                "The equations were derived from a Lagrangian and proven equal to the printed eqs. (7)-(10) after correcting two typos in "
                "eq. (9) (`generated/derivation_report.md`)."
            ),
        )
    )
    b.append(
        Block(
            "p",
            (
                "**Units of eq. (1).** The paper gives D in cm and k in N/cm while Table 1 lists k in N/m. We read eq. (1) as written: "
                "F = (k/100) sgn(D)|100 D|^n with D in metres (the default model); the plain SI reading F = k sgn(D)|D|^n is the model "
                "`halfcar_si`. Only the cm reading is chaotic at f = 3.6 Hz, alpha = pi/9 (the SI reading is period-1 there)."
            ),
        )
    )
    d_cm = model.derived(p)
    d_si = load_model(MODEL_SI).derived()
    b.append(
        Block(
            "table",
            caption="Static deflections from eq. (1) and the static load split, both readings",
            frame=pd.DataFrame(
                [
                    {"deflection": k, "cm reading [mm]": d_cm[k] * 1e3, "SI reading [mm]": d_si[k] * 1e3}
                    for k in d_cm
                    if k.startswith("Delta")
                ]
            ),
        )
    )
    b.append(
        Block(
            "table",
            caption="Parameters (Table 1, Section 3; g is not given in the paper)",
            frame=pd.DataFrame(
                [
                    {"name": n, "value": p[n], "unit": i.unit, "description": i.description}
                    for n, i in model.parameters.items()
                ]
            ),
        )
    )

    return b


def _our_estimates(ts: pd.DataFrame, exact: float) -> str:
    """What our own estimates of the Section 3 table show, over those that found something in their series."""
    wolf, ros, d2 = (ts[c].to_numpy(float) for c in ("lambda_wolf_bits", "lambda_rosenstein_bits", "d2"))
    wolf, ros, d2 = wolf[np.isfinite(wolf)], ros[np.isfinite(ros)], d2[np.isfinite(d2)]
    text = []
    if wolf.size and ros.size:
        text.append(
            f"Our own Wolf estimates from the same kind of series spread by a factor {wolf.max() / wolf.min():.1f} and "
            f"Rosenstein's method stays within {100 * np.max(np.abs(ros / exact - 1)):.0f} % of the exact value."
        )
    if d2.size:
        text.append(
            f"The correlation dimensions we find ({d2.min():.1f}-{d2.max():.1f}) sit just below the Kaplan-Yorke dimension "
            f"{ts['kaplan_yorke'].iloc[0]:.2f} of the exact spectrum, as D2 should; the paper's values near 2 are not "
            "consistent with that spectrum."
        )
    if "status" in ts and (ts["status"] != "ok").any():
        text.append("Some of our estimates found too little in their series: the table's message says which and why.")
    return " ".join(text)


def _spectrum_section(out: Path, placed: set[str]) -> list[Block]:
    """The exact spectrum beside the paper's time-series estimates."""
    b: list[Block] = [Block("h2", "The exact spectrum beside the paper's time-series estimates")]
    ts = _read(out, "timeseries_table")
    spectrum = _read(out, "lyapunov_spectrum")
    if spectrum is not None:
        run = _protocol(out, "lyapunov_spectrum")
        periods = f"{run.get('n_transient_periods', '?')} transient + {run.get('n_periods', '?')} periods"
        b.append(
            _data(spectrum, f"Lyapunov spectrum from the variational equations (f = 3.6 Hz, alpha = pi/9; {periods})")
        )
    if ts is not None:
        run = _protocol(out, "timeseries_table")
        sampling = f"{run.get('samples', '?')} samples every {run.get('dt', '?')} s after {run.get('discard_periods', '?')} cycles"
        b.append(_data(ts, f"The paper's Section 3 table beside ours ({sampling})"))
        exact = float(ts["lambda_exact_bits"].iloc[0])
        paper = ts["lambda_paper_bits"].to_numpy()
        b.append(
            Block(
                "p",
                (
                    f"One attractor has one largest Lyapunov exponent: {exact:.2f} bits/s from the variational equations, whatever coordinate "
                    f"one looks at. The paper's four estimates spread over a factor {paper.max() / paper.min():.0f} "
                    f"({paper.min():.2f}-{paper.max():.2f} bits/s) and lie {paper.min() / exact:.1f} to {paper.max() / exact:.0f} times above it, so the "
                    "spread is the estimator's (projection onto one coordinate, embedding, the replacement and evolution parameters of "
                    "Wolf's algorithm), not a property of the dynamics. " + _our_estimates(ts, exact)
                ),
            )
        )
    b += _figures(out, OUR_FIGURES["spectrum"], placed)

    return b


def _continuation_section(out: Path, placed: set[str]) -> list[Block]:
    """What the jumps of Fig. 3 are, from continuation (when it ran)."""
    b: list[Block] = []
    labelled = _read(out, "frequency_response_jumps_labelled")
    if labelled is not None:
        b.append(Block("h2", "What the jumps of Fig. 3 are (continuation)"))
        b.append(
            Block(
                "p",
                "Each jump of the sweeps beside the bifurcation of a periodic branch that causes it (nearest within 0.02 Hz, two sweep steps).",
            )
        )
        b.append(_data(labelled))
        b += _figures(out, OUR_FIGURES["continuation"], placed)

    return b


def _convergence_section(out: Path, placed: set[str]) -> list[Block]:
    """The derivation's proof in words and the tolerance ladder."""
    b: list[Block] = [Block("h2", "Derivation and convergence")]
    b.append(
        Block(
            "p",
            (
                "The derivation audit (`generated/derivation_report.md`) proves the Euler-Lagrange equations equal to the corrected printed "
                "ones for both readings of eq. (1), symbolically (the difference expands to zero) and at 200 random states (to 1e-12), shows "
                "that the uncorrected eq. (9) does not match, and that the zero state is an equilibrium with the static deflections above. "
                "The compiled right-hand side and Jacobian are tested against SymPy and finite differences."
            ),
        )
    )
    conv = _read(out, "convergence")
    if conv is not None:
        shown = [
            "method",
            "rtol",
            "steps_per_period",
            "wall_s_section",
            "err_t10",
            "wasserstein_section",
            "wasserstein_floor",
            "periodic_max_diff",
            "lambda1",
            "lambda1_stderr",
        ]
        b.append(
            _data(
                conv[[c for c in shown if c in conv]],
                "Tolerance ladder (halfcar convergence): error at t = 10 s, the chaotic section's distribution (Wasserstein distance of theta at the section; floor: two reference runs started 1e-9 apart), a periodic section pointwise, lambda_1",
            )
        )
    b += _figures(out, OUR_FIGURES["convergence"], placed)

    return b


def _validity_section(out: Path) -> list[Block]:
    """Where the motion leaves the range in which the model is a car (when it ran)."""
    b: list[Block] = []
    validity = _read(out, "physical_validity")
    if validity is not None:
        b.append(Block("h2", "Physical validity"))
        frac = dict(zip(validity["condition"], validity["fraction_of_time"]))
        b.append(
            Block(
                "p",
                (
                    "In the chaotic regime of Figs. 7-8 the motion leaves the range where the model describes a vehicle for much of the time: "
                    f"a tyre spring is in tension (the real wheel would have left the road; the model's bilateral tyre pulls it down) "
                    f"{frac.get('either tyre in tension', math.nan):.0%} of the time, the suspension springs are stretched beyond their free "
                    f"length {frac.get('front suspension beyond its free length', math.nan):.0%} (front) and "
                    f"{frac.get('rear suspension beyond its free length', math.nan):.0%} (rear) of the time. The chaos the paper finds lives in "
                    "this regime; a model with unilateral tyre contact and suspension travel limits may behave quite differently."
                ),
            )
        )
        b.append(_data(validity))

    return b


def _provenance_section(model: Model, run: dict[str, Any]) -> list[Block]:
    """Versions, the code hash, the machine and each study's run time."""
    b: list[Block] = [Block("h2", "Provenance")]
    versions = ", ".join(
        f"{name} {_version(name)}" for name in ("numpy", "scipy", "pandas", "sympy", "cffi", "matplotlib")
    )
    prov = [
        f"halfcar-chaos {__version__}; generated-code SHA-256 {model.code_hash}",
        f"Python {platform.python_version()}, {versions}",
        f"machine: {platform.machine()}, {platform.system()}",
    ]
    b.append(Block("list", items=prov))
    if run.get("studies"):
        b.append(
            Block(
                "table",
                caption=(
                    "Run time of each study (s); the studies of one run ran beside the sweeps on the same "
                    "workers, so the times overlap, and 'all' is the wall time"
                ),
                frame=pd.DataFrame(
                    [{"study": k, "seconds": v["seconds"]} for k, v in run["studies"].items()]
                    + [{"study": "all", "seconds": run.get("seconds", math.nan)}]
                ),
            )
        )
    return b
