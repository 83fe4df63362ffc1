"""Figures from the tidy tables (nothing here computes dynamics): PNG and PDF.

Each function takes the tables a study wrote and returns the paths it saved.
The layouts follow the paper's figures (Figs. 3-8) and add what the paper
lacks: under each bifurcation diagram the largest Lyapunov exponent of every
parameter value, on the same axis.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

LABELS = {
    "x_b": r"$x_b$ [m]",
    "theta": r"$\theta$ [rad]",
    "x_f": r"$x_f$ [m]",
    "x_r": r"$x_r$ [m]",
    "x_b_dot": r"$\dot x_b$ [m/s]",
    "theta_dot": r"$\dot\theta$ [rad/s]",
    "x_f_dot": r"$\dot x_f$ [m/s]",
    "x_r_dot": r"$\dot x_r$ [m/s]",
}
PARAM_LABELS = {"c_r2u": r"$c_{r2u}$ [kg/s]", "alpha": r"$\alpha$ [deg]", "f": "f [Hz]"}
COORDS = ("x_b", "theta", "x_f", "x_r")


def save(fig: plt.Figure, stem: Path) -> list[Path]:
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [stem.with_suffix(".png"), stem.with_suffix(".pdf")]
    fig.savefig(paths[0], dpi=150, bbox_inches="tight")
    fig.savefig(paths[1], bbox_inches="tight")
    plt.close(fig)
    return paths


def frequency_response_figure(table: pd.DataFrame, jumps: pd.DataFrame, stem: Path, title: str = "") -> list[Path]:
    """Fig. 3: max |x| of each coordinate against f, swept up (solid) and down (dashed)."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
    ok = table[table["status"] == "ok"]
    for ax, coord, letter in zip(axes.flat, COORDS, "abcd"):
        for sweep, style, color in (("up", "-", "C0"), ("down", "--", "C3")):
            g = ok[(ok["sweep"] == sweep) & (ok["coordinate"] == coord)]
            ax.plot(g["f"], g["max_abs"], style, color=color, lw=1.1, label=f"f {sweep}")
            for row in jumps[(jumps["sweep"] == sweep) & (jumps["coordinate"] == coord)].itertuples():
                ax.axvline(0.5 * (row.f_before + row.f_after), color=color, lw=0.5, alpha=0.35)
        ax.set_yscale("log")
        ax.set_ylabel("max |" + LABELS[coord].split(" [")[0] + "| [" + LABELS[coord].split(" [")[1])
        ax.set_title(f"({letter}) max |{coord}(t)|", fontsize=10)
        ax.grid(True, which="both", alpha=0.25)
    for ax in axes[1]:
        ax.set_xlabel("forcing frequency f [Hz]")
    axes[0, 0].legend(loc="upper left", fontsize=8)
    fig.suptitle(title or "Frequency response (Fig. 3): thin lines mark detected jumps", fontsize=11)
    fig.tight_layout()
    return save(fig, stem)


def _param_axis(values: np.ndarray, param: str) -> np.ndarray:
    return np.degrees(values) if param == "alpha" else values


