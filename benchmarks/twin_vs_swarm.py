"""The continuum twin against the swarm: the four presets and a 7 x 8 (Pe, W) grid, with excluded
volume off (the twin's dilute limit) and on (what WCA changes), under one shared set.

    python benchmarks/twin_vs_swarm.py swarm --device cuda --out DIR [--n 10000] [key=value ...]
    python benchmarks/twin_vs_swarm.py twin --out DIR [key=value ...]
    python benchmarks/twin_vs_swarm.py compare SWARM_DIR TWIN_DIR --out DIR

``swarm`` and ``twin`` write ``points.json`` (each point's mu / Lz, alpha, regime, share lost and
n(z)) and ``presets.npz`` (the presets' C_h(z, t)); ``compare`` writes ``comparison.json`` (the L1
distance of n(z), the differences of mu / Lz and alpha, the share of grid points in the same
regime), ``comparison.md`` (the tables) and the figures of C_h side by side.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from warp_dvm.config import Config  # noqa: E402
from warp_dvm.parameters import Replica  # noqa: E402
from warp_dvm.scorecard.runs import PRESETS, box_for  # noqa: E402

GRID_PE = (0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0)
GRID_W = (0.1, 0.2, 0.35, 0.5, 0.8, 1.0, 1.2, 1.5)
#: Seconds of simulated time between the frames kept (tau_G).
FRAME_TAU = 10.0


def points() -> list[tuple[str, float, float, bool]]:
    """(name, Pe, W, WCA on): the presets with WCA off and on, the grid with WCA off."""
    out = [(name, pe, w, wca) for wca in (False, True) for name, pe, w in PRESETS]
    return out + [(f"pe={pe:g},w={w:g}", pe, w, False) for pe in GRID_PE for w in GRID_W]


def base_config(n: int, device: str, overrides: list[str]) -> Config:
    from warp_dvm.command_line import parse_overrides

    cfg = Config().replace(**{"run.device": device, **parse_overrides(overrides)})
    lx, ly = box_for(cfg, n)
    every = int(round(FRAME_TAU / cfg.run.dt))
    return cfg.replace(**{"swarm.n": n, "domain.lx": lx, "domain.ly": ly, "output.every": every,
                          "output.tracks": 0, "output.figures": False})


def run_swarm(cfg: Config) -> dict:
    """Every point as a replica: WCA on and off are two batches (the force is a batch's)."""
    import torch

    from warp_dvm.analysis import profile_of, summarize, window_mask
    from warp_dvm.simulation import Simulation

    results = {}
    for wca in (False, True):
        mine = [p for p in points() if p[3] == wca]
        base = cfg.replace(**{"interaction.enabled": wca})
        replicas = [Replica(pe, w, base.run.seed) for _, pe, w, _ in mine]
        sim = Simulation(base, replicas)
        began = time.monotonic()
        parts = [sim.frames()]
        while sim.step < base.n_steps:
            sim.advance(min(base.output.every * 64, base.n_steps - sim.step))
            parts.append(sim.frames())
        from warp_dvm.observers import Frames

        f = Frames.concatenate(parts)
        seconds = time.monotonic() - began
        t = f.step * base.run.dt
        c_h = f.c_h(base.domain.lx, base.domain.ly, base.domain.lz)
        edges = np.linspace(0.0, base.domain.lz, base.output.bins + 1)
        z = 0.5 * (edges[1:] + edges[:-1])
        configs = sim.parameters.replica_configs
        summaries = summarize(base, t, z, c_h, f.p_up_mean, f.n_active, configs)
        for k, ((name, pe, w, _), s, own) in enumerate(zip(mine, summaries, configs)):
            a = own.analysis
            mask = window_mask(torch.as_tensor(t), own.light.tau_day, a.window_start, a.window_end)
            n_z = profile_of(own, torch.as_tensor(c_h[k], dtype=torch.float64), mask,
                             torch.as_tensor(f.n_active[k])).numpy()
            results[(name, wca)] = {"name": name, "pe": pe, "w": w, "wca": wca, "mu_over_lz": s.mu_over_lz,
                                    "alpha": s.alpha, "regime": s.regime,
                                    "lost": 1.0 - f.n_active[k, -1] / base.swarm.n,
                                    "n_z": n_z.tolist(), "c_h": c_h[k] if name in dict((p[0], 1) for p in PRESETS)
                                    else None, "seconds": seconds}
        results[("_time", wca)] = t
    return results


def run_twin(cfg: Config) -> dict:
    """The same points by the twin (WCA has no continuum form: the twin's point is the same
    with WCA on or off)."""
    import torch

    from warp_dvm.analysis import REGIMES, classify, profile_moments, profile_of, window_mask
    from warp_dvm.continuum.runner import solve_configs

    mine = points()
    configs = [cfg.replace(**{"motility.pe": pe, "motility.w": w}) for _, pe, w, _ in mine]
    began = time.monotonic()
    co, frames = solve_configs(configs)
    seconds = time.monotonic() - began
    t = frames.time.double().numpy()
    n, area = cfg.swarm.n, cfg.domain.lx * cfg.domain.ly
    c_all = (frames.density.double() * n / area).numpy()
    active = (frames.in_column.double() * n).numpy()
    z = frames.z.double().numpy()
    results = {}
    for k, ((name, pe, w, wca), own) in enumerate(zip(mine, configs)):
        a = own.analysis
        mask = window_mask(torch.as_tensor(t), own.light.tau_day, a.window_start, a.window_end)
        n_z = profile_of(own, torch.as_tensor(c_all[k]), mask, torch.as_tensor(active[k]))
        mu, alpha = profile_moments(n_z[None], torch.as_tensor(z))
        code = classify(mu, alpha, own.domain.lz, own.strategy.h, own.analysis)
        results[(name, wca)] = {"name": name, "pe": pe, "w": w, "wca": wca,
                                "mu_over_lz": float(mu[0] / own.domain.lz), "alpha": float(alpha[0]),
                                "regime": REGIMES[int(code[0])], "lost": 1.0 - active[k, -1] / n,
                                "n_z": n_z.numpy().tolist(), "c_h": c_all[k] if name in dict((p[0], 1) for p in PRESETS)
                                else None, "seconds": seconds}
    results[("_time", False)] = results[("_time", True)] = t
    return results


def write(results: dict, out: Path, cfg: Config) -> None:
    out.mkdir(parents=True, exist_ok=True)
    rows = [{k: v for k, v in r.items() if k != "c_h"} for key, r in results.items() if key[0] != "_time"]
    (out / "points.json").write_text(json.dumps({"config": cfg.to_dict(), "points": rows}) + "\n")
    arrays = {f"{name}__{'wca' if wca else 'ideal'}": r["c_h"] for (name, wca), r in results.items()
              if name != "_time" and r["c_h"] is not None}
    arrays.update({f"time__{'wca' if wca else 'ideal'}": t for (name, wca), t in results.items() if name == "_time"})
    np.savez_compressed(out / "presets.npz", **arrays)


def compare(swarm_dir: Path, twin_dir: Path, out: Path) -> dict:
    """L1 of n(z), mu / Lz and alpha differences at the presets; the share of grid points in the
    same regime; figures of C_h side by side."""
    sw = {(p["name"], p["wca"]): p for p in json.loads((swarm_dir / "points.json").read_text())["points"]}
    tw = {(p["name"], p["wca"]): p for p in json.loads((twin_dir / "points.json").read_text())["points"]}
    cfg = Config.from_dict(json.loads((swarm_dir / "points.json").read_text())["config"])
    table = []
    for key, s in sw.items():
        t = tw[key]
        a, b = np.asarray(s["n_z"]) / np.sum(s["n_z"]), np.asarray(t["n_z"]) / np.sum(t["n_z"])
        dz, h = cfg.domain.lz / a.size, cfg.strategy.h
        near_h = np.abs((np.arange(a.size) + 0.5) * dz - h) < 2 * dz
        just_below = near_h & (np.arange(a.size) * dz >= h)
        diff = np.abs(a - b)
        table.append({"name": s["name"], "pe": s["pe"], "w": s["w"], "wca": s["wca"], "l1": float(diff.sum()),
                      # the layer at H: the swarm's straddles the jump of w there, the twin's sits on it
                      "l1_near_h": float(diff[near_h].sum()), "l1_away_from_h": float(diff[~near_h].sum()),
                      "below_h_swarm": float(a[just_below].sum()), "below_h_twin": float(b[just_below].sum()),
                      "mu_swarm": s["mu_over_lz"], "mu_twin": t["mu_over_lz"], "alpha_swarm": s["alpha"],
                      "alpha_twin": t["alpha"], "regime_swarm": s["regime"], "regime_twin": t["regime"],
                      "lost_swarm": s["lost"], "lost_twin": t["lost"]})
    grid = [r for r in table if not r["wca"] and "=" in r["name"]]
    same = float(np.mean([r["regime_swarm"] == r["regime_twin"] for r in grid]))
    meta = {"grid_same_regime": same, "grid_points": len(grid),
            "grid_same_count": int(sum(r["regime_swarm"] == r["regime_twin"] for r in grid)),
            "swarm": str(swarm_dir), "twin": str(twin_dir)}
    summary = {"meta": meta, "results": table}
    out.mkdir(parents=True, exist_ok=True)
    (out / "comparison.json").write_text(json.dumps(summary, indent=1) + "\n")
    lines = ["| preset | WCA | L1 of n(z) | mu/Lz swarm | mu/Lz twin | alpha swarm | alpha twin | regime swarm | "
             "regime twin |", "|" + " --- |" * 9]
    for r in table:
        if "=" not in r["name"]:
            lines.append(f"| {r['name']} | {'on' if r['wca'] else 'off'} | {r['l1']:.3f} | {r['mu_swarm']:.3f} | "
                         f"{r['mu_twin']:.3f} | {r['alpha_swarm']:.2f} | {r['alpha_twin']:.2f} | {r['regime_swarm']} | "
                         f"{r['regime_twin']} |")
    lines += ["", f"Grid (WCA off): the same regime at {sum(r['regime_swarm'] == r['regime_twin'] for r in grid)} of "
                  f"{len(grid)} points ({100 * same:.0f} %)."]
    differ = [r for r in grid if r["regime_swarm"] != r["regime_twin"]]
    if differ:
        lines += ["", "| Pe | W | swarm | twin | mu/Lz swarm, twin | alpha swarm, twin |", "|" + " --- |" * 6]
        lines += [f"| {r['pe']:g} | {r['w']:g} | {r['regime_swarm']} | {r['regime_twin']} | {r['mu_swarm']:.3f}, "
                  f"{r['mu_twin']:.3f} | {r['alpha_swarm']:.2f}, {r['alpha_twin']:.2f} |" for r in differ]
    (out / "comparison.md").write_text("\n".join(lines) + "\n")
    _figure(swarm_dir, twin_dir, cfg, out)
    return summary


def _figure(swarm_dir: Path, twin_dir: Path, cfg: Config, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from warp_dvm.figures import save_figure

    s, t = np.load(swarm_dir / "presets.npz"), np.load(twin_dir / "presets.npz")
    h, lz = cfg.strategy.h, cfg.domain.lz
    fig, axes = plt.subplots(4, 2, figsize=(11, 10), sharex=True, sharey=True, constrained_layout=True)
    for row, (name, pe, w) in enumerate(PRESETS):
        # one colour scale a row, four decades below the row's largest C_h: the twin's densities
        # fall smoothly to 1e-40, which a scale from its smallest positive value would paint
        vmax = max(float(s[f"{name}__ideal"].max()), float(t[f"{name}__ideal"].max()))
        norm = matplotlib.colors.LogNorm(vmin=vmax * 1e-4, vmax=vmax)
        for col, (data, who) in enumerate(((s, "swarm"), (t, "twin"))):
            c = data[f"{name}__ideal"]
            time = data["time__ideal"] / cfg.light.tau_day
            ax = axes[row, col]
            mesh = ax.pcolormesh(time, (np.arange(c.shape[1]) + 0.5) * lz / c.shape[1] / h,
                                 np.ma.masked_less(c.T, vmax * 1e-4), shading="nearest", norm=norm)
            ax.set_ylim(lz / h / 2, 0)
            ax.set_title(f"{name}, Pe = {pe:g}, W = {w:g}: {who}", fontsize=9)
        fig.colorbar(mesh, ax=axes[row], label="C_h [1/sigma^3]", shrink=0.9)
    for ax in axes[-1]:
        ax.set_xlabel("t / tau_day")
    for ax in axes[:, 0]:
        ax.set_ylabel("z / H")
    fig.suptitle("C_h(z, t), WCA off: the swarm (left) and the continuum twin (right)", fontsize=10)
    return save_figure(fig, out / "twin_vs_swarm_presets.png")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=("swarm", "twin", "compare"))
    ap.add_argument("dirs", nargs="*", help="compare: SWARM_DIR TWIN_DIR; swarm, twin: key=value overrides")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--device", default="auto")
    ap.add_argument("--n", type=int, default=10_000, help="swimmers per point (the box keeps the areal density)")
    args = ap.parse_intermixed_args(argv)
    if args.what == "compare":
        summary = compare(Path(args.dirs[0]), Path(args.dirs[1]), args.out)
        print((args.out / "comparison.md").read_text())
        print(f"grid: same regime at {100 * summary['meta']['grid_same_regime']:.0f} %")
        return 0
    from warp_dvm.warp_settings import configure_warp

    configure_warp()
    cfg = base_config(args.n, args.device, args.dirs)
    began = time.monotonic()
    results = run_swarm(cfg) if args.what == "swarm" else run_twin(cfg)
    write(results, args.out, cfg)
    print(f"{args.what}: {len(points())} points in {time.monotonic() - began:.0f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
