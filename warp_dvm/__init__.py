"""warp_dvm: diel vertical migration of photokinetic, gyrotactic swimmers on the GPU.

The model of Morales et al., "Emergent collective dynamics from motile photokinetic
organisms": self-propelled spheres with a light-dependent vertical swimming velocity,
gyrotaxis, rotational noise and WCA excluded volume in a periodic water column under a
day-night light cycle.
"""

from .config import Config, ConfigError  # noqa: E402
from .flows import Flow  # noqa: E402
from .forces import PairForce  # noqa: E402
from .observers import Frames  # noqa: E402
from .parameters import Replica  # noqa: E402
from .simulation import NumericalFault, Simulation  # noqa: E402
from .state import SwarmState  # noqa: E402
from .strategies import Strategy  # noqa: E402
from .version import __version__  # noqa: E402

__all__ = ["Config", "ConfigError", "Flow", "Frames", "NumericalFault", "PairForce", "Replica", "Simulation",
           "Strategy", "SwarmState", "__version__", "decoded_attrs", "open_run", "trajectories"]


def __getattr__(name):
    # xarray (and pandas under it) load only for the readers of stores, not for every run
    if name in ("open_run", "trajectories", "decoded_attrs"):
        from . import dataset

        return getattr(dataset, name)
    raise AttributeError(f"module 'warp_dvm' has no attribute {name!r}")
