"""The day-night light field and the target depth (paper Eqs. 1-2), as Warp functions.

Depth z is positive downward from the surface z = 0; time t is in tau_G.
"""

import warp as wp

from .rules import I_STAR_REFERENCES, TARGET_RULES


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


# ---------------------------------------------------------------------------- the environment
@wp.struct
class Environment:
    """The light field and the niche of one parameter set (a batch may hold several)."""

    light_on: int  # 0: permanent night (z_* = H, dI/dt = 0)
    i0: float
    k_d: float
    tau_day: float
    phase: float
    tau0: float
    b: float
    i_star: float
    i_star_relative_to: int  # config.I_STAR_REFERENCES
    h: float  # the nocturnal niche H
    target_rule: int  # config.TARGET_RULES
    strategy_on: int  # 0: no photokinetic velocity (w = 0)


@wp.struct
class DayState:
    """The light field at one step, shared by every swimmer of a parameter set: z_*(t) (Eq. 2),
    the isolume z_iso(t) (I >= I_* above it; -inf in the dark), I_*(t), tau(t), d tau / dt (Eq. 1)
    and the time of day (the fraction of the day, in [0, 1))."""

    z_star: float
    z_iso: float
    isolume: float
    tau: float
    tau_rate: float
    time_of_day: float


@wp.struct
class LocalLight:
    """The light as one swimmer senses it at one step: what a swimming strategy may respond to."""

    intensity: float  # I(z, t)
    rate: float  # dI/dt (z, t)
    k_d: float  # attenuation [1 / sigma]
    isolume: float  # I_*(t)
    z_iso: float  # depth of the isolume I = I_* (-inf in the dark)
    z_star: float  # the target depth z_*(t) (Eq. 2)
    time_of_day: float  # fraction of the day, in [0, 1); midday at (phi / 2 pi + 1 / 4) mod 1


@wp.func
def day_state_at(step: int, dt: float, env: Environment) -> DayState:
    """The light field at t = step dt (Eqs. 1-2); in permanent night z_* = H, z_iso = -inf and
    every rate is 0."""
    day = DayState()
    day.z_star = env.h
    day.z_iso = -wp.inf
    day.isolume = env.i_star * env.i0
    day.tau = 0.0
    day.tau_rate = 0.0
    days = wp.float64(step) * wp.float64(dt) / wp.float64(env.tau_day)
    day.time_of_day = wp.float32(days - wp.floor(days))
    if env.light_on != 0:
        theta = day_phase(step, dt, env.tau_day, env.phase)
        day.tau = day_cycle(theta, env.tau0, env.b)
        day.tau_rate = day_cycle_rate(theta, env.tau0, env.b, env.tau_day)
        day.isolume = isolume_intensity(day.tau, env.i0, env.i_star, env.i_star_relative_to)
        day.z_iso = isolume_depth(day.tau, env.i0, day.isolume, env.k_d)
        day.z_star = target_depth(day.tau, env.i0, day.isolume, env.k_d, env.h, env.target_rule)
    return day


@wp.func
def light_at(z: float, day: DayState, env: Environment) -> LocalLight:
    """I and dI/dt at depth z on the day ``day``, with what the strategy may also use."""
    here = LocalLight()
    attenuation = env.i0 * wp.exp(-env.k_d * z)
    here.intensity = attenuation * day.tau
    here.rate = attenuation * day.tau_rate
    here.k_d = env.k_d
    here.isolume = day.isolume
    here.z_iso = day.z_iso
    here.z_star = day.z_star
    here.time_of_day = day.time_of_day
    return here
