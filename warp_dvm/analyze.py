"""``python -m warp_dvm.analyze RUN_DIR [key=value ...]``: check a run's store and redo its
analysis and figures.

Overrides in the main command's syntax change how the run is analysed and drawn, never the
record of what ran: ``analysis.*`` (``analysis.window_start=2``, ``analysis.profile=organism_mean``,
the regime thresholds) and ``output.figures``, ``output.video``, ``output.depth_axis``. The
store's ``config`` stays the run's, and ``summary.json`` lists the overrides as ``analysed_with``.

A store that a run is writing (its folder's lock is held) is analysed as far as it is written,
and nothing is written: ``summary.json``, the ``analysis`` attribute and the figures are the
writer's.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .command_line import parse_overrides, plain_text
from .config import ConfigError
from .lock import LOCK_NAME, LockHeld, RunLock, describe, read_holder
from .store import RunStore, StoreError, StoreWriteError

#: The keys analyze takes: how the frames are analysed and drawn.
ANALYSIS_KEYS = ("analysis.", "output.figures", "output.video", "output.depth_axis")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m warp_dvm.analyze", description=plain_text(__doc__),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path, help="a run folder (holding run.zarr) or the store itself")
    parser.add_argument("overrides", nargs="*", metavar="key=value",
                        help="analysis.KEY=VALUE, output.figures=false, ...: how the run is analysed and drawn")
    parser.add_argument("--no-figures", action="store_true", help="only the analysis (as output.figures=false)")
    args = parser.parse_intermixed_args(argv)
    try:
        overrides = parse_overrides(args.overrides, ANALYSIS_KEYS, "analyze")
    except ConfigError as err:
        print(f"warp_dvm: error: {err}", file=sys.stderr)
        return 2
    from .warp_settings import configure_warp

    configure_warp()
    lock = None
    try:
        store = RunStore.open(args.run_dir)
        problems = store.verify()
        if problems:
            print(f"warp_dvm: error: {store.path} is damaged:", file=sys.stderr)
            for p in problems:
                print(f"  {p}", file=sys.stderr)
            return 1
        folder = store.path.parent
        try:
            lock = RunLock.acquire(folder)
        except LockHeld:
            holder = read_holder(folder / LOCK_NAME) or {}
            print(f"warp_dvm: note: a run is writing {store.path} ({describe(holder)}): analysing the "
                  f"{store.frames_written} frames written so far, writing nothing", file=sys.stderr)
        except StoreWriteError as err:
            print(f"warp_dvm: note: {folder} cannot be written ({err.os_error.strerror or err.os_error}): "
                  f"analysing without writing", file=sys.stderr)
        if lock is not None and store.status != "complete":
            print(f"warp_dvm: note: status {store.status!r}: analysing the {store.frames_written} frames written",
                  file=sys.stderr)
        from .runner import analyze_run, read_with

        summary = analyze_run(store.path, write=lock is not None, overrides=overrides)
        for note in summary.get("notes", []):
            print(f"warp_dvm: note: {note}", file=sys.stderr)
        drawn = read_with(RunStore.open(store.path), overrides)  # the figures read it as the analysis did
        # the figures unless asked not to (a run's own output.figures=false is for the run's end)
        if lock is not None and not args.no_figures and overrides.get("output.figures", True):
            from .figures import make_run_figures

            for path in make_run_figures(drawn, folder):
                print(f"figure {path}")
    except ConfigError as err:  # an override the run cannot be read with (a window past its end)
        print(f"warp_dvm: error: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    except StoreError as err:
        print(f"warp_dvm: error: {err}", file=sys.stderr)
        return 1
    except OSError as err:  # summary.json or a figure (a full disk): the store itself is as it was
        print(f"warp_dvm: error: {err.filename or 'a file'}: cannot write ({err.strerror or err})", file=sys.stderr)
        return 1
    finally:
        if lock is not None:
            lock.release()
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
