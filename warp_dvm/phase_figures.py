"""Fig. 5 of the paper from an aggregated sweep (:class:`~warp_dvm.phase_data.PhaseData`),
and the theory drawn on it: the gyrotactic alignment <up.p>(Pe) of the stationary law (the
Langevin function) and the floating line W(Pe) (paper Eq. 9), with the Sinking boundary measured
on the grid to compare it with.

The sweep and its aggregation (:mod:`warp_dvm.phase_diagram`) read stores and write
``phase.zarr``; this module only draws, from what they aggregated, so that a change to a panel
need not be read against the aggregation. The theory lines are also what the scorecard checks
the measured diagram against (``warp_dvm.scorecard``), and are importable from
:mod:`warp_dvm.phase_diagram` as well.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .analysis import REGIMES
from .config import Config
from .phase_data import PhaseData
from .resolve import resolve
from .strategies.paper import paper_section


# ---------------------------------------------------------------------------- theory
def langevin(lam):
    """<up.p> = coth(lambda) - 1/lambda of the stationary gyrotactic law (paper Fig. 5c)."""
    lam = np.asarray(lam, float)
    return np.where(lam > 1e-4, 1.0 / np.tanh(np.maximum(lam, 1e-4)) - 1.0 / np.maximum(lam, 1e-4), lam / 3.0)


def floating_w(pe, tau_g: float, config: Config, sharp: bool = False) -> np.ndarray:
    """The floating line W(Pe): net night-time w + u0 <up.p> = 0 just below the niche (paper Eq. 9).

    The night-time velocity w(W) is the strategy's own (``Strategy.night_velocity``, asked on a
    grid of W and interpolated; for Eq. 3 it is linear in W), with <up.p> = coth(lambda) -
    1/lambda, lambda = Pe sigma / (u0 tau_G). ``sharp``: the paper's limit L >> k_d + |R| of Eq. 3
    (tanh A1 = tanh A2 = 0), where W = 1 + 2 u0 <up.p> / w_up; other strategies have no such limit.
    NaN where no W in [0, 5] floats.
    """
    if sharp and config.strategy.kind == "paper":
        config = config.replace(**{"strategy.params.l": 1e30, "strategy.params.r": 0.0})
    plugins = resolve(config)
    ws = np.linspace(0.0, 5.0, 2001)
    night = np.array([plugins.strategy.night_velocity(config, plugins.strategy_params, w * config.w_up)
                      for w in ws])
    lam = np.asarray(pe, float) / (config.motility.u0 * tau_g)
    need = -config.motility.u0 * langevin(lam)  # the night velocity that cancels the upswimming
    order = np.argsort(night)  # night(W) decreases with W for every built-in strategy
    inside = (need >= night.min()) & (need <= night.max())
    return np.where(inside, np.interp(need, night[order], ws[order]), np.nan)


def sinking_boundary(phase: PhaseData) -> tuple[np.ndarray, np.ndarray]:
    """Per Pe, the W midway between the last non-Sinking and the first Sinking grid point."""
    pes, ws = phase.grid()
    regime_g = phase.regime_grid()
    xs, ys = [], []
    for i, pe in enumerate(pes):
        sinking = np.flatnonzero(regime_g[i] == REGIMES.index("sinking"))
        if len(sinking):
            j = sinking[0]
            xs.append(pe)
            ys.append(ws[j] if j == 0 else 0.5 * (ws[j] + ws[j - 1]))
    return np.asarray(xs), np.asarray(ys)


# ---------------------------------------------------------------------------- figures
def phase_label(phase: PhaseData) -> str:
    """What sweep a figure shows: its runs, their N, box, days and scale, and what is missing."""
    from .figures import days_text  # matplotlib (the figures module) loads only where a figure is drawn

    cfg = phase.config
    days = cfg.n_steps * cfg.run.dt / cfg.light.tau_day
    scale = f", {cfg.run.scale} scale" if cfg.run.scale in ("paper", "small") else ""
    pes, ws = phase.grid()
    head = (f"Phase diagram, {len(phase.pe)} runs on {len(pes)} Pe x {len(ws)} W{scale}: "
            f"N = {cfg.swarm.n} in {cfg.domain.lx:g} x {cfg.domain.ly:g} x {cfg.domain.lz:g} $\\sigma^3$, "
            f"{days_text(days)}, dt = {cfg.run.dt:g}")
    if phase.missing:
        head += f" ({len(phase.missing)} of the sweep's {phase.grid_points} points missing)"
    return head


def make_phase_figures(phase: PhaseData, out_dir: str | Path) -> list[Path]:
    from .figures import plt, save_figure  # pyplot on the Agg backend

    out_dir = Path(out_dir)
    cfg = phase.config
    pes, ws = phase.grid()
    mu_g = phase.on_grid(phase.mu / cfg.domain.lz)
    alpha_g = phase.on_grid(phase.alpha)
    regime_g = phase.regime_grid()
    log_pe = np.log10(pes)
    # interpolated maps (the paper interpolates between its simulations): bilinear on a fine grid
    smooth = len(pes) > 1 and len(ws) > 1
    fine_x = np.linspace(log_pe.min(), log_pe.max(), 200) if smooth else log_pe
    fine_y = np.linspace(ws.min(), ws.max(), 200) if smooth else ws

    def interp(values):
        if not smooth:
            return values
        filled = np.where(np.isnan(values), np.nanmean(values), values)
        rows = np.array([np.interp(fine_y, ws, filled[i]) for i in range(len(pes))])
        return np.array([np.interp(fine_x, log_pe, rows[:, j]) for j in range(len(fine_y))]).T

    paths = []
    title = phase_label(phase)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.9), constrained_layout=True)
    fig.suptitle(title, fontsize=9)
    colors = ["#1f77b4", "#e0b000", "#2ca02c", "#d62728", "#aaaaaa"]
    for ax, values, label, cmap in ((axes[0], mu_g, "$\\mu / L_z$", "coolwarm"),
                                    (axes[1], alpha_g, "excess kurtosis $\\alpha$", "viridis")):
        v = interp(values)
        vmin, vmax = (0, max(0.6, np.nanmax(values))) if "mu" in label else (
            max(-2, np.nanmin(values)), min(20, np.nanmax(values)))
        mesh = ax.pcolormesh(fine_x, fine_y, v.T, shading="nearest", cmap=cmap, vmin=vmin, vmax=vmax)
        fig.colorbar(mesh, ax=ax, label=label)
        # regime boundaries: the edges between grid cells of different regimes
        if smooth:
            ax.contour(log_pe, ws, regime_g.T.astype(float), levels=np.arange(0.5, len(REGIMES)), colors="k",
                       linewidths=0.8)
        for code, name in enumerate(REGIMES):
            sel = regime_g == code
            if sel.any():
                ii, jj = np.nonzero(sel)
                # not clipped: the grid's corner points sit on the panel's edges
                ax.scatter(log_pe[ii], ws[jj], s=14, color=colors[code], edgecolor="k", linewidth=0.3,
                           label=name.replace("_", " "), clip_on=False, zorder=3)
        ax.set_xlabel("log$_{10}$ Pe [Pe = u$_0$ / (D$_R$ $\\sigma$), dimensionless]")
        ax.set_ylabel("W = w$_{down}$ / w$_{up}$ [dimensionless]")
    # the regimes' legend below the panels, where it hides no grid point
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels), fontsize=8, frameon=False)
    axes[0].set_title("(a) swarm centre of mass", fontsize=9)
    axes[1].set_title("(b) shape of n(z)", fontsize=9)
    paths.append(save_figure(fig, out_dir / "phase_diagram.png"))

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), constrained_layout=True)
    fig.suptitle(title, fontsize=9)
    pe_line = np.logspace(-2, 3, 300)
    taus = {0.01: "#1f77b4", 0.1: "#888888", 1.0: "#e377c2", 10.0: "#2ca02c"}
    for tau_g, color in taus.items():
        axes[0].semilogx(pe_line, langevin(pe_line / (cfg.motility.u0 * tau_g)), color=color,
                         label=f"$\\tau_G$ = {tau_g:g}")
        axes[1].semilogx(pe_line, floating_w(pe_line, tau_g, cfg), "--", color=color, label=f"$\\tau_G$ = {tau_g:g}")
        axes[1].semilogx(pe_line, floating_w(pe_line, tau_g, cfg, sharp=True), ":", color=color, lw=1)
    per_pe = [np.nanmean(phase.p_up[phase.pe == pe]) for pe in pes]
    tau_run = cfg.motility.tau_g if cfg.motility.tau_g is not None else float("inf")
    axes[0].semilogx(pes, per_pe, "o", color="k", label=f"simulation ($\\tau_G$ = {tau_run:g})")
    axes[0].set_xlabel("Pe [dimensionless]")
    axes[0].set_ylabel("$\\langle$ up $\\cdot$ p $\\rangle$ [dimensionless]")
    axes[0].set_title("(c) gyrotactic alignment", fontsize=9)
    axes[0].legend(fontsize=7)
    bx, by = sinking_boundary(phase)
    if len(bx):
        axes[1].semilogx(bx, by, "o:", color="#e377c2", label="measured Sinking boundary")
    axes[1].plot([], [], "--", color="k", label=f"Eq. 3 at night, L = {paper_section(cfg).l:g}")
    axes[1].plot([], [], ":", color="k", lw=1, label="L $\\gg$ k$_d$: W = 1 + $\\langle$up$\\cdot$p$\\rangle$ (paper)")
    axes[1].set_xlabel("Pe [dimensionless]")
    axes[1].set_ylabel("W at net w + u$_0$ $\\langle$up$\\cdot$p$\\rangle$ = 0 [dimensionless]")
    axes[1].set_ylim(0, 3)
    axes[1].set_title("(e) floating line", fontsize=9)
    axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    paths.append(save_figure(fig, out_dir / "phase_theory.png"))
    return paths
