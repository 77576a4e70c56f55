"""WCA excluded volume (paper Eqs. 6-7) and the periodic geometry it needs.

Pair forces are summed in 64-bit fixed point: integer addition is associative, so the
total force on a swimmer does not depend on the order its neighbours are visited in.
That order changes with the cell sort, with the neighbour-list rebuild schedule and with
the batching of replicas; the results do not.
"""

import math

import warp as wp

#: Fixed-point scale of the force sums: 2^32 units per unit force (resolution 2.3e-10,
#: range +-2.1e9, far beyond any force a resolved step can have).
FORCE_SCALE = wp.constant(4294967296.0)
FORCE_SCALE_INV = wp.constant(1.0 / 4294967296.0)

vec3l = wp.types.vector(length=3, dtype=wp.int64)


@wp.func
def minimum_image(d: wp.vec3, lx: float, ly: float) -> wp.vec3:
    """Separation d of two points of the box, with the minimum image in x and y; none in z.

    Both points lie in [0, lx) x [0, ly), so one conditional shift per axis suffices.
    """
    x = d[0]
    y = d[1]
    if x > 0.5 * lx:
        x -= lx
    elif x < -0.5 * lx:
        x += lx
    if y > 0.5 * ly:
        y -= ly
    elif y < -0.5 * ly:
        y += ly
    return wp.vec3(x, y, d[2])


@wp.func
def wca_force(d: wp.vec3, r2: float, epsilon: float) -> wp.vec3:
    """Force on i from j, -grad_i U_WCA, at separation d = r_i - r_j with |d|^2 = r2 < 2^(1/3).

    U = 4 eps [(sigma/r)^12 - (sigma/r)^6] + eps, so F = 24 eps [2 (sigma/r)^12 - (sigma/r)^6] d / r^2
    (sigma = 1).
    """
    inv_r2 = 1.0 / r2
    inv_r6 = inv_r2 * inv_r2 * inv_r2
    return (24.0 * epsilon * inv_r6 * (2.0 * inv_r6 - 1.0) * inv_r2) * d


@wp.func
def quantize_force(f: wp.vec3) -> vec3l:
    """A force in fixed point (see the module docstring)."""
    return vec3l(wp.int64(f[0] * FORCE_SCALE), wp.int64(f[1] * FORCE_SCALE), wp.int64(f[2] * FORCE_SCALE))


@wp.func
def dequantize_force(f: vec3l) -> wp.vec3:
    return wp.vec3(wp.float32(f[0]), wp.float32(f[1]), wp.float32(f[2])) * FORCE_SCALE_INV


@wp.func
def grid_point(p: wp.vec3, scale_x: float, scale_y: float, z_offset: float) -> wp.vec3:
    """Where swimmer position p goes in the hash grid.

    x and y are scaled so that a whole number of cells spans lx and ly whatever their ratio
    (``HashGrid`` has one cell width): the grid's own wrap, cell index modulo the grid
    dimension, is then the periodic wrap of the box. z is shifted by the replica's offset, so
    that the replicas of a batch are filed in different cells (z is not periodic).
    """
    return wp.vec3(p[0] * scale_x, p[1] * scale_y, p[2] + z_offset)


def grid_cells(length: float, min_width: float) -> int:
    """Cells along a periodic side, each at least ``min_width`` wide, that tile it exactly."""
    return max(1, int(math.floor(length / min_width * (1.0 - 1e-6))))
