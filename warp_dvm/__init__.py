"""warp_dvm: diel vertical migration of photokinetic, gyrotactic swimmers on the GPU.

The model of Morales et al., "Emergent collective dynamics from motile photokinetic
organisms": self-propelled spheres with a light-dependent vertical swimming velocity,
gyrotaxis, rotational noise and WCA excluded volume in a periodic water column under a
day-night light cycle.
"""

__version__ = "0.1.0"

import warp as _wp  # noqa: E402

# no banner nor module-load lines: the app logs what matters
_wp.config.log_level = getattr(_wp, "LOG_WARNING", 30)
_wp.config.quiet = True

from .config import Config, ConfigError  # noqa: E402
from .simulation import Frames, NumericalFault, Replica, Simulation  # noqa: E402

__all__ = ["Config", "ConfigError", "Frames", "NumericalFault", "Replica", "Simulation", "__version__"]
