"""A target-depth rule of the kind ocean particle trackers use (OpenDrift's and Parcels' diel
vertical migration behaviours): swim toward the target depth z_*(t) at a fixed speed, and hold
still within a dead band around it."""

from dataclasses import dataclass

import warp as wp

from ..light import LocalLight
from ..param_structs import params_struct
from ..rules import non_negative, param, positive
from .base import Strategy


@dataclass
class TargetDepthSection:
    """``strategy.params`` of ``strategy.kind=target_depth``."""

    #: Swimming speed toward z_*(t) [sigma / tau_G].
    speed: float = param(1.0, positive)
    #: Half-width of the band around z_*(t) in which w = 0 [sigma].
    dead_band: float = param(10.0, non_negative)


TargetDepthParams = params_struct(TargetDepthSection)


@wp.func
def target_depth_velocity(z: float, w_down: float, light: LocalLight, params: TargetDepthParams) -> float:
    """w = -speed above z_* - band (too shallow: swim down), +speed below z_* + band, 0 within."""
    if z < light.z_star - params.dead_band:
        return -params.speed
    if z > light.z_star + params.dead_band:
        return params.speed
    return 0.0


@wp.func
def target_depth_top_speed(w_down: float, params: TargetDepthParams) -> float:
    return params.speed


class TargetDepth(Strategy):
    """Swim toward z_*(t) at ``strategy.params.speed``, still within ``strategy.params.dead_band``."""

    key = "target_depth"
    Params = TargetDepthParams
    velocity = target_depth_velocity
    top_speed = target_depth_top_speed
    Section = TargetDepthSection
