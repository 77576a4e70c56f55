"""Is a time step stable in the Surface Accumulation stack at the paper scale?

    python benchmarks/surface_stack.py [--device cuda] [--dt 0.002,0.001] [--days 1] [--seed 0]

Runs the phase diagram's point (Pe = 100, W = 0.1) alone, at the paper scale (10^4 swimmers on
40 x 40) with the calibrated shared set, for each time step, and reports the step of a
numerical fault (a swimmer moving more than sigma in one step) or that there was none, with
the largest WCA force seen at each check. Seed 0 is the seed of that point in the batched
phase diagram (run.seed + the replicate, 0 with one replicate per point). A replica of a batch
equals its solo run bit for bit on one device, so a fault of the batch shows here at the same
step.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from warp_dvm import Config, Simulation  # noqa: E402
from warp_dvm.simulation import NumericalFault  # noqa: E402


def run(dt: float, days: float, seed: int, device: str, checks: int) -> dict:
    cfg = Config.from_dict({"motility": {"pe": 100.0, "w": 0.1}, "run": {"dt": dt, "seed": seed, "device": device},
                            "output": {"every": 1000, "tracks": 0}})
    steps = int(round(days * cfg.light.tau_day / dt))
    sim = Simulation(cfg)
    out = {"dt": dt, "steps": steps, "fault_step": None, "checks": []}
    t = time.perf_counter()
    chunk = max(1000, (steps // checks) // 1000 * 1000)
    while sim.step < steps:
        try:
            sim.advance(min(chunk, steps - sim.step))
        except NumericalFault as err:
            out["fault_step"] = err.step
            break
        sim.frames()
        force = float(np.linalg.norm(sim.forces()[0], axis=1).max())
        z = sim.positions()[0][:, 2]
        out["checks"].append({"step": sim.step, "max_force": force, "near_surface": int((z < 5.0).sum())})
    out["seconds"] = time.perf_counter() - t
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--dt", default="0.002,0.001")
    ap.add_argument("--days", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--checks", type=int, default=20)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    results = []
    for dt in (float(v) for v in args.dt.split(",")):
        r = run(dt, args.days, args.seed, args.device, args.checks)
        results.append(r)
        peak = max((c["max_force"] for c in r["checks"]), default=float("nan"))
        fault = f"fault at step {r['fault_step']}" if r["fault_step"] is not None else "no fault"
        print(f"dt = {dt}: {fault} in {r['steps']} steps ({args.days} days), largest |F| {peak:.1f}, "
              f"{r['seconds']:.1f} s", flush=True)
        if args.out:
            args.out.mkdir(parents=True, exist_ok=True)
            (args.out / "surface_stack.json").write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