def bifurcation_figure(
    section: pd.DataFrame,
    per_value: pd.DataFrame,
    stem: Path,
    *,
    param: str,
    coordinate: str = "theta",
    xlim: tuple[float, float] | None = None,
    title: str = "",
) -> list[Path]:
    """Figs. 4-6: coordinate at the Poincare section against the parameter; lambda_1 below it."""
    fig, (top, bottom) = plt.subplots(
        2, 1, figsize=(10, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 1.2], "hspace": 0.05}
    )
    ok = section[section["status"] == "ok"]
    x = _param_axis(ok["value"].to_numpy(dtype=float), param)
    top.plot(x, ok[coordinate], ",", color="k", alpha=0.6, rasterized=True)
    top.scatter(x, ok[coordinate], s=0.6, color="k", alpha=0.5, rasterized=True, linewidths=0)
    top.set_ylabel(LABELS[coordinate] + " at t = kT")
    failed = section[section["status"] != "ok"]
    for v in _param_axis(failed["value"].to_numpy(dtype=float), param):
        top.axvline(v, color="C3", lw=0.6)
    top.grid(True, alpha=0.25)
    if "lambda1" in per_value:
        good = per_value[per_value["status"] == "ok"]
        xv = _param_axis(good["value"].to_numpy(dtype=float), param)
        lam = good["lambda1"].to_numpy(dtype=float)
        bottom.axhline(0.0, color="0.5", lw=0.8)
        bottom.plot(xv, lam, "-", color="C0", lw=0.8)
        bottom.scatter(xv, lam, s=4, c=np.where(lam > 0, "C3", "C0"), zorder=3)
        bottom.set_ylabel(r"$\lambda_1$ [1/s]")
        bottom.grid(True, alpha=0.25)
    bottom.set_xlabel(PARAM_LABELS.get(param, param))
    if xlim is not None:
        top.set_xlim(*xlim)
    top.set_title(title, fontsize=11)
    return save(fig, stem)


def time_history_figure(
    frame: pd.DataFrame, stem: Path, *, title: str = "", seconds: float | None = None
) -> list[Path]:
    """Fig. 7: x_b, theta, x_f, x_r against time."""
    if seconds is not None:
        frame = frame[frame["t"] <= frame["t"].iloc[0] + seconds]
    fig, axes = plt.subplots(4, 1, figsize=(10, 8), sharex=True)
    for ax, coord in zip(axes, COORDS):
        ax.plot(frame["t"], frame[coord], lw=0.8, color="k")
        ax.set_ylabel(LABELS[coord])
        ax.grid(True, alpha=0.25)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(title or "Time histories (Fig. 7)", fontsize=11)
    fig.tight_layout()
    return save(fig, stem)


