"""analysis.paper.claims and analysis.paper.report: the verdict rules on synthetic tables, and the HTML checked in a real browser."""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pytest

from analysis.paper import claims as r
from analysis.paper.document import check_in_browser
from analysis.paper.report import build_report


def jumps_at(*events, sweep="up", coordinates=("x_b", "x_f", "x_r")):
    rows = [
        {"sweep": sweep, "coordinate": c, "f_before": f - 0.005, "f_after": f + 0.005}
        for f in events
        for c in coordinates
    ]
    return pd.DataFrame(rows, columns=["sweep", "coordinate", "f_before", "f_after"])


def test_jump_rule_finds_a_jump_that_is_there_and_not_one_that_is_not():
    assert r.claim_jump(jumps_at(3.62, 4.58), 1, 3.6).verdict == r.REPRODUCED
    assert r.claim_jump(jumps_at(3.62, 4.58), 2, 4.6).verdict == r.REPRODUCED
    assert r.claim_jump(jumps_at(3.85), 1, 3.6).verdict == r.PARTLY  # 0.25 Hz off
    assert r.claim_jump(jumps_at(2.2), 1, 3.6).verdict == r.NOT
    assert r.claim_jump(jumps_at(), 1, 3.6).verdict == r.NOT  # no jump at all
    assert r.claim_jump(jumps_at(2.0, 4.5), 2, 3.6).verdict == r.NOT  # the second 0.9 Hz off, the first 1.6
    assert r.claim_jump(jumps_at(2.0, 3.8), 1, 3.6).verdict == r.PARTLY  # the second, the nearest, 0.2 Hz off


def test_the_nearest_jump_is_no_evidence_where_the_jumps_lie_near_most_frequencies_around_the_paper_s():
    """Within 1 Hz of the paper's frequency, jumps every 0.5 Hz lie within 0.3 Hz of every frequency:
    the nearest is near any target; the nearest counts where they cover at most half of the window."""
    dense = jumps_at(*np.arange(1.2, 6.0, 0.5))  # 1.2, 1.7, ..., 5.7
    claim = r.claim_jump(dense, 2, 3.75)  # the second, 1.7, is 2 Hz off; the nearest, 3.7, 0.05
    assert claim.verdict == r.NOT
    assert "3.75 Hz: 3.70 Hz, not counted: the jumps lie within 0.3 Hz of 100% of 2.75-4.75 Hz" in claim.ours
    # 1.2 Hz is the first, 2.7 Hz from 3.9; the nearest is 3.7, 0.2 Hz off, and 2.9-4.9 Hz is covered by
    assert r.claim_jump(jumps_at(1.2, 3.7), 1, 3.9).verdict == r.PARTLY  # 3.4-4.0: 30 %
    assert r.claim_jump(jumps_at(1.2, 3.7, 4.0), 1, 3.9).verdict == r.PARTLY  # 3.4-4.3: 45 %
    denser = r.claim_jump(jumps_at(1.2, 3.7, 4.3), 1, 3.9)  # 3.4-4.6: 60 %
    assert denser.verdict == r.NOT and "not counted: the jumps lie within 0.3 Hz of 60% of 2.9-4.9 Hz" in denser.ours
    by_rank = r.claim_jump(dense, 1, 1.35)  # the first, 1.2, is 0.15 Hz off: partly by its rank, density aside
    assert by_rank.verdict == r.PARTLY and "not counted" not in by_rank.ours
    none = r.claim_jump(jumps_at(), 1, 3.6)
    assert none.verdict == r.NOT and none.ours == "no up-sweep jump of the heave coordinates above 1 Hz"


def response(diff_between):
    f = np.round(np.arange(1.0, 6.0, 0.01), 2)
    rows = []
    for fi in f:
        for sweep in ("up", "down"):
            amp = 0.1 * (2.0 if sweep == "up" and diff_between[0] <= fi <= diff_between[1] else 1.0)
            rows.append({"sweep": sweep, "f": fi, "coordinate": "x_b", "max_abs": amp, "status": "ok"})
    return pd.DataFrame(rows)


def test_unstable_region_rule():
    none = jumps_at()
    assert r.claim_unstable_region(response((3.05, 5.35)), none).verdict == r.REPRODUCED
    assert r.claim_unstable_region(response((2.3, 5.4)), none).verdict == r.PARTLY  # 76 % overlap, low end 0.7 off
    assert r.claim_unstable_region(response((1.2, 2.0)), none).verdict == r.NOT


