"""Measurements on the scorecard's runs (NumPy; every one a plain function of arrays)."""

from __future__ import annotations

import math

import numpy as np


def day_cycle(t, light) -> np.ndarray:
    """tau(t) = tau0 [1 - sin(2 pi t / tau_day - phi)]^b of ``light`` (a LightConfig); 0 in
    permanent night."""
    if not light.enabled:
        return np.zeros_like(np.asarray(t, float))
    theta = 2 * np.pi * (np.asarray(t, float) / light.tau_day % 1.0) - light.phase
    return light.tau0 * np.maximum(1.0 - np.sin(theta), 0.0) ** light.b


def smooth(values: np.ndarray, width: float) -> np.ndarray:
    """``values`` (last axis) convolved with a Gaussian of sd ``width`` samples, reflected at the ends."""
    if width <= 0:
        return np.asarray(values, float)
    half = int(math.ceil(4 * width))
    x = np.arange(-half, half + 1)
    kernel = np.exp(-0.5 * (x / width) ** 2)
    kernel /= kernel.sum()
    v = np.asarray(values, float)
    padded = np.concatenate([v[..., half:0:-1], v, v[..., -2:-half - 2:-1]], axis=-1) if v.shape[-1] > half + 1 \
        else np.pad(v, [(0, 0)] * (v.ndim - 1) + [(half, half)], mode="edge")
    return np.apply_along_axis(lambda row: np.convolve(row, kernel, mode="valid"), -1, padded)


def local_maxima(y: np.ndarray) -> np.ndarray:
    """Indices of the strict local maxima of y, the ends included (an end above its neighbour)."""
    y = np.asarray(y, float)
    left = np.r_[-np.inf, y[:-1]]
    right = np.r_[y[1:], -np.inf]
    return np.flatnonzero((y > left) & (y >= right) & (y > 0))


def two_modes(samples: np.ndarray, bins: int = 40, low: float = 0.0, high: float | None = None) -> dict:
    """Whether the distribution of ``samples`` has two separated modes: a histogram over
    [low, high] smoothed over 1.5 bins, its two highest local maxima, the lower of them at least a
    fifth of the higher, and a dip between them at most 70 % of the lower."""
    x = np.asarray(samples, float)
    x = x[np.isfinite(x)]
    high = float(np.quantile(x, 0.995)) if high is None else high
    hist, edges = np.histogram(x, bins=bins, range=(low, high), density=True)
    y = smooth(hist, 1.5)
    peaks = local_maxima(y)
    out = {"modes": [float(0.5 * (edges[i] + edges[i + 1])) for i in peaks], "bimodal": False, "dip_ratio": math.nan}
    if len(peaks) < 2:
        return out
    top = peaks[np.argsort(y[peaks])[-2:]]
    a, b = sorted(top)
    lower = min(y[a], y[b])
    dip = y[a:b + 1].min()
    out.update(dip_ratio=float(dip / lower), second_to_first=float(lower / max(y[a], y[b])),
               bimodal=bool(lower >= 0.2 * max(y[a], y[b]) and dip <= 0.7 * lower),
               mode_values=[float(0.5 * (edges[i] + edges[i + 1])) for i in (a, b)])
    return out


def ks_uniform(samples: np.ndarray) -> float:
    """Kolmogorov-Smirnov distance of ``samples`` from the uniform law on [0, 1]."""
    x = np.sort(np.clip(np.asarray(samples, float), 0.0, 1.0))
    n = len(x)
    if n == 0:
        return math.nan
    ecdf_hi = np.arange(1, n + 1) / n
    ecdf_lo = np.arange(0, n) / n
    return float(max(np.max(ecdf_hi - x), np.max(x - ecdf_lo)))


def vertical_speed(orientation: np.ndarray, w: np.ndarray, u0: float) -> np.ndarray:
    """|v_z| / u0 of tracked swimmers, v_z = u0 up.p + w the vertical component of their swimming
    (up = -z), from (time, track, 3) orientations and (time, track) strategy velocities."""
    v = u0 * (-orientation[..., 2]) + w
    return np.abs(v) / u0


def mean_depth(c_h: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The swarm's mean depth in each frame (of the swimmers in the column)."""
    weight = np.nansum(c_h, axis=-1)
    return np.nansum(c_h * z, axis=-1) / np.where(weight > 0, weight, np.nan)


def population_mean_depth(c_h: np.ndarray, z: np.ndarray, n_active: np.ndarray, n: int, lz: float) -> np.ndarray:
    """Mean depth with the swimmers that left through the bottom counted at z = Lz."""
    inside = mean_depth(c_h, z)
    return (inside * n_active + lz * (n - n_active)) / n


def mean_vertical_velocity(t: np.ndarray, c_h: np.ndarray, z: np.ndarray, n_active: np.ndarray, n: int,
                           lz: float, frames: np.ndarray) -> float:
    """Mean upward velocity of the swimmers in the column over the intervals between consecutive
    ``frames`` (a boolean mask over t): the velocity they have (swimming, strategy, excluded volume
    and the surface together), not one term of it. Between two frames the mean depth of the whole
    swarm, with the swimmers that left counted at z = Lz, changes by the displacements of those in
    the column only (one that leaves ends its path at Lz), so its change, over the share of them in
    the column, is their mean velocity."""
    k = np.flatnonzero(frames[:-1] & frames[1:])
    if not len(k):
        return math.nan
    depth = population_mean_depth(c_h, z, n_active, n, lz)
    inside = np.asarray(n_active, float)[k] / n
    v = -(depth[k + 1] - depth[k]) / (t[k + 1] - t[k]) / np.where(inside > 0, inside, np.nan)
    return float(np.nanmean(v)) if np.isfinite(v).any() else math.nan


def periodicity(t: np.ndarray, x: np.ndarray, tau_day: float, first_day: float = 1.0,
                bins_per_day: int = 24) -> dict:
    """How much of x(t) is one daily cycle: x is binned by time of day over the days from
    ``first_day`` on; the share of its variance the daily mean profile explains (R^2), the profile's
    range, and the time of day of its maximum."""
    sel = (t / tau_day >= first_day) & np.isfinite(x)
    if sel.sum() < 2 * bins_per_day:
        return {"r2": math.nan, "range": math.nan, "peak_time_of_day": math.nan}
    phase = (t[sel] / tau_day) % 1.0
    b = np.minimum((phase * bins_per_day).astype(int), bins_per_day - 1)
    profile = np.array([np.mean(x[sel][b == k]) if np.any(b == k) else np.nan for k in range(bins_per_day)])
    fitted = profile[b]
    total = np.var(x[sel])
    r2 = 1.0 - np.var(x[sel] - fitted) / total if total > 0 else math.nan
    k = int(np.nanargmax(profile))
    return {"r2": float(r2), "range": float(np.nanmax(profile) - np.nanmin(profile)),
            "peak_time_of_day": float((k + 0.5) / bins_per_day), "profile": profile.tolist()}


def circular_distance(a: float, b: float) -> float:
    """|a - b| on the circle of times of day [0, 1)."""
    d = abs(a - b) % 1.0
    return min(d, 1.0 - d)


def midday(light) -> float:
    """The time of day (fraction) of the brightest moment: 2 pi t / tau_day - phi = -pi / 2."""
    return float(((light.phase - np.pi / 2) / (2 * np.pi)) % 1.0)


def quantile_depth(n_z: np.ndarray, z: np.ndarray, q: float) -> float:
    """The depth below which a fraction q of n(z) lies."""
    cdf = np.cumsum(n_z) / np.sum(n_z)
    return float(np.interp(q, cdf, z))