def poincare_map_figure(frame: pd.DataFrame, stem: Path, *, title: str = "") -> list[Path]:
    """Fig. 8: each coordinate against its velocity at t = kT."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    for ax, coord, letter in zip(axes.flat, COORDS, "abcd"):
        ax.scatter(frame[coord], frame[coord + "_dot"], s=0.8, color="k", linewidths=0, rasterized=True)
        ax.set_xlabel(LABELS[coord])
        ax.set_ylabel(LABELS[coord + "_dot"])
        ax.set_title(f"({letter}) {len(frame)} points", fontsize=10)
        ax.grid(True, alpha=0.25)
    fig.suptitle(title or "Poincare maps (Fig. 8)", fontsize=11)
    fig.tight_layout()
    return save(fig, stem)


def lyapunov_figure(history: pd.DataFrame, spectrum: pd.DataFrame, stem: Path, *, title: str = "") -> list[Path]:
    """Running averages of the exponents against time (the convergence of the spectrum)."""
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [2.2, 1]})
    t = history["t"] - history["t"].iloc[0]
    for j, col in enumerate(c for c in history.columns if c.startswith("lambda_")):
        ax.plot(t, history[col], lw=0.9, label=rf"$\lambda_{j + 1}$")
    ax.axhline(0, color="0.4", lw=0.7)
    ax.set_xscale("log")
    ax.set_xlabel("averaging time [s]")
    ax.set_ylabel("running average [1/s]")
    ax.legend(ncol=2, fontsize=8)
    ax.grid(True, which="both", alpha=0.25)
    ax2.errorbar(spectrum["index"], spectrum["nats_per_s"], yerr=spectrum["stderr_nats_per_s"], fmt="o", ms=4)
    ax2.axhline(0, color="0.4", lw=0.7)
    ax2.set_xlabel("i")
    ax2.set_ylabel(r"$\lambda_i$ [1/s]")
    ax2.grid(True, alpha=0.25)
    fig.suptitle(title or "Lyapunov spectrum from the variational equations", fontsize=11)
    fig.tight_layout()
    return save(fig, stem)


def dwell_figure(tables: Mapping[int, pd.DataFrame], stem: Path, coordinate: str = "x_b") -> list[Path]:
    """The frequency response of one coordinate for several dwells, stacked."""
    fig, axes = plt.subplots(len(tables), 1, figsize=(10, 2.2 * len(tables)), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, (dwell, table) in zip(axes, sorted(tables.items())):
        ok = table[(table["status"] == "ok") & (table["coordinate"] == coordinate)]
        for sweep, style, color in (("up", "-", "C0"), ("down", "--", "C3")):
            g = ok[ok["sweep"] == sweep]
            ax.plot(g["f"], g["max_abs"], style, color=color, lw=1.0, label=sweep)
        ax.set_yscale("log")
        ax.set_ylabel(f"{dwell} periods")
        ax.grid(True, which="both", alpha=0.25)
    axes[0].legend(fontsize=8)
    axes[0].set_title(f"max |{coordinate}| for dwells of 50-400 periods per 0.01 Hz step", fontsize=11)
    axes[-1].set_xlabel("f [Hz]")
    fig.tight_layout()
    return save(fig, stem)


def enlargement_limits(param: str, ranges: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    return [(math.degrees(a), math.degrees(b)) if param == "alpha" else (a, b) for a, b in ranges]


def timeseries_figures(results: Mapping[str, dict], table: pd.DataFrame, out: Path) -> list[Path]:
    """Section 3's diagnostics: correlation sums with the fitted region, AMI, Wolf and Rosenstein."""
    paths: list[Path] = []
    coords = list(results)
    # correlation sums and local slopes
    fig, axes = plt.subplots(2, len(coords), figsize=(3.6 * len(coords), 6.5), sharex="col")
    for k, coord in enumerate(coords):
        d2 = results[coord]["d2"]
        fit = (d2.radii >= d2.fit_range[0]) & (d2.radii <= d2.fit_range[1])
        ax, ax2 = axes[0, k], axes[1, k]
        ax.loglog(d2.radii, d2.correlation_sum, ".-", color="k", ms=3, lw=0.8)
        ax.loglog(d2.radii[fit], d2.correlation_sum[fit], "o", color="C3", ms=4)
        ax.set_title(f"{coord}: m = {d2.dim}, delay = {d2.delay}", fontsize=10)
        ax.grid(True, which="both", alpha=0.25)
        ax2.semilogx(d2.radii, d2.local_slopes, ".-", color="k", ms=3, lw=0.8)
        ax2.axvspan(*d2.fit_range, color="C3", alpha=0.15)
        ax2.axhline(d2.d2, color="C3", lw=1, label=f"D2 = {d2.d2:.2f} +- {d2.error:.2f}")
        paper = table.loc[table["coordinate"] == coord, "d2_paper"]
        if len(paper) and np.isfinite(paper.iloc[0]):
            ax2.axhline(paper.iloc[0], color="C0", lw=1, ls="--", label=f"paper {paper.iloc[0]:.2f}")
        ax2.set_ylim(0, max(6.0, d2.d2 + 1))
        ax2.set_xlabel("r")
        ax2.legend(fontsize=8)
        ax2.grid(True, which="both", alpha=0.25)
    axes[0, 0].set_ylabel("C(r)")
    axes[1, 0].set_ylabel("d log C / d log r")
    fig.suptitle("Grassberger-Procaccia correlation sums; red: the fitted scaling region", fontsize=11)
    fig.tight_layout()
    paths += save(fig, out / "timeseries_correlation_sums")
    # mutual information
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for coord in coords:
        ami, delay = results[coord]["ami"], results[coord]["delay"]
        line = ax.plot(np.arange(len(ami)), ami, lw=1, label=f"{coord} (delay {delay})")[0]
        ax.plot(delay, ami[delay], "o", color=line.get_color())
    ax.set_xlabel("lag [samples of 0.0043 s]")
    ax.set_ylabel("average mutual information [nats]")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.25)
    ax.set_title("Average mutual information; dots: the first minimum, the embedding delay", fontsize=11)
    fig.tight_layout()
    paths += save(fig, out / "timeseries_mutual_information")
    # Wolf convergence and Rosenstein divergence
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    exact = float(table["lambda_exact_bits"].iloc[0])
    for coord in coords:
        wolf = results[coord]["wolf"]
        line = ax.plot(
            np.arange(1, len(wolf.history) + 1), wolf.history, lw=0.9, label=f"{coord}: {wolf.bits_per_second:.2f}"
        )[0]
        paper = table.loc[table["coordinate"] == coord, "lambda_paper_bits"].iloc[0]
        ax.axhline(paper, color=line.get_color(), ls=":", lw=1)
        ros = results[coord]["rosenstein"]
        ax2.plot(
            ros.times,
            ros.mean_log_divergence,
            lw=0.9,
            color=line.get_color(),
            label=f"{coord}: {ros.bits_per_second:.2f} bits/s",
        )
        ax2.axvspan(*ros.fit_range, color=line.get_color(), alpha=0.06)
    ax.axhline(exact, color="k", lw=1.5, label=f"exact lambda_1 = {exact:.2f}")
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=0.5)
    ax.set_xlabel("evolutions")
    ax.set_ylabel("running estimate [bits/s]")
    ax.set_title("Wolf et al.: running estimates (dotted: the paper's values)", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.25)
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("mean ln d(t)")
    ax2.set_title("Rosenstein et al.: mean log divergence (shaded: fits)", fontsize=10)
    ax2.legend(fontsize=8)
    ax2.grid(True, alpha=0.25)
    fig.tight_layout()
    paths += save(fig, out / "timeseries_lyapunov")
    return paths


