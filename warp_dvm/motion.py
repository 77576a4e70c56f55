"""Equations of motion of one swimmer (paper Eqs. 4-5), as Warp functions.

    r <- r + dt [u0 p + F / gamma_T + w up]
    p <- normalize(R_noise p + (dt / tau_G) (up - (up . p) p))

with up = (0, 0, -1) (z is depth). R_noise is the exact rotation of p by the tangent
vector sqrt(2 D_R dt) xi x p, xi ~ N(0, I_3): the component of xi along p does not
act, so one normal pair in the plane normal to p (Marsaglia's polar method) draws it exactly.
"""

import warp as wp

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
