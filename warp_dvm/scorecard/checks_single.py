"""Measures of the single swimmer (Fig. 2), the strategy asked directly (Figs. 1c, 5d, S1) and
the light field."""

from __future__ import annotations

import math

import numpy as np

from . import measures as M
from .verdicts import NIGHT_TAU, Outcome, _fmt, _preset, verdict


def _exploration(results) -> float:
    """Median over swimmers of the vertical extent (max z - min z) over their first day."""
    extents = []
    for r in results:
        day = r.days < 1.0 + 1e-9
        z = r.track_position[day, 0, 2]
        z = z[np.isfinite(z)]
        if len(z):
            extents.append(z.max() - z.min())
    return float(np.median(extents))


def _speeds(results) -> np.ndarray:
    return np.concatenate([M.vertical_speed(r.track_orientation[r.days < 1.0 + 1e-9],
                                            r.track_w[r.days < 1.0 + 1e-9], r.config.motility.u0).ravel()
                           for r in results])


def dark_exploration(ctx):
    ell = _exploration(ctx.dark)
    return Outcome(f"{_fmt(ell)} sigma", verdict(10 ** 0.5 <= ell < 10 ** 1.5), ell)


def dark_speed_uniform(ctx):
    v = _speeds(ctx.dark)
    ks = M.ks_uniform(v)
    within = float(np.mean(v <= 1.0))
    return Outcome(f"KS {ks:.3f}, {100 * within:.0f} % in [0, 1]", verdict(ks <= 0.1 and within >= 0.95,
                                                                        ks <= 0.2), ks, {"within_unit": within})


def light_exploration(ctx):
    ell = _exploration(ctx.light)
    return Outcome(f"{_fmt(ell)} sigma", verdict(10 ** 2.5 <= ell < 10 ** 3.5, 10 ** 2 <= ell < 10 ** 2.5), ell)


def light_speed_bimodal(ctx):
    v = _speeds(ctx.light)
    m = M.two_modes(v)
    modes = ", ".join(f"{x:.2f}" for x in m.get("mode_values", m["modes"][:3]))
    return Outcome(f"modes at |w/u0| = {modes}" + (f", dip {m['dip_ratio']:.2f}" if np.isfinite(m["dip_ratio"])
                                                   else ""), verdict(m["bimodal"], len(m["modes"]) >= 2),
                   m["dip_ratio"], m)


# ---------------------------------------------------------------------------- the strategy (Fig. 1c, 5d, S1)
def isolume_dive_rise(ctx):
    f = ctx.probe.day_at_target()
    return Outcome(f"w < 0 in {100 * f['morning_down']:.0f} % of the morning, w > 0 in "
                   f"{100 * f['afternoon_up']:.0f} % of the afternoon",
                   verdict(f["morning_down"] >= 0.8 and f["afternoon_up"] >= 0.8,
                           f["morning_down"] >= 0.5 and f["afternoon_up"] >= 0.5), None, f)


def dive_rise_speeds(ctx):
    """Fig. 1c's speeds: just below z_*(t), the morning dive reaches -w_down and the afternoon ascent
    w_up (the mean Deep DVM phenotype), within 20 % (the tanh response need not saturate fully
    within the day's largest |dI/dt|); partly within a factor 2."""
    f = ctx.probe.day_at_target()
    cfg = ctx.config
    w = np.asarray(f["w_at_target"])
    w_down, w_up = ctx.probe.w_down, cfg.w_up
    dive, rise = -float(w.min()) / w_down, float(w.max()) / w_up
    ok = abs(dive - 1) <= 0.2 and abs(rise - 1) <= 0.2
    near = 0.5 <= dive <= 2 and 0.5 <= rise <= 2
    return Outcome(f"fastest dive {dive:.2f} w_down, fastest ascent {rise:.2f} w_up", verdict(ok, near), dive,
                   {"rise": rise})


def night_w_zero(ctx):
    """Eq. 3's term itself, w, averaged over the tracked swimmers of the Deep DVM preset in the
    column through the night frames: the literal reading of "light-guided vertical migration
    ceases, <w>/u0 ~ 0" (the whole vertical velocity is :func:`night_velocity_zero`)."""
    r = _preset(ctx, "deep_dvm")
    u0 = r.config.motility.u0
    night = M.day_cycle(r.time, r.config.light) < NIGHT_TAU
    inside = np.isfinite(r.track_position[..., 2])
    w = r.track_w[night][inside[night]]
    mean = float(np.mean(w)) / u0 if w.size else math.nan
    return Outcome(f"<w>/u0 = {mean:+.3f} at night (Eq. 3's term)", verdict(abs(mean) <= 0.1, abs(mean) <= 0.3), mean)


