"""Everything Zhu & Ishitobi (2004) state, and the protocol choices we make to reproduce it.

The paper layer's one module of numbers: the model and its observed coordinates, each
figure's protocol and range, the numbers the paper claims, and the captions of its figures.
The engine and the studies know none of them; :mod:`analysis.paper.reproduce` passes them in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..studies.diagnostics import SeriesProtocol
from ..studies.frequency_response import Dwell

REFERENCE = (
    "Q. Zhu, M. Ishitobi, Chaos and bifurcations in a nonlinear vehicle model, "
    "J. Sound Vib. 275 (2004) 1136-1146, doi:10.1016/j.jsv.2003.10.016"
)

# ------------------------------------------------------------------- the model

#: The paper's model: eq. (1) read as printed (cm); ``halfcar_si`` is the SI reading.
MODEL = "halfcar"
MODEL_SI = "halfcar_si"
#: The coordinates of Figs. 3, 7 and 8, in the paper's panel order.
COORDINATES = ("x_b", "theta", "x_f", "x_r")
#: Figs. 4-6 show theta at the Poincare section.
SECTION_COORDINATE = "theta"
PITCH_COORDINATE = "theta"
HEAVE_COORDINATES = ("x_b", "x_f", "x_r")
#: The chaotic point of Figs. 7-8 and of the Section 3 table (the model's defaults).
CHAOTIC_POINT = {"A": 0.08, "f": 3.6, "alpha": math.pi / 9}

# ----------------------------------------------------------------- protocols

#: Fig. 3: f = 0.01 ... 6.00 Hz in 0.01 Hz steps, up and down.
FIG3_RANGE = (0.01, 6.0, 0.01)
#: Fig. 3's dwell (the paper gives none): 100 periods per step, the last 20 measured, bounded to
#: as many seconds as at 1 Hz below 1 Hz (quasi-static there). The dwell study justifies it.
FIG3_DWELL = Dwell(transient_periods=80, measure_periods=20, floor_frequency=1.0)
#: The dwells of the dwell study (periods per step, the last 20 measured in each).
DWELLS = (50, 100, 200, 400)


def study_dwell(periods: int) -> Dwell:
    """The dwell study's dwell of ``periods`` a step: Fig. 3's, with as many periods in all.

    Parameters
    ----------
    periods : int
        Forcing periods per step, transient and measured (more than Fig. 3's measured ones).

    Returns
    -------
    Dwell
        Fig. 3's measured periods and floor frequency, the rest transient.
    """
    measure = FIG3_DWELL.measure_periods
    return Dwell(periods - measure, measure, FIG3_DWELL.floor_frequency)


#: Figs. 4-6: 1440 periods (0 ... 400 s at 3.6 Hz) from zero initial conditions, the last 250 kept.
SECTION_PERIODS, SECTION_KEEP = 1440, 250
#: Fig. 4's damping set (Section 3): c_r2d fixed at 360 kg/s while c_r2u varies over 0 ... 3000 kg/s.
FIG4_PARAMS = {
    "A": 0.08,
    "f": 3.6,
    "alpha": math.pi / 9,
    "c_f2u": 500.0,
    "c_f2d": 500.0 / 1.39,
    "c_r2d": 360.0,
    "c_f1": 10.0,
    "c_r1": 10.0,
}
FIG4_RANGE = (0.0, 3000.0, 151)
#: Fig. 5: alpha = 0 ... 2 pi in 1 degree steps.
FIG5_RANGE = (0.0, 2 * math.pi, 361)
#: Figs. 6(a), 6(b): the enlarged alpha ranges (the paper: 0 < alpha < pi/3 and 1.6 pi < alpha < 2 pi),
#: recomputed in FIG6_STEP_DEG steps.
FIG6_RANGES = ((0.0, math.pi / 3), (1.6 * math.pi, 2 * math.pi))
FIG6_STEP_DEG = 0.25
#: Figs. 7-8: after 1600 discarded cycles, 10 s of time history and 4300 Poincare points.
DISCARD_PERIODS = 1600
FIG7_DURATION_S = 10.0
FIG8_POINTS = 4300
#: Section 3's time series: every 0.0043 s, 10^5 samples after 1600 cycles.
SERIES = SeriesProtocol(discard_periods=1600, dt=0.0043, samples=100_000)
#: The continuation of the periodic branches behind Fig. 3.
CONTINUATION_RANGE = (0.5, 6.0)
#: The convergence ladder's periodic case: a smaller road amplitude gives a period-1 orbit.
PERIODIC_CASE = {"A": 0.02}
#: The chaos map of the (f, alpha) plane: the standard grid (f = 2 ... 6 Hz in 0.025 Hz steps,
#: alpha = 0 ... 357.5 degrees in 2.5 degree steps) and the coarse one inside `halfcar paper`
#: (41 x 37: 0.1 Hz and 10 degree steps), both with the 1190 + 250 period protocol of Figs. 4-6.
CHAOS_MAP_STANDARD = ((2.0, 6.0, 161), (0.0, math.radians(357.5), 144))
CHAOS_MAP_COARSE = ((2.0, 6.0, 41), (0.0, 2 * math.pi, 37))
#: The exact spectrum: 400 transient periods, then 2000.
SPECTRUM_PERIODS = (400, 2000)

# ------------------------------------------------------------ what it claims


@dataclass(frozen=True)
class PaperClaims:
    """The numbers of the paper's Section 3 that our verdict rules compare with.

    Attributes
    ----------
    first_jump_hz, second_jump_hz : float
        The jumps of Fig. 3 [Hz].
    unstable_region_hz : tuple of float
        "instability region as 3.0 < f < 5.4 Hz".
    window_ranges_rad : tuple of (float, float)
        The alpha ranges of the period windows and crises [rad].
    """

    first_jump_hz: float = 3.6
    second_jump_hz: float = 4.6
    unstable_region_hz: tuple[float, float] = (3.0, 5.4)
    window_ranges_rad: tuple[tuple[float, float], ...] = FIG6_RANGES


PAPER = PaperClaims()

#: Section 3: D2 (Grassberger-Procaccia) and the dominant exponent (Wolf et al.) in bits/s.
PAPER_TIMESERIES = {
    "x_b": {"d2": 2.02, "lambda_bits": 0.78},
    "theta": {"d2": 1.64, "lambda_bits": 6.32},
    "x_f": {"d2": 2.01, "lambda_bits": 2.32},
    "x_r": {"d2": 1.69, "lambda_bits": 3.93},
}

# ------------------------------------------------------------------ captions

#: The paper's figure captions, by our figure's file stem.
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
    "dwell_frequency_response": f"(No figure in the paper.) max|x_b| of Fig. 3(a) swept with dwells of {', '.join(map(str, DWELLS[:-1]))} and {DWELLS[-1]} forcing periods per frequency step (the last {FIG3_DWELL.measure_periods} measured in each): the dwell study behind Fig. 3's {FIG3_DWELL.transient_periods + FIG3_DWELL.measure_periods} periods per step.",
    "timeseries_mutual_information": "(No figure in the paper.) Average mutual information of each coordinate's series against the lag; its first minimum is the embedding delay of D2 and of the Wolf and Rosenstein estimates.",
    "timeseries_lyapunov": "(No figure in the paper.) The largest Lyapunov exponent from each coordinate's series: Wolf et al.'s running estimates beside the paper's values and the exact lambda_1 of the variational equations, and Rosenstein et al.'s mean log divergence with the range of its fit.",
    "convergence": "(No figure in the paper.) The tolerance ladder: the error at t = 10 s against the cost, the chaotic section's Wasserstein distance to the reference beside its floor, and lambda_1, for each integrator setting.",
}

#: Short titles of the figures, for the report's contents (by file stem).
FIGURE_TITLES = {
    "fig3_frequency_response": "Fig. 3: frequency response",
    "fig4_bifurcation_c_r2u": "Fig. 4: bifurcation diagram in c_r2u",
    "fig5_bifurcation_alpha": "Fig. 5: bifurcation diagram in alpha",
    "fig6a_bifurcation_alpha": "Fig. 6(a): enlargement, 0 < alpha < pi/3",
    "fig6b_bifurcation_alpha": "Fig. 6(b): enlargement, 1.6 pi < alpha < 2 pi",
    "fig7_time_history": "Fig. 7: time histories",
    "fig8_poincare_map": "Fig. 8: Poincare maps",
    "dwell_frequency_response": "Fig. 3(a) for four dwells",
    "lyapunov_spectrum": "Lyapunov spectrum and its convergence",
    "timeseries_correlation_sums": "correlation sums (D2)",
    "timeseries_mutual_information": "average mutual information (delay)",
    "timeseries_lyapunov": "Wolf and Rosenstein estimates",
    "continuation_f": "periodic branches by continuation",
    "convergence": "tolerance ladder",
    "contact_fig3_comparison": "Fig. 3 in both models",
    "contact_fig5_comparison": "Fig. 5 in both models",
    "chaos_map_f_alpha": "chaos map of the (f, alpha) plane",
}