def continuation_figure(
    table: pd.DataFrame, sweep: pd.DataFrame | None, stem: Path, *, param: str = "f", coordinate: str = "x_b"
) -> list[Path]:
    """Continued branches (stable solid, unstable dashed, bifurcations marked) over the Fig. 3 sweep."""
    markers = {"fold": ("o", "C1"), "period-doubling": ("s", "C2"), "neimark-sacker": ("^", "C4")}
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2), sharex=True)
    for ax, coord in zip(axes, (coordinate, "theta")):
        if sweep is not None:
            ok = sweep[(sweep["status"] == "ok") & (sweep["coordinate"] == coord)]
            for name, color in (("up", "0.55"), ("down", "0.8")):
                g = ok[ok["sweep"] == name]
                ax.plot(g["f"], g["max_abs"], ".", ms=2, color=color, label=f"sweep {name}", zorder=1)
        for i, (label, branch) in enumerate(table.groupby("branch", sort=False)):
            pts = branch[branch["bifurcation"] == ""]
            color = f"C{i % 10}" if not str(label).startswith("P1") else "k"
            stable = pts["stable"].to_numpy(dtype=bool)
            x, y = pts["value"].to_numpy(), pts[coord].to_numpy()
            for j in range(len(x) - 1):
                ax.plot(
                    x[j : j + 2],
                    y[j : j + 2],
                    "-" if stable[j] and stable[j + 1] else "--",
                    color=color,
                    lw=1.2 if stable[j] else 0.8,
                    zorder=2,
                )
            ax.plot([], [], "-", color=color, label=f"{label} (period {int(pts['periods'].iloc[0])})")
        for kind, (marker, color) in markers.items():
            b = table[table["bifurcation"] == kind]
            ax.plot(b["value"], b[coord], marker, color=color, ms=6, mfc="none", mew=1.5, label=kind, zorder=3)
        ax.set_yscale("log")
        ax.set_xlabel(PARAM_LABELS.get(param, param))
        ax.set_ylabel("max |" + coord + "| over the orbit")
        ax.grid(True, which="both", alpha=0.25)
    axes[1].legend(fontsize=7, loc="lower right")
    fig.suptitle(
        "Periodic branches by continuation: stable solid, unstable dashed; over the sweeps of Fig. 3", fontsize=11
    )
    fig.tight_layout()
    return save(fig, stem)
