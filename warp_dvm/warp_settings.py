"""Warp's process-wide settings, applied once by the entry points (the ``Simulation`` and the
app), not at import: a program that imports warp_dvm keeps its own Warp settings until it runs
a simulation."""

import warp as wp

_configured = False


def configure_warp() -> None:
    """No banner nor module-load lines (the app logs what matters); idempotent."""
    global _configured
    if _configured:
        return
    wp.config.log_level = getattr(wp, "LOG_WARNING", 30)
    wp.config.quiet = True
    _configured = True


#: Options of every warp_dvm kernel module. Forward kernels only (no autodiff): half the compile
#: time; -O3 on the CPU as on CUDA. fast_math (CUDA only; the CPU build ignores it): hardware sin,
#: cos, exp and log, approximate division and square root, denormals flushed to zero. Still
#: float32, still deterministic, and NaN and infinity are kept (the fault check needs them); the
#: physics tests pass with it on CUDA (docs/performance.md gives what it is worth).
KERNEL_OPTIONS = {"enable_backward": False, "optimization_level": 3, "fast_math": True}
