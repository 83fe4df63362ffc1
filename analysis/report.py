"""The reproduction report: every claim of the paper beside our numbers, in one document.

:func:`build_report` reads the tables that ``halfcar paper`` wrote (it computes no dynamics) and
writes ``report.md`` and a self-contained ``report.html`` (figures embedded as data URIs, no
network needed). The verdict of each claim comes from a rule applied to the tables; the rules
are the ``claim_*`` functions below and are tested on synthetic tables.
:func:`check_in_browser` opens the HTML in headless Chromium, takes a screenshot and counts
images that failed to load.
"""

from __future__ import annotations

import base64
import html
import json
import math
import platform
import re
import shutil
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

REPRODUCED, PARTLY, NOT = "reproduced", "partly", "not reproduced"
JUMP_MERGE_HZ = 0.025


@dataclass
class Claim:
    topic: str
    paper: str
    ours: str
    verdict: str
    rule: str


# --------------------------------------------------------------- verdict rules


def by_distance(distance: float, ok: float, partly: float) -> str:
    if not math.isfinite(distance):
        return NOT
    return REPRODUCED if distance <= ok else (PARTLY if distance <= partly else NOT)


def jump_events(
    jumps: pd.DataFrame, sweep: str, coordinates: Sequence[str] | None = None, f_min: float = 1.0
) -> list[float]:
    """Distinct jump frequencies of one sweep: jump rows within JUMP_MERGE_HZ of each other merged."""
    rows = jumps[jumps["sweep"] == sweep]
    if coordinates is not None:
        rows = rows[rows["coordinate"].isin(coordinates)]
    mids = sorted(0.5 * (rows["f_before"] + rows["f_after"]))
    events: list[list[float]] = []
    for f in mids:
        if f < f_min:
            continue
        if events and f - events[-1][-1] <= JUMP_MERGE_HZ:
            events[-1].append(f)
        else:
            events.append([f])
    return [float(np.mean(e)) for e in events]


def claim_jump(jumps: pd.DataFrame, ordinal: int, expected: float) -> Claim:
    """The paper's n-th jump of the up sweep (heave coordinates) against our n-th."""
    events = jump_events(jumps, "up", ["x_b", "x_f", "x_r"])
    ours = events[ordinal - 1] if len(events) >= ordinal else math.nan
    nearest = min(events, key=lambda f: abs(f - expected)) if events else math.nan
    verdict = by_distance(abs(ours - expected), 0.1, 0.3)
    if verdict == NOT and abs(nearest - expected) <= 0.3:
        verdict = PARTLY
    word = {1: "first", 2: "second"}.get(ordinal, f"{ordinal}th")
    return Claim(
        f"Fig. 3: {word} jump (f increasing)",
        f'"the {word} jump is observed at f = {expected} Hz"',
        f"our {word} up-sweep jump of the heave coordinates: {ours:.2f} Hz; nearest: {nearest:.2f} Hz"
        + f" (all up-sweep jumps of the heave coordinates above 1 Hz: {', '.join(f'{f:.2f}' for f in events)} Hz)",
        verdict,
        "reproduced if our jump of the same rank is within 0.1 Hz, partly if it or the nearest jump is within 0.3 Hz",
    )


def unstable_region(response: pd.DataFrame, jumps: pd.DataFrame, rel: float = 0.1) -> tuple[float, float]:
    """From the lowest to the highest frequency (above 1 Hz) where the up and down sweeps differ
    by more than ``rel`` in some coordinate, or a jump occurs."""
    ok = response[response["status"] == "ok"]
    pivot = ok.pivot_table(index=["f", "coordinate"], columns="sweep", values="max_abs")
    diff = (pivot["up"] - pivot["down"]).abs() / pivot[["up", "down"]].max(axis=1)
    freqs = [f for (f, _), d in diff.items() if d > rel and f > 1.0]
    freqs += [f for f in jump_events(jumps, "up") + jump_events(jumps, "down")]
    return (min(freqs), max(freqs)) if freqs else (math.nan, math.nan)


