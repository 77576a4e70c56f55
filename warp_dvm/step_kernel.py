"""The one step kernel, compiled from the configured swimming strategy, pair force and flow.

:func:`engine_kernels` builds, once per variant (the strategy, the force, and the choices of
``variants``: one parameter set or several, species, mixed diameters, a flow), the kernels that
call the plug-ins: the step, the force check, the displacement budgets and the strategy's and the
flow's samples. They share one Warp module, so that a variant compiles once. The physics lives in
the small functions of ``light``, ``motion``, ``geometry``, ``random``, ``flows`` and the
plug-ins, and what a variant looks up or adds in ``variants``; the step kernel calls them in the
order of the algorithm, and holds no branch on the variant.
"""


from types import SimpleNamespace

import warp as wp

from .control import BUILT_AT, END, FAULT, INTERVAL, NO_STOP, REBUILD, STEP, STOP
from .flows.base import FlowSample
from .forces import dequantize_force, vec3l
from .geometry import at_surface, periodic_wrap, through_bottom
from .light import DayState, Environment, day_state_at, light_at
from .motion import rotational_noise, swimming_velocity, translational_noise
from .parameters import ModelParams, Replicas
from .random import STREAM_MOTION, stream_state
from .slots import Swarm, in_replica, load_position, replica_of, store_position, with_w, xyz
from .variants import select
from .warp_settings import KERNEL_OPTIONS

wp.set_module_options(KERNEL_OPTIONS)


@wp.kernel
def day_states(params: ModelParams, environments: wp.array(dtype=Environment), control: wp.array(dtype=int),
               days: wp.array2d(dtype=DayState)):
    """Before a group of steps: the day of each of its steps and parameter sets, once for all
    swimmers."""
    offset, s = wp.tid()
    days[offset, s] = day_state_at(control[STEP] + offset, params.dt, environments[s])


@wp.kernel
def end_group(control: wp.array(dtype=int), steps: int):
    """After a group of ``steps`` launches: count the steps done (up to the stop, and not past
    the end); when a step stopped the group, mark the lists due for a rebuild and record the
    interval since the last build (the host plans the next groups by it); clear the stop for the
    next group."""
    stopped = control[STOP] < steps
    done = wp.min(wp.where(stopped, control[STOP] + 1, steps), control[END] - control[STEP])
    control[STEP] = control[STEP] + done
    control[REBUILD] = wp.where(stopped, 1, 0)
    if stopped:
        control[INTERVAL] = control[STEP] - control[BUILT_AT]
    control[STOP] = NO_STOP


@wp.func
def skipped(i: int, start: int, step_offset: int, group_steps: int, control: wp.array(dtype=int),
            positions: wp.array(dtype=wp.vec4), new_positions: wp.array(dtype=wp.vec4)) -> bool:
    """Whether this launch, step ``step_offset`` of a group begun at step ``start``, takes no step:
    it comes after the group's stop (``control[STOP]``) or from ``control[END]`` on. The host
    expects the group's result in the buffer its last launch writes: a skipped last launch copies
    the positions over where the last step taken wrote them into its input buffer (the buffers
    alternate), and every other skipped launch does nothing."""
    last_taken = wp.min(control[STOP], control[END] - start - 1)
    if last_taken < step_offset:
        # the last step taken wrote buffer parity ^ (last_taken + 1); this launch reads parity ^ step_offset
        result_in_input = (step_offset - last_taken) % 2 == 1
        if step_offset == group_steps - 1 and result_in_input:
            store_position(new_positions, i, load_position(positions, i))
        return True
    return False


@wp.func
def faulty(q: wp.vec3, p: wp.vec3, finite: bool, params: ModelParams) -> bool:
    """Whether a step from p to q is a numerical fault: longer than ``fault_distance``, or not
    finite (``finite``: the new orientation's test)."""
    moved = q - p
    too_far = wp.dot(moved, moved) > params.fault_distance * params.fault_distance
    return too_far or not (wp.isfinite(q) and finite)


_variants: dict = {}