def night_velocity_zero(ctx):
    """The paper's <w> read as the Methods' time- and horizontally-averaged "organism's vertical
    velocity w(x, t)": the whole vertical velocity of Eq. 1, swimming u0 p included, measured here
    from the whole swarm's displacement between night frames. Eq. 3's term alone is
    :func:`night_w_zero`; its mean over the tracked swimmers is given beside."""
    r = _preset(ctx, "deep_dvm")
    cfg = r.config
    u0 = cfg.motility.u0
    night = M.day_cycle(r.time, cfg.light) < NIGHT_TAU
    mean = M.mean_vertical_velocity(r.time, r.c_h, r.z, r.n_active, cfg.swarm.n, cfg.domain.lz, night) / u0
    strategy = float(np.nanmean(r.track_w[night])) / u0
    return Outcome(f"<w>/u0 = {mean:+.3f} at night (Eq. 3's term alone {strategy:+.2f})",
                   verdict(abs(mean) <= 0.1, abs(mean) <= 0.3), mean, {"strategy_term": strategy})


def night_at_niche(ctx):
    r = _preset(ctx, "deep_dvm")
    h = r.config.strategy.h
    tau = M.day_cycle(r.time, r.config.light)
    ends = []
    for day in range(1, int(r.days.max() + 1e-9) + 1):
        sel = (r.days > day - 0.5) & (r.days <= day) & (tau < NIGHT_TAU)
        if sel.any():
            k = np.flatnonzero(sel)[-1]  # the last night frame of the day
            ends.append(M.quantile_depth(r.c_h[k], r.z, 0.5))
    ends = np.array(ends)
    ok = np.abs(ends - h) <= 0.5 * h
    return Outcome("median depth at the end of each night: " + ", ".join(f"{e / h:.2f} H" for e in ends),
                   verdict(ok.all() and len(ends) > 0, ok.any()), float(np.mean(ends) / h) if len(ends) else None)


def fig5d_w_decreases(ctx):
    w, vals = ctx.probe.night_velocity_vs_w()
    mono = bool(np.all(np.diff(vals) <= 1e-9))
    return Outcome(f"w/w_up = {vals[0]:+.2f} at W = {w[0]:g}, {vals[-1]:+.2f} at W = {w[-1]:g}"
                   + ("" if mono else ", not monotone"), verdict(mono and vals[0] > 0 and vals[-1] < 0, mono))


def rheobase_20(ctx):
    m = ctx.probe.largest_speed_at_rheobase(20.0)
    return Outcome(f"max |w| / w_up = {m:.2f} over a day at R = 20", verdict(m <= 0.05, m <= 0.2), m)


def sensitivity_sharpens(ctx):
    widths = ctx.probe.transition_widths()
    inc = all(b > a for a, b in zip(widths, widths[1:]))
    return Outcome("transition widths " + ", ".join(f"{x:.2g}" for x in widths) + " for L/2, L, 2L",
                   verdict(inc), None, {"widths": widths})


# ---------------------------------------------------------------------------- the light field
def bottom_light(ctx):
    cfg = ctx.config
    frac = math.exp(-cfg.k_d * cfg.domain.lz)
    return Outcome(f"{100 * frac:.1f} % at z = Lz", verdict(0.03 <= frac <= 0.08, 0.01 <= frac <= 0.15), frac)


def isolume_zone(ctx):
    cfg = ctx.config
    z85 = math.log(1 / 0.85) / cfg.k_d / cfg.domain.lz
    z50 = math.log(2.0) / cfg.k_d / cfg.domain.lz
    ok85, ok50 = 0.07 <= z85 <= 0.13, 0.25 <= z50 <= 0.45
    return Outcome(f"85 % at {z85:.3f} Lz, 50 % at {z50:.3f} Lz (midday)", verdict(ok85 and ok50, ok85 or ok50),
                   z85, {"z50": z50})


def isolume_moves(ctx):
    r = _preset(ctx, "deep_dvm")
    h = r.config.strategy.h
    shares = []
    for day in range(int(r.days.max() + 1e-9)):
        sel = (r.days >= day) & (r.days < day + 1)
        if sel.any():
            shares.append(float(np.mean(r.z_star[sel] > h + 1e-3)))
    shares = np.array(shares)
    ok = (shares >= 0.05) & (shares <= 0.95)
    return Outcome("z_* below H in " + ", ".join(f"{100 * s:.0f} %" for s in shares) + " of each day",
                   verdict(ok.all() and len(shares) > 0, ok.any()), float(shares.mean()) if len(shares) else None)
