"""The paper's presets through the command line, as a user runs them, for docs/presets.md.

    python benchmarks/presets_cli.py --out DIR [--results FILE] [--figures DIR] [--jobs 2]
                                     [--experiments deep_dvm,sinking,...] [key=value ...]

Runs ``python -m warp_dvm +experiment=NAME run.device=DEVICE hydra.run.dir=DIR/NAME`` for each
experiment (``--jobs`` at a time), then reads what each run wrote: summary.json (mu / Lz, alpha,
the regime, the share in the column at the end, the scale resolved: N, the box, dt) and, for the
single swimmers, the depth range of the tracked swimmer over the run from run.zarr. Writes one
measurement (``{"meta", "results"}``) that docs/presets.md quotes through docs/hooks.py, and
copies each run's figures to ``--figures`` as NAME_FIGURE.png.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ("surface_accumulation", "shallow_dvm", "deep_dvm", "sinking", "single_swimmer_dark",
               "single_swimmer_light")
FIGURES = ("concentration", "depth_profile", "trajectory")


def run_one(name: str, out: Path, overrides: list[str], device: str = "cpu") -> dict:
    run_dir = out / name
    if run_dir.exists():
        shutil.rmtree(run_dir)
    command = [sys.executable, "-m", "warp_dvm", f"+experiment={name}", f"run.device={device}",
               f"hydra.run.dir={run_dir}", *overrides]
    start = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - start
    (out / f"{name}.log").write_text(done.stdout + done.stderr)
    if done.returncode != 0:
        raise SystemExit(f"{name}: exit {done.returncode}: {(done.stderr or done.stdout).strip().splitlines()[-1]}")
    summary = json.loads((run_dir / "summary.json").read_text())
    row = {"experiment": name, "wall_seconds": wall, "last_line": done.stdout.strip().splitlines()[-1],
           **{k: summary[k] for k in ("pe", "w", "mu_over_lz", "alpha", "regime", "final_active_fraction",
                                      "n", "lx", "ly", "lz", "dt", "steps", "scale")},
           "devices": summary.get("devices"), "stepping_seconds": summary.get("timing", {}).get("stepping_seconds")}
    if name.startswith("single_swimmer"):
        row.update(track_range(run_dir / "run.zarr"))
    return row


def track_range(store_path: Path) -> dict:
    """The tracked swimmer's vertical excursion (max - min depth) over the run and over its first day."""
    import numpy as np

    sys.path.insert(0, str(ROOT))
    from warp_dvm.store import RunStore

    store = RunStore.open(store_path)
    z = np.asarray(store.tracks(track=0).position)[:, 2]
    t = np.asarray(store.time())[: len(z)]
    first_day = z[t - t[0] <= store.config.light.tau_day]
    return {"track_range": float(z.max() - z.min()), "track_range_day1": float(first_day.max() - first_day.min())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("overrides", nargs="*")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--results", type=Path)
    ap.add_argument("--figures", type=Path)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--device", default="cpu", help="cpu (the small scale) or cuda (the paper scale)")
    ap.add_argument("--experiments", default=",".join(EXPERIMENTS))
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    names = args.experiments.split(",")
    with ThreadPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(lambda n: run_one(n, args.out, args.overrides, args.device), names))
    from scaling import git_commit  # the benchmarks' one reader of the commit

    meta = {"date": date.today().isoformat(), "commit": git_commit(), "machine": platform.processor() or
            platform.machine(), "device": (rows[0].get("devices") or [args.device])[0], "jobs": args.jobs,
            "command": "python benchmarks/presets_cli.py " + " ".join(
                ["--jobs", str(args.jobs), "--device", args.device, *args.overrides])}
    result = {"meta": meta, "results": rows}
    text = json.dumps(result, indent=1) + "\n"
    (args.out / "presets_cli.json").write_text(text)
    if args.results:
        args.results.write_text(text)
    if args.figures:
        for name in names:
            for fig in FIGURES:
                src = args.out / name / f"{fig}.png"
                if src.exists():
                    shutil.copy(src, args.figures / f"{name}_{fig}.png")
    for r in rows:
        print(f"{r['experiment']:22s} {r['mu_over_lz']:.4f} {r['alpha']:7.3f} {r['regime']:22s} "
              f"{r['final_active_fraction']:.3f} {r['wall_seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
