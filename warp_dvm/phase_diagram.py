"""The phase diagram over (Pe, W): the batched sweep, the aggregation in torch and Fig. 5.

    python -m warp_dvm.phase_diagram SWEEP_DIR [--points PHASE_SUMMARY.json ...]

reads every run under SWEEP_DIR (the ``run.zarr`` of each Hydra job of
``-m +sweep=phase_diagram``, or the one store of ``sweep.mode=batched``), stacks their n(z)
into one tensor, computes mu / Lz, alpha and the regime of every point in one pass, and
writes ``phase.zarr``, ``phase_summary.json`` and the panels of the paper's Fig. 5 into
SWEEP_DIR. ``--points`` adds points whose stores are elsewhere, from the
``phase_summary.json`` of their own aggregation: their mu / Lz and alpha join the diagram
(their n(z) and <up.p> are unknown, NaN).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import zarr

from .analysis import REGIMES, classify, depth_profile, profile_moments, window_mask
from .config import Config, ConfigError, first_difference
from .parameters import Replica
from .store import STORE_NAME, RunStore, StoreError, consolidate

log = logging.getLogger("warp_dvm")

#: What may differ between the runs of one phase diagram: the point and its seed.
POINT_KEYS = frozenset({"motility.pe", "motility.w", "run.seed"})


def grid_values(text) -> list[float]:
    """``"0.1,0.2"`` (the sweep's strings) or a list, as floats."""
    if isinstance(text, str):
        return [float(v) for v in text.split(",") if v.strip()]
    return [float(v) for v in text]


def sweep_grid(sweep: dict) -> dict:
    """The grid of ``sweep`` alone: {"pe": [...], "w": [...], "replicates": k}, as floats."""
    try:
        pes, ws = grid_values(sweep["pe"]), grid_values(sweep["w"])
    except (KeyError, ValueError) as err:
        raise ConfigError("sweep", f"needs the lists sweep.pe and sweep.w ({err})") from None
    replicates = int(sweep.get("replicates", 1))
    if replicates < 1:
        raise ConfigError("sweep.replicates", f"must be >= 1, got {replicates}")
    return {"pe": pes, "w": ws, "replicates": replicates}


def sweep_part(sweep: dict) -> tuple[int, int]:
    """(``sweep.parts``, ``sweep.part``): the grid is split into that many interleaved parts,
    and this run keeps the one numbered ``part`` (0-based)."""
    parts, part = int(sweep.get("parts", 1)), int(sweep.get("part", 0))
    if parts < 1:
        raise ConfigError("sweep.parts", f"must be >= 1, got {parts}")
    if not 0 <= part < parts:
        raise ConfigError("sweep.part", f"must lie in [0, sweep.parts = {parts}), got {part}")
    return parts, part


def sweep_replicas(config: Config, sweep: dict) -> list[Replica]:
    """The grid points of ``sweep`` (pe x w x replicates) as replicas, seeds run.seed + k.

    ``sweep.parts`` > 1 splits the grid into that many interleaved parts and keeps part
    ``sweep.part`` (0-based): one part per GPU, each in its own process.
    """
    grid = sweep_grid(sweep)
    pes, ws, replicates = grid["pe"], grid["w"], grid["replicates"]
    parts, part = sweep_part(sweep)
    grid = [Replica(pe, w, config.run.seed + k) for pe in pes for w in ws for k in range(replicates)]
    return grid[part::parts]


def run_batched_sweep(config: Config, sweep: dict, run_dir: Path, progress: bool = True, lock=None) -> dict:
    """Every grid point as a replica of one Simulation: one store with a replica dimension
    (``lock``: the run folder's, if the caller holds it)."""
    from .runner import run_experiment

    replicas = sweep_replicas(config, sweep)
    parts, part = sweep_part(sweep)
    log.info("batched sweep: %d replicas of %d swimmers", len(replicas), config.swarm.n)
    # the whole grid goes into the store, so that the aggregation can tell missing parts
    result = run_experiment(config, run_dir, replicas=replicas, progress=progress, lock=lock,
                            attrs={"sweep": {**sweep_grid(sweep), "parts": parts, "part": part}})
    if parts == 1:  # a part of the grid waits for python -m warp_dvm.phase_diagram
        phase = aggregate(run_dir)
        write_phase(phase, run_dir)
        make_phase_figures(phase, run_dir)
    return {"replicas": len(replicas), "store": str(result.store_path)}


# ---------------------------------------------------------------------------- aggregation
@dataclass
class PhaseData:
    """Every run of a sweep, one row per run (or replica)."""

    pe: np.ndarray
    w: np.ndarray
    seed: np.ndarray
    n_z: torch.Tensor  # (run, z) time-averaged C_h over the analysis window
    z: np.ndarray
    p_up: np.ndarray  # mean up.p over the window
    mu: np.ndarray
    alpha: np.ndarray
    regime: np.ndarray  # codes into REGIMES
    config: Config
    sources: list
    #: (pe, w) points of the sweep's grid with fewer runs than its replicates (empty when the
    #: grid is unknown: runs without the sweep's record), and the batched parts that hold them
    missing: list
    missing_parts: list
    grid_points: int | None  # (pe, w) points of the sweep's grid, if known

    def grid(self) -> tuple[np.ndarray, np.ndarray]:
        return np.unique(self.pe), np.unique(self.w)

    def regime_grid(self) -> np.ndarray:
        """(pe, w) regime codes of the replicate-averaged mu and alpha."""
        return classify(torch.as_tensor(self.on_grid(self.mu)), torch.as_tensor(self.on_grid(self.alpha)),
                        self.config.domain.lz, self.config.strategy.h, self.config.analysis).numpy()

    def on_grid(self, values: np.ndarray) -> np.ndarray:
        """(pe, w) array of ``values`` averaged over the replicates of each point (NaN if none)."""
        pes, ws = self.grid()
        out = np.full((len(pes), len(ws)), np.nan)
        for i, pe in enumerate(pes):
            for j, w in enumerate(ws):
                sel = (self.pe == pe) & (self.w == w)
                if sel.any():
                    out[i, j] = np.nanmean(values[sel])
        return out


def find_stores(sweep_dir: Path) -> list[Path]:
    sweep_dir = Path(sweep_dir)
    if (sweep_dir / STORE_NAME / "zarr.json").exists():
        return [sweep_dir / STORE_NAME]
    return sorted(p.parent for p in sweep_dir.glob(f"**/{STORE_NAME}/zarr.json"))


def _recorded_grid(sweep_dir: Path, stores: list[RunStore]) -> dict | None:
    """The grid the sweep asked for (with its ``parts``): from the batched stores' record, else
    from Hydra's multirun.yaml of a job sweep; None when neither is there, or several are."""
    records = [s.attrs["sweep"] for s in stores if "sweep" in s.attrs]
    if not records:
        multirun = sweep_dir / "multirun.yaml"
        if not multirun.exists():
            return None
        from omegaconf import OmegaConf

        recorded = OmegaConf.to_container(OmegaConf.load(multirun))
        params = recorded.get("hydra", {}).get("sweeper", {}).get("params") or {}
        # the grid is sweep.pe x sweep.w only where the sweeper's params still say so
        from_sweep = all("sweep." + k in str(params.get("motility." + k)) for k in ("pe", "w"))
        sweep = recorded.get("sweep")
        return sweep_grid(sweep) if from_sweep and isinstance(sweep, dict) else None
    grids = {json.dumps(sweep_grid(r), sort_keys=True) for r in records}
    if len(grids) > 1:  # e.g. a coarse sweep and its refinement side by side: no one grid to check
        log.info("%s: stores of %d sweep grids: their completeness is not checked", sweep_dir, len(grids))
        return None
    return {**sweep_grid(records[0]), "parts": max(int(r.get("parts", 1)) for r in records)}


def _missing(config: Config, grid: dict, pes: list, ws: list) -> tuple[list[tuple[float, float]], list[int]]:
    """The (pe, w) of ``grid`` with fewer runs among (pes, ws) than its replicates, and the
    parts of the grid (as ``sweep_replicas`` deals them out) that hold any of them."""
    def key(pe, w):
        return f"{float(pe):.6g}", f"{float(w):.6g}"

    found = Counter(key(pe, w) for pe, w in zip(pes, ws))
    missing = [(pe, w) for pe in grid["pe"] for w in grid["w"] if found[key(pe, w)] < grid["replicates"]]
    short = {key(pe, w) for pe, w in missing}
    parts = grid.get("parts", 1)
    if parts == 1:
        return missing, []
    holders = [k for k in range(parts) if any(
        key(r.pe, r.w) in short for r in sweep_replicas(config, {**grid, "parts": parts, "part": k}))]
    return missing, holders


def recorded_points(path: str | Path) -> list[dict]:
    """The points of a ``phase_summary.json`` (as :func:`main` writes it: a list of {pe, w, seed,
    mu_over_lz, alpha, regime}), or of a JSON object holding such a list under "points"."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise StoreError(f"{path}: cannot be read as JSON ({err})") from err
    points = data.get("points") if isinstance(data, dict) else data
    keys = {"pe", "w", "seed", "mu_over_lz", "alpha"}
    if not isinstance(points, list) or not all(isinstance(p, dict) and keys <= p.keys() for p in points):
        raise StoreError(f"{path}: not a list of points with {', '.join(sorted(keys))}")
    return points


def aggregate(sweep_dir: str | Path, recorded: list[str | Path] = ()) -> PhaseData:
    """Stack the n(z) of every run under ``sweep_dir`` and analyse them in one pass; add the
    points of the ``recorded`` phase summaries (see :func:`recorded_points`), whose n(z) and
    <up.p> are NaN. They are taken to be of the same model as the runs: nothing records more."""
    stores = find_stores(Path(sweep_dir))
    if not stores:
        raise StoreError(f"{sweep_dir}: no {STORE_NAME} found")
    profiles, pes, ws, seeds, p_up, sources = [], [], [], [], [], []
    config = None
    complete = []
    for path in stores:
        store = RunStore.open(path)
        if store.status != "complete":
            log.warning("%s: status %s, left out", path, store.status)
            continue
        complete.append(store)
        cfg = store.config
        if config is None:
            config, first = cfg, path
        elif (diff := first_difference(config.to_dict(), cfg.to_dict(), POINT_KEYS)) is not None:
            raise StoreError(f"{path}: {diff[0]} = {diff[2]!r}, but {diff[1]!r} in {first}: "
                             f"not one phase diagram")
        written = store.frames_written
        time = torch.as_tensor(store.read("time")[:written])
        a = cfg.analysis
        mask = window_mask(time, cfg.light.tau_day, a.window_start, a.window_end)
        c = torch.as_tensor(np.asarray(store.group["C_h"][..., :written, :], np.float64))
        up = np.asarray(store.group["p_up_mean"][..., :written], np.float64)
        if store.species:  # the phase diagram of a mixed swarm is the whole column's: its species pooled
            active = np.asarray(store.group["n_active"][..., :written], np.float64)
            c = c.sum(-3)
            up = (np.nan_to_num(up) * active).sum(-2) / np.maximum(active.sum(-2), 1)
        if store.batched:
            profiles.append(depth_profile(c, mask))
            pes += list(store.read("pe"))
            ws += list(store.read("w"))
            seeds += list(store.read("seed"))
            p_up += list(np.nanmean(up[:, mask.numpy()], axis=1))
            sources += [f"{path}#{r}" for r in range(c.shape[0])]
        else:
            profiles.append(depth_profile(c, mask)[None])
            pes.append(cfg.motility.pe)
            ws.append(cfg.motility.w)
            seeds.append(cfg.run.seed)
            p_up.append(float(np.nanmean(up[mask.numpy()])))
            sources.append(str(path))
    if not profiles:
        raise StoreError(f"{sweep_dir}: no complete {STORE_NAME}")
    extra = [(f"{path}#{k}", p) for path in recorded for k, p in enumerate(recorded_points(path))]
    pes += [float(p["pe"]) for _, p in extra]
    ws += [float(p["w"]) for _, p in extra]
    seeds += [int(p["seed"]) for _, p in extra]
    p_up += [math.nan] * len(extra)
    sources += [source for source, _ in extra]
    points = list(zip(pes, ws, seeds))
    if len(set(points)) < len(points):
        twice = next(p for p in points if points.count(p) > 1)
        raise StoreError(f"{sweep_dir}: the point Pe = {twice[0]:g}, W = {twice[1]:g} with seed {twice[2]} "
                         f"is there twice (runs of two sweeps?)")
    n_z = torch.cat(profiles)
    z = complete[0].read("z")
    mu, alpha = profile_moments(n_z, torch.as_tensor(z))
    if extra:
        lz = config.domain.lz
        n_z = torch.cat([n_z, torch.full((len(extra), n_z.shape[1]), math.nan, dtype=n_z.dtype)])
        mu = torch.cat([mu, torch.tensor([p["mu_over_lz"] * lz for _, p in extra], dtype=mu.dtype)])
        alpha = torch.cat([alpha, torch.tensor([p["alpha"] for _, p in extra], dtype=alpha.dtype)])
    codes = classify(mu, alpha, config.domain.lz, config.strategy.h, config.analysis)
    grid = _recorded_grid(Path(sweep_dir), complete)
    missing, missing_parts = _missing(config, grid, pes, ws) if grid else ([], [])
    return PhaseData(pe=np.asarray(pes, float), w=np.asarray(ws, float), seed=np.asarray(seeds, int), n_z=n_z,
                     z=z, p_up=np.asarray(p_up, float), mu=mu.numpy(), alpha=alpha.numpy(),
                     regime=codes.numpy(), config=config, sources=sources, missing=missing,
                     missing_parts=missing_parts, grid_points=len(grid["pe"]) * len(grid["w"]) if grid else None)


def missing_note(phase: PhaseData) -> str | None:
    """One line on what of the sweep's grid is not there, or None when all of it is."""
    if not phase.missing:
        return None
    parts = (f" (in part{'s' if len(phase.missing_parts) > 1 else ''} "
             f"{', '.join(map(str, phase.missing_parts))})") if phase.missing_parts else ""
    return (f"{len(phase.missing)} of the sweep's {phase.grid_points} (Pe, W) points have no complete "
            f"run{parts}; the diagram shows the {len(phase.pe)} runs found")


def write_phase(phase: PhaseData, out_dir: str | Path) -> Path:
    """``phase.zarr``: per run (pe, w, seed, mu/Lz, alpha, regime, n(z)) and the (pe, w) grid."""
    path = Path(out_dir) / "phase.zarr"
    g = zarr.open_group(str(path), mode="w")
    lz = phase.config.domain.lz
    runs = len(phase.pe)

    def put(name, values, dims, group=g):
        values = np.asarray(values)
        group.create_array(name, shape=values.shape, dtype=values.dtype, dimension_names=dims,
                           chunks=values.shape or None)[...] = values

    put("pe", phase.pe, ["run"])
    put("w", phase.w, ["run"])
    put("seed", phase.seed, ["run"])
    put("mu_over_lz", phase.mu / lz, ["run"])
    put("alpha", phase.alpha, ["run"])
    put("regime", phase.regime.astype(np.int32), ["run"])
    put("p_up_mean", phase.p_up, ["run"])
    put("n_z", phase.n_z.numpy(), ["run", "z"])
    put("z", phase.z, ["z"])
    pes, ws = phase.grid()
    gg = g.require_group("grid")
    put("pe", pes, ["pe"], gg)
    put("w", ws, ["w"], gg)
    put("mu_over_lz", phase.on_grid(phase.mu / lz), ["pe", "w"], gg)
    put("alpha", phase.on_grid(phase.alpha), ["pe", "w"], gg)
    put("regime", phase.regime_grid().astype(np.int32), ["pe", "w"], gg)
    g.attrs.update({"regimes": list(REGIMES), "runs": runs, "config": phase.config.to_dict(),
                    "sources": phase.sources, "missing_points": [list(p) for p in phase.missing],
                    "missing_parts": phase.missing_parts})
    consolidate(path)
    return path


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
    from .plugins import resolved_plugins

    if sharp and config.strategy.kind == "paper":
        config = config.replace(**{"strategy.l": 1e30, "strategy.r": 0.0})
    plugins = resolved_plugins(config)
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
    from .figures import days_text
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
    axes[1].plot([], [], "--", color="k", label=f"Eq. 3 at night, L = {cfg.strategy.l:g}")
    axes[1].plot([], [], ":", color="k", lw=1, label="L $\\gg$ k$_d$: W = 1 + $\\langle$up$\\cdot$p$\\rangle$ (paper)")
    axes[1].set_xlabel("Pe [dimensionless]")
    axes[1].set_ylabel("W at net w + u$_0$ $\\langle$up$\\cdot$p$\\rangle$ = 0 [dimensionless]")
    axes[1].set_ylim(0, 3)
    axes[1].set_title("(e) floating line", fontsize=9)
    axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    paths.append(save_figure(fig, out_dir / "phase_theory.png"))
    return paths


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m warp_dvm.phase_diagram", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sweep_dir", type=Path)
    parser.add_argument("--points", type=Path, action="append", default=[], metavar="PHASE_SUMMARY",
                        help="add the points of another aggregation's phase_summary.json (repeatable)")
    args = parser.parse_args(argv)
    from .warp_settings import configure_warp

    configure_warp()
    try:
        phase = aggregate(args.sweep_dir, args.points)
    except (StoreError, ConfigError) as err:
        print(f"warp_dvm: error: {err}", file=sys.stderr)
        return 1
    out = write_phase(phase, args.sweep_dir)
    figures = make_phase_figures(phase, args.sweep_dir)
    lz = phase.config.domain.lz
    summary = [{"pe": float(p), "w": float(w), "seed": int(s), "mu_over_lz": float(m / lz), "alpha": float(a),
                "regime": REGIMES[int(r)]} for p, w, s, m, a, r in
               zip(phase.pe, phase.w, phase.seed, phase.mu, phase.alpha, phase.regime)]
    (args.sweep_dir / "phase_summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(f"{len(summary)} runs -> {out}; figures {', '.join(str(f) for f in figures)}")
    if (note := missing_note(phase)) is not None:
        print(f"warp_dvm: warning: {note}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