def claim_unstable_region(
    response: pd.DataFrame, jumps: pd.DataFrame, expected: tuple[float, float] = (3.0, 5.4)
) -> Claim:
    lo, hi = unstable_region(response, jumps)
    inter = max(0.0, min(hi, expected[1]) - max(lo, expected[0]))
    union = max(hi, expected[1]) - min(lo, expected[0])
    overlap = inter / union if union > 0 else 0.0
    ends = max(abs(lo - expected[0]), abs(hi - expected[1]))
    verdict = REPRODUCED if ends <= 0.2 else (PARTLY if overlap >= 0.5 else NOT)
    return Claim(
        "Fig. 3: unstable region",
        f'"the responses of the system have instability region as {expected[0]} < f < {expected[1]} Hz"',
        f"up and down sweeps differ, or jump, between {lo:.2f} and {hi:.2f} Hz (overlap with the paper's interval {overlap:.0%})",
        verdict,
        "reproduced if both ends are within 0.2 Hz; partly if the intervals overlap by half their union or more",
    )


def claim_pitch_jumps(jumps: pd.DataFrame) -> Claim:
    counts = {
        c: len(jump_events(jumps, "up", [c])) + len(jump_events(jumps, "down", [c]))
        for c in ("x_b", "theta", "x_f", "x_r")
    }
    more = counts["theta"] > max(counts[c] for c in ("x_b", "x_f", "x_r"))
    return Claim(
        "Fig. 3(b): pitch",
        '"this diagram exhibits a more complicated and different behavior ... more jumps in the diagram as the forcing frequency increased or decreased"',
        "distinct jumps per coordinate (both sweeps): " + ", ".join(f"{c} {n}" for c, n in counts.items()),
        REPRODUCED if more else NOT,
        "reproduced if theta has more jumps than each heave coordinate",
    )


def claim_chaos(spectrum: pd.DataFrame) -> Claim:
    lam, se = float(spectrum["nats_per_s"].iloc[0]), float(spectrum["stderr_nats_per_s"].iloc[0])
    return Claim(
        "Figs. 7-8: chaos at f = 3.6 Hz, alpha = pi/9",
        '"These results indicated that the responses of the system were chaotic."',
        f"largest Lyapunov exponent from the variational equations {lam:+.3f} +- {se:.3f} 1/s ({lam / math.log(2):+.3f} bits/s)",
        REPRODUCED if lam > 3 * se else (PARTLY if lam > 0 else NOT),
        "reproduced if lambda_1 exceeds three standard errors",
    )


def claim_strange_attractor(spectrum: pd.DataFrame) -> Claim:
    lam = float(spectrum["nats_per_s"].iloc[0])
    ky_flow = float(spectrum["kaplan_yorke"].iloc[0])
    return Claim(
        "Fig. 8: strange attractor",
        '"Fig. 8 shows that the strange attractors exist."',
        f"Kaplan-Yorke dimension {ky_flow:.2f} (flow), {ky_flow - 1:.2f} for the Poincare map; lambda_1 = {lam:+.3f} 1/s",
        REPRODUCED if lam > 0 and ky_flow - 1 > 1 else NOT,
        "reproduced if lambda_1 > 0 and the Poincare map's Kaplan-Yorke dimension exceeds 1 (a fractal, not a curve)",
    )


def _runs(labels: Sequence[str]) -> list[tuple[str, int, int]]:
    runs: list[tuple[str, int, int]] = []
    for i, label in enumerate(labels):
        if runs and runs[-1][0] == label:
            runs[-1] = (label, runs[-1][1], i)
        else:
            runs.append((label, i, i))
    return runs


