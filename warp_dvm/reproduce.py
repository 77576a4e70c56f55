"""``python -m warp_dvm.reproduce [key=value ...]``: the paper's claims, one by one, on the shared
parameter set.

    python -m warp_dvm.reproduce --scale small                 # two CPU cores, about 9 minutes
    python -m warp_dvm.reproduce --scale paper --device cuda   # one H100, about 10 minutes
    python -m warp_dvm.reproduce --scale small --docs docs     # also update docs/reproduction.md
    python -m warp_dvm.reproduce strategy.params.l=0.002       # a reading of the shared set tried

runs the simulations the claims rest on (three batched Simulations: the presets, the phase
diagram with 1 or 3 seeds per point, and single swimmers) into ``--out`` (resumable: an unfinished
run continues from its checkpoint), measures every claim, prints the table, and writes
``reproduction.json``, the figures and ``reproduction.md`` there. ``key=value`` changes the
shared set in the syntax of the main command (``strategy.params.l=0.002``, ``motility.w_up=null``),
which is how a reading is tried; ``--set KEY=VALUE``, the older spelling, still works and warns.
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from .command_line import parse_overrides, plain_text
from .config import Config, ConfigError
from .resolve import resolve
from .strategies.paper import paper_section


def base_config(device: str, settings: list[str]) -> Config:
    """The shared parameter set (the config's defaults, docs/calibration.md) with ``settings``,
    ``key=value`` overrides in Hydra's syntax, as the main command takes them."""
    return resolve(Config().replace(**{"run.device": device, **parse_overrides(settings, what="reproduce")})).config


def commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).parent, timeout=10).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def parameter_text(config: Config) -> str:
    li, st, sw, eq3 = config.light, config.strategy, config.swarm, paper_section(config)
    bottom = 100 * math.exp(-config.k_d * config.domain.lz)
    return ("The shared parameter set (only Pe and W vary between the presets and over the diagram): "
            f"k_d = {config.k_d:.4g} (light at the bottom {bottom:.0f} %), "
            f"I_* = {li.i_star:g} of {li.i_star_relative_to}, H = {st.h:g}, tau_day = {li.tau_day:g}, "
            f"Eq. 3's form `{eq3.form}`, L = {eq3.l:g}, R = {eq3.r:g}, target `{st.target}`, branch `{eq3.branch}`, "
            f"surface `{eq3.surface}`, n(z) read as `{config.analysis.profile}` with the exits "
            f"`{config.analysis.exits}`, "
            f"phenotype quantum {sw.phenotype_quantum:g} u0, dt = {config.run.dt:g}, "
            f"{config.swarm.n / (config.domain.lx * config.domain.ly):.3g} swimmers per sigma^2 of area, "
            f"Lz = {config.domain.lz:g}, initial layer sd {sw.layer_width:g} H, {config.run.days:g} days "
            "(docs/calibration.md).")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m warp_dvm.reproduce", description=plain_text(__doc__),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    from .scorecard.runs import add_scale_arguments, scale_of

    add_scale_arguments(parser, "small", choices=("small", "paper"))  # and --preset-n, --grid-n, --seeds
    parser.add_argument("--device", default="auto", help="auto, cpu, cuda or cuda:K")
    parser.add_argument("--out", type=Path, default=None, help="default: outputs/reproduction/SCALE")
    parser.add_argument("--docs", type=Path, default=None, help="also write DOCS/reproduction.md and its figures")
    parser.add_argument("overrides", nargs="*", metavar="key=value",
                        help="change the shared set (strategy.params.l=0.002)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="deprecated: write key=value, as after python -m warp_dvm")
    parser.add_argument("--single-w", type=float, default=None,
                        help="W of Fig. 2's single swimmer (default: conf/experiment/single_swimmer_dark.yaml's)")
    parser.add_argument("--workers", type=int, default=None,
                        help="simulations at once (default: one per core on a CPU, one on a GPU)")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_intermixed_args(argv)
    if args.set:  # one line, not a warning's traceback-like two: the command goes on as asked
        print(f"warp_dvm: warning: --set is deprecated: write {' '.join(args.set)} (key=value, as after "
              f"python -m warp_dvm)", file=sys.stderr)
    from .warp_settings import configure_warp

    configure_warp()
    from .scorecard import contexts, evaluate, plan, run_batches, score
    from .scorecard.report import make_figures, table_text, write_json, write_markdown
    from .scorecard.runs import is_complete, stepping_seconds

    try:
        config = base_config(args.device, [*args.set, *args.overrides])
    except ConfigError as err:
        print(f"warp_dvm: error: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    out = args.out or Path("outputs") / "reproduction" / args.scale
    out.mkdir(parents=True, exist_ok=True)
    batches = plan(config, scale_of(args), [{"single_w": args.single_w}] if args.single_w is not None else None)
    from .simulation import resolve_device

    device = resolve_device(config.run.device)
    workers = args.workers or ((os.cpu_count() or 1) if device == "cpu" else 1)
    try:
        reused = [b.name for b in batches if is_complete(b, out / "runs")]
    except ConfigError as err:
        print(f"warp_dvm: error: {err}", file=sys.stderr)
        return 2
    began = time.monotonic()
    results = run_batches(batches, out / "runs", progress=not args.no_progress, workers=workers)
    seconds = time.monotonic() - began
    (ctx,) = contexts(results, [config])
    rows = evaluate(ctx)
    import warp as wp

    meta = {"scale": args.scale, "device": f"{device} ({wp.get_device(device).name})",
            "date": datetime.date.today().isoformat(), "commit": commit(), "seconds": seconds,
            "runs": ", ".join(f"{b.name}: {len(b.replicas)} replicas of {b.config.swarm.n}" for b in batches),
            "config": config.to_dict(), "score": score(rows),
            "reused": reused, "stepping_seconds": stepping_seconds(batches, out / "runs")}
    figures = out / "figures"
    make_figures(ctx, figures)
    write_json(out / "reproduction.json", rows, meta)
    print(table_text(rows))
    if args.docs:
        target = args.docs / "figures" / "reproduction" / args.scale
        target.mkdir(parents=True, exist_ok=True)
        for png in figures.glob("*.png"):
            shutil.copy(png, target / png.name)
        shutil.copy(out / "reproduction.json", args.docs / f"reproduction_{args.scale}.json")
        page = write_markdown(args.docs, parameter_text(config))
        print(f"wrote {page}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
