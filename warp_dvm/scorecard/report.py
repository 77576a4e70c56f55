"""The scorecard's outputs: the table printed, ``reproduction.json``, the figures each claim
rests on, and the markdown page (docs/reproduction.md holds both scales)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

from ..config import Config
from ..strategies.paper import paper_section
from . import measures as M
from .ceilings import ceilings
from .claims import FAILS, HOLDS, PARTLY, TIERS, UNSCORED_REASONS, score
from .runs import PRESETS

TITLES = {"surface_accumulation": "Surface Accumulation", "shallow_dvm": "Shallow DVM", "deep_dvm": "Deep DVM",
          "sinking": "Sinking"}


def counts_text(s: dict, tier: int | None = None) -> str:
    """"H hold, P partly, F fail of T" of a score (or of one of its tiers)."""
    c = s if tier is None else {int(k): v for k, v in s["tiers"].items()}[tier]
    return f"{c[HOLDS]} hold, {c[PARTLY]} partly, {c[FAILS]} fail of {c['total']}"


def table_text(rows: list[dict]) -> str:
    """The claims as a plain-text table, tier by tier."""
    width = max(len(r["id"]) for r in rows)
    s = score(rows)
    lines = []
    for tier, name in TIERS.items():
        lines.append(f"tier {tier}, {name}: {counts_text(s, tier)}" + ("" if tier < 3 else " (not scored)"))
        lines.append(f"  {'claim':{width}}  verdict  ours")
        for r in rows:
            if r.get("tier", 2) == tier:
                lines.append(f"  {r['id']:{width}}  {r['verdict']:7}  {r['ours']}")
    lines.append(f"scored (tiers 1 and 2): {counts_text(s)}")
    return "\n".join(lines)


def markdown_table(rows: list[dict], figure_dir: str) -> str:
    head = "| claim | where | the paper | quantity | paper | tolerance | ours | verdict |\n|" + " --- |" * 8
    body = []
    for r in rows:
        fig = f" ([figure]({figure_dir}/{r['figure']}))" if r["figure"] else ""
        body.append(f"| `{r['id']}` | {r['where']} | \"{r['quote']}\" | {r['quantity']} | {r['paper']} | "
                    f"{r['tolerance']} | {r['ours']}{fig} | **{r['verdict']}** |")
    return "\n".join([head, *body])


def write_json(path: Path, rows: list[dict], meta: dict) -> Path:
    path.write_text(json.dumps({"meta": meta, "score": score(rows), "claims": rows}, indent=1, default=_plain) + "\n")
    return path


def _plain(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return str(value)


# ---------------------------------------------------------------------------- figures
def make_figures(ctx, out: Path) -> list[Path]:
    """Every figure of the card (matplotlib, PNG) into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    makers = [fig_single_swimmer, fig_strategy, fig_presets_concentration, fig_presets_profiles, fig_phase_diagram,
              fig_theory, fig_gyrotaxis, fig_sensitivity, fig_initial, fig_orientation]
    paths = []
    for make in makers:
        try:
            paths.append(make(ctx, out))
        except Exception as err:  # noqa: BLE001 - a figure whose runs are missing is named, not fatal
            print(f"warp_dvm: figure {make.__name__} not drawn: {type(err).__name__}: {err}")
    return paths


def _plt():
    from ..figures import plt, save_figure

    return plt, save_figure


def _tag(ctx, n: bool = True) -> str:
    """The shared set in a figure's title; ``n``: with the swarms' N (not on the single swimmer's)."""
    cfg = ctx.config
    swarm = f"N = {ctx.presets['deep_dvm'].config.swarm.n}, " if n else ""
    return (f"{swarm}tau_day = {cfg.light.tau_day:g}, L = {paper_section(cfg).l:g}, k_d = {cfg.k_d:.3g}, "
            f"H = {cfg.strategy.h:g}")


