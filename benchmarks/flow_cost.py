"""The cost of a background flow per particle-step, beside still water, on one device.

    python benchmarks/flow_cost.py [--device cpu] [--out docs/flow_cost_cpu.json]

Two swarms: free swimmers (no pair force: the step's own arithmetic, the flow's evaluation
included) and the small scale's interacting swarm (400 swimmers in 8 x 8 sigma: the neighbour
lists too, whose rebuilds a flow's speed makes more frequent). Each flow is timed after a warm-up
(its kernels compiled), as the best of five spans (the machine may be shared).
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from warp_dvm import Config, Simulation

FLOWS = {
    "none": {},
    "uniform": {"u_x": 0.5},
    "linear_shear": {"shear": 0.01},
    "shear_layer": {"shear": 4.0, "depth": 200.0, "thickness": 6.0},
    "taylor_green": {"speed": 1.0},
    "gridded": None,  # a 64 x 8 x 8 field of the shear layer, written below
}


def gridded_file(folder: Path, lz: float) -> str:
    import xarray as xr

    z = np.linspace(0.0, lz, 64)
    u = 4.0 * 6.0 * np.tanh((z - 200.0) / 6.0)
    shape = (64, 8, 8)
    field = {"u": np.broadcast_to(u[:, None, None], shape).copy(), "v": np.zeros(shape), "w": np.zeros(shape)}
    ds = xr.Dataset({k: (("z", "y", "x"), v, {"units": "sigma/tau_G"}) for k, v in field.items()},
                    coords={"z": ("z", z, {"units": "sigma", "positive": "down"}),
                            "y": ("y", np.arange(8) * 1.0, {"units": "sigma"}),
                            "x": ("x", np.arange(8) * 1.0, {"units": "sigma"})})
    path = folder / "layer.zarr"
    ds.to_zarr(path, zarr_format=3, consolidated=False)
    return str(path)


def rate(config: Config, steps: int) -> dict:
    sim = Simulation(config)
    sim.advance(steps // 4)  # compiles, fills the graphs
    best, builds = np.inf, 0
    for _ in range(5):
        began, b0 = time.perf_counter(), sim.rebuild_count()
        sim.advance(steps)
        best = min(best, time.perf_counter() - began)
        builds = sim.rebuild_count() - b0
    return {"ns_per_particle_step": 1e9 * best / (steps * sim.n_slots), "list_builds_per_1000_steps":
            1000.0 * builds / steps, "device": sim.device_name}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    lz = 400.0
    swarms = {
        "free (2000 swimmers, no pair force)": {"swarm": {"n": 2000, "initial": "uniform"},
                                                "domain": {"lx": 8.0, "ly": 8.0}, "interaction": {"enabled": False}},
        "interacting (400 swimmers, 8 x 8 sigma)": {"swarm": {"n": 400}, "domain": {"lx": 8.0, "ly": 8.0}},
    }
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        FLOWS["gridded"] = {"path": gridded_file(Path(tmp), lz)}
        for swarm, extra in swarms.items():
            results[swarm] = {}
            for kind, params in FLOWS.items():
                cfg = Config.from_dict({"domain": {"lz": lz, **extra.get("domain", {})}, "strategy": {"h": 200.0},
                                        "light": {"tau_day": 50.0}, "run": {"device": args.device},
                                        "output": {"every": 1000, "tracks": 0},
                                        **{k: v for k, v in extra.items() if k != "domain"},
                                        "flow": {"kind": kind, "params": params}})
                results[swarm][kind] = rate(cfg, 2000)
                print(f"{swarm:42s} {kind:13s} {results[swarm][kind]['ns_per_particle_step']:8.1f} ns/particle-step"
                      f"  {results[swarm][kind]['list_builds_per_1000_steps']:6.1f} list builds / 1000 steps",
                      flush=True)
    if args.out:
        args.out.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