def claim_damping_sensitivity(per_value: pd.DataFrame) -> Claim:
    motion = per_value["motion"].tolist()
    values = per_value["value"].to_numpy()
    pairs = [
        (values[i], values[i + 1])
        for i in range(len(motion) - 1)
        if (motion[i] == "chaotic") != (motion[i + 1] == "chaotic") and "failed" not in (motion[i], motion[i + 1])
    ]
    step = float(np.median(np.diff(values))) if len(values) > 1 else math.nan
    n_chaotic = sum(m == "chaotic" for m in motion)
    return Claim(
        "Fig. 4: sensitivity to c_r2u",
        '"the periodic responses of the model may jump to chaotic one even there is only a small change in damping coefficients"',
        f"{n_chaotic} of {len(motion)} values chaotic; {len(pairs)} neighbouring pairs one {step:.0f} kg/s step apart where the motion changes between chaotic and not"
        + (f", e.g. {pairs[0][0]:.0f} -> {pairs[0][1]:.0f} kg/s" if pairs else ""),
        REPRODUCED if pairs else NOT,
        "reproduced if some pair of neighbouring values (one step of the diagram) is chaotic at one and periodic or quasi-periodic at the other",
    )


def claim_windows_and_crises(
    per_value: pd.DataFrame, ranges: Sequence[tuple[float, float]] = ((0.0, math.pi / 3), (1.6 * math.pi, 2 * math.pi))
) -> Claim:
    findings, verdicts = [], []
    for lo, hi in ranges:
        part = per_value[(per_value["value"] > lo - 1e-9) & (per_value["value"] < hi + 1e-9)].reset_index(drop=True)
        motion = part["motion"].tolist()
        chaotic = [i for i, m in enumerate(motion) if m == "chaotic"]
        windows = [
            r
            for r in _runs(motion)
            if r[0].startswith("period-") and chaotic and chaotic[0] < r[1] and r[2] < chaotic[-1]
        ]
        spread = part["section_spread"].to_numpy()
        crises = [
            float(np.degrees(part["value"].iloc[i + 1]))
            for i in range(len(part) - 1)
            if (motion[i] == "chaotic" or motion[i + 1] == "chaotic")
            and max(spread[i], spread[i + 1]) > 2 * max(min(spread[i], spread[i + 1]), 1e-12)
        ]
        ok = bool(chaotic) and bool(windows) and bool(crises)
        verdicts.append(REPRODUCED if ok else (PARTLY if chaotic else NOT))
        findings.append(
            f"{np.degrees(lo):.0f}-{np.degrees(hi):.0f} deg: {len(chaotic)} chaotic values, {len(windows)} periodic windows inside the chaotic range"
            + (
                " (" + ", ".join(f"{w[0]} at {np.degrees(part['value'][w[1]]):.0f}" for w in windows[:3]) + ")"
                if windows
                else ""
            )
            + f", {len(crises)} abrupt changes of the attractor's size at chaotic values"
        )
    order = [REPRODUCED, PARTLY, NOT]
    return Claim(
        "Figs. 5-6: period windows and crises",
        '"These bifurcation diagrams exhibit period windows and crisis as the time delay alpha is around 0 < alpha < pi/3 and 1.6 pi < alpha < 2 pi."',
        "; ".join(findings),
        max(verdicts, key=order.index),
        "reproduced if each range holds chaotic values, a periodic window between chaotic ones, and a crisis (the section's extent changes by more than 2x between neighbouring values, one of them chaotic)",
    )


def claim_d2(table: pd.DataFrame) -> Claim:
    parts, verdicts = [], []
    for r in table.to_dict("records"):
        verdicts.append(by_distance(abs(r["d2"] - r["d2_paper"]), 0.2, 0.5))
        parts.append(f"{r['coordinate']} {r['d2_paper']:.2f} vs {r['d2']:.2f} +- {r['d2_error']:.2f}")
    order = [REPRODUCED, PARTLY, NOT]
    return Claim(
        "Section 3: correlation dimension D2",
        "D2 = 2.02, 1.64, 2.01, 1.69 for x_b, theta, x_f, x_r",
        "paper vs ours: " + "; ".join(parts),
        max(verdicts, key=order.index),
        "per coordinate reproduced if within 0.2, partly if within 0.5; the claim takes the worst coordinate",
    )