def engine_kernels(strategy, force, one_set: bool, flow=None, several: bool = False,
                   sized: bool = False) -> SimpleNamespace:
    """The kernels that call ``strategy``, ``force`` and ``flow`` (a :class:`~warp_dvm.flows.Flow`,
    None in still water); ``one_set``: every class shares one parameter set, which the kernels
    then take by value (no per-swimmer load of it); ``several``: a class per swimmer to look up
    (several species per replica, or several u0); ``sized``: species of several diameters."""
    key = (type(strategy), type(force), one_set, None if flow is None else type(flow), several, sized)
    if key not in _variants:
        _variants[key] = _build(strategy, select(strategy, force, one_set, flow, several, sized))
    return _variants[key]


def _build(strategy, v: SimpleNamespace) -> SimpleNamespace:
    """The kernels of ``strategy`` in variant ``v`` (``variants.select``), and what the observers
    compile with them."""
    swimming = _swimming(strategy, v)
    forces = _forces(v)
    return SimpleNamespace(
        module=v.module, step=_step_kernel(v, swimming, forces), forces_by_swimmer=_forces_kernel(v, forces),
        slot_budgets=_budgets_kernel(strategy, v), sample_strategy=_strategy_samples_kernel(strategy, v, swimming),
        sample_flow=_flow_samples_kernel(v), strategy_velocity=swimming.strategy_velocity, set_of=v.set_of,
        env_of=v.env_of, class_of=v.class_of, strategy_of=v.strategy_of, env_type=v.env_type,
        strategy_params_type=v.strategy_params_type, flow_params_type=v.flow_params_type, flowing=v.flowing)


def _swimming(strategy, v: SimpleNamespace) -> SimpleNamespace:
    """The step's swimming of variant ``v``: the strategy's velocity (Eq. 3), the motion without
    the pair force (Eqs. 4-5) and the stop test of the displacement budget."""
    velocity, StrategyParams = strategy.velocity, strategy.Params
    carried, reorientation, since_build = v.carried, v.reorientation, v.since_build

    @wp.func
    def strategy_velocity(z: float, w_down: float, day: DayState, env: Environment,
                          sp: StrategyParams) -> float:
        """The strategy's w (positive up) at depth z on the day ``day``; 0 with the strategy off."""
        if env.strategy_on == 0:
            return 0.0
        return velocity(z, w_down, light_at(z, day, env), sp)

    @wp.func
    def motion(p: wp.vec3, e: wp.vec3, w: float, u0: float, here: FlowSample, shape_factor: float,
               rotational_amplitude: float, gyrotactic_rate: float, state: wp.uint32, params: ModelParams):
        """Eqs. 4-5 at F = 0: r + dt (u0 p + w up + u(r)) plus the translational noise, and p turned
        by its rotational noise, then by gyrotaxis (and the flow's vorticity and strain, Jeffery);
        ``here``: the flow at r, ``state``: the swimmer's random stream of this step. Returns the
        new position and orientation."""
        q = p + params.dt * carried(swimming_velocity(e, u0, wp.vec3(), params.gamma_t, w), here)
        turned, state = rotational_noise(e, rotational_amplitude, state)
        e_new = wp.normalize(turned + params.dt * reorientation(e, gyrotactic_rate, here, shape_factor))
        if params.translational_amplitude > 0.0:
            q += translational_noise(state, params.translational_amplitude)
        return q, e_new

    @wp.func
    def out_of_budget(q: wp.vec3, at_build: wp.vec4, step: int, built_at: int, params: ModelParams) -> bool:
        """Whether a swimmer now at q has moved farther than its budget (``at_build``: its position
        and budget at the last list build, at step ``built_at``): its list is then due."""
        moved = since_build(q, at_build, step, built_at, params)
        budget = at_build[3]
        return wp.dot(moved, moved) > budget * budget

    return SimpleNamespace(strategy_velocity=strategy_velocity, motion=motion, out_of_budget=out_of_budget)


