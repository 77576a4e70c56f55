"""Warp kernels: the one step kernel, the neighbour-list build, the initial state and the
on-device observers. The physics lives in the small functions of ``light``, ``strategy``,
``motion`` and ``interaction``; the kernels only wire them together.

Memory layout: swimmer data live in *slots*. Every ``performance.sort_every`` steps the slots
are re-sorted into cell order (``cell_order_keys``; for memory locality), so a slot holds any
swimmer of its replica; ``swimmer`` maps a slot to its global id ``replica * n + local``.
Replica r always holds slots [r n, (r + 1) n), so the slot tells the replica. Random streams,
phenotypes and tracks are keyed by the id, never by the slot. A slot's position is a ``vec4``
(x, y, z, w_down,i): the phenotype travels with the position, so that one 16-byte load brings a
neighbour's position and its displacement budget (``load_position``; HOOMD-blue's ``postype``
does the same).
"""

import warp as wp

from .interaction import dequantize_force, grid_point, minimum_image, quantize_force, vec3l, wca_force
from .light import (
    day_cycle,
    day_cycle_rate,
    day_phase,
    isolume_depth,
    isolume_intensity,
    light_intensity_rate,
    target_depth,
)
from .motion import UP, gyrotactic_torque, rotational_diffusion_step, swimming_velocity
from .random import STREAM_MOTION, STREAM_PHENOTYPE, STREAM_PLACEMENT, rayleigh, stream_state, unit_disk_point
from .strategy import surface_condition, too_bright, vertical_swimming_velocity

# forward kernels only (no autodiff): half the compile time; -O3 on the CPU as on CUDA.
# fast_math (CUDA only; the CPU build ignores it): hardware sin, cos, exp and log, approximate
# division and square root, denormals flushed to zero. Still float32, still deterministic, and
# NaN and infinity are kept (the fault check needs them). It pays 7-20 % on an H100
# (docs/performance.md); the physics tests pass with it on CUDA.
wp.set_module_options({"enable_backward": False, "optimization_level": 3, "fast_math": True})

#: Flags set on the device and read by the host at the end of each advance.
FLAG_OVERFLOW = 0  # a neighbour list overflowed its capacity (the grid fallback kept forces exact)
FLAG_FAULT = 1  # a non-finite state or a step longer than the fault distance
COUNT_LIST_BUILDS = 2  # how many neighbour-list builds there have been (a statistic)
N_FLAGS = 3
#: The group control, one small int array on the device that the steps and the list builds
#: read and write, so that groups of steps follow one another with no host read in between:
CONTROL_STEP = 0  # the step of the next group's first step
CONTROL_STOP = 1  # the offset of the step of this group that used up a swimmer's budget
CONTROL_END = 2  # steps from this one on do nothing (the end of the host's span of steps)
CONTROL_REBUILD = 3  # 1 when the lists are due to be rebuilt after this group
CONTROL_BUILT_AT = 4  # the step of the last list build
CONTROL_INTERVAL = 5  # steps from a list build to the stop that called for the next (0: none yet)
CONTROL_FAST = 6  # how many fast swimmers (budget above ``budget_split``) the last list build found
N_CONTROL = 7
#: ``control[CONTROL_STOP]`` of a group that no step has stopped, and an ``end`` never reached.
NO_STOP = wp.constant(2147483647)
#: Fixed-point scale of the summed up.p (per swimmer in [-1, 1]).
UP_SCALE = wp.constant(1073741824.0)


@wp.struct
class ModelParams:
    """Every scalar of the model and the engine, in simulation units (sigma, tau_G)."""

    lx: float
    ly: float
    lz: float
    park_depth: float  # where exited swimmers are parked, below the bottom and beyond any cutoff
    dt: float
    u0: float
    w_up: float
    gamma_t: float
    gyrotactic_rate: float  # 1 / tau_G, 0 without gyrotaxis
    translational_amplitude: float  # sqrt(2 D_T dt)
    light_on: int
    i0: float
    k_d: float
    tau_day: float
    phase: float
    tau0: float
    b: float
    i_star: float
    i_star_relative_to: int  # light.I_STAR_OF_*
    strategy_on: int
    h: float
    sensitivity: float  # L
    rheobase: float  # R
    target_rule: int  # light.TARGET_*
    branch_rule: int  # strategy.BRANCH_*
    surface_rule: int  # strategy.SURFACE_*
    interaction_on: int
    epsilon: float
    cutoff: float  # 2^(1/6) sigma
    cutoff2: float
    budget_per_speed: float  # displacement budget per unit of a swimmer's top speed [tau_G]
    budget_max: float  # the largest budget of any swimmer [sigma]
    budget_cap: float  # no budget is larger [sigma]
    budget_split: float  # a swimmer of a larger budget is fast: it finds its partners, they do not find it [sigma]
    grid_width: float  # cell width in grid coordinates
    replica_offset: float  # z shift in the grid from one replica to the next [sigma]
    grid_rounding: float  # float32 rounding of the grid coordinates, added to every reach [sigma]
    grid_scale_x: float
    grid_scale_y: float
    neighbour_capacity: int
    n_per_replica: int
    fault_distance: float  # a step longer than this is a numerical fault [sigma]


