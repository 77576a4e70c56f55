"""Fingerprints of runs on one device, for holding a change of the engine to the same bits on a GPU
as the CPU tests hold it on the CPU.

    python benchmarks/gpu_fingerprints.py --root TREE [--device cuda] > digests.json

Imports ``warp_dvm`` (and ``benchmarks/scaling.py``) from TREE, so that the same script
fingerprints a tree before a change and after it. The runs: the still-water batches and the
every-variant batches of tests/test_flow.py (taken from this tree's tests, so both trees run the
same configs), and the scaling benchmark's layer case at N = 10^4 over 1000 steps.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, required=True)
    ap.add_argument("--device", default="cuda")
    args = ap.parse_args(argv)
    root = args.root.resolve()
    sys.path[:0] = [str(root), str(root / "benchmarks"), str(HERE / "tests")]
    import test_flow as tf
    from scaling import case_config

    import warp_dvm
    from warp_dvm import Config, Replica, Simulation

    assert Path(warp_dvm.__file__).resolve().is_relative_to(root), warp_dvm.__file__
    out = {f"still.{k}": v for k, v in tf.still_runs(args.device).items()}
    cfg = Config.from_dict({**tf.VARIANTS, "run": {"dt": 0.002, "device": args.device}})
    out["variants.solo"] = tf.digest(Simulation(cfg).advance(600))
    sets = [Replica(10.0, 1.2, 1, {"strategy.h": 80.0}), Replica(1.0, 0.5, 2, {"motility.u0": 0.7})]
    out["variants.sets"] = tf.digest(Simulation(cfg, sets).advance(600))
    out["layer_1e4"] = tf.digest(Simulation(case_config(10_000, "layer", args.device)).advance(1000))
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
