"""warp_dvm beside a GPU peer, gamdpy (numba-cuda), on the same system: self-propelled spheres with
WCA excluded volume at the same number density, N and dt.

    python benchmarks/peers/gamdpy_race.py peer   --out DIR [--sizes 1e4,1e6] [--steps 2000]
    python benchmarks/peers/gamdpy_race.py engine --out DIR [--sizes 1e4,1e6] [--steps 2000]
    python benchmarks/peers/gamdpy_race.py msd    --out DIR
    python benchmarks/peers/gamdpy_race.py table  DIR

The system. gamdpy has no active Brownian particle; its active integrator is the active
Ornstein-Uhlenbeck particle (AOUP: dr/dt = mu F + eta, eta an Ornstein-Uhlenbeck process of
persistence tau and per-component long-time diffusivity D_A). The swimmer of warp_dvm at Pe = 10
(D_R = u0 / Pe = 0.1 1/tau_G) has the same velocity autocorrelation per component,
u0^2 / 3 exp(-2 D_R t), when tau = 1 / (2 D_R) = 5 tau_G and D_A = u0^2 tau / 3. Both use the WCA
pair force of sigma = epsilon = 1 cut at 2^(1/6) sigma, with mobility 1, in float32, at dt = 0.002
(the engine's calibrated step at the paper scale) and no translational noise.

The density is the paper-scale layer's one sd from its centre, rho = 0.3125 / sigma^3 (6.25
swimmers per sigma^2 in a layer of sd 5 sigma peak at 0.5; the engine's uniform start cannot place
0.5 without overlaps in its 200 rounds of redraws). gamdpy runs a periodic cube; warp_dvm runs its
water column with a depth of
200 sigma, uniformly filled, light and strategy off (gyrotaxis stays on, a few flops a swimmer),
and its on-device histograms every 100 steps. The timed window is short (``--steps``, 4 tau_G at
dt = 0.002), so that the column stays uniform while it is timed. Each side: a warm-up that
compiles, then ``wp.synchronize`` / ``cuda.synchronize`` around the timed steps.

``msd`` checks the peer's physics on one number before its speed is believed: at rho = 1.5625e-3
(dilute, so WCA barely acts) the mean squared displacement of 10^4 AOUPs over Delta = 100 tau_G,
after 10 tau of equilibration of eta, against 6 D_A (Delta - tau (1 - exp(-Delta / tau))).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

DT = 0.002
PE = 10.0
U0 = 1.0
D_R = U0 / PE
TAU = 1.0 / (2.0 * D_R)
D_A = U0 ** 2 * TAU / 3.0
RHO = 0.3125
COLUMN = 200.0
WCA_CUT = 2.0 ** (1.0 / 6.0)
DILUTE_RHO = 6.25 / 4000.0


def peer_simulation(n: int, rho: float, steps_per_block: int, seed: int = 0):
    """gamdpy's AOUP with WCA at density rho, a cube of about n particles (its lattice rounds n)."""
    import numpy as np

    if not hasattr(np, "row_stack"):  # numba-cuda 0.30 registers np.row_stack, gone in numpy 2.5
        np.row_stack = np.vstack
    import gamdpy as gp

    conf = gp.Configuration(D=3)
    conf.make_positions(n, rho)
    conf["m"] = 1.0
    pair = gp.PairPotential(gp.apply_shifted_potential_cutoff(gp.LJ_12_6_sigma_epsilon),
                            params=[1.0, 1.0, WCA_CUT], max_num_nbs=64)
    integrator = gp.integrators.ActiveOUP(DT=0.0, DA=D_A, mu=1.0, tau=TAU, dt=DT, seed=seed)
    return conf, gp.Simulation(conf, [pair], integrator, [], num_timeblocks=1,
                               steps_per_timeblock=steps_per_block, storage="memory")


def time_peer(n: int, steps: int) -> dict:
    from numba import cuda

    conf, sim = peer_simulation(n, RHO, steps)
    for _ in sim.run_timeblocks():  # compiles the kernels and builds the first lists
        pass
    cuda.synchronize()
    t = time.perf_counter()
    for _ in sim.run_timeblocks():
        pass
    cuda.synchronize()
    elapsed = time.perf_counter() - t
    return {"code": "gamdpy", "n": conf.N, "steps": steps, "seconds": elapsed,
            "particle_steps_per_s": conf.N * steps / elapsed, "steps_per_s": steps / elapsed,
            "compute_plan": {k: (v if isinstance(v, (bool, str)) else float(v)) for k, v in sim.compute_plan.items()}}


