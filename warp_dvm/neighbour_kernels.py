"""Kernels of the neighbour lists: the hash-grid build's points, the list build (a walk of the
grid a row of cells at a time, see ``hashgrid_layout``), the pass of the fast swimmers and the
cell-order sort of the slots.

A pair is listed when closer than cutoff + b_i + b_j, b the displacement budgets
(``Swarm.budget``); the step stops a group at the step where a swimmer has moved more than its
budget since the build, so no pair can come within the cutoff unlisted. The few fast phenotypes
(of large budgets: they would force a rebuild every few steps with the budget of the rest) have a
pass of their own, so that every other swimmer looks only as far as cutoff + its budget +
``budget_split``.
"""

import warp as wp

from .control import BUILT_AT, FAST, LIST_BUILDS, OVERFLOW, REBUILD, STEP
from .geometry import grid_point, minimum_image
from .hashgrid_layout import (
    cell_run_points,
    grid_cell_ends,
    grid_cell_starts,
    grid_cell_width_inv,
    grid_coordinate,
    grid_dims,
    grid_point_ids,
    periodic_cell,
    point_id,
)
from .parameters import ModelParams
from .slots import Swarm, in_replica, load_position, replica_of, store_position, with_w, xyz
from .warp_settings import KERNEL_OPTIONS

wp.set_module_options(KERNEL_OPTIONS)


@wp.func
def next_cell(c: int, cells: int) -> int:
    """The folded cell coordinate after c (in [0, cells))."""
    return wp.where(c + 1 == cells, 0, c + 1)


@wp.func
def gap_to_cell(g: float, c: int) -> float:
    """How far grid coordinate g (in cell widths) lies from cell c, the interval [c, c + 1)."""
    return wp.max(wp.max(float(c) - g, g - float(c + 1)), 0.0)


@wp.func
def filed_at(p: wp.vec3, replica: int, params: ModelParams) -> wp.vec3:
    """Where a swimmer of ``replica`` at p is filed in the hash grid (and queried from)."""
    return grid_point(p, params.grid_scale_x, params.grid_scale_y, float(replica) * params.replica_offset)


@wp.kernel
def write_grid_points(params: ModelParams, control: wp.array(dtype=int), swarm: Swarm,
                      positions: wp.array(dtype=wp.vec4), points: wp.array(dtype=wp.vec3)):
    """Points for a hash-grid build (the first step of a list build): the positions when the
    lists are due (``control[REBUILD]``), else those of the last build, so that the grid
    is built again as it was and stays the lists' grid."""
    i = wp.tid()
    p = xyz(swarm.position_at_build[i])
    if control[REBUILD] != 0:
        p = xyz(positions[i])
    points[i] = filed_at(p, replica_of(i, params.n_per_replica), params)


@wp.kernel
def gather_grid_reach(params: ModelParams, control: wp.array(dtype=int), grid: wp.uint64, swarm: Swarm,
                      positions: wp.array(dtype=wp.vec4), grid_reach: wp.array(dtype=wp.vec4)):
    """(x, y, z, b_j) of every slot in the grid's sorted order, b_j its displacement budget: a
    list build then reads a cell's candidates one after another, each in one load, and looks up a
    candidate's slot only when listing it. Nothing when the lists are not due."""
    if control[REBUILD] == 0:
        return
    k = wp.tid()
    if k == 0:
        control[FAST] = 0  # the list build counts them again
    j = point_id(grid_point_ids(grid), k)
    store_position(grid_reach, k, with_w(xyz(load_position(positions, j)), swarm.budget[j]))


@wp.func
def separation2(p: wp.vec3, q: wp.vec3, params: ModelParams) -> float:
    """|p - q|^2 with the minimum image; infinite when q has left the column (parked)."""
    d = minimum_image(p - q, params.lx, params.ly)
    return wp.where(q[2] <= params.lz, wp.dot(d, d), float(wp.inf))


@wp.func
def within_reach(r2: float, b_i: float, b_j: float, params: ModelParams) -> bool:
    """Whether j (budget b_j), at squared separation r2 from i, belongs in i's list:
    r < cutoff + b_i + b_j."""
    reach = params.cutoff + b_i + b_j
    return r2 < reach * reach


@wp.func
def is_fast(b: float, params: ModelParams) -> bool:
    """Whether a swimmer of budget b is fast: one whose partners do not look for it (they look
    only as far as cutoff + their budget + ``budget_split``), so it lists itself in theirs.
    The list build, the fast pass and the candidates' budgets in ``grid_reach`` all read b from
    ``Swarm.budget``, so they agree on it bit for bit."""
    return b > params.budget_split


