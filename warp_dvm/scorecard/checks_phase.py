"""Measures of the phase diagram (Fig. 5) and of the runs at other gyrotactic times."""

from __future__ import annotations

import math

import numpy as np

from ..phase_diagram import floating_w, langevin
from .runs import GYROTAXIS_PE, GYROTAXIS_TAU
from .verdicts import FAILS, Outcome, _fmt, verdict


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


def _sinking_from(w) -> str:
    """The Sinking boundary of one Pe column in words (:meth:`Context.boundary` is NaN where no W of
    the column starts a Sinking run to the top of the grid)."""
    return f"Sinking from W = {_fmt(w)}" if np.isfinite(w) else "no Sinking up to the grid's largest W"


def boundary_at_low_pe(ctx):
    b = ctx.boundary()
    pe = min(b)
    wb = b[pe]
    return Outcome(f"{_sinking_from(wb)} at Pe = {pe:g}", verdict(1.0 <= wb <= 1.35, 0.8 <= wb <= 1.5), wb)


def boundary_low_pe_tau_g(ctx):
    """Fig. 5e: the floating line's smallest W, 1, "appears independent of the gyrotactic timescale":
    the Sinking boundary at the grid's lowest Pe with tau_G = 10, in the band of
    :func:`boundary_at_low_pe` (1.0 to 1.35) and within 0.2 of the boundary at tau_G = 1 there."""
    low = ctx.gyrotaxis_low_pe
    if not low:
        return Outcome("no low-Pe column at tau_G = 10 in these runs", FAILS)
    pe = low[0].pe
    b10 = ctx.boundary(low).get(pe, math.nan)
    b1 = ctx.boundary().get(pe, math.nan)
    ok = np.isfinite(b10) and 1.0 <= b10 <= 1.35 and np.isfinite(b1) and abs(b10 - b1) <= 0.2
    return Outcome(f"{_sinking_from(b10)} at tau_G = {GYROTAXIS_TAU:g}, {_sinking_from(b1)} at tau_G = 1 (Pe = "
                   f"{pe:g})", verdict(ok, np.isfinite(b10) and 0.8 <= b10 <= 1.5), b10)


def sinking_irreversible(ctx):
    """The Discussion's Sinking "where populations drift irreversibly into deeper waters" (and the
    Results': "drives organisms irreversibly out of the illuminated water column"): the mean share
    lost through the open bottom in the run's days at the grid's Sinking points; half of them gone
    holds, a tenth partly."""
    lost = [v["lost"] for v in ctx.table().values() if v["regime"] == "sinking"]
    if not lost:
        return Outcome("no Sinking point on the grid", FAILS)
    share = float(np.mean(lost))
    return Outcome(f"{100 * share:.0f} % lost through the bottom at the {len(lost)} Sinking points",
                   verdict(share >= 0.5, share >= 0.1), share)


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
    return Outcome(f"{_sinking_from(b10)} at tau_G = 10, {_sinking_from(b1)} at tau_G = 1 (Pe = {GYROTAXIS_PE:g})",
                   verdict(ok, np.isfinite(b10) and b10 <= b1 if np.isfinite(b1) else False), b10)
