"""The periodic geometry of the water column, its surface and its open bottom, and where a
swimmer goes in the hash grid.

x and y are periodic on [0, lx) x [0, ly); z is depth, not periodic: the surface z = 0 is not
crossed, and a swimmer that passes the bottom z = lz has left the column.
"""

import math

import warp as wp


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
def nearest_image(d: wp.vec3, lx: float, ly: float) -> wp.vec3:
    """Separation d with the nearest image in x and y however many periods it spans (a displacement
    less a drift of the lists' frame that may have crossed the box many times); none in z."""
    return wp.vec3(d[0] - lx * wp.round(d[0] / lx), d[1] - ly * wp.round(d[1] / ly), d[2])


@wp.func
def wrap_into_box(p: wp.vec3, lx: float, ly: float) -> wp.vec3:
    """Point p with x and y folded into [0, lx) x [0, ly) (z as it is)."""
    x = p[0] - lx * wp.floor(p[0] / lx)
    y = p[1] - ly * wp.floor(p[1] / ly)
    # rounding may leave a point just below 0 at the side's end
    return wp.vec3(wp.where(x >= lx, 0.0, x), wp.where(y >= ly, 0.0, y), p[2])


@wp.func
def at_surface(q: wp.vec3) -> wp.vec3:
    """The surface is not crossed: z <- max(z, 0)."""
    return wp.vec3(q[0], q[1], wp.max(q[2], 0.0))


@wp.func
def through_bottom(q: wp.vec3, lz: float, park_depth: float):
    """A swimmer below the open bottom z = lz has left the column: it is parked at ``park_depth``,
    out of every swimmer's reach. Returns the position and whether it left."""
    exited = q[2] > lz
    if exited:
        q = wp.vec3(q[0], q[1], park_depth)
    return q, exited


@wp.func
def periodic_wrap(q: wp.vec3, lx: float, ly: float):
    """A step's end q folded into the box, q having moved less than a period from inside it:
    returns q, the periodic images it crossed in x and y (-1, 0 or 1 each) and whether it crossed
    any."""
    image = wp.vec2i(0, 0)
    wrapped = False
    if q[0] >= lx:
        q = wp.vec3(q[0] - lx, q[1], q[2])
        image = wp.vec2i(1, 0)
        wrapped = True
    elif q[0] < 0.0:
        q = wp.vec3(q[0] + lx, q[1], q[2])
        image = wp.vec2i(-1, 0)
        wrapped = True
    if q[1] >= ly:
        q = wp.vec3(q[0], q[1] - ly, q[2])
        image = image + wp.vec2i(0, 1)
        wrapped = True
    elif q[1] < 0.0:
        q = wp.vec3(q[0], q[1] + ly, q[2])
        image = image + wp.vec2i(0, -1)
        wrapped = True
    return q, image, wrapped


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
