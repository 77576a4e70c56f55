"""The scorecard's claims that rest on the presets alone, for several changes of the shared set,
at one of the scorecard's scales: the presets batch of every candidate in one Simulation, without
the phase diagram and the single swimmers (whose claims are left out, not failed).

    python benchmarks/preset_claims.py --scale paper --device cuda \\
        --candidate '{}' --candidate '{"swarm.phenotype_quantum": 0.02}' --out presets.json

A quick look at what a reading does to Figs. 3-4 at the paper's N, in about a tenth of the full
scorecard's time; the full card (``python -m warp_dvm.reproduce``) is what decides.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


class NotRun(list):
    """The phase diagram's and the single swimmers' results, which this script does not run: a
    claim that reads them raises, and is left out as not measured."""

    def _missing(self, *args):
        raise LookupError("not run (the presets alone)")

    __iter__ = __len__ = __getitem__ = __bool__ = _missing


def main(argv: list[str] | None = None) -> int:
    from warp_dvm.scorecard.runs import add_scale_arguments, run_in_memory, scale_of

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--device", default="auto")
    parser.add_argument("--candidate", action="append", default=[], type=json.loads,
                        help="a JSON object of replica keys (repeatable; default: the shared set alone)")
    parser.add_argument("--out", type=Path, default=None)
    add_scale_arguments(parser, "paper")  # e.g. --scale small --preset-n 2000: between small and paper
    args = parser.parse_args(argv)
    from warp_dvm.warp_settings import configure_warp

    configure_warp()
    from warp_dvm.reproduce import base_config
    from warp_dvm.scorecard import contexts, evaluate, plan

    base = base_config(args.device, [])
    candidates = args.candidate or [{}]
    presets = next(b for b in plan(base, scale_of(args), candidates) if b.name == "presets")
    began = time.monotonic()
    results = run_in_memory([presets], progress=False)
    seconds = time.monotonic() - began
    results.update(grid=[], singles=[])
    rows = {}
    for cand, ctx in zip(candidates, contexts(results, [base.replace(**cand) for cand in candidates])):
        ctx.grid = ctx.gyrotaxis = ctx.dark = ctx.light = NotRun()
        measured = [r for r in evaluate(ctx) if not r["ours"].startswith("not measured")]
        rows[json.dumps(cand, sort_keys=True)] = {r["id"]: {"verdict": r["verdict"], "ours": r["ours"]}
                                                  for r in measured}
    ids = list(next(iter(rows.values())))
    names = list(rows)
    print(f"presets of {presets.config.swarm.n} swimmers, {len(candidates)} candidate(s), {seconds:.0f} s")
    for i in ids:
        print(f"{i:24s} " + " | ".join(f"{rows[c][i]['verdict']:6s} {rows[c][i]['ours'][:60]}" for c in names))
    for c in names:
        v = [r["verdict"] for r in rows[c].values()]
        print(f"{c}: {v.count('holds')} hold, {v.count('partly')} partly, {v.count('fails')} fail of {len(v)}")
    if args.out:
        args.out.write_text(json.dumps({"scale": args.scale, "seconds": seconds, "n": presets.config.swarm.n,
                                        "device": base.run.device,
                                        "candidates": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