def fig_single_swimmer(ctx, out):
    plt, save = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), constrained_layout=True)
    for ax, runs, name, color in ((axes[0], ctx.dark, "constant darkness", "#444444"),
                                  (axes[1], ctx.light, "day-night cycle", "#1f77b4")):
        r = runs[0]
        day = r.days <= 1.0
        ax.plot(r.days[day], r.track_position[day, 0, 2], color=color, lw=0.8)
        ax.set_ylim(max(np.nanmax(r.track_position[day, 0, 2]) * 1.05, r.config.strategy.h * 1.2), 0)
        ax.set_xlabel("t / $\\tau_{day}$")
        ax.set_ylabel("z [$\\sigma$] (depth)")
        ax.set_title(f"({'ab'[runs is ctx.light]}) one swimmer, {name}", fontsize=9)
    for runs, name, color in ((ctx.dark, "dark", "#444444"), (ctx.light, "light", "#1f77b4")):
        v = np.concatenate([M.vertical_speed(r.track_orientation[r.days <= 1], r.track_w[r.days <= 1],
                                             r.config.motility.u0).ravel() for r in runs])
        axes[2].hist(v, bins=60, range=(0, max(3.5, float(np.quantile(v, 0.995)))), density=True, histtype="step",
                     color=color, label=f"{name} ({len(runs)} swimmers)")
    axes[2].set_xlabel("|v$_z$| / u$_0$ (vertical swimming speed)")
    axes[2].set_ylabel("PDF")
    axes[2].legend(fontsize=8)
    axes[2].set_title("(c) vertical speed over one day", fontsize=9)
    fig.suptitle(f"Fig. 2: single swimmer, Pe = {ctx.dark[0].pe:g}, W = {ctx.dark[0].w:g}; {_tag(ctx, n=False)}",
                 fontsize=9)
    return save(fig, out / "fig2_single_swimmer.png")


def fig_strategy(ctx, out):
    plt, save = _plt()
    f = ctx.probe.day_at_target()
    cfg = ctx.config
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    tod = np.asarray(f["time_of_day"])
    axes[0].plot(tod, np.asarray(f["w_at_target"]) / cfg.motility.u0, "--", color="#d62728", label="at z$_*$(t)")
    axes[0].plot(tod, np.asarray(f["w_deep"]) / cfg.motility.u0, "--", color="#2ca02c", label="z$_*$(t) + L$_z$/4")
    axes[0].axhline(0, color="k", lw=0.5)
    axes[0].set_xlabel("time of day, t / $\\tau_{day}$ (midday at %.2f)" % M.midday(cfg.light))
    axes[0].set_ylabel("w / u$_0$ (positive up)")
    axes[0].legend(fontsize=8)
    axes[0].set_title("(c) strategy velocity over a day", fontsize=9)
    depths = np.linspace(0, cfg.domain.lz, 400)
    noon = M.midday(cfg.light)
    for t, name, color in ((noon, "midday", "#e377c2"), ((noon + 0.2) % 1, "afternoon", "#2ca02c"),
                           ((noon + 0.5) % 1, "night", "#7f7f7f")):
        axes[1].plot(ctx.probe.profile(t, depths) / cfg.motility.u0, depths / cfg.strategy.h, color=color, label=name)
    axes[1].set_ylim(cfg.domain.lz / cfg.strategy.h, 0)
    axes[1].set_xlabel("w / u$_0$")
    axes[1].set_ylabel("z / H")
    axes[1].legend(fontsize=8)
    axes[1].set_title("inset: w against depth", fontsize=9)
    fig.suptitle(f"Fig. 1c: Eq. 3 for W = 0.8 (the engine's strategy); {_tag(ctx)}", fontsize=9)
    return save(fig, out / "fig1c_strategy.png")


def fig_presets_concentration(ctx, out):
    plt, save = _plt()
    import matplotlib

    fig, axes = plt.subplots(2, 2, figsize=(12, 6.5), constrained_layout=True, sharex=True, sharey=True)
    for ax, (name, pe, w) in zip(axes.ravel(), PRESETS):
        r = ctx.presets[name]
        h = r.config.strategy.h
        c = r.c_h
        pos = c[c > 0]
        vmin = pos.min() if pos.size else 1e-9
        cmap = matplotlib.colormaps["viridis"].copy()
        cmap.set_bad(cmap(0.0))
        mesh = ax.pcolormesh(r.days, r.z / h, c.T, shading="nearest", cmap=cmap,
                             norm=matplotlib.colors.LogNorm(vmin=vmin, vmax=max(c.max(), vmin * 10)))
        ax.plot(r.days, r.z_star / h, "w--", lw=1.0, label="z$_*$(t)/H")
        ax.set_ylim(r.config.domain.lz / h, 0)
        ax.set_title(f"{TITLES[name]}: Pe = {pe:g}, W = {w:g} ({r.regime.replace('_', ' ')})", fontsize=9)
        fig.colorbar(mesh, ax=ax, label="C$_h$ [$\\sigma^{-3}$]")
    for ax in axes[1]:
        ax.set_xlabel("t / $\\tau_{day}$")
    for ax in axes[:, 0]:
        ax.set_ylabel("z / H (depth)")
    axes[0, 0].legend(loc="lower right", fontsize=8)
    fig.suptitle(f"Fig. 3: C_h(z, t) of the four presets; {_tag(ctx)}", fontsize=9)
    return save(fig, out / "fig3_presets.png")


