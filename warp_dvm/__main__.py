"""``python -m warp_dvm``: the Hydra app. Errors of composition (an unknown key, a value of
the wrong type, a missing experiment) are reduced to one line here; the app's own errors
are reduced in :func:`warp_dvm.app.hydra_main`."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path


class _Stopped(BaseException):
    def __init__(self, signum: int):
        self.signum = signum


def _stop(signum, _frame):
    raise _Stopped(signum)


def _output_folder_error(err: BaseException) -> str | None:
    """The one line of an OSError that Hydra met making the output folder or its log file,
    before the job started; None for any other error."""
    from . import app

    if app.JOB_STARTED:
        return None
    cause = err if isinstance(err, OSError) else err.__cause__ or err.__context__
    if not isinstance(cause, OSError) or not cause.filename:
        return None
    path = Path(str(cause.filename))
    folder = path.parent if path.suffix == ".log" else path
    key = "hydra.sweep.dir" if {"-m", "--multirun"} & set(sys.argv[1:]) else "hydra.run.dir"
    return f"{key}: the output folder {folder} cannot be made or written ({cause.strerror or cause})"


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("HYDRA_FULL_ERROR", "1")  # let composition errors reach us as exceptions
    from .warp_settings import configure_warp

    configure_warp()  # before anything starts Warp: no banner, no driver warnings in the one-line errors
    if argv is not None:
        sys.argv = [sys.argv[0], *argv]
    from .app import hydra_main, one_line, show_config

    # the stepping loop takes these over (checkpoint, then exit); before and after it, during
    # set-up or the final analysis, a signal still ends the run with one line and 128 + signal
    previous = {sig: signal.signal(sig, _stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        shown = show_config(sys.argv[1:])  # --cfg job: the config as the run would use it
        if shown is not None:
            return shown
        hydra_main()
    except Exception as err:
        if type(err).__module__.startswith(("hydra", "omegaconf")):
            print(f"warp_dvm: error: {one_line(err)}", file=sys.stderr)
            return 2
        folder = _output_folder_error(err)
        if folder is not None:
            print(f"warp_dvm: error: {folder}", file=sys.stderr)
            return 2
        raise
    except (_Stopped, KeyboardInterrupt) as err:
        signum = err.signum if isinstance(err, _Stopped) else signal.SIGINT
        print(f"warp_dvm: interrupted by {signal.Signals(signum).name} outside the stepping loop: a store "
              f"whose status is complete needs only python -m warp_dvm.analyze RUN_DIR; any other resumes "
              f"with run.resume=true", file=sys.stderr)
        return 128 + signum
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0


if __name__ == "__main__":
    sys.exit(main())