def test_pitch_jump_rule():
    more = pd.concat([jumps_at(3.6, coordinates=("x_b", "theta")), jumps_at(4.1, 5.0, coordinates=("theta",))])
    assert r.claim_pitch_jumps(more).verdict == r.REPRODUCED
    assert r.claim_pitch_jumps(jumps_at(3.6, coordinates=("x_b", "theta"))).verdict == r.NOT


def spectrum(lam, se, ky):
    return pd.DataFrame({"nats_per_s": [lam, -1.0], "stderr_nats_per_s": [se, 0.01], "kaplan_yorke": [ky, ky]})


def test_chaos_and_strange_attractor_rules():
    assert r.claim_chaos(spectrum(0.22, 0.01, 3.4)).verdict == r.REPRODUCED
    assert r.claim_chaos(spectrum(0.02, 0.01, 3.4)).verdict == r.PARTLY
    assert r.claim_chaos(spectrum(-0.1, 0.01, 1.0)).verdict == r.NOT
    assert r.claim_strange_attractor(spectrum(0.22, 0.01, 3.4)).verdict == r.REPRODUCED
    assert r.claim_strange_attractor(spectrum(-0.1, 0.01, 1.0)).verdict == r.NOT


def per_value(motions, spreads=None, values=None, pitch=None):
    n = len(motions)
    pitch = np.zeros(n) if pitch is None else np.asarray(pitch, dtype=float)
    return pd.DataFrame(
        {
            "value": values if values is not None else np.linspace(0, 3000, n),
            "motion": motions,
            "section_spread": spreads if spreads is not None else np.ones(n),
            "pitch_min": pitch - 0.1,  # every section spans its pitch +- 0.1 rad
            "pitch_max": pitch + 0.1,
        }
    )


def test_damping_sensitivity_rule():
    unresolved = "quasi-periodic or long period"
    assert (
        r.claim_damping_sensitivity(per_value(["chaotic", "chaotic", "period-1", "period-1"])).verdict == r.REPRODUCED
    )
    # neither periodic nor chaotic is not periodic: the change is there, but never one step apart
    gradual = r.claim_damping_sensitivity(per_value(["chaotic", unresolved, unresolved, "period-2"]))
    assert gradual.verdict == r.PARTLY
    assert "nearest are 0 (chaotic) and 3000 kg/s (period-2), 3000 kg/s (3 steps) apart" in gradual.ours
    downward = per_value(["chaotic", unresolved, unresolved, "period-2"], values=np.linspace(3000, 0, 4))
    assert "nearest are 3000 (chaotic) and 0 kg/s (period-2), 3000 kg/s (3 steps) apart" in (
        r.claim_damping_sensitivity(downward).ours
    )
    fragile_end = per_value(["chaotic", unresolved, "period-2", unresolved, "chaotic"]).assign(
        lambda1=[0.5, 0, 0, 0, 0.9],
        lambda1_stderr=0.1,  # 0.5: 2 errors above the threshold, 0.9: 6
    )
    nearest = r.claim_damping_sensitivity(fragile_end).ours  # 0 and 3000 are as near; the first is named
    assert "nearest are 0 (chaotic, fragile) and 1500 kg/s (period-2), 1500 kg/s (2 steps) apart" in nearest
    assert r.claim_damping_sensitivity(per_value(["chaotic", unresolved, "chaotic", unresolved])).verdict == r.NOT
    assert r.claim_damping_sensitivity(per_value(["chaotic"] * 4)).verdict == r.NOT
    assert r.claim_damping_sensitivity(per_value(["period-2", "failed", "chaotic", "period-2"])).verdict == r.REPRODUCED


def test_windows_and_crises_rule():
    alpha = np.radians(np.r_[np.arange(0, 61, 5), np.arange(290, 361, 5)])
    inside = ["chaotic", "chaotic", "period-3", "chaotic", "chaotic"]
    motions = inside + ["chaotic"] * 8 + inside + ["chaotic"] * 10
    spreads = np.ones(len(alpha))
    spreads[[1, 14]] = 5.0  # the attractor's size jumps: a crisis in each range
    good = per_value(motions, spreads, alpha)
    assert r.claim_windows_and_crises([good]).verdict == r.REPRODUCED
    no_windows = per_value(["chaotic"] * len(alpha), spreads, alpha)
    assert r.claim_windows_and_crises([no_windows]).verdict == r.PARTLY
    periodic = per_value(["period-1"] * len(alpha), spreads, alpha)
    assert r.claim_windows_and_crises([periodic]).verdict == r.NOT


