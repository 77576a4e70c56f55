"""The paper's claims, each with the quantity that tests it, the paper's value, a tolerance and
its reason, and a measurement on the scorecard's runs that gives our value and a verdict:
``holds``, ``partly`` or ``fails``.

Sources are the paper's Results, Discussion, Methods and figure captions (``../paper``, quoted
briefly). A claim that no reading of the model can meet stays on the card with the numbers that
show it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..analysis import REGIMES
from ..phase_diagram import floating_w, langevin
from . import measures as M
from .runs import GYROTAXIS_PE, ReplicaResult

HOLDS, PARTLY, FAILS = "holds", "partly", "fails"
#: A frame is night where the day cycle tau(t) is below this (1 % of the midday light).
NIGHT_TAU = 0.01


@dataclass
class Outcome:
    ours: str
    verdict: str
    value: float | None = None
    details: dict = field(default_factory=dict)


@dataclass
class Claim:
    id: str
    where: str
    quote: str
    quantity: str
    paper: str
    tolerance: str
    measure: Callable
    figure: str = ""

    def evaluate(self, ctx) -> dict:
        try:
            out = self.measure(ctx)
        except Exception as err:  # noqa: BLE001 - a claim whose runs are missing or broken fails, named
            out = Outcome(f"not measured ({type(err).__name__}: {err})", FAILS)
        return {"id": self.id, "where": self.where, "quote": self.quote, "quantity": self.quantity,
                "paper": self.paper, "tolerance": self.tolerance, "ours": out.ours, "verdict": out.verdict,
                "value": out.value, "details": out.details, "figure": self.figure}


def verdict(ok: bool, partly: bool = False) -> str:
    return HOLDS if ok else (PARTLY if partly else FAILS)


# ---------------------------------------------------------------------------- context
@dataclass
class Context:
    """One candidate's runs, and what the claims compute from them."""

    config: object  # the candidate's config (the shared set)
    presets: dict  # name -> ReplicaResult
    no_gyrotaxis: ReplicaResult
    grid: list  # ReplicaResult of the phase diagram
    gyrotaxis: list  # the W column at GYROTAXIS_TAU
    dark: list  # single swimmers
    light: list
    probe: object = None  # a StrategyProbe, made on demand

    def table(self, results=None) -> dict:
        """(pe, w) -> seed means and spreads of mu/Lz and alpha, the regime of the means, the share lost."""
        import torch

        from ..analysis import classify

        results = self.grid if results is None else results
        groups: dict = {}
        for r in results:
            groups.setdefault((r.pe, r.w), []).append(r)
        table = {}
        cfg = self.config
        for key, rs in groups.items():
            mu = np.array([r.mu_over_lz for r in rs])
            al = np.array([r.alpha for r in rs])
            lost = np.array([1.0 - r.n_active[-1] / r.config.swarm.n for r in rs])
            code = classify(torch.tensor([mu.mean() * cfg.domain.lz]), torch.tensor([al.mean()]), cfg.domain.lz,
                            cfg.strategy.h, cfg.analysis)
            table[key] = {"mu": float(mu.mean()), "alpha": float(al.mean()), "mu_sd": float(mu.std()),
                          "alpha_sd": float(al.std()), "regime": REGIMES[int(code[0])], "lost": float(lost.mean()),
                          "seeds": len(rs)}
        return table

    def boundary(self, results=None) -> dict:
        """Per Pe, the first W (upward) from which every point is Sinking; NaN if none."""
        table = self.table(results)
        out = {}
        for pe in sorted({k[0] for k in table}):
            ws = sorted(k[1] for k in table if k[0] == pe)
            sinking = [table[(pe, w)]["regime"] == "sinking" for w in ws]
            first = math.nan
            for j in range(len(ws)):
                if all(sinking[j:]):
                    first = ws[j]
                    break
            out[pe] = first
        return out


def _preset(ctx, name) -> ReplicaResult:
    return ctx.presets[name]


def _fmt(x, digits=3) -> str:
    return "nan" if x is None or not np.isfinite(x) else f"{x:.{digits}g}"


