"""What the study figures show: robust limits, the lambda_1 key and its rule, readable log ticks, marker sizes."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from analysis import load_model
from analysis.engine.orbits import CHAOTIC, classify_motion
from analysis.studies import bifurcation
from analysis.studies.plotting import log_ticks, marker_size, new_figure, robust_limits


@pytest.fixture
def figures(monkeypatch):
    """The figures the study functions save (instead of writing them)."""
    saved = []
    monkeypatch.setattr(bifurcation, "save", lambda fig, stem: saved.append(fig) or [])
    return saved


def diagram(far=None, n_values=40, keep=50, seed=2):
    rng = np.random.default_rng(seed)
    values = np.linspace(0.0, 1.0, n_values)
    rows = [
        {"value": v, "strobe_index": 100 + k, "theta": rng.uniform(-1.0, 1.0) * (0.5 + v), "status": "ok"}
        for v in values
        for k in range(keep)
    ]
    section = pd.DataFrame(rows)
    if far is not None:  # one value whose attractor lies far away
        section.loc[section["value"] == values[7], "theta"] = far
    return section


def test_robust_limits_leave_out_a_far_group_but_keep_the_tails():
    section = diagram(far=-20.0)
    lo, hi = robust_limits(section["theta"], section["value"])
    bulk = section[section["theta"] > -5]["theta"]
    assert lo < bulk.min() and hi > bulk.max()  # every point of the bulk stays in, its tails too
    assert lo > -5.0  # the far group does not squeeze it
    lo2, hi2 = robust_limits(diagram()["theta"], diagram()["value"])
    assert lo2 <= diagram()["theta"].min() and hi2 >= diagram()["theta"].max()  # nothing to leave out


def per_value_rows():
    rows = [(0.0, 0.30, 0.05, 0), (0.1, 0.05, 0.03, 0), (0.2, -0.10, 0.02, 2), (0.3, 0.40, 0.20, 0)]
    frame = pd.DataFrame(rows, columns=["value", "lambda1", "lambda1_stderr", "orbit_period"])
    frame["motion"] = [classify_motion(n, lam, se) for _, lam, se, n in rows]
    frame["status"] = "ok"
    return frame


def test_lambda_panel_calls_chaotic_only_above_three_standard_errors(figures):
    model = load_model("halfcar")
    per_value = per_value_rows()
    section = diagram(n_values=4)
    section["value"] = np.repeat(per_value["value"].to_numpy(), 50)
    bifurcation.bifurcation_figure(model, section, per_value, None, param="c_r2u", coordinates=("theta",))
    lam_ax = figures[0].axes[-1]
    containers = {c.get_label(): c for c in lam_ax.containers}
    chaotic = containers[bifurcation.MOTION_STYLE[CHAOTIC][1]]
    x = chaotic.lines[0].get_xdata()
    assert list(x) == [0.0]  # 0.30 > 3 x 0.05; not 0.05 (within 3 x 0.03) nor 0.40 (within 3 x 0.20)
    bars = chaotic.lines[2][0].get_segments()[0]
    assert bars[1][1] - bars[0][1] == pytest.approx(6 * 0.05)  # +-3 standard errors
    assert lam_ax.get_legend() is not None and len(containers) == 3  # the key: periodic, chaotic, neither


def test_a_far_attractor_is_marked_off_the_axis_and_counted(figures):
    model = load_model("halfcar")
    section = diagram(far=-20.0)
    per_value = pd.DataFrame({"value": sorted(section["value"].unique()), "status": "ok"})
    bifurcation.bifurcation_figure(model, section, per_value, None, param="c_r2u", coordinates=("theta",))
    ax = figures[0].axes[0]
    assert ax.get_ylim()[0] > -5.0
    assert "1 value off the axis" in " ".join(t.get_text() for t in ax.get_legend().get_texts())
    assert "k = 100 ... 149" in " ".join(t.get_text() for t in ax.texts)  # k is said on the figure


def test_log_ticks_are_plain_numbers_without_repeats():
    fig, axes = new_figure(1, 1)
    ax = axes[0, 0]
    ax.semilogy([0, 1], [0.05, 12.0])  # 2.4 decades (with the margins): 1-2-5 steps
    log_ticks(ax)
    fig.draw_without_rendering()
    lo, hi = ax.get_ylim()
    shown = [(t.get_text(), v) for t, v in zip(ax.get_yticklabels(), ax.get_yticks()) if lo <= v <= hi]
    labels = [text for text, _ in shown]
    assert labels == ["0.05", "0.1", "0.2", "0.5", "1", "2", "5", "10"]
    assert not any(t.get_text() for t in ax.get_yticklabels(minor=True))


def test_marker_size_grows_as_points_get_few():
    assert marker_size(60_250) == pytest.approx(0.6) and marker_size(12) == pytest.approx(9.0)
    assert marker_size(4300, dense=0.8, crowd=4300) == pytest.approx(0.8)
    assert marker_size(1000) > marker_size(10_000) > marker_size(100_000)


def test_a_periodic_poincare_section_is_drawn_as_its_points_not_as_a_cloud(monkeypatch, tmp_path):
    """Strobe states equal to 1e-9 (the integration error) are one point: the panel says so and spans 2 %."""
    from analysis.studies import poincare_map

    saved = []
    monkeypatch.setattr(poincare_map, "save", lambda fig, stem: saved.append(fig) or [])
    model = load_model("halfcar")
    rng = np.random.default_rng(0)
    fixed = 0.01 + np.arange(model.n_state) / 100
    periodic = pd.DataFrame(fixed + 1e-9 * rng.standard_normal((200, model.n_state)), columns=model.state_names)
    chaotic = pd.DataFrame(rng.standard_normal((200, model.n_state)), columns=model.state_names)
    for frame in (periodic, chaotic):
        poincare_map.poincare_map_figure(model, frame, tmp_path / "p", coordinates=("x_b",))
    (ax_periodic,), (ax_chaotic,) = (fig.axes for fig in saved)
    assert "a period-1 orbit" in ax_periodic.get_title() and "orbit" not in ax_chaotic.get_title()
    lo, hi = ax_periodic.get_xlim()
    assert hi - lo == pytest.approx(2 * 0.02 * 0.01, rel=1e-3) and lo < 0.01 < hi
    assert ax_periodic.xaxis.get_major_formatter().get_useOffset() is False


def test_one_value_without_error_bars_gets_a_lambda_axis_that_holds_it_and_zero(figures):
    """A single lambda_1 without a standard error (a window too short for its batches) spans no range
    of its own: the axis still holds the value and the zero line, with no matplotlib warning."""
    import warnings

    model = load_model("halfcar")
    section = diagram(n_values=1)
    per_value = pd.DataFrame(
        {"value": [0.0], "lambda1": [-0.15], "lambda1_stderr": [np.nan], "motion": ["period-1"], "status": "ok"}
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        bifurcation.bifurcation_figure(model, section, per_value, None, param="c_r2u", coordinates=("theta",))
    bottom, top = figures[0].axes[-1].get_ylim()
    assert bottom < -0.15 and top > 0.0


def test_a_spectrum_of_one_period_is_drawn_as_points_on_its_log_time_axis(monkeypatch):
    """One re-orthonormalisation: the running averages are one point each, at the averaging time of one
    period (not at t - t[0] = 0, which a log axis cannot show)."""
    import warnings

    from analysis.engine.lyapunov import lyapunov_spectrum
    from analysis.studies import spectrum

    saved = []
    monkeypatch.setattr(spectrum, "save", lambda fig, stem: saved.append(fig) or [])
    model = load_model("duffing")
    result = lyapunov_spectrum(model, None, n_transient_periods=0, n_periods=1)
    table, history = spectrum.spectrum_tables(result)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        spectrum.spectrum_figure(history, table, None, t_start=result.t_start)
    line = saved[0].axes[0].lines[0]
    period = model.forcing_period(None)
    assert line.get_xdata() == pytest.approx([period]) and line.get_marker() == "o"
