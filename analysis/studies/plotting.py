"""What every study figure shares: a figure without pyplot, labels from the model, saving.

Figures are built on :class:`matplotlib.figure.Figure` directly, not on ``pyplot``: no
global backend is selected and no figure registry is kept, so importing a study changes
nothing in a user's notebook. Labels come from the model's own state names and units
(``x_b [m]`` is drawn as :math:`x_{b}` [m], ``theta_dot`` as :math:`\\dot\\theta` [rad/s]).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

GREEK = {
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa", "lambda", "mu",
    "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi", "omega",
    "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Phi", "Psi", "Omega",
}  # fmt: skip


def symbol(name: str) -> str:
    """Math text for a state or parameter name: ``x_b`` -> ``$x_{b}$``, ``theta_dot`` -> ``$\\dot{\\theta}$``.

    Parameters
    ----------
    name : str
        A state or parameter name.

    Returns
    -------
    str
        Matplotlib math text.
    """
    dot = name.endswith("_dot")
    base = name.removesuffix("_dot")
    head, _, sub = base.partition("_")
    head_tex = f"\\{head}" if head in GREEK else head
    core = f"{head_tex}_{{{sub.replace('_', ',')}}}" if sub else head_tex
    return f"$\\dot{{{core}}}$" if dot else f"${core}$"


def label(name: str, unit: str) -> str:
    """An axis label: the name's symbol and its unit in brackets.

    Parameters
    ----------
    name : str
        A state or parameter name.
    unit : str
        Its unit.

    Returns
    -------
    str
        The label.
    """
    return f"{symbol(name)} [{unit}]" if unit and unit != "1" else symbol(name)


def grid_shape(n: int) -> tuple[int, int]:
    """Rows and columns for ``n`` panels: one column up to 2, two columns up to 8, then three.

    Parameters
    ----------
    n : int
        Number of panels.

    Returns
    -------
    tuple of int
        (rows, columns).
    """
    cols = 1 if n <= 2 else (2 if n <= 8 else 3)
    return math.ceil(n / cols), cols


def new_figure(
    nrows: int = 1,
    ncols: int = 1,
    *,
    figsize: tuple[float, float] | None = None,
    squeeze: bool = False,
    layout: Any = None,
    **kwargs: Any,
) -> tuple[Any, Any]:
    """A figure and its axes (a 2-D array unless ``squeeze``), with no pyplot state.

    Parameters
    ----------
    nrows : int, optional
        Rows of axes.
    ncols : int, optional
        Columns of axes.
    figsize : tuple of float, optional
        Size in inches.
    squeeze : bool, optional
        Squeeze the axes array as ``plt.subplots`` does.
    layout : object, optional
        Matplotlib layout engine.
    **kwargs
        More ``Figure.subplots`` arguments.

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure (no pyplot state).
    axes : numpy.ndarray
        Its axes.
    """
    # matplotlib costs about a second to import; worker processes that only compute never load it.
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize or (5.5 * ncols, 3.4 * nrows), layout=layout)
    axes = fig.subplots(nrows, ncols, squeeze=squeeze, **kwargs)
    return fig, axes


def panels(n: int, *, width: float = 5.5, height: float = 3.4, **kwargs: Any) -> tuple[Any, list[Any]]:
    """A figure with one panel per item (``n`` of them) in a grid; unused cells hidden.

    Parameters
    ----------
    n : int
        Number of panels.
    width : float, optional
        Width of a panel [in].
    height : float, optional
        Height of a panel [in].
    **kwargs
        More :func:`new_figure` arguments.

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    axes : list
        The ``n`` visible axes.
    """
    rows, cols = grid_shape(n)
    fig, axes = new_figure(rows, cols, figsize=(width * cols, height * rows), **kwargs)
    flat = list(axes.flat)
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def letters(n: int) -> Sequence[str]:
    """Panel letters a, b, c, ...

    Parameters
    ----------
    n : int
        Number of panels.

    Returns
    -------
    sequence of str
        The first ``n`` letters.
    """
    return [chr(ord("a") + i) for i in range(n)]


def save(fig: Any, stem: Path) -> list[Path]:
    """Write ``stem.png`` (150 dpi) and ``stem.pdf``; return both paths.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    stem : pathlib.Path
        The figure's path without suffix.

    Returns
    -------
    list of pathlib.Path
        The PNG and PDF written.
    """
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [stem.with_suffix(".png"), stem.with_suffix(".pdf")]
    fig.savefig(paths[0], dpi=150, bbox_inches="tight")
    fig.savefig(paths[1], bbox_inches="tight")
    return paths


def marker_size(n_points: int, *, dense: float = 0.6, crowd: int = 60_000, sparse: float = 9.0) -> float:
    """Scatter marker area [pt^2] for ``n_points`` points: small when they fill the axes, visible when few.

    Parameters
    ----------
    n_points : int
        Points in the scatter.
    dense : float, optional
        The area when there are ``crowd`` points or more.
    crowd : int, optional
        How many points fill the axes (60 000: 240 parameter values x 250 strobe points).
    sparse : float, optional
        The largest area, for a few points.

    Returns
    -------
    float
        The marker area, ``dense * crowd / n_points`` within ``[dense, sparse]``.
    """
    return float(min(sparse, max(dense, dense * crowd / max(n_points, 1))))


def robust_limits(
    values: Sequence[float] | np.ndarray,
    groups: Sequence[Any] | np.ndarray,
    *,
    quantile: float = 0.02,
    reach: float = 0.25,
) -> tuple[float, float]:
    """Axis limits that show the bulk of a bifurcation diagram, not one far-off group.

    Each group (the points of one parameter value) spans [min, max]; the bulk runs from the
    ``quantile`` of the groups' minima to the ``1 - quantile`` of their maxima. The limits then
    reach out to every point within ``reach`` times the bulk's span of it, so that the tails of
    the attractor stay in; only points farther out (a coexisting attractor far away, a transient)
    fall outside, for the caller to mark at the edge.

    Parameters
    ----------
    values : sequence of float
        The plotted values.
    groups : sequence
        The group of each value (e.g. the parameter value it belongs to).
    quantile : float, optional
        Fraction of the groups whose extremes may lie outside the bulk.
    reach : float, optional
        How far beyond the bulk (in its span) points are still shown.

    Returns
    -------
    tuple of float
        (lower, upper), padded by 4 % of the span.
    """
    frame = pd.DataFrame({"v": np.asarray(values, dtype=float), "g": list(groups)})
    frame = frame[np.isfinite(frame["v"])]
    if frame.empty:
        return (-1.0, 1.0)
    extremes = frame.groupby("g")["v"].agg(["min", "max"])
    lo, hi = float(extremes["min"].quantile(quantile)), float(extremes["max"].quantile(1 - quantile))
    span = max(hi - lo, 1e-12)
    v = frame["v"].to_numpy()
    lo = float(v[v >= lo - reach * span].min())
    hi = float(v[v <= hi + reach * span].max())
    pad = 0.04 * max(hi - lo, 1e-12)
    return lo - pad, hi + pad


def log_ticks(ax: Any, axis: str = "y") -> None:
    """Readable ticks on a log axis: plain numbers (0.05, 0.1, 0.2), no repeated ``10^-1`` on the minor ticks.

    Over more than three decades the major ticks stay powers of ten; over fewer, 1-2-5 steps
    (or 1-2-3-5-7 within a decade) are labelled and the minor ticks are not.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes, with its data drawn (the limits decide the ticks).
    axis : str, optional
        ``"x"`` or ``"y"``.
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    target = ax.yaxis if axis == "y" else ax.xaxis
    lo, hi = ax.get_ylim() if axis == "y" else ax.get_xlim()
    if not (lo > 0 and hi > lo):
        return
    decades = math.log10(hi / lo)
    target.set_minor_formatter(NullFormatter())
    if decades > 3:
        return
    subs = (1.0, 2.0, 5.0) if decades > 1 else (1.0, 2.0, 3.0, 5.0, 7.0)
    target.set_major_locator(LogLocator(base=10, subs=subs))
    target.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    target.set_minor_locator(LogLocator(base=10, subs=tuple(float(s) for s in range(1, 10) if s not in subs)))
