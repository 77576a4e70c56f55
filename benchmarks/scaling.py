"""Throughput and memory of the full model against N, in two layouts, plus engine variants.

    python benchmarks/scaling.py [--device cuda] [--sizes 1e3,1e4,...] [--variants] [--batch]
                                 [--out DIR] [--quick]

The case measured is the full model (light, strategy, gyrotaxis, rotational noise, WCA, the
surface and the open bottom) with on-device histograms every 100 steps, in float32, at the
deep_dvm parameters (Pe = 10, W = 0.8) and the calibrated dt = 0.002. Two layouts:

- ``layer``: swimmers crowded in a thin layer at H (6.25 per sigma^2, initial sd 5 sigma,
  number density ~0.5 / sigma^3 at its centre);
- ``spread``: the same swarm spread uniformly through the column.

Timing: ``wp.synchronize()`` around the timed region, after a warm-up that compiles the
kernels and captures the graph of every group length (``Simulation.prepare_graphs``), a
one-time cost of a run that would otherwise fall in the first windows timed. Writes
``scaling.json`` (and the variants) to --out.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import platform
import subprocess
import sys
import time
from pathlib import Path

import warp as wp
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from warp_dvm import Config, Replica, Simulation  # noqa: E402
from warp_dvm.phase_diagram import sweep_replicas  # noqa: E402

AREAL_DENSITY = 6.25  # swimmers per sigma^2, as the paper scale (10^4 on 40 x 40)
LAYER_SD = 5.0  # sigma


#: The model of every case, written out rather than taken from the config's defaults, so that the
#: benchmark times the same physics whatever the calibration chooses, and results of different
#: commits stay comparable.
CASE_MODEL = {"light": {"tau_day": 1500.0, "k_d": None, "i_star": 0.85},
              "strategy": {"h": 400.0, "target": "niche_floor",
                           "params": {"l": 0.00125, "r": 0.0, "branch": "target", "surface": "clamp"}},
              "swarm": {"phenotype": "poisson", "phenotype_quantum": 1.0}}


def case_config(n: int, layout: str, device: str, **perf) -> Config:
    side = math.sqrt(n / AREAL_DENSITY)
    side = max(side, 8.0)
    return Config.from_dict({
        **CASE_MODEL,
        "swarm": {**CASE_MODEL["swarm"], "n": n, "initial": "layer" if layout == "layer" else "uniform",
                  "layer_width": LAYER_SD / 400.0},
        "domain": {"lx": side, "ly": side, "lz": 4000.0},
        "motility": {"pe": 10.0, "w": 0.8},
        "run": {"dt": 0.002, "device": device},
        "output": {"every": 100, "bins": 400, "tracks": 16},
        "performance": perf,
    })


def phase_grid_replicas() -> list[Replica]:
    """The phase diagram's 120 (Pe, W) points (conf/sweep/phase_diagram.yaml), one replica each."""
    sweep = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "sweep" / "phase_diagram.yaml").sweep)
    return sweep_replicas(Config(), sweep)


def parse_settings(text: str) -> dict:
    """Engine settings from the command line, "skin=0.3,budget_cap=3" -> {"skin": 0.3, "budget_cap": 3.0}."""
    return {k: float(v) for k, v in (kv.split("=") for kv in text.split(",") if kv)}


#: engine variants by name: ``default``, ``no_graph``, ``no_sort``, or ``<setting>_<value>`` of
#: the settings below (``skin_0.3``, ``cap_1.5``, ``sort_200``, ``graph_200``)
VARIANT_SETTINGS = {"skin": ("skin", float), "cap": ("budget_cap", float), "sort": ("sort_every", int),
                    "graph": ("graph_steps", int)}