# ---------------------------------------------------------------------------- single swimmer (Fig. 2)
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


def night_w_zero(ctx):
    r = _preset(ctx, "deep_dvm")
    night = M.day_cycle(r.time, r.config.light) < NIGHT_TAU
    w = r.track_w[night]
    mean = float(np.nanmean(w)) / r.config.motility.u0
    return Outcome(f"<w>/u0 = {mean:+.3f} at night", verdict(abs(mean) <= 0.1, abs(mean) <= 0.3), mean)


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


# ---------------------------------------------------------------------------- the presets (Figs. 3-4)
def _profile(r: ReplicaResult):
    n = r.n_z()
    dz = r.z[1] - r.z[0]
    width = max(2.0, 0.01 * r.config.domain.lz / dz)  # the smoothing of Fig. 4's red curve
    return n, M.smooth(n, width)


def sa_upper(ctx):
    r = _preset(ctx, "surface_accumulation")
    return Outcome(f"mu/Lz = {r.mu_over_lz:.3f}", verdict(r.mu_over_lz < 0.1), r.mu_over_lz)


def sa_peak_at_niche(ctx):
    r = _preset(ctx, "surface_accumulation")
    _, s = _profile(r)
    h = r.config.strategy.h
    zmax = float(r.z[np.argmax(s)])
    peaks = M.local_maxima(s)
    near = [k for k in peaks if abs(r.z[k] - h) <= 0.5 * h]
    return Outcome(f"highest peak at z = {zmax / h:.2f} H", verdict(abs(zmax - h) <= 0.5 * h, bool(near)),
                   zmax / h)


def sa_surface_peak(ctx):
    r = _preset(ctx, "surface_accumulation")
    _, s = _profile(r)
    h = r.config.strategy.h
    peaks = [k for k in M.local_maxima(s) if r.z[k] < 0.25 * h]
    top = int(np.argmax(s))
    if not peaks:
        return Outcome("no peak near the surface", FAILS)
    dominant = top in peaks
    return Outcome("a surface peak, " + ("the highest" if dominant else "secondary"), verdict(not dominant, True))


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


def deep_regime(ctx):
    r = _preset(ctx, "deep_dvm")
    ok = 0.1 <= r.mu_over_lz < 0.35 and 0 < r.alpha < 3
    return Outcome(f"mu/Lz = {r.mu_over_lz:.3f}, alpha = {r.alpha:.2f} ({r.regime})",
                   verdict(ok, r.regime == "deep_dvm"), r.mu_over_lz)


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


# ---------------------------------------------------------------------------- the phase diagram (Fig. 5)
def _points(ctx, cond):
    return [(k, v) for k, v in ctx.table().items() if cond(*k)]


def shallow_all_pe(ctx):
    table = ctx.table()
    pes = sorted({k[0] for k in table if k[0] <= 100})
    has = [any(v["regime"] == "shallow_dvm" for (pe, w), v in table.items() if pe == p and w <= 0.25) for p in pes]
    share = float(np.mean(has))
    return Outcome(f"Shallow DVM at W <= 0.25 in {sum(has)} of {len(has)} Pe columns", verdict(share >= 0.8,
                                                                                           share >= 0.5), share)


def sa_corner(ctx):
    table = ctx.table()
    sa = [k for k, v in table.items() if v["regime"] == "surface_accumulation"]
    inside = [k for k in sa if k[0] >= 10 and k[1] <= 0.35]
    return Outcome(f"{len(sa)} SA points, {len(inside)} of them at Pe >= 10, W <= 0.35",
                   verdict(bool(sa) and len(inside) == len(sa), bool(inside)), float(len(sa)))


def deep_low_pe(ctx):
    pts = _points(ctx, lambda pe, w: pe <= 1.0 and 0.3 <= w <= 1.25)
    share = float(np.mean([v["regime"] == "deep_dvm" for _, v in pts])) if pts else math.nan
    return Outcome(f"{100 * share:.0f} % Deep DVM at Pe <= 1, 0.3 <= W <= 1.25", verdict(share >= 0.7, share >= 0.4),
                   share)