@wp.func
def query_cells(f: wp.vec3, max_reach: float, inv: float, dims: wp.vec3i):
    """The cells of ``wp.hash_grid_query(grid, f, max_reach)`` (``inv``: the inverse cell width,
    ``dims``: the grid's cells), unfolded: the first and last in x, y and z, the last cut to at
    most a grid's width; and whether the query may be cut to the sphere of its reach, which it may
    not where it wraps onto itself (a grid of fewer cells than the query spans: a row then stands
    for several images of the box)."""
    lo = wp.vec3i(grid_coordinate((f[0] - max_reach) * inv), grid_coordinate((f[1] - max_reach) * inv),
                  grid_coordinate((f[2] - max_reach) * inv))
    hi = wp.vec3i(grid_coordinate((f[0] + max_reach) * inv), grid_coordinate((f[1] + max_reach) * inv),
                  grid_coordinate((f[2] + max_reach) * inv))
    trim = hi[0] < lo[0] + dims[0] and hi[1] < lo[1] + dims[1] and hi[2] < lo[2] + dims[2]
    hi = wp.vec3i(wp.min(hi[0], lo[0] + dims[0] - 1), wp.min(hi[1], lo[1] + dims[1] - 1),
                  wp.min(hi[2], lo[2] + dims[2] - 1))
    return lo, hi, trim


@wp.func
def list_row(i: int, r: int, p: wp.vec3, b_i: float, fast_partners: bool, count: int, first: int, last: int,
             cx: int, row: int, dim_x: int, params: ModelParams, swarm: Swarm, starts: wp.uint64, ends: wp.uint64,
             ids: wp.uint64, grid_reach: wp.array(dtype=wp.vec4)) -> int:
    """Adds to i's list (``count`` long so far; i of replica r) its partners in cells ``first``..
    ``last`` of a row of the grid (x unfolded; ``cx``: the folded first, ``row``: the row's first
    cell; ``starts``, ``ends``, ``ids``: the grid's cell ranges and point ids), fast
    (``fast_partners``) or not, those closer than cutoff + b_i + b_j. Returns the list's new
    length."""
    x = first
    while x <= last:
        # cells x.. of this row up to the periodic seam (or the last) are consecutive
        run = wp.min(last - x, dim_x - 1 - cx)
        span = cell_run_points(starts, ends, row + cx, row + cx + run)
        for k in range(span[0], span[1]):
            q_b = load_position(grid_reach, k)  # the position and the budget in one load
            if within_reach(separation2(p, xyz(q_b), params), b_i, q_b[3], params) and is_fast(
                    q_b[3], params) == fast_partners:
                j = point_id(ids, k)
                if j != i and in_replica(j, r, params.n_per_replica):
                    if count < params.neighbour_capacity:
                        swarm.neighbours[count, i] = j
                    count += 1
        x += run + 1
        cx = 0  # a run ends early only at the seam
    return count


@wp.func
def list_partners(i: int, p: wp.vec3, b_i: float, fast_partners: bool, count: int,
                  params: ModelParams, swarm: Swarm, grid: wp.uint64, grid_reach: wp.array(dtype=wp.vec4)) -> int:
    """Adds to i's list (``count`` long so far) its partners j that are fast (``fast_partners``)
    or not: those closer than cutoff + b_i + b_j, found by walking the hash grid a row of cells at
    a time (``grid_reach``: the positions and budgets in the grid's order) as far as b_j can be:
    the largest budget for fast partners, the split for the others. Returns the list's new length
    (it may exceed the capacity)."""
    # the longest reach of i, with the rounding of the grid and of the budgets
    partner_budget = wp.where(fast_partners, params.budget_max, params.budget_split)
    max_reach = params.cutoff + b_i + partner_budget + params.grid_rounding
    r = replica_of(i, params.n_per_replica)
    f = filed_at(p, r, params)
    dims = grid_dims(grid)
    inv = grid_cell_width_inv(grid)
    g = f * inv  # in cell widths
    starts, ends, ids = grid_cell_starts(grid), grid_cell_ends(grid), grid_point_ids(grid)
    # the cells the reach meets, in the query's order: x fastest, then y, z
    lo, hi, trim = query_cells(f, max_reach, inv, dims)
    # in squared physical cell widths (grid x and y are the physical ones scaled by
    # grid_scale_x and grid_scale_y): the reach, and how far the row ends lie in x
    pad = params.grid_rounding * inv
    reach2 = (max_reach * inv) * (max_reach * inv)
    gap_first = wp.max(gap_to_cell(g[0], lo[0]) - pad, 0.0) / params.grid_scale_x
    gap_last = wp.max(gap_to_cell(g[0], hi[0]) - pad, 0.0) / params.grid_scale_x
    # the cells folded into the grid, once: the walk then steps through them (a modulo is
    # some twenty instructions)
    cell_x0 = periodic_cell(lo[0], dims[0])
    cell_y0 = periodic_cell(lo[1], dims[1])
    cell_z = periodic_cell(lo[2], dims[2])
    for z in range(lo[2], hi[2] + 1):
        dz = wp.max(gap_to_cell(g[2], z) - pad, 0.0)
        cell_y = cell_y0
        for y in range(lo[1], hi[1] + 1):
            # the row's end cells out of reach are left out (selects, not branches: the CPU
            # would mispredict them)
            dy = wp.max(gap_to_cell(g[1], y) - pad, 0.0) / params.grid_scale_y
            left = reach2 - dy * dy - dz * dz  # the squared reach left in x
            first = wp.where(trim and gap_first * gap_first >= left, lo[0] + 1, lo[0])
            last = wp.where(trim and gap_last * gap_last >= left, hi[0] - 1, hi[0])
            last = wp.where(trim and left <= 0.0, first - 1, last)
            cx = wp.where(first == lo[0], cell_x0, next_cell(cell_x0, dims[0]))
            count = list_row(i, r, p, b_i, fast_partners, count, first, last, cx,
                             (cell_z * dims[1] + cell_y) * dims[0], dims[0], params, swarm, starts, ends, ids,
                             grid_reach)
            cell_y = next_cell(cell_y, dims[1])
        cell_z = next_cell(cell_z, dims[2])
    return count


