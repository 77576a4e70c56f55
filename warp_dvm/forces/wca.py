"""The Weeks-Chandler-Andersen excluded volume of the paper (Eqs. 6-7)."""

import warp as wp

from .base import PairForce

#: WCA cutoff 2^(1/6) sigma (sigma = 1, the swimmer diameter).
WCA_CUTOFF = 2.0 ** (1.0 / 6.0)


@wp.struct
class WCAParams:
    epsilon: float  # interaction strength [energy]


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
    cores (``interaction.epsilon``)."""

    key = "wca"
    Params = WCAParams
    force = wca_force

    def cutoff(self, section) -> float:
        return WCA_CUTOFF

    def device_params(self, config, section) -> WCAParams:
        p = WCAParams()
        p.epsilon = config.interaction.epsilon
        return p
