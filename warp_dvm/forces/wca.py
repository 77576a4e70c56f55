"""The Weeks-Chandler-Andersen excluded volume of the paper (Eqs. 6-7)."""

from dataclasses import dataclass

import warp as wp

from ..param_structs import params_struct
from ..rules import non_negative, param
from .base import PairForce

#: WCA cutoff 2^(1/6) sigma (sigma = 1, the swimmer diameter).
WCA_CUTOFF = 2.0 ** (1.0 / 6.0)


@dataclass
class WCASection:
    """``interaction.params`` of ``interaction.kind=wca``, the default."""

    #: Interaction strength epsilon [energy]; 0 = no force (ideal swimmers).
    epsilon: float = param(1.0, non_negative)


WCAParams = params_struct(WCASection)


@wp.func
def wca_force(d: wp.vec3, r2: float, params: WCAParams) -> wp.vec3:
    """Force on i from j, -grad_i U_WCA, at separation d = r_i - r_j with |d|^2 = r2 < 2^(1/3).

    U = 4 eps [(sigma/r)^12 - (sigma/r)^6] + eps, so F = 24 eps [2 (sigma/r)^12 - (sigma/r)^6] d / r^2
    (sigma = 1).
    """
    inv_r2 = 1.0 / r2
    inv_r6 = inv_r2 * inv_r2 * inv_r2
    return (24.0 * params.epsilon * inv_r6 * (2.0 * inv_r6 - 1.0) * inv_r2) * d


class WCA(PairForce):
    """U = 4 eps [(sigma/r)^12 - (sigma/r)^6] + eps for r < 2^(1/6) sigma: purely repulsive hard
    cores (``interaction.params.epsilon``)."""

    key = "wca"
    Params = WCAParams
    force = wca_force
    Section = WCASection

    def cutoff(self, section) -> float:
        return WCA_CUTOFF

    def vanishes(self, section: WCASection) -> bool:
        return section.epsilon <= 0
