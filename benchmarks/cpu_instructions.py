"""Instructions a CPU step costs, counted by valgrind's callgrind: the engine of this tree against
another tree's (the engine before a change), on the LAMMPS peer's system (N = 10^4 WCA spheres,
benchmarks/peers/lammps/side_by_side.py).

    python benchmarks/cpu_instructions.py [--against OLD_TREE] [--n 10000] [--steps 1000]

Wall-clock rounds on a shared machine spread by tens of percent; instruction counts do not
depend on what else the machine runs, so a difference of a few percent can be read. Each engine
runs under callgrind: warm-up steps, ``prepare_graphs`` (every group length's graph, so that no
capture falls in the count), more warm-up, then the counters are zeroed and dumped around the
counted steps (``callgrind_control -z`` and ``-d``). Under callgrind Warp sees another CPU and
compiles its kernels anew the first time (minutes).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

RUN = """
import os, subprocess, sys
from warp_dvm import Config, Simulation
n, warm, steps = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
cfg = Config.from_dict({"swarm": {"n": n, "initial": "uniform"},
    "domain": {"lx": 20.0, "ly": 20.0, "lz": 83.3 * n / 10000},
    "motility": {"pe": 10.0, "tau_g": None}, "light": {"enabled": False},
    "strategy": {"enabled": False, "h": 1.0}, "run": {"dt": 0.002, "device": "cpu"},
    "output": {"every": 100, "tracks": 0}})
sim = Simulation(cfg)
sim.advance(warm)
sim.prepare_graphs()
sim.advance(warm)
control = lambda flag: subprocess.run(["callgrind_control", flag, str(os.getpid())], check=True, capture_output=True)
control("-z")
sim.advance(steps)
control("-d")
"""


def count(root: Path, args) -> int:
    """Instructions of ``args.steps`` steps of the engine in ``root``."""
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "run.py"
        script.write_text(RUN)
        out = Path(tmp) / "callgrind.out"
        env = {**os.environ, "PYTHONPATH": str(root), "OMP_NUM_THREADS": "1", "PYTHONHASHSEED": "0"}
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, str(script),
                        str(args.n), str(args.warm), str(args.steps)], env=env, check=True, capture_output=True)
        dump = Path(f"{out}.1").read_text()  # the counted span (the file without a suffix is the rest)
        return int(re.search(r"^summary: (\d+)", dump, re.M).group(1))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--against", type=Path, help="also count the engine of this source tree")
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--warm", type=int, default=100)
    args = ap.parse_args(argv)
    counts = {"this tree": count(ROOT, args)}
    if args.against:
        counts[str(args.against)] = count(args.against.resolve(), args)
    for name, c in counts.items():
        print(f"{name:>12}: {c:.4g} instructions in {args.steps} steps of N = {args.n} "
              f"({c / (args.steps * args.n):.1f} a swimmer-step)")
    if args.against:
        print(f"ratio this tree / {args.against} = {counts['this tree'] / counts[str(args.against)]:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