def test_a_periodic_value_outside_its_chaotic_neighbours_is_neither_a_window_nor_a_crisis():
    alpha = np.radians(np.r_[np.arange(0, 61, 5), np.arange(290, 361, 5)])
    motions = ["chaotic"] * len(alpha)
    motions[3] = motions[17] = "period-1"
    spreads = np.ones(len(alpha))
    spreads[[3, 17]] = 0.0  # a period-1 section has no extent: its edges are the window's, not crises
    spreads[[8, 22]] = 5.0  # the chaotic attractor's size jumps: a crisis at each side of 40 and 335 deg
    inside = r.claim_windows_and_crises([per_value(motions, spreads, alpha)])
    assert inside.verdict == r.REPRODUCED
    assert "1 periodic window inside the chaotic range (period-1 at 15 deg), 2 abrupt changes" in inside.ours
    assert "(at 40, 45 deg)" in inside.ours
    pitch = np.zeros(len(alpha))
    pitch[[3, 17]] = -0.4  # the same orbits, far below the chaotic sections: another attractor
    landed = r.claim_windows_and_crises([per_value(motions, spreads, alpha, pitch)])
    assert landed.verdict == r.PARTLY
    assert landed.ours.count("0 periodic windows inside the chaotic range") == 2


def test_more_than_three_windows_are_shown_as_three_and_an_ellipsis():
    alpha = np.radians(np.arange(0, 61, 5))
    motions = ["chaotic", "period-3"] * 4 + ["chaotic"] * 5  # windows at 5, 15, 25 and 35 deg
    first = r.claim_windows_and_crises([per_value(motions, None, alpha)]).ours.split("; ")[0]
    assert (
        "4 periodic windows inside the chaotic range (period-3 at 5 deg, period-3 at 15 deg, period-3 at 25 deg, ...)"
        in first
    )


def test_a_window_through_its_doublings_is_one_window_and_a_failed_value_is_no_crisis():
    alpha = np.radians(np.r_[np.arange(0, 61, 5), np.arange(290, 361, 5)])
    motions = ["chaotic"] * len(alpha)
    motions[4:6] = ["period-4", "period-2"]  # one window, through a period doubling
    motions[17] = "failed"
    spreads = np.ones(len(alpha))
    spreads[17] = np.nan  # a failed value has no section
    first, second = r.claim_windows_and_crises([per_value(motions, spreads, alpha)]).ours.split("; ")
    assert "1 periodic window inside the chaotic range (period-4/2 at 20-25 deg), 0 abrupt changes" in first
    assert "0 abrupt changes" in second


def test_an_unresolved_value_outside_the_chaotic_band_is_no_crisis():
    alpha = np.radians(np.r_[np.arange(0, 61, 5), np.arange(290, 361, 5)])
    motions = ["chaotic"] * len(alpha)
    motions[6] = "quasi-periodic or long period"
    spreads = np.ones(len(alpha))
    spreads[6] = 3.0
    pitch = np.zeros(len(alpha))
    assert "2 abrupt changes" in r.claim_windows_and_crises([per_value(motions, spreads, alpha, pitch)]).ours
    pitch[6] = -0.5
    assert r.claim_windows_and_crises([per_value(motions, spreads, alpha, pitch)]).ours.count("0 abrupt changes") == 2


def test_the_pitch_range_of_each_value_comes_from_its_section():
    section = pd.DataFrame({"value": [0.0, 0.0, 0.5, 0.5, 0.5], "theta": [0.1, -0.2, 0.3, 0.3, 0.25]})
    ranged = r.with_pitch_range(pd.DataFrame({"value": [0.5, 0.0]}), section)
    assert ranged["pitch_min"].tolist() == [0.25, -0.2] and ranged["pitch_max"].tolist() == [0.3, 0.1]


def test_windows_and_crises_read_each_range_from_the_finest_sweep_that_spans_it():
    coarse = np.radians(np.arange(0, 361, 5))
    no_windows = per_value(["chaotic"] * len(coarse), np.where(np.arange(len(coarse)) % 7, 1.0, 5.0), coarse)
    fine = np.radians(np.arange(0, 60.1, 2.5))  # spans the first range only
    motions = ["chaotic"] * len(fine)
    motions[5] = "period-3"
    spreads = np.ones(len(fine))
    spreads[2] = 5.0
    enlargement = per_value(motions, spreads, fine)
    claim = r.claim_windows_and_crises([no_windows, enlargement])
    first, second = claim.ours.split("; ")
    assert first.startswith("0-60 deg in 2.5 deg steps: 24 chaotic values") and "1 periodic window inside" in first
    assert "period-3 at 12.5 deg" in first
    assert second.startswith("288-360 deg in 5 deg steps: 15 chaotic values") and "0 periodic windows" in second
    assert claim.verdict == r.PARTLY  # the second range, read from the coarse sweep, has no window
    partial = per_value(["chaotic"] * 3, np.ones(3), np.radians([10.0, 20.0, 30.0]))  # spans neither range
    assert r.claim_windows_and_crises([no_windows, partial]).ours == r.claim_windows_and_crises([no_windows]).ours


