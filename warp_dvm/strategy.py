"""The photokinetic swimming strategy (paper Eq. 3), as a Warp function."""

import warp as wp


@wp.func
def vertical_swimming_velocity(
    z: float, z_star: float, light_rate: float, k_d: float,
    w_up: float, w_down: float, sensitivity: float, rheobase: float,
) -> float:
    """Strategy velocity w(z, t), positive upward (paper Eq. 3).

    - z < z_*: w = -w_down (too bright: dive);
    - z >= z_*: w = 1/2 w_up [1 + tanh A1] + 1/2 w_down [2 tanh A2 - 1],
      A1 = -(S + R) / L, A2 = -(S - R) / L, S = dI/dt + k_d.

    ``light_rate`` is dI/dt at the swimmer, ``sensitivity`` is L and ``rheobase`` is R.
    """
    if z < z_star:
        return -w_down
    s = light_rate + k_d
    a1 = -(s + rheobase) / sensitivity
    a2 = -(s - rheobase) / sensitivity
    return 0.5 * w_up * (1.0 + wp.tanh(a1)) + 0.5 * w_down * (2.0 * wp.tanh(a2) - 1.0)