def engine_config(n: int):
    sys.path.insert(0, str(ROOT))
    from warp_dvm import Config

    side = max(math.sqrt(n / (RHO * COLUMN)), 8.0)
    return Config.from_dict({
        "swarm": {"n": n, "initial": "uniform"},
        "domain": {"lx": side, "ly": side, "lz": COLUMN},
        "motility": {"pe": PE, "w": 0.8},
        "light": {"enabled": False},
        "strategy": {"enabled": False, "h": COLUMN / 2},
        "run": {"dt": DT, "device": "cuda"},
        "output": {"every": 100, "bins": 200, "tracks": 0},
    })


def time_engine(n: int, steps: int) -> dict:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import warp as wp
    from scaling import measure

    wp.init()
    out = measure(engine_config(n), "cuda", fixed_steps=steps)
    return {"code": "warp_dvm", **{k: out[k] for k in ("n", "steps", "seconds", "particle_steps_per_s",
                                                        "steps_per_s", "memory_per_swimmer", "mean_list")}}


def peer_msd(n: int = 10_000, seed: int = 1) -> dict:
    """The peer's long-time diffusion: MSD over 100 tau_G after 10 tau of equilibration of eta."""
    import numpy as np

    equilibrate, delta = 10 * TAU, 100.0
    conf, sim = peer_simulation(n, DILUTE_RHO, int(round(equilibrate / DT)), seed)
    for _ in sim.run_timeblocks():
        pass

    def unwrapped():
        conf.copy_to_host()
        return np.asarray(conf["r"], float) + conf.r_im * conf.simbox.get_lengths()

    start = unwrapped()
    blocks = int(round(delta / DT / sim.steps_per_block))
    for _ in range(blocks):
        for _ in sim.run_timeblocks():
            pass
    elapsed = blocks * sim.steps_per_block * DT
    msd = float(np.mean(np.sum((unwrapped() - start) ** 2, axis=1)))
    want = 6.0 * D_A * (elapsed - TAU * (1.0 - math.exp(-elapsed / TAU)))
    # The MSD of n independent walkers has relative standard error sqrt(2 / (3 n)) ~ 0.8 % at
    # n = 1e4 (Gaussian displacements, three components); 3 % allows the rare WCA contact too.
    return {"n": conf.N, "delta": elapsed, "msd": msd, "want": want, "ratio": msd / want,
            "holds": abs(msd / want - 1.0) < 0.03}


def table(out: Path) -> str:
    """The medians of the alternating rounds, each code at each N, and their ratio."""
    import statistics

    rows = [json.loads(line) for line in (out / "race.jsonl").read_text().splitlines() if line.strip()]
    rates = {}
    for r in rows:
        rates.setdefault((r["code"], r["n_asked"]), []).append(r["particle_steps_per_s"])
    median = {key: statistics.median(v) for key, v in rates.items()}
    lines = ["| N | warp_dvm particle-steps/s | gamdpy particle-steps/s | ratio |", "| --- | --- | --- | --- |"]
    for n in sorted({k[1] for k in median}):
        ours, peer = median.get(("warp_dvm", n)), median.get(("gamdpy", n))
        ratio = f"{ours / peer:.2f}" if ours and peer else "-"
        lines.append(f"| {n:.0e} | {ours or 0:.3g} | {peer or 0:.3g} | {ratio} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("peer", "engine", "msd", "table"))
    ap.add_argument("dir", nargs="?")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--sizes", default="1e4,1e6")
    ap.add_argument("--steps", type=int, default=2000)
    args = ap.parse_args(argv)
    out = args.out or Path(args.dir)
    out.mkdir(parents=True, exist_ok=True)
    if args.what == "table":
        print(table(out))
        return 0
    if args.what == "msd":
        result = peer_msd()
        (out / "peer_msd.json").write_text(json.dumps(result, indent=2))
        print(json.dumps(result))
        return 0 if result["holds"] else 1
    timer = time_peer if args.what == "peer" else time_engine
    for n in (int(float(s)) for s in args.sizes.split(",")):
        row = {"n_asked": n, **timer(n, args.steps)}
        print(json.dumps(row), flush=True)
        with (out / "race.jsonl").open("a") as f:
            f.write(json.dumps(row) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
