"""A swimming strategy of one's own, as a plug-in: glide toward the target depth z_*(t).

w = speed tanh((z - z_*) / scale): upward (w > 0) below the target, downward above it, and
slower the nearer it is. A config names it ``strategy.kind=glide:Glide`` (this module must be
importable, e.g. from the working folder); ``strategy.params`` fills :class:`GlideSection`.
"""

from dataclasses import dataclass

import warp as wp

from warp_dvm.light import LocalLight
from warp_dvm.param_structs import params_struct
from warp_dvm.rules import param, positive
from warp_dvm.strategies import Strategy


@dataclass
class GlideSection:
    """``strategy.params``: the config side, each key checked by what it declares before anything runs."""

    speed: float = param(2.0, positive)  # largest |w| [sigma / tau_G]
    scale: float = param(10.0, positive)  # depth over which w turns [sigma]


# --8<-- [start:plugin]
#: The device side, what the step kernel gets: the section's fields, as a wp.struct.
GlideParams = params_struct(GlideSection)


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
    # device_params: Params filled from the section's fields of the same names (the default)
# --8<-- [end:plugin]
