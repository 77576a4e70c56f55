"""The calibration search: candidate readings and unknowns of the paper, each scored by the
whole scorecard, hundreds at a time in one batch per kind of run.

    python -m warp_dvm.scorecard.search SPACE.json --out DIR [--device cuda] [--chunk 100]
        [--scale search] [--preset-n N] [--grid-n N] [--seeds K] [--twin]

SPACE.json: ``{"fixed": {KEY: VALUE, ...}, "axes": {KEY: [VALUE, ...], ...}}``, or a list of
``"candidates"`` in place of the axes. The fixed keys set the shared config (the time step, the
box, N: what a batch shares); the axes (keys a replica may set, ``parameters.REPLICA_KEYS``) span
the candidates, every combination. Each candidate's score
and verdicts go to ``DIR/candidates.jsonl`` as it is done, so that an interrupted search resumes
where it stopped; ``DIR/ranking.json`` lists them best first (tier 1 first, then tier 2).

``--twin`` makes the presets and the grid with the continuum twin (:mod:`.twin`, seconds a
candidate on a CPU, no single swimmers and no tracks: the claims that read them are not
measured) instead of the swarm: a first pass that narrows a space before the swarm's search.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from dataclasses import asdict
from pathlib import Path

from ..config import Config, ConfigError, renamed_key
from ..parameters import REPLICA_KEYS
from ..resolve import resolve
from ..simulation import NumericalFault
from . import contexts, evaluate, score
from .runs import add_scale_arguments, night_neutral_w, plan, run_in_memory, scale_of
from .twin import run_twin

#: Axes that stand for other keys: ``night_bias`` c = k_d / L sets L from k_d (the night-time
#: tanh argument of Eq. 3 is -c), and with it the W of Fig. 2's single swimmer, the one whose
#: night-time strategy velocity vanishes below H: 1/2 w_up (1 + T) + W w_up (T - 1/2) = 0, T = tanh(-c).
DERIVED_AXES = {"night_bias", "single_w"}


def renamed(keys: dict) -> dict:
    """``keys`` (dotted config keys) at their names of this version: a space or a search's log
    written before a rename (``strategy.l``, :data:`warp_dvm.config.RENAMED_KEYS`) reads as it did."""
    return {renamed_key(k, warn=False): v for k, v in keys.items()}


def upgraded_space(space: dict) -> dict:
    """A search space (its ``fixed``, ``axes`` and ``candidates``) with its keys renamed (:func:`renamed`)."""
    out = dict(space)
    for part in ("fixed", "axes"):
        if part in out:
            out[part] = renamed(out[part])
    if "candidates" in out:
        out["candidates"] = [renamed(c) for c in out["candidates"]]
    return out


def candidates(space: dict) -> list[dict]:
    """Every combination of the space's axes, and its listed candidates, as replica overrides
    (derived axes resolved)."""
    space = upgraded_space(space)
    fixed_k_d = space.get("fixed", {}).get("light.k_d")
    axes = space.get("axes", {})
    listed = space.get("candidates", [])
    bad = sorted(set(axes).union(*map(set, listed)) - REPLICA_KEYS - DERIVED_AXES)
    if bad:
        raise ConfigError(bad[0], "a search axis must be a key a replica may set (parameters.REPLICA_KEYS)")
    names = list(axes)
    combos = [dict(zip(names, values)) for values in itertools.product(*(axes[n] for n in names))] if axes else []
    out = []
    for cand in combos + [dict(c) for c in listed]:
        if "night_bias" in cand:
            c = float(cand.pop("night_bias"))
            k_d = cand.get("light.k_d", fixed_k_d)
            if k_d is None:
                raise ConfigError("night_bias", "needs light.k_d, on an axis or fixed")
            cand["strategy.params.l"] = float(k_d) / c
            cand.setdefault("single_w", night_neutral_w(c))
        out.append(cand)
    # candidates of one day length run together: a batch runs as long as its longest day needs
    return sorted(out, key=lambda c: float(c.get("light.tau_day", 0.0)))


def key_of(candidate: dict) -> str:
    return json.dumps(candidate, sort_keys=True)


def rank_key(row: dict) -> tuple:
    """Best first: the tier-1 score, then the tier-2 score (``claims.score``'s ``rank``); a row of
    a search from before the tiers ranks by its one score, after every tiered row."""
    rank = row["score"].get("rank")
    return (0, -rank[0], -rank[1]) if rank else (1, -row["score"]["score"], 0.0)


def rank_line(row: dict) -> str:
    """One line of the ranking: the tiers' holds and partly, and the candidate."""
    tiers = {int(k): v for k, v in row["score"].get("tiers", {}).items()}
    counts = "  ".join(f"tier {t}: {tiers[t]['holds']:2d} hold {tiers[t]['partly']:2d} partly" for t in (1, 2)
                       if t in tiers)
    return f"{counts}  {json.dumps(row['candidate'])}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m warp_dvm.scorecard.search", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("space", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--device", default="auto")
    add_scale_arguments(parser, "search")
    parser.add_argument("--chunk", type=int, default=100, help="candidates per batch")
    parser.add_argument("--mix-days", action="store_true",
                        help="candidates of several day lengths in one batch (each analysed over its own days; "
                             "the batch runs as long as the longest needs)")
    parser.add_argument("--twin", action="store_true",
                        help="the continuum twin makes the presets and the grid (no single swimmers, no tracks)")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    from ..warp_settings import configure_warp

    configure_warp()
    space = upgraded_space(json.loads(args.space.read_text()))
    scale = scale_of(args)
    base = resolve(Config().replace(**{"run.device": args.device, **space.get("fixed", {})})).config
    todo = candidates(space)
    args.out.mkdir(parents=True, exist_ok=True)
    log = args.out / "candidates.jsonl"
    done = {}
    if log.exists():
        for line in log.read_text().splitlines():
            row = json.loads(line)
            done[key_of(renamed(row["candidate"]))] = row
    todo = [c for c in todo if key_of(c) not in done]
    print(f"{len(done)} candidates done, {len(todo)} to go", file=sys.stderr)
    chunks = []
    for _, group in itertools.groupby(todo, key=lambda c: None if args.mix_days else c.get("light.tau_day")):
        group = list(group)
        chunks += [group[k:k + args.chunk] for k in range(0, len(group), args.chunk)]
    for chunk in chunks:
        began = time.monotonic()
        try:
            batches = plan(base, scale, chunk)
            results = run_twin(batches) if args.twin else run_in_memory(batches, progress=not args.no_progress)
        except NumericalFault as fault:
            # one candidate's fault ends the batch: the chunk is recorded as faulted, not retried,
            # so that a resumed search goes on to the next chunk (rerun it with a smaller dt)
            with log.open("a") as f:
                for cand in chunk:
                    done[key_of(cand)] = {"candidate": cand, "fault": str(fault)}
                    f.write(json.dumps(done[key_of(cand)]) + "\n")
            print(f"{len(chunk)} candidates faulted: {fault}", file=sys.stderr)
            continue
        configs = [base.replace(**{k: v for k, v in c.items() if k != "single_w"}) for c in chunk]
        with log.open("a") as f:
            for cand, ctx in zip(chunk, contexts(results, configs)):
                rows = evaluate(ctx)
                row = {"candidate": cand, "score": score(rows),
                       "verdicts": {r["id"]: r["verdict"] for r in rows}, "ours": {r["id"]: r["ours"] for r in rows}}
                done[key_of(cand)] = row
                f.write(json.dumps(row) + "\n")
        print(f"{len(chunk)} candidates in {time.monotonic() - began:.0f} s", file=sys.stderr)
    # tier 1 (the four presets in their regimes, the Deep DVM band) first, whatever tier 2 says
    ranking = sorted((r for r in done.values() if "score" in r), key=rank_key)
    (args.out / "ranking.json").write_text(json.dumps({"fixed": space.get("fixed", {}), "scale": asdict(scale),
                                                       "made_by": "twin" if args.twin else "swarm",
                                                       "ranking": ranking},
                                                      indent=1) + "\n")
    for r in ranking[:10]:
        print(rank_line(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