def fig_presets_profiles(ctx, out):
    plt, save = _plt()
    fig, axes = plt.subplots(1, 4, figsize=(13, 4.2), constrained_layout=True)
    for ax, (name, _, _) in zip(axes, PRESETS):
        r = ctx.presets[name]
        h = r.config.strategy.h
        n = r.n_z()
        dz = r.z[1] - r.z[0]
        pdf = n / (n.sum() * dz)
        s = M.smooth(pdf, max(2.0, 0.01 * r.config.domain.lz / dz))
        ax.barh(r.z / h, pdf, height=dz / h, color="#8e6bbf", alpha=0.6)
        ax.plot(s, r.z / h, color="#d62728", lw=1)
        ax.axhline(1.0, color="#e0b000", ls="--", lw=1, label="H")
        ax.set_ylim(r.config.domain.lz / h, 0)
        ax.set_xscale("log")
        positive = pdf[pdf > 0]
        ax.set_xlim(max(positive.min() / 3, 1e-9) if positive.size else 1e-9, pdf.max() * 2)
        ax.set_xlabel("n(z) as a PDF [1/$\\sigma$]")
        ax.set_title(f"{TITLES[name]}\nmu/Lz = {r.mu_over_lz:.3f}, alpha = {r.alpha:.2f}", fontsize=9)
    axes[0].set_ylabel("z / H (depth)")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Fig. 4: n(z) over four days; {_tag(ctx)}", fontsize=9)
    return save(fig, out / "fig4_presets.png")


def _grid_arrays(ctx, key):
    table = ctx.table()
    pes = np.array(sorted({k[0] for k in table}))
    ws = np.array(sorted({k[1] for k in table}))
    a = np.full((len(pes), len(ws)), np.nan)
    for (pe, w), v in table.items():
        a[np.searchsorted(pes, pe), np.searchsorted(ws, w)] = v[key]
    return pes, ws, a, table


def fig_phase_diagram(ctx, out):
    plt, save = _plt()
    from ..analysis import REGIMES

    colors = {"surface_accumulation": "#1f77b4", "shallow_dvm": "#e0b000", "deep_dvm": "#2ca02c",
              "sinking": "#d62728", "transitional": "#aaaaaa"}
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4), constrained_layout=True)
    pes, ws, mu, table = _grid_arrays(ctx, "mu")
    _, _, alpha, _ = _grid_arrays(ctx, "alpha")
    _, _, mu_sd, _ = _grid_arrays(ctx, "mu_sd")
    _, _, lost, _ = _grid_arrays(ctx, "lost")
    x = np.log10(pes)
    for ax, values, label, cmap, lims in ((axes[0], mu, "$\\mu / L_z$", "coolwarm", (0, 0.6)),
                                          (axes[1], alpha, "excess kurtosis $\\alpha$", "viridis", (-2, 12)),
                                          (axes[2], lost, "share lost through the bottom", "magma", (0, 1))):
        mesh = ax.pcolormesh(x, ws, values.T, shading="nearest", cmap=cmap, vmin=lims[0], vmax=lims[1])
        fig.colorbar(mesh, ax=ax, label=label)
        ax.set_xlabel("log$_{10}$ Pe")
        ax.set_ylabel("W = w$_{down}$ / w$_{up}$")
    for (pe, w), v in table.items():
        size = 10 + 400 * v["mu_sd"]  # the spread over seeds
        axes[0].scatter(np.log10(pe), w, s=size, color=colors[v["regime"]], edgecolor="k", linewidth=0.3)
        axes[1].annotate(f"{v['alpha_sd']:.1f}" if v["seeds"] > 1 else "", (np.log10(pe), w), fontsize=5,
                         ha="center", va="center", color="w")
    for name in REGIMES:
        axes[0].scatter([], [], color=colors[name], edgecolor="k", linewidth=0.3, label=name.replace("_", " "))
    axes[0].legend(fontsize=7, loc="upper left")
    seeds = max(v["seeds"] for v in table.values())
    axes[0].set_title(f"(a) centre of mass; dots: regime, size: sd of mu/Lz over {seeds} seed(s)", fontsize=9)
    axes[1].set_title("(b) shape of n(z); numbers: sd of alpha over the seeds", fontsize=9)
    axes[2].set_title("share of swimmers lost through the open bottom in 4 days", fontsize=9)
    fig.suptitle(f"Fig. 5a-b: the phase diagram; {_tag(ctx)}", fontsize=9)
    return save(fig, out / "fig5_phase_diagram.png")


