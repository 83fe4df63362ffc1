"""Time-series diagnostics on a plain NumPy series: the tools of the paper's Section 3.

* :func:`mutual_information`: average mutual information between ``x(t)`` and
  ``x(t + lag)`` (histogram estimate; Fraser & Swinney 1986 use its first
  minimum as the embedding delay, :func:`first_minimum`).
* :func:`delay_embedding` and :func:`false_nearest_neighbours` (Kennel, Brown &
  Abarbanel 1992) to choose the embedding dimension.
* :func:`correlation_dimension`: the Grassberger-Procaccia (1983) correlation
  sum ``C(r)`` over log-spaced radii with a Theiler window, counted with a k-d
  tree (``scipy.spatial.cKDTree.count_neighbors``: no N x N matrix, memory
  O(N)); the scaling region is chosen automatically (reported, overridable)
  and D2 is the slope there, with its error.
* :func:`wolf_lyapunov`: the fixed-evolution-time algorithm of Wolf, Swift,
  Swinney & Vastano (1985) with replacement of the neighbour (smallest angle
  within a maximum separation), in bits per second, with the number of
  replacements; :func:`rosenstein_lyapunov` (Rosenstein, Collins & De Luca
  1993) as a second opinion.

Every function validates its input (length, finite values, integer
``dim >= 1`` and ``delay >= 1``) and raises ``ValueError`` naming the argument.
An estimate that finds too little in a valid series to estimate from (no scaling
region, no neighbour, a series shorter than the horizon) raises
:class:`TooLittleData`, a ``ValueError`` whose remedy is a longer series (or the
argument it names). Distances use the maximum norm, as in TISEAN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

LN2 = math.log(2.0)


class TooLittleData(ValueError):
    """A valid series holds too little for the estimate: a longer one (or ``remedy``) is the cure.

    Parameters
    ----------
    reason : str
        What is missing, in terms of the series.
    remedy : str, optional
        What the caller can pass instead, named by the function's argument ("" when only a
        longer series helps).

    Attributes
    ----------
    reason, remedy : str
        As given; the message is ``"<reason>; <remedy>"``.
    """

    def __init__(self, reason: str, remedy: str = "") -> None:
        super().__init__(f"{reason}; {remedy}" if remedy else reason)
        self.reason, self.remedy = reason, remedy

    def __reduce__(self) -> tuple[type, tuple[str, str]]:  # pickled back from a worker whole
        return type(self), (self.reason, self.remedy)


# ---------------------------------------------------------------------- checks


def _series(x: object, name: str = "x", min_length: int = 10) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a one-dimensional series, got shape {arr.shape}")
    if arr.size < min_length:
        raise ValueError(f"{name} has {arr.size} samples; at least {min_length} are needed here")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains {int(np.sum(~np.isfinite(arr)))} non-finite values")
    if np.ptp(arr) == 0:
        raise ValueError(f"{name} is constant")
    return arr


def _positive_int(value: object, name: str, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _positive(value: object, name: str) -> float:
    v = float(value)  # type: ignore[arg-type]
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


# ------------------------------------------------------------ mutual information


def mutual_information(x: object, max_lag: int, *, bins: int = 32) -> np.ndarray:
    """``I(lag)`` for ``lag = 0 .. max_lag`` in nats, from a ``bins x bins`` histogram of (x(t), x(t+lag)).

    Parameters
    ----------
    x : array_like
        A one-dimensional finite series.
    max_lag : int
        The largest lag (in samples), less than half the series length.
    bins : int, optional
        Histogram bins per axis (at least 2).

    Returns
    -------
    numpy.ndarray
        The average mutual information [nats], shape ``(max_lag + 1,)``.
    """
    arr = _series(x)
    max_lag = _positive_int(max_lag, "max_lag")
    bins = _positive_int(bins, "bins", 2)
    if max_lag >= arr.size // 2:
        raise ValueError(f"max_lag={max_lag} must be less than half the series length ({arr.size})")
    edges = np.linspace(arr.min(), arr.max(), bins + 1)
    codes = np.clip(np.searchsorted(edges, arr, side="right") - 1, 0, bins - 1)
    result = np.empty(max_lag + 1)
    for lag in range(max_lag + 1):
        a, b = codes[: arr.size - lag], codes[lag:]
        joint = np.bincount(a * bins + b, minlength=bins * bins).reshape(bins, bins) / a.size
        pa, pb = joint.sum(axis=1), joint.sum(axis=0)
        nz = joint > 0
        result[lag] = float(np.sum(joint[nz] * np.log(joint[nz] / np.outer(pa, pb)[nz])))
    return result


def first_minimum(values: np.ndarray, window: int = 2) -> int:
    """Index of the first local minimum (the delay of Fraser & Swinney); the global minimum if none.

    A minimum must hold over ``window`` lags on either side, so that the
    histogram estimate's small wiggles are not taken for the minimum.

    Parameters
    ----------
    values : numpy.ndarray
        A curve over lags 0, 1, ... (e.g. :func:`mutual_information`).
    window : int, optional
        Lags on either side over which the minimum must hold.

    Returns
    -------
    int
        The lag of the first such minimum (at least 1).
    """
    v = np.asarray(values, dtype=float)
    for i in range(1, len(v) - 1):
        lo, hi = max(0, i - window), min(len(v), i + window + 1)
        if v[i] < v[i - 1] and v[i] <= v[lo:hi].min():
            return i
    return int(np.argmin(v[1:]) + 1)


# -------------------------------------------------------------------- embedding


def delay_embedding(x: object, dim: int, delay: int) -> np.ndarray:
    """Rows ``(x[i], x[i + delay], ..., x[i + (dim - 1) delay])``.

    Parameters
    ----------
    x : array_like
        A one-dimensional finite series.
    dim : int
        Embedding dimension.
    delay : int
        Delay in samples.

    Returns
    -------
    numpy.ndarray
        The delay vectors, shape ``(len(x) - (dim - 1) delay, dim)``.
    """
    arr = _series(x)
    dim = _positive_int(dim, "dim")
    delay = _positive_int(delay, "delay")
    n = arr.size - (dim - 1) * delay
    if n < 10:
        raise ValueError(f"a series of {arr.size} samples is too short for dim={dim}, delay={delay}")
    return np.lib.stride_tricks.sliding_window_view(arr, (dim - 1) * delay + 1)[:, ::delay].copy()


def false_nearest_neighbours(
    x: object,
    delay: int,
    max_dim: int = 10,
    *,
    rtol: float = 15.0,
    atol: float = 2.0,
    n_reference: int = 5000,
    seed: int = 0,
) -> np.ndarray:
    """Fraction of false nearest neighbours for ``dim = 1 .. max_dim`` (Kennel et al. 1992).

    Parameters
    ----------
    x : array_like
        A one-dimensional finite series.
    delay : int
        Delay in samples.
    max_dim : int, optional
        The largest dimension tested.
    rtol : float, optional
        A neighbour is false when the added coordinate grows the distance by more than
        ``rtol`` times (Kennel's first criterion).
    atol : float, optional
        ... or when the distance exceeds ``atol`` standard deviations of the series (the second).
    n_reference : int, optional
        Reference points drawn at random.
    seed : int, optional
        Seed of that draw.

    Returns
    -------
    numpy.ndarray
        The fraction for each dimension 1 .. ``max_dim``.
    """
    arr = _series(x)
    delay = _positive_int(delay, "delay")
    max_dim = _positive_int(max_dim, "max_dim")
    size = arr.std()
    rng = np.random.default_rng(seed)
    fractions = np.empty(max_dim)
    for m in range(1, max_dim + 1):
        emb = delay_embedding(arr, m + 1, delay)
        low, extra = emb[:, :m], emb[:, m]
        tree = cKDTree(low)
        ref = rng.choice(len(low), size=min(n_reference, len(low)), replace=False)
        dist, idx = tree.query(low[ref], k=2, p=np.inf)
        d, j = dist[:, 1], idx[:, 1]
        ok = d > 0
        grow = np.abs(extra[ref] - extra[j])
        false = (grow[ok] / d[ok] > rtol) | (np.maximum(d[ok], grow[ok]) / size > atol)
        fractions[m - 1] = float(false.mean()) if ok.any() else 0.0
    return fractions


def embedding_dimension(fractions: np.ndarray, threshold: float = 0.01) -> int:
    """The first dimension whose false-neighbour fraction is below ``threshold`` (else the last).

    Parameters
    ----------
    fractions : numpy.ndarray
        :func:`false_nearest_neighbours`' result.
    threshold : float, optional
        The fraction that counts as none.

    Returns
    -------
    int
        The embedding dimension.
    """
    below = np.nonzero(np.asarray(fractions) < threshold)[0]
    return int(below[0] + 1) if below.size else len(fractions)


# ------------------------------------------------------------ correlation dimension


@dataclass
class CorrelationDimension:
    """The result of :func:`correlation_dimension`.

    Attributes
    ----------
    d2 : float
        The correlation dimension.
    error : float
        Its uncertainty (fit error or half the local slopes' spread, the larger).
    fit_range : tuple of float
        The radii of the scaling region.
    radii, correlation_sum, local_slopes : numpy.ndarray
        ``r``, ``C(r)`` and ``d log C / d log r``.
    dim, delay, theiler : int
        The embedding and the Theiler window (samples).
    n_points, n_reference : int
        Delay vectors and reference points.
    reference_points : numpy.ndarray
        The reference points behind each radius's ``C(r)``: ``n_reference``, or fewer at the
        saturated radii (see :func:`correlation_dimension`'s ``saturated_reference``).
    """

    d2: float
    error: float
    fit_range: tuple[float, float]
    radii: np.ndarray
    correlation_sum: np.ndarray
    local_slopes: np.ndarray
    dim: int
    delay: int
    theiler: int
    n_points: int
    n_reference: int
    reference_points: np.ndarray


def correlation_sum(
    points: np.ndarray, radii: np.ndarray, *, theiler: int, n_reference: int | None = None, seed: int | None = 0
) -> np.ndarray:
    """Grassberger-Procaccia ``C(r)``: fraction of pairs (``|i - j| > theiler``) closer than r (max norm).

    Parameters
    ----------
    points : numpy.ndarray
        Delay vectors, shape ``(n, dim)``.
    radii : numpy.ndarray
        The radii, ascending.
    theiler : int
        Pairs closer than this in time are left out.
    n_reference : int or None, optional
        Reference points drawn at random (None: all), counted against all points.
    seed : int, optional
        Seed of that draw.

    Returns
    -------
    numpy.ndarray
        ``C(r)`` for each radius.
    """
    n = len(points)
    rng = np.random.default_rng(seed)
    ref = (
        np.arange(n) if n_reference is None or n_reference >= n else np.sort(rng.choice(n, n_reference, replace=False))
    )
    tree = cKDTree(points)
    ref_tree = cKDTree(points[ref])
    total = ref_tree.count_neighbors(tree, radii, p=np.inf).astype(float)
    # Remove the pairs inside the Theiler window (the point itself included), counted directly.
    window = np.zeros(len(radii))
    valid = np.full(len(ref), float(n))
    for k in range(-theiler, theiler + 1):
        j = ref + k
        inside = (j >= 0) & (j < n)
        valid -= inside
        d = np.max(np.abs(points[ref[inside]] - points[j[inside]]), axis=1)
        window += np.searchsorted(np.sort(d), radii, side="right")
    return (total - window) / valid.sum()


def _scaling_region(
    radii: np.ndarray,
    c: np.ndarray,
    slopes: np.ndarray,
    usable: np.ndarray,
    fit_range: tuple[float, float] | None,
    window: int,
) -> np.ndarray:
    """Indices of the radii to fit: those in ``fit_range``, else the ``window`` usable ones of least slope spread."""
    if fit_range is not None:
        lo, hi = (_positive(v, "fit_range") for v in fit_range)
        sel = (radii >= lo) & (radii <= hi) & (c > 0)
        if sel.sum() < 3:
            raise ValueError(f"fit_range={fit_range} holds fewer than 3 radii with C(r) > 0")
        return np.nonzero(sel)[0]
    best, idx = np.inf, None
    for start in range(len(radii) - window + 1):
        run = np.arange(start, start + window)
        if usable[run].all():
            spread = float(np.ptp(slopes[run]))
            if spread < best:
                best, idx = spread, run
    if idx is None:
        raise TooLittleData(
            f"no scaling region: no {window} consecutive radii with enough pairs of points below saturation",
            "pass fit_range",
        )
    return idx


def correlation_dimension(
    x: object,
    dim: int,
    delay: int,
    *,
    theiler: int | None = None,
    n_radii: int = 40,
    n_reference: int | None = 10000,
    fit_range: tuple[float, float] | None = None,
    min_pairs: int = 2000,
    c_max: float = 0.1,
    window: int = 8,
    saturated_reference: int | None = 500,
    seed: int | None = 0,
) -> CorrelationDimension:
    """D2 from the slope of log C(r) against log r in the scaling region.

    The scaling region, unless ``fit_range`` gives it, is the run of ``window``
    consecutive radii (a factor of ~2.5 in r for the default 40 radii) whose
    local slopes vary least, among radii where C(r) is statistically sound
    (at least ``min_pairs`` pairs) and below ``c_max`` (short of the saturation
    at the size of the attractor). ``error`` is the larger of the fit's
    standard error and half the spread of local slopes in the region.
    ``theiler`` defaults to the delay times the dimension.

    Unless ``fit_range`` is given, the saturated radii (``C(r) > 1.25 c_max`` in a first count
    with ``saturated_reference`` points, most of the cost) keep that count's ``C(r)``, never
    fitted; the rest are counted in full, so D2 and every fitted slope are the full count's.

    Parameters
    ----------
    x : array_like
        A one-dimensional finite series (at least 100 samples).
    dim : int
        Embedding dimension.
    delay : int
        Delay in samples.
    theiler : int, optional
        Theiler window in samples.
    n_radii : int, optional
        Log-spaced radii from 1e-4 of the attractor's extent to all of it.
    n_reference : int or None, optional
        Reference points (None: all; the cost grows with it).
    fit_range : tuple of float, optional
        The scaling region's radii, instead of the automatic choice.
    min_pairs : int, optional
        Fewest pairs for a radius to be usable.
    c_max : float, optional
        Largest usable C(r).
    window : int, optional
        Radii in the scaling region.
    saturated_reference : int or None, optional
        Reference points of the first count, which picks the saturated radii and gives their
        ``C(r)`` (None, or at least ``n_reference``: every radius counted with ``n_reference``).
    seed : int or None, optional
        Seed of the reference draws (the first count's is ``seed + 1``; None: fresh entropy).

    Returns
    -------
    CorrelationDimension
        D2, its error, the scaling region and the curves.
    """
    arr = _series(x, min_length=100)
    dim = _positive_int(dim, "dim")
    delay = _positive_int(delay, "delay")
    theiler = dim * delay if theiler is None else _positive_int(theiler, "theiler", 0)
    n_radii = _positive_int(n_radii, "n_radii", window + 2)
    points = delay_embedding(arr, dim, delay)
    n = len(points)
    size = float(np.max(np.ptp(points, axis=0)))
    # from well below the typical nearest-neighbour distance to the attractor's extent
    radii = np.geomspace(size * 1e-4, size, n_radii)
    n_ref = n if n_reference is None else min(n, _positive_int(n_reference, "n_reference"))
    few = None if fit_range is not None else saturated_reference  # a given fit_range may reach saturation
    c, refs = _two_draw_correlation_sum(points, radii, theiler, n_ref, few, 1.25 * c_max, seed)
    full = refs == n_ref
    exact_slope = full & np.r_[True, full[:-1]] & np.r_[full[1:], True]  # the slope's neighbours fully counted
    usable = (c * refs * n >= min_pairs) & (c <= c_max) & (c > 0) & exact_slope
    d2, error, region, slopes = _fit_scaling_region(radii, c, usable, fit_range, window)
    return CorrelationDimension(d2, error, region, radii, c, slopes, dim, delay, theiler, n, n_ref, refs)


def _two_draw_correlation_sum(
    points: np.ndarray,
    radii: np.ndarray,
    theiler: int,
    n_ref: int,
    n_few: int | None,
    saturated: float,
    seed: int | None,
) -> tuple[np.ndarray, np.ndarray]:
    """``C(r)`` with ``n_ref`` reference points, except where ``n_few`` of them give ``C(r) > saturated``
    beyond the first such radius (C(r) grows with r: those radii are the last ones).

    Unless ``fit_range`` is given, :func:`correlation_dimension` asks for this with
    ``saturated = 1.25 c_max``: the radii beyond keep the first count's ``C(r)``, there only to
    draw the curve. The usable radii, their local slopes (which take their neighbours' ``C(r)``;
    a usable radius needs both counted in full) and so D2 are those of the full count unless the
    first count errs by more than 25 % at ``1.25 c_max``. Its relative error is the spread of the
    per-reference-point fractions over ``sqrt(n_few)``: at most 3 % with 500 points on the
    Henon map and on the half-car's series.

    Returns ``C(r)`` and the number of reference points behind each radius.
    """
    refs = np.full(len(radii), n_ref)
    if n_few is None or _positive_int(n_few, "saturated_reference") >= n_ref:
        return correlation_sum(points, radii, theiler=theiler, n_reference=n_ref, seed=seed), refs
    c = correlation_sum(points, radii, theiler=theiler, n_reference=n_few, seed=None if seed is None else seed + 1)
    dense = c <= saturated
    dense[1:] |= dense[:-1]  # and the first saturated radius: the last dense one's slope takes it
    refs[~dense] = n_few
    if dense.any():
        c[dense] = correlation_sum(points, radii[dense], theiler=theiler, n_reference=n_ref, seed=seed)
    return c, refs


def _fit_scaling_region(
    radii: np.ndarray, c: np.ndarray, usable: np.ndarray, fit_range: tuple[float, float] | None, window: int
) -> tuple[float, float, tuple[float, float], np.ndarray]:
    """The slope of log C(r) over the scaling region, its error, the region's radii, and the local slopes."""
    logs_r = np.log(radii)
    with np.errstate(divide="ignore", invalid="ignore"):
        logs_c = np.log(c)
        slopes = np.gradient(logs_c, logs_r)
    idx = _scaling_region(radii, c, slopes, usable, fit_range, window)
    coef, cov = np.polyfit(logs_r[idx], logs_c[idx], 1, cov=True)
    fit_error = float(math.sqrt(cov[0, 0]))
    spread = float(np.ptp(slopes[idx])) / 2
    # beside a radius without pairs (C = 0) the slope is infinite: no slope, as at C = 0 itself
    shown = np.where(np.isfinite(slopes), slopes, np.nan)
    return float(coef[0]), max(fit_error, spread), (float(radii[idx[0]]), float(radii[idx[-1]])), shown


# ----------------------------------------------------------------- Wolf et al.


@dataclass
class WolfEstimate:
    """The result of :func:`wolf_lyapunov`.

    Attributes
    ----------
    bits_per_second : float
        The largest exponent [bits/s].
    replacements : int
        Neighbour replacements made.
    evolutions : int
        Evolution intervals.
    history : numpy.ndarray
        The running estimate [bits/s] after each evolution.
    parameters : dict
        The settings used (evolve, separations, Theiler window, ...).
    """

    bits_per_second: float
    replacements: int
    evolutions: int
    history: np.ndarray  # running estimate (bits/s) after each evolution
    parameters: dict[str, float] = field(default_factory=dict)

    @property
    def nats_per_second(self) -> float:
        """The estimate in nats/s (1/s)."""
        return self.bits_per_second * LN2


class _WolfNeighbours:
    """Wolf et al.'s replacement neighbours of an embedded point, by distance and by angle."""

    def __init__(self, points: np.ndarray, *, theiler: int, last: int, floor: float, max_angle: float):
        self.points, self.tree = points, cKDTree(points)
        self.theiler, self.last, self.floor, self.max_angle = theiler, last, floor, max_angle

    def find(self, i: int, direction: np.ndarray | None, radius: float) -> int | None:
        """Within ``radius`` (doubled up to 3 times) and beyond the floor: the neighbour of point ``i``.

        Without ``direction`` the closest; with it, the closest whose separation is within
        ``max_angle`` of ``direction``, else the one of the smallest angle. None if none is found.
        """
        for attempt in range(4):
            found = self.tree.query_ball_point(self.points[i], radius * 2**attempt, p=np.inf)
            candidates = np.asarray(found, dtype=int)
            candidates = candidates[(np.abs(candidates - i) > self.theiler) & (candidates < self.last)]
            sep = self.points[candidates] - self.points[i]
            dist = np.max(np.abs(sep), axis=1) if candidates.size else np.zeros(0)
            keep = dist > self.floor
            if not keep.any():
                continue
            candidates, sep, dist = candidates[keep], sep[keep], dist[keep]
            if direction is None:
                return int(candidates[np.argmin(dist)])
            cosines = sep @ direction / (np.linalg.norm(sep, axis=1) * np.linalg.norm(direction))
            angles = np.arccos(np.clip(cosines, -1.0, 1.0))
            good = np.nonzero(angles <= self.max_angle)[0]
            # among acceptable angles, the closest; otherwise the smallest angle
            pick = good[np.argmin(dist[good])] if good.size else int(np.argmin(angles))
            return int(candidates[pick])
        return None


def _wolf_evolutions(
    points: np.ndarray, finder: _WolfNeighbours, evolve: int, dt: float, scalmx: float, scalmn: float
) -> tuple[float, int, int, list[float]]:
    """Follow the fiducial trajectory: (sum of log2 growths, evolutions, replacements, running estimate)."""
    n = len(points)
    i, j = 0, finder.find(0, None, scalmx)
    if j is None:
        raise TooLittleData("no neighbour found for the first point: the series is too short or too noisy")
    total, evolutions, replacements = 0.0, 0, 0
    history: list[float] = []
    while i + evolve < n and j + evolve < n:
        d_initial = float(np.max(np.abs(points[j] - points[i])))
        i2, j2 = i + evolve, j + evolve
        separation = points[j2] - points[i2]
        d_final = float(np.max(np.abs(separation)))
        if d_initial > 0 and d_final > 0:
            total += math.log2(d_final / d_initial)
            evolutions += 1
            history.append(total / (evolutions * evolve * dt))
        i = i2
        if d_final > scalmx or d_final <= scalmn:
            new = finder.find(i, separation, scalmx)
            if new is not None and new != j2:
                j = new
                replacements += 1
                continue
        j = j2
    return total, evolutions, replacements, history


def wolf_lyapunov(
    x: object,
    dt: float,
    dim: int,
    delay: int,
    *,
    evolve: int | None = None,
    max_separation: float | None = None,
    min_separation: float | None = None,
    max_angle: float = 0.3,
    theiler: int | None = None,
) -> WolfEstimate:
    """Largest Lyapunov exponent (bits/s) by Wolf et al.'s fixed-evolution-time algorithm.

    A fiducial trajectory and one neighbour are followed for ``evolve`` samples;
    the log2 growth of their separation is accumulated. A new neighbour
    replaces the old one when the separation exceeds ``max_separation``
    (default 10 % of the attractor's extent): the point within that distance
    (and beyond ``min_separation``, default 0.1 % of it, the noise floor)
    whose separation vector makes the smallest angle with the old one
    (preferably below ``max_angle`` radians). Temporal neighbours within
    ``theiler`` samples (default ``dim * delay``) are never used.

    Parameters
    ----------
    x : array_like
        A one-dimensional finite series (at least 100 samples).
    dt : float
        Sampling interval [s].
    dim : int
        Embedding dimension.
    delay : int
        Delay in samples.
    evolve : int, optional
        Evolution time in samples (default: the delay).
    max_separation : float, optional
        Replace the neighbour beyond this distance.
    min_separation : float, optional
        Never take a neighbour closer than this.
    max_angle : float, optional
        Preferred largest angle [rad] between old and new separation.
    theiler : int, optional
        Theiler window in samples.

    Returns
    -------
    WolfEstimate
        The exponent in bits/s and its running history.
    """
    arr = _series(x, min_length=100)
    dt = _positive(dt, "dt")
    dim = _positive_int(dim, "dim")
    delay = _positive_int(delay, "delay")
    evolve = delay if evolve is None else _positive_int(evolve, "evolve")
    theiler = dim * delay if theiler is None else _positive_int(theiler, "theiler", 0)
    points = delay_embedding(arr, dim, delay)
    n = len(points)
    size = float(np.max(np.ptp(points, axis=0)))
    scalmx = 0.1 * size if max_separation is None else _positive(max_separation, "max_separation")
    scalmn = 1e-3 * size if min_separation is None else _positive(min_separation, "min_separation")
    finder = _WolfNeighbours(points, theiler=theiler, last=n - evolve, floor=scalmn, max_angle=max_angle)
    total, evolutions, replacements, history = _wolf_evolutions(points, finder, evolve, dt, scalmx, scalmn)
    if evolutions == 0:
        raise TooLittleData("the series is too short for one evolution step")
    return WolfEstimate(
        total / (evolutions * evolve * dt),
        replacements,
        evolutions,
        np.asarray(history),
        {
            "dt": dt,
            "dim": dim,
            "delay": delay,
            "evolve": evolve,
            "max_separation": scalmx,
            "min_separation": scalmn,
            "max_angle": max_angle,
            "theiler": theiler,
        },
    )


# ------------------------------------------------------------------ Rosenstein


@dataclass
class RosensteinEstimate:
    """The result of :func:`rosenstein_lyapunov`.

    Attributes
    ----------
    nats_per_second : float
        The largest exponent [1/s].
    error : float
        The standard error of the fitted slope [1/s].
    times : numpy.ndarray
        ``k dt`` [s].
    mean_log_divergence : numpy.ndarray
        The mean of ``ln d(k)`` over the reference points.
    fit_range : tuple of float
        The linear region's times [s].
    """

    nats_per_second: float
    error: float
    times: np.ndarray
    mean_log_divergence: np.ndarray
    fit_range: tuple[float, float]

    @property
    def bits_per_second(self) -> float:
        """The estimate in bits/s."""
        return self.nats_per_second / LN2


def _mean_log_divergence(
    points: np.ndarray, n: int, horizon: int, theiler: int, n_reference: int, seed: int
) -> np.ndarray:
    """Mean ``ln d(k)``, k = 0 ... horizon, over random reference points and their nearest neighbours."""
    tree = cKDTree(points[:n])
    rng = np.random.default_rng(seed)
    ref = np.sort(rng.choice(n, size=min(n_reference, n), replace=False))
    k = min(2 * theiler + 8, n - 1)
    dist, idx = tree.query(points[ref], k=k, p=np.inf)
    valid = (np.abs(idx - ref[:, None]) > theiler) & (dist > 0)
    has = valid.any(axis=1)
    first = np.argmax(valid, axis=1)
    ref, nb = ref[has], idx[has, first[has]]
    steps = np.arange(horizon + 1)
    total = np.zeros(horizon + 1)
    for start in range(0, len(ref), 256):  # chunks keep memory bounded for long horizons
        r, j = ref[start : start + 256], nb[start : start + 256]
        d = np.max(np.abs(points[r[:, None] + steps] - points[j[:, None] + steps]), axis=2)
        total += np.log(np.maximum(d, 1e-300)).sum(axis=0)
    return total / len(ref)


def _linear_region(times: np.ndarray, curve: np.ndarray, fit_range: tuple[float, float] | None) -> np.ndarray:
    """The mask of the times to fit: within ``fit_range``, else the automatic window."""
    if fit_range is not None:
        return (times >= fit_range[0]) & (times <= fit_range[1])
    # The window (a quarter of the horizon) whose local slope varies least, before the
    # curve reaches 90 % of its rise: past the initial alignment, short of saturation.
    slopes = np.gradient(curve, times)
    rise = curve.max() - curve[0]
    before = curve <= curve[0] + 0.9 * rise
    width = max(5, len(curve) // 4)
    best, sel = np.inf, np.zeros(len(curve), dtype=bool)
    for start in range(1, len(curve) - width + 1):
        run = slice(start, start + width)
        if before[run].all():
            spread = float(np.ptp(slopes[run]))
            if spread < best:
                best = spread
                sel = np.zeros(len(curve), dtype=bool)
                sel[run] = True
    return sel


def rosenstein_lyapunov(
    x: object,
    dt: float,
    dim: int,
    delay: int,
    *,
    horizon: int | None = None,
    theiler: int | None = None,
    n_reference: int = 5000,
    fit_range: tuple[float, float] | None = None,
    seed: int = 0,
) -> RosensteinEstimate:
    """Largest exponent from the mean log divergence of nearest neighbours (Rosenstein et al. 1993).

    Each reference point's nearest neighbour (beyond the Theiler window) is
    followed for ``horizon`` samples; the slope of the mean of ``ln d(k)``
    against ``k dt`` over its linear part is the exponent. The linear part,
    unless ``fit_range`` (seconds) gives it, is the quarter of the horizon where
    the local slope varies least, before 90 % of the total rise (past the
    initial alignment of the separation, short of saturation).

    Parameters
    ----------
    x : array_like
        A one-dimensional finite series (at least 100 samples).
    dt : float
        Sampling interval [s].
    dim : int
        Embedding dimension.
    delay : int
        Delay in samples.
    horizon : int, optional
        Samples each pair is followed (default 20 delays).
    theiler : int, optional
        Theiler window in samples (default ``2 dim delay``).
    n_reference : int, optional
        Reference points drawn at random.
    fit_range : tuple of float, optional
        The linear region [s], instead of the automatic choice.
    seed : int, optional
        Seed of the draw.

    Returns
    -------
    RosensteinEstimate
        The exponent in nats/s with its fit.
    """
    arr = _series(x, min_length=100)
    dt = _positive(dt, "dt")
    dim = _positive_int(dim, "dim")
    delay = _positive_int(delay, "delay")
    theiler = 2 * dim * delay if theiler is None else _positive_int(theiler, "theiler", 0)
    horizon = 20 * delay if horizon is None else _positive_int(horizon, "horizon")
    points = delay_embedding(arr, dim, delay)
    n = len(points) - horizon
    if n < 50:
        raise TooLittleData(
            f"a series of {arr.size} samples is too short to follow 50 pairs of neighbours over {horizon} samples: "
            f"it needs {arr.size - n + 50}",
            "pass a shorter horizon",
        )
    curve = _mean_log_divergence(points, n, horizon, theiler, n_reference, seed)
    times = np.arange(horizon + 1) * dt
    sel = _linear_region(times, curve, fit_range)
    if sel.sum() < 3:
        raise TooLittleData("no linear region in the mean log divergence", "pass fit_range")
    coef, cov = np.polyfit(times[sel], curve[sel], 1, cov=True)
    return RosensteinEstimate(
        float(coef[0]), float(math.sqrt(cov[0, 0])), times, curve, (float(times[sel][0]), float(times[sel][-1]))
    )