@wp.struct
class Swarm:
    """Per-slot swimmer data (positions, with the phenotypes w_down,i, are double-buffered and
    passed apart)."""

    orientation: wp.array(dtype=wp.vec3)
    image: wp.array(dtype=wp.vec2i)  # periodic images crossed in x and y, for unwrapped positions
    swimmer: wp.array(dtype=int)  # global id of the swimmer in this slot
    position_at_build: wp.array(dtype=wp.vec3)  # at the last neighbour-list (and hash-grid) build
    neighbour_count: wp.array(dtype=int)
    neighbours: wp.array2d(dtype=int)  # [capacity, slots], column-major for coalesced reads


@wp.struct
class Replicas:
    """Per-replica parameters: only Pe (through D_R) and the seed differ; W enters through w_down,i."""

    seed: wp.array(dtype=wp.uint32)
    rotational_amplitude: wp.array(dtype=float)  # sqrt(2 D_R dt)


# ---------------------------------------------------------------------------- memory
@wp.func_native("""
#if defined(__CUDA_ARCH__)
const float4 v = reinterpret_cast<const float4*>(positions.data)[i];
return wp::vec4(v.x, v.y, v.z, v.w);
#else
return positions.data[i];
#endif
""")
def load_position(positions: wp.array(dtype=wp.vec4), i: int) -> wp.vec4:
    """positions[i] in one 16-byte load on CUDA (Warp's own indexing makes four 4-byte loads,
    which cost a gather of neighbours three times the memory transactions). ``positions`` must
    be contiguous, as all the engine's are."""
    ...


@wp.func_native("""
#if defined(__CUDA_ARCH__)
reinterpret_cast<float4*>(positions.data)[i] = make_float4(value[0], value[1], value[2], value[3]);
#else
positions.data[i] = value;
#endif
""")
def store_position(positions: wp.array(dtype=wp.vec4), i: int, value: wp.vec4):
    """positions[i] = value in one 16-byte store on CUDA (see ``load_position``)."""
    ...


# The list build walks the hash grid a row of cells at a time. Warp's own query
# (wp.hash_grid_query_next) visits the 27 cells around a point one by one, each a round trip for
# its range of points. But the cells of one row in x are neighbours in the grid's sorted order,
# so their points form one contiguous range: a row costs one round trip, with the ranges of its
# cells loaded together. The functions below read the grid's descriptor (Warp's wp::HashGrid,
# the struct that a grid's id points to, on the CPU as on CUDA): its shape, and the addresses
# of its arrays, which a thread reads once. Each row is cut to the cells that the sphere of the
# swimmer's reach meets, and the cells are folded into the grid once per swimmer.
@wp.func_native("""
const wp::HashGrid& g = *reinterpret_cast<const wp::HashGrid*>(grid);
return wp::vec3i(g.dim_x, g.dim_y, g.dim_z);
""")
def grid_dims(grid: wp.uint64) -> wp.vec3i:
    """The cells of a hash grid in x, y and z."""
    ...


@wp.func_native("""
return reinterpret_cast<const wp::HashGrid*>(grid)->cell_width_inv;
""")
def grid_cell_width_inv(grid: wp.uint64) -> float:
    """1 / the cell width of a built hash grid (the float the grid itself files points with)."""
    ...


@wp.func_native("""
return uint64_t(reinterpret_cast<const wp::HashGrid*>(grid)->cell_starts);
""")
def grid_cell_starts(grid: wp.uint64) -> wp.uint64:
    """The address of a hash grid's cell starts (read once, then held in a register)."""
    ...


@wp.func_native("""
return uint64_t(reinterpret_cast<const wp::HashGrid*>(grid)->cell_ends);
""")
def grid_cell_ends(grid: wp.uint64) -> wp.uint64:
    """The address of a hash grid's cell ends."""
    ...


@wp.func_native("""
return uint64_t(reinterpret_cast<const wp::HashGrid*>(grid)->point_ids);
""")
def grid_point_ids(grid: wp.uint64) -> wp.uint64:
    """The address of a hash grid's point ids in its sorted order."""
    ...


@wp.func_native("""
const int* s = reinterpret_cast<const int*>(starts);
const int* e = reinterpret_cast<const int*>(ends);
if (last - first <= 2) {  // a row of at most three cells, the common case, without a loop
    const int s0 = s[first];
    const int e0 = e[first];
    const int s1 = last > first ? s[first + 1] : 0;
    const int e1 = last > first ? e[first + 1] : 0;
    const int s2 = last > first + 1 ? s[first + 2] : 0;
    const int e2 = last > first + 1 ? e[first + 2] : 0;
    const int end = e0 > e1 ? (e0 > e2 ? e0 : e2) : (e1 > e2 ? e1 : e2);
    const int start = e0 > s0 ? s0 : (e1 > s1 ? s1 : s2);
    return wp::vec2i(end > 0 ? start : 0, end);
}
int start = 0x7fffffff;
int end = 0;
#pragma unroll 1
for (int c = first; c <= last; ++c) {
    const int cs = s[c];
    const int ce = e[c];
    if (ce > cs) {
        start = start < cs ? start : cs;
        end = end > ce ? end : ce;
    }
}
return wp::vec2i(end > 0 ? start : 0, end);
""")
def cell_run_points(starts: wp.uint64, ends: wp.uint64, first: int, last: int) -> wp.vec2i:
    """[start, end) in the grid's sorted order of the points of cells first..last, consecutive
    cells of one row (an empty cell has start = end = 0). The points are sorted by cell, so the
    first non-empty cell starts the range and the last one ends it."""
    ...