def fig_theory(ctx, out):
    plt, save = _plt()
    from ..phase_diagram import floating_w, langevin

    cfg = ctx.config
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), constrained_layout=True)
    pe_line = np.logspace(-1.5, 3.2, 300)
    for tau_g, color in {0.01: "#1f77b4", 0.1: "#888888", 1.0: "#e377c2", 10.0: "#2ca02c"}.items():
        axes[0].semilogx(pe_line, langevin(pe_line / (cfg.motility.u0 * tau_g)), color=color,
                         label=f"$\\tau_G$ = {tau_g:g}")
        axes[2].semilogx(pe_line, floating_w(pe_line, tau_g, cfg, sharp=True), ":", color=color)
        axes[2].semilogx(pe_line, floating_w(pe_line, tau_g, cfg), "--", color=color, lw=0.8)
    rows = {}
    for r in ctx.grid:
        rows.setdefault(r.pe, []).append(np.nanmean(r.p_up_mean[r.window()]))
    pes = np.array(sorted(rows))
    axes[0].semilogx(pes, [np.mean(rows[p]) for p in pes], "o", color="k", label="simulation ($\\tau_G$ = 1)")
    axes[0].set_xlabel("Pe")
    axes[0].set_ylabel("$\\langle$up$\\cdot$p$\\rangle$")
    axes[0].legend(fontsize=7)
    axes[0].set_title("(c) gyrotactic alignment", fontsize=9)
    w, vals = ctx.probe.night_velocity_vs_w()
    axes[1].plot(w, vals, "o-", color="#1f77b4")
    axes[1].axhline(0, color="k", lw=0.5)
    axes[1].set_xlabel("W")
    axes[1].set_ylabel("w / w$_{up}$ just below H, at night")
    axes[1].set_title("(d) the strategy's night-time velocity", fontsize=9)
    b = ctx.boundary()
    bx = np.array(sorted(b))
    axes[2].semilogx(bx, [b[p] for p in bx], "o-", color="#e377c2", label="measured Sinking boundary")
    axes[2].plot([], [], ":", color="k", label="W = 1 + $\\langle$up$\\cdot$p$\\rangle$ (paper, L >> k$_d$)")
    axes[2].plot([], [], "--", color="k", lw=0.8, label=f"Eq. 3 at night, L = {paper_section(cfg).l:g}")
    axes[2].set_ylim(0, 2.5)
    axes[2].set_xlabel("Pe")
    axes[2].set_ylabel("W")
    axes[2].legend(fontsize=7)
    axes[2].set_title("(e) floating line and the Sinking boundary", fontsize=9)
    fig.suptitle(f"Fig. 5c-e; {_tag(ctx)}", fontsize=9)
    return save(fig, out / "fig5_theory.png")


def fig_gyrotaxis(ctx, out):
    plt, save = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for r, name, color in ((ctx.presets["surface_accumulation"], "tau_G = 1", "#1f77b4"),
                           (ctx.no_gyrotaxis, "no gyrotaxis", "#d62728")):
        n = r.n_z()
        axes[0].semilogx(n / n.sum() + 1e-12, r.z / r.config.strategy.h, color=color,
                         label=f"{name}: mu/Lz = {r.mu_over_lz:.3f} ({r.regime.replace('_', ' ')})")
    axes[0].set_ylim(ctx.config.domain.lz / ctx.config.strategy.h, 0)
    axes[0].set_xlabel("n(z), share per bin")
    axes[0].set_ylabel("z / H")
    axes[0].legend(fontsize=7)
    axes[0].set_title("Surface Accumulation preset (Pe = 100, W = 0.1)", fontsize=9)
    from .runs import GYROTAXIS_PE

    ref = ctx.table([r for r in ctx.grid if r.pe == GYROTAXIS_PE])
    other = ctx.table(ctx.gyrotaxis)
    for table, name, color in ((ref, "tau_G = 1", "#1f77b4"), (other, "tau_G = 10", "#2ca02c")):
        ws = sorted(k[1] for k in table)
        axes[1].plot(ws, [table[(GYROTAXIS_PE, w)]["mu"] for w in ws], "o-", color=color, label=name)
    axes[1].set_xlabel("W")
    axes[1].set_ylabel("$\\mu / L_z$")
    axes[1].legend(fontsize=8)
    axes[1].set_title(f"Pe = {GYROTAXIS_PE:g}: the W column at two gyrotactic times", fontsize=9)
    fig.suptitle(f"Gyrotaxis; {_tag(ctx)}", fontsize=9)
    return save(fig, out / "fig_gyrotaxis.png")


