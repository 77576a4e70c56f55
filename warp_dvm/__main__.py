"""``python -m warp_dvm``: the Hydra app, with every error reduced to one line."""

from __future__ import annotations

import os
import re
import sys


def _one_line(err: BaseException) -> str:
    """A one-line message that names the offending key where there is one."""
    from omegaconf.errors import OmegaConfBaseException

    text = str(err)
    if isinstance(err, OmegaConfBaseException) or type(err).__name__ in ("ConfigCompositionException",
                                                                          "OverrideParseException"):
        cause = err.__cause__ if isinstance(err.__cause__, OmegaConfBaseException) else err
        key = getattr(cause, "full_key", None)
        first = str(cause).strip().splitlines()[0] if str(cause).strip() else text
        if not key:
            match = re.search(r"full_key: (\S+)", str(cause)) or re.search(r"override '?([\w.+~]+)", text)
            key = match.group(1) if match else None
        return f"{key}: {first}" if key and not first.startswith(key) else first
    return " ".join(text.split())


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("HYDRA_FULL_ERROR", "1")  # let errors reach us, so that they stay one line
    if argv is not None:
        sys.argv = [sys.argv[0], *argv]
    from omegaconf.errors import OmegaConfBaseException

    from .config import ConfigError
    from .runner import RunInterrupted
    from .simulation import NumericalFault
    from .store import StoreError

    try:
        from .app import hydra_main

        hydra_main()
    except RunInterrupted as err:
        print(f"warp_dvm: {err}", file=sys.stderr)
        return 128 + err.signum
    except (ConfigError, StoreError, NumericalFault, OmegaConfBaseException) as err:
        print(f"warp_dvm: error: {_one_line(err)}", file=sys.stderr)
        return 2
    except Exception as err:  # Hydra's own composition errors
        if type(err).__module__.startswith(("hydra", "omegaconf")):
            print(f"warp_dvm: error: {_one_line(err)}", file=sys.stderr)
            return 2
        raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
