"""Measures of the paper's four presets (Figs. 3-4, S2, S4)."""

from __future__ import annotations

import math

import numpy as np

from . import measures as M
from .runs import ReplicaResult
from .verdicts import FAILS, NIGHT_TAU, Outcome, _fmt, _preset, verdict


def _profile(r: ReplicaResult):
    n = r.n_z()
    dz = r.z[1] - r.z[0]
    width = max(2.0, 0.01 * r.config.domain.lz / dz)  # the smoothing of Fig. 4's red curve
    return n, M.smooth(n, width)


def _in_regime(ctx, name: str) -> Outcome:
    """A preset classified in its own regime (Figs. 3-4: each panel is its regime's example)."""
    r = _preset(ctx, name)
    return Outcome(f"mu/Lz = {r.mu_over_lz:.3f}, alpha = {r.alpha:.2f} ({r.regime})", verdict(r.regime == name),
                   r.mu_over_lz)


def sa_regime(ctx):
    return _in_regime(ctx, "surface_accumulation")


def deep_regime(ctx):
    return _in_regime(ctx, "deep_dvm")


def sinking_regime(ctx):
    return _in_regime(ctx, "sinking")


def sa_two_peaks(ctx):
    """Fig. 4a's two peaks: the dominant one near H and a secondary one at the surface (one claim:
    the shape of one n(z))."""
    r = _preset(ctx, "surface_accumulation")
    _, s = _profile(r)
    h = r.config.strategy.h
    top = int(np.argmax(s))
    at_niche = abs(float(r.z[top]) - h) <= 0.5 * h
    surface = [k for k in M.local_maxima(s) if r.z[k] < 0.25 * h and k != top]
    return Outcome(f"highest peak at z = {float(r.z[top]) / h:.2f} H, " +
                   ("a secondary peak at the surface" if surface else "no secondary peak at the surface"),
                   verdict(at_niche and bool(surface), at_niche or bool(surface)), float(r.z[top]) / h)


def sa_async_excursions(ctx):
    """The Discussion's "short, asynchronous excursions during the daytime": by day (tau >= 1 %) the
    tracked swimmers of the SA preset each range over at most H a day (short), and their depths
    correlate weakly with each other (mean pairwise correlation <= 0.5: asynchronous)."""
    r = _preset(ctx, "surface_accumulation")
    h = r.config.strategy.h
    day = M.day_cycle(r.time, r.config.light) >= NIGHT_TAU
    z = r.track_position[:, :, 2]
    ranges = []
    for d in range(int(r.days.max() + 1e-9)):
        sel = day & (r.days >= d) & (r.days < d + 1)
        if sel.sum() > 2:
            zs = z[sel]
            ranges += [float(np.nanmax(zs[:, k]) - np.nanmin(zs[:, k])) for k in range(zs.shape[1])
                       if np.isfinite(zs[:, k]).sum() > 2]
    zs = z[day]
    keep = [k for k in range(zs.shape[1]) if np.isfinite(zs[:, k]).all() and np.std(zs[:, k]) > 0]
    if len(keep) < 2 or not ranges:
        return Outcome("too few tracked swimmers in the column by day", FAILS)
    corr = np.corrcoef(zs[:, keep].T)
    mean_corr = float(corr[np.triu_indices(len(keep), 1)].mean())
    short = float(np.median(ranges)) <= h
    asynchronous = mean_corr <= 0.5
    return Outcome(f"median daily excursion {np.median(ranges) / h:.2f} H, mean correlation of the tracks by day "
                   f"{mean_corr:.2f}", verdict(short and asynchronous, short or asynchronous), mean_corr,
                   {"median_range": float(np.median(ranges))})


def sa_flat_between(ctx):
    r = _preset(ctx, "surface_accumulation")
    _, s = _profile(r)
    h = r.config.strategy.h
    band = (r.z >= 0.2 * h) & (r.z <= 0.8 * h)
    lo, hi = s[band].min(), s[band].max()
    ratio = hi / lo if lo > 0 else math.inf
    return Outcome(f"max/min of n(z) over [0.2, 0.8] H = {_fmt(ratio)}", verdict(ratio <= 3, ratio <= 10), ratio)


def sa_kurtosis(ctx):
    r = _preset(ctx, "surface_accumulation")
    return Outcome(f"alpha = {r.alpha:.2f}", verdict(0 < r.alpha < 3, 0 < r.alpha < 10), r.alpha)


def shallow_thin_layer(ctx):
    r = _preset(ctx, "shallow_dvm")
    h = r.config.strategy.h
    mu = r.mu_over_lz * r.config.domain.lz
    return Outcome(f"alpha = {r.alpha:.2f}, mu = {mu / h:.2f} H ({r.regime})",
                   verdict(r.regime == "shallow_dvm", r.alpha >= 3 or abs(mu - h) <= 0.5 * h), r.alpha)


def shallow_dives(ctx):
    r = _preset(ctx, "shallow_dvm")
    h = r.config.strategy.h
    z95 = M.quantile_depth(r.n_z(), r.z, 0.95)
    return Outcome(f"95 % of n(z) above {z95 / h:.2f} H", verdict(z95 <= 2 * h, z95 <= 4 * h), z95 / h)