def claim_lambda(table: pd.DataFrame) -> Claim:
    parts, verdicts = [], []
    for r in table.to_dict("records"):
        ratio = r["lambda_wolf_bits"] / r["lambda_paper_bits"]
        verdicts.append(REPRODUCED if abs(ratio - 1) <= 0.25 else (PARTLY if 0.5 <= ratio <= 2.0 else NOT))
        parts.append(f"{r['coordinate']} {r['lambda_paper_bits']:.2f} vs {r['lambda_wolf_bits']:.2f}")
    exact = float(table["lambda_exact_bits"].iloc[0])
    order = [REPRODUCED, PARTLY, NOT]
    return Claim(
        "Section 3: dominant Lyapunov exponents (Wolf et al.)",
        "lambda = 0.78, 6.32, 2.32, 3.93 bits/s for x_b, theta, x_f, x_r",
        "paper vs ours (Wolf): " + "; ".join(parts) + f" bits/s; exact lambda_1 of the attractor: {exact:.2f} bits/s",
        max(verdicts, key=order.index),
        "per coordinate reproduced if our Wolf estimate is within 25 %, partly if within a factor 2; the claim takes the worst coordinate",
    )


# ------------------------------------------------------------------ document


@dataclass
class Block:
    kind: str  # "h1", "h2", "p", "table", "figure", "list"
    text: str = ""
    frame: pd.DataFrame | None = None
    path: Path | None = None
    caption: str = ""
    items: list[str] = field(default_factory=list)