def sinking_beyond_one(ctx):
    pts = _points(ctx, lambda pe, w: pe <= 100 and w >= 1.35)
    share = float(np.mean([v["regime"] == "sinking" for _, v in pts])) if pts else math.nan
    return Outcome(f"{100 * share:.0f} % Sinking at W >= 1.35 (Pe <= 100)", verdict(share >= 0.7, share >= 0.4),
                   share)


def low_pe_insensitive(ctx):
    table = ctx.table()
    pes = sorted({k[0] for k in table if k[0] < 1.0})
    ws = sorted({k[1] for k in table})
    same = [len({table[(p, w)]["regime"] for p in pes if (p, w) in table}) == 1 for w in ws]
    share = float(np.mean(same)) if len(pes) > 1 else math.nan
    return Outcome(f"one regime across Pe < 1 for {sum(same)} of {len(ws)} W" if len(pes) > 1 else
                   "fewer than two Pe < 1 on the grid", verdict(share >= 0.75, share >= 0.5), share)


def boundary_at_low_pe(ctx):
    b = ctx.boundary()
    pe = min(b)
    wb = b[pe]
    return Outcome(f"Sinking from W = {_fmt(wb)} at Pe = {pe:g}", verdict(1.0 <= wb <= 1.35, 0.8 <= wb <= 1.5), wb)


def boundary_follows_floating_line(ctx):
    b = ctx.boundary()
    pes = np.array(sorted(p for p in b if p <= 100))
    wb = np.array([b[p] for p in pes])
    line = floating_w(pes, ctx.config.motility.tau_g or np.inf, ctx.config, sharp=True)
    close = np.isfinite(wb) & (np.abs(wb - line) <= 0.3)
    share = float(np.mean(close))
    finite = np.isfinite(wb)
    rising = bool(np.all(np.diff(wb[finite]) >= -0.2)) if finite.sum() > 1 else False
    return Outcome(f"within 0.3 of W = 1 + <up.p> at {close.sum()} of {len(pes)} Pe; "
                   + ("rises with Pe" if rising else "does not rise with Pe"),
                   verdict(share >= 0.7 and rising, share >= 0.4 or rising), share,
                   {"boundary": wb.tolist(), "line": line.tolist()})


def high_pe_deep(ctx):
    pts = _points(ctx, lambda pe, w: pe >= 1000 and 1.0 < w <= 1.5)
    share = float(np.mean([v["regime"] == "deep_dvm" for _, v in pts])) if pts else math.nan
    return Outcome(f"{100 * share:.0f} % Deep DVM at Pe = 1000, 1 < W <= 1.5", verdict(share >= 0.5, share > 0),
                   share)


def langevin_alignment(ctx):
    rows = {}
    for r in ctx.grid:
        rows.setdefault(r.pe, []).append(np.nanmean(r.p_up_mean[r.window()]))
    pes = np.array(sorted(rows))
    got = np.array([np.mean(rows[p]) for p in pes])
    tau_g = ctx.config.motility.tau_g or np.inf
    want = langevin(pes / (ctx.config.motility.u0 * tau_g))
    err = float(np.max(np.abs(got - want)))
    return Outcome(f"largest |<up.p> - (coth lambda - 1/lambda)| = {err:.3f}", verdict(err <= 0.05, err <= 0.1), err)


def deep_w_over_wup(ctx):
    table = ctx.table()
    vals = []
    for r in ctx.grid:
        if r.pe <= 1.0 and table[(r.pe, r.w)]["regime"] == "deep_dvm":
            vals.append(np.nanmean(np.abs(r.track_w[r.window()])) / r.config.w_up)
    if not vals:
        return Outcome("no Deep DVM point at Pe <= 1", FAILS)
    v = float(np.mean(vals))
    return Outcome(f"<|w|>/w_up = {v:.2f} in the Deep DVM points at Pe <= 1", verdict(0.2 <= v <= 0.8, 0.1 <= v <= 1.2),
                   v)


