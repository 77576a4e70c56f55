"""The day-night light field and the target depth (paper Eqs. 1-2), as Warp functions.

Depth z is positive downward from the surface z = 0; time t is in tau_G.
"""

import warp as wp


@wp.func
def day_phase(step: int, dt: float, tau_day: float, phase: float) -> float:
    """Phase angle theta = 2 pi t / tau_day - phi of the day cycle at t = step dt.

    The fraction of the day is taken in float64, so that the angle keeps float32 precision
    however long the run.
    """
    days = wp.float64(step) * wp.float64(dt) / wp.float64(tau_day)
    fraction = wp.float32(days - wp.floor(days))
    return 2.0 * wp.pi * fraction - phase


@wp.func
def day_cycle(theta: float, tau0: float, b: float) -> float:
    """tau(t) = tau0 [1 - sin(theta)]^b, theta = 2 pi t / tau_day - phi (paper Eq. 1)."""
    return tau0 * wp.pow(wp.max(1.0 - wp.sin(theta), 0.0), b)


@wp.func
def day_cycle_rate(theta: float, tau0: float, b: float, tau_day: float) -> float:
    """d tau / dt = -tau0 b [1 - sin(theta)]^(b - 1) cos(theta) 2 pi / tau_day (analytic)."""
    return -tau0 * b * wp.pow(wp.max(1.0 - wp.sin(theta), 0.0), b - 1.0) * wp.cos(theta) * (2.0 * wp.pi / tau_day)


@wp.func
def light_intensity(z: float, tau_t: float, i0: float, k_d: float) -> float:
    """I(z, t) = I0 exp(-k_d z) tau(t) (paper Eq. 1, Beer-Lambert attenuation)."""
    return i0 * wp.exp(-k_d * z) * tau_t


@wp.func
def light_intensity_rate(z: float, tau_rate: float, i0: float, k_d: float) -> float:
    """dI/dt (z, t) = I0 exp(-k_d z) d tau / dt."""
    return i0 * wp.exp(-k_d * z) * tau_rate


@wp.func
def target_depth(tau_t: float, i0: float, i_star: float, k_d: float, h: float) -> float:
    """z_*(t) = max(H, z_iso(t)), z_iso = ln(I0 tau(t) / I_*) / k_d where I0 tau(t) > I_* (Eq. 2).

    Where no depth is as bright as I_* (night, dawn and dusk) the target is the niche H.
    """
    surface = i0 * tau_t
    if surface > i_star:
        return wp.max(h, wp.log(surface / i_star) / k_d)
    return h