def fig_sensitivity(ctx, out):
    plt, save = _plt()
    from .probe import L_FACTORS

    cfg = ctx.config
    fig, ax = plt.subplots(figsize=(5.5, 4), constrained_layout=True)
    for f in L_FACTORS:
        name = f"l{f:g}"
        if name not in ctx.probe.index:
            continue
        steps = ctx.probe.day(2000)
        wd = np.full(len(steps), 0.8 * cfg.w_up)
        z_star = ctx.probe.sample(name, steps, np.zeros(len(steps)), wd)["z_star"]
        s = ctx.probe.sample(name, steps, z_star + 1.0, wd)
        order = np.argsort(s["rate"])
        ax.plot((s["rate"] + cfg.k_d)[order], s["w"][order] / cfg.w_up, label=f"L = {paper_section(cfg).l * f:.3g}")
    ax.axvline(0, color="k", lw=0.5)
    ax.set_xlabel("S = dI/dt + k$_d$ [1/$\\tau_G$]")
    ax.set_ylabel("w / w$_{up}$ just below z$_*$")
    ax.legend(fontsize=8)
    ax.set_title(f"Fig. S1: the strategy for several L (W = 0.8); k_d = {cfg.k_d:.3g}", fontsize=9)
    return save(fig, out / "figS1_sensitivity.png")


def fig_initial(ctx, out):
    plt, save = _plt()
    r = ctx.presets["deep_dvm"]
    cfg = r.config
    n0 = r.c_h[0]
    dz = r.z[1] - r.z[0]
    pdf = n0 / (n0.sum() * dz)
    h, sd = cfg.strategy.h, cfg.swarm.layer_width * cfg.strategy.h
    fig, ax = plt.subplots(figsize=(5, 4), constrained_layout=True)
    near = np.abs(r.z - h) < 5 * sd
    ax.bar(r.z[near] / h, pdf[near], width=dz / h, color="#8e6bbf", alpha=0.6, label="t = 0")
    zz = np.linspace(h - 5 * sd, h + 5 * sd, 200)
    ax.plot(zz / h, np.exp(-0.5 * ((zz - h) / sd) ** 2) / (sd * np.sqrt(2 * np.pi)), color="k",
            label=f"Normal(H, {cfg.swarm.layer_width:g} H)")
    ax.set_xlabel("z / H")
    ax.set_ylabel("PDF [1/$\\sigma$]")
    ax.legend(fontsize=8)
    ax.set_title(f"Fig. S2: the initial distribution (N = {cfg.swarm.n})", fontsize=9)
    return save(fig, out / "figS2_initial.png")


def fig_orientation(ctx, out):
    plt, save = _plt()
    r = ctx.presets["deep_dvm"]
    up = -r.track_orientation[..., 2]
    w = r.track_w
    u0 = r.config.motility.u0
    fig, ax = plt.subplots(figsize=(5.5, 4), constrained_layout=True)
    for sel, name, color in ((w < -0.1 * u0, "strategy down (w < 0)", "#d62728"),
                             (w > 0.1 * u0, "strategy up (w > 0)", "#1f77b4")):
        if sel.any():
            ax.hist(up[sel], bins=40, range=(-1, 1), density=True, histtype="step", color=color, label=name)
    ax.set_xlabel("up $\\cdot$ p (orientation: +1 up, -1 down)")
    ax.set_ylabel("PDF")
    ax.legend(fontsize=8)
    ax.set_title("Fig. S4: orientation against the strategy's direction\nDeep DVM preset, tracked swimmers",
                 fontsize=9)
    return save(fig, out / "figS4_orientation.png")


