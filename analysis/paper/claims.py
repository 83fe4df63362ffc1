"""The verdict rules: each claim of the paper's Section 3 against our tables.

Each ``claim_*`` function reads the tables ``halfcar paper`` wrote and returns a
:class:`Claim` with the paper's words, our number and a verdict from a rule stated beside it.
The rules are tested on synthetic tables (``tests/paper/test_claims.py``). The numbers the
paper claims live in :mod:`analysis.paper.constants`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..studies.frequency_response import jump_columns
from .constants import FIG3_RANGE, HEAVE_COORDINATES, PAPER, PAPER_TIMESERIES, PITCH_COORDINATE

REPRODUCED, PARTLY, NOT = "reproduced", "partly", "not reproduced"
#: Our side of a claim whose estimate found too little in its series (the table's message says why).
NO_ESTIMATE = "no estimate (see the table's message)"
JUMP_MERGE_HZ = 0.025
#: Where Fig. 3's up-sweep jumps are looked for [Hz]: above 1 Hz (:func:`jump_events`) to the
#: sweep's end.
JUMP_SPAN_HZ = (1.0, FIG3_RANGE[1])
#: How far from the paper's jump frequency [Hz] the density of our jumps is judged.
JUMP_WINDOW_HZ = 1.0
#: A chaotic label is fragile when lambda_1 lies less than this many standard errors above the
#: chaos threshold (3 standard errors); only chaotic labels enter the claims' rules as evidence.
#: Chosen on one measurement: the half-car's Figs. 5,
#: 6(a) and 6(b) lines at f = 3.6 Hz (757 alphas), each point run again from a start displaced by
#: 1e-8 (`halfcar chaos-map --second-start 1e-8`). Of the 217 chaotic labels of the run from rest
#: with no period in either run and not flagged ``start_sensitive``, 22 were not chaotic in the
#: second run: 6 had lambda_1 within one standard error of the threshold, 18 within 2.5 (which
#: holds 100 of the 217), and 4 lay 3.3-6.0 errors above it, where the second run's standard
#: error was 1.6-2x the first's. Catching those would take 6.5 errors and mark 197 of the 217.
FRAGILE_STDERRS = 2.5
#: The same in words, for the claims' texts.
FRAGILE_RULE = (
    f"lambda_1 less than {FRAGILE_STDERRS:g} standard errors above the 3-standard-error threshold, "
    "where a start displaced by 1e-8 may flip the label"
)


@dataclass
class Claim:
    """One claim of the paper beside our number, with the verdict and the rule that made it.

    Attributes
    ----------
    topic : str
        Which figure or table, and what about it.
    paper : str
        What the paper says (quoted).
    ours : str
        What our tables show.
    verdict : str
        ``"reproduced"``, ``"partly"`` or ``"not reproduced"``.
    rule : str
        The rule, in words, that turned the numbers into the verdict.
    """

    topic: str
    paper: str
    ours: str
    verdict: str
    rule: str


# --------------------------------------------------------------- verdict rules


def by_distance(distance: float, ok: float, partly: float) -> str:
    """The verdict for a distance between ours and the paper's number.

    Parameters
    ----------
    distance : float
        ``|ours - paper|`` (NaN or inf: not reproduced).
    ok : float
        Largest distance that counts as reproduced.
    partly : float
        Largest distance that counts as partly reproduced.

    Returns
    -------
    str
        The verdict.
    """
    if not math.isfinite(distance):
        return NOT
    return REPRODUCED if distance <= ok else (PARTLY if distance <= partly else NOT)


def jump_events(
    jumps: pd.DataFrame, sweep: str, coordinates: Sequence[str] | None = None, f_min: float = 1.0
) -> list[float]:
    """Distinct jump frequencies of one sweep: jump rows within JUMP_MERGE_HZ of each other merged.

    Parameters
    ----------
    jumps : pandas.DataFrame
        The jump table of the frequency response (``frequency_response_jumps.csv``).
    sweep : str
        ``"up"`` or ``"down"``.
    coordinates : sequence of str, optional
        Count jumps of these coordinates only (default: all).
    f_min : float, optional
        Ignore jumps below this frequency [Hz] (the quasi-static range).

    Returns
    -------
    list of float
        The jump frequencies [Hz], ascending.
    """
    rows = jumps[jumps["sweep"] == sweep]
    if coordinates is not None:
        rows = rows[rows["coordinate"].isin(coordinates)]
    before, after = jump_columns("f")  # the paper's frequency responses sweep f
    mids = sorted(0.5 * (rows[before] + rows[after]))
    events: list[list[float]] = []
    for f in mids:
        if f < f_min:
            continue
        if events and f - events[-1][-1] <= JUMP_MERGE_HZ:
            events[-1].append(f)
        else:
            events.append([f])
    return [float(np.mean(e)) for e in events]


def claim_jump(jumps: pd.DataFrame, ordinal: int, expected: float, span: tuple[float, float] = JUMP_SPAN_HZ) -> Claim:
    """The paper's n-th jump of the up sweep (heave coordinates) against our n-th.

    The nearest jump of any rank counts as "partly" only where the jumps are sparse near the
    paper's frequency: when they lie within 0.3 Hz of more than half of the frequencies within
    :data:`JUMP_WINDOW_HZ` of it, a frequency picked there at random is more likely than not to
    have one as near, and being near is no evidence (the contact model's 61 up-sweep jumps).

    Parameters
    ----------
    jumps : pandas.DataFrame
        The jump table.
    ordinal : int
        Which jump (1: the first).
    expected : float
        The paper's frequency [Hz].
    span : tuple of float, optional
        The frequencies [Hz] over which the jumps are looked for; the window around ``expected``
        is cut to it.

    Returns
    -------
    Claim
        The paper's statement, our number and the verdict with its rule.
    """
    events = jump_events(jumps, "up", HEAVE_COORDINATES)
    ours = events[ordinal - 1] if len(events) >= ordinal else math.nan
    nearest = min(events, key=lambda f: abs(f - expected)) if events else math.nan
    window = (max(span[0], expected - JUMP_WINDOW_HZ), min(span[1], expected + JUMP_WINDOW_HZ))
    covered = _covered_fraction(events, window, 0.3)
    verdict = by_distance(abs(ours - expected), 0.1, 0.3)
    by_nearest = verdict == NOT and abs(nearest - expected) <= 0.3
    if by_nearest and covered <= 0.5:
        verdict = PARTLY
    word = {1: "first", 2: "second"}.get(ordinal, f"{ordinal}th")
    dense = (
        f", not counted: the jumps lie within 0.3 Hz of {covered:.0%} of {window[0]:g}-{window[1]:g} Hz"
        if by_nearest and covered > 0.5
        else ""
    )
    found = (
        f"our {word} up-sweep jump of the heave coordinates: {ours:.2f} Hz; the jump nearest the paper's "
        f"{expected:g} Hz: {nearest:.2f} Hz{dense} ({_jump_list(events)})"
        if events
        else "no up-sweep jump of the heave coordinates above 1 Hz"
    )
    return Claim(
        f"Fig. 3: {word} jump (f increasing)",
        f'"the {word} jump is observed at f = {expected} Hz"',
        found,
        verdict,
        "reproduced if our jump of the same rank is within 0.1 Hz, partly if it or the nearest jump is within 0.3 Hz "
        f"(the nearest only where the jumps lie within 0.3 Hz of at most half of the frequencies within "
        f"{JUMP_WINDOW_HZ:g} Hz of the paper's)",
    )


def _covered_fraction(events: Sequence[float], span: tuple[float, float], within: float) -> float:
    """The fraction of ``span`` that lies within ``within`` of some event (0 without events)."""
    if not len(events):
        return 0.0
    grid = np.linspace(span[0], span[1], 5001)
    return float(np.mean(np.min(np.abs(grid[:, None] - np.asarray(events)[None, :]), axis=1) <= within))


def _jump_list(events: list[float], shown: int = 8) -> str:
    """The up-sweep jumps in words: all of them when few, their number and span when many."""
    if len(events) <= shown:
        return f"all up-sweep jumps of the heave coordinates above 1 Hz: {', '.join(f'{f:.2f}' for f in events)} Hz"
    return f"{len(events)} up-sweep jumps of the heave coordinates between {events[0]:.2f} and {events[-1]:.2f} Hz"


def unstable_region(response: pd.DataFrame, jumps: pd.DataFrame, rel: float = 0.1) -> tuple[float, float]:
    """From the lowest to the highest frequency (above 1 Hz) where the sweeps differ or jump.

    Parameters
    ----------
    response : pandas.DataFrame
        The frequency-response table (both sweeps).
    jumps : pandas.DataFrame
        Its jump table.
    rel : float, optional
        The sweeps differ where their amplitudes differ by more than this fraction in some
        coordinate.

    Returns
    -------
    tuple of float
        The region's ends [Hz].
    """
    ok = response[response["status"] == "ok"]
    pivot = ok.pivot_table(index=["f", "coordinate"], columns="sweep", values="max_abs")
    diff = (pivot["up"] - pivot["down"]).abs() / pivot[["up", "down"]].max(axis=1)
    freqs = [f for (f, _), d in diff.items() if d > rel and f > 1.0]
    freqs += [f for f in jump_events(jumps, "up") + jump_events(jumps, "down")]
    return (min(freqs), max(freqs)) if freqs else (math.nan, math.nan)


def claim_unstable_region(
    response: pd.DataFrame, jumps: pd.DataFrame, expected: tuple[float, float] = PAPER.unstable_region_hz
) -> Claim:
    """Fig. 3: the unstable region (where the sweeps differ or jump) against the paper's interval.

    Parameters
    ----------
    response : pandas.DataFrame
        The frequency-response table.
    jumps : pandas.DataFrame
        Its jump table.
    expected : tuple of float, optional
        The paper's interval [Hz].

    Returns
    -------
    Claim
        The paper's statement, our number and the verdict with its rule.
    """
    lo, hi = unstable_region(response, jumps)
    inter = max(0.0, min(hi, expected[1]) - max(lo, expected[0]))
    union = max(hi, expected[1]) - min(lo, expected[0])
    overlap = inter / union if union > 0 else 0.0
    ends = max(abs(lo - expected[0]), abs(hi - expected[1]))
    verdict = REPRODUCED if ends <= 0.2 else (PARTLY if overlap >= 0.5 else NOT)
    return Claim(
        "Fig. 3: unstable region",
        f'"the responses of the system have instability region as {expected[0]} < f < {expected[1]} Hz"',
        f"up and down sweeps differ, or jump, between {lo:.2f} and {hi:.2f} Hz (intersection over union with the paper's interval: {overlap:.0%})",
        verdict,
        "reproduced if both ends are within 0.2 Hz; partly if the intervals overlap by half their union or more",
    )


def claim_pitch_jumps(jumps: pd.DataFrame) -> Claim:
    """Fig. 3(b): theta has more jumps than each heave coordinate.

    Parameters
    ----------
    jumps : pandas.DataFrame
        The jump table.

    Returns
    -------
    Claim
        The paper's statement, our number and the verdict with its rule.
    """
    counts = {
        c: len(jump_events(jumps, "up", [c])) + len(jump_events(jumps, "down", [c]))
        for c in (*HEAVE_COORDINATES, PITCH_COORDINATE)
    }
    more = counts[PITCH_COORDINATE] > max(counts[c] for c in HEAVE_COORDINATES)
    return Claim(
        "Fig. 3(b): pitch",
        '"this diagram exhibits a more complicated and different behavior ... more jumps in the diagram as the forcing frequency increased or decreased"',
        "distinct jumps per coordinate (both sweeps): " + ", ".join(f"{c} {n}" for c, n in counts.items()),
        REPRODUCED if more else NOT,
        "reproduced if theta has more jumps than each heave coordinate",
    )


def claim_chaos(spectrum: pd.DataFrame) -> Claim:
    """Figs. 7-8: chaos, judged by the largest exponent of the exact spectrum.

    Parameters
    ----------
    spectrum : pandas.DataFrame
        The spectrum table (``lyapunov_spectrum.csv``).

    Returns
    -------
    Claim
        The paper's statement, our number and the verdict with its rule.
    """
    lam, se = float(spectrum["nats_per_s"].iloc[0]), float(spectrum["stderr_nats_per_s"].iloc[0])
    return Claim(
        "Figs. 7-8: chaos at f = 3.6 Hz, alpha = pi/9",
        '"These results indicated that the responses of the system were chaotic."',
        f"largest Lyapunov exponent from the variational equations {lam:+.3f} +- {se:.3f} 1/s ({lam / math.log(2):+.3f} bits/s)",
        REPRODUCED if lam > 3 * se else (PARTLY if lam > 0 else NOT),
        "reproduced if lambda_1 exceeds three standard errors",
    )


def claim_strange_attractor(spectrum: pd.DataFrame) -> Claim:
    """Fig. 8: a strange attractor, judged by the Kaplan-Yorke dimension of the Poincare map.

    Parameters
    ----------
    spectrum : pandas.DataFrame
        The spectrum table, with its ``kaplan_yorke`` column.

    Returns
    -------
    Claim
        The paper's statement, our number and the verdict with its rule.
    """
    lam = float(spectrum["nats_per_s"].iloc[0])
    ky_flow = float(spectrum["kaplan_yorke"].iloc[0])
    return Claim(
        "Fig. 8: strange attractor",
        '"Fig. 8 shows that the strange attractors exist."',
        f"Kaplan-Yorke dimension {ky_flow:.2f} (flow), {ky_flow - 1:.2f} for the Poincare map; lambda_1 = {lam:+.3f} 1/s",
        REPRODUCED if lam > 0 and ky_flow - 1 > 1 else NOT,
        "reproduced if lambda_1 > 0 and the Poincare map's Kaplan-Yorke dimension exceeds 1 (more than the closed curve that a quasi-periodic 2-torus leaves)",
    )


def _runs(labels: Sequence[str]) -> list[tuple[str, int, int]]:
    runs: list[tuple[str, int, int]] = []
    for i, label in enumerate(labels):
        if runs and runs[-1][0] == label:
            runs[-1] = (label, runs[-1][1], i)
        else:
            runs.append((label, i, i))
    return runs


def _periodic(label: str) -> bool:
    return label.startswith("period-")


def _fragile_mask(per_value: pd.DataFrame) -> np.ndarray:
    """Per value: chaotic, with lambda_1 less than :data:`FRAGILE_STDERRS` standard errors above the
    chaos threshold (3 standard errors)."""
    if "lambda1" not in per_value or "lambda1_stderr" not in per_value:
        return np.zeros(len(per_value), dtype=bool)
    chaotic = per_value["motion"].astype(str) == "chaotic"
    above = per_value["lambda1"] - 3 * per_value["lambda1_stderr"]
    return (chaotic & (above < FRAGILE_STDERRS * per_value["lambda1_stderr"])).to_numpy()


def _fragile(per_value: pd.DataFrame) -> str:
    """How many of the chaotic labels are fragile, and the rule (empty without chaotic labels)."""
    if not (per_value["motion"].astype(str) == "chaotic").any():
        return ""
    return f" ({int(_fragile_mask(per_value).sum())} of them fragile: {FRAGILE_RULE})"


def claim_damping_sensitivity(per_value: pd.DataFrame) -> Claim:
    """Fig. 4: one damping step apart, the motion changes from periodic to chaotic.

    A value labelled neither periodic nor chaotic (no period found, and lambda_1 not above three
    standard errors) is not evidence of periodic motion: on a 250-period window such labels
    sit among chaotic values with lambda_1 of +0.15 1/s and more, so the rule wants a period-n
    value next to a chaotic one. Nor is a fragile chaotic label (lambda_1 less than
    :data:`FRAGILE_STDERRS` standard errors above the threshold) evidence of chaos: a run from a
    start displaced by 1e-8 may flip it, so a pair whose chaotic value is fragile is counted apart.

    Parameters
    ----------
    per_value : pandas.DataFrame
        One row per c_r2u value with its ``motion`` label.

    Returns
    -------
    Claim
        The paper's statement, our number and the verdict with its rule.
    """
    motion = per_value["motion"].tolist()
    values = per_value["value"].to_numpy()
    fragile = _fragile_mask(per_value)
    pairs: list[tuple[float, float]] = []
    fragile_pairs: list[tuple[float, float]] = []
    for i in range(len(motion) - 1):
        pair = (i, i + 1)
        chaotic_end = [j for j in pair if motion[j] == "chaotic"]
        if len(chaotic_end) == 1 and any(_periodic(motion[j]) for j in pair):
            (fragile_pairs if fragile[chaotic_end[0]] else pairs).append((values[i], values[i + 1]))
    step = _step(values) if len(values) > 1 else math.nan
    chaotic = [v for v, m in zip(values, motion) if m == "chaotic"]
    periodic = [v for v, m in zip(values, motion) if _periodic(m)]
    counts = f"{len(chaotic)} of {len(motion)} values chaotic{_fragile(per_value)}, {len(periodic)} periodic"
    aside = (
        f"; {_count(len(fragile_pairs), 'more pair')} on a fragile chaotic label, e.g. "
        f"{fragile_pairs[0][0]:.0f} -> {fragile_pairs[0][1]:.0f} kg/s"
        if fragile_pairs
        else ""
    )
    if pairs:
        ours = f"{counts}; {_count(len(pairs), 'neighbouring pair')} one {step:.0f} kg/s step apart, periodic at one and chaotic at the other, e.g. {pairs[0][0]:.0f} -> {pairs[0][1]:.0f} kg/s{aside}"
    elif fragile_pairs:
        ours = f"{counts}; periodic next to chaotic only where the chaotic label is fragile: {_count(len(fragile_pairs), 'pair')}, e.g. {fragile_pairs[0][0]:.0f} -> {fragile_pairs[0][1]:.0f} kg/s"
    elif chaotic and periodic:
        ours = f"{counts}; no periodic value next to a chaotic one: {_nearest(per_value, fragile, step)}"
    else:
        ours = counts
    return Claim(
        "Fig. 4: sensitivity to c_r2u",
        '"the periodic responses of the model may jump to chaotic one even there is only a small change in damping coefficients"',
        ours,
        REPRODUCED if pairs else (PARTLY if chaotic and periodic else NOT),
        "reproduced if some pair of neighbouring values (one step of the diagram) is periodic (period-n) at one and chaotic at the other, "
        "the chaotic label not fragile; partly if the diagram holds both but never side by side, or only with a fragile chaotic label",
    )


def _nearest(per_value: pd.DataFrame, fragile: np.ndarray, step: float) -> str:
    """The nearest chaotic and periodic values of a c_r2u sweep, in words."""
    motion, values = per_value["motion"].tolist(), per_value["value"].to_numpy()
    chaotic = [i for i, m in enumerate(motion) if m == "chaotic"]
    periodic = [i for i, m in enumerate(motion) if _periodic(m)]
    c, p = min(((c, p) for c in chaotic for p in periodic), key=lambda cp: abs(values[cp[0]] - values[cp[1]]))
    gap = abs(values[c] - values[p])
    return (
        f"the nearest are {values[c]:.0f} (chaotic{', fragile' if fragile[c] else ''}) and {values[p]:.0f} kg/s "
        f"({motion[p]}), {gap:.0f} kg/s ({gap / step:.0f} steps) apart, with values neither periodic nor chaotic between"
    )


def _count(n: int, noun: str, plural: str | None = None) -> str:
    return f"{n} {noun if n == 1 else (plural or noun + 's')}"


def _step(values: np.ndarray) -> float:
    return float(np.median(np.diff(np.sort(values)))) if len(values) > 1 else math.inf


def _degrees(radians: float) -> str:
    return f"{round(float(np.degrees(radians)), 2):g}"


def _in_range(table: pd.DataFrame, lo: float, hi: float) -> pd.DataFrame:
    return table[(table["value"] > lo - 1e-9) & (table["value"] < hi + 1e-9)].reset_index(drop=True)


def _finest_covering(tables: Sequence[pd.DataFrame], lo: float, hi: float) -> pd.DataFrame:
    """The rows in [lo, hi] of the finest sweep that spans it; else of the sweep with the most rows there."""
    covering = [t for t in tables if t["value"].min() <= lo + 1e-9 and t["value"].max() >= hi - 1e-9]
    if covering:
        return _in_range(min(covering, key=lambda t: _step(t["value"].to_numpy())), lo, hi)
    return max((_in_range(t, lo, hi) for t in tables), key=len)


def with_pitch_range(per_value: pd.DataFrame, section: pd.DataFrame) -> pd.DataFrame:
    """``per_value`` with ``pitch_min`` and ``pitch_max``: the range of the section's pitch at each value.

    Parameters
    ----------
    per_value : pandas.DataFrame
        One row per swept value (``value``).
    section : pandas.DataFrame
        The section's points (``value`` and the pitch coordinate).

    Returns
    -------
    pandas.DataFrame
        A copy with the two columns [rad].
    """
    pitch = section.groupby("value", sort=False)[PITCH_COORDINATE]
    return per_value.assign(
        pitch_min=per_value["value"].map(pitch.min()), pitch_max=per_value["value"].map(pitch.max())
    )


def _inside(part: pd.DataFrame, rows: Sequence[int], around: Sequence[int]) -> bool:
    """Whether the pitch of the section at ``rows`` lies within its range at ``around``."""
    return bool(
        part["pitch_min"].iloc[list(rows)].min() >= part["pitch_min"].iloc[list(around)].min()
        and part["pitch_max"].iloc[list(rows)].max() <= part["pitch_max"].iloc[list(around)].max()
    )


def _periodic_stretches(motion: Sequence[str]) -> list[tuple[str, int, int]]:
    """Runs of consecutive periodic values, whatever their periods (a window through its doublings is one)."""
    stretches: list[tuple[str, int, int]] = []
    for label, first, last in _runs(motion):
        if _periodic(label) and stretches and stretches[-1][2] == first - 1:
            stretches[-1] = (stretches[-1][0] + "/" + label.removeprefix("period-"), stretches[-1][1], last)
        elif _periodic(label):
            stretches.append((label, first, last))
    return stretches


@dataclass
class _WindowsAndCrises:
    """What :func:`_windows_and_crises_in` finds in one alpha range (rows of the range's table)."""

    chaotic: list[int]
    #: periodic stretches (label, first row, last row) between chaotic values neither of them fragile
    windows: list[tuple[str, int, int]]
    #: alphas [deg] where the attractor's size changes beside a chaotic value that is not fragile
    crises: list[float]
    #: the same, resting on a fragile chaotic label
    fragile_windows: list[tuple[str, int, int]]
    fragile_crises: list[float]


def _windows_and_crises_in(part: pd.DataFrame) -> _WindowsAndCrises:
    """The chaotic rows, the periodic windows between chaotic rows, and the crises' alphas [deg].

    A window is a stretch of consecutive periodic values (its periods listed, e.g. a window
    through its period doublings) between chaotic values. A crisis is a change of the section's
    extent by more than 2x between neighbouring values, one chaotic and neither periodic nor failed (a
    window's edges are the window's, not a crisis). A value whose pitch lies outside that of
    its chaotic neighbours is a coexisting attractor the run from rest landed on: neither a
    window of the chaotic attractor nor a change of its size. A window whose nearest chaotic
    value on either side, or a crisis whose chaotic value, is fragile (:func:`_fragile_mask`)
    is listed apart: in a run from a displaced start, that label may not be chaotic.
    """
    motion = part["motion"].tolist()
    fragile = _fragile_mask(part)
    chaotic = [i for i, m in enumerate(motion) if m == "chaotic"]
    found = _WindowsAndCrises(chaotic, [], [], [], [])
    for r in _periodic_stretches(motion):
        if not (chaotic and chaotic[0] < r[1] and r[2] < chaotic[-1]):
            continue
        around = [max(c for c in chaotic if c < r[1]), min(c for c in chaotic if c > r[2])]
        if _inside(part, range(r[1], r[2] + 1), around):
            (found.fragile_windows if fragile[around].any() else found.windows).append(r)
    spread = part["section_spread"].to_numpy(dtype=float)
    for i in range(len(part) - 1):
        pair = (motion[i], motion[i + 1])
        if "chaotic" not in pair or any(_periodic(m) or m == "failed" for m in pair):
            continue
        small, large = sorted((spread[i], spread[i + 1]))
        if not (np.isfinite(small) and np.isfinite(large)) or large <= 2 * max(small, 1e-12):
            continue
        chaos, other = (i, i + 1) if pair[0] == "chaotic" else (i + 1, i)
        if _inside(part, [other], [chaos]):
            alpha = float(np.degrees(part["value"].iloc[i + 1]))
            (found.fragile_crises if fragile[chaos] else found.crises).append(alpha)
    return found


def _range_finding(part: pd.DataFrame, where: str) -> tuple[str, str]:
    """One alpha range's verdict and its finding in words."""
    found = _windows_and_crises_in(part)
    ok = bool(found.chaotic) and bool(found.windows) and bool(found.crises)
    apart = [
        f"{_count(len(found.fragile_windows), 'window')} ({_windows_shown(part, found.fragile_windows)})"
        if found.fragile_windows
        else "",
        f"{_count(len(found.fragile_crises), 'change')} (at {_alphas_shown(found.fragile_crises)} deg)"
        if found.fragile_crises
        else "",
    ]
    finding = (
        f"{where} in {_degrees(_step(part['value'].to_numpy()))} deg steps: "
        f"{_count(len(found.chaotic), 'chaotic value')}{_fragile(part)}, "
        f"{_count(len(found.windows), 'periodic window')} inside the chaotic range"
        + (f" ({_windows_shown(part, found.windows)})" if found.windows else "")
        + f", {_count(len(found.crises), 'abrupt change')} of the attractor's size at chaotic values"
        + (f" (at {_alphas_shown(found.crises)} deg)" if found.crises else "")
        + (
            f" [not counted, resting on a fragile chaotic value: {' and '.join(a for a in apart if a)}]"
            if any(apart)
            else ""
        )
    )
    return (REPRODUCED if ok else (PARTLY if found.chaotic else NOT)), finding


def _windows_shown(part: pd.DataFrame, windows: Sequence[tuple[str, int, int]], most: int = 3) -> str:
    """Up to ``most`` windows as "period-18 at 320-320.25 deg", then "..."."""
    values = part["value"]
    shown = [
        f"{label} at {_degrees(values.iloc[first])}"
        + (f"-{_degrees(values.iloc[last])}" if last > first else "")
        + " deg"
        for label, first, last in windows[:most]
    ]
    return ", ".join(shown + (["..."] if len(windows) > most else []))


def _alphas_shown(alphas: Sequence[float], most: int = 4) -> str:
    """Up to ``most`` alphas [deg], then "..."."""
    return ", ".join([f"{round(a, 2):g}" for a in alphas[:most]] + (["..."] if len(alphas) > most else []))


def claim_windows_and_crises(
    tables: Sequence[pd.DataFrame], ranges: Sequence[tuple[float, float]] = PAPER.window_ranges_rad
) -> Claim:
    """Figs. 5-6: period windows and crises in the paper's alpha ranges.

    Each range is read from the table with the finest alpha step that spans it (Fig. 6's
    enlargement where there is one, else Fig. 5's diagram).

    Parameters
    ----------
    tables : sequence of pandas.DataFrame
        Alpha sweeps, each with one row per alpha value with ``motion``, ``section_spread`` and
        the pitch's range (:func:`with_pitch_range`). A range that no sweep spans is read from
        the sweep with the most values in it; one with fewer than two values is "not
        reproduced", too few to tell.
    ranges : sequence of (float, float), optional
        The alpha ranges [rad].

    Returns
    -------
    Claim
        The paper's statement, our number and the verdict with its rule.
    """
    findings, verdicts = [], []
    for lo, hi in ranges:
        part = _finest_covering(tables, lo, hi)
        where = f"{np.degrees(lo):.0f}-{np.degrees(hi):.0f} deg"
        if len(part) < 2:
            verdicts.append(NOT)
            findings.append(f"{where}: {_count(len(part), 'value')} in the sweeps, too few to tell")
            continue
        verdict, finding = _range_finding(part, where)
        verdicts.append(verdict)
        findings.append(finding)
    order = [REPRODUCED, PARTLY, NOT]
    return Claim(
        "Figs. 5-6: period windows and crises",
        '"These bifurcation diagrams exhibit period windows and crisis as the time delay alpha is around 0 < alpha < pi/3 and 1.6 pi < alpha < 2 pi."',
        "; ".join(findings),
        max(verdicts, key=order.index),
        "each range read from the finest alpha sweep that spans it (Fig. 6's enlargement, else Fig. 5); "
        "reproduced if each range holds chaotic values, a periodic window (consecutive periodic values) between chaotic ones, and a crisis (the section's extent, the largest max - min of any state component over the kept strobe states, each in its own unit, changes by more than 2x between neighbouring values, one chaotic and neither periodic nor failed); "
        "a value whose pitch lies outside that of its chaotic neighbours is a coexisting attractor the run landed on and counts as neither; "
        f"nor does a window whose nearest chaotic value on either side, or a crisis whose chaotic value, is fragile ({FRAGILE_RULE}): those are listed apart",
    )


def claim_d2(table: pd.DataFrame) -> Claim:
    """Section 3: our correlation dimensions against the paper's, the worst coordinate deciding.

    Parameters
    ----------
    table : pandas.DataFrame
        The Section 3 table (``timeseries_table.csv`` with the paper's columns).

    Returns
    -------
    Claim
        The paper's statement, our number and the verdict with its rule.
    """
    parts, verdicts = [], []
    for r in table.to_dict("records"):
        verdicts.append(by_distance(abs(r["d2"] - r["d2_paper"]), 0.2, 0.5))  # no estimate (NaN): not reproduced
        ours = f"{r['d2']:.2f} +- {r['d2_error']:.2f}" if math.isfinite(r["d2"]) else NO_ESTIMATE
        parts.append(f"{r['coordinate']} {r['d2_paper']:.2f} vs {ours}")
    order = [REPRODUCED, PARTLY, NOT]
    return Claim(
        "Section 3: correlation dimension D2",
        "D2 = "
        + ", ".join(f"{v['d2']:.2f}" for v in PAPER_TIMESERIES.values())
        + " for "
        + ", ".join(PAPER_TIMESERIES),
        "paper vs ours: " + "; ".join(parts),
        max(verdicts, key=order.index),
        "per coordinate reproduced if within 0.2, partly if within 0.5, not without an estimate; the claim takes the worst coordinate",
    )


def claim_lambda(table: pd.DataFrame) -> Claim:
    """Section 3: our Wolf exponents against the paper's, beside the exact largest exponent.

    Parameters
    ----------
    table : pandas.DataFrame
        The Section 3 table.

    Returns
    -------
    Claim
        The paper's statement, our number and the verdict with its rule.
    """
    parts, verdicts = [], []
    for r in table.to_dict("records"):
        ratio = r["lambda_wolf_bits"] / r["lambda_paper_bits"]  # no estimate (NaN): not reproduced
        verdicts.append(REPRODUCED if abs(ratio - 1) <= 0.25 else (PARTLY if 0.5 <= ratio <= 2.0 else NOT))
        ours = f"{r['lambda_wolf_bits']:.2f}" if math.isfinite(r["lambda_wolf_bits"]) else NO_ESTIMATE
        parts.append(f"{r['coordinate']} {r['lambda_paper_bits']:.2f} vs {ours}")
    exact = float(table["lambda_exact_bits"].iloc[0])
    order = [REPRODUCED, PARTLY, NOT]
    return Claim(
        "Section 3: dominant Lyapunov exponents (Wolf et al.)",
        "lambda = "
        + ", ".join(f"{v['lambda_bits']:.2f}" for v in PAPER_TIMESERIES.values())
        + " bits/s for "
        + ", ".join(PAPER_TIMESERIES),
        "paper vs ours (Wolf): " + "; ".join(parts) + f" bits/s; exact lambda_1 of the attractor: {exact:.2f} bits/s",
        max(verdicts, key=order.index),
        "per coordinate reproduced if our Wolf estimate is within 25 %, partly if within a factor 2, not without an estimate; the claim takes the worst coordinate",
    )