@wp.func_native("""
return reinterpret_cast<const int*>(ids)[k];
""")
def point_id(ids: wp.uint64, k: int) -> int:
    """The point (slot) at place k of the grid's sorted order."""
    ...


@wp.func
def grid_coordinate(v: float) -> int:
    """The cell coordinate of v (in cell widths), as Warp's hash grid computes it."""
    return int(wp.floor(v))


@wp.func
def periodic_cell(c: int, cells: int) -> int:
    """Cell coordinate c folded into [0, cells), as Warp's hash grid folds it."""
    return (c % cells + cells) % cells


@wp.func
def next_cell(c: int, cells: int) -> int:
    """The folded cell coordinate after c (in [0, cells))."""
    return wp.where(c + 1 == cells, 0, c + 1)


@wp.func
def gap_to_cell(g: float, c: int) -> float:
    """How far grid coordinate g (in cell widths) lies from cell c, the interval [c, c + 1)."""
    return wp.max(wp.max(float(c) - g, g - float(c + 1)), 0.0)


@wp.func
def xyz(p: wp.vec4) -> wp.vec3:
    """The position (x, y, z) of a slot's (x, y, z, w_down,i)."""
    return wp.vec3(p[0], p[1], p[2])


@wp.func
def with_phenotype(p: wp.vec3, w_down: float) -> wp.vec4:
    """(x, y, z, w_down,i), the form of a slot's position."""
    return wp.vec4(p[0], p[1], p[2], w_down)


# ---------------------------------------------------------------------------- physics glue
@wp.struct
class DayState:
    """The light field's quantities at one step that every swimmer shares: z_*(t) (Eq. 2), the
    isolume z_iso(t) (I >= I_* above it; -inf in the dark) and d tau / dt (Eq. 1)."""

    z_star: float
    z_iso: float
    tau_rate: float


@wp.func
def day_state_at(step: int, params: ModelParams) -> DayState:
    """z_*(t), z_iso(t) and d tau / dt at t = step dt (Eqs. 1-2); H, -inf and 0 in permanent night."""
    day = DayState()
    day.z_star = params.h
    day.z_iso = -wp.inf
    day.tau_rate = 0.0
    if params.light_on != 0:
        theta = day_phase(step, params.dt, params.tau_day, params.phase)
        tau_t = day_cycle(theta, params.tau0, params.b)
        day.tau_rate = day_cycle_rate(theta, params.tau0, params.b, params.tau_day)
        isolume = isolume_intensity(tau_t, params.i0, params.i_star, params.i_star_relative_to)
        day.z_iso = isolume_depth(tau_t, params.i0, isolume, params.k_d)
        day.z_star = target_depth(tau_t, params.i0, isolume, params.k_d, params.h, params.target_rule)
    return day


@wp.func
def strategy_velocity(z: float, w_down: float, day: DayState, params: ModelParams) -> float:
    """The photokinetic velocity w of a swimmer at depth z (Eqs. 1-3), on the day ``day``."""
    light_rate = 0.0
    if params.light_on != 0:
        light_rate = light_intensity_rate(z, day.tau_rate, params.i0, params.k_d)
    dive = too_bright(z, day.z_star, day.z_iso, params.branch_rule)
    w = vertical_swimming_velocity(dive, light_rate, params.k_d, params.w_up, w_down,
                                   params.sensitivity, params.rheobase)
    return surface_condition(w, z, params.surface_rule)


@wp.func
def pair_force(p: wp.vec3, q: wp.vec3, params: ModelParams) -> vec3l:
    """WCA force on a swimmer at p from one at q, in fixed point (zero beyond the cutoff)."""
    d = minimum_image(p - q, params.lx, params.ly)
    r2 = wp.dot(d, d)
    if r2 < params.cutoff2:
        return quantize_force(wca_force(d, r2, params.epsilon))
    return vec3l()


@wp.func
def displacement_budget(w_down: float, params: ModelParams) -> float:
    """How far a swimmer may move before the neighbour lists are rebuilt [sigma].

    Proportional to the swimmer's top speed u0 + max(1.5 w_down,i, w_up + w_down,i / 2) (Eq. 3),
    so that the rare fast phenotypes of a Poisson swarm do not force rebuilds for everyone. A
    pair is listed when closer than cutoff + b_i + b_j, so no pair can come within the cutoff
    before one of the two has used up its budget.
    """
    speed = params.u0
    if params.strategy_on != 0:
        speed += wp.max(1.5 * w_down, params.w_up + 0.5 * w_down)
    return wp.min(params.budget_per_speed * speed, params.budget_cap)


@wp.func
def replica_of(slot: int, n_per_replica: int) -> int:
    """The replica of a slot: replica r holds slots [r n, (r + 1) n) (see the module docstring)."""
    return slot / n_per_replica


@wp.func
def in_replica(j: int, replica: int, n_per_replica: int) -> bool:
    """Whether slot j belongs to ``replica`` (slots [replica n, (replica + 1) n))."""
    return j >= replica * n_per_replica and j < (replica + 1) * n_per_replica


@wp.func
def filed_at(p: wp.vec3, replica: int, params: ModelParams) -> wp.vec3:
    """Where a swimmer of ``replica`` at p is filed in the hash grid (and queried from)."""
    return grid_point(p, params.grid_scale_x, params.grid_scale_y, float(replica) * params.replica_offset)