# ---------------------------------------------------------------------------- the markdown page
def _run_time(meta: dict) -> str:
    """How long the simulations took: this call's wall time, or, where it reused complete runs of
    an earlier call (whose wall time is not known here), each batch's stepping time."""
    if not meta.get("reused"):
        return f"{meta['seconds']:.0f} s of simulation"
    steps = ", ".join(f"{name} {sec:.0f} s" for name, sec in meta.get("stepping_seconds", {}).items())
    return f"the runs of {', '.join(meta['reused'])} reused from an earlier call (stepping: {steps})"


def scale_section(data: dict, figure_dir: str) -> str:
    meta, rows = data["meta"], data["claims"]
    s = score(rows)
    lines = [f"## Scale `{meta['scale']}`", "",
             f"Tier 1 (the headline): {counts_text(s, 1)}. Tier 2: {counts_text(s, 2)}. Tier 3 (not scored): "
             f"{counts_text(s, 3)}. Run on {meta['device']} on {meta['date']} (commit {meta['commit']}), "
             f"{_run_time(meta)}; {meta['runs']}.", ""]
    for tier, name in TIERS.items():
        mine = [r for r in rows if r.get("tier", 2) == tier]
        lines += [f"### Tier {tier}: {name}", "", markdown_table(mine, figure_dir), ""]
        if tier == 3:
            lines += ["Not scored: " + "; ".join(f"`{r['id']}`, {UNSCORED_REASONS.get(r['id'], 'not scored')}"
                                                  for r in mine) + ".", ""]
    lines += ["### Claims that cannot hold together", "",
              "Derived from this card's shared set and grid; no parameter set meets all of each group:", ""]
    config = Config.from_stored(meta["config"])
    for c in ceilings(config):
        lines.append(f"- {', '.join(f'`{k}`' for k in c['claims'])}: {c['text']}")
    lines += ["", "### Figures", ""]
    for name in sorted({r["figure"] for r in rows if r["figure"]}):
        lines.append(f"![{name}]({figure_dir}/{name})")
        lines.append("")
    misses = [r for r in rows if r["verdict"] != HOLDS]
    by_id = {r["id"]: r for r in rows}
    if misses:
        lines += ["### The claims that do not hold", ""]
        for r in misses:
            note = NOTES.get(r["id"])
            note = note(meta["config"], by_id) if note else ""
            lines.append(f"- **`{r['id']}`** (tier {r.get('tier', 2)}, {r['verdict']}). "
                         f"The paper: \"{r['quote']}\" ({r['where']}). "
                         f"Measured: {r['ours']}; the tolerance is {r['tolerance']}." + (f" {note}" if note else ""))
        lines.append("")
    return "\n".join(lines)


def _shared(config: dict) -> Config:
    return Config.from_stored(config)


def _dead_band_afternoon(config: dict, rows: dict) -> str:
    cfg = _shared(config)
    st = paper_section(cfg)
    if cfg.strategy.kind != "paper" or st.form != "richards":
        return ""
    return (f"Richards' dead band: just below z_*(t) the afternoon's w is 0 until the dimming passes S < -R, "
            f"that is dI/dt < -(R + k_d) = -{(st.r + cfg.k_d) / cfg.k_d:.2f} k_d; until then the swimmer holds still "
            "(a strategy velocity of 0, not an ascent), and once past it it ascends at w_up (dive_rise_speeds).")


def _floating_at_low_pe(config: dict, rows: dict) -> str:
    cfg = _shared(config)
    from ..phase_figures import langevin

    tau_g = cfg.motility.tau_g or math.inf
    m = float(langevin(0.1 / (cfg.motility.u0 * tau_g)))
    return (f"At Pe = 0.1 the gyrotactic up-swimming is u0 <up.p> = {m:.3f} u0, and under this set's night "
            "(the strategy's own night-time velocity, fig5d_w_decreases) little else lifts a swimmer: one that dives "
            "below the depth the afternoon's ascent reaches stays below, so the low-Pe points sink from a small W "
            "instead of migrating (boundary_at_low_pe, deep_low_pe).")


