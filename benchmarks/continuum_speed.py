"""The continuum twin's speed, timed as whole processes (start-up, imports, solve, store, analysis
and figures included) over several runs:

- one preset over four days (``python -m warp_dvm.continuum +experiment=deep_dvm``) on one CPU
  core, with and without its figures;
- the 120-point phase diagram (``python -m warp_dvm.continuum.phase_diagram``, the grid of
  conf/sweep/phase_diagram.yaml) on two CPU cores, and on the GPU where there is one.

Each command runs ``--warmup`` times uncounted (the first fills torch's compile cache), then
``--runs`` times; the process is pinned to its cores with ``os.sched_setaffinity``. The median,
min and max of the wall time, the children's CPU seconds, the solve's own seconds (from
summary.json) and the machine, the commands and the commit go into
``benchmarks/results/<date>_<machine>_<commit>_continuum_speed.json``.

    python benchmarks/continuum_speed.py [--runs 5] [--grid-runs 3] [--skip-grid] [--gpu]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def gpu_name() -> str | None:
    try:
        import torch

        return torch.cuda.get_device_name(0) if torch.cuda.is_available() else None
    except Exception:  # noqa: BLE001 - no torch, no driver: no GPU to name
        return None


def commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return os.environ.get("WARP_DVM_COMMIT", "unknown")


def timed(command: list[str], cores: list[int] | None, env: dict) -> dict:
    """One run of ``command``: wall seconds, the child's CPU seconds, and its exit status."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    began = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True,
                          preexec_fn=(lambda: os.sched_setaffinity(0, cores)) if cores else None)
    wall = time.perf_counter() - began
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} exited {done.returncode}: {done.stderr[-2000:]}")
    return {"wall_s": wall, "cpu_s": cpu}


def bench(name: str, command: list[str], cores: list[int] | None, runs: int, warmup: int, out: Path | None,
          env: dict) -> dict:
    first = [timed(command, cores, env) for _ in range(warmup)]
    counted = []
    for _ in range(runs):
        counted.append(timed(command, cores, env))
        if out is not None and (out / "summary.json").exists():
            summary = json.loads((out / "summary.json").read_text())
            timing = summary.get("timing") or (summary.get("replicas") or [{}])[0].get("timing") or {}
            counted[-1]["solve_s"] = timing.get("stepping_seconds")
    walls = [r["wall_s"] for r in counted]
    result = {"name": name, "command": " ".join(command), "cores": cores, "runs": counted, "warmup": first,
              "median_s": statistics.median(walls), "min_s": min(walls), "max_s": max(walls),
              "cpu_median_s": statistics.median(r["cpu_s"] for r in counted)}
    solves = [r["solve_s"] for r in counted if r.get("solve_s") is not None]
    if solves:
        result["solve_median_s"] = statistics.median(solves)
    print(f"{name}: median {result['median_s']:.2f} s (min {result['min_s']:.2f}, max {result['max_s']:.2f}) over "
          f"{runs} runs" + (f"; solve {result['solve_median_s']:.2f} s" if solves else "")
          + (f"; first run {first[0]['wall_s']:.1f} s" if first else ""), flush=True)
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--grid-runs", type=int, default=3)
    parser.add_argument("--warmup", type=int, default=1)
    parser.add_argument("--skip-grid", action="store_true")
    parser.add_argument("--gpu", action="store_true", help="also the phase diagram on the GPU")
    parser.add_argument("--only", choices=("preset", "grid", "gpu"), default=None,
                        help="one of the three (the others are left out)")
    parser.add_argument("--machine", default=None, help="the machine's short name in the file name")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = parser.parse_args(argv)
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    available = sorted(os.sched_getaffinity(0))
    one, two = available[:1], available[:2]
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        base = [sys.executable, "-m", "warp_dvm.continuum", "+experiment=deep_dvm", "run.device=cpu",
                "run.overwrite=true"]
        if args.only in (None, "preset"):
            results.append(bench("deep_dvm preset, 4 days, one core", base + [f"hydra.run.dir={tmp / 'preset'}"],
                                 one, args.runs, args.warmup, tmp / "preset", env))
            results.append(bench("deep_dvm preset, 4 days, one core, no figures",
                                 base + ["output.figures=false", f"hydra.run.dir={tmp / 'bare'}"], one, args.runs,
                                 args.warmup, tmp / "bare", env))
        grid = [sys.executable, "-m", "warp_dvm.continuum.phase_diagram"]
        if args.only in (None, "grid") and not args.skip_grid:
            results.append(bench("phase diagram, 120 points, 4 days, two cores",
                                 grid + [str(tmp / "grid"), "run.device=cpu", "run.overwrite=true"], two,
                                 args.grid_runs, args.warmup, tmp / "grid", env))
        if (args.gpu or args.only == "gpu") and gpu_name():
            results.append(bench("phase diagram, 120 points, 4 days, GPU",
                                 grid + [str(tmp / "gpu"), "run.device=cuda", "run.overwrite=true"], None,
                                 args.grid_runs, args.warmup, tmp / "gpu", env))
    import torch

    machine = {"cpu": cpu_model(), "cores_available": len(available), "platform": platform.platform(),
               "python": platform.python_version(), "torch": torch.__version__, "gpu": gpu_name()}
    now = datetime.now(timezone.utc)
    short = args.machine or ("gpu" if machine["gpu"] else "cpu")
    record = {"date": now.isoformat(timespec="seconds"), "commit": commit(), "machine": machine,
              "targets": {"preset_one_core_s": 2.0, "phase_diagram_two_cores_s": 300.0}, "benchmarks": results}
    args.out.mkdir(parents=True, exist_ok=True)
    part = f"_{args.only}" if args.only else ""
    path = args.out / f"{now:%Y-%m-%d}_{short}_{record['commit']}_continuum_speed{part}.json"
    path.write_text(json.dumps(record, indent=1) + "\n")
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
