"""``python -m warp_dvm.analyze RUN_DIR``: check a run's store and redo its analysis and figures."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .store import RunStore, StoreError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m warp_dvm.analyze", description=__doc__)
    parser.add_argument("run_dir", type=Path, help="a run folder (holding run.zarr) or the store itself")
    parser.add_argument("--no-figures", action="store_true", help="only the analysis")
    args = parser.parse_args(argv)
    try:
        store = RunStore.open(args.run_dir)
        problems = store.verify()
        if problems:
            print(f"warp_dvm: error: {store.path} is damaged:", file=sys.stderr)
            for p in problems:
                print(f"  {p}", file=sys.stderr)
            return 1
        if store.status != "complete":
            print(f"warp_dvm: note: status {store.status!r}: analysing the {store.frames_written} frames written",
                  file=sys.stderr)
        from .runner import analyze_run

        summary = analyze_run(store.path)
        if not args.no_figures:
            from .figures import make_run_figures

            for path in make_run_figures(RunStore.open(store.path), store.path.parent):
                print(f"figure {path}")
    except StoreError as err:
        print(f"warp_dvm: error: {err}", file=sys.stderr)
        return 1
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