def ts_table(d2, wolf):
    return pd.DataFrame(
        {
            "coordinate": ["x_b", "theta"],
            "d2_paper": [2.02, 1.64],
            "d2": d2,
            "d2_error": [0.1, 0.1],
            "lambda_paper_bits": [0.78, 6.32],
            "lambda_wolf_bits": wolf,
            "lambda_exact_bits": [0.32, 0.32],
        }
    )


def test_time_series_rules():
    assert r.claim_d2(ts_table([2.1, 1.7], [0.8, 6.0])).verdict == r.REPRODUCED
    assert r.claim_d2(ts_table([2.1, 2.0], [0.8, 6.0])).verdict == r.PARTLY  # theta 0.36 off
    assert r.claim_d2(ts_table([3.1, 3.3], [0.8, 6.0])).verdict == r.NOT
    assert r.claim_lambda(ts_table([2.0, 1.6], [0.8, 6.0])).verdict == r.REPRODUCED
    assert r.claim_lambda(ts_table([2.0, 1.6], [0.35, 0.69])).verdict == r.NOT


def test_a_time_series_estimate_that_found_nothing_is_said_and_not_reproduced():
    """A coordinate whose D2 or Wolf estimate found too little (NaN in a partial row): the claim says "no
    estimate" for it, not "nan", and takes "not reproduced" from it; the prose uses the estimates there are."""
    import math

    from analysis.paper.document import _cell
    from analysis.paper.report import _our_estimates

    partial = ts_table([2.1, math.nan], [0.8, math.nan])
    for claim in (r.claim_d2(partial), r.claim_lambda(partial)):
        assert (
            claim.verdict == r.NOT
            and f"theta {'1.64' if 'D2' in claim.topic else '6.32'} vs {r.NO_ESTIMATE}" in claim.ours
        )
        assert "nan" not in claim.ours
    partial = partial.assign(lambda_rosenstein_bits=[0.3, math.nan], kaplan_yorke=3.4, status=["ok", "partial"])
    text = _our_estimates(partial, 0.32)
    assert "(2.1-2.1)" in text and "Rosenstein's method stays within 6 %" in text and "nan" not in text
    assert text.endswith("the table's message says which and why.")
    assert _cell(pd.NA) == "" and _cell(math.nan) == ""


