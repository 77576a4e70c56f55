"""Instructions a CPU step costs, counted by valgrind's callgrind: the engine of this tree against
another tree's (the engine before a change), on the LAMMPS peer's system (N = 10^4 WCA spheres,
benchmarks/peers/lammps/side_by_side.py).

    python benchmarks/cpu_instructions.py [--against OLD_TREE] [--n 10000] [--steps 1000] [--out FILE.json]

``--out`` writes the counts as a measurement of benchmarks/results/ (``meta``: the date, the
command, the trees' names, ``--name`` and ``--against-name``; ``results``: one record a tree).

Wall-clock rounds on a shared machine spread by tens of percent; instruction counts do not
depend on what else the machine runs, so a difference of a few percent can be read. Each engine
runs under callgrind: warm-up steps, ``prepare_graphs`` (every group length's graph, so that no
capture falls in the count), more warm-up, then the counters are zeroed and dumped around the
counted steps (``callgrind_control -z`` and ``-d``). Under callgrind Warp sees another CPU and
compiles its kernels anew the first time (minutes).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks" / "peers" / "lammps"))
from side_by_side import peer_config  # noqa: E402

RUN = """
import os, subprocess, sys
from warp_dvm import Config, Simulation
warm, steps = int(sys.argv[1]), int(sys.argv[2])
sim = Simulation(Config.from_dict(CONFIG))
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
        # the peer's density (0.3 per sigma^3 at lz = 83.3 for N = 10^4) at every N
        config = peer_config(args.n, 20.0, 83.3 * args.n / 10_000, 10.0, 0.002, 100)
        script.write_text(RUN.replace("CONFIG", repr(config)))
        out = Path(tmp) / "callgrind.out"
        env = {**os.environ, "PYTHONPATH": str(root), "OMP_NUM_THREADS": "1", "PYTHONHASHSEED": "0"}
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, str(script),
                        str(args.warm), str(args.steps)], env=env, check=True, capture_output=True)
        dump = Path(f"{out}.1").read_text()  # the counted span (the file without a suffix is the rest)
        return int(re.search(r"^summary: (\d+)", dump, re.M).group(1))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--against", type=Path, help="also count the engine of this source tree")
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--warm", type=int, default=100)
    ap.add_argument("--out", type=Path, help="write the counts to this JSON file")
    ap.add_argument("--name", default="this tree", help="this tree's name in the output (a commit)")
    ap.add_argument("--against-name", help="the other tree's name in the output (default: its path)")
    args = ap.parse_args(argv)
    counts = {args.name: count(ROOT, args)}
    against = args.against_name or str(args.against)
    if args.against:
        counts[against] = count(args.against.resolve(), args)
    for name, c in counts.items():
        print(f"{name:>12}: {c:.4g} instructions in {args.steps} steps of N = {args.n} "
              f"({c / (args.steps * args.n):.1f} a swimmer-step)")
    ratio = counts[args.name] / counts[against] if args.against else None
    if ratio is not None:
        print(f"ratio {args.name} / {against} = {ratio:.4f}")
    if args.out:
        import warp

        meta = {"date": datetime.date.today().isoformat(), "machine": f"cpu ({platform.machine()})",
                "warp": warp.__version__, "n": args.n, "steps": args.steps, "warm": args.warm, "name": args.name,
                "against": against if args.against else None, "ratio": ratio,
                "command": "python benchmarks/cpu_instructions.py " + " ".join(argv or sys.argv[1:])}
        results = [{"engine": name, "instructions": c, "per_swimmer_step": c / (args.steps * args.n)}
                   for name, c in counts.items()]
        args.out.write_text(json.dumps({"meta": meta, "results": results}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