@wp.func
def wca_total_force(i: int, p: wp.vec3, count: int, positions: wp.array(dtype=wp.vec4), swarm: Swarm,
                    grid: wp.uint64, params: ModelParams) -> wp.vec3:
    """F_i = -sum_j grad U_WCA(r_ij) over i's neighbour list (``count`` long at its last build),
    or over the hash grid when the list overflowed. Both visit every pair within the cutoff."""
    total = vec3l()
    if count <= params.neighbour_capacity:
        # two neighbours at a time: both indices, then both positions, are loaded together, so
        # that a list costs half as many round trips to memory
        k = int(0)
        while k + 1 < count:
            j0 = swarm.neighbours[k, i]
            j1 = swarm.neighbours[k + 1, i]
            q0 = load_position(positions, j0)
            q1 = load_position(positions, j1)
            total += pair_force(p, xyz(q0), params)
            total += pair_force(p, xyz(q1), params)
            k += 2
        if k < count:
            total += pair_force(p, xyz(load_position(positions, swarm.neighbours[k, i])), params)
    else:
        # the grid was built with the lists: a neighbour within the cutoff now was filed within
        # cutoff + its budget of p
        r = replica_of(i, params.n_per_replica)
        query = wp.hash_grid_query(grid, filed_at(p, r, params),
                                   params.cutoff + params.budget_max + params.grid_rounding)
        j = int(0)
        while wp.hash_grid_query_next(query, j):
            if j != i and in_replica(j, r, params.n_per_replica):
                total += pair_force(p, xyz(load_position(positions, j)), params)
    return dequantize_force(total)


# ---------------------------------------------------------------------------- the step
@wp.kernel
def step_kernel(
    params: ModelParams,
    swarm: Swarm,
    replicas: Replicas,
    grid: wp.uint64,
    control: wp.array(dtype=int),
    step_offset: int,
    group_steps: int,
    days: wp.array(dtype=DayState),
    positions: wp.array(dtype=wp.vec4),
    new_positions: wp.array(dtype=wp.vec4),
    flags: wp.array(dtype=int),
    fault: wp.array(dtype=wp.int64),
):
    """One Euler-Maruyama step of every swimmer: forces, strategy, self-propulsion,
    rotational noise, gyrotaxis, the surface and the open bottom.

    Steps are launched in groups of ``group_steps`` (a graph each); ``step_offset`` is this
    step's place in its group, and ``days[step_offset]`` its day (``day_states``). A step in which
    a swimmer used up its displacement budget writes its offset to ``control[CONTROL_STOP]``
    (every writer writes the same value); every later step of the group, and every step from
    ``control[CONTROL_END]`` on, is skipped, and the lists are rebuilt before the next group
    (``end_group``). The host expects the group's result in the buffer its last launch writes:
    a skipped last launch copies the positions over where the last step taken wrote them into
    its input buffer (the buffers alternate), and every other skipped launch does nothing.
    """
    i = wp.tid()
    start = control[CONTROL_STEP]
    step = start + step_offset
    last_taken = wp.min(control[CONTROL_STOP], control[CONTROL_END] - start - 1)
    if last_taken < step_offset:
        # the last step taken wrote buffer parity ^ (last_taken + 1); this launch reads parity ^ step_offset
        result_in_input = (step_offset - last_taken) % 2 == 1
        if step_offset == group_steps - 1 and result_in_input:
            store_position(new_positions, i, load_position(positions, i))
        return
    p_w = load_position(positions, i)
    # Every load that depends on no other is issued here, before any branch but the skip test
    # above (which needs only the control array), so that they are in flight together: the step
    # timings of 2fd42b3 say a step waits on the latency of its chains of loads more than on
    # their bytes (docs/performance.md). A parked swimmer (one that left through the open
    # bottom) goes through the arithmetic up to the force too, and is then left where it is.
    p = xyz(p_w)
    w_down = p_w[3]
    r = replica_of(i, params.n_per_replica)
    swimmer = swarm.swimmer[i]
    e = swarm.orientation[i]
    count = swarm.neighbour_count[i]
    at_build = swarm.position_at_build[i]
    day = days[step_offset]
    seed = replicas.seed[r]
    rotational_amplitude = replicas.rotational_amplitude[r]

    w = float(0.0)
    if params.strategy_on != 0:
        w = strategy_velocity(p[2], w_down, day, params)
    # Everything that does not need the force comes before the neighbour loop, so that fewer
    # values stay live across it: the step at F = 0 (Eq. 4), the new orientation (Eq. 5, stored),
    # the translational noise; the force's displacement dt F / gamma_T is added last.
    q = p + params.dt * swimming_velocity(e, params.u0, wp.vec3(), params.gamma_t, w)
    state = stream_state(seed, STREAM_MOTION, step, swimmer - r * params.n_per_replica)
    u, v, s2, state = unit_disk_point(state)
    inv = 1.0 / wp.sqrt(s2)
    turned = rotational_diffusion_step(e, rotational_amplitude, wp.sqrt(-2.0 * wp.log(s2)),
                                       u * inv, v * inv)
    e_new = wp.normalize(turned + params.dt * gyrotactic_torque(e, params.gyrotactic_rate))
    if params.translational_amplitude > 0.0:
        u1, v1, t1, state = unit_disk_point(state)
        u2, v2, t2, state = unit_disk_point(state)
        f1 = wp.sqrt(-2.0 * wp.log(t1) / t1)
        f2 = wp.sqrt(-2.0 * wp.log(t2) / t2)
        q += params.translational_amplitude * wp.vec3(u1 * f1, v1 * f1, u2 * f2)
    if p[2] > params.lz:  # exited through the bottom: parked, no longer moved
        store_position(new_positions, i, p_w)
        return
    swarm.orientation[i] = e_new
    finite = wp.isfinite(e_new)
    if params.interaction_on != 0:
        q += (params.dt / params.gamma_t) * wca_total_force(i, p, count, positions, swarm, grid, params)

    q = wp.vec3(q[0], q[1], wp.max(q[2], 0.0))  # the surface is not crossed: w(z = 0) = 0
    moved = q - p
    too_far = wp.dot(moved, moved) > params.fault_distance * params.fault_distance
    if too_far or not (wp.isfinite(q) and finite):
        flags[FLAG_FAULT] = 1
        wp.atomic_min(fault, 0, wp.int64(step) * wp.int64(4294967296) + wp.int64(swimmer))

    exited = q[2] > params.lz
    if exited:  # left the column through the open bottom: parked out of every swimmer's reach
        q = wp.vec3(q[0], q[1], params.park_depth)

    img = wp.vec2i(0, 0)
    wrapped = False
    if q[0] >= params.lx:
        q = wp.vec3(q[0] - params.lx, q[1], q[2])
        img = wp.vec2i(1, 0)
        wrapped = True
    elif q[0] < 0.0:
        q = wp.vec3(q[0] + params.lx, q[1], q[2])
        img = wp.vec2i(-1, 0)
        wrapped = True
    if q[1] >= params.ly:
        q = wp.vec3(q[0], q[1] - params.ly, q[2])
        img = img + wp.vec2i(0, 1)
        wrapped = True
    elif q[1] < 0.0:
        q = wp.vec3(q[0], q[1] + params.ly, q[2])
        img = img + wp.vec2i(0, -1)
        wrapped = True
    if wrapped:
        swarm.image[i] = swarm.image[i] + img

    store_position(new_positions, i, with_phenotype(q, w_down))

    if params.interaction_on != 0 and not exited:  # a parked swimmer needs no list
        since_build = minimum_image(q - at_build, params.lx, params.ly)
        budget = displacement_budget(w_down, params)
        if wp.dot(since_build, since_build) > budget * budget:
            control[CONTROL_STOP] = step_offset