def _forces(v: SimpleNamespace) -> SimpleNamespace:
    """The pair forces on a swimmer, F_i = sum_j F(r_ij), in variant ``v``."""
    pair_force, pair_diameter, query_from, ForceParams = v.pair_force, v.pair_diameter, v.query_from, \
        v.force_params_type

    @wp.func
    def total_force(i: int, p: wp.vec3, count: int, positions: wp.array(dtype=wp.vec4), swarm: Swarm,
                    grid: wp.uint64, params: ModelParams, fp: ForceParams, shift: wp.vec3, replicas: Replicas,
                    sigma_i: float) -> wp.vec3:
        """F_i = sum_j F(r_ij) over i's neighbour list (``count`` long at its last build), or over
        the hash grid when the list overflowed. Both visit every pair within the cutoff. In a flow
        the grid's points are where the swimmers were at the build, and the lists' frame has
        drifted by ``shift`` since: the query looks from where p was in that frame. ``sigma_i``: i's
        diameter (``sized``)."""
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
                total += pair_force(p, xyz(q0), params, fp, pair_diameter(sigma_i, j0, swarm, params, replicas))
                total += pair_force(p, xyz(q1), params, fp, pair_diameter(sigma_i, j1, swarm, params, replicas))
                k += 2
            if k < count:
                j = swarm.neighbours[k, i]
                total += pair_force(p, xyz(load_position(positions, j)), params, fp,
                                    pair_diameter(sigma_i, j, swarm, params, replicas))
        else:
            # the grid was built with the lists: a neighbour within the cutoff now was filed within
            # cutoff + its budget of p
            r = replica_of(i, params.n_per_replica)
            query = wp.hash_grid_query(grid, query_from(p, shift, r, params),
                                       params.cutoff + params.budget_max + params.grid_rounding)
            j = int(0)
            while wp.hash_grid_query_next(query, j):
                if j != i and in_replica(j, r, params.n_per_replica):
                    total += pair_force(p, xyz(load_position(positions, j)), params, fp,
                                        pair_diameter(sigma_i, j, swarm, params, replicas))
        return dequantize_force(total)

    return SimpleNamespace(total_force=total_force)


