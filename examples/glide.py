"""A swimming strategy of one's own, as a plug-in: glide toward the target depth z_*(t).

w = speed tanh((z - z_*) / scale): upward (w > 0) below the target, downward above it, and
slower the nearer it is. A config names it ``strategy.kind=glide:Glide`` (this module must be
importable, e.g. from the working folder); ``strategy.params`` fills :class:`GlideSection`.
"""

from dataclasses import dataclass

import warp as wp

from warp_dvm.config import ConfigError
from warp_dvm.light import LocalLight
from warp_dvm.strategies import Strategy


@dataclass
class GlideSection:
    """``strategy.params``: the config side, checked before anything runs."""

    speed: float = 2.0  # largest |w| [sigma / tau_G]
    scale: float = 10.0  # depth over which w turns [sigma]

    def validate(self, prefix: str) -> None:
        for key in ("speed", "scale"):
            if not getattr(self, key) > 0:
                raise ConfigError(prefix + key, f"must be > 0, got {getattr(self, key)}")


# --8<-- [start:plugin]
@wp.struct
class GlideParams:
    """The device side: what the step kernel gets."""

    speed: float
    scale: float


@wp.func
def glide_velocity(z: float, w_down: float, light: LocalLight, p: GlideParams) -> float:
    return p.speed * wp.tanh((z - light.z_star) / p.scale)


@wp.func
def glide_top_speed(w_down: float, p: GlideParams) -> float:
    # the bound the engine sizes its neighbour lists by: never below what velocity returns
    return p.speed


class Glide(Strategy):
    key = "glide"
    Params = GlideParams
    Section = GlideSection
    velocity = glide_velocity
    top_speed = glide_top_speed

    def device_params(self, config, section: GlideSection) -> GlideParams:
        p = GlideParams()
        p.speed, p.scale = section.speed, section.scale
        return p
# --8<-- [end:plugin]
