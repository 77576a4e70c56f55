"""The day-night light field and the target depth (paper Eqs. 1-2), as Warp functions.

Depth z is positive downward from the surface z = 0; time t is in tau_G.
"""

import warp as wp

from .config import I_STAR_REFERENCES, TARGET_RULES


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


#: Device codes of the target-depth rules and of what I_* is a fraction of: their places in
#: the config's lists.
TARGET_ISOLUME = wp.constant(TARGET_RULES.index("isolume"))
TARGET_PRINTED = wp.constant(TARGET_RULES.index("printed"))
I_STAR_OF_SURFACE_NOW = wp.constant(I_STAR_REFERENCES.index("surface_now"))


@wp.func
def isolume_intensity(tau_t: float, i0: float, i_star: float, relative_to: int) -> float:
    """I_*(t): i_star I0 (a fixed intensity), or i_star I0 tau(t) (a fraction of the light at the
    surface now)."""
    if relative_to == I_STAR_OF_SURFACE_NOW:
        return i_star * i0 * tau_t
    return i_star * i0


@wp.func
def isolume_depth(tau_t: float, i0: float, isolume: float, k_d: float) -> float:
    """z_iso(t) = ln(I0 tau(t) / I_*) / k_d, the depth where I(z, t) = I_*: above the surface
    (negative) when the surface is dimmer than I_*, and -inf in the dark (tau = 0), where no depth
    is as bright as I_*. I(z, t) >= I_* exactly where z <= z_iso."""
    surface = i0 * tau_t
    if surface > 0.0 and isolume > 0.0:
        return wp.log(surface / isolume) / k_d
    return -wp.inf


@wp.func
def target_depth(tau_t: float, i0: float, isolume: float, k_d: float, h: float, rule: int) -> float:
    """z_*(t) (paper Eq. 2) by ``rule``, with z_iso = ``isolume_depth``:

    - niche floor: max(H, z_iso) while the surface is brighter than I_*, else H: the target is
      the isolume where it lies below the nocturnal niche H, H otherwise;
    - isolume: z_iso while the surface is brighter than I_* (the isolume lies in the water), else H;
    - printed: z_iso whenever tau(t) > 0 (above the surface, so that no swimmer lies above it,
      while the surface is dimmer than I_*), H when tau(t) = 0.
    """
    z_iso = isolume_depth(tau_t, i0, isolume, k_d)
    if rule == TARGET_PRINTED:
        return wp.where(tau_t > 0.0, z_iso, h)
    if i0 * tau_t > isolume:
        if rule == TARGET_ISOLUME:
            return z_iso
        return wp.max(h, z_iso)
    return h
