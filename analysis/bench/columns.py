"""The data dictionary of the bench tables: what every column of bench*.csv holds, with its unit."""

from __future__ import annotations

from ..engine.tables import COUNT, ERROR, ESTIMATE, EXACT, Column

_TEXT = "-"

#: Every column of the bench tables (bench, bench_ensemble, bench_throughput, bench_ratios,
#: bench_rhs_cost, bench_levers, bench_steps, bench_floor); a table uses those it has.
BENCH_COLUMNS: dict[str, Column] = {
    "work": Column(_TEXT, "what is timed: (a) ... (h), as in the bench's docstring"),
    "tool": Column(_TEXT, "who computes it: ours or a peer (its package and right-hand side)"),
    "method": Column(_TEXT, "the integration method"),
    "setting": Column(_TEXT, "tolerances, step counts or workers of this row"),
    "how": Column(_TEXT, "how the ensemble is parallelised"),
    "error_t10": Column(
        "m, rad, m/s, rad/s",
        "max absolute state error at t = 10 s against the rtol 1e-13 reference (each state in its own unit)",
        ERROR,
    ),
    "wall_s_median": Column("s", "wall time, median over the repeats", ERROR),
    "wall_s_spread": Column("s", "wall time, largest minus smallest over the repeats", ERROR),
    "wall_s_best": Column("s", "wall time, best of the repeats", ERROR),
    "wall_s": Column("s", "wall time, measured once", ERROR),
    "repeats": Column("1", "how many times it was timed", COUNT),
    "rhs_evaluations": Column("1", "right-hand side evaluations of one run", EXACT),
    "alphas": Column("1", "alpha values of the ensemble", COUNT),
    "periods": Column("1", "forcing periods integrated per alpha", COUNT),
    "keep": Column("1", "last strobe states kept per alpha", COUNT),
    "compile_s": Column("s", "of the wall time, compilation (JIT or C)", ERROR),
    "cpu_s": Column("s", "CPU time of all processes", ERROR),
    "cores_used": Column("1", "CPU time / wall time", ESTIMATE),
    "period1_alphas": Column("1", "alphas where our section is period-1", COUNT),
    "agree_at_period1": Column("1", "of those, where the tool's last strobe state agrees with ours to 1e-3", COUNT),
    "max_rel_diff_last": Column("1", "largest difference from ours of the last strobe state, relative", ERROR),
    "max_rel_diff_window": Column("1", "largest difference from ours over the kept window, relative", ERROR),
    "disagree_deg": Column("deg", "the period-1 alphas where the tool disagrees with ours"),
    "our_drift_at_disagree": Column("1", "how far our own section still moved in its last period there", ERROR),
    "our_drift_median_period1": Column("1", "the same drift, median over our period-1 alphas", ERROR),
    "same_period_n": Column("1", "alphas where the tool's section has our period", COUNT),
    "wall_vs_ours": Column("1", "the row's wall time / ours integrating every period, same tolerance", ESTIMATE),
    "points": Column("1", "sweep points", COUNT),
    "per_point_ms": Column("ms", "wall time per point through the sweep engine", ERROR),
    "work_per_point_ms": Column("ms", "the point's own work, computed in a loop", ERROR),
    "overhead_per_point_ms": Column("ms", "per point, the engine's wall time beyond the point's own work", ERROR),
    "points_per_s": Column("1/s", "sweep points per second of wall time", ESTIMATE),
    "standard_map_projected_s": Column("s", "the 161 x 144 chaos map at this rate (projected)", ESTIMATE),
    "settled_vs_integrated_max": Column(
        "1/s or 1", "largest difference, settled orbits taken against every period integrated", ERROR
    ),
    "settled_vs_reference_max": Column("1/s or 1", "largest difference, settled orbits against the reference", ERROR),
    "integrated_vs_reference_max": Column(
        "1/s or 1", "largest difference, every period integrated against the reference", ERROR
    ),
    "peer": Column(_TEXT, "the peer's tool, method and setting"),
    "peer_error": Column("m, rad, m/s, rad/s", "the peer's error at t = 10 s (as error_t10)", ERROR),
    "peer_s": Column("s", "the peer's wall time (median)", ERROR),
    "ours": Column(_TEXT, "our fastest setting with equal or better error"),
    "our_error": Column("m, rad, m/s, rad/s", "its error at t = 10 s (as error_t10)", ERROR),
    "our_s": Column("s", "its wall time (median)", ERROR),
    "speedup": Column("1", "the peer's time / ours", ESTIMATE),
    "rhs": Column(_TEXT, "which right-hand side: generated or hand-written C"),
    "ns_per_call_best": Column("ns", "one RHS evaluation, best of 5 loops", ESTIMATE),
    "ns_per_call_median": Column("ns", "one RHS evaluation, median of 5 loops", ESTIMATE),
    "max_rel_difference": Column("1", "largest relative difference between the two RHS", ERROR),
    "model": Column(_TEXT, "the model the levers are switched on"),
    "error": Column("m, rad, m/s, rad/s", "max absolute state error at error_at_s against DOP853 at rtol 1e-13", ERROR),
    "error_at_s": Column("s", "when the error is measured, from rest", EXACT),
    "lever": Column(_TEXT, "the speed lever switched off (or all on)"),
    "slowdown_vs_default": Column("1", "wall time / that with all levers on", ESTIMATE),
    "variant": Column(_TEXT, "the model's exponents, with or without the singular terms, or every spring linear"),
    "run_accepted_per_period": Column(
        "1", "the run's accepted steps (cut and landed ones included), per forcing period", EXACT
    ),
    "run_rejected_per_period": Column(
        "1", "the run's redone steps (rejected, overshot, flipped), per forcing period", EXACT
    ),
    "surface": Column(_TEXT, "the switching surface a step is nearest (or away from any crossing)"),
    "kind": Column(_TEXT, "the surface's kind: damper (a branch, cut) or spring (a zero crossing, landed on)"),
    "crossings_per_period": Column("1", "crossings of the surface per forcing period", EXACT),
    "time_share": Column("1", "share of the logged time covered by the accepted steps charged to it", EXACT),
    "accepted_per_period": Column("1", "accepted steps charged to it, per forcing period", EXACT),
    "rejected_per_period": Column(
        "1", "attempted steps redone (rejected, overshot, flipped), per forcing period", EXACT
    ),
    "excess_accepted_per_period": Column(
        "1", "accepted steps beyond the step density away from any crossing, per forcing period", ESTIMATE
    ),
    "excess_rejected_per_period": Column(
        "1", "redone steps beyond the rate away from any crossing, per forcing period", ESTIMATE
    ),
    "attempted_share": Column("1", "share of all attempted steps charged to it", EXACT),
}
