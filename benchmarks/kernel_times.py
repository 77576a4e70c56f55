"""Where the GPU time of a step goes: CUDA activity time per kernel, per step.

    python benchmarks/kernel_times.py [--cases 1e6:layer,1e4:layer,batch1e4] [--steps 2000] [--out DIR]

Each case is the scaling benchmark's (``benchmarks/scaling.py``). The kernels are launched one
by one (``performance.graph_steps = 0``) so that Warp's activity timing sees each of them; the
times are GPU times and do not include the launch gaps that graphs remove. Writes
``kernel_times.json`` to --out and prints one table per case: activity, launches per step,
microseconds per step, share of the GPU time.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from pathlib import Path

import warp as wp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from scaling import case_config, describe_device, git_commit, parse_settings, phase_grid_replicas  # noqa: E402

from warp_dvm import Simulation  # noqa: E402


def profile_case(name: str, steps: int, device: str, perf: dict) -> dict:
    if name.startswith("batch"):
        n, layout, replicas = int(float(name[len("batch"):])), "layer", phase_grid_replicas()
    else:
        size, layout = name.split(":")
        n, replicas = int(float(size)), None
    sim = Simulation(case_config(n, layout, device, **{**perf, "graph_steps": 0}), replicas)
    sim.advance(4 * sim.config.output.every)  # compile and settle
    wp.synchronize_device(sim.device)
    builds = sim.rebuild_count()
    wp.timing_begin(cuda_filter=wp.TIMING_ALL)
    t = time.perf_counter()
    sim.advance(steps)
    results = wp.timing_end()
    wall = time.perf_counter() - t
    builds = sim.rebuild_count() - builds
    totals: dict = defaultdict(lambda: [0, 0.0])
    for r in results:
        totals[r.name][0] += 1
        totals[r.name][1] += r.elapsed
    gpu_ms = sum(v[1] for v in totals.values())
    rows = sorted(({"activity": k, "per_step": c / steps, "us_per_step": 1e3 * ms / steps,
                    "share": ms / gpu_ms} for k, (c, ms) in totals.items()), key=lambda r: -r["us_per_step"])
    return {"case": name, "n": sim.n_slots, "steps": steps, "list_builds": builds,
            "gpu_us_per_step": 1e3 * gpu_ms / steps, "wall_us_per_step_unfused": 1e6 * wall / steps,
            "gpu_particle_steps_per_s": sim.n_slots * steps / max(gpu_ms * 1e-3, 1e-12), "rows": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--cases", default="1e6:layer,1e6:spread,1e4:layer,batch1e4")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--perf", default="", help="performance settings, e.g. skin=0.3,budget_cap=3")
    ap.add_argument("--out", type=Path, default=Path("outputs/benchmarks"))
    args = ap.parse_args(argv)
    if not args.device.startswith("cuda"):
        ap.error("kernel times come from CUDA activity timing: --device cuda")
    args.out.mkdir(parents=True, exist_ok=True)
    wp.init()
    meta = {"card": describe_device(args.device), "commit": git_commit(), "date": time.strftime("%Y-%m-%d")}
    print(json.dumps(meta), flush=True)
    perf = parse_settings(args.perf)
    meta["performance"] = perf
    out = []
    for case in args.cases.split(","):
        r = profile_case(case, args.steps, args.device, perf)
        out.append(r)
        name = f"kernel_times{'_' + args.perf if args.perf else ''}.json"
        (args.out / name).write_text(json.dumps({"meta": meta, "cases": out}, indent=1))
        print(f"\n{case} {args.perf}: N = {r['n']}, {r['steps']} steps, {r['list_builds']} list builds, "
              f"GPU {r['gpu_us_per_step']:.1f} us/step = {r['gpu_particle_steps_per_s']:.3g} particle-steps/s "
              f"(kernel time only)")
        print("| activity | per step | us / step | share |\n| --- | --- | --- | --- |")
        for row in r["rows"][:14]:
            print(f"| {row['activity']} | {row['per_step']:.3g} | {row['us_per_step']:.2f} | "
                  f"{100 * row['share']:.1f} % |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