@wp.kernel
def day_states(params: ModelParams, control: wp.array(dtype=int), days: wp.array(dtype=DayState)):
    """Before a group of steps: the day of each of its steps, once for all swimmers."""
    offset = wp.tid()
    days[offset] = day_state_at(control[CONTROL_STEP] + offset, params)


@wp.kernel
def end_group(control: wp.array(dtype=int), steps: int):
    """After a group of ``steps`` launches: count the steps done (up to the stop, and not past
    the end); when a step stopped the group, mark the lists due for a rebuild and record the
    interval since the last build (the host plans the next groups by it); clear the stop for the
    next group."""
    stopped = control[CONTROL_STOP] < steps
    done = wp.min(wp.where(stopped, control[CONTROL_STOP] + 1, steps), control[CONTROL_END] - control[CONTROL_STEP])
    control[CONTROL_STEP] = control[CONTROL_STEP] + done
    control[CONTROL_REBUILD] = wp.where(stopped, 1, 0)
    if stopped:
        control[CONTROL_INTERVAL] = control[CONTROL_STEP] - control[CONTROL_BUILT_AT]
    control[CONTROL_STOP] = NO_STOP


# ---------------------------------------------------------------------------- neighbours
@wp.kernel
def write_grid_points(params: ModelParams, control: wp.array(dtype=int), swarm: Swarm,
                      positions: wp.array(dtype=wp.vec4), points: wp.array(dtype=wp.vec3)):
    """Points for a hash-grid build (the first step of a list build): the positions when the
    lists are due (``control[CONTROL_REBUILD]``), else those of the last build, so that the grid
    is built again as it was and stays the lists' grid."""
    i = wp.tid()
    p = swarm.position_at_build[i]
    if control[CONTROL_REBUILD] != 0:
        p = xyz(positions[i])
    points[i] = filed_at(p, replica_of(i, params.n_per_replica), params)


