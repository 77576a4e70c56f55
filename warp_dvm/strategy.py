"""The photokinetic swimming strategy (paper Eq. 3), as Warp functions."""

import warp as wp

from .config import BRANCH_RULES, SURFACE_RULES

#: Device codes of the branch and surface rules: their places in the config's lists.
BRANCH_LIGHT = wp.constant(BRANCH_RULES.index("light"))
SURFACE_DIRICHLET = wp.constant(SURFACE_RULES.index("dirichlet"))


@wp.func
def too_bright(z: float, z_star: float, z_iso: float, branch: int) -> bool:
    """Whether a swimmer at depth z takes Eq. 3's first branch (dive): above the target depth,
    z < z_*(t) (``target``), or where the light is at least I_*, I(z, t) >= I_*, that is
    z <= z_iso(t) (``light``, Eq. 3 as printed)."""
    if branch == BRANCH_LIGHT:
        return z <= z_iso
    return z < z_star


@wp.func
def vertical_swimming_velocity(
    dive: bool, light_rate: float, k_d: float,
    w_up: float, w_down: float, sensitivity: float, rheobase: float,
) -> float:
    """Strategy velocity w(z, t), positive upward (paper Eq. 3).

    - too bright (``dive``): w = -w_down;
    - else: w = 1/2 w_up [1 + tanh A1] + 1/2 w_down [2 tanh A2 - 1],
      A1 = -(S + R) / L, A2 = -(S - R) / L, S = dI/dt + k_d.

    ``light_rate`` is dI/dt at the swimmer, ``sensitivity`` is L and ``rheobase`` is R. Every
    value lies in [-1.5 w_down, w_up + w_down / 2], the bound of ``top_strategy_speed``.
    """
    if dive:
        return -w_down
    s = light_rate + k_d
    a1 = -(s + rheobase) / sensitivity
    a2 = -(s - rheobase) / sensitivity
    return 0.5 * w_up * (1.0 + wp.tanh(a1)) + 0.5 * w_down * (2.0 * wp.tanh(a2) - 1.0)


@wp.func
def surface_condition(w: float, z: float, rule: int) -> float:
    """The strategy velocity at the surface: unchanged (``clamp``: the step's z <- max(z, 0) alone
    keeps swimmers in the water), or zero at z = 0 (``dirichlet``: the paper's w(z = 0) = 0)."""
    if rule == SURFACE_DIRICHLET and z <= 0.0:
        return 0.0
    return w