@pytest.mark.slow
def test_report_is_self_contained_and_loads_in_a_browser(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spectrum(0.22, 0.01, 3.4).assign(
        index=[1, 2], bits_per_s=[0.32, -1.44], stderr_bits_per_s=[0.01, 0.01], mean_trace=-21.3
    ).to_csv(tmp_path / "lyapunov_spectrum.csv", index=False)
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    fig.savefig(tmp_path / "fig7_time_history.png")
    plt.close(fig)
    page, md = build_report(tmp_path)
    text = page.read_text()
    assert "data:image/png;base64," in text and "<img" in text
    assert "reproduced" in md.read_text() and "Fig. 7. Time histories" in md.read_text()
    assert not any(ref in text for ref in ("src='http", 'src="http', "href='http", 'href="http'))
    if not shutil.which("chromium"):
        pytest.skip("no Chromium (apt-get install chromium) to check the page in a browser")
    check = check_in_browser(page, tmp_path / "shot.png")
    assert check is not None and check["images"] == 1 and check["broken"] == 0 and check["external_references"] == 0
    assert (tmp_path / "shot.png").stat().st_size > 10_000
    # The check can fail: the same page with its image's bytes corrupted has one broken image.
    start = text.index("base64,") + len("base64,")
    page.write_text(text[:start] + "AAAA" + text[text.index("'", start) :])
    broken = check_in_browser(page, tmp_path / "shot2.png")
    assert broken is not None and broken["images"] == 1 and broken["broken"] == 1


def test_a_chaotic_label_less_than_2_5_standard_errors_above_the_chaos_threshold_is_counted_fragile():
    motions = ["chaotic", "chaotic", "chaotic", "chaotic", "quasi-periodic or long period", "period-2"]
    table = per_value(motions).assign(
        lambda1=[0.31, 0.54, 0.56, 0.70, 0.25, 0.30],  # threshold 3 x 0.1 = 0.3: 0.31 and 0.54 are within 0.25 above it
        lambda1_stderr=0.1,  # 0.56 and 0.70 are not; the quasi-periodic and period-2 values are not chaotic
    )
    assert (
        "4 of 6 values chaotic (2 of them fragile: lambda_1 less than 2.5 standard errors above the 3-standard-error "
        "threshold, where a start displaced by 1e-8 may flip the label), 1 periodic"
        in r.claim_damping_sensitivity(table).ours
    )


def test_a_range_no_sweep_spans_is_read_from_the_sweep_with_most_values_there_or_said_too_few():
    first_range = np.radians(np.arange(0, 60.1, 2.5))  # Fig. 6(a) alone: nothing of 288-360 deg
    only_a = per_value(["chaotic"] * len(first_range), None, first_range)
    partial = per_value(["chaotic"] * 3, None, np.radians([300.0, 310.0, 320.0]))
    claim = r.claim_windows_and_crises([only_a])
    assert claim.ours.split("; ")[1] == "288-360 deg: 0 values in the sweeps, too few to tell"
    assert claim.verdict == r.NOT
    assert (
        r.claim_windows_and_crises([only_a, partial])
        .ours.split("; ")[1]
        .startswith("288-360 deg in 10 deg steps: 3 chaotic values")
    )


def test_a_periodic_value_next_to_a_fragile_chaotic_label_is_no_evidence_of_the_jump():
    """Fig. 4's rule: a chaotic label within 2.5 standard errors of the threshold may flip in a re-run,
    so a period-n value beside it makes the verdict partly, not reproduced; beside a robust one it does."""
    motions = ["quasi-periodic or long period", "chaotic", "period-28", "quasi-periodic or long period"]
    stderr = [0.05, 0.068, 0.03, 0.05]
    fragile = per_value(motions).assign(lambda1=[0.1, 0.2245, -0.02, 0.05], lambda1_stderr=stderr)  # 3.3 sigma
    claim = r.claim_damping_sensitivity(fragile)
    assert claim.verdict == r.PARTLY
    assert "only where the chaotic label is fragile: 1 pair, e.g. 1000 -> 2000 kg/s" in claim.ours
    robust = fragile.assign(lambda1=[0.1, 0.40, -0.02, 0.05])  # 5.9 sigma: 2.9 above the threshold
    claim = r.claim_damping_sensitivity(robust)
    assert claim.verdict == r.REPRODUCED and "fragile chaotic label" not in claim.ours


def test_a_window_or_crisis_beside_a_fragile_chaotic_label_is_listed_apart():
    """Figs. 5-6's rule as Fig. 4's: a chaotic label 3.3 standard errors above zero may flip in a run from a displaced start,
    so a window bounded by it, or a crisis at it, is not counted; bounded by robust labels they are."""
    alpha = np.radians(np.r_[np.arange(0, 61, 5), np.arange(290, 361, 5)])
    inside = ["chaotic", "chaotic", "period-3", "chaotic", "chaotic"]
    motions = inside + ["chaotic"] * 8 + inside + ["chaotic"] * 10
    spreads = np.ones(len(alpha))
    spreads[[1, 14]] = 5.0  # a crisis in each range, between rows 0/1 and 13/14
    robust = per_value(motions, spreads, alpha).assign(lambda1=0.5, lambda1_stderr=0.05)  # 10 sigma
    assert r.claim_windows_and_crises([robust]).verdict == r.REPRODUCED
    lam = np.full(len(alpha), 0.5)
    lam[[3, 13]] = 0.165  # 3.3 sigma: the window's right neighbour in the first range, the crisis's chaotic value
    claim = r.claim_windows_and_crises([robust.assign(lambda1=lam)])
    assert claim.verdict == r.PARTLY
    first, second = claim.ours.split("; ")
    assert "0 periodic windows inside the chaotic range" in first
    assert first.endswith("[not counted, resting on a fragile chaotic value: 1 window (period-3 at 10 deg)]")
    assert "1 periodic window inside the chaotic range (period-3 at 300 deg), 0 abrupt changes" in second
    assert second.endswith("[not counted, resting on a fragile chaotic value: 1 change (at 295 deg)]")
    lam = np.full(len(alpha), 0.5)
    lam[1] = 0.165  # the window's left neighbour; the first range's crisis is at the robust row 0
    first = r.claim_windows_and_crises([robust.assign(lambda1=lam)]).ours.split("; ")[0]
    assert "0 periodic windows inside the chaotic range, 1 abrupt change of the attractor's size" in first
    assert first.endswith("[not counted, resting on a fragile chaotic value: 1 window (period-3 at 10 deg)]")