def gyrotaxis_sa(ctx):
    r = ctx.no_gyrotaxis
    return Outcome(f"without gyrotaxis: mu/Lz = {r.mu_over_lz:.3f}, alpha = {r.alpha:.1f} ({r.regime})",
                   verdict(r.regime != "surface_accumulation"), r.mu_over_lz)


def tau_g_shrinks_dvm(ctx):
    ref = [r for r in ctx.grid if r.pe == GYROTAXIS_PE]
    b1 = ctx.boundary(ref).get(GYROTAXIS_PE, math.nan)
    b10 = ctx.boundary(ctx.gyrotaxis).get(GYROTAXIS_PE, math.nan)
    ok = np.isfinite(b10) and (not np.isfinite(b1) or b10 < b1)
    return Outcome(f"Sinking from W = {_fmt(b10)} at tau_G = 10, {_fmt(b1)} at tau_G = 1 (Pe = {GYROTAXIS_PE:g})",
                   verdict(ok, np.isfinite(b10) and b10 <= b1 if np.isfinite(b1) else False), b10)


CLAIMS = [
    Claim("dark_exploration", "Results; Fig. 2a", "in darkness ... an exploration length scale O(10^1 sigma)",
          "median over single swimmers of (max z - min z) over one day, no light", "O(10) sigma",
          "the order of magnitude: 10^0.5 to 10^1.5 sigma (the paper gives only the order)", dark_exploration,
          "fig2_single_swimmer.png"),
    Claim("dark_speed_uniform", "Results; Fig. 2a", "a vertical speed uniformly distributed between 0 and 1",
          "|v_z| / u0, v_z = u0 up.p + w of the tracked single swimmers in the dark; KS distance from U(0, 1)",
          "uniform on [0, 1]", "KS <= 0.1 and 95 % within [0, 1] (correlated samples: a few hundred independent "
          "ones, KS error ~0.05)", dark_speed_uniform, "fig2_single_swimmer.png"),
    Claim("light_exploration", "Results; Fig. 2b", "a long-range back-and-forth vertical excursion on the order of "
          "O(10^3 sigma)", "median (max z - min z) over one day under the day-night cycle", "O(1000) sigma",
          "the order of magnitude: 10^2.5 to 10^3.5 sigma", light_exploration, "fig2_single_swimmer.png"),
    Claim("light_speed_bimodal", "Results; Fig. 2b", "a bi-modal swimming speed distribution",
          "modes of the smoothed histogram of |v_z| / u0 over one day", "two modes",
          "two local maxima, the lower >= 1/5 of the higher, a dip <= 70 % of the lower between them",
          light_speed_bimodal, "fig2_single_swimmer.png"),
    Claim("isolume_dive_rise", "Results; Fig. 1c", "from sunrise to midday ... swims downward ... after midday ... "
          "ascends at w_up until sunset", "sign of Eq. 3's w (the engine's strategy) just below z_*(t), mean "
          "Deep DVM phenotype, over one day", "down all morning, up all afternoon",
          ">= 80 % of the daylight morning w < 0 and of the afternoon w > 0", isolume_dive_rise,
          "fig1c_strategy.png"),
    Claim("night_w_zero", "Results", "during nighttime, light-guided vertical migration ceases, <w>/u0 ~ 0",
          "mean strategy velocity of the Deep DVM preset's tracked swimmers over night frames (tau < 1 %)",
          "~ 0", "|<w>| <= 0.1 u0 (a tenth of the swimming speed)", night_w_zero, "fig3_presets.png"),
    Claim("night_at_niche", "Results", "organisms remain statistically at fixed depth H until the next dawn",
          "median depth of the Deep DVM preset at the end of each night", "H", "within 0.5 H, every night",
          night_at_niche, "fig3_presets.png"),
    Claim("isolume_moves", "Fig. 1b; Fig. 3", "the time-dependent depth z_*(t)/H of the target isolume (dashed)",
          "share of each day with z_*(t) below H", "z_* deepens each morning, rises each afternoon",
          "between 5 % and 95 % of every day", isolume_moves, "fig3_presets.png"),
    Claim("bottom_light", "Results", "light intensity in the deepest region is approximately 5 % of the surface "
          "value", "exp(-k_d Lz)", "5 %", "3 % to 8 %", bottom_light, ""),
    Claim("isolume_zone", "Results, Swarm's center of mass", "the isolume zone, where light intensity ranges from "
          "50 % to 85 %, corresponds to 0.1 <= mu/Lz < 0.35", "midday depths of I = 0.85 I0 and 0.5 I0, / Lz",
          "0.1 and 0.35", "0.07-0.13 and 0.25-0.45", isolume_zone, ""),
    Claim("sa_upper", "Fig. 3a", "swarm confined to the upper 10 % of the water column",
          "mu/Lz of the Surface Accumulation preset (Pe = 100, W = 0.1), n(z) over four days", "< 0.1",
          "the paper's threshold", sa_upper, "fig4_presets.png"),
    Claim("sa_peak_at_niche", "Results; Fig. 4a", "a dominant peak near z/H = 1", "depth of the highest point of "
          "the smoothed n(z) (Fig. 4's red curve)", "~ H", "within 0.5 H of H", sa_peak_at_niche,
          "fig4_presets.png"),
    Claim("sa_surface_peak", "Results; Fig. 4a", "a secondary peak at the surface (z = 0)", "local maxima of the "
          "smoothed n(z) above 0.25 H", "a secondary peak", "a peak there that is not the highest (partly: the "
          "highest)", sa_surface_peak, "fig4_presets.png"),
    Claim("sa_flat_between", "Results; Fig. 4a", "a relatively flat concentration in between", "max / min of the "
          "smoothed n(z) over [0.2 H, 0.8 H]", "flat", "<= 3", sa_flat_between, "fig4_presets.png"),
    Claim("sa_kurtosis", "Results, Swarm's vertical distribution", "intermediate values (0 < alpha < 3) ... "
          "typical of SA and deep DVM", "alpha of the SA preset", "0 to 3", "the paper's band", sa_kurtosis,
          "fig4_presets.png"),
    Claim("shallow_thin_layer", "Fig. 3b; Fig. 4b", "thin layer forms at the nocturnal niche (z/H = 1)",
          "regime of the Shallow DVM preset (Pe = 0.1, W = 0.1): alpha >= 3 with |mu - H| <= 0.5 H", "Shallow DVM",
          "the paper's thresholds", shallow_thin_layer, "fig4_presets.png"),
    Claim("shallow_dives", "Results", "limited vertical mobility, constrained to shallow dives",
          "depth above which 95 % of the Shallow DVM preset's n(z) lies", "shallow", "<= 2 H",
          shallow_dives, "fig3_presets.png"),
    Claim("deep_regime", "Fig. 3c; Results", "Deep DVM ... 0.1 <= mu/Lz < 0.35; 0 < alpha < 3",
          "mu/Lz and alpha of the Deep DVM preset (Pe = 10, W = 0.8)", "in both bands", "the paper's thresholds",
          deep_regime, "fig4_presets.png"),
    Claim("deep_periodic", "Results, Deep DVM", "C_h(z, t) exhibits a periodic structure ... in phase with solar "
          "forcing", "share of the variance of the swarm's mean depth (days 1-4) explained by its mean daily "
          "profile, and that profile's range", "periodic, deep excursions", "R^2 >= 0.5 and a range >= H",
          deep_periodic, "fig3_presets.png"),
    Claim("deep_tracks_isolume", "Fig. 3c", "synchronized tracking of the diel isolume", "time of day of the swarm's "
          "deepest mean depth against that of the deepest z_*(t)", "in phase", "within 1/8 day, with z_* moving",
          deep_tracks_isolume, "fig3_presets.png"),
    Claim("deep_peak_tail", "Results; Fig. 4c", "a sharp peak at the nocturnal niche and an extended tail reaching "
          "into deeper waters", "mode of the smoothed n(z), and the share of n(z) below 2 H", "peak at H, a tail",
          "mode within 0.5 H of H and >= 20 % below 2 H", deep_peak_tail, "fig4_presets.png"),
    Claim("deep_keeps_swimmers", "Results, Deep DVM", "synchronized upward and downward migrations that follow the "
          "daily cycle (a periodic structure)", "share of the Deep DVM preset lost through the open bottom in "
          "four days", "a periodic swarm returns", "<= 5 %", deep_keeps_swimmers, "fig5_phase_diagram.png"),
    Claim("sinking_descent", "Fig. 3d; Results", "gradual descent ... causing C_h(z, t) to sink progressively over "
          "time", "daily mean depth of the Sinking preset (Pe = 10, W = 1.2), swimmers that left counted at Lz",
          "increases daily", "rises from each day to the next", sinking_descent, "fig3_presets.png"),
    Claim("sinking_broad", "Results; Fig. 4d", "a broad, uniform distribution below the nocturnal niche",
          "alpha and mu of the Sinking preset", "alpha <= 0, mu > H", "the paper's thresholds", sinking_broad,
          "fig4_presets.png"),
    Claim("sinking_mu", "Results, Swarm's center of mass", "values above 0.5 correspond to Sinking",
          "mu/Lz of the Sinking preset", "> 0.5", "the paper's threshold", sinking_mu, "fig4_presets.png"),
    Claim("initial_gaussian", "Methods; Fig. S2", "the initial distribution of particles followed a Gaussian "
          "profile centered at the nocturnal isolume depth H", "moments of the first frame's n(z)",
          "Gaussian at H", "mean within 5 % of H, sd within 15 % of the layer's, |excess kurtosis| < 1",
          initial_gaussian, "figS2_initial.png"),
    Claim("counter_orientation", "Results; Fig. S4", "they can orient upward while downward swimming or orient "
          "downward while swimming toward the surface", "share of the Deep DVM preset's swimming time with "
          "up.p and w of opposite signs (|up.p| > 0.2, |w| > 0.1 u0)", "it happens", "5 % to 95 %",
          counter_orientation, "figS4_orientation.png"),
    Claim("shallow_all_pe", "Discussion", "Shallow DVM occurs across all the explored Peclet numbers when "
          "W <~ 0.25", "Pe columns (<= 100) with a Shallow DVM point at W <= 0.25", "all", ">= 80 %",
          shallow_all_pe, "fig5_phase_diagram.png"),
    Claim("sa_corner", "Results, Competition", "the Surface Accumulation regime within a narrow range of low W "
          "(gyrotaxis dominates at Pe > 10)", "where the SA points of the grid lie", "Pe >= 10, low W",
          "every SA point at Pe >= 10, W <= 0.35, and at least one", sa_corner, "fig5_phase_diagram.png"),
    Claim("deep_low_pe", "Results", "the deep DVM regime within the interval 0.3 <= W <= 1.25 at low Peclet "
          "numbers", "share of the grid points at Pe <= 1, 0.3 <= W <= 1.25 classified Deep DVM", "all",
          ">= 70 %", deep_low_pe, "fig5_phase_diagram.png"),
    Claim("sinking_beyond_one", "Discussion", "as W increases beyond unity, organisms exhibit persistent downward "
          "motion ... across all Pe values", "share of the grid points at W >= 1.35 (Pe <= 100) classified "
          "Sinking", "all", ">= 70 %", sinking_beyond_one, "fig5_phase_diagram.png"),
    Claim("low_pe_insensitive", "Results, Competition", "when Pe < 1 ... collective dynamics are largely insensitive "
          "to Pe but strongly shaped by W", "W rows with one regime across every Pe < 1 of the grid", "all",
          ">= 75 %", low_pe_insensitive, "fig5_phase_diagram.png"),
    Claim("boundary_at_low_pe", "Results; Fig. 5e", "the smallest value of W ... is W = 1 ... shifted slightly to "
          "the right in our numerical results", "the W from which every point is Sinking, at the lowest Pe",
          "slightly above 1", "1.0 to 1.35", boundary_at_low_pe, "fig5_theory.png"),
    Claim("boundary_follows_floating_line", "Results, Eq. 9; Fig. 5e", "the condition w = 0 defines a region in "
          "which DVM can emerge: W ~ 1 + 2 u0/w_up [coth(lambda) - 1/(2 lambda)]", "the measured Sinking boundary "
          "against W = 1 + <up.p>, per Pe <= 100", "on the line, rising with Pe",
          "within 0.3 at >= 70 % of the Pe, and never falling by more than 0.2", boundary_follows_floating_line,
          "fig5_theory.png"),
    Claim("high_pe_deep", "Results, Competition", "at high Pe (> 100), strong directional persistence ... "
          "sustaining deep DVM", "share of the Pe = 1000 points at 1 < W <= 1.5 classified Deep DVM", "Deep DVM",
          ">= 50 %", high_pe_deep, "fig5_phase_diagram.png"),
    Claim("langevin_alignment", "Results; Fig. 5c", "<p> = coth(lambda) - 1/lambda", "the grid's mean up.p per Pe "
          "against the Langevin law (lambda = Pe / tau_G)", "the law", "0.05 (a few standard errors at the "
          "small scale's N)", langevin_alignment, "fig5_theory.png"),
    Claim("fig5d_w_decreases", "Results, Eq. 8; Fig. 5d", "as W increases, the net vertical velocity decreases, "
          "eventually becoming negative", "the strategy's night-time w / w_up just below H, for W from 0.1 to 1.5",
          "decreasing, from > 0 to < 0", "monotone and changing sign", fig5d_w_decreases, "fig5_theory.png"),
    Claim("deep_w_over_wup", "Results", "in this region, the magnitude of the vertical velocity satisfies "
          "|w|/w_up ~ 0.4", "time mean of |w| / w_up of the tracked swimmers of the Deep DVM points at Pe <= 1",
          "~ 0.4", "0.2 to 0.8 (a factor of 2)", deep_w_over_wup, "fig5_phase_diagram.png"),
    Claim("gyrotaxis_sa", "Results, Competition", "we expect this regime [Surface Accumulation] to vanish in the "
          "absence of gyrotaxis", "regime of the SA preset with motility.tau_g = null", "not SA",
          "any other regime", gyrotaxis_sa, "fig_gyrotaxis.png"),
    Claim("tau_g_shrinks_dvm", "Results; Fig. 5e", "large tau_G ... shrinking the DVM region",
          f"Sinking boundary at Pe = {GYROTAXIS_PE:g} with tau_G = 10 against tau_G = 1",
          "a lower boundary", "strictly lower", tau_g_shrinks_dvm, "fig_gyrotaxis.png"),
    Claim("rheobase_20", "Results, Eq. 3", "for R >= 20, the swimming response is strongly attenuated, resulting in "
          "near-zero w", "largest |w| / w_up of Eq. 3 at R = 20 over a day and the column", "~ 0",
          "<= 0.05", rheobase_20, "figS1_sensitivity.png"),
    Claim("sensitivity_sharpens", "Results; Fig. S1", "small values (L << 1) produce sharp responses, while larger "
          "values yield smoother transitions", "width in S of the tanh transition of Eq. 3 at L/2, L and 2L",
          "grows with L", "strictly", sensitivity_sharpens, "figS1_sensitivity.png"),
]


def evaluate(ctx, ids=None) -> list[dict]:
    """Every claim (or those of ``ids``) on one candidate's runs."""
    return [c.evaluate(ctx) for c in CLAIMS if ids is None or c.id in ids]


def score(rows: list[dict]) -> dict:
    """How many claims hold, partly hold and fail, and a score (holds 1, partly 0.5)."""
    counts = {v: sum(r["verdict"] == v for r in rows) for v in (HOLDS, PARTLY, FAILS)}
    return {**counts, "total": len(rows), "score": counts[HOLDS] + 0.5 * counts[PARTLY]}