def _surface_swarm(config: dict, rows: dict) -> str:
    cfg = _shared(config)
    from ..phase_figures import langevin

    w = next(w for name, _, w in PRESETS if name == "surface_accumulation")
    pe = next(pe for name, pe, _ in PRESETS if name == "surface_accumulation")
    tau_g = cfg.motility.tau_g or math.inf
    up = cfg.motility.u0 * float(langevin(pe / (cfg.motility.u0 * tau_g)))
    sw = cfg.swarm
    spread = math.sqrt(sw.phenotype_quantum * cfg.motility.u0 * w * cfg.w_up)
    return (f"The SA preset's swimmers (w_down = {w * cfg.w_up:.2g} u0, spread {spread:.2g} u0) dive above H slower "
            f"than their gyrotactic up-swimming lifts them ({up:.2f} u0 at Pe = {pe:g}): the swarm presses against the "
            "surface, with no peak at H.")


def _single_swimmer(config: dict, rows: dict) -> str:
    return ("The paper's Fig. 2 leaves the swimmer's W open; this card's single swimmers run at the W of "
            "conf/experiment/single_swimmer_dark.yaml (docs/calibration.md says which).")


#: Why a claim fails under the shared set, where the reason follows from the model or the set: each a
#: function of the card's config (and its rows by id), so that its numbers are this card's.
NOTES: dict = {
    "isolume_dive_rise": _dead_band_afternoon,
    "deep_low_pe": _floating_at_low_pe,
    "boundary_at_low_pe": _floating_at_low_pe,
    "boundary_low_pe_tau_g": _floating_at_low_pe,
    "sa_two_peaks": _surface_swarm,
    "sa_kurtosis": _surface_swarm,
    "sa_flat_between": _surface_swarm,
    "dark_exploration": _single_swimmer,
    "light_speed_bimodal": _single_swimmer,
    "night_w_zero": lambda config, rows: "See the claims that cannot hold together (night_w_zero, night_at_niche).",
    "isolume_zone": lambda config, rows: "See the claims that cannot hold together (isolume_zone, bottom_light).",
    "boundary_follows_floating_line": lambda config, rows: (
        "See the claims that cannot hold together (boundary_follows_floating_line, sinking_regime)."),
    "low_pe_insensitive": lambda config, rows: (
        "At the small scale the grid has one Pe below 1 (0.1), so the claim cannot be tested there; the paper scale "
        "has three." if sum(1 for r in rows.values() if r["id"] == "low_pe_insensitive" and "fewer" in r["ours"])
        else ""),
}


def write_markdown(docs: Path, parameter_text: str) -> Path:
    """docs/reproduction.md from every ``reproduction_SCALE.json`` in ``docs``."""
    parts = ["# The reproduction scorecard", "",
             "`python -m warp_dvm.reproduce --scale small|paper` runs every simulation the paper's claims need "
             "(three batched Simulations: the presets, the phase diagram, the single swimmers), measures each "
             "claim and gives its verdict. This page is written by `--docs docs`.", "", parameter_text, ""]
    for scale in ("paper", "small"):
        path = docs / f"reproduction_{scale}.json"
        if path.exists():
            parts.append(scale_section(json.loads(path.read_text()), f"figures/reproduction/{scale}"))
    out = docs / "reproduction.md"
    out.write_text("\n".join(parts).rstrip() + "\n")
    return out


def readme_summary(cards: dict) -> str:
    """The README's paragraph on how much of the paper is reproduced, from the cards of each scale
    (``{"small": card, "paper": card}``, as docs/reproduction_SCALE.json holds them), so that the
    README's counts are the cards' (tests/test_docs.py holds the README to this text)."""
    def counts(meta):
        one, two = meta["score"]["tiers"]["1"], meta["score"]["tiers"]["2"]
        return (f"tier 1 {one['holds']} of {one['total']}, tier 2 {two['holds']} hold, {two['partly']} partly "
                f"and {two['fails']} fail of {two['total']}")

    def minutes(meta):
        return round(meta.get("seconds_over_calls", meta["seconds"]) / 60)

    small, paper = cards["small"]["meta"], cards["paper"]["meta"]
    card = re.search(r"NVIDIA \w+", paper["device"]).group(0) if "NVIDIA" in paper["device"] else paper["device"]
    return ("How much of the paper it reproduces: `python -m warp_dvm.reproduce` measures the paper's claims "
            "on one shared parameter set, in tiers: tier 1 the headline (the four presets of Figs. 3 and 4 each "
            "in its own regime, the Deep DVM band periodic over at least H), tier 2 the substantive claims. "
            f"At the paper scale ({minutes(paper)} minutes on one {card}): {counts(paper)}; at the small scale "
            f"({minutes(small)} minutes on two CPU cores): {counts(small)}.")