@wp.kernel
def build_neighbour_list(params: ModelParams, control: wp.array(dtype=int), swarm: Swarm, grid: wp.uint64,
                         positions: wp.array(dtype=wp.vec4), grid_reach: wp.array(dtype=wp.vec4),
                         flags: wp.array(dtype=int), fast_slots: wp.array(dtype=int)):
    """Every swimmer's partners that are not fast: those closer than cutoff + b_i + b_j (the
    budgets), from a hash grid built from the same positions (``grid_reach``: them and their
    budgets in the grid's order, ``gather_grid_reach``); the fast swimmers are written to
    ``fast_slots`` (``control[FAST]`` of them) for ``list_fast_partners``, which completes the
    lists. Also records the positions and budgets at the build (for the step's stop test). Nothing
    when the lists are not due (``control[REBUILD]``).

    The few fast phenotypes (of large budgets: they would force a rebuild every few steps with
    the budget of the rest) are left to a pass of their own, so that every other swimmer looks
    only as far as cutoff + its budget + ``budget_split`` and a warp's swimmers walk alike."""
    if control[REBUILD] == 0:
        return
    i = wp.tid()
    if i == 0:
        flags[LIST_BUILDS] = flags[LIST_BUILDS] + 1
        control[BUILT_AT] = control[STEP]
    p = xyz(load_position(positions, i))
    b_i = swarm.budget[i]
    swarm.position_at_build[i] = with_w(p, b_i)
    count = int(0)
    if p[2] <= params.lz:
        if is_fast(b_i, params):
            fast_slots[wp.atomic_add(control, FAST, 1)] = i
        count = list_partners(i, p, b_i, False, count, params, swarm, grid, grid_reach)
    if count > params.neighbour_capacity:
        flags[OVERFLOW] = 1
    swarm.neighbour_count[i] = count


@wp.func
def list_in(swarm: Swarm, i: int, j: int, params: ModelParams, flags: wp.array(dtype=int)):
    """Adds j to i's list (from another thread than i's: atomic, in no fixed order; the forces'
    fixed-point sums do not depend on it)."""
    place = wp.atomic_add(swarm.neighbour_count, i, 1)
    if place < params.neighbour_capacity:
        swarm.neighbours[place, i] = j
    else:
        flags[OVERFLOW] = 1


