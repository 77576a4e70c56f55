"""``python -m warp_dvm``: the Hydra app. Errors of composition (an unknown key, a value of
the wrong type, a missing experiment) are reduced to one line here; the app's own errors
are reduced in :func:`warp_dvm.app.hydra_main`."""

from __future__ import annotations

import os
import sys


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("HYDRA_FULL_ERROR", "1")  # let composition errors reach us as exceptions
    if argv is not None:
        sys.argv = [sys.argv[0], *argv]
    from .app import hydra_main, one_line

    try:
        hydra_main()
    except Exception as err:
        if type(err).__module__.startswith(("hydra", "omegaconf")):
            print(f"warp_dvm: error: {one_line(err)}", file=sys.stderr)
            return 2
        raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
