"""Warp's process-wide settings, applied once by the entry points (the ``Simulation``, the
config's checks of the plug-ins, the command lines), not at import: a program that imports
warp_dvm keeps its own Warp settings until it uses warp_dvm."""

import os
import sys

import warp as wp

_configured = False


def configure_warp() -> None:
    """No banner, no module-load lines and no Warp warnings (the app logs what matters), and Warp
    started with its native start-up line on a machine without a CUDA driver kept out of stderr:
    there the CPU runs, which is no news, and a GPU asked for is a one-line error of the config.
    Idempotent."""
    global _configured
    if _configured:
        return
    wp.config.log_level = getattr(wp, "LOG_ERROR", 40)
    wp.config.quiet = True
    _configured = True
    _start_quietly()


def _start_quietly() -> None:
    """``wp.init()`` with the process's stderr (file descriptor 2, where Warp's native code writes)
    pointed at /dev/null for its duration; errors still raise."""
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no stderr to speak of
        wp.init()
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            try:
                wp.init()
            finally:
                os.dup2(saved, 2)
    finally:
        os.close(saved)


#: Options of every warp_dvm kernel module. Forward kernels only (no autodiff): half the compile
#: time; -O3 on the CPU as on CUDA. fast_math (CUDA only; the CPU build ignores it): hardware sin,
#: cos, exp and log, approximate division and square root, denormals flushed to zero. Still
#: float32, still deterministic, and NaN and infinity are kept (the fault check needs them); the
#: physics tests pass with it on CUDA (docs/performance.md gives what it is worth).
KERNEL_OPTIONS = {"enable_backward": False, "optimization_level": 3, "fast_math": True}