def deep_periodic(ctx):
    r = _preset(ctx, "deep_dvm")
    zbar = M.mean_depth(r.c_h, r.z)
    p = M.periodicity(r.time, zbar, r.config.light.tau_day)
    h = r.config.strategy.h
    return Outcome(f"daily cycle explains {100 * p['r2']:.0f} % of the mean depth's variance, range "
                   f"{p['range'] / h:.2f} H", verdict(p["r2"] >= 0.5 and p["range"] >= h,
                                                      p["r2"] >= 0.3 and p["range"] >= 0.3 * h), p["r2"], p)


def deep_tracks_isolume(ctx):
    r = _preset(ctx, "deep_dvm")
    zbar = M.mean_depth(r.c_h, r.z)
    p = M.periodicity(r.time, zbar, r.config.light.tau_day)
    q = M.periodicity(r.time, r.z_star, r.config.light.tau_day)
    d = M.circular_distance(p["peak_time_of_day"], q["peak_time_of_day"])
    moves = np.ptp(r.z_star) > 1e-3
    return Outcome(f"deepest swarm {d:.2f} day from the deepest target depth" + ("" if moves else
                                                                                 " (z_* stands still)"),
                   verdict(moves and d <= 0.125, d <= 0.25), d)


def deep_peak_tail(ctx):
    r = _preset(ctx, "deep_dvm")
    n, s = _profile(r)
    h = r.config.strategy.h
    mode = float(r.z[np.argmax(s)])
    tail = float(n[r.z > 2 * h].sum() / n.sum())
    return Outcome(f"mode at {mode / h:.2f} H, {100 * tail:.0f} % below 2 H",
                   verdict(abs(mode - h) <= 0.5 * h and tail >= 0.2, abs(mode - h) <= 0.5 * h or tail >= 0.2), tail)


def deep_keeps_swimmers(ctx):
    r = _preset(ctx, "deep_dvm")
    lost = 1.0 - r.n_active[-1] / r.config.swarm.n
    return Outcome(f"{100 * lost:.1f} % lost through the bottom in {r.days[-1]:.0f} days",
                   verdict(lost <= 0.05, lost <= 0.15), lost)


def sinking_descent(ctx):
    r = _preset(ctx, "sinking")
    cfg = r.config
    depth = M.population_mean_depth(r.c_h, r.z, r.n_active, cfg.swarm.n, cfg.domain.lz)
    days = int(r.days.max() + 1e-9)
    daily = [float(np.nanmean(depth[(r.days >= d) & (r.days < d + 1)])) for d in range(days)]
    up = np.diff(daily) > 0
    return Outcome("daily mean depth " + ", ".join(f"{x / cfg.strategy.h:.2f}" for x in daily) + " H",
                   verdict(bool(up.all()) and len(daily) > 1, bool(up.any())), None, {"daily": daily})


def sinking_broad(ctx):
    r = _preset(ctx, "sinking")
    mu = r.mu_over_lz * r.config.domain.lz
    return Outcome(f"alpha = {r.alpha:.2f}, mu = {mu / r.config.strategy.h:.2f} H",
                   verdict(r.alpha <= 0 and mu > r.config.strategy.h, r.alpha <= 1), r.alpha)


def sinking_mu(ctx):
    r = _preset(ctx, "sinking")
    return Outcome(f"mu/Lz = {r.mu_over_lz:.3f}", verdict(r.mu_over_lz > 0.5, r.mu_over_lz > 0.35), r.mu_over_lz)


def initial_gaussian(ctx):
    r = _preset(ctx, "deep_dvm")
    cfg = r.config
    n0 = r.c_h[0]
    w = n0 / n0.sum()
    mean = float((w * r.z).sum())
    sd = float(np.sqrt((w * (r.z - mean) ** 2).sum()))
    kurt = float((w * (r.z - mean) ** 4).sum() / sd ** 4 - 3)
    want_sd = cfg.swarm.layer_width * cfg.strategy.h
    bin_sd = (r.z[1] - r.z[0]) / math.sqrt(12)
    sd_true = math.sqrt(max(sd ** 2 - bin_sd ** 2, 0.0))
    ok = abs(mean - cfg.strategy.h) <= 0.05 * cfg.strategy.h and abs(sd_true - want_sd) <= 0.15 * want_sd
    return Outcome(f"mean {mean / cfg.strategy.h:.3f} H, sd {sd_true / cfg.strategy.h:.3f} H, excess kurtosis "
                   f"{kurt:.2f}", verdict(ok and abs(kurt) < 1.0, ok), kurt)


def counter_orientation(ctx):
    """Sharp reorientations: swimmers that point up while the strategy takes them down, or the
    reverse (Fig. S4), in the Deep DVM preset."""
    r = _preset(ctx, "deep_dvm")
    up = -r.track_orientation[..., 2]
    w = r.track_w
    moving = np.abs(w) > 0.1 * r.config.motility.u0
    against = ((up > 0.2) & (w < 0)) | ((up < -0.2) & (w > 0))
    share = float(np.mean(against[moving])) if moving.any() else math.nan
    return Outcome(f"{100 * share:.0f} % of swimming time oriented against the strategy's direction",
                   verdict(0.05 <= share <= 0.95, share > 0), share)