def _step_kernel(v: SimpleNamespace, swimming: SimpleNamespace, forces: SimpleNamespace):
    """The step kernel of variant ``v``."""
    class_of, set_of, u0_of, env_of, strategy_of = v.class_of, v.set_of, v.u0_of, v.env_of, v.strategy_of
    diameter_of, shape_factor_of, built_at_of = v.diameter_of, v.shape_factor_of, v.built_at_of
    flow_at, lists_frame = v.flow_at, v.lists_frame
    strategy_velocity, motion, out_of_budget = swimming.strategy_velocity, swimming.motion, swimming.out_of_budget
    total_force = forces.total_force
    env_type, sp_type, ForceParams, FlowParams = v.env_type, v.strategy_params_type, v.force_params_type, \
        v.flow_params_type

    @wp.kernel(module=v.module)
    def step_kernel(
        params: ModelParams,
        environments: env_type,
        strategies: sp_type,
        fp: ForceParams,
        flow: FlowParams,
        swarm: Swarm,
        replicas: Replicas,
        grid: wp.uint64,
        control: wp.array(dtype=int),
        step_offset: int,
        group_steps: int,
        days: wp.array2d(dtype=DayState),
        positions: wp.array(dtype=wp.vec4),
        new_positions: wp.array(dtype=wp.vec4),
        flags: wp.array(dtype=int),
        fault: wp.array(dtype=wp.int64),
    ):
        """One Euler-Maruyama step of every swimmer (paper Eqs. 3-5): the strategy, the flow, the
        motion (self-propulsion, rotational and translational noise, gyrotaxis), the pair forces,
        the surface, the open bottom and the periodic wrap; then the stop test of the lists.

        Steps are launched in groups of ``group_steps`` (a graph each); ``step_offset`` is this
        step's place in its group, and ``days[step_offset]`` its day (``day_states``). A step in
        which a swimmer used up its displacement budget writes its offset to ``control[STOP]``
        (every writer writes the same value); every later step of the group, and every step from
        ``control[END]`` on, is skipped (``skipped``), and the lists are rebuilt before the next
        group (``end_group``).
        """
        i = wp.tid()
        start = control[STEP]
        if skipped(i, start, step_offset, group_steps, control, positions, new_positions):
            return
        step = start + step_offset
        p_w = load_position(positions, i)
        # Every load that depends on no other is issued here, before any branch but the skip test
        # above (which needs only the control array), so that they are in flight together: a step
        # waits on the latency of its chains of loads more than on their bytes. A parked swimmer
        # (one that left through the open bottom) goes through the arithmetic up to the force too,
        # and is then left where it is.
        p = xyz(p_w)
        w_down = p_w[3]
        r = replica_of(i, params.n_per_replica)
        swimmer = swarm.swimmer[i]
        e = swarm.orientation[i]
        count = swarm.neighbour_count[i]
        at_build = swarm.position_at_build[i]  # and the budget
        c = class_of(swimmer, r, params, replicas)  # the replica, for a swarm of one species
        s = set_of(replicas, c)
        day = days[step_offset, s]
        seed = replicas.classes[c].seed
        rotational_amplitude = replicas.classes[c].rotational_amplitude
        gyrotactic_rate = replicas.classes[c].gyrotactic_rate
        u0 = u0_of(c, params, replicas)
        sigma_i = diameter_of(c, replicas)
        shape_factor = shape_factor_of(c, replicas)
        built_at = built_at_of(control)

        # Everything that does not need the force comes before the neighbour loop, so that fewer
        # values stay live across it: the strategy (Eq. 3), the flow, the step at F = 0 (Eq. 4)
        # and the new orientation (Eq. 5, stored); the force's displacement dt F / gamma_T is added
        # last.
        w = strategy_velocity(p[2], w_down, day, env_of(environments, s), strategy_of(strategies, s))
        here = flow_at(p, step, params, flow)
        q, e_new = motion(p, e, w, u0, here, shape_factor, rotational_amplitude, gyrotactic_rate,
                          stream_state(seed, STREAM_MOTION, step, swimmer - r * params.n_per_replica), params)
        if p[2] > params.lz:  # exited through the bottom: parked, no longer moved
            store_position(new_positions, i, p_w)
            return
        swarm.orientation[i] = e_new
        finite = wp.isfinite(e_new)
        if params.interaction_on != 0:
            q += (params.dt / params.gamma_t) * total_force(i, p, count, positions, swarm, grid, params, fp,
                                                            lists_frame(params, step - built_at), replicas, sigma_i)
        q = at_surface(q)
        if faulty(q, p, finite, params):
            flags[FAULT] = 1
            wp.atomic_min(fault, 0, wp.int64(step) * wp.int64(4294967296) + wp.int64(swimmer))
        q, exited = through_bottom(q, params.lz, params.park_depth)
        q, image, wrapped = periodic_wrap(q, params.lx, params.ly)
        if wrapped:
            swarm.image[i] = swarm.image[i] + image
        store_position(new_positions, i, with_w(q, w_down))

        if params.interaction_on != 0 and not exited:  # a parked swimmer needs no list
            if out_of_budget(q, at_build, step, built_at, params):
                control[STOP] = step_offset

    return step_kernel


def _forces_kernel(v: SimpleNamespace, forces: SimpleNamespace):
    """The pair force on every swimmer as the step kernel sums it (for checks)."""
    class_of, lists_frame, total_force, ForceParams = v.class_of, v.lists_frame, forces.total_force, \
        v.force_params_type

    @wp.kernel(module=v.module)
    def forces_by_swimmer(params: ModelParams, fp: ForceParams, swarm: Swarm, replicas: Replicas, grid: wp.uint64,
                          control: wp.array(dtype=int), positions: wp.array(dtype=wp.vec4),
                          forces: wp.array(dtype=wp.vec3)):
        """The pair force on every swimmer as the step kernel sums it (for checks)."""
        i = wp.tid()
        f = wp.vec3()
        p = xyz(positions[i])
        shift = lists_frame(params, control[STEP] - control[BUILT_AT])
        c = class_of(swarm.swimmer[i], replica_of(i, params.n_per_replica), params, replicas)
        if p[2] <= params.lz:
            f = total_force(i, p, swarm.neighbour_count[i], positions, swarm, grid, params, fp, shift, replicas,
                            replicas.classes[c].diameter)
        forces[swarm.swimmer[i]] = f

    return forces_by_swimmer


