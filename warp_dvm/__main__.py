"""``python -m warp_dvm``: the Hydra app. How each failure ends the command, in one line and an
exit status, is :mod:`warp_dvm.exits`: the job's own (:func:`warp_dvm.app.hydra_main`) and those
outside it, met here (an unknown key, a value of the wrong type, a missing experiment, an output
folder that cannot be made, a signal during set-up or the final analysis)."""

from __future__ import annotations

import os
import sys


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("HYDRA_FULL_ERROR", "1")  # let composition errors reach us as exceptions
    from .warp_settings import configure_warp

    configure_warp()  # before anything starts Warp: no banner, no driver warnings in the one-line errors
    from .command_line import renamed_overrides

    sys.argv = [sys.argv[0], *renamed_overrides(sys.argv[1:] if argv is None else argv)]
    from .app import hydra_main, show_config
    from .exits import SIGNALS, end_command

    # the stepping loop defers the signals (checkpoint, then exit); before and after it, during
    # set-up or the final analysis, a signal still ends the run with one line and 128 + signal
    with SIGNALS.installed():
        try:
            shown = show_config(sys.argv[1:])  # --cfg job: the config as the run would use it
            if shown is not None:
                return shown
            hydra_main()
        except BaseException as err:
            code = end_command(err)
            if code is None:
                raise
            return code
    return 0


if __name__ == "__main__":
    sys.exit(main())
