"""warp_dvm against LAMMPS on one CPU core, on the same active Brownian WCA system.

    python benchmarks/peers/lammps/side_by_side.py [--n 10000] [--steps 2000] [--core 0]

The system: N spheres (sigma = 1) with WCA (LJ cut at 2^(1/6), shifted), self-propulsion
u0 = 1, rotational diffusion D_R = 1/Pe (Pe = 10), no translational noise, no light, no
strategy, no gyrotaxis; periodic in x and y (20 x 20), a 83.3-deep column (number density
0.3), dt = 0.002. LAMMPS uses fix brownian/sphere (T = 1e-8, gamma_t = 1, gamma_r = T Pe,
so D_R = T / gamma_r = 1/Pe and D_T ~ 0) with fix propel/self dipole 1.0. Both run pinned to
one core (taskset), after a warm-up; LAMMPS's own "Loop time" and warp_dvm's timed advance
give the particle-steps per second. LAMMPS comes from PyPI (``lammps[mpi]``) into a venv
next to this file, with LD_LIBRARY_PATH pointing at its lib.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
VENV = HERE / ".venv"
ROOT = HERE.parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
from scaling import parse_settings  # noqa: E402


def ensure_lammps() -> Path:
    lmp = VENV / "bin" / "lmp"
    if not lmp.exists():
        subprocess.check_call([sys.executable, "-m", "venv", str(VENV)])
        subprocess.check_call([str(VENV / "bin" / "pip"), "install", "-q", "lammps[mpi]"])
    return lmp


def run_lammps(args) -> dict:
    lmp = ensure_lammps()
    env = {**os.environ, "LD_LIBRARY_PATH": f"{VENV / 'lib'}:{os.environ.get('LD_LIBRARY_PATH', '')}",
           "OMP_NUM_THREADS": "1"}
    cmd = ["taskset", "-c", str(args.core), str(lmp), "-in", str(HERE / "in.abp"), "-log", "none", "-nocite",
           "-var", "N", str(args.n), "-var", "LX", str(args.lx), "-var", "LZ", str(args.lz), "-var", "PE",
           str(args.pe), "-var", "DT", str(args.dt), "-var", "STEPS", str(args.steps), "-var", "SEED", "7"]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True).stdout
    loop = re.search(r"Loop time of ([\d.eE+-]+) on 1 procs for (\d+) steps with (\d+) atoms", out)
    seconds, steps, atoms = float(loop.group(1)), int(loop.group(2)), int(loop.group(3))
    return {"code": "LAMMPS", "seconds": seconds, "steps": steps, "n": atoms,
            "particle_steps_per_s": atoms * steps / seconds}


def peer_config(n: int, lx: float, lz: float, pe: float, dt: float, every: int, performance=None) -> dict:
    """warp_dvm's config of the peer system (a plain dict, to hand to a process of another tree)."""
    return {"swarm": {"n": n, "initial": "uniform"}, "domain": {"lx": lx, "ly": lx, "lz": lz},
            "motility": {"pe": pe, "tau_g": None}, "light": {"enabled": False},
            "strategy": {"enabled": False, "h": 1.0}, "run": {"dt": dt, "device": "cpu"},
            "output": {"every": every, "tracks": 0}, "performance": dict(performance or {})}


def run_warp_dvm(args, root: Path = ROOT, code_name: str = "warp_dvm") -> dict:
    config = peer_config(args.n, args.lx, args.lz, args.pe, args.dt, args.steps, args.performance)
    code = f"""
import json, time, warp as wp
from warp_dvm import Config, Simulation
cfg = Config.from_dict({config!r})
sim = Simulation(cfg)
sim.advance({args.steps})  # warm-up: compilation, graph capture, first rebuilds
t = time.perf_counter(); sim.advance({args.steps}); seconds = time.perf_counter() - t
print(json.dumps({{"code": {code_name!r}, "seconds": seconds, "steps": {args.steps}, "n": sim.n_slots,
    "particle_steps_per_s": sim.n_slots * {args.steps} / seconds, "rebuilds": sim.rebuild_count()}}))
"""
    env = {**os.environ, "PYTHONPATH": str(root), "OMP_NUM_THREADS": "1"}
    out = subprocess.run(["taskset", "-c", str(args.core), sys.executable, "-c", code], capture_output=True,
                         text=True, env=env, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--lx", type=float, default=20.0)
    ap.add_argument("--lz", type=float, default=83.3)
    ap.add_argument("--pe", type=float, default=10.0)
    ap.add_argument("--dt", type=float, default=0.002)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--core", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--performance", default="", help="warp_dvm engine settings, e.g. skin=0.3")
    ap.add_argument("--against", type=Path, help="also time the warp_dvm of this source tree (the engine "
                                                 "before a change), in turn with this one")
    ap.add_argument("--no-lammps", action="store_true", help="time warp_dvm only (with --against)")
    args = ap.parse_args(argv)
    args.performance = parse_settings(args.performance)
    results = []
    for _ in range(args.repeats):
        if not args.no_lammps:
            results.append(run_lammps(args))
        results.append(run_warp_dvm(args))
        if args.against:
            results.append(run_warp_dvm(args, args.against.resolve(), "against"))
    codes = sorted({r["code"] for r in results})
    best = {code: max(r["particle_steps_per_s"] for r in results if r["code"] == code) for code in codes}
    for r in results:
        print(json.dumps(r))
    print(f"\nN = {args.n}, {args.steps} steps, one core, best of {args.repeats}:")
    for code in codes:
        print(f"  {code:9} {best[code]:.3g} particle-steps/s")
    if "LAMMPS" in best:
        print(f"  ratio warp_dvm / LAMMPS = {best['warp_dvm'] / best['LAMMPS']:.2f}  ({time.strftime('%Y-%m-%d')})")
    if "against" in best:
        print(f"  ratio warp_dvm / {args.against} = {best['warp_dvm'] / best['against']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