def _budgets_kernel(strategy, v: SimpleNamespace):
    """The kernel of the slots' displacement budgets."""
    top_speed, class_of, set_of, u0_of, env_of, strategy_of = strategy.top_speed, v.class_of, v.set_of, v.u0_of, \
        v.env_of, v.strategy_of
    with_flow_speed, env_type, sp_type = v.with_flow_speed, v.env_type, v.strategy_params_type

    @wp.kernel(module=v.module)
    def slot_budgets(params: ModelParams, environments: env_type, strategies: sp_type, replicas: Replicas,
                     swarm: Swarm, positions: wp.array(dtype=wp.vec4), budgets: wp.array(dtype=float)):
        """Each slot's displacement budget: how far its swimmer may move before the lists are
        rebuilt [sigma], proportional to its top speed u0 + the strategy's top speed (+ the flow's
        in the lists' frame; so that the rare fast phenotypes of a Poisson swarm do not force
        rebuilds for everyone), up to the cap. A pair is listed when closer than cutoff + b_i +
        b_j, so no pair can come within the cutoff before one of the two has used up its budget."""
        i = wp.tid()
        c = class_of(swarm.swimmer[i], replica_of(i, params.n_per_replica), params, replicas)
        s = set_of(replicas, c)
        speed = u0_of(c, params, replicas)
        if env_of(environments, s).strategy_on != 0:
            speed += top_speed(positions[i][3], strategy_of(strategies, s))
        budgets[i] = wp.min(params.budget_per_speed * with_flow_speed(speed, params), params.budget_cap)

    return slot_budgets


def _strategy_samples_kernel(strategy, v: SimpleNamespace, swimming: SimpleNamespace):
    """The kernel of the strategy's samples."""
    top_speed, strategy_velocity, StrategyParams = strategy.top_speed, swimming.strategy_velocity, strategy.Params

    @wp.kernel(module=v.module)
    def sample_strategy(dt: float, environment: Environment, sp: StrategyParams, steps: wp.array(dtype=int),
                        z: wp.array(dtype=float), w_down: wp.array(dtype=float), w: wp.array(dtype=float),
                        top: wp.array(dtype=float), z_star: wp.array(dtype=float), rate: wp.array(dtype=float)):
        """The strategy's w at (step, z, w_down) samples, its top speed, and the target depth and
        dI/dt there: what the strategy does where the step would ask it (Fig. 1c, Fig. 5d, Fig. S1,
        the bound test)."""
        k = wp.tid()
        day = day_state_at(steps[k], dt, environment)
        w[k] = strategy_velocity(z[k], w_down[k], day, environment, sp)
        top[k] = wp.where(environment.strategy_on != 0, top_speed(w_down[k], sp), 0.0)
        z_star[k] = day.z_star
        rate[k] = light_at(z[k], day, environment).rate

    return sample_strategy


def _flow_samples_kernel(v: SimpleNamespace):
    """The kernel of the flow's samples, None in still water."""
    if not v.flowing:
        return None
    flow_sample, FlowParams = v.flow_sample, v.flow_params_type

    @wp.kernel(module=v.module)
    def sample_flow(fl: FlowParams, t: float, points: wp.array(dtype=wp.vec3), velocity: wp.array(dtype=wp.vec3),
                    vorticity: wp.array(dtype=wp.vec3), strain_rate: wp.array(dtype=wp.mat33)):
        """The flow at sample points and time t, by the same function as the step's."""
        k = wp.tid()
        here = flow_sample(points[k], t, fl)
        velocity[k] = here.velocity
        vorticity[k] = here.vorticity
        strain_rate[k] = here.strain_rate

    return sample_flow