@wp.kernel
def list_fast_partners(params: ModelParams, control: wp.array(dtype=int), swarm: Swarm, grid: wp.uint64,
                       positions: wp.array(dtype=wp.vec4), grid_reach: wp.array(dtype=wp.vec4),
                       flags: wp.array(dtype=int), fast_slots: wp.array(dtype=int)):
    """After ``build_neighbour_list``, one thread for each fast swimmer i: i lists itself in the
    list of each partner it has (none of them fast), then adds its fast partners to its own list,
    those closer than cutoff + b_i + b_j, looked for as far as cutoff + b_i + the largest budget.
    A list then holds every partner within reach, as if every swimmer had looked that far.
    Nothing when the lists are not due."""
    t = wp.tid()
    if control[REBUILD] == 0 or t >= control[FAST]:
        return
    i = fast_slots[t]
    p = xyz(load_position(positions, i))
    b_i = swarm.budget[i]
    count = swarm.neighbour_count[i]
    if count <= params.neighbour_capacity:
        for k in range(count):
            list_in(swarm, swarm.neighbours[k, i], i, params, flags)
    else:  # i's own list overflowed: its partners from the grid
        r = replica_of(i, params.n_per_replica)
        reach = params.cutoff + b_i + params.budget_split + params.grid_rounding
        query = wp.hash_grid_query(grid, filed_at(p, r, params), reach)
        j = int(0)
        while wp.hash_grid_query_next(query, j):
            if j != i and in_replica(j, r, params.n_per_replica):
                b_j = swarm.budget[j]
                q = xyz(load_position(positions, j))
                if not is_fast(b_j, params) and within_reach(separation2(p, q, params), b_i, b_j, params):
                    list_in(swarm, j, i, params, flags)
    count = list_partners(i, p, b_i, True, count, params, swarm, grid, grid_reach)
    if count > params.neighbour_capacity:
        flags[OVERFLOW] = 1
    swarm.neighbour_count[i] = count


@wp.func
def spread_bits(v: wp.int64) -> wp.int64:
    """The low 32 bits of v spaced out: bit k moves to bit 2k (for a Morton code)."""
    x = v & wp.int64(0xFFFFFFFF)
    x = (x | (x << wp.int64(16))) & wp.int64(0x0000FFFF0000FFFF)
    x = (x | (x << wp.int64(8))) & wp.int64(0x00FF00FF00FF00FF)
    x = (x | (x << wp.int64(4))) & wp.int64(0x0F0F0F0F0F0F0F0F)
    x = (x | (x << wp.int64(2))) & wp.int64(0x3333333333333333)
    return (x | (x << wp.int64(1))) & wp.int64(0x5555555555555555)


@wp.kernel
def cell_order_keys(params: ModelParams, positions: wp.array(dtype=wp.vec4), swarm: Swarm, nx: int, ny: int,
                    nz: int, depth_shift: int, replica_shift: int, keys: wp.array(dtype=wp.int64),
                    order: wp.array(dtype=int)):
    """Sort key (replica, depth cell, Morton code of the x and y cells) of each slot: replicas
    stay contiguous, each a stack of horizontal slabs one cell deep (so a layer is contiguous
    too), and within a slab the cells go in Z order, so that a block of consecutive slots covers
    a compact patch, whose neighbours lie in a few compact patches of memory rather than in long
    rows. The cells are those of one replica's column, unshifted and unaliased (nz = the
    column's cells), not the hash grid's."""
    i = wp.tid()
    g = grid_point(xyz(positions[i]), params.grid_scale_x, params.grid_scale_y, 0.0) / params.grid_width
    cx = wp.clamp(int(wp.floor(g[0])), 0, nx - 1)
    cy = wp.clamp(int(wp.floor(g[1])), 0, ny - 1)
    cz = wp.clamp(int(wp.floor(g[2])), 0, nz - 1)
    patch = spread_bits(wp.int64(cx)) | (spread_bits(wp.int64(cy)) << wp.int64(1))
    keys[i] = ((wp.int64(replica_of(i, params.n_per_replica)) << wp.int64(replica_shift))
               | (wp.int64(cz) << wp.int64(depth_shift)) | patch)
    order[i] = i


@wp.kernel
def gather_swarm(order: wp.array(dtype=int), positions: wp.array(dtype=wp.vec4), swarm: Swarm,
                 sorted_positions: wp.array(dtype=wp.vec4), sorted_swarm: Swarm):
    """Slot k of the sorted copy takes the swimmer of slot order[k]."""
    k = wp.tid()
    src = order[k]
    sorted_positions[k] = positions[src]
    sorted_swarm.orientation[k] = swarm.orientation[src]
    sorted_swarm.image[k] = swarm.image[src]
    sorted_swarm.swimmer[k] = swarm.swimmer[src]
    sorted_swarm.budget[k] = swarm.budget[src]


@wp.kernel
def copy_swarm(positions: wp.array(dtype=wp.vec4), swarm: Swarm,
               to_positions: wp.array(dtype=wp.vec4), to_swarm: Swarm):
    k = wp.tid()
    to_positions[k] = positions[k]
    to_swarm.orientation[k] = swarm.orientation[k]
    to_swarm.image[k] = swarm.image[k]
    to_swarm.swimmer[k] = swarm.swimmer[k]
    to_swarm.budget[k] = swarm.budget[k]
