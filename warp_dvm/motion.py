"""Equations of motion of one swimmer (paper Eqs. 4-5), as Warp functions.

    r <- r + dt [u0 p + F / gamma_T + w up]
    p <- normalize(R_noise p + (dt / tau_G) (up - (up . p) p))

with up = (0, 0, -1) (z is depth). R_noise is the exact rotation of p by the tangent
vector sqrt(2 D_R dt) xi x p, xi ~ N(0, I_3): the component of xi along p does not
act, so one normal pair in the plane normal to p (Marsaglia's polar method) draws it exactly.
"""

import warp as wp

from .random import unit_disk_point

#: The upward unit vector: z is depth, positive downward.
UP = wp.constant(wp.vec3(0.0, 0.0, -1.0))


@wp.func
def tangent_basis_first(p: wp.vec3) -> wp.vec3:
    """First vector of an orthonormal basis of the plane normal to unit p (Duff et al. 2017)."""
    sign = wp.where(p[2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + p[2])
    b = p[0] * p[1] * a
    return wp.vec3(1.0 + sign * p[0] * p[0] * a, sign * b, -sign * p[0])


@wp.func
def tangent_basis_second(p: wp.vec3) -> wp.vec3:
    """Second vector of the basis of :func:`tangent_basis_first`: (e1, e2, p) is right-handed."""
    sign = wp.where(p[2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + p[2])
    b = p[0] * p[1] * a
    return wp.vec3(b, sign + p[1] * p[1] * a, -p[1])


@wp.func
def rotational_diffusion_step(p: wp.vec3, amplitude: float, radius: float, cos_a: float, sin_a: float) -> wp.vec3:
    """Rotate unit p by the tangent vector amplitude * radius * (cos_a e1 + sin_a e2).

    With amplitude = sqrt(2 D_R dt), a Rayleigh radius and a uniform direction (cos_a, sin_a),
    the rotation vector is sqrt(2 D_R dt) xi_perp, xi_perp a standard normal of the tangent
    plane: the paper's rotational noise term xi x p, applied as an exact rotation.
    """
    theta = amplitude * radius
    m = cos_a * tangent_basis_first(p) + sin_a * tangent_basis_second(p)
    return wp.cos(theta) * p + wp.sin(theta) * m


@wp.func
def gyrotactic_torque(p: wp.vec3, gyrotactic_rate: float) -> wp.vec3:
    """Gyrotactic reorientation (up - (up . p) p) / tau_G; ``gyrotactic_rate`` = 1 / tau_G."""
    return gyrotactic_rate * (UP - wp.dot(UP, p) * p)


@wp.func
def swimming_velocity(p: wp.vec3, u0: float, force: wp.vec3, gamma_t: float, w: float) -> wp.vec3:
    """dr/dt = u0 p + F / gamma_T + w up (paper Eq. 4)."""
    return u0 * p + force / gamma_t + w * UP


@wp.func
def rotational_noise(p: wp.vec3, amplitude: float, state: wp.uint32):
    """Unit p turned by its rotational noise (:func:`rotational_diffusion_step`, amplitude =
    sqrt(2 D_R dt)), the normal pair drawn from the random stream ``state``; returns the turned p
    and the advanced state."""
    u, v, s2, state = unit_disk_point(state)
    inv = 1.0 / wp.sqrt(s2)
    return rotational_diffusion_step(p, amplitude, wp.sqrt(-2.0 * wp.log(s2)), u * inv, v * inv), state


@wp.func
def translational_noise(state: wp.uint32, amplitude: float) -> wp.vec3:
    """sqrt(2 D_T dt) xi, xi ~ N(0, I_3) (``amplitude`` = sqrt(2 D_T dt)): two normal pairs from
    the random stream ``state``, of which three normals are used."""
    u1, v1, t1, state = unit_disk_point(state)
    u2, v2, t2, state = unit_disk_point(state)
    f1 = wp.sqrt(-2.0 * wp.log(t1) / t1)
    f2 = wp.sqrt(-2.0 * wp.log(t2) / t2)
    return amplitude * wp.vec3(u1 * f1, v1 * f1, u2 * f2)