def variant_settings(name: str) -> dict:
    """The performance settings of the engine variant ``name`` (see VARIANT_SETTINGS)."""
    fixed = {"default": {}, "no_graph": {"graph_steps": 0}, "no_sort": {"sort_every": 0}}
    if name in fixed:
        return fixed[name]
    prefix, _, value = name.rpartition("_")
    if prefix not in VARIANT_SETTINGS:
        raise SystemExit(f"unknown variant {name!r}: default, no_graph, no_sort or "
                         f"{'|'.join(VARIANT_SETTINGS)}_<value>")
    key, kind = VARIANT_SETTINGS[prefix]
    return {key: kind(value)}


def used_memory(device: str) -> int:
    if device.startswith("cuda"):
        wp.synchronize_device(device)
        return int(wp.get_mempool_used_mem_current(device))
    return 0


def measure(cfg: Config, device: str, replicas=None, target_seconds: float = 1.5, min_steps: int = 200,
            max_steps: int = 20000, fixed_steps: int | None = None) -> dict:
    """Rate of one case: a fresh Simulation, a warm-up, then a timed run of about
    ``target_seconds``, or of exactly ``fixed_steps`` steps (rounded to whole output frames).

    The layer spreads as it runs (its mean list length at N = 10^4 falls from 4.3 at step 300 to
    2.9 at step 3000 and 0.9 at 12000), so a window of fixed seconds times a thinner layer at
    small N, where steps are fast, than at large N. ``fixed_steps`` times every N over the same
    steps of the same physics; ``mean_list`` says how crowded the swarm was at the window's end.
    """
    gc.collect()
    base = used_memory(device)
    t0 = time.perf_counter()
    sim = Simulation(cfg, replicas)
    setup = time.perf_counter() - t0
    graph = max(cfg.performance.graph_steps, 1)
    sim.advance(2 * max(graph, cfg.output.every))  # compile, capture, first rebuilds
    prepared = sim.prepare_graphs()  # the graphs of the group lengths not met yet, outside the timing
    wp.synchronize_device(sim.device)
    # size the timed run from a short probe
    t = time.perf_counter()
    sim.advance(max(graph, cfg.output.every))
    wp.synchronize_device(sim.device)
    probe = (time.perf_counter() - t) / max(graph, cfg.output.every)
    steps = fixed_steps or int(min(max_steps, max(min_steps, target_seconds / max(probe, 1e-9))))
    steps = max(cfg.output.every, steps // cfg.output.every * cfg.output.every)
    rebuilds0 = sim.rebuild_count()
    wp.synchronize_device(sim.device)
    t = time.perf_counter()
    sim.advance(steps)
    wp.synchronize_device(sim.device)
    elapsed = time.perf_counter() - t
    rebuilds = sim.rebuild_count() - rebuilds0
    sim.frames()
    mem = used_memory(device) - base
    n = sim.n_slots
    stats = sim.engine_statistics()
    out = {"n": n, "steps": steps, "seconds": elapsed, "steps_per_s": steps / elapsed,
           "particle_steps_per_s": n * steps / elapsed, "steps_per_rebuild": steps / max(rebuilds, 1),
           "memory_bytes": mem or sim.memory_bytes(), "memory_per_swimmer": (mem or sim.memory_bytes()) / n,
           "setup_seconds": setup, "neighbour_capacity": sim.neighbour_capacity,
           "graphs": stats["graphs"], "graphs_prepared": prepared, "mean_list": stats["mean_list"],
           "fast_share": stats["fast_swimmers"] / n,
           "first_step": sim.step - steps}
    del sim
    gc.collect()
    return out


def describe_device(device: str) -> str:
    if device.startswith("cuda"):
        return wp.get_device(device).name
    return platform.processor() or platform.machine()


def git_commit() -> str:
    try:
        return subprocess.check_output(["git", "rev-parse", "--short", "HEAD"], text=True,
                                       cwd=Path(__file__).parent).strip()
    except Exception:  # noqa: BLE001 - the commit is informative only
        return "unknown"


#: The memory-bandwidth floor with one grid rebuild per step, one H100 (particle-steps/s).
BANDWIDTH_FLOOR_H100 = 2e10


#: What the plot draws: (kind, layout, marker, colour, label).
PLOTTED = (("scaling", "layer", "o", "C0", "layer"), ("scaling", "spread", "s", "C1", "spread"),
           ("batch", "layer", "^", "C2", "120 replicas in one batch (N: all their swimmers)"))
OVERLAY_MARKERS = "*PXDv<>"


def load_results(spec: str) -> tuple[dict, list[dict]]:
    """The meta and the results of a ``scaling.json``, or of results held inside another file:
    ``PATH#key#key`` (e.g.
    ``benchmarks/results/2026-12-14_h100_4c54c86_variants.json#runs#seconds_0.5/morton_u2``)."""
    path, *keys = str(spec).split("#")
    data = json.loads(Path(path).read_text())
    meta = data.get("meta", {})
    for key in keys:
        data = data[key]
        meta = data.get("meta", meta) if isinstance(data, dict) else meta
    rows = data["results"] if isinstance(data, dict) else data  # or a bare list of results
    return meta, [r for r in rows if "error" not in r]


def plot(results_path: Path | str, out: Path, overlays: tuple[str, ...] = ()) -> Path:
    """Log-log particle-steps/s and bytes per swimmer against N, with the bandwidth floor; each
    overlay (``SPEC@LABEL``, SPEC as for ``load_results``) drawn as markers of its own
    (``OVERLAY_MARKERS``: a star, then a plus, a cross, ...) over the lines, e.g. the sizes a
    later commit was timed at."""
    from warp_dvm.figures import plt, save_figure  # pyplot on the Agg backend

    meta, rows = load_results(results_path)
    # a file of several runs may name its commit only per run, or not at all
    commit = meta.get("commit") or str(results_path).split("#")[-1]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 5), layout="constrained")

    def draw(results, source, overlay_marker=None, **kw):
        """The sizes of a sweep joined by lines, or an overlay's as markers alone."""
        for kind, layout, marker, colour, name in PLOTTED:
            sel = sorted((r for r in results if r.get("kind") == kind and r["layout"] == layout),
                         key=lambda r: r["n"])
            if sel:
                n = [r["n"] for r in sel]
                style = overlay_marker or (marker + "-" if kind == "scaling" else marker)
                for axis, key in ((ax, "particle_steps_per_s"), (bx, "memory_per_swimmer")):
                    axis.loglog(n, [r[key] for r in sel], style, color=colour, label=f"{name}, {source}", **kw)

    draw(rows, commit)
    for k, spec in enumerate(overlays):
        spec, _, tag = spec.partition("@")
        draw(load_results(spec)[1], tag or spec, OVERLAY_MARKERS[k % len(OVERLAY_MARKERS)], markersize=10,
             markeredgecolor="k", markeredgewidth=0.5)
    ax.axhline(BANDWIDTH_FLOOR_H100, color="k", ls="--", lw=1, label="bandwidth floor, one grid rebuild a step (H100)")
    ax.axhline(1e10, color="#d62728", ls=":", lw=1, label="target at N = 10^6")
    ax.set_xlabel("N")
    ax.set_ylabel("particle-steps / s")
    ax.set_title(f"{meta.get('card', '')}; the lines: {commit}, {meta.get('date', '')}", fontsize=9)
    bx.set_xlabel("N")
    bx.set_ylabel("device memory per swimmer [bytes]")
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncol=2, fontsize=7)
    Path(out).mkdir(parents=True, exist_ok=True)
    return save_figure(fig, Path(out) / "scaling.png")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cuda" if wp.is_cuda_available() else "cpu")
    ap.add_argument("--sizes", default="1e3,1e4,1e5,1e6,1e7,1e8")
    ap.add_argument("--layouts", default="layer,spread")
    ap.add_argument("--variants", action="store_true", help="engine variants at N = 1e6 and 1e4 (layer)")
    ap.add_argument("--variant-sizes", default="1e4,1e6")
    ap.add_argument("--variant-names", default="default,no_graph,skin_0,skin_0.2,skin_0.8,no_sort,sort_200")
    ap.add_argument("--batch", action="store_true", help="120 replicas (the phase-diagram grid) in one Simulation")
    ap.add_argument("--batch-sizes", default="1e4", help="swimmers per replica of the batch")
    ap.add_argument("--perf", default="", help="performance settings of every case, e.g. skin=0.3,budget_cap=3")
    ap.add_argument("--seconds", type=float, default=1.5, help="timed seconds aimed at per case")
    ap.add_argument("--steps", type=int, help="time exactly this many steps per case instead (the same window "
                                               "of the layer's spreading at every N)")
    ap.add_argument("--repeats", type=int, default=1, help="best of this many fresh runs per case")
    ap.add_argument("--out", type=Path, default=Path("outputs/benchmarks"))
    ap.add_argument("--plot", help="only draw the plot of an existing scaling.json (PATH or PATH#key#key)")
    ap.add_argument("--overlay", action="append", default=[],
                    help="with --plot: results drawn over it, each with a marker of its own: SPEC@LABEL (repeatable)")
    ap.add_argument("--commit", help="the commit the results were measured at (when git is not at hand)")
    args = ap.parse_args(argv)
    if args.plot:
        print(plot(args.plot, args.out, tuple(args.overlay)))
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    wp.init()
    meta = {"device": args.device, "card": describe_device(args.device), "commit": args.commit or git_commit(),
            "date": time.strftime("%Y-%m-%d"), "warp": wp.__version__}
    perf = parse_settings(args.perf)
    if perf:
        meta["perf"] = perf
    print(json.dumps(meta), flush=True)
    results = []

    def record(kind, layout, n, cfg, replicas=None, **extra):
        try:
            runs = [measure(cfg, args.device, replicas, target_seconds=args.seconds, fixed_steps=args.steps)
                    for _ in range(max(1, args.repeats))]
            r = max(runs, key=lambda run: run["particle_steps_per_s"])
        except Exception as err:  # noqa: BLE001 - a failed size is reported, the study goes on
            r = {"n": n, "error": f"{type(err).__name__}: {err}"}
        r.update({"kind": kind, "layout": layout, **extra})
        results.append(r)
        print(json.dumps(r), flush=True)
        (args.out / "scaling.json").write_text(json.dumps({"meta": meta, "results": results}, indent=1))
        return r

    for n in [int(float(s)) for s in args.sizes.split(",") if s]:
        for layout in args.layouts.split(","):
            record("scaling", layout, n, case_config(n, layout, args.device, **perf))
    if args.batch:
        reps = phase_grid_replicas()
        for n in [int(float(s)) for s in args.batch_sizes.split(",") if s]:
            record("batch", "layer", 120 * n, case_config(n, "layer", args.device, **perf), reps, n_replicas=120)
    if args.variants:
        chosen = {k: variant_settings(k) for k in args.variant_names.split(",")}
        for n in [int(float(v)) for v in args.variant_sizes.split(",")]:
            for name, settings in chosen.items():
                record("variant", "layer", n, case_config(n, "layer", args.device, **{**perf, **settings}),
                       variant=name)
    plot(args.out / "scaling.json", args.out)
    print("\n| kind | layout | N | particle-steps/s | steps/s | steps/rebuild | bytes/swimmer | steps timed | "
          "mean list | fast |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in results:
        if "error" in r:
            print(f"| {r['kind']} {r.get('variant', '')} | {r['layout']} | {r['n']:.0e} | "
                  f"error: {r['error'][:60]} | | | | | | |")
        else:
            print(f"| {r['kind']} {r.get('variant', '')} | {r['layout']} | {r['n']:.0e} | "
                  f"{r['particle_steps_per_s']:.3g} | {r['steps_per_s']:.3g} | {r['steps_per_rebuild']:.1f} | "
                  f"{r['memory_per_swimmer']:.0f} | {r['first_step']}-{r['first_step'] + r['steps']} | "
                  f"{r['mean_list']:.2f} | {r['fast_share']:.1%} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