def _md_table(frame: pd.DataFrame) -> str:
    cols = [str(c) for c in frame.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for row in frame.itertuples(index=False):
        # a pipe inside a cell would end it in Markdown
        lines.append("| " + " | ".join(_cell(v).replace("|", r"\|") for v in row) + " |")
    return "\n".join(lines)


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def render_markdown(blocks: Sequence[Block], base: Path) -> str:
    out = []
    for b in blocks:
        if b.kind == "h1":
            out.append(f"# {b.text}")
        elif b.kind == "h2":
            out.append(f"## {b.text}")
        elif b.kind == "p":
            out.append(b.text)
        elif b.kind == "list":
            out.append("\n".join(f"- {item}" for item in b.items))
        elif b.kind == "table" and b.frame is not None:
            if b.caption:
                out.append(f"*{b.caption}*")
            out.append(_md_table(b.frame))
        elif b.kind == "figure" and b.path is not None:
            rel = b.path.relative_to(base) if b.path.is_relative_to(base) else b.path
            out.append(f"**The paper's caption:** {b.caption}\n\n![{b.path.stem}]({rel})")
        out.append("")
    return "\n".join(out)


CSS = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em; color: #222; line-height: 1.45; }
h1 { border-bottom: 2px solid #444; } h2 { margin-top: 2em; border-bottom: 1px solid #bbb; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.88em; display: block; overflow-x: auto; max-width: 100%; }
th, td { border: 1px solid #ccc; padding: 4px 7px; vertical-align: top; text-align: left; }
th { background: #f1f1f1; }
td.reproduced { background: #e3f4e1; } td.partly { background: #fdf4d6; } td.not { background: #f9dede; }
figure { display: grid; grid-template-columns: 280px 1fr; gap: 1.2em; margin: 1.5em 0; align-items: start; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.92em; background: #f7f7f7; padding: 0.8em; border-left: 3px solid #888; }
.caption-table { font-style: italic; color: #555; }
"""

CHECK_SCRIPT = """
<script>
window.addEventListener('load', function () {
  var imgs = document.images, broken = 0;
  for (var i = 0; i < imgs.length; i++) { if (!imgs[i].complete || imgs[i].naturalWidth === 0) broken++; }
  document.title = 'report-check images=' + imgs.length + ' broken=' + broken;
});
</script>
"""


def render_html(blocks: Sequence[Block], title: str) -> str:
    out = [
        f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title><style>{CSS}</style></head><body>"
    ]
    for b in blocks:
        if b.kind in ("h1", "h2"):
            out.append(f"<{b.kind}>{html.escape(b.text)}</{b.kind}>")
        elif b.kind == "p":
            out.append(f"<p>{_inline(b.text)}</p>")
        elif b.kind == "list":
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.items) + "</ul>")
        elif b.kind == "table" and b.frame is not None:
            if b.caption:
                out.append(f"<p class='caption-table'>{html.escape(b.caption)}</p>")
            head = "".join(f"<th>{html.escape(str(c))}</th>" for c in b.frame.columns)
            rows = []
            for row in b.frame.itertuples(index=False):
                cells = []
                for v in row:
                    text = _cell(v)
                    css = {REPRODUCED: "reproduced", PARTLY: "partly", NOT: "not"}.get(text, "")
                    cells.append(f"<td class='{css}'>{_inline(text)}</td>" if css else f"<td>{_inline(text)}</td>")
                rows.append("<tr>" + "".join(cells) + "</tr>")
            out.append(f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>")
        elif b.kind == "figure" and b.path is not None:
            data = base64.b64encode(b.path.read_bytes()).decode()
            out.append(
                f"<figure><figcaption><b>The paper's caption</b><br>{html.escape(b.caption)}</figcaption>"
                f"<img alt='{html.escape(b.path.stem)}' src='data:image/png;base64,{data}'></figure>"
            )
    out.append(CHECK_SCRIPT + "</body></html>")
    return "\n".join(out)


def _inline(text: str) -> str:
    escaped = html.escape(text)
    escaped = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", escaped)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", escaped)


def check_in_browser(page: Path, screenshot: Path) -> dict[str, Any] | None:
    """Open ``page`` in headless Chromium: a screenshot, and the count of images that did not load.
    None when no Chromium is installed."""
    exe = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None)
    if exe is None:
        return None
    flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--virtual-time-budget=10000",
        f"--user-data-dir={screenshot.parent / '.chromium'}",
    ]
    url = page.resolve().as_uri()
    dom = subprocess.run([exe, *flags, "--dump-dom", url], capture_output=True, text=True, timeout=120).stdout
    subprocess.run(
        [exe, *flags, "--window-size=1280,4000", f"--screenshot={screenshot}", url], capture_output=True, timeout=120
    )
    shutil.rmtree(screenshot.parent / ".chromium", ignore_errors=True)
    match = re.search(r"report-check images=(\d+) broken=(\d+)", dom)
    return {
        "images": int(match.group(1)) if match else -1,
        "broken": int(match.group(2)) if match else -1,
        "screenshot": str(screenshot) if screenshot.exists() else None,
        "external_references": len(re.findall(r"(?:src|href)=['\"](?:https?:)?//", page.read_text())),
    }


# ----------------------------------------------------------------- the report

CAPTIONS = {
    "fig3_frequency_response": "Fig. 3. Frequency-response diagrams when the forcing frequency f is slowly increased and decreased (A = 0.08 m, alpha = pi/9, 0 < f < 6 Hz, the remaining parameters are shown in Table 1): (a) max|x_b(t)|; (b) max|theta(t)|; (c) max|x_f(t)|, and (d) max|x_r(t)|.",
    "fig4_bifurcation_c_r2u": "Fig. 4. Bifurcation diagram of theta(t) as a function of c_r2u (0 <= c_r2u <= 3000 kg/s). [Ours adds, below, the largest Lyapunov exponent of each value.]",
    "fig5_bifurcation_alpha": "Fig. 5. Bifurcation diagram of theta(t) obtained by varying alpha (0 <= alpha <= 2 pi). [Ours adds the largest Lyapunov exponent.]",
    "fig6a_bifurcation_alpha": "Fig. 6. Enlargements of the bifurcation diagram of Fig. 5 (a). [Ours: 0 < alpha < pi/3, recomputed in 0.25 degree steps.]",
    "fig6b_bifurcation_alpha": "Fig. 6. Enlargements of the bifurcation diagram of Fig. 5 (b). [Ours: 1.6 pi < alpha < 2 pi, recomputed in 0.25 degree steps.]",
    "fig7_time_history": "Fig. 7. Time histories of chaotic motion of the system (A = 0.08 m, f = 3.6 Hz, alpha = pi/9 rad, the remaining parameters are shown in Table 1).",
    "fig8_poincare_map": "Fig. 8. Poincare maps of chaotic motion of the system (A = 0.08 m, f = 3.6 Hz, alpha = pi/9 rad). Each Poincare map contains 4300 sampling points.",
    "continuation_f": "(No figure in the paper.) The periodic branches behind Fig. 3, found by continuation: stable solid, unstable dashed, bifurcations marked.",
    "lyapunov_spectrum": "(No figure in the paper.) The full Lyapunov spectrum from the variational equations and its convergence.",
    "timeseries_correlation_sums": "(No figure in the paper.) The correlation sums behind D2 with the fitted scaling region.",
}


def _read(out: Path, name: str) -> pd.DataFrame | None:
    path = out / f"{name}.csv"
    return pd.read_csv(path, keep_default_na=False, na_values=[""]) if path.exists() else None


def gather_claims(out: Path) -> list[Claim]:
    claims = []
    response, jumps = _read(out, "frequency_response"), _read(out, "frequency_response_jumps")
    if response is not None and jumps is not None:
        claims += [
            claim_jump(jumps, 1, 3.6),
            claim_jump(jumps, 2, 4.6),
            claim_unstable_region(response, jumps),
            claim_pitch_jumps(jumps),
        ]
    spectrum = _read(out, "lyapunov_spectrum")
    if spectrum is not None:
        claims += [claim_chaos(spectrum), claim_strange_attractor(spectrum)]
    c_r2u = _read(out, "lyapunov_c_r2u")
    if c_r2u is not None:
        claims.append(claim_damping_sensitivity(c_r2u))
    alpha = _read(out, "lyapunov_alpha")
    if alpha is not None:
        claims.append(claim_windows_and_crises(alpha))
    ts = _read(out, "timeseries_table")
    if ts is not None:
        claims += [claim_d2(ts), claim_lambda(ts)]
    return claims


def build_report(out: Path | str) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` from the tables in ``out``."""
    from . import __version__
    from .model import load_model

    out = Path(out)
    model = load_model("halfcar")
    p = model.default_params()
    claims = gather_claims(out)
    run = json.loads((out / "run.json").read_text()) if (out / "run.json").exists() else {}
    counts = {v: sum(c.verdict == v for c in claims) for v in (REPRODUCED, PARTLY, NOT)}
    b: list[Block] = [Block("h1", "Zhu & Ishitobi (2004), reproduced")]
    b.append(
        Block(
            "p",
            (
                "Q. Zhu, M. Ishitobi, Chaos and bifurcations in a nonlinear vehicle model, J. Sound Vib. 275 (2004) 1136-1146. "
                f"Every claim of its Section 3 beside our numbers: **{counts[REPRODUCED]} reproduced, {counts[PARTLY]} partly, {counts[NOT]} not**. "
                "Each verdict is computed from the tables in this directory by the rule beside it (`analysis/report.py`)."
            ),
        )
    )
    b.append(Block("h2", "1. Claims"))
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

    b.append(Block("h2", "2. The model"))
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
    d_si = load_model("halfcar_si").derived()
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

    b.append(Block("h2", "3. The figures, beside the paper's captions"))
    for stem, caption in CAPTIONS.items():
        png = out / f"{stem}.png"
        if png.exists():
            b.append(Block("figure", path=png, caption=caption))

    b.append(Block("h2", "4. The exact spectrum beside the paper's time-series estimates"))
    ts = _read(out, "timeseries_table")
    spectrum = _read(out, "lyapunov_spectrum")
    if spectrum is not None:
        b.append(
            Block(
                "table",
                caption="Lyapunov spectrum from the variational equations (f = 3.6 Hz, alpha = pi/9; 400 transient + 2000 periods)",
                frame=spectrum,
            )
        )
    if ts is not None:
        b.append(
            Block(
                "table",
                caption="The paper's Section 3 table beside ours (10^5 samples every 0.0043 s after 1600 cycles)",
                frame=ts,
            )
        )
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
                    "Wolf's algorithm), not a property of the dynamics. Our own Wolf estimates from the same kind of series spread by a "
                    f"factor {ts['lambda_wolf_bits'].max() / ts['lambda_wolf_bits'].min():.1f} and Rosenstein's method stays within "
                    f"{100 * np.max(np.abs(ts['lambda_rosenstein_bits'] / exact - 1)):.0f} % of the exact value. The correlation dimensions "
                    f"we find ({ts['d2'].min():.1f}-{ts['d2'].max():.1f}) sit just below the Kaplan-Yorke dimension {ts['kaplan_yorke'].iloc[0]:.2f} of "
                    "the exact spectrum, as D2 should; the paper's values near 2 are not consistent with that spectrum."
                ),
            )
        )

    labelled = _read(out, "frequency_response_jumps_labelled")
    if labelled is not None:
        b.append(Block("h2", "5. What the jumps of Fig. 3 are (continuation)"))
        b.append(
            Block(
                "p",
                "Each jump of the sweeps beside the bifurcation of a periodic branch that causes it (nearest within 0.02 Hz, two sweep steps).",
            )
        )
        b.append(Block("table", frame=labelled))

    b.append(Block("h2", "6. Derivation and convergence"))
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
        b.append(
            Block(
                "table",
                caption="Tolerance ladder (halfcar convergence): error at t = 10 s, the chaotic section's distribution (Wasserstein distance of theta; floor: two reference runs started 1e-9 apart), a periodic section pointwise, lambda_1",
                frame=conv[
                    [
                        "method",
                        "rtol",
                        "steps_per_period",
                        "wall_s_400s",
                        "err_t10",
                        "wasserstein_theta",
                        "wasserstein_floor",
                        "periodic_max_diff",
                        "lambda1",
                        "lambda1_stderr",
                    ]
                ],
            )
        )

    validity = _read(out, "physical_validity")
    if validity is not None:
        b.append(Block("h2", "7. Physical validity"))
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
        b.append(Block("table", frame=validity))

    b.append(Block("h2", "8. Provenance"))
    import cffi
    import scipy
    import sympy

    prov = [
        f"halfcar-chaos {__version__}; generated-code SHA-256 {model.code_hash}",
        f"Python {platform.python_version()}, NumPy {np.__version__}, SciPy {scipy.__version__}, pandas {pd.__version__}, SymPy {sympy.__version__}, cffi {cffi.__version__}",
        f"machine: {platform.machine()}, {platform.system()}",
    ]
    b.append(Block("list", items=prov))
    if run.get("studies"):
        b.append(
            Block(
                "table",
                caption="Run time of each study (s)",
                frame=pd.DataFrame(
                    [{"study": k, "seconds": v["seconds"]} for k, v in run["studies"].items()]
                    + [{"study": "all", "seconds": run.get("seconds", math.nan)}]
                ),
            )
        )
    md = out / "report.md"
    md.write_text(render_markdown(b, out))
    page = out / "report.html"
    page.write_text(render_html(b, "Zhu & Ishitobi (2004), reproduced"))
    return page, md