@wp.kernel
def gather_grid_reach(params: ModelParams, control: wp.array(dtype=int), grid: wp.uint64,
                      positions: wp.array(dtype=wp.vec4), grid_reach: wp.array(dtype=wp.vec4)):
    """(x, y, z, b_j) of every slot in the grid's sorted order, b_j its displacement budget: a
    list build then reads a cell's candidates one after another, each in one load, and looks up a
    candidate's slot only when listing it. Nothing when the lists are not due."""
    if control[CONTROL_REBUILD] == 0:
        return
    k = wp.tid()
    if k == 0:
        control[CONTROL_FAST] = 0  # the list build counts them again
    q = load_position(positions, point_id(grid_point_ids(grid), k))
    store_position(grid_reach, k, with_phenotype(xyz(q), displacement_budget(q[3], params)))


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
    The list build, the fast pass and the candidates' budgets in ``grid_reach`` each compute b
    with ``displacement_budget`` from the same w_down,i, so they agree on it bit for bit."""
    return b > params.budget_split


@wp.func
def list_partners(i: int, p: wp.vec3, b_i: float, fast_partners: bool, count: int,
                  params: ModelParams, swarm: Swarm, grid: wp.uint64, grid_reach: wp.array(dtype=wp.vec4)) -> int:
    """Adds to i's list (``count`` long so far) its partners j that are fast (``fast_partners``)
    or not: those closer than cutoff + b_i + b_j, found by walking the hash grid a row of cells at
    a time (``grid_reach``: the positions and budgets in the grid's order) as far as b_j can be:
    the largest budget for fast partners, the split for the others. Returns the list's new length
    (it may exceed the capacity)."""
    r = replica_of(i, params.n_per_replica)
    # the longest reach of i, with the rounding of the grid and of the budgets
    partner_budget = wp.where(fast_partners, params.budget_max, params.budget_split)
    max_reach = params.cutoff + b_i + partner_budget + params.grid_rounding
    # the cells of wp.hash_grid_query(grid, f, max_reach) that the reach meets, in its order:
    # x fastest, then y, z
    f = filed_at(p, r, params)
    dims = grid_dims(grid)
    dim_x, dim_y, dim_z = dims[0], dims[1], dims[2]
    inv = grid_cell_width_inv(grid)
    g = f * inv  # in cell widths
    starts, ends, ids = grid_cell_starts(grid), grid_cell_ends(grid), grid_point_ids(grid)
    x0 = grid_coordinate((f[0] - max_reach) * inv)
    y0 = grid_coordinate((f[1] - max_reach) * inv)
    z0 = grid_coordinate((f[2] - max_reach) * inv)
    x1 = grid_coordinate((f[0] + max_reach) * inv)
    y1 = grid_coordinate((f[1] + max_reach) * inv)
    z1 = grid_coordinate((f[2] + max_reach) * inv)
    # each row is cut to the cells that the sphere of the reach meets, unless the query wraps
    # onto itself (a grid of fewer cells than the query spans: a row then stands for several
    # images of the box)
    trim = x1 < x0 + dim_x and y1 < y0 + dim_y and z1 < z0 + dim_z
    x1 = wp.min(x1, x0 + dim_x - 1)
    y1 = wp.min(y1, y0 + dim_y - 1)
    z1 = wp.min(z1, z0 + dim_z - 1)
    # in squared physical cell widths (grid x and y are the physical ones scaled by
    # grid_scale_x and grid_scale_y): the reach, and how far the row ends lie in x
    pad = params.grid_rounding * inv
    reach2 = (max_reach * inv) * (max_reach * inv)
    gap_first = wp.max(gap_to_cell(g[0], x0) - pad, 0.0) / params.grid_scale_x
    gap_last = wp.max(gap_to_cell(g[0], x1) - pad, 0.0) / params.grid_scale_x
    # the cells folded into the grid, once: the walk then steps through them (a modulo is
    # some twenty instructions)
    cell_x0 = periodic_cell(x0, dim_x)
    cell_y0 = periodic_cell(y0, dim_y)
    cell_z = periodic_cell(z0, dim_z)
    for z in range(z0, z1 + 1):
        dz = wp.max(gap_to_cell(g[2], z) - pad, 0.0)
        cell_y = cell_y0
        for y in range(y0, y1 + 1):
            row = (cell_z * dim_y + cell_y) * dim_x
            # the row's end cells out of reach are left out (selects, not branches: the CPU
            # would mispredict them)
            dy = wp.max(gap_to_cell(g[1], y) - pad, 0.0) / params.grid_scale_y
            left = reach2 - dy * dy - dz * dz  # the squared reach left in x
            first = wp.where(trim and gap_first * gap_first >= left, x0 + 1, x0)
            last = wp.where(trim and gap_last * gap_last >= left, x1 - 1, x1)
            last = wp.where(trim and left <= 0.0, first - 1, last)
            x = first
            cx = wp.where(first == x0, cell_x0, next_cell(cell_x0, dim_x))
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
            cell_y = next_cell(cell_y, dim_y)
        cell_z = next_cell(cell_z, dim_z)
    return count


@wp.kernel
def build_neighbour_list(params: ModelParams, control: wp.array(dtype=int), swarm: Swarm, grid: wp.uint64,
                         positions: wp.array(dtype=wp.vec4), grid_reach: wp.array(dtype=wp.vec4),
                         flags: wp.array(dtype=int), fast_slots: wp.array(dtype=int)):
    """Every swimmer's partners that are not fast: those closer than cutoff + b_i + b_j (the
    budgets), from a hash grid built from the same positions (``grid_reach``: them and their
    budgets in the grid's order, ``gather_grid_reach``); the fast swimmers are written to
    ``fast_slots`` (``control[CONTROL_FAST]`` of them) for ``list_fast_partners``, which
    completes the lists. Also records the positions at the build. Nothing when the lists are not
    due (``control[CONTROL_REBUILD]``).

    The few fast phenotypes (of large budgets: they would force a rebuild every few steps with
    the budget of the rest) are left to a pass of their own, so that every other swimmer looks
    only as far as cutoff + its budget + ``budget_split`` and a warp's swimmers walk alike."""
    if control[CONTROL_REBUILD] == 0:
        return
    i = wp.tid()
    if i == 0:
        flags[COUNT_LIST_BUILDS] = flags[COUNT_LIST_BUILDS] + 1
        control[CONTROL_BUILT_AT] = control[CONTROL_STEP]
    p_w = load_position(positions, i)
    p = xyz(p_w)
    swarm.position_at_build[i] = p
    count = int(0)
    if p[2] <= params.lz:
        b_i = displacement_budget(p_w[3], params)
        if is_fast(b_i, params):
            fast_slots[wp.atomic_add(control, CONTROL_FAST, 1)] = i
        count = list_partners(i, p, b_i, False, count, params, swarm, grid, grid_reach)
    if count > params.neighbour_capacity:
        flags[FLAG_OVERFLOW] = 1
    swarm.neighbour_count[i] = count


@wp.func
def list_in(swarm: Swarm, i: int, j: int, params: ModelParams, flags: wp.array(dtype=int)):
    """Adds j to i's list (from another thread than i's: atomic, in no fixed order; the forces'
    fixed-point sums do not depend on it)."""
    place = wp.atomic_add(swarm.neighbour_count, i, 1)
    if place < params.neighbour_capacity:
        swarm.neighbours[place, i] = j
    else:
        flags[FLAG_OVERFLOW] = 1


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
    if control[CONTROL_REBUILD] == 0 or t >= control[CONTROL_FAST]:
        return
    i = fast_slots[t]
    p_w = load_position(positions, i)
    p = xyz(p_w)
    b_i = displacement_budget(p_w[3], params)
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
                q = load_position(positions, j)
                b_j = displacement_budget(q[3], params)
                if not is_fast(b_j, params) and within_reach(separation2(p, xyz(q), params), b_i, b_j, params):
                    list_in(swarm, j, i, params, flags)
    count = list_partners(i, p, b_i, True, count, params, swarm, grid, grid_reach)
    if count > params.neighbour_capacity:
        flags[FLAG_OVERFLOW] = 1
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


@wp.kernel
def copy_swarm(positions: wp.array(dtype=wp.vec4), swarm: Swarm,
               to_positions: wp.array(dtype=wp.vec4), to_swarm: Swarm):
    k = wp.tid()
    to_positions[k] = positions[k]
    to_swarm.orientation[k] = swarm.orientation[k]
    to_swarm.image[k] = swarm.image[k]
    to_swarm.swimmer[k] = swarm.swimmer[k]


# ---------------------------------------------------------------------------- initial state
@wp.kernel
def draw_phenotypes(swarm: Swarm, replicas: Replicas, mean_w_down: wp.array(dtype=float),
                    quantum: float, poisson: int, n_per_replica: int, positions: wp.array(dtype=wp.vec4)):
    """w_down,i = q k_i, k_i ~ Poisson(w_down / q) with the quantum q [sigma / tau_G], or the mean
    for every swimmer (into the fourth component of the positions, before the placements)."""
    i = wp.tid()
    r = replica_of(i, n_per_replica)
    w_down = mean_w_down[r]
    if poisson != 0:
        state = stream_state(replicas.seed[r], STREAM_PHENOTYPE, 0, swarm.swimmer[i] - r * n_per_replica)
        w_down = quantum * float(wp.poisson(state, mean_w_down[r] / quantum))
    positions[i] = with_phenotype(wp.vec3(), w_down)


@wp.kernel
def draw_placements(params: ModelParams, swarm: Swarm, replicas: Replicas, positions: wp.array(dtype=wp.vec4),
                    redraw: wp.array(dtype=int), attempt: int, layer: int, layer_sd: float):
    """Initial position and orientation of every swimmer marked in ``redraw``.

    x, y uniform; z ~ Normal(H, layer_sd) clipped to [0, lz] (``layer``) or uniform; p uniform
    on the sphere.
    """
    i = wp.tid()
    if redraw[i] == 0:
        return
    r = replica_of(i, params.n_per_replica)
    state = stream_state(replicas.seed[r], STREAM_PLACEMENT, attempt, swarm.swimmer[i] - r * params.n_per_replica)
    x = params.lx * wp.randf(state)
    y = params.ly * wp.randf(state)
    z = params.lz * wp.randf(state)
    if layer != 0:
        rad = rayleigh(wp.randf(state))
        z = wp.clamp(params.h + layer_sd * rad * wp.cos(2.0 * wp.pi * wp.randf(state)), 0.0, params.lz)
    positions[i] = with_phenotype(wp.vec3(wp.min(x, params.lx * 0.99999994), wp.min(y, params.ly * 0.99999994), z),
                                  positions[i][3])
    cz = 2.0 * wp.randf(state) - 1.0
    phi = 2.0 * wp.pi * wp.randf(state)
    sz = wp.sqrt(wp.max(1.0 - cz * cz, 0.0))
    swarm.orientation[i] = wp.vec3(sz * wp.cos(phi), sz * wp.sin(phi), cz)
    swarm.image[i] = wp.vec2i(0, 0)


@wp.kernel
def find_overlaps(params: ModelParams, swarm: Swarm, grid: wp.uint64, positions: wp.array(dtype=wp.vec4),
                  redraw: wp.array(dtype=int), n_redraw: wp.array(dtype=int)):
    """Mark a swimmer for redraw when it lies closer than sigma to a lower-id one of its replica."""
    i = wp.tid()
    p = xyz(positions[i])
    me = swarm.swimmer[i]
    r = replica_of(i, params.n_per_replica)
    query = wp.hash_grid_query(grid, filed_at(p, r, params), params.grid_width)
    j = int(0)
    hit = int(0)
    while wp.hash_grid_query_next(query, j):
        if in_replica(j, r, params.n_per_replica) and swarm.swimmer[j] < me:
            d = minimum_image(p - xyz(positions[j]), params.lx, params.ly)
            if wp.dot(d, d) < 1.0:
                hit = 1
    redraw[i] = hit
    if hit != 0:
        wp.atomic_add(n_redraw, 0, 1)


# ---------------------------------------------------------------------------- observers
@wp.kernel
def observe(
    params: ModelParams,
    swarm: Swarm,
    positions: wp.array(dtype=wp.vec4),
    frame: int,
    step: int,
    inv_bin_width: float,
    n_tracks: int,
    slots_per_thread: int,
    histogram: wp.array3d(dtype=int),  # [frame, replica, bin]
    active: wp.array2d(dtype=int),  # [frame, replica]
    up_sum: wp.array2d(dtype=wp.int64),  # [frame, replica], fixed point
    track_position: wp.array3d(dtype=wp.vec3),  # [frame, replica, track]
    track_orientation: wp.array3d(dtype=wp.vec3),
    track_w: wp.array3d(dtype=float),  # strategy velocity w of the tracked swimmers
    z_star: wp.array(dtype=float),  # [frame]
):
    """Depth histogram, active count, summed up.p and tracks of one output frame.

    Each thread takes a run of consecutive slots and adds up runs of equal (replica, bin)
    before one atomic: slots are in cell order, one slab of depth after another, so a crowded
    layer costs few atomics.
    """
    t = wp.tid()
    day = day_state_at(step, params)
    if t == 0:
        z_star[frame] = day.z_star
    bins = histogram.shape[2]
    n = positions.shape[0]
    run_replica = int(-1)
    run_bin = int(-1)
    run_count = int(0)
    sum_replica = int(-1)
    sum_count = int(0)
    sum_up = wp.int64(0)
    for i in range(t * slots_per_thread, wp.min((t + 1) * slots_per_thread, n)):
        p_w = positions[i]
        p = xyz(p_w)
        r = replica_of(i, params.n_per_replica)
        e = swarm.orientation[i]
        inside = p[2] <= params.lz
        if inside:
            b = wp.min(int(p[2] * inv_bin_width), bins - 1)
            if r != run_replica or b != run_bin:
                if run_count > 0:
                    wp.atomic_add(histogram, frame, run_replica, run_bin, run_count)
                run_replica = r
                run_bin = b
                run_count = 0
            run_count += 1
            if r != sum_replica:
                if sum_count > 0:
                    wp.atomic_add(active, frame, sum_replica, sum_count)
                    wp.atomic_add(up_sum, frame, sum_replica, sum_up)
                sum_replica = r
                sum_count = 0
                sum_up = wp.int64(0)
            sum_count += 1
            sum_up += wp.int64(wp.dot(UP, e) * UP_SCALE)
        local = swarm.swimmer[i] - r * params.n_per_replica
        if local < n_tracks:
            if inside:
                img = swarm.image[i]
                track_position[frame, r, local] = wp.vec3(p[0] + float(img[0]) * params.lx,
                                                          p[1] + float(img[1]) * params.ly, p[2])
            else:
                track_position[frame, r, local] = wp.vec3(wp.nan, wp.nan, wp.nan)
            track_orientation[frame, r, local] = e
            w = float(0.0)
            if params.strategy_on != 0 and inside:
                w = strategy_velocity(p[2], p_w[3], day, params)
            track_w[frame, r, local] = w
    if run_count > 0:
        wp.atomic_add(histogram, frame, run_replica, run_bin, run_count)
    if sum_count > 0:
        wp.atomic_add(active, frame, sum_replica, sum_count)
        wp.atomic_add(up_sum, frame, sum_replica, sum_up)


@wp.kernel
def gather_by_swimmer(swarm: Swarm, positions: wp.array(dtype=wp.vec4), lx: float, ly: float,
                      wrapped: wp.array(dtype=wp.vec3), unwrapped: wp.array(dtype=wp.vec3),
                      orientation: wp.array(dtype=wp.vec3), w_down: wp.array(dtype=float)):
    """Swimmer-ordered copies of the state, for the host."""
    i = wp.tid()
    s = swarm.swimmer[i]
    p_w = positions[i]
    p = xyz(p_w)
    img = swarm.image[i]
    wrapped[s] = p
    unwrapped[s] = wp.vec3(p[0] + float(img[0]) * lx, p[1] + float(img[1]) * ly, p[2])
    orientation[s] = swarm.orientation[i]
    w_down[s] = p_w[3]


@wp.kernel
def forces_by_swimmer(params: ModelParams, swarm: Swarm, grid: wp.uint64, positions: wp.array(dtype=wp.vec4),
                      forces: wp.array(dtype=wp.vec3)):
    """The WCA force on every swimmer as the step kernel computes it (for checks)."""
    i = wp.tid()
    f = wp.vec3()
    p = xyz(positions[i])
    if p[2] <= params.lz:
        f = wca_total_force(i, p, swarm.neighbour_count[i], positions, swarm, grid, params)
    forces[swarm.swimmer[i]] = f
